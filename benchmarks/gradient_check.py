"""How well `jax.grad` of the mechanical cost of transport agrees with finite differences, by horizon.

    python benchmarks/gradient_check.py [--params FILE.json] [--horizons 0.025 0.5 1.4 14]
                                         [--h 1e-5 3e-3 1e-2 3e-2] [--event-timing] [--json PATH]

For each horizon (simulated seconds) the script computes, in float64, the gradient of
c_mt = W+ / (m g D) at the horizon with respect to the 19 normalized parameters, and the central
difference (f(x + h e_i) - f(x - h e_i)) / 2h for every parameter and every step h. It prints, per
horizon and h, the cosine between the gradient and the differences, the median and worst relative
error over the parameters whose difference is not negligible, and both norms. Gait events (heel
strike, toe off, ...) happen at whole time steps: a tiny h (1e-5) leaves them where they are, so
its difference is the derivative of the piece the walker is on, which is what the pathwise
gradient computes; a wider h moves them by several steps, so its difference is the slope of the
cost across those pieces, the trend an optimizer follows. With --event-timing the gradient is also
computed with `SimConfig.event_timing` (the events' timing carried into the derivative,
`walkopt.model.timing`) and compared the same way.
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


def _c_mt(s: sim.Simulator, n: int):
    """c_mt after n steps as a function of the normalized parameters."""

    def c_mt(x: jax.Array) -> jax.Array:
        m = sim.rollout(s, params.Params.from_vector(params.to_physical(x)), n, remat=True).metrics
        return cost.cost_of_transport(m.work_ce, s.cfg.mass, m.distance)

    return c_mt


def compare(g: np.ndarray, fd: np.ndarray) -> dict:
    """Cosine, norms and relative errors of a gradient against a finite difference."""
    scale = np.abs(fd).max()
    sig = np.abs(fd) > 1e-3 * scale
    rel = np.abs(g - fd)[sig] / np.abs(fd)[sig]
    return {
        "grad_norm": float(np.linalg.norm(g)),
        "fd_norm": float(np.linalg.norm(fd)),
        "cosine": float(g @ fd / (np.linalg.norm(g) * np.linalg.norm(fd))),
        "median_rel_error": float(np.median(rel)),
        "max_rel_error": float(rel.max()),
        "parameters_compared": int(sig.sum()),
    }


def check(
    sims: dict[str, sim.Simulator], x0: np.ndarray, seconds: float, steps: list[float]
) -> dict:
    """Gradients (one per simulator) vs central differences of c_mt at one horizon."""
    first = next(iter(sims.values()))
    n = round(seconds / first.cfg.dt)
    f = _c_mt(first, n)
    x = jnp.asarray(x0, jnp.float64)
    grads, grad_s = {}, {}
    for name, s in sims.items():
        t = time.perf_counter()
        grads[name] = np.asarray(jax.jit(jax.grad(_c_mt(s, n)))(x))
        grad_s[name] = time.perf_counter() - t
    fv = jax.jit(jax.vmap(f))
    rows = []
    for h in steps:
        eye = h * np.eye(len(x0))
        fd = (np.asarray(fv(x + eye)) - np.asarray(fv(x - eye))) / (2 * h)
        for name, g in grads.items():
            rows.append({"gradient": name, "h": h, **compare(g, fd)})
    return {
        "seconds": seconds,
        "steps": n,
        "cost": float(jax.jit(f)(x)),
        "grad_s": grad_s,
        "comparisons": rows,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--params", help="parameter file (JSON); default: the literature set")
    ap.add_argument("--horizons", type=float, nargs="+", default=[0.025, 0.5, 1.4, 14.0])
    ap.add_argument(
        "--h", type=float, nargs="+", default=[1e-5], help="difference steps in the normalized box"
    )
    ap.add_argument(
        "--event-timing", action="store_true", help="also the gradient with the events' timing"
    )
    ap.add_argument("--json", help="write the results here")
    args = ap.parse_args()
    physical = params.load_json(args.params) if args.params else params.literature()
    x0 = np.asarray(params.to_normalized(physical))
    cfg = sim.SimConfig(time_limit=max(args.horizons))
    sims = {"pathwise": sim.build(cfg)}
    if args.event_timing:
        sims["event timing"] = sim.build(
            sim.SimConfig(time_limit=cfg.time_limit, event_timing=True)
        )
    rows = []
    print("| horizon s | steps | c_mt | gradient | h | |grad| | |FD| | cosine | median rel err |")
    print("|---|---|---|---|---|---|---|---|---|")
    for t in args.horizons:
        r = check(sims, x0, t, args.h)
        rows.append(r)
        for c in r["comparisons"]:
            print(
                f"| {r['seconds']:g} | {r['steps']} | {r['cost']:.4g} | {c['gradient']} | "
                f"{c['h']:g} | {c['grad_norm']:.3g} | {c['fd_norm']:.3g} | {c['cosine']:.3f} | "
                f"{c['median_rel_error']:.2g} |",
                flush=True,
            )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=2)


if __name__ == "__main__":
    main()
