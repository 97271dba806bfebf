"""How coarse a time step keeps a walker's gait: each walker at each time step, from the nominal
start, its gait cycles, c_mt, mean speed and ledger residual, and the change against a reference
step; also the rollouts' wall time per step (one batch of all walkers per time step).

    python benchmarks/timestep_sweep.py A.json [B.json ...] [--steps-ms 0.25 0.5 1 ...]
        [--reference-ms 0.5] [--config CFG] [--json OUT]

The time steps may exceed `simulation.timestep_s`'s bound: this is the measurement the bound
comes from.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from walkers import add_inputs, read_inputs

from walkopt import files
from walkopt.config import Config
from walkopt.model import params

COLUMNS = ("cycles", "c_mt", "speed", "residual")


def at_timestep(cfg: Config, dt: float) -> Config:
    """`cfg` at time step `dt` (unvalidated: the sweep goes past the config's bound)."""
    return cfg.model_copy(
        update={"simulation": cfg.simulation.model_copy(update={"timestep_s": dt})}
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_inputs(ap)
    ap.add_argument("--steps-ms", type=float, nargs="+", default=[0.25, 0.5, 0.75, 1.0, 1.5, 2.0])
    ap.add_argument("--reference-ms", type=float, default=0.5)
    ap.add_argument("--json", type=Path, help="also write the results here")
    args = ap.parse_args()
    cfg, sets = read_inputs(args, "timestep_sweep")
    cfg = cfg.model_copy(
        update={"simulation": cfg.simulation.model_copy(update={"start_speed_factors": (1.0,)})}
    )
    from walkopt.walking import objective as walking

    sp = params.space(cfg.control.hip)
    x = np.stack([np.asarray(sp.to_normalized(p), np.float32) for p in sets])
    # a single walker is run twice: the objective keeps a lone walker's latest run, so its second
    # (timed) call would return the first's metrics without running
    x = x if len(x) > 1 else np.repeat(x, 2, axis=0)
    rows: dict[float, dict] = {}
    for ms in sorted(set(args.steps_ms) | {args.reference_ms}):
        objective = walking.walking_objective(at_timestep(cfg, ms * 1e-3))
        objective.evaluate(x)  # compile
        started = time.perf_counter()
        m = {k: np.asarray(v) for k, v in objective.evaluate(x).items()}
        wall = time.perf_counter() - started
        rows[ms] = {
            "wall_s": wall,
            "cycles": m["gait_cycles"].tolist(),
            "walked": m["walked"].tolist(),
            "c_mt": m["cost_of_transport"].tolist(),
            "speed": m["mean_speed_m_s"].tolist(),
            "residual": (m["energy/residual_J"] / m["energy/ce_positive_J"].sum(-1)).tolist(),
        }
        print(f"{ms:g} ms: {wall:.1f} s for {len(x)} rollouts", file=sys.stderr)
    ref = rows[args.reference_ms]
    results = {"reference_ms": args.reference_ms, "walkers": {}}
    for i, path in enumerate(args.files):
        table = {}
        for ms, row in rows.items():
            entry = {k: row[k][i] for k in (*COLUMNS, "walked")}
            for k in ("c_mt", "speed"):
                entry[f"{k}_change"] = row[k][i] / ref[k][i] - 1.0
            table[f"{ms:g}"] = entry
        results["walkers"][str(path)] = table
    results["wall_s"] = {f"{ms:g}": row["wall_s"] for ms, row in rows.items()}
    print(json.dumps(files.jsonable(results), indent=1))
    if args.json:
        files.write_json(args.json, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
