"""`python -m walkopt.evaluate [--config FILE] [--params FILE.json] [--json] [--trace FILE.npz]`.

Runs one rollout of the full model and prints its metrics (with --json: one JSON object); --trace
saves the per-step signals (joint angles and torques, every unit's force, activations, FSM states,
gait events, ground forces) for `walkopt.report` / `walkopt.analysis`. A config with stages is
evaluated with its last stage's settings (those of the search's result), so a results folder's
`config.yaml` and `best_params.json` reproduce its `summary.json`. Bad input is a one-line error
and exit code 2.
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
    ap = cli.Parser(
        prog=f"python -m {PROG}",
        description="One rollout of the walking model: its metrics, and optionally its trace.",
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


def _unwritable(path: Path) -> str | None:
    """Why a file cannot be written at `path` (checked before the rollout), or None."""
    folder = path.parent
    if path.is_dir():
        return "it is a folder"
    if not folder.exists():
        return f"folder {folder} does not exist"
    if not folder.is_dir():
        return f"{folder} is not a folder"
    if not os.access(folder, os.W_OK):
        return f"folder {folder} is not writable"
    return None


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code."""
    try:
        args = _parser().parse_args(argv)
    except cli.UsageError as e:
        return cli.fail(PROG, str(e))
    from walkopt.model import params  # imports jax; its errors are known before any rollout

    try:
        cfg = config_mod.load_config(args.config) if args.config else config_mod.parse_config({})
        physical = params.load_json(args.params) if args.params else params.defaults()
    except (config_mod.ConfigError, params.ParamsError) as e:
        return cli.fail(PROG, str(e))
    problem = _unwritable(args.trace) if args.trace is not None else None
    if problem:
        return cli.fail(PROG, f"cannot write trace {args.trace}: {problem}")

    from walkopt.opt import walking

    obj = walking.walking_objective(cfg.last_stage())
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
