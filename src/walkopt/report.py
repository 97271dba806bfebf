"""``python -m walkopt.report RUN_DIR [--out DIR]``: figures, animation and report.md of a run.

Writes into RUN_DIR/report/ (or --out) and nothing else: fig3_fsm.png (FSM states over two steady
cycles, after Endo & Herr Fig. 3), fig4_angles_torques.png (joint angles and moments vs Winter /
CGM2.3, Fig. 4), fig5_units.png (unit forces/torques vs Perry EMG on-periods, Fig. 5), gait.gif
(stick figure), report.md (Table I and the agreement numbers), agreement.json, and the gait as
OpenSim files: motion.mot (coordinates) and grf.sto (ground reaction forces). Bad input gives a
one-line error and exit status 2.
"""

from __future__ import annotations

import sys
from pathlib import Path

from walkopt import cli

PROG = "walkopt.report"


def main(argv: list[str] | None = None) -> int:
    """CLI entry point; returns the exit status."""
    parser = cli.Parser(
        prog=f"python -m {PROG}",
        description="Figures, animation and report.md of a results folder (into RUN_DIR/report/).",
    )
    parser.add_argument("run_dir", type=Path, help="results folder holding trace.npz")
    parser.add_argument("--out", type=Path, default=None, help="output folder (RUN_DIR/report)")
    try:
        args = parser.parse_args(argv)
        from walkopt.analysis.report import write_report

        out = write_report(args.run_dir, args.out)
    except (cli.UsageError, OSError, ValueError) as err:
        return cli.fail(PROG, str(err))
    print(f"report written to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
