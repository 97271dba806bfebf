"""Timed measurements of the performance targets: rollouts per second of a population of the full
walking model (JAX/MJX), native MuJoCo C's steps per second on the same model, and the gradient's
cost against the forward run; the timing and memory helpers the other benchmarks share."""

from __future__ import annotations

import os
import resource
import statistics
import time
from collections.abc import Callable
from typing import Any

GRADIENT_BATCH = 16  # rollouts of the batched gradient measurement (refine.samples' default)


def peak_rss_mib() -> float:
    """Peak resident memory of this process so far (MiB; Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def median_time(fn: Callable[[], Any], repeats: int) -> float:
    """Median wall time (s) of `repeats` calls of fn, waiting for the device results."""
    import jax

    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        jax.block_until_ready(fn())
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def compile_timed(fn: Callable, *example: Any) -> tuple[Any, float, int | None]:
    """(compiled fn, trace + compile seconds, XLA temp bytes or None) of jax.jit(fn) at `example`."""
    import jax

    start = time.perf_counter()
    compiled = jax.jit(fn).lower(*example).compile()
    seconds = time.perf_counter() - start
    stats = compiled.memory_analysis()
    stats = stats[0] if isinstance(stats, list | tuple) else stats
    return compiled, seconds, getattr(stats, "temp_size_in_bytes", None)


def bench_population(s: Any, p: Any, population: int, repeats: int) -> dict[str, Any]:
    """Full-length rollouts of a population of copies of p, split over the devices if they divide it.

    Run as the search runs it (consecutive batches of `max_batch` on CPU) and, if that takes more
    than one batch, also in one call (`one_call_*`)."""
    from walkopt.walking.batch import max_batch

    size = max_batch(population)
    batches = -(-population // size)
    rss0 = peak_rss_mib()
    run_s, compile_s, temp, sharded = _timed_call(s, p, size, batches, repeats)
    row = {
        "population": population,
        "batches": batches,
        "rollouts_per_s": population / run_s,
        "steps_per_s": population * s.cfg.n_steps / run_s,
        "compile_s": compile_s,
        "run_s": run_s,
        "sharded": sharded,
        "temp_bytes": temp,
        "peak_rss_delta_mib": peak_rss_mib() - rss0,
    }
    if batches > 1:
        one_s, one_compile_s, one_temp, _ = _timed_call(s, p, population, 1, repeats)
        row |= {
            "one_call_steps_per_s": population * s.cfg.n_steps / one_s,
            "one_call_compile_s": one_compile_s,
            "one_call_temp_bytes": one_temp,
        }
    return row


def _timed_call(
    s: Any, p: Any, size: int, calls: int, repeats: int
) -> tuple[float, float, int | None, bool]:
    """Median seconds of `calls` consecutive rollout calls of `size` copies of p; compile seconds,
    XLA temporaries and whether the batch is split over the devices."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    from walkopt.model import params, sim
    from walkopt.opt.sharding import population_sharding

    batch = jnp.asarray(np.tile(np.asarray(p, np.float32), (size, 1)))
    sharding = population_sharding(size)
    if sharding is not None:
        batch = jax.device_put(batch, sharding)
    compiled, compile_s, temp = compile_timed(
        jax.vmap(lambda q: sim.rollout(s, params.Params.from_vector(q), s.cfg.n_steps)), batch
    )
    run_s = median_time(lambda: [compiled(batch) for _ in range(calls)], repeats)
    return run_s, compile_s, temp, sharding is not None


def bench_native(s: Any, batch: int, repeats: int, chunk: int = 1000) -> dict[str, Any]:
    """Native MuJoCo C rollouts of the same model, start state, time step and number of steps."""
    import mujoco
    import numpy as np
    from mujoco import rollout

    m, n = s.mj, s.cfg.n_steps
    threads = os.cpu_count() or 1
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = s.q0, s.qd0
    mujoco.mj_forward(m, d)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    x0 = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, x0, spec)
    x0 = np.tile(x0, (batch, 1))
    datas = [mujoco.MjData(m) for _ in range(threads)]
    lengths = [chunk] * (n // chunk) + ([n % chunk] if n % chunk else [])
    buffers = {k: np.empty((batch, k, x0.shape[1])) for k in set(lengths)}
    rss0 = peak_rss_mib()
    with rollout.Rollout(nthread=threads) as pool:

        def run() -> np.ndarray:
            x = x0
            for k in lengths:  # chunks of steps keep the state output small
                pool.rollout(m, datas, x, nstep=k, state=buffers[k])
                x = buffers[k][:, -1]
            return x

        run_s = median_time(run, repeats)
    return {
        "batch": batch,
        "threads": threads,
        "steps_per_s": batch * n / run_s,
        "run_s": run_s,
        "peak_rss_delta_mib": peak_rss_mib() - rss0,
    }


def bench_gradient(s: Any, p: Any, repeats: int, batch: int = GRADIENT_BATCH) -> dict[str, Any]:
    """jax.grad of one rollout's cost of transport against the forward rollout, and per rollout of
    a vmapped batch of `batch` (0: not measured, its figures None)."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    from walkopt.model import cost, params, sim

    n = s.cfg.n_steps

    def transport_cost(q: jax.Array) -> jax.Array:
        m = sim.rollout(s, params.Params.from_vector(q), n, remat=True).metrics
        return cost.cost_of_transport(m.work_ce, s.cfg.mass, m.distance)

    q = jnp.asarray(p, jnp.float32)
    rss0 = peak_rss_mib()
    fwd, fwd_compile, fwd_temp = compile_timed(transport_cost, q)
    grad, grad_compile, grad_temp = compile_timed(jax.grad(transport_cost), q)
    fwd_s = median_time(lambda: fwd(q), repeats)
    grad_s = median_time(lambda: grad(q), repeats)
    out = {
        "n_steps": n,
        "forward_s": fwd_s,
        "grad_s": grad_s,
        "ratio": grad_s / fwd_s,
        "forward_compile_s": fwd_compile,
        "grad_compile_s": grad_compile,
        "forward_temp_bytes": fwd_temp,
        "grad_temp_bytes": grad_temp,
        "grad_finite": bool(np.all(np.isfinite(np.asarray(grad(q))))),
        "peak_rss_delta_mib": peak_rss_mib() - rss0,
        "batch": batch or None,
        "batch_forward_s": None,
        "batch_grad_s": None,
        "batch_ratio": None,
    }
    if batch:  # per rollout of a batch, as the refinement's alpha method differentiates its samples
        qs = jnp.tile(q, (batch, 1))
        fwd_b = compile_timed(jax.vmap(transport_cost), qs)[0]
        grad_b = compile_timed(jax.vmap(jax.grad(transport_cost)), qs)[0]
        fwd_b_s = median_time(lambda: fwd_b(qs), repeats)
        grad_b_s = median_time(lambda: grad_b(qs), repeats)
        out |= {"batch_forward_s": fwd_b_s, "batch_grad_s": grad_b_s}
        out["batch_ratio"] = grad_b_s / fwd_b_s
        out["peak_rss_delta_mib"] = peak_rss_mib() - rss0
    return out
