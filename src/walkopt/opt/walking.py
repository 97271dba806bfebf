"""The walking problem as an `Objective`: normalized parameters -> rollout metrics and cost.

`evaluate` scores a population with early termination: the rollout advances in chunks of simulated
time, and after each chunk the walkers still going (not fallen, not finished) are compacted into a
smaller batch (sizes are powers of two, so only a handful of shapes ever compile). Falls therefore
stop costing compute. The batch is split over all JAX devices along the population axis.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable
from typing import TypeVar

import jax
import jax.numpy as jnp
import numpy as np

from walkopt import io
from walkopt.analysis import gait
from walkopt.config import Config
from walkopt.model import cost as cost_mod
from walkopt.model import ledger, params, sim, start, trace
from walkopt.model.params import Params
from walkopt.model.state import SimConfig, Simulator, State
from walkopt.model.trace import TraceError
from walkopt.model.vocab import CLUTCHES, MUSCLES
from walkopt.opt import convergence
from walkopt.opt.objective import Objective
from walkopt.opt.sharding import population_sharding

TRACE_EXTRA_CYCLES = 3  # cycles simulated past the cost horizon in traces (steady-state averages)
MIN_BUCKET = 16  # smallest batch the compaction makes (see BatchRunner.bucket)
CPU_BATCH_PER_DEVICE = 256  # largest batch per host device run at once, for speed (BatchRunner.run)
START = {"literature": params.literature, "default": params.defaults}  # named ga.start sets
ENERGY = "energy/"  # prefix of the ledger's metrics
TRACE_EVERY = 4  # trace sample every this many steps (2 ms at the default time step)

R = TypeVar("R")


def max_batch(size: int) -> int:
    """The largest batch of a population of `size` run at once: on CPU at most
    `CPU_BATCH_PER_DEVICE` per device (see `BatchRunner.run`), elsewhere the whole population."""
    if jax.default_backend() != "cpu":
        return size
    return min(size, CPU_BATCH_PER_DEVICE * jax.device_count())


def sim_config(cfg: Config) -> SimConfig:
    """The simulator settings of a validated config."""
    return SimConfig(
        height=float(cfg.subject.height_m),
        mass=float(cfg.subject.mass_kg),
        dt=float(cfg.simulation.timestep_s),
        gait_cycles=int(cfg.simulation.gait_cycles),
        time_limit=float(cfg.simulation.time_limit_s),
        hip_switch_on_hs=cfg.simulation.hip_switch_event == "heel_strike",
    )


def bands(cfg: Config) -> cost_mod.Bands:
    """The cost's speed and step-length bands of a validated config (none: the paper's cost)."""
    c = cfg.cost

    def band(span: tuple[float, float] | None, weight: float) -> cost_mod.Band | None:
        return (
            None if span is None else cost_mod.Band(float(span[0]), float(span[1]), float(weight))
        )

    return cost_mod.Bands(
        speed=band(c.speed_range_m_s, c.speed_weight),
        step=band(c.step_length_range_m, c.step_length_weight),
    )


def start_point(cfg: Config) -> np.ndarray:
    """The physical parameters `ga.start` names: a named set or a parameter file."""
    name = cfg.ga.start
    return START[name]() if name in START else params.load_json(name)


def metrics(
    s: Simulator, st: State, bands: cost_mod.Bands = cost_mod.NO_BANDS
) -> dict[str, jnp.ndarray]:
    """Named metrics of a (batch of) final state(s); the cost with the bands, if any."""
    m = st.metrics
    t = st.data.time
    return {
        "cost": cost_mod.cost(m, s.cfg.mass, bands),
        "walked": m.done,
        "fell": m.fallen,
        "distance_m": m.distance,
        "steps": m.steps,
        "gait_cycles": m.cycles,
        "fall_time_s": jnp.where(m.fallen, m.fall_time, jnp.nan),
        "sim_time_s": jnp.where(m.done, m.finish_time, t),
        "mean_speed_m_s": jnp.where(m.done, cost_mod.mean_speed(m), jnp.nan),
        "positive_work_J": m.work_ce,
        "cost_of_transport": cost_mod.cost_of_transport(m.work_ce, s.cfg.mass, m.distance),
        "ankle_pd_work_J": m.work_ankle_pd,
        "joint_limit_work_J": m.work_limits,
        **{f"{ENERGY}{k}": v for k, v in ledger.summary(m.ledger).items()},
    }


def energy_table(flat: dict) -> dict:
    """The `energy/...` metrics of one walker as a nested table: per-unit arrays by unit name."""
    out = {}
    for key, value in flat.items():
        if key.startswith(ENERGY):
            v = np.asarray(value)
            names = {3: MUSCLES, 6: CLUTCHES}.get(v.size)
            out[key[len(ENERGY) :]] = (
                {n: float(x) for n, x in zip(names, v, strict=True)} if v.ndim else float(v)
            )
    return io.jsonable(out)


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
        object.__setattr__(self, "_metrics", jax.jit(lambda st: metrics(s, st, bands)))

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
        """Roll out physical parameters p [P, 19] (start velocities scaled by speed [P], default 1)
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
            sub = self._advance(_shard_tree(_gather(st, idx)), _shard(p_all[idx]))
            st = _scatter(st, sub, np.where(np.arange(b) < live.size, idx, padded))
        out = {k: np.asarray(v)[:size] for k, v in self._metrics(st).items()}
        return st, out


@functools.lru_cache(maxsize=8)
def simulator(sc: SimConfig) -> Simulator:
    """The simulator of `sc`, built once per process (see `programs`)."""
    return sim.build(sc)


@functools.lru_cache(maxsize=16)
def programs(s: Simulator, chunk_steps: int) -> tuple[Callable, Callable]:
    """The jitted batched start (params [P, 19], speed factors [P]) and chunk advance of `s`.

    Kept per simulator, so that the runners of equal settings (the stages of a job, a pick's check
    at dt / 2 and a restart at that step) trace and compile each batch shape once.
    """
    init = jax.vmap(lambda p, v: start.init(s, Params.from_vector(p), v))
    advance = jax.vmap(lambda st, p: sim.run(s, st, Params.from_vector(p), chunk_steps))
    return jax.jit(init), jax.jit(advance)


@functools.lru_cache(maxsize=8)
def recorder(s: Simulator, every: int) -> Callable:
    """The jitted nominal-start rollout of `s` from params [19], sampled every `every` steps, kept
    per simulator (see `programs`)."""
    return jax.jit(lambda p: sim.record(s, Params.from_vector(p), every=every))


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
    """Metrics of each candidate p [P, 19] from its worst (highest-cost) start of `factors` [K]
    (all P x K rollouts in one batch)."""
    p = np.asarray(p, np.float32)
    n, k = p.shape[0], len(factors)
    _, m = runner.run(np.repeat(p, k, 0), speed=np.tile(factors, n), on_chunk=on_chunk)
    worst = np.arange(n) * k + m["cost"].reshape(n, k).argmax(-1)
    return {key: v[worst] for key, v in m.items()}


def keep_latest(fn: Callable[[np.ndarray], R]) -> Callable[[np.ndarray], R]:
    """fn with its latest result kept: called again with an equal array, it returns that result
    (not a copy) without running fn."""
    latest: dict[tuple, R] = {}

    def kept(a: np.ndarray) -> R:
        key = (a.shape, a.dtype.str, a.tobytes())
        if key not in latest:
            result = fn(a)
            latest.clear()
            latest[key] = result
        return latest[key]

    return kept


def worse(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Per candidate, the metrics of whichever of two runs has the higher cost (a on ties)."""
    take_b = b["cost"] > a["cost"]
    return {
        k: np.where(take_b.reshape(-1, *([1] * (np.ndim(v) - 1))), b[k], v) for k, v in a.items()
    }


@jax.jit
def _gather(tree: State, idx: jax.Array) -> State:
    """The walkers idx of a batched state."""
    return jax.tree.map(lambda x: x[idx], tree)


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


def _shard_tree(tree: State) -> State:
    """Place every leaf of a batched state split over the devices."""
    return jax.tree.map(_shard, tree)


def walking_objective(cfg: Config, runner: BatchRunner | None = None) -> Objective:
    """The Endo & Herr walking model over the normalized 19-parameter box (`runner`: the batch
    runner of `cfg`, if one is built already)."""
    x0 = np.asarray(params.to_normalized(start_point(cfg)), np.float32)
    runner = batch_runner(cfg) if runner is None else runner
    s, cost_bands = runner.s, runner.bands

    factors = np.asarray(cfg.simulation.start_speed_factors, np.float32)

    halved_runner: list[BatchRunner] = []  # the runner at dt / 2, built on first use

    def half_runner() -> BatchRunner:
        """The batch runner at dt / 2 that `cost.half_timestep` and `check` share."""
        if not halved_runner:
            halved_runner.append(batch_runner(convergence.half_timestep(cfg)))
        return halved_runner[0]

    alone = keep_latest(lambda p: worst_case(runner, p, factors))

    def from_worst_start(p: np.ndarray) -> dict[str, np.ndarray]:
        """`worst_case` of p [P, 19]; a single walker's latest run is kept, since the final pick
        scores a walker alone and then checks and describes that same walker."""
        p = np.asarray(p, np.float32)
        return alone(p) if p.shape[0] == 1 else worst_case(runner, p, factors)

    def evaluate(x: jax.Array) -> dict[str, jax.Array]:
        p = params.to_physical(np.clip(np.asarray(x, np.float32), 0.0, 1.0))
        m = from_worst_start(p)
        if cfg.cost.half_timestep:
            m = worse(m, worst_case(half_runner(), p, np.ones(1, np.float32)))
        return {k: jnp.asarray(v) for k, v in m.items()}

    window = round(float(cfg.refine.window_s) / s.cfg.dt)
    s_grad = (
        simulator(dataclasses.replace(s.cfg, event_timing=True)) if cfg.refine.event_timing else s
    )

    @jax.jit
    def smooth_cost(x: jax.Array) -> jax.Array:
        p = params.to_physical(jnp.clip(x, 0.0, 1.0))
        st = sim.rollout(s_grad, Params.from_vector(p), remat=True, window=window)
        return cost_mod.cost(st.metrics, s.cfg.mass, cost_bands)

    # traces for analysis run a few cycles past the cost's horizon (steady-state averaging)
    long = simulator(
        dataclasses.replace(
            s.cfg, gait_cycles=s.cfg.gait_cycles + TRACE_EXTRA_CYCLES,
            time_limit=s.cfg.time_limit * (1.0 + TRACE_EXTRA_CYCLES / s.cfg.gait_cycles),
        )
    )  # fmt: skip

    every = TRACE_EVERY
    record = recorder(long, every)

    @keep_latest  # describe and trace share the latest trace
    def recorded(x: np.ndarray) -> dict[str, np.ndarray]:
        """The nominal-start rollout of x (in the box), run past the cost horizon, as trace arrays."""
        st, out = record(jnp.asarray(params.to_physical(x), jnp.float32))
        tr = trace.arrays(long.cfg, out, every)
        m = st.metrics
        end = float(np.where(m.done, m.finish_time, np.where(m.fallen, m.fall_time, np.inf)))
        n = tr["t"].size
        keep = n if not np.isfinite(end) else min(n, int(np.ceil(end / float(tr["dt_sample"]))))
        tr = {k: v[:keep] if np.ndim(v) and len(v) == n else v for k, v in tr.items()}
        tr["fell"] = np.asarray(m.fallen)
        tr["gait_cycles"] = np.asarray(m.cycles)
        return tr

    def record_trace(x: np.ndarray) -> dict[str, np.ndarray]:
        """The nominal-start rollout, run past the cost horizon, as trace arrays."""
        return dict(recorded(np.clip(np.asarray(x, np.float32), 0.0, 1.0)))

    def describe(x: np.ndarray, traced: bool = True) -> dict:
        """Metrics from the worst start and its energy ledger; `traced` adds what the nominal
        start's trace gives (its fall, and speed, stride and step over the steady cycles)."""
        m = from_worst_start(params.to_physical(np.clip(x, 0.0, 1.0))[None])
        first = {k: v[0] for k, v in m.items()}
        out = {k: io.jsonable(v) for k, v in first.items() if not k.startswith(ENERGY)}
        out["energy"] = energy_table(first)
        out["mechanical_cost_of_transport"] = out["cost_of_transport"] if out["walked"] else None
        if not traced:
            return out
        tr = record_trace(x)
        out["trace_fell"], out["trace_gait_cycles"] = bool(tr["fell"]), int(tr["gait_cycles"])
        try:  # speed, stride time, step length over the steady cycles, if there are enough
            gm = gait.gait_metrics(tr, out, skip=2, n=s.cfg.gait_cycles)
            out.update(io.jsonable(gm))
        except TraceError as e:
            out["gait_metrics"] = f"not available: {e}"
        return out

    halved: list[Objective] = []  # the same problem at dt / 2, built when first needed

    def check(x: np.ndarray) -> dict:
        """The walker at dt and dt / 2 (`convergence`): tables, changes, whether it converged.

        The walker is run at dt / 2 first: if it does not complete its cycles there it cannot
        converge, and its table at dt is built without a trace."""
        if not halved:
            halved.append(walking_objective(convergence.half_timestep(cfg), half_runner()))
        half = convergence.table(halved[0], x)
        full = convergence.table(objective, x, traced=bool(half["walked"]))
        tolerance = float(cfg.pick.half_timestep_tolerance)
        return io.jsonable({"dt": full, "dt/2": half, **convergence.compare(full, half, tolerance)})

    objective = Objective(
        name="walking",
        dim=params.DIM,
        x0=x0,
        evaluate=evaluate,
        smooth_cost=smooth_cost,
        describe=describe,
        trace=record_trace,
        check=check,
    )
    return objective
