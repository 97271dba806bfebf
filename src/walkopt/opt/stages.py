"""The search's stages behind one protocol (`Stage`): `init` and `step` advance a stage's `State`
(`step` by one unit of work: a GA generation, a refinement iteration), `result` hands its best
points on (to the next stage as its start, and to the final pick), `to_doc` and `from_doc` write it
into a checkpoint and read it back. The stages: GA stages, discovery (MAP-Elites) stages and the
gradient refinement.

A stage object holds only its settings; its state is returned from every call and never kept in
it. Beside the algorithm's own state, every `State` carries what the driver reads of any stage, and
the functions here turn it into the driver's views, the same for every stage: whether the stage is
`done`, its part of summary.json (`summary_of`), each step's history row (`history_row`, from what
the `Step` did) and the stage's name in the display (`description`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, Protocol

import jax
import numpy as np

from walkopt.config import Config
from walkopt.opt import discovery, ga, refine
from walkopt.opt.objective import COUNTS, Objective
from walkopt.opt.pick import Candidate


@dataclasses.dataclass(frozen=True)
class State:
    """A stage's state: the algorithm's own (`inner`), the units of work done (generations,
    refinement iterations) of the stage's `total`, and the stage's fields of summary.json."""

    inner: Any  # ga.GAState, discovery.DiscoveryState, RefineProgress
    iteration: int
    total: int
    summary: dict[str, Any]  # after the stage's name (`summary_of`)


@dataclasses.dataclass(frozen=True)
class Step:
    """What one `step` did, for its history row (`history_row`)."""

    stage: str  # the row's stage: the stage's name (a refinement's: NAME-N, for start point N)
    iteration: int  # the row's iteration (a refinement's: of its start point)
    values: dict[str, Any]  # the stage's own columns (best_cost and frac_walked in every stage)
    rollouts: int
    evaluations: int
    simulated_s: float | None = None  # where the objective counts what its rollouts simulated


class Stage(Protocol):
    """One stage of a search."""

    cfg: Config  # its settings (a GA stage's: the top level with its section overrides merged in)
    name: str  # history rows, progress and summary
    attempt: int  # 0: the first run of the stages; N: restart N (`pick.restarts`)
    start_from: int | None  # the plan index whose result it starts around (None: the start point)
    algorithm: str  # what it runs: the GA's algorithm, MAP-Elites, the refinement's method
    starts: int  # how many of the previous stage's best points `init` takes
    init_evaluations: int  # evaluations `init` spends

    def init(self, objective: Objective, start: list[Candidate]) -> State: ...
    def step(self, objective: Objective, state: State) -> tuple[State, Step]: ...
    def result(self, state: State, k: int) -> list[Candidate]: ...
    def to_doc(self, state: State) -> Any: ...
    def from_doc(self, doc: Any, dim: int) -> State: ...


def done(state: State) -> bool:
    """Whether the stage has done all its work."""
    return state.iteration >= state.total


def description(stage: Stage) -> str:
    """The stage in the progress display and the resume message: NAME (ALGORITHM), or for a
    refinement `refine METHOD`."""
    if isinstance(stage, RefineStage):
        return f"refine {stage.algorithm}"
    return f"{stage.name} ({stage.algorithm})"


def summary_of(stage: Stage, state: State) -> dict[str, Any]:
    """The stage's entry in summary.json's stages."""
    return {"stage": stage.name, **state.summary}


def history_row(step: Step, elapsed_s: float, wall_s: float) -> dict[str, Any]:
    """A step's history row: stage, iteration, the stage's own columns, then the step's pace over
    the `elapsed_s` it took (rollouts and, where counted, simulated seconds per second) and the
    run's wall time."""
    row = {"stage": step.stage, "iteration": step.iteration, **step.values}
    row["rollouts_per_s"] = step.rollouts / elapsed_s
    if step.simulated_s is not None:
        row["sim_s_per_s"] = step.simulated_s / elapsed_s
    row["wall_s"] = wall_s
    return row


def _counted(
    stage: str, iteration: int, candidates: int, counted: Mapping[str, float], **values: Any
) -> Step:
    """The step of a population stage that scored `candidates`, with the rollouts and simulated
    seconds the objective counted for them (`COUNTS` of `counted`), where it counts them."""
    rollouts = round(counted.get("rollouts", candidates))
    return Step(stage, iteration, values, rollouts, candidates, counted.get("simulated_s"))


@dataclasses.dataclass(frozen=True)
class GAStage:
    """An evosax GA for a fixed number of generations, around the previous stage's best point (the
    objective's start point in the first stage)."""

    cfg: Config
    name: str = "ga"
    index: int = 0  # place among the GA stages of a run; later stages fold it into the seed
    attempt: int = 0
    start_from: int | None = None

    @property
    def algorithm(self) -> str:
        return self.cfg.ga.algorithm

    @property
    def starts(self) -> int:
        return self.cfg.ga.starts

    @property
    def init_evaluations(self) -> int:
        return self.cfg.ga.population

    def init(self, objective: Objective, start: list[Candidate]) -> State:
        """Evaluate the initial population around the best start points (or objective.x0, when
        `start` is empty)."""
        key = jax.random.PRNGKey(self.cfg.ga.seed)
        if self.index:
            key = jax.random.fold_in(key, self.index)
        centers = None
        if start:
            centers = np.stack([np.asarray(c.x, np.float32) for c in start[: self.starts]])
        return self._state(jax.block_until_ready(ga.init(key, objective, self.cfg.ga, centers)))

    def step(self, objective: Objective, state: State) -> tuple[State, Step]:
        """One generation."""
        inner, info = ga.generation(state.inner, objective.evaluate)
        inner = jax.block_until_ready(inner)
        step = _counted(
            self.name,
            int(inner.generation),
            self.cfg.ga.population,
            info,
            best_cost=float(info["best_cost"]),
            median_cost=float(info["median_cost"]),
            frac_walked=float(info["frac_walked"]),
            cost=float(info["generation_best_cost"]),
        )
        return self._state(inner), step

    def result(self, state: State, k: int) -> list[Candidate]:
        """The k best distinct points found, best first, labelled NAME-1, NAME-2, ..."""
        xs, costs = ga.top_candidates(state.inner, k)
        return [
            Candidate(f"{self.name}-{i + 1}", x, float(c))
            for i, (x, c) in enumerate(zip(xs, costs))
        ]

    def to_doc(self, state: State) -> list[np.ndarray]:
        return ga.to_numpy(state.inner)

    def from_doc(self, doc: list[np.ndarray], dim: int) -> State:
        return self._state(ga.from_numpy(doc, dim, self.cfg.ga))

    def _state(self, inner: ga.GAState) -> State:
        generations = int(inner.generation)
        summary = {
            "algorithm": self.algorithm,
            "generations": generations,
            "best_cost": float(inner.best_cost),
            "timestep_s": float(self.cfg.simulation.timestep_s),
        }
        return State(inner, generations, self.cfg.ga.generations, summary)


@dataclasses.dataclass(frozen=True)
class DiscoveryStage:
    """MAP-Elites (`walkopt.opt.discovery`) for a fixed number of generations, from a population
    around the previous stage's best points (the objective's start point in the first stage)."""

    cfg: Config
    name: str = "discovery"
    index: int = 0
    attempt: int = 0
    start_from: int | None = None

    @property
    def algorithm(self) -> str:
        return "MAP-Elites"

    @property
    def starts(self) -> int:
        return self.cfg.discovery.starts

    @property
    def init_evaluations(self) -> int:
        return self.cfg.discovery.batch

    def init(self, objective: Objective, start: list[Candidate]) -> State:
        """Evaluate the initial population around the previous stage's best `discovery.starts`
        points (or objective.x0, when `start` is empty)."""
        centers = [c.x for c in start[: self.starts]] if start else [objective.x0]
        return self._state(discovery.init(objective, self.cfg, np.asarray(centers, np.float32)))

    def step(self, objective: Objective, state: State) -> tuple[State, Step]:
        """One generation."""
        inner, row = discovery.generation(objective, self.cfg, state.inner)
        counted = {k: row.pop(k) for k in COUNTS if k in row}
        step = _counted(self.name, inner.generation, self.cfg.discovery.batch, counted, **row)
        return self._state(inner), step

    def result(self, state: State, k: int) -> list[Candidate]:
        return discovery.result(state.inner, k, self.name)

    def to_doc(self, state: State) -> dict:
        return discovery.to_doc(state.inner)

    def from_doc(self, doc: dict, dim: int) -> State:
        return self._state(discovery.from_doc(doc, self.cfg, dim))

    def _state(self, inner: discovery.DiscoveryState) -> State:
        a = inner.archive
        summary = {
            "algorithm": self.algorithm,
            "generations": inner.generation,
            "best_cost": float(a.cost[a.filled].min()),
            "cells": int(a.filled.size),
            "walker_cells": int(a.walked.sum()),
            "timestep_s": float(self.cfg.simulation.timestep_s),
        }
        return State(inner, inner.generation, self.cfg.discovery.generations, summary)


SEARCH_STAGES = (GAStage, DiscoveryStage)
"""The stages that search a population (their results go to the pick; the display shows the
fraction walking)."""


@dataclasses.dataclass(frozen=True)
class RefineProgress:
    """The refinement stage: its start points, the one in progress and the finished ones."""

    starts: np.ndarray  # [k, dim]
    index: int  # start point in progress
    current: refine.RefineState | None  # None: not started yet
    results: tuple[dict, ...]  # finished: {"x", "cost", "walked"}


@dataclasses.dataclass(frozen=True)
class RefineStage:
    """Gradient refinement of the previous stage's best `refine.top_k` points, one after another."""

    cfg: Config
    name: str = "refine"
    attempt: int = 0
    start_from: int | None = None
    init_evaluations: int = 0  # each start point is evaluated in its first `step`

    @property
    def algorithm(self) -> str:
        return self.cfg.refine.method

    @property
    def starts(self) -> int:
        return self.cfg.refine.top_k

    def init(self, objective: Objective, start: list[Candidate]) -> State:
        """Take the best `top_k` start points (none if the refinement is off)."""
        r = self.cfg.refine
        k = 0 if r.method == "none" or r.iterations == 0 else r.top_k
        starts = np.asarray([c.x for c in start[:k]], np.float32).reshape(-1, objective.dim)
        return self._state(RefineProgress(starts, 0, None, ()))

    def step(self, objective: Objective, state: State) -> tuple[State, Step]:
        """One iteration on the current start point (started first if it is new)."""
        r, at = self.cfg.refine, state.inner
        current, rollouts, evaluations = at.current, refine.rollouts_per_step(r), 1
        if current is None:
            current = jax.block_until_ready(refine.refine_init(objective, at.starts[at.index], r))
            rollouts, evaluations = 2 * rollouts, 2
        current, info = refine.refine_step(objective, current, r)
        current = jax.block_until_ready(current)
        values = {
            "best_cost": float(current.cost),
            "frac_walked": float(current.walked),
            "cost": float(info["candidate_cost"]),
            "followed_value": float(info["value"]),
            "grad_norm": float(info["grad_norm"]),
            "accepted": bool(info["accepted"]),
        }
        step = Step(
            f"{self.name}-{at.index + 1}", int(current.iteration), values, rollouts, evaluations
        )
        if int(current.iteration) < r.iterations and not bool(current.done):
            return self._state(dataclasses.replace(at, current=current)), step
        finished = {
            "x": np.asarray(jax.nn.sigmoid(current.z)),
            "cost": float(current.cost),
            "walked": bool(current.walked),
        }
        at = RefineProgress(at.starts, at.index + 1, None, (*at.results, finished))
        return self._state(at), step

    def result(self, state: State, k: int) -> list[Candidate]:
        """Every refined point, labelled NAME-1, NAME-2, ... in the order of their starts."""
        return [
            Candidate(f"{self.name}-{i + 1}", np.asarray(r["x"]), r["cost"])
            for i, r in enumerate(state.inner.results)
        ]

    def to_doc(self, state: State) -> dict:
        at = state.inner
        return {
            "starts": at.starts,
            "index": at.index,
            "current": None if at.current is None else refine.to_numpy(at.current),
            "results": list(at.results),
        }

    def from_doc(self, doc: dict, dim: int) -> State:
        current = doc["current"]
        if current is not None:
            current = refine.from_numpy(current, dim, self.cfg.refine)
        starts = np.asarray(doc["starts"], np.float32).reshape(-1, dim)
        return self._state(
            RefineProgress(starts, int(doc["index"]), current, tuple(doc["results"]))
        )

    def _state(self, inner: RefineProgress) -> State:
        iterations = self.cfg.refine.iterations
        current = 0 if inner.current is None else int(inner.current.iteration)
        summary = {
            "method": self.algorithm,
            "refined": len(inner.results),
            "best_cost": min((r["cost"] for r in inner.results), default=None),
        }
        return State(
            inner, inner.index * iterations + current, len(inner.starts) * iterations, summary
        )


def stages(cfg: Config) -> tuple[Stage, ...]:
    """The stages a config may run, in order: its GA stages, each around the previous one's
    result, then the refinement with the last one's settings; then, for each of `pick.restarts`
    restarts N, the last GA stage and the refinement again at the time step / 2^N (named
    <stage>_rN, <refine>_rN), around the same start and with the same key as the first time."""
    configs = cfg.stage_configs()
    n = len(configs)
    kind = [{"ga": GAStage, "discovery": DiscoveryStage}[cfg.stage_kind(i)] for i in range(n)]
    plan: list[Stage] = [
        kind[i](c, name, i, 0, i - 1 if i else None) for i, (name, c) in enumerate(configs)
    ]
    plan.append(RefineStage(configs[-1][1], "refine", 0, n - 1))
    name, last = configs[-1]
    for attempt in range(1, cfg.pick.restarts + 1):
        c = last.half_timestep(attempt)
        plan.append(kind[-1](c, f"{name}_r{attempt}", n - 1, attempt, n - 2 if n > 1 else None))
        plan.append(RefineStage(c, f"refine_r{attempt}", attempt, len(plan) - 1))
    return tuple(plan)
