"""What the walker benchmarks share: parameter files and a config read from the command line."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from walkopt import config
from walkopt.model import params


def add_inputs(ap: argparse.ArgumentParser) -> None:
    """The positional parameter files and --config."""
    ap.add_argument("files", nargs="+", type=Path, help="parameter files (walkopt.params JSON)")
    ap.add_argument("--config", type=Path, help="config (subject, simulation); default built-in")


def read_inputs(args: argparse.Namespace, prog: str) -> tuple[config.Config, list[np.ndarray]]:
    """The config (a staged one's last stage, whose settings scored its result) and the parameter
    sets; bad input exits 2 with one line naming the problem."""
    try:
        cfg = config.load_config(args.config) if args.config else config.parse_config({})
        sp = params.space(cfg.control.hip)
        return cfg.last_stage(), [params.load_json(f, sp) for f in args.files]
    except (config.ConfigError, params.ParamsError) as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        raise SystemExit(2) from None
