"""How robust are walkers? Each parameter file from a band of start speeds, all in one batch.

A walker found by scoring one rollout can sit on the edge of falling: float32 roundoff of another
batch layout, or a 1 % slower start, decides whether it completes its gait cycles. This rolls out
each parameter file from `--starts` start-speed factors evenly spaced in [1 - band, 1 + band]
(the start state's velocities scaled, as `simulation.start_speed_factors`) and reports, per file,
the fraction of starts that walk the configured gait cycles and the median and spread of the
cost. All files share one batch, so they are compared in the same compiled program. The joint
stops are the config's (`simulation.knee_stop_deg`, `simulation.stop_stiffness_nm_per_deg`): the
same walkers with other stops are a config that sets them.

    python benchmarks/robustness.py A.json B.json [--config CFG] [--starts 21] [--band 0.05]
        [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from walkers import add_inputs, read_inputs


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_inputs(ap)
    ap.add_argument("--starts", type=int, default=21, help="start speeds per file (odd: has 1.0)")
    ap.add_argument("--band", type=float, default=0.05, help="start speeds span 1 +/- band")
    ap.add_argument("--json", type=Path, help="also write the results here")
    args = ap.parse_args()
    cfg, sets = read_inputs(args, "robustness")

    # imports jax: after the input is known to be good
    from walkopt.walking import batch

    runner = batch.batch_runner(cfg)
    factors = np.linspace(1.0 - args.band, 1.0 + args.band, args.starts, dtype=np.float32)
    if args.starts == 1:  # the nominal start alone
        factors = np.ones(1, np.float32)
    nominal = int(np.argmin(np.abs(factors - 1.0)))
    p = np.repeat(np.asarray(sets, np.float32), args.starts, 0)
    _, m = runner.run(p, speed=np.tile(factors, len(sets)))
    results = []
    for i, path in enumerate(args.files):
        rows = slice(i * args.starts, (i + 1) * args.starts)
        walked, cost = m["walked"][rows], m["cost"][rows]
        c_mt, speed = m["cost_of_transport"][rows][walked], m["mean_speed_m_s"][rows][walked]
        results.append(
            {
                "file": str(path),
                "fraction_walking": float(walked.mean()),
                "cost_median": float(np.median(cost)),
                "c_mt_walking_median": float(np.median(c_mt)) if walked.any() else None,
                "speed_walking_median": float(np.median(speed)) if walked.any() else None,
                "cost_at_1": float(cost[nominal]),
                "walked_at_1": bool(walked[nominal]),
                "walked_by_start": [bool(w) for w in walked],
                "steps_by_start": [int(n) for n in m["steps"][rows]],
            }
        )
    print(f"{args.starts} start speeds in [{factors[0]:.3f}, {factors[-1]:.3f}]")
    for r in results:
        walking = r["c_mt_walking_median"]
        of_walkers = (
            "-" if walking is None else f"{walking:.4g} at {r['speed_walking_median']:.3g} m/s"
        )
        print(
            f"{r['file']}: {100 * r['fraction_walking']:.0f} % walk, median cost "
            f"{r['cost_median']:.4g}, median c_mt of the walking starts {of_walkers}, "
            f"at 1.0: {r['cost_at_1']:.4g}, fewest steps {min(r['steps_by_start'])}"
        )
    if args.json:
        args.json.write_text(
            json.dumps(
                {
                    "factors": factors.tolist(),
                    "knee_stop_deg": cfg.simulation.knee_stop_deg,
                    "stop_stiffness_nm_per_deg": cfg.simulation.stop_stiffness_nm_per_deg,
                    "results": results,
                },
                indent=2,
            )
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
