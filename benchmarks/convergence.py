"""Does a walker's gait exist at more than one time step? Each walker at dt and dt / 2.

For each parameter file this rolls out the nominal start with the config's time step and with half
of it, and reports: whether each walks its gait cycles, Table I values over the steady cycles
(speed, stride time, step length) and the mechanical cost of transport, their relative change, the
energy ledger's residual at both steps, and the stance knee's loading-response flexion peak and
midstance minimum (right leg, mean over the steady cycles) beside Winter's.

    python benchmarks/convergence.py A.json [B.json ...] [--config CFG] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from walkers import add_inputs, read_inputs

from walkopt import config, io
from walkopt.model import params

TABLE1 = ("speed", "stride_time", "step_length", "mechanical_cost_of_transport")


def stance_knee(trace: dict) -> dict[str, float]:
    """Knee flexion peak in 0-25 % and minimum in 20-50 % of the mean right-leg cycle (deg)."""
    from walkopt.analysis import gait

    knee = gait.joint_curves(trace)["angle_deg"][0][:, 1]
    return {
        "peak_loading_deg": float(knee[:26].max()),
        "min_midstance_deg": float(knee[20:51].min()),
    }


def one(cfg: config.Config, p: np.ndarray) -> dict:
    """Metrics, Table I, ledger residual and stance knee of one walker under cfg."""
    from walkopt.opt import walking

    obj = walking.walking_objective(cfg)
    x = np.asarray(params.to_normalized(p), np.float32)
    m = obj.describe(x)
    out = {k: m.get(k) for k in ("walked", "steps", "gait_cycles", "cost", *TABLE1)}
    out["residual_J"] = m["energy"]["residual_J"]
    out["ce_positive_J"] = sum(m["energy"]["ce_positive_J"].values())
    try:
        out["stance_knee"] = stance_knee(obj.trace(x))
    except ValueError as e:
        out["stance_knee"] = f"not available: {e}"
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_inputs(ap)
    ap.add_argument("--json", type=Path, help="also write the results here")
    args = ap.parse_args()
    cfg, sets = read_inputs(args, "convergence")
    dt = cfg.simulation.timestep_s
    half = cfg.model_copy(
        update={"simulation": cfg.simulation.model_copy(update={"timestep_s": dt / 2})}
    )
    results = {}
    for path, p in zip(args.files, sets, strict=True):
        a, b = one(cfg, p), one(half, p)
        change = {
            k: (b[k] - a[k]) / a[k] if a.get(k) and b.get(k) is not None else None for k in TABLE1
        }
        results[str(path)] = {"dt": {"s": dt, **a}, "dt/2": {"s": dt / 2, **b}, "change": change}
        print(json.dumps({str(path): results[str(path)]}, indent=1))
    results["winter_stance_knee"] = {"peak_loading_deg": "15-20", "min_midstance_deg": "3-8"}
    if args.json:
        io.write_json(args.json, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
