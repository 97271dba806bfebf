"""How an error-controlled step would choose its step size over a gait cycle, alone and in a
lockstep batch: step-doubling local errors along a fine reference trajectory of each walker.

    python benchmarks/step_error.py A.json [B.json ...] [--reference-ms 0.25] [--every-ms 2]
        [--steps-ms 0.5 1 2 4] [--config CFG] [--json OUT]

Each walker is rolled out from the nominal start at the reference step; over two steady gait
cycles (from the first right heel strike after --warmup-s) a state is kept every --every-ms. From
each kept state, one step of h and two steps of h/2 are taken (the model's own `sim.step`, in
float64 so that round-off stays far below the errors measured) and e(h) = 2 |y_h - y_h/2,h/2| on
qpos and qvel is the local error of the step of h (for a first-order method e(h) ~ C h^2, and the
two half steps err by half of it). Components are weighted by their RMS error of the fixed 0.5 ms
step; the norm is the weighted maximum over the 18 components. A controller with the tolerance of
a fixed step (the mean or 95th percentile of that step's norm) takes at each state the largest h
whose norm, and that of every smaller tested h, stays within it (log-log interpolation between
tested steps; h^2 extrapolation below the smallest; capped at the largest).

The delay buffers (`control.Delay`, round(delay/dt) samples) and the step counter depend on dt,
so a state of the reference cannot be stepped at h directly. It is rebuilt: each buffer gets
round(delay/h) slots holding the reference's history, linearly interpolated, at the times the next
steps of h read it (t - delay + j h), and the counter restarts at 0. So over the one or two steps
measured every read returns the signal exactly `delay` earlier, for every h: the error measured is
the integrator's, not the rounding of a delay to the step (which a variable step would have to
solve by interpolating its history anyway). The rest of the state (body, ground anchors, gait
memory, clutches, fibres, activations) carries over unchanged; the gait memory's knee velocity of
the previous step is the reference's (dt_ref back), which only moves a knee-velocity event
(MAXFLEX, MAXEXT) by up to one step. Event timing memory (`model.timing`) is off in these configs.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from walkers import add_inputs, read_inputs

from walkopt import files
from walkopt.model import contact, control, muscle, params, sim
from walkopt.model.state import Simulator, State
from walkopt.walking import settings

MEMBERS = (1, 16, 256)  # lockstep batch sizes
DRAWS = 4000  # random times per lockstep estimate
COSTS = {"free": 1, "embedded": 2, "doubling": 3}  # step evaluations per accepted step
NEAR_S = 0.01  # s, a state within this of a heel strike or toe off is labelled with it
DOF = ("x", "z", "pitch", "R hip", "R knee", "R ankle", "L hip", "L knee", "L ankle")
COMPONENTS = tuple(f"{kind} {d}" for kind in ("qpos", "qvel") for d in DOF)


def resample_delay(buf: np.ndarray, i: int, dt_ref: float, delay: float, h: float) -> np.ndarray:
    """A delay buffer for step h, read from slot 0 on: slot j is the signal at t - delay + j h,
    interpolated from the ring `buf` [n, ...] of step dt_ref at counter i (slot (i - k) % n holds
    the signal at t - k dt_ref, k = 1..n)."""
    n = buf.shape[0]
    past = buf[(i - np.arange(n, 0, -1)) % n]  # oldest first: times t - n dt_ref .. t - dt_ref
    times = -dt_ref * np.arange(n, 0, -1)
    want = -delay + h * np.arange(max(1, round(delay / h)))
    flat = past.reshape(n, -1)
    out = np.stack([np.interp(want, times, flat[:, c]) for c in range(flat.shape[1])], -1)
    return out.reshape(len(want), *buf.shape[1:])


def state_for(sim_h: Simulator, s: State, dt_ref: float) -> State:
    """The reference state `s` (one walker, host arrays) rebuilt for stepping at sim_h's dt."""
    cc, h, i = sim_h.cc, sim_h.cfg.dt, int(s.i)

    def delay(d: control.Delay, seconds: float) -> control.Delay:
        return control.Delay(jnp.asarray(resample_delay(np.asarray(d.buf), i, dt_ref, seconds, h)))

    reflex = s.reflex
    if reflex is not None:
        reflex = reflex.replace(delay=delay(reflex.delay, cc.delay_hip))
    return s.replace(
        delay_ap=delay(s.delay_ap, cc.delay_ap),
        delay_hip=delay(s.delay_hip, cc.delay_hip),
        reflex=reflex,
        i=jnp.int32(0),
    )


@functools.partial(jax.jit, static_argnums=(0, 2, 3, 4))
def reference(sim_ref: Simulator, p: params.Params, warmup: int, count: int, every: int) -> State:
    """The reference rollout's states every `every` steps after `warmup` steps, `count` of them."""

    def outer(c: State, _: None) -> tuple[State, State]:
        return advance(sim_ref, c, p, every), c

    c = advance(sim_ref, sim.start.init(sim_ref, p), p, warmup)
    return jax.lax.scan(outer, c, None, count)[1]


def advance(sm: Simulator, s: State, p: params.Params, n: int) -> State:
    """n steps of sm from s."""
    mtu = muscle.mtu_constants(p)
    return jax.lax.scan(lambda c, _: (sim.step(sm, c, p, mtu)[0], None), s, None, n)[0]


advance_all = jax.jit(jax.vmap(advance, (None, 0, None, None)), static_argnums=(0, 3))


def two_cycles(states: State) -> np.ndarray:
    """Indices of the kept states from the first right heel strike on, for two gait cycles."""
    strikes = np.flatnonzero(np.diff(np.asarray(states.metrics.cycles)) > 0) + 1
    if len(strikes) < 3 or bool(np.any(states.metrics.fallen)):
        raise SystemExit("step_error: the reference walker fell or walked under two cycles")
    return np.arange(strikes[0], strikes[2])


def local_errors(
    sims: dict[float, Simulator], states: list[State], p: params.Params, dt_ref: float
) -> np.ndarray:
    """e(h) [n_states, n_h, 18]: 2 |one step of h - two of h/2| on (qpos, qvel) at each state,
    for each h of `sims` that has h/2 there too (increasing)."""
    hs = [h for h in sorted(sims) if h / 2 in sims]
    out = np.zeros((len(states), len(hs), 18))
    for k, h in enumerate(hs):
        y = [
            advance_all(sims[dt], _stack([state_for(sims[dt], s, dt_ref) for s in states]), p, n)
            for dt, n in ((h, 1), (h / 2, 2))
        ]
        out[:, k, :9] = 2.0 * np.abs(np.asarray(y[0].data.qpos) - np.asarray(y[1].data.qpos))
        out[:, k, 9:] = 2.0 * np.abs(np.asarray(y[0].data.qvel) - np.asarray(y[1].data.qvel))
    return out


def _stack(states: list[State]) -> State:
    """One batched pytree of single-walker states."""
    return jax.tree.map(lambda *x: jnp.stack(x), *states)


def controller_steps(norm: np.ndarray, hs: list[float], tol: float) -> np.ndarray:
    """The step [n] a controller with tolerance tol takes at each state, from norms [n, n_h]."""
    out = np.full(norm.shape[0], hs[-1])
    for n, row in enumerate(norm):
        bad = np.flatnonzero(row > tol)
        if not len(bad):
            continue
        k = bad[0]
        if k == 0:
            out[n] = hs[0] * np.sqrt(tol / row[0])
            continue
        lo, hi = np.log(row[k - 1]), np.log(row[k])
        f = (np.log(tol) - lo) / (hi - lo) if hi > lo else 0.0
        out[n] = float(np.exp(np.log(hs[k - 1]) + f * np.log(hs[k] / hs[k - 1])))
    return out


def lockstep_mean_step(hstar: np.ndarray, index: np.ndarray) -> float:
    """The mean step (time over steps) of a lockstep batch: at each draw (row of `index`
    [draws, P], states sampled uniformly in time) the batch takes its members' smallest step."""
    return float(1.0 / np.mean(1.0 / hstar[index].min(axis=1)))


def labels(states: State, sim_ref: Simulator) -> np.ndarray:
    """Per state: a heel strike or toe off within NEAR_S ('R HS', 'L TO'), else a knee on its
    stop ('knee stop'), else 'smooth'."""
    stance, t = np.asarray(states.gait.stance), np.asarray(states.data.time)
    q, qd = (np.asarray(x)[:, 3:].reshape(-1, 2, 3) for x in (states.data.qpos, states.data.qvel))
    out = np.where(
        np.any(np.asarray(contact.limit_torques(q, qd, sim_ref.lim)[0])[:, :, 1] != 0, 1),
        "knee stop",
        "smooth",
    ).astype(object)
    for n, leg in zip(*np.nonzero(stance[1:] != stance[:-1])):
        near = (np.abs(t - t[n + 1]) <= NEAR_S) & np.isin(out, ("knee stop", "smooth"))
        out[near] = f"{'RL'[leg]} {'HS' if stance[n + 1, leg] else 'TO'}"
    return out


def summary(err: np.ndarray, hs: list[float], phase: np.ndarray, label: list[str]) -> dict:
    """A walker's figures: local order, and per tolerance its controller's steps (phase bins,
    smallest, alone and in lockstep batches)."""
    base = hs.index(5e-4)
    scale = np.sqrt(np.mean(err[:, base] ** 2, axis=0))  # RMS error of the 0.5 ms step
    norm = np.max(err / np.where(scale > 0, scale, 1.0), axis=-1)  # [n, n_h]
    ratio = np.log2(norm[:, 1:] / norm[:, :-1]) / np.log2(np.array(hs[1:]) / np.array(hs[:-1]))
    out = {
        "states": len(norm),
        "order": {f"{h * 1e3:g}": float(np.median(r)) for h, r in zip(hs[1:], ratio.T)},
        "norm": {f"{h * 1e3:g}": _spread(norm[:, k]) for k, h in enumerate(hs)},
        "tolerances": {},
    }
    top = np.array(COMPONENTS)[np.argmax(err[:, base] / scale, axis=-1)]  # the norm's at 0.5 ms
    rng = np.random.default_rng(0)
    for fixed in (5e-4, 1e-3):
        for stat, tol in (
            ("mean", norm[:, hs.index(fixed)].mean()),
            ("p95", np.percentile(norm[:, hs.index(fixed)], 95)),
        ):
            hstar = controller_steps(norm, hs, float(tol))
            key = f"{fixed * 1e3:g}ms_{stat}"
            out["tolerances"][key] = _steps(hstar, fixed, phase, (label, top), rng)
            out["tolerances"][key]["hstar"] = hstar
    return out


def _spread(x: np.ndarray) -> dict:
    """Mean, median, 95th percentile and maximum."""
    return {"mean": x.mean(), "median": np.median(x), "p95": np.percentile(x, 95), "max": x.max()}


def _steps(
    hstar: np.ndarray, fixed: float, phase: np.ndarray, tags: tuple, rng: np.random.Generator
) -> dict:
    """The controller's steps over the cycle: alone, by phase, the smallest (with their labels
    and the norm's component, `tags`), in lockstep."""
    label, top = (np.asarray(t) for t in tags)
    bins = np.minimum((phase * 10).astype(int), 9)
    small = np.argsort(hstar)[:8]
    below = hstar < fixed
    lock = {P: lockstep_mean_step(hstar, rng.integers(0, len(hstar), (DRAWS, P))) for P in MEMBERS}
    return {
        "mean_ms": 1e3 / np.mean(1.0 / hstar),  # time over steps: the mean step taken alone
        "min_ms": 1e3 * hstar.min(),
        "p5_ms": 1e3 * np.percentile(hstar, 5),
        "capped": float(np.mean(hstar >= hstar.max())),
        "below_fixed": float(below.mean()),
        "below_fixed_labels": {k: int(np.sum(below & (label == k))) for k in set(label)},
        "below_fixed_components": {k: int(np.sum(below & (top == k))) for k in set(top[below])},
        "by_phase_ms": [
            {"mean": 1e3 / np.mean(1.0 / hstar[bins == b]), "min": 1e3 * hstar[bins == b].min()}
            for b in range(10)
        ],
        "smallest": [
            {"ms": 1e3 * hstar[n], "phase": phase[n], "label": label[n], "component": top[n]}
            for n in small
        ],
        "lockstep_ms": {str(P): 1e3 * v for P, v in lock.items()},
    }


def walker(path: Path, p: params.Params, sims: dict, dt_ref: float, args) -> dict:
    """The reference of one walker, its local errors and summary."""
    every = round(args.every_ms * 1e-3 / dt_ref)
    count = round(args.span_s / (every * dt_ref))
    states = jax.device_get(reference(sims[dt_ref], p, round(args.warmup_s / dt_ref), count, every))
    keep = two_cycles(states)
    cycles = np.asarray(states.metrics.cycles)[keep]
    t = np.asarray(states.data.time)[keep]
    starts = {c: t[cycles == c][0] for c in np.unique(cycles)}
    ends = {c: t[cycles == c][-1] + args.every_ms * 1e-3 for c in np.unique(cycles)}
    phase = np.array([(x - starts[c]) / (ends[c] - starts[c]) for x, c in zip(t, cycles)])
    label = labels(states, sims[dt_ref])[keep]
    one = [jax.tree.map(lambda a, n=n: a[n], states) for n in keep]
    err = local_errors(sims, one, p, dt_ref)
    hs = [h for h in sorted(sims) if h / 2 in sims]
    out = summary(err, hs, phase, label)
    out["cycle_s"] = [ends[c] - starts[c] for c in sorted(starts)]
    print(f"{path}: {len(keep)} states", file=sys.stderr)
    return out


def pooled(walkers: dict) -> dict:
    """A mixed population of the walkers (each at its own tolerance): its lockstep mean step and
    the speed-up in rollouts/s over the fixed step with free, embedded (2 evaluations a step) and
    step-doubling (3) error estimates."""
    rng, out = np.random.default_rng(1), {}
    for key in next(iter(walkers.values()))["tolerances"]:
        parts = [w["tolerances"][key].pop("hstar") for w in walkers.values()]
        sizes = np.array([len(x) for x in parts])
        offsets, fixed = np.cumsum(sizes) - sizes, float(key.split("ms")[0]) * 1e-3
        rows = {}
        for P in MEMBERS:
            w = rng.integers(0, len(parts), (DRAWS, P))  # each member a walker, at a random time
            index = offsets[w] + (rng.random((DRAWS, P)) * sizes[w]).astype(int)
            mean = lockstep_mean_step(np.concatenate(parts), index)
            rows[str(P)] = {
                "mean_ms": 1e3 * mean,
                **{f"speedup_{k}": mean / fixed / c for k, c in COSTS.items()},
            }
        out[key] = rows
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_inputs(ap)
    ap.add_argument("--reference-ms", type=float, default=0.25)
    ap.add_argument("--steps-ms", type=float, nargs="+", default=[0.5, 1.0, 2.0, 4.0])
    ap.add_argument("--every-ms", type=float, default=2.0)
    ap.add_argument("--warmup-s", type=float, default=3.0)
    ap.add_argument("--span-s", type=float, default=4.5)
    ap.add_argument("--json", type=Path, help="also write the results here")
    args = ap.parse_args()
    jax.config.update("jax_enable_x64", True)  # before any array of the model is made
    cfg, sets = read_inputs(args, "step_error")
    base = settings.sim_config(cfg)
    dt_ref = args.reference_ms * 1e-3
    dts = {dt_ref} | {h * 1e-3 for h in args.steps_ms} | {h * 5e-4 for h in args.steps_ms}
    sims = {dt: sim.build(dataclasses.replace(base, dt=dt)) for dt in sorted(dts)}
    sp = params.space(cfg.control.hip)
    results = {"reference_ms": args.reference_ms, "every_ms": args.every_ms, "walkers": {}}
    for path, x in zip(args.files, sets):
        p = sp.params(jnp.asarray(x, jnp.float64))
        results["walkers"][str(path)] = walker(path, p, sims, dt_ref, args)
    results["pooled"] = pooled(results["walkers"])
    doc = files.jsonable(results)
    print(json.dumps({k: v for k, v in doc.items() if k != "walkers"}, indent=1))
    if args.json:
        files.write_json(args.json, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
