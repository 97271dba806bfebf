"""`python -m walkopt.evaluate [--config F] [--params P.json | --map MAP.csv --cell N] [--json]
[--trace T.npz]`.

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
import sys
import tempfile
from pathlib import Path

import numpy as np

from walkopt import cli, files
from walkopt import config as config_mod

PROG = "walkopt.evaluate"


def _parser() -> argparse.ArgumentParser:
    ap = cli.Parser(
        prog=f"python -m {PROG}",
        description="One rollout of the walking model: its metrics, and optionally its trace.",
    )
    ap.add_argument(
        "--config", type=cli.path, help="YAML config (subject, simulation); default: built-in"
    )
    ap.add_argument(
        "--params", type=cli.path, help="parameter file (JSON); default: the walking default set"
    )
    ap.add_argument("--map", type=cli.path, help="a discovery run's map.csv (with --cell)")
    ap.add_argument("--cell", type=int, help="the map's cell to evaluate (its cell column)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--trace", type=cli.path, help="write the rollout's trace to this .npz file")
    return ap


def _unwritable(path: Path) -> str | None:
    """Why a file cannot be written at `path` (tried before the rollout), or None."""
    folder = path.parent
    if path.is_dir():
        return "it is a folder"
    if not folder.exists():
        return f"folder {folder} does not exist"
    if not folder.is_dir():
        return f"{folder} is not a folder"
    try:  # the only sure test: a file made and removed where the trace goes
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".walkopt-probe-"):
            pass
    except OSError as e:
        return f"cannot create a file in {folder} ({e.strerror})"
    return None


SCORED = (
    ("walked", "", "completed the gait cycles (simulation.gait_cycles) without falling"),
    ("cost", "", "the search's cost (eq. 6-8): c_mt plus any band penalty, 10 / (D + N) if not"),
    ("mechanical_cost_of_transport", "", "c_mt = W+ / (m g D) of a walker (Table I); - if not"),
    ("cost_of_transport", "", "W+ / (m g D) over the distance covered, walker or not"),
    ("positive_work_J", "J", "W+: the muscles' CE positive work, both legs"),
    ("distance_m", "m", "D: distance walked"),
    ("steps", "", "N: heel strikes"),
    ("gait_cycles", "", "right-leg gait cycles completed"),
    ("mean_speed_m_s", "m/s", "D / time of a walker's gait cycles"),
    ("sim_time_s", "s", "simulated time (to the last cycle's end for a walker)"),
    ("fell", "", "the body fell"),
    ("fall_time_s", "s", "when it fell"),
    ("ankle_pd_work_J", "J", "the swing ankle PD's work (booked, not in the cost)"),
    ("joint_limit_work_J", "J", "the joint stops' work (booked, not in the cost)"),
    ("knee_stop_impulse_Nms", "N·m·s", "integral of |knee stop torque| in stance, both legs"),
    ("knee_units_impulse_Nms", "N·m·s", "the same of the knee clutch units, sum of |torque|"),
    ("knee_stop_share", "", "stop / (stop + units) of those two impulses"),
    ("knee_peak_pct", "%", "stance knee flexion peak after heel strike, % of the cycle, mean"),
    ("knee_peak_deg", "deg", "stance knee flexion peak (first 40 % of the cycle), mean"),
    ("hip_swing_peak_deg", "deg", "swing hip flexion peak (after 60 % of the cycle), mean"),
    ("thigh_swing_peak_deg", "deg", "swing thigh peak from the vertical (the same window), mean"),
)
"""The scored rollout: the cost's gait cycles, from the worst start speed of the config."""
TRACED = (
    ("trace_gait_cycles", "", "gait cycles of the traced rollout (run past the cost's horizon)"),
    ("trace_fell", "", "the traced rollout fell"),
    ("speed", "m/s", "mean speed over the trace's steady cycles (the first 2 skipped)"),
    ("stride_time", "s", "stride time, steady cycles"),
    ("step_time", "s", "step time, steady cycles"),
    ("step_length", "m", "step length, steady cycles"),
    ("cadence", "steps/min", "cadence, steady cycles"),
    ("n_cycles", "", "steady right-leg cycles averaged"),
)
"""The traced rollout: from the nominal start, 3 gait cycles past the cost's horizon."""


def _value(v: object) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if v is None:
        return "-"
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _text(m: dict) -> str:
    """The metrics as tables: the scored rollout, the traced one, and the energy ledger."""
    lines = []
    for title, rows in (
        ("scored rollout (the cost's gait cycles, from the worst start speed)", SCORED),
        ("traced rollout (nominal start, past the cost's horizon)", TRACED),
    ):
        lines.append(title)
        for key, unit, meaning in rows:
            if key in m:
                lines.append(f"  {key:<30}{_value(m[key]):>10} {unit:<9} {meaning}")
    if "gait_metrics" in m:  # why the steady-cycle metrics are missing
        lines.append(f"  steady cycles: {m['gait_metrics']}")
    energy = m.get("energy", {})
    lines.append("energy ledger (J, whole scored rollout; walkopt.model.ledger)")
    scalars = {k: v for k, v in energy.items() if not isinstance(v, dict)}
    for key, v in scalars.items():
        lines.append(f"  {key:<30}{_value(v):>10}")
    tables = {k: v for k, v in energy.items() if isinstance(v, dict)}
    for names in dict.fromkeys(tuple(v) for v in tables.values()):
        lines.append("  " + " " * 30 + "".join(f"{n:>11}" for n in names))
        for key, v in tables.items():
            if tuple(v) == names:
                lines.append(f"  {key:<30}" + "".join(f"{_value(x):>11}" for x in v.values()))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code."""
    try:
        args = _parser().parse_args(argv)
        if (args.map is None) != (args.cell is None):
            raise cli.UsageError("--map and --cell go together")
        if args.map is not None and args.params is not None:
            raise cli.UsageError("use either --params or --map with --cell")
    except cli.UsageError as e:
        return cli.fail(PROG, str(e))
    from walkopt.model import params  # imports jax; its errors are known before any rollout

    try:
        cfg = config_mod.load_config(args.config) if args.config else config_mod.parse_config({})
        sp = params.space(cfg.control.hip)
        physical = (
            params.from_map(args.map, args.cell, sp)
            if args.map is not None
            else params.load_json(args.params, sp)
            if args.params
            else sp.defaults()
        )
    except (config_mod.ConfigError, params.ParamsError) as e:
        return cli.fail(PROG, str(e))
    problem = _unwritable(args.trace) if args.trace is not None else None
    if problem:
        return cli.fail(PROG, f"cannot write trace {args.trace}: {problem}")

    from walkopt.walking import objective as walking

    # the point evaluated is `physical`: the config's ga.start is not read
    obj = walking.walking_objective(cfg.last_stage().with_start("literature"))
    x = np.asarray(sp.to_normalized(physical), np.float32)
    m = obj.describe(x)
    print(json.dumps(m) if args.json else _text(m))
    if args.trace is not None:
        try:
            files.write_npz(args.trace, obj.trace(x))
        except OSError as e:
            return cli.fail(PROG, f"cannot write trace {args.trace}: {e.strerror}")
        if not args.json:
            print(f"trace written to {args.trace}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
