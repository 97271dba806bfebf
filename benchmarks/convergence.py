"""Does a walker's gait exist at more than one time step? Each walker at dt and dt / 2.

For each parameter file this rolls out the nominal start with the config's time step and with half
of it (`walkopt.walking.half_step`, the check of the final pick), and reports: whether each walks
its gait cycles, Table I values over the steady cycles (speed, stride time, step length) and the
mechanical cost of transport, their relative change and whether it converged (every change within
`pick.half_timestep_tolerance`), the energy ledger's residual at both steps, and the stance knee's
loading-response flexion peak and midstance minimum (right leg, mean over the steady cycles) beside
Winter's.

    python benchmarks/convergence.py A.json [B.json ...] [--config CFG] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from walkers import add_inputs, read_inputs

from walkopt import files
from walkopt.model import params


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_inputs(ap)
    ap.add_argument("--json", type=Path, help="also write the results here")
    args = ap.parse_args()
    cfg, sets = read_inputs(args, "convergence")
    from walkopt.walking import half_step
    from walkopt.walking import objective as walking

    dt = cfg.simulation.timestep_s
    objectives = (
        walking.walking_objective(cfg),
        walking.walking_objective(cfg.half_timestep()),
    )
    tolerance = cfg.pick.half_timestep_tolerance
    results = {}
    for path, p in zip(args.files, sets, strict=True):
        x = np.asarray(params.space(cfg.control.hip).to_normalized(p), np.float32)
        a, b = (half_step.table(obj, x) for obj in objectives)
        results[str(path)] = {
            "dt": {"s": dt, **a},
            "dt/2": {"s": dt / 2, **b},
            **half_step.compare(a, b, tolerance),
        }
        print(json.dumps({str(path): results[str(path)]}, indent=1))
    results["winter_stance_knee"] = {"peak_loading_deg": "15-20", "min_midstance_deg": "3-8"}
    if args.json:
        files.write_json(args.json, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
