"""``python -m walkopt.body --out walker.xml``: the walker's MJCF, to open in MuJoCo's viewer."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

from walkopt import cli
from walkopt.config import ConfigError, parse_config
from walkopt.model.vocab import DEFAULT_DT, DEFAULT_HEIGHT, DEFAULT_MASS

PROG = "walkopt.body"


def _checked(flag: str, section: str, key: str) -> Callable[[str], float]:
    """A command-line number held to the config's bounds for `section.key`, named by `flag`."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        try:
            parse_config({section: {key: value}})
        except ConfigError as e:
            raise argparse.ArgumentTypeError(str(e).split(f"{section}.{key}: ", 1)[-1]) from None
        return value

    parse.__name__ = flag  # argparse names the argument in its message
    return parse


def main(argv: list[str] | None = None) -> int:
    """CLI: write the walker MJCF for a subject."""
    parser = cli.Parser(prog=f"python -m {PROG}", description="Write the walker's MJCF file.")
    parser.add_argument("--out", type=cli.path, required=True, help="output .xml path")
    parser.add_argument(
        "--height",
        type=_checked("--height", "subject", "height_m"),
        default=DEFAULT_HEIGHT,
        help="body height, m (as subject.height_m)",
    )
    parser.add_argument(
        "--mass",
        type=_checked("--mass", "subject", "mass_kg"),
        default=DEFAULT_MASS,
        help="body mass, kg (as subject.mass_kg)",
    )
    parser.add_argument(
        "--timestep",
        type=_checked("--timestep", "simulation", "timestep_s"),
        default=DEFAULT_DT,
        help="time step, s (as simulation.timestep_s)",
    )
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
