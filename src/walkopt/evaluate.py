"""`python -m walkopt.evaluate [--config FILE] [--params FILE.json] [--json] [--trace FILE.npz]`.

Runs one rollout of the full model and prints its metrics (with --json: one JSON object); --trace
saves the per-step signals (joint angles and torques, every unit's force, activations, FSM states,
gait events, ground forces) for `walkopt.report` / `walkopt.analysis`. Bad input is a one-line
error and exit code 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from walkopt import config as config_mod
from walkopt import params


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="python -m walkopt.evaluate", description=__doc__.split("\n")[0]
    )
    ap.add_argument(
        "--config", type=Path, help="YAML config (subject, simulation); default: built-in"
    )
    ap.add_argument(
        "--params", type=Path, help="parameter file (JSON); default: the walking default set"
    )
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--trace", type=Path, help="write the rollout's trace to this .npz file")
    return ap


def _fail(msg: str) -> int:
    print(f"walkopt.evaluate: error: {msg}", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code."""
    args = _parser().parse_args(argv)
    try:
        cfg = config_mod.load_config(args.config) if args.config else config_mod.parse_config({})
        physical = params.load_json(args.params) if args.params else params.defaults()
    except (config_mod.ConfigError, params.ParamsError) as e:
        return _fail(str(e))
    if args.trace is not None and not args.trace.parent.is_dir():
        return _fail(f"cannot write trace: folder {args.trace.parent} does not exist")

    from walkopt import problem  # imports jax: after the input is known to be good

    obj = problem.walking_objective(cfg)
    x = np.asarray(params.to_normalized(physical), np.float32)
    m = obj.describe(x)
    if args.trace is not None:
        np.savez_compressed(args.trace, **obj.trace(x))
    if args.json:
        print(json.dumps(m))
    else:
        width = max(map(len, m))
        for k, v in m.items():
            print(f"{k:<{width}}  {v:.4g}" if isinstance(v, float) else f"{k:<{width}}  {v}")
        if args.trace is not None:
            print(f"trace written to {args.trace}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
