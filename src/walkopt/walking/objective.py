"""The walking problem of a config as an `Objective`: normalized parameters -> rollout metrics and
cost.

`Walking` holds what one config's problem is built from (its batch runner, start speeds, the
differentiable cost, the trace simulator) and answers the objective's calls; what it builds only
when first needed (the runner at half the time step, the problem there, the latest runs kept) are
its cached properties. `walking_objective` builds it and returns its `Objective`.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from typing import TypeVar

import jax
import jax.numpy as jnp
import numpy as np

from walkopt import files
from walkopt.analysis import gait
from walkopt.config import Config
from walkopt.model import cost as cost_mod
from walkopt.model import params, sim
from walkopt.model import trace as trace_format
from walkopt.model.state import Simulator, State
from walkopt.model.trace import TraceError
from walkopt.objective import COUNTS, Objective
from walkopt.walking import half_step
from walkopt.walking.batch import (
    BatchRunner,
    batch_runner,
    recorder,
    simulator,
    worse,
    worst_case,
)
from walkopt.walking.metrics import ENERGY, energy_table
from walkopt.walking.settings import space, start_point

TRACE_EXTRA_CYCLES = 3  # cycles simulated past the cost horizon in traces (steady-state averages)
TRACE_EVERY = 4  # trace sample every this many steps (2 ms at the default time step)

R = TypeVar("R")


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


def smooth_cost(
    s: Simulator, window: int, mass: float, bands: cost_mod.Bands
) -> Callable[[jax.Array], jax.Array]:
    """The jitted differentiable cost of x in the box: the nominal-start rollout under `s`,
    rematerialized, with gradients through the last `window` steps."""
    sp = params.space(s.cfg.hip_control)

    @jax.jit
    def cost(x: jax.Array) -> jax.Array:
        p = sp.to_physical(jnp.clip(x, 0.0, 1.0))
        st = sim.rollout(s, sp.params(p), remat=True, window=window)
        return cost_mod.cost(st.metrics, mass, bands)

    return cost


def trace_simulator(s: Simulator) -> Simulator:
    """The simulator of traces for analysis: that of `s` run `TRACE_EXTRA_CYCLES` past the cost's
    horizon (steady-state averaging)."""
    return simulator(
        dataclasses.replace(
            s.cfg, gait_cycles=s.cfg.gait_cycles + TRACE_EXTRA_CYCLES,
            time_limit=s.cfg.time_limit * (1.0 + TRACE_EXTRA_CYCLES / s.cfg.gait_cycles),
        )
    )  # fmt: skip


def trace_arrays(long: Simulator, st: State, out: dict, every: int) -> dict[str, np.ndarray]:
    """The trace arrays of a recorded rollout (final state st, samples `out` every `every` steps
    under `long`), cut where it falls or finishes."""
    tr = trace_format.arrays(long.cfg, out, every)
    m = st.metrics
    end = float(np.where(m.done, m.finish_time, np.where(m.fallen, m.fall_time, np.inf)))
    n = tr["t"].size
    keep = n if not np.isfinite(end) else min(n, int(np.ceil(end / float(tr["dt_sample"]))))
    tr = {k: v[:keep] if np.ndim(v) and len(v) == n else v for k, v in tr.items()}
    tr["fell"] = np.asarray(m.fallen)
    tr["gait_cycles"] = np.asarray(m.cycles)
    return tr


@dataclasses.dataclass(frozen=True, eq=False)
class Walking:
    """The Endo & Herr walking model of one config over its hip controller's normalized box."""

    cfg: Config
    space: params.Space  # the parameters of cfg's hip controller
    runner: BatchRunner  # the batch runner of cfg
    x0: np.ndarray  # the start point, in the box
    factors: np.ndarray  # start speed factors [K]: a walker is scored from its worst start
    smooth_cost: Callable[[jax.Array], jax.Array]
    long: Simulator  # the simulator of traces (`trace_simulator`)
    record: Callable  # its jitted nominal-start rollout, sampled every `TRACE_EVERY` steps

    @functools.cached_property
    def half_runner(self) -> BatchRunner:
        """The batch runner at dt / 2 that `cost.half_timestep` and `check` share."""
        return batch_runner(self.cfg.half_timestep())

    @functools.cached_property
    def halved(self) -> Objective:
        """The same problem at dt / 2, for `check`."""
        return walking_objective(self.cfg.half_timestep(), self.half_runner)

    @functools.cached_property
    def alone(self) -> Callable[[np.ndarray], dict[str, np.ndarray]]:
        """`worst_case` of a single walker, its latest run kept."""
        return keep_latest(lambda p: worst_case(self.runner, p, self.factors))

    @functools.cached_property
    def recorded(self) -> Callable[[np.ndarray], dict[str, np.ndarray]]:
        """`record_trace` of x (in the box), its latest trace kept (describe and trace share it)."""
        return keep_latest(self.record_trace)

    def from_worst_start(self, p: np.ndarray) -> dict[str, np.ndarray]:
        """`worst_case` of p [P, dim]; a single walker's latest run is kept, since the final pick
        scores a walker alone and then checks and describes that same walker."""
        p = np.asarray(p, np.float32)
        return self.alone(p) if p.shape[0] == 1 else worst_case(self.runner, p, self.factors)

    def evaluate(self, x: jax.Array) -> dict[str, jax.Array]:
        """Metrics of the population x [P, dim] (in the box) from each walker's worst start; with
        `cost.half_timestep`, from the worse of that and its nominal start at dt / 2."""
        p = self.space.to_physical(np.clip(np.asarray(x, np.float32), 0.0, 1.0))
        m = self.from_worst_start(p)
        if self.cfg.cost.half_timestep:
            m = worse(m, worst_case(self.half_runner, p, np.ones(1, np.float32)))
        return {k: jnp.asarray(v) for k, v in m.items()}

    def record_trace(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """The nominal-start rollout of x (in the box), run past the cost horizon, as trace
        arrays."""
        st, out = self.record(jnp.asarray(self.space.to_physical(x), jnp.float32))
        return trace_arrays(self.long, st, out, TRACE_EVERY)

    def trace(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """The nominal-start rollout, run past the cost horizon, as trace arrays."""
        return dict(self.recorded(np.clip(np.asarray(x, np.float32), 0.0, 1.0)))

    def describe(self, x: np.ndarray, traced: bool = True) -> dict:
        """Metrics from the worst start and its energy ledger; `traced` adds what the nominal
        start's trace gives (its fall, and speed, stride and step over the steady cycles)."""
        m = self.from_worst_start(self.space.to_physical(np.clip(x, 0.0, 1.0))[None])
        first = {k: v[0] for k, v in m.items()}
        out = {
            k: files.jsonable(v)
            for k, v in first.items()
            if not k.startswith(ENERGY) and k not in COUNTS
        }
        out["energy"] = energy_table(first)
        out["mechanical_cost_of_transport"] = out["cost_of_transport"] if out["walked"] else None
        if not traced:
            return out
        tr = self.trace(x)
        out["trace_fell"], out["trace_gait_cycles"] = bool(tr["fell"]), int(tr["gait_cycles"])
        try:  # speed, stride time, step length over the steady cycles, if there are enough
            gm = gait.gait_metrics(tr, out, skip=2, n=self.runner.s.cfg.gait_cycles)
            out.update(files.jsonable(gm))
        except TraceError as e:
            out["gait_metrics"] = f"not available: {e}"
        return out

    def check(self, x: np.ndarray) -> dict:
        """The walker at dt and dt / 2 (`half_step.check`): tables, changes, whether it
        converged."""
        tolerance = float(self.cfg.pick.half_timestep_tolerance)
        return half_step.check(self.objective, self.halved, x, tolerance)

    @functools.cached_property
    def objective(self) -> Objective:
        """This problem as the optimizers' `Objective`."""
        return Objective(
            name="walking",
            dim=self.space.dim,
            x0=self.x0,
            evaluate=self.evaluate,
            smooth_cost=self.smooth_cost,
            describe=self.describe,
            trace=self.trace,
            check=self.check,
            save=self.space.save,
            parameters=self.space.named,
        )


def walking_objective(cfg: Config, runner: BatchRunner | None = None) -> Objective:
    """The Endo & Herr walking model over its hip controller's normalized box (`runner`: the
    batch runner of `cfg`, if one is built already)."""
    sp = space(cfg)
    x0 = np.asarray(sp.to_normalized(start_point(cfg)), np.float32)
    runner = batch_runner(cfg) if runner is None else runner
    s = runner.s
    window = round(float(cfg.refine.window_s) / s.cfg.dt)
    s_grad = (
        simulator(dataclasses.replace(s.cfg, event_timing=True)) if cfg.refine.event_timing else s
    )
    long = trace_simulator(s)
    return Walking(
        cfg=cfg,
        space=sp,
        runner=runner,
        x0=x0,
        factors=np.asarray(cfg.simulation.start_speed_factors, np.float32),
        smooth_cost=smooth_cost(s_grad, window, s.cfg.mass, runner.bands),
        long=long,
        record=recorder(long, TRACE_EVERY),
    ).objective
