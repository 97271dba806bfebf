"""`python -m walkopt.sweep RUN_DIR [--low 0.8] [--high 1.6] [--tries 3] [--overwrite]`.

The speed sweep of a discovery run: for each speed column of its map (`map.csv`, the last
discovery stage's archive) between --low and --high, the column's walker cells cheapest first, up
to --tries of them, each checked as the final pick checks (`walking/half_step.py`): 10 gait cycles
from the nominal start at the run's reported time step (its last stage's) and the same gait within
`pick.half_timestep_tolerance` at half of it. The first that passes is the column's verified
walker. Writes RUN_DIR/sweep.csv after every column; run again, it keeps the columns done (an
interrupted sweep resumes) unless --overwrite. `walkopt.report` plots it against the human
relation (fig10_sweep.png). Bad input is a one-line error and exit status 2.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

from walkopt import cli, manifest
from walkopt import config as config_mod
from walkopt.analysis.speed_sweep import COLUMNS, SWEEP

PROG = "walkopt.sweep"
PAPER_COST = {  # the sweep scores each walker by c_mt alone (no band), one run from the nominal start
    "speed_range_m_s": None,
    "step_length_range_m": None,
    "knee_stop_share_range": None,
    "half_timestep": False,
}


def _parser() -> cli.Parser:
    ap = cli.Parser(
        prog=f"python -m {PROG}",
        description="The best verified walker per speed column of a discovery run's map.",
    )
    ap.add_argument("run_dir", type=cli.path, help="results folder of a run with a discovery stage")
    ap.add_argument("--low", type=float, default=0.8, help="lowest column center, m/s (0.8)")
    ap.add_argument("--high", type=float, default=1.6, help="highest column center, m/s (1.6)")
    ap.add_argument("--tries", type=int, default=3, help="walker cells tried per column (3)")
    ap.add_argument(
        "--overwrite", action="store_true", help="redo the columns already in sweep.csv"
    )
    return ap


def columns(rows: list[dict], low: float, high: float) -> dict[float, list[dict]]:
    """Map rows that walked, by speed column center in [low, high], cheapest first."""
    out: dict[float, list[dict]] = {}
    for r in sorted(rows, key=lambda r: float(r["cost"])):
        center = float(r["cell_speed_m_s"])
        if r["walked"] == "True" and low - 1e-9 <= center <= high + 1e-9:
            out.setdefault(round(center, 6), []).append(r)
    return dict(sorted(out.items()))


def read_map(path: Path) -> list[dict]:
    """The rows of a map.csv with a speed descriptor; ValueError naming the problem."""
    try:
        with open(path, encoding="utf-8", newline="") as f:
            rows = list(csv.DictReader(f))
    except FileNotFoundError:
        raise ValueError(f"{path} does not exist: the run has no discovery stage") from None
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        raise ValueError(f"cannot read {path}: {getattr(e, 'strerror', None) or e}") from None
    need = {"cell", "cell_speed_m_s", "cost", "walked"}
    if rows and not need <= set(rows[0]):
        missing = ", ".join(sorted(need - set(rows[0])))
        raise ValueError(f"{path} is not a map of speeds (no column {missing})")
    return rows


def read_done(path: Path) -> list[dict]:
    """The rows of an earlier sweep.csv (none if it is absent or of another format)."""
    try:
        with open(path, encoding="utf-8", newline="") as f:
            reader = csv.DictReader(f)
            rows = list(reader)
    except (OSError, UnicodeDecodeError, csv.Error):
        return []
    return rows if tuple(reader.fieldnames or ()) == COLUMNS else []


def verify(objective, space, physical: np.ndarray) -> dict:
    """The pick's check of one walker (physical parameters of `space`): its tables at dt and
    dt / 2."""
    return objective.check(np.asarray(space.to_normalized(physical), np.float32))


def row(center: float, r: dict, tried: int, check: dict) -> dict:
    """A sweep.csv row from a map row and its check."""
    full = check["dt"]
    changes = [abs(c) for c in check["change"].values() if c is not None]
    return {
        "cell_speed_m_s": center,
        "cell": r["cell"],
        "tried": tried,
        "passed": bool(check["converged"]),
        **{k: full.get(k) for k in COLUMNS[4:8]},
        "max_change": max(changes) if changes else None,
        "map_cost": r["cost"],
    }


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code."""
    try:
        args = _parser().parse_args(argv)
        if not 0.0 <= args.low <= args.high:
            raise cli.UsageError(
                f"--low and --high: need 0 <= low <= high, got {args.low}, {args.high}"
            )
        if not 1 <= args.tries <= 1000:
            raise cli.UsageError(f"--tries: must be in 1..1000, got {args.tries}")
        run = args.run_dir
        cfg = config_mod.load_config(run / "config.yaml")
        rows = read_map(run / "map.csv")
        from walkopt.model import params

        sp = params.space(cfg.control.hip)
        cells = columns(rows, args.low, args.high)
        points = {
            r["cell"]: params.from_map_row(r, run / "map.csv", sp)
            for members in cells.values()
            for r in members[: args.tries]
        }
    except (cli.UsageError, ValueError) as e:
        return cli.fail(PROG, str(e))
    from walkopt.opt import runs
    from walkopt.walking import objective as walking

    last = cfg.last_stage().with_start("literature")
    nominal = last.model_copy(
        update={
            "simulation": last.simulation.model_copy(update={"start_speed_factors": (1.0,)}),
            "cost": last.cost.model_copy(update=PAPER_COST),
        }
    )
    objective = walking.walking_objective(nominal)
    path = run / SWEEP
    done = [] if args.overwrite else read_done(path)
    finished = {float(r["cell_speed_m_s"]) for r in done}
    out: list[dict] = list(done)
    manifest.add(run, [SWEEP])
    for center, members in cells.items():
        if center in finished:
            continue
        for tried, r in enumerate(members[: args.tries], 1):
            check = verify(objective, sp, points[r["cell"]])
            if check["converged"]:
                break
        got = row(center, r, tried, check)
        out = sorted([*out, got], key=lambda x: float(x["cell_speed_m_s"]))
        runs.write_csv(path, COLUMNS, out)
        verdict = "verified" if got["passed"] else "none verified"
        print(f"{center:.2f} m/s: {verdict} (cell {r['cell']}, {tried} tried)", file=sys.stderr)
    print(f"sweep written to {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
