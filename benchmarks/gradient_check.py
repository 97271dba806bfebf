"""How well `jax.grad` of the mechanical cost of transport agrees with finite differences, by horizon.

    python benchmarks/gradient_check.py [--params FILE.json] [--horizons 0.025 0.5 1.4 14]
                                         [--h 1e-5] [--json PATH]

For each horizon (simulated seconds) the script computes, in float64, the gradient of
c_mt = W+ / (m g D) at the horizon with respect to the 19 normalized parameters, and the central
difference (f(x + h e_i) - f(x - h e_i)) / 2h for every parameter. It prints, per horizon, the
median and worst relative error over the parameters whose difference is not negligible, the cosine
between the two vectors and both norms. Gait events (heel strike, toe off, ...) are discrete: once
a horizon contains events that move with the parameters, the cost is piecewise smooth and the
pathwise gradient describes only the piece the walker is on, so agreement degrades with the horizon.
"""

from __future__ import annotations

import argparse
import json
import time

import jax
import jax.numpy as jnp
import numpy as np

jax.config.update("jax_enable_x64", True)

from walkopt.model import cost, params, sim  # x64 must be on before the model is built


def check(s: sim.Simulator, x0: np.ndarray, seconds: float, h: float) -> dict:
    """Gradient vs central differences of c_mt at one horizon."""
    n = round(seconds / s.cfg.dt)

    def c_mt(x: jax.Array) -> jax.Array:
        m = sim.rollout(s, params.Params.from_vector(params.to_physical(x)), n, remat=True).metrics
        return cost.cost_of_transport(m.work_ce, s.cfg.mass, m.distance)

    x = jnp.asarray(x0, jnp.float64)
    t = time.perf_counter()
    g = np.asarray(jax.jit(jax.grad(c_mt))(x))
    t_grad = time.perf_counter() - t
    f = jax.jit(jax.vmap(c_mt))
    eye = h * np.eye(len(x0))
    fd = (np.asarray(f(x + eye)) - np.asarray(f(x - eye))) / (2 * h)
    scale = np.abs(fd).max()
    sig = np.abs(fd) > 1e-3 * scale
    rel = np.abs(g - fd)[sig] / np.abs(fd)[sig]
    return {
        "seconds": seconds,
        "steps": n,
        "cost": float(c_mt(x)),
        "grad_norm": float(np.linalg.norm(g)),
        "fd_norm": float(np.linalg.norm(fd)),
        "cosine": float(g @ fd / (np.linalg.norm(g) * np.linalg.norm(fd))),
        "median_rel_error": float(np.median(rel)),
        "max_rel_error": float(rel.max()),
        "parameters_compared": int(sig.sum()),
        "grad_s": t_grad,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--params", help="parameter file (JSON); default: the literature set")
    ap.add_argument("--horizons", type=float, nargs="+", default=[0.025, 0.5, 1.4, 14.0])
    ap.add_argument("--h", type=float, default=1e-5, help="difference step in the normalized box")
    ap.add_argument("--json", help="write the results here")
    args = ap.parse_args()
    physical = params.load_json(args.params) if args.params else params.literature()
    x0 = np.asarray(params.to_normalized(physical))
    s = sim.build(sim.SimConfig(time_limit=max(args.horizons)))
    rows = [check(s, x0, t, args.h) for t in args.horizons]
    print("| horizon s | steps | c_mt | |grad| | |FD| | cosine | median rel err | max rel err |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['seconds']:g} | {r['steps']} | {r['cost']:.4g} | {r['grad_norm']:.3g} | "
            f"{r['fd_norm']:.3g} | {r['cosine']:.3f} | {r['median_rel_error']:.2g} | "
            f"{r['max_rel_error']:.2g} |"
        )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=2)


if __name__ == "__main__":
    main()
