"""Steps per second of two source trees of walkopt, in alternating subprocesses on one machine.

    python benchmarks/step_ab.py BEFORE_SRC AFTER_SRC [--rounds 5] [--population 256]
        [--seconds 1] [--repeats 3] [--json OUT]

Each round runs one process per tree (the order alternates between rounds): it builds the
simulator at 0.5 ms, compiles a rollout of `--population` copies of the shipped walker
(`examples/default_run`, perturbed by 0.5 % per parameter with a fixed seed), split over one host
device per core, and times `--repeats` calls (median). The figure is population x steps / time;
the ratio after / before is quoted per round and of the medians. The machine's speed drifts
between rounds, so only ratios measured in one run compare.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
WALKER = ROOT / "examples" / "default_run" / "best_params.json"

TIMED = """
import json, sys
import jax, jax.numpy as jnp, numpy as np
from rollouts_timing import compile_timed, median_time
from walkopt.model import params, sim
from walkopt.model.simconfig import SimConfig
from walkopt.opt.sharding import population_sharding
population, seconds, repeats, walker = int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
phys = np.tile(np.asarray(params.load_json(walker), np.float32), (population, 1))
phys *= 1.0 + 0.005 * np.random.default_rng(0).standard_normal(phys.shape).astype(np.float32)
batch = jax.device_put(jnp.asarray(phys), population_sharding(population))
s = sim.build(SimConfig(dt=0.0005))
n = round(seconds / s.cfg.dt)
run = compile_timed(jax.vmap(lambda q: sim.rollout(s, params.Params.from_vector(q), n)), batch)[0]
qpos = np.asarray(jax.block_until_ready(run(batch)).data.qpos)
print(json.dumps({"steps_per_s": population * n / median_time(lambda: run(batch), repeats),
                  "finite": bool(np.isfinite(qpos).all()), "x_mean": float(np.nanmean(qpos[:, 0]))}))
"""


def measure(src: Path, args: argparse.Namespace) -> dict:
    """One process of `src`: its steps/s, whether every walker stayed finite, mean end position."""
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(src), str(ROOT / "benchmarks")]),  # rollouts_timing
        "XLA_FLAGS": f"--xla_force_host_platform_device_count={os.cpu_count() or 1}",
    }
    argv = [str(args.population), str(args.seconds), str(args.repeats), str(WALKER)]
    done = subprocess.run(
        [sys.executable, "-c", TIMED, *argv], env=env, capture_output=True, text=True, check=True
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("before", type=Path, help="the `src` folder of the code before")
    ap.add_argument("after", type=Path, help="the `src` folder of the code after")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--population", type=int, default=256)
    ap.add_argument("--seconds", type=float, default=1.0, help="simulated time per rollout")
    ap.add_argument("--repeats", type=int, default=3, help="timed calls per process (median)")
    ap.add_argument("--json", type=Path, help="also write the results as JSON")
    args = ap.parse_args()
    rows = []
    for r in range(args.rounds):
        order = ("before", "after") if r % 2 == 0 else ("after", "before")
        row = {name: measure(getattr(args, name), args) for name in order}
        row["ratio"] = row["after"]["steps_per_s"] / row["before"]["steps_per_s"]
        rows.append(row)
        print(
            f"round {r}: before {row['before']['steps_per_s']:.3g} steps/s, "
            f"after {row['after']['steps_per_s']:.3g}, after / before {row['ratio']:.3f}",
            flush=True,
        )
    median = {
        k: statistics.median(row[k]["steps_per_s"] for row in rows) for k in ("before", "after")
    }
    result = {
        "population": args.population,
        "seconds": args.seconds,
        "repeats": args.repeats,
        "rounds": rows,
        "median_steps_per_s": median,
        "ratio_of_medians": median["after"] / median["before"],
        "median_ratio": statistics.median(row["ratio"] for row in rows),
        "after_faster_rounds": sum(row["ratio"] > 1.0 for row in rows),
    }
    print(
        f"median: before {median['before']:.3g}, after {median['after']:.3g} steps/s; "
        f"ratio of medians {result['ratio_of_medians']:.3f}, "
        f"after faster in {result['after_faster_rounds']} of {args.rounds} rounds"
    )
    if args.json:
        args.json.write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
