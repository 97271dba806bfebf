"""The search's stages behind one protocol: `init`, `step`, `done`, `result`, checkpoint both ways
(`to_doc`, `from_doc`): GA stages, discovery (MAP-Elites) stages and the gradient refinement.

A stage owns its state (a pytree or a small host record), returned from every call and never kept
in the stage object. `step` advances it by one unit of work (a GA generation, a refinement
iteration) and returns the history row of that unit (built by `history_row`). `result` hands the
best points on: to the next stage as its start, and to the final pick.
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


class Stage(Protocol):
    """One stage of a search."""

    cfg: Config  # its settings (a GA stage's: the top level with its section overrides merged in)
    name: str  # history rows and progress
    attempt: int  # 0: the first run of the stages; N: restart N (`pick.restarts`)
    start_from: int | None  # the plan index whose result it starts around (None: the start point)
    description: str  # progress display
    init_evaluations: int  # evaluations `init` spends
    starts: int  # how many of the previous stage's best points `init` takes

    def init(self, objective: Objective, start: list[Candidate]) -> Any: ...
    def step(self, objective: Objective, state: Any) -> tuple[Any, dict]: ...
    def done(self, state: Any) -> bool: ...
    def progress(self, state: Any) -> tuple[int, int]: ...
    def result(self, state: Any, k: int) -> list[Candidate]: ...
    def summary(self, state: Any) -> dict: ...
    def to_doc(self, state: Any) -> Any: ...
    def from_doc(self, doc: Any, dim: int) -> Any: ...


def history_row(stage: str, iteration: int, rollouts: int, evaluations: int, **values: Any) -> dict:
    """A step's history row: the fields every stage gives around the stage's own `values`."""
    return {
        "stage": stage,
        "iteration": iteration,
        **values,
        "rollouts": rollouts,
        "evaluations": evaluations,
    }


def counted_row(
    stage: str, iteration: int, candidates: int, counted: Mapping[str, float], **values: Any
) -> dict:
    """The history row of a step that scored `candidates`, with the rollouts and simulated seconds
    the objective counted for them (`COUNTS` of `counted`), where it counts them."""
    simulated = {"simulated_s": counted["simulated_s"]} if "simulated_s" in counted else {}
    rollouts = round(counted.get("rollouts", candidates))
    return history_row(stage, iteration, rollouts, candidates, **simulated, **values)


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
    def description(self) -> str:
        return f"{self.name} ({self.cfg.ga.algorithm})"

    @property
    def init_evaluations(self) -> int:
        return self.cfg.ga.population

    @property
    def starts(self) -> int:
        return self.cfg.ga.starts

    def init(self, objective: Objective, start: list[Candidate]) -> ga.GAState:
        """Evaluate the initial population around the best start point (or objective.x0, when
        `start` is empty)."""
        key = jax.random.PRNGKey(self.cfg.ga.seed)
        if self.index:
            key = jax.random.fold_in(key, self.index)
        centers = None
        if start:
            centers = np.stack([np.asarray(c.x, np.float32) for c in start[: self.cfg.ga.starts]])
        return jax.block_until_ready(ga.init(key, objective, self.cfg.ga, centers))

    def step(self, objective: Objective, state: ga.GAState) -> tuple[ga.GAState, dict]:
        """One generation; its history row."""
        state, info = ga.generation(state, objective.evaluate)
        state = jax.block_until_ready(state)
        population = self.cfg.ga.population
        row = counted_row(
            self.name,
            int(state.generation),
            population,
            info,
            best_cost=float(info["best_cost"]),
            median_cost=float(info["median_cost"]),
            frac_walked=float(info["frac_walked"]),
            cost=float(info["generation_best_cost"]),
        )
        return state, row

    def done(self, state: ga.GAState) -> bool:
        return int(state.generation) >= self.cfg.ga.generations

    def progress(self, state: ga.GAState) -> tuple[int, int]:
        return int(state.generation), self.cfg.ga.generations

    def result(self, state: ga.GAState, k: int) -> list[Candidate]:
        """The k best distinct points found, best first, labelled ga-1, ga-2, ..."""
        xs, costs = ga.top_candidates(state, k)
        return [
            Candidate(f"{self.name}-{i + 1}", x, float(c))
            for i, (x, c) in enumerate(zip(xs, costs))
        ]

    def summary(self, state: ga.GAState) -> dict:
        return {
            "stage": self.name,
            "algorithm": self.cfg.ga.algorithm,
            "generations": int(state.generation),
            "best_cost": float(state.best_cost),
            "timestep_s": float(self.cfg.simulation.timestep_s),
        }

    def to_doc(self, state: ga.GAState) -> list[np.ndarray]:
        return ga.to_numpy(state)

    def from_doc(self, doc: list[np.ndarray], dim: int) -> ga.GAState:
        return ga.from_numpy(doc, dim, self.cfg.ga)


@dataclasses.dataclass(frozen=True)
class DiscoveryStage:
    """MAP-Elites (`walkopt.opt.discovery`) for a fixed number of generations, from a population
    around the previous stage's best point (the objective's start point in the first stage)."""

    cfg: Config
    name: str = "discovery"
    index: int = 0
    attempt: int = 0
    start_from: int | None = None

    @property
    def description(self) -> str:
        return f"{self.name} (MAP-Elites)"

    @property
    def init_evaluations(self) -> int:
        return self.cfg.discovery.batch

    @property
    def starts(self) -> int:
        return self.cfg.discovery.starts

    def init(self, objective: Objective, start: list[Candidate]) -> discovery.DiscoveryState:
        """Evaluate the initial population around the previous stage's best `discovery.starts`
        points (or objective.x0, when `start` is empty)."""
        centers = [c.x for c in start[: self.starts]] if start else [objective.x0]
        return discovery.init(objective, self.cfg, np.asarray(centers, np.float32))

    def step(
        self, objective: Objective, state: discovery.DiscoveryState
    ) -> tuple[discovery.DiscoveryState, dict]:
        state, row = discovery.generation(objective, self.cfg, state)
        counted = {k: row.pop(k) for k in COUNTS if k in row}
        return state, counted_row(
            self.name, state.generation, self.cfg.discovery.batch, counted, **row
        )

    def done(self, state: discovery.DiscoveryState) -> bool:
        return state.generation >= self.cfg.discovery.generations

    def progress(self, state: discovery.DiscoveryState) -> tuple[int, int]:
        return state.generation, self.cfg.discovery.generations

    def result(self, state: discovery.DiscoveryState, k: int) -> list[Candidate]:
        return discovery.result(state, k, self.name)

    def summary(self, state: discovery.DiscoveryState) -> dict:
        a = state.archive
        return {
            "stage": self.name,
            "algorithm": "MAP-Elites",
            "generations": state.generation,
            "best_cost": float(a.cost[a.filled].min()),
            "cells": int(a.filled.size),
            "walker_cells": int(a.walked.sum()),
            "timestep_s": float(self.cfg.simulation.timestep_s),
        }

    def to_doc(self, state: discovery.DiscoveryState) -> dict:
        return discovery.to_doc(state)

    def from_doc(self, doc: dict, dim: int) -> discovery.DiscoveryState:
        return discovery.from_doc(doc, self.cfg, dim)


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

    @property
    def description(self) -> str:
        return f"refine {self.cfg.refine.method}"

    init_evaluations: int = 0  # each start point is evaluated in its first `step`

    @property
    def starts(self) -> int:
        return self.cfg.refine.top_k

    def init(self, objective: Objective, start: list[Candidate]) -> RefineProgress:
        """Take the best `top_k` start points (none if the refinement is off)."""
        r = self.cfg.refine
        k = 0 if r.method == "none" or r.iterations == 0 else r.top_k
        starts = np.asarray([c.x for c in start[:k]], np.float32).reshape(-1, objective.dim)
        return RefineProgress(starts, 0, None, ())

    def step(self, objective: Objective, state: RefineProgress) -> tuple[RefineProgress, dict]:
        """One iteration on the current start point (started first if it is new)."""
        r = self.cfg.refine
        current, rollouts, evaluations = state.current, refine.rollouts_per_step(r), 1
        if current is None:
            current = jax.block_until_ready(
                refine.refine_init(objective, state.starts[state.index], r)
            )
            rollouts, evaluations = 2 * rollouts, 2
        current, info = refine.refine_step(objective, current, r)
        current = jax.block_until_ready(current)
        row = history_row(
            f"{self.name}-{state.index + 1}",
            int(current.iteration),
            rollouts,
            evaluations,
            best_cost=float(current.cost),
            frac_walked=float(current.walked),
            cost=float(info["candidate_cost"]),
            followed_value=float(info["value"]),
            grad_norm=float(info["grad_norm"]),
            accepted=bool(info["accepted"]),
        )
        if int(current.iteration) < r.iterations and not bool(current.done):
            return dataclasses.replace(state, current=current), row
        finished = {
            "x": np.asarray(jax.nn.sigmoid(current.z)),
            "cost": float(current.cost),
            "walked": bool(current.walked),
        }
        return RefineProgress(state.starts, state.index + 1, None, (*state.results, finished)), row

    def done(self, state: RefineProgress) -> bool:
        return state.index >= len(state.starts)

    def progress(self, state: RefineProgress) -> tuple[int, int]:
        iterations = self.cfg.refine.iterations
        current = 0 if state.current is None else int(state.current.iteration)
        return state.index * iterations + current, len(state.starts) * iterations

    def result(self, state: RefineProgress, k: int) -> list[Candidate]:
        """Every refined point, labelled refine-1, refine-2, ... in the order of their starts."""
        return [
            Candidate(f"{self.name}-{i + 1}", np.asarray(r["x"]), r["cost"])
            for i, r in enumerate(state.results)
        ]

    def summary(self, state: RefineProgress) -> dict:
        return {
            "stage": self.name,
            "method": self.cfg.refine.method,
            "refined": len(state.results),
            "best_cost": min((r["cost"] for r in state.results), default=None),
        }

    def to_doc(self, state: RefineProgress) -> dict:
        return {
            "starts": state.starts,
            "index": state.index,
            "current": None if state.current is None else refine.to_numpy(state.current),
            "results": list(state.results),
        }

    def from_doc(self, doc: dict, dim: int) -> RefineProgress:
        current = doc["current"]
        return RefineProgress(
            starts=np.asarray(doc["starts"], np.float32).reshape(-1, dim),
            index=int(doc["index"]),
            current=None if current is None else refine.from_numpy(current, dim, self.cfg.refine),
            results=tuple(doc["results"]),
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
