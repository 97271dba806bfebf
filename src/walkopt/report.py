"""``python -m walkopt.report RUN_DIR [--out DIR]``: figures, animation and report.md of a run.

Writes into RUN_DIR/report/ (or --out) and nothing else: fig3_fsm.png (FSM states over two steady
cycles, after Endo & Herr Fig. 3), fig4_angles_torques.png (joint angles and moments vs Winter /
CGM2.3, Fig. 4), fig5_units.png (unit forces/torques vs Perry EMG on-periods, Fig. 5),
fig6_energy.png (the energy flows), fig7_grf.png (ground reaction forces vs Winter),
fig8_activation_power.png (activations, joint powers), gait.gif (stick figure), report.md (Table I,
the agreement numbers, the energy ledger), agreement.json, and the gait as OpenSim files:
motion.mot (coordinates) and grf.sto (ground reaction forces); for a run with a discovery stage,
fig9_map.png (the map of gaits of its map.csv). A result without steady gait cycles
(a faller's, a short job's) gets the parts that need none; report.md and stdout say which parts
were not computed and why. Bad input gives a one-line error and exit status 2 before any file is
written.
"""

from __future__ import annotations

import sys

from walkopt import cli

PROG = "walkopt.report"


def main(argv: list[str] | None = None) -> int:
    """CLI entry point; returns the exit status."""
    parser = cli.Parser(
        prog=f"python -m {PROG}",
        description="Figures, animation and report.md of a results folder (into RUN_DIR/report/).",
    )
    parser.add_argument("run_dir", type=cli.path, help="results folder holding trace.npz")
    parser.add_argument("--out", type=cli.path, default=None, help="output folder (RUN_DIR/report)")
    try:
        args = parser.parse_args(argv)
        from walkopt.analysis.report import write_report

        out, not_computed = write_report(args.run_dir, args.out)
    except (cli.UsageError, ValueError) as err:
        return cli.fail(PROG, str(err))
    except OSError as err:  # one the report's own messages do not name (a temporary file's)
        return cli.fail(PROG, f"{err.filename}: {err.strerror}" if err.filename else str(err))
    print(f"report written to {out}")
    for line in not_computed:
        print(f"not computed: {line}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
