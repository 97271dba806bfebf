"""`python -m walkopt.evaluate [--config FILE] [--params FILE.json] [--json] [--trace FILE.npz]`.

Runs one rollout of the full model and prints its metrics (with --json: one JSON object); --trace
saves the per-step signals (joint angles and torques, every unit's force, activations, FSM states,
gait events, ground forces) for `walkopt.report` / `walkopt.analysis`. Bad input is a one-line
error and exit code 2.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np

from walkopt import cli, io
from walkopt import config as config_mod

PROG = "walkopt.evaluate"


def _parser() -> argparse.ArgumentParser:
    ap = cli.Parser(prog=f"python -m {PROG}", description=__doc__.split("\n")[0])
    ap.add_argument(
        "--config", type=Path, help="YAML config (subject, simulation); default: built-in"
    )
    ap.add_argument(
        "--params", type=Path, help="parameter file (JSON); default: the walking default set"
    )
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--trace", type=Path, help="write the rollout's trace to this .npz file")
    return ap


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code."""
    from walkopt.model import params  # imports jax; its errors are known before any rollout

    try:
        args = _parser().parse_args(argv)
        cfg = config_mod.load_config(args.config) if args.config else config_mod.parse_config({})
        physical = params.load_json(args.params) if args.params else params.defaults()
    except (cli.UsageError, config_mod.ConfigError, params.ParamsError) as e:
        return cli.fail(PROG, str(e))
    if args.trace is not None and not args.trace.parent.is_dir():
        return cli.fail(PROG, f"cannot write trace: folder {args.trace.parent} does not exist")
    if args.trace is not None and not os.access(args.trace.parent, os.W_OK):
        return cli.fail(PROG, f"cannot write trace: folder {args.trace.parent} is not writable")

    from walkopt.opt import walking

    obj = walking.walking_objective(cfg)
    x = np.asarray(params.to_normalized(physical), np.float32)
    m = obj.describe(x)
    if args.json:
        print(json.dumps(m))
    else:
        width = max(map(len, m))
        for k, v in m.items():
            print(f"{k:<{width}}  {v:.4g}" if isinstance(v, float) else f"{k:<{width}}  {v}")
    if args.trace is not None:
        try:
            io.write_npz(args.trace, obj.trace(x))
        except OSError as e:
            return cli.fail(PROG, f"cannot write trace {args.trace}: {e.strerror}")
        if not args.json:
            print(f"trace written to {args.trace}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
