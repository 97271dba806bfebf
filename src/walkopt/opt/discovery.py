"""The discovery stage: MAP-Elites (`opt/archive.py`) over two gait descriptors, so that the search
keeps gaits of every speed and step length alive instead of polishing one island.

It starts from a population of `discovery.batch` candidates around the start point (or around
the previous stage's best `discovery.starts` points, which it re-scores: a map at 10 gait cycles
from a map at 3); each
generation asks `batch` Iso+LineDD mutations of archive members, scores them with the stage's
objective (fallers are cheap: a rollout stops at the fall) and keeps the cheapest per cell. Its
result is the archive's cheapest cells, which the next stage starts around (`ga.starts`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from walkopt.config import Config
from walkopt.opt import archive
from walkopt.opt.objective import Objective, counts, sanitize
from walkopt.opt.pick import Candidate

Metrics = dict[str, np.ndarray]
DESCRIPTORS: dict[str, Callable[[np.ndarray, Metrics], np.ndarray]] = {
    "speed_m_s": lambda x, m: m["distance_m"] / m["sim_time_s"],
    "step_length_m": lambda x, m: m["distance_m"] / np.maximum(m["steps"], 1),
    "knee_stop_share": lambda x, m: m["knee_stop_share"],
    "knee_peak_pct": lambda x, m: m["knee_peak_pct"],
    "knee_peak_deg": lambda x, m: m["knee_peak_deg"],
    "hip_swing_peak_deg": lambda x, m: m["hip_swing_peak_deg"],
    "thigh_swing_peak_deg": lambda x, m: m["thigh_swing_peak_deg"],
    "coordinate_0": lambda x, m: x[:, 0],
    "coordinate_1": lambda x, m: x[:, 1],
}
"""Each descriptor of a batch x [P, dim] from its metrics: the scored rollout's distance over its
time and over its steps, the stop's share of its stance knee moment (a faller's too), when its
stance knee flexion peaks (% of the cycle) and how far (deg), its swing hip flexion peak and its
swing thigh's peak from the vertical (deg; the four 0 for a rollout without a counted cycle), or a
test problem's first coordinates. Any other descriptor is a parameter's name (the config allows
the walking model's): its physical value, from the objective's `parameters`."""


@dataclasses.dataclass(frozen=True)
class DiscoveryState:
    """The archive (its `extra`: each member's c_mt) after `generation` generations (0: the
    initial population)."""

    archive: archive.Archive
    generation: int


def grid(cfg: Config) -> archive.Grid:
    """The archive's grid of the stage's settings."""
    d = cfg.discovery
    return archive.Grid(tuple(d.lower), tuple(d.upper), tuple(d.bins))


def _describe(name: str, x: np.ndarray, m: Metrics, objective: Objective) -> np.ndarray:
    """Descriptor `name` of the batch x [P, dim]: one of `DESCRIPTORS`, else the physical value
    of the objective's parameter of that name."""
    if name in DESCRIPTORS:
        return DESCRIPTORS[name](x, m)
    return np.asarray(objective.parameters(x)[name])


def _score(m: dict, x: np.ndarray, cfg: Config, objective: Objective) -> tuple[np.ndarray, ...]:
    """Cost, descriptors [P, 2], walked and c_mt (NaN for a faller or a test problem) of the
    candidates x from their metrics m."""
    m = {k: np.asarray(v) for k, v in m.items()}
    cost = np.asarray(sanitize(m["cost"]), np.float64)
    names = cfg.discovery.descriptors
    desc = np.stack([_describe(name, x, m, objective) for name in names], axis=1)
    walked = np.asarray(m["walked"], bool) & np.isfinite(m["cost"])
    c_mt = np.where(walked, m.get("cost_of_transport", np.full(len(x), np.nan)), np.nan)
    return cost, desc.astype(np.float64), walked, c_mt.astype(np.float64)


def _insert(
    state: DiscoveryState, cfg: Config, x: np.ndarray, scored: tuple[np.ndarray, ...], gen: int
) -> tuple[DiscoveryState, int]:
    """The state after placing a scored batch; how many cells changed."""
    new, changed = archive.insert(state.archive, grid(cfg), x, *scored)
    return DiscoveryState(new, gen), changed


def init(objective: Objective, cfg: Config, centers: np.ndarray) -> DiscoveryState:
    """Evaluate `discovery.batch` candidates into an empty archive: the centers [n, dim] themselves
    (at most `batch` of them), then N(0, init_std) copies around each center in turn."""
    d = cfg.discovery
    rng = np.random.default_rng([d.seed, 0])
    centers = np.asarray(centers, np.float64).reshape(-1, objective.dim)[: d.batch]
    noise = rng.normal(0.0, d.init_std, (d.batch, objective.dim))
    x = np.clip(centers[np.arange(d.batch) % len(centers)] + noise, 0.0, 1.0).astype(np.float32)
    x[: len(centers)] = centers
    state = DiscoveryState(archive.empty(grid(cfg), objective.dim, 2), 0)
    return _insert(state, cfg, x, _score(objective.evaluate(x), x, cfg, objective), 0)[0]


def generation(
    objective: Objective, cfg: Config, state: DiscoveryState
) -> tuple[DiscoveryState, dict]:
    """One generation: ask, score, insert; its history row."""
    d = cfg.discovery
    gen = state.generation + 1
    rng = np.random.default_rng([d.seed, gen])
    x = archive.ask(rng, state.archive, d.batch, d.iso_std, d.line_std, d.walker_share)
    m = objective.evaluate(x)
    scored = _score(m, x, cfg, objective)
    state, changed = _insert(state, cfg, x, scored, gen)
    cost, _, walked, _ = scored
    a = state.archive
    row = {
        "best_cost": float(a.cost[a.filled].min()),
        "median_cost": float(np.median(cost)),
        "frac_walked": float(walked.mean()),
        "cost": float(cost.min()),
        "cells": int(a.filled.size),
        "walker_cells": int(a.walked.sum()),
        "improved_cells": changed,
        **counts(m),
    }
    return state, row


def result(state: DiscoveryState, k: int, name: str) -> list[Candidate]:
    """The k cheapest cells' members, cheapest first, labelled NAME-1, NAME-2, ..."""
    a = state.archive
    return [
        Candidate(f"{name}-{i + 1}", a.x[c].copy(), float(a.cost[c]))
        for i, c in enumerate(archive.best(a, k))
    ]


def to_doc(state: DiscoveryState) -> dict:
    return {"archive": state.archive.to_doc(), "generation": state.generation}


def from_doc(doc: dict, cfg: Config, dim: int) -> DiscoveryState:
    """Inverse of `to_doc`; raises ValueError if it does not fit the settings."""
    return DiscoveryState(
        archive.Archive.from_doc(doc["archive"], grid(cfg), dim), int(doc["generation"])
    )


def table(state: DiscoveryState, cfg: Config) -> list[dict]:
    """The archive as rows (map.csv): cell, its center, the member's descriptors, cost, c_mt,
    walked and normalized point, cheapest first."""
    a = state.archive
    names = cfg.discovery.descriptors
    centers = grid(cfg).centers()
    rows = []
    for c in archive.best(a, a.filled.size):
        row = {"cell": int(c)}
        row.update({f"cell_{n}": float(v) for n, v in zip(names, centers[c], strict=True)})
        row.update({n: float(v) for n, v in zip(names, a.desc[c], strict=True)})
        row.update(cost=float(a.cost[c]), c_mt=float(a.extra[c]), walked=bool(a.walked[c]))
        row.update({f"x{i}": float(v) for i, v in enumerate(a.x[c])})
        rows.append(row)
    return rows
