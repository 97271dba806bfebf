"""``python -m walkopt.body --out walker.xml``: the walker's MJCF, to open in MuJoCo's viewer."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from walkopt import cli
from walkopt.model.vocab import DEFAULT_DT, DEFAULT_HEIGHT, DEFAULT_MASS

PROG = "walkopt.body"


def _positive(text: str) -> float:
    """Positive float from the command line."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be positive: {text!r}")
    return value


def main(argv: list[str] | None = None) -> int:
    """CLI: write the walker MJCF for a subject."""
    parser = cli.Parser(prog=f"python -m {PROG}", description="Write the walker's MJCF file.")
    parser.add_argument("--out", type=Path, required=True, help="output .xml path")
    parser.add_argument("--height", type=_positive, default=DEFAULT_HEIGHT, help="body height, m")
    parser.add_argument("--mass", type=_positive, default=DEFAULT_MASS, help="body mass, kg")
    parser.add_argument("--timestep", type=_positive, default=DEFAULT_DT, help="step, s")
    try:
        args = parser.parse_args(argv)
        from walkopt.model.body import mjcf

        args.out.write_text(mjcf(args.height, args.mass, args.timestep))
    except cli.UsageError as e:
        return cli.fail(PROG, str(e))
    except OSError as e:
        return cli.fail(PROG, f"cannot write {args.out}: {e.strerror}")
    print(f"wrote {args.out} ({args.height} m, {args.mass} kg, timestep {args.timestep} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
