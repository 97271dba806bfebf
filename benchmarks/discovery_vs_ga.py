"""The archive against the plain GA on the same budget, from the literature set.

    python benchmarks/discovery_vs_ga.py --seeds 0 1 2 \
        --maps benchmarks/results/discovery_job_seed{seed}_map.csv \
        --json benchmarks/results/discovery_vs_ga.json

Both arms search at the settings of the default job's `discover` stage (3 gait cycles at 1 ms, the
paper's cost without a band, the initial population of `discovery.batch` around the literature set
with `init_std`) for the same rollouts: MAP-Elites, `discovery.batch` per generation for
`discovery.generations`, against SAMR_GA with a population of `discovery.batch` for as many
generations (mutation std `iso_std`). The archive arm is that stage itself: its map.csv of the
given seed (`--maps`; the stage is deterministic, so the default job's map at that seed), or run
here without `--maps`. Each arm then hands on up to 256 points (the archive's cells; the GA's best
distinct points), and both sets get one test: 10 gait cycles at 1 ms from the nominal start. The
table counts the 10-cycle walkers, their distinct 0.1 m/s speed columns and span, and the best c_mt
among those at human speed (1.1-1.4 m/s).
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

import jax
import numpy as np

from walkopt.config import load_config
from walkopt.model import params
from walkopt.opt import discovery, ga
from walkopt.walking import objective as walking

ROOT = Path(__file__).resolve().parents[1]
HANDED_ON = 256  # points each arm hands on (the 10-cycle map's `discovery.starts`)
HUMAN = (1.1, 1.4)  # m/s


def archive_points(cfg, seed: int, maps: str | None) -> tuple[np.ndarray, float]:
    """The archive arm's cells (normalized) and its wall seconds (0 when read from a map.csv)."""
    if maps:
        path = Path(maps.format(seed=seed))
        with path.open(newline="") as f:
            rows = list(csv.DictReader(f))[:HANDED_ON]
        x = [params.to_normalized(params.from_map_row(r, path)) for r in rows]
        return np.asarray(x, np.float32), 0.0
    d = cfg.discovery.model_copy(update={"seed": seed})
    cfg = cfg.model_copy(update={"discovery": d})
    objective = walking.walking_objective(cfg)
    start = time.perf_counter()
    state = discovery.init(objective, cfg, objective.x0[None])
    for _ in range(d.generations):
        state, _ = discovery.generation(objective, cfg, state)
    xs = [c.x for c in discovery.result(state, HANDED_ON, "map")]
    return np.asarray(xs, np.float32), time.perf_counter() - start


def ga_points(cfg, seed: int) -> tuple[np.ndarray, float, dict]:
    """The GA arm's best distinct points, its wall seconds and its last generation's numbers."""
    d = cfg.discovery
    g = cfg.ga.model_copy(
        update={
            "algorithm": "SAMR_GA",
            "population": d.batch,
            "generations": d.generations,
            "init_std": d.init_std,
            "mutation_std": d.iso_std,
            "seed": seed,
        }
    )
    objective = walking.walking_objective(cfg)
    start = time.perf_counter()
    state = ga.init(jax.random.PRNGKey(seed), objective, g)
    info = {}
    for _ in range(g.generations):
        state, info = ga.generation(state, objective.evaluate)
    xs, _ = ga.top_candidates(state, HANDED_ON)
    last = {"frac_walked": float(info["frac_walked"]), "best_cost": float(state.best_cost)}
    return np.asarray(xs, np.float32), time.perf_counter() - start, last


def ten_cycles(test, x: np.ndarray) -> dict:
    """The 10-cycle test of handed-on points: walkers, speed columns and span, best human c_mt."""
    m = {k: np.asarray(v) for k, v in test.evaluate(x).items()}
    walked = m["walked"].astype(bool)
    speed, c_mt = m["mean_speed_m_s"][walked], m["cost_of_transport"][walked]
    human = (speed >= HUMAN[0]) & (speed <= HUMAN[1])
    return {
        "handed_on": len(x),
        "walkers": int(walked.sum()),
        "speed_columns": int(np.unique(np.floor(speed / 0.1)).size),
        "speed_span_m_s": float(speed.max() - speed.min()) if speed.size else 0.0,
        "human_speed_walkers": int(human.sum()),
        "best_c_mt_human_speed": float(c_mt[human].min()) if human.any() else None,
        "best_c_mt": float(c_mt.min()) if c_mt.size else None,
    }


def main() -> None:
    """Run both arms for each seed, print a markdown table, optionally write JSON."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "default.yaml"))
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--maps", help="the archive arm's map.csv per seed, with {seed} in the path")
    ap.add_argument("--json", help="write the rows to this file")
    args = ap.parse_args()
    stages = dict(load_config(args.config).stage_configs())
    cfg = stages["discover"]
    ten = stages["map"].model_copy(update={"cost": cfg.cost})  # 10 cycles at 1 ms, no band
    test = walking.walking_objective(ten)
    rows = []
    for seed in args.seeds:
        x, wall = archive_points(cfg, seed, args.maps)
        rows.append({"seed": seed, "arm": "MAP-Elites", "wall_s": wall, **ten_cycles(test, x)})
        x, wall, last = ga_points(cfg, seed)
        rows.append({"seed": seed, "arm": "SAMR_GA", "wall_s": wall, **last, **ten_cycles(test, x)})
        print(json.dumps(rows[-2]), json.dumps(rows[-1]), sep="\n", flush=True)
    keys = [k for k in rows[0] if k not in ("seed", "arm")]
    print("| seed | arm | " + " | ".join(keys) + " |")
    print("|---" * (len(keys) + 2) + "|")
    for r in rows:
        print(f"| {r['seed']} | {r['arm']} | " + " | ".join(str(r.get(k)) for k in keys) + " |")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
