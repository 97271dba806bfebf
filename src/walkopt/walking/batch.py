"""Population rollouts of the walking model with early termination, and the compiled programs
kept per simulator.

A rollout advances in chunks of simulated time, and after each chunk the walkers still going (not
fallen, not finished) are compacted into a smaller batch (sizes are powers of two, so only a
handful of shapes ever compile). Falls therefore stop costing compute. The batch is split over all
JAX devices along the population axis.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

from walkopt.config import Config
from walkopt.mesh import population_sharding, synced
from walkopt.model import cost as cost_mod
from walkopt.model import params, sim, start
from walkopt.model.state import SimConfig, Simulator, State
from walkopt.objective import COUNTS
from walkopt.walking.metrics import metrics
from walkopt.walking.settings import bands, sim_config

MIN_BUCKET = 16  # smallest batch the compaction makes (see BatchRunner.bucket)
CPU_BATCH_PER_DEVICE = 256  # largest batch per host device run at once, for speed (BatchRunner.run)


def max_batch(size: int) -> int:
    """The largest batch of a population of `size` run at once: on CPU at most
    `CPU_BATCH_PER_DEVICE` per device (see `BatchRunner.run`), elsewhere the whole population."""
    if jax.default_backend() != "cpu":
        return size
    return min(size, CPU_BATCH_PER_DEVICE * jax.device_count())


@dataclasses.dataclass(frozen=True)
class BatchRunner:
    """Jitted population rollouts with early termination by compaction."""

    s: Simulator
    chunk_steps: int
    bands: cost_mod.Bands = cost_mod.NO_BANDS
    min_bucket: int = MIN_BUCKET

    def __post_init__(self) -> None:
        s, bands = self.s, self.bands
        init, advance = programs(s, self.chunk_steps)
        object.__setattr__(self, "_init", init)
        object.__setattr__(self, "_advance", advance)
        object.__setattr__(self, "_metrics", synced(jax.jit(lambda st: metrics(s, st, bands))))

    def bucket(self, n: int, full: int) -> int:
        """The batch size for n walkers still going out of a batch of `full`: the smallest power
        of two >= n, at least `min_bucket` and the device count, or `full` if that is smaller.

        A population's shapes are then its own and a few powers of two below it, each compiled
        once (a cold compile costs seconds; below about 16 walkers a step costs about the same
        whatever the batch).
        """
        power = 1 << max(0, math.ceil(math.log2(max(n, 1))))
        return min(full, max(self.min_bucket, jax.device_count(), power))

    def run(
        self,
        p: np.ndarray,
        compact: bool = True,
        speed: np.ndarray | None = None,
        on_chunk: Callable[[int, int], None] | None = None,
    ) -> tuple[State, dict[str, np.ndarray]]:
        """Roll out physical parameters p [P, dim] (start velocities scaled by speed [P], default 1)
        to the time limit; returns states and metrics. `on_chunk(live, size)`, if given, is called
        before each chunk with the number of walkers still going (and once with 0 if all stop).

        On CPU a population larger than `CPU_BATCH_PER_DEVICE` per device runs as consecutive
        batches of that size, which step faster than one large batch (docs/performance.md).
        """
        p = np.asarray(p, np.float32)
        size = p.shape[0]
        speed = np.ones(size, np.float32) if speed is None else np.asarray(speed, np.float32)
        limit = max_batch(size)
        if size > limit:
            parts = [
                self.run(p[i : i + limit], compact, speed[i : i + limit], on_chunk)
                for i in range(0, size, limit)
            ]
            st = jax.tree.map(lambda *x: jnp.concatenate(x), *(part[0] for part in parts))
            return st, {k: np.concatenate([part[1][k] for part in parts]) for k in parts[0][1]}
        d = jax.device_count()
        padded = -(-size // d) * d if compact else size
        p_all = jnp.asarray(np.concatenate([p, np.repeat(p[:1], padded - size, 0)]))
        v_all = jnp.asarray(np.concatenate([speed, np.repeat(speed[:1], padded - size)]))
        st = self._init(_shard(p_all), _shard(v_all))
        n_chunks = math.ceil(self.s.cfg.n_steps / self.chunk_steps)
        for _ in range(n_chunks):
            m = st.metrics
            live = np.flatnonzero(~np.asarray(m.fallen) & ~np.asarray(m.done))
            live = live[live < size]
            if on_chunk is not None:
                on_chunk(live.size, size)
            if live.size == 0:
                break
            if not compact:
                st = self._advance(st, p_all)
                continue
            b = self.bucket(live.size, padded)
            idx = np.concatenate([live, np.repeat(live[:1], b - live.size)])
            sub = self._advance(*_gather(b)((st, p_all), idx))
            st = _scatter(st, sub, np.where(np.arange(b) < live.size, idx, padded))
        out = {k: np.asarray(v)[:size] for k, v in self._metrics(st).items()}
        return st, out


@functools.lru_cache(maxsize=8)
def simulator(sc: SimConfig) -> Simulator:
    """The simulator of `sc`, built once per process (see `programs`)."""
    return sim.build(sc)


@functools.lru_cache(maxsize=16)
def programs(s: Simulator, chunk_steps: int) -> tuple[Callable, Callable]:
    """The jitted batched start (params [P, dim], speed factors [P]) and chunk advance of `s`.

    Kept per simulator, so that the runners of equal settings (the stages of a job, a pick's check
    at dt / 2 and a restart at that step) trace and compile each batch shape once.
    """
    sp = params.space(s.cfg.hip_control)
    init = jax.vmap(lambda p, v: start.init(s, sp.params(p), v))
    advance = jax.vmap(lambda st, p: sim.run(s, st, sp.params(p), chunk_steps))
    return synced(jax.jit(init)), synced(jax.jit(advance))


@functools.lru_cache(maxsize=8)
def recorder(s: Simulator, every: int) -> Callable:
    """The jitted nominal-start rollout of `s` from params [dim], sampled every `every` steps, kept
    per simulator (see `programs`)."""
    sp = params.space(s.cfg.hip_control)
    return jax.jit(lambda p: sim.record(s, sp.params(p), every=every))


def batch_runner(cfg: Config) -> BatchRunner:
    """The simulator of a config with its batch runner, in chunks of `simulation.chunk_s`."""
    s = simulator(sim_config(cfg))
    return BatchRunner(s, max(1, round(float(cfg.simulation.chunk_s) / s.cfg.dt)), bands(cfg))


def worst_case(
    runner: BatchRunner,
    p: np.ndarray,
    factors: np.ndarray,
    on_chunk: Callable[[int, int], None] | None = None,
) -> dict[str, np.ndarray]:
    """Metrics of each candidate p [P, dim] from its worst (highest-cost) start of `factors` [K]
    (all P x K rollouts in one batch), with its `rollouts` (K) and `simulated_s`, the seconds its
    rollouts simulated until each fell or finished its last chunk."""
    p = np.asarray(p, np.float32)
    n, k = p.shape[0], len(factors)
    st, m = runner.run(np.repeat(p, k, 0), speed=np.tile(factors, n), on_chunk=on_chunk)
    worst = np.arange(n) * k + m["cost"].reshape(n, k).argmax(-1)
    out = {key: v[worst] for key, v in m.items()}
    out["rollouts"] = np.full(n, k, np.int64)
    out["simulated_s"] = np.asarray(st.data.time, np.float64)[: n * k].reshape(n, k).sum(-1)
    return out


def worse(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Per candidate, the metrics of whichever of two runs has the higher cost (a on ties); the
    `COUNTS` of both together."""
    take_b = b["cost"] > a["cost"]
    out = {
        k: np.where(take_b.reshape(-1, *([1] * (np.ndim(v) - 1))), b[k], v) for k, v in a.items()
    }
    return out | {k: a[k] + b[k] for k in COUNTS if k in a and k in b}


@functools.lru_cache(maxsize=64)
def _gather(n: int) -> Callable:
    """(tree, idx) -> the walkers idx [n] of each batched array in `tree`, split over the devices
    by the same program.

    One program per chunk, not one transfer per leaf, and each waited for (`mesh.synced`): a
    program queued behind another can leave one device waiting at its collective for good.
    """
    return synced(
        jax.jit(
            lambda tree, idx: jax.tree.map(lambda x: x[idx], tree),
            out_shardings=population_sharding(n),
        )
    )


@synced
@jax.jit
def _scatter(tree: State, sub: State, idx: jax.Array) -> State:
    """Write the walkers of `sub` back into `tree` at idx; out-of-range entries (padding) are dropped.

    idx has the bucket's size, so only (population, bucket) shapes ever compile.
    """
    return jax.tree.map(lambda x, y: x.at[idx].set(y, mode="drop"), tree, sub)


def _shard(x: jax.Array) -> jax.Array:
    """Place a population array split over the devices (if they divide it)."""
    sharding = population_sharding(x.shape[0])
    return x if sharding is None else jax.device_put(x, sharding)
