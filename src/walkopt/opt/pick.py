"""The final pick of a search: the best candidates re-run alone, cheapest first; the first that walks
(and passes the check, if one is given: its gait converged at half the time step).

A candidate scored inside a population batch can fall when it is rolled out alone: float32 roundoff
of another batch layout decides the fate of a walker on the edge of falling (README, "Robust
walkers"). A results folder must report what `walkopt.evaluate` reproduces, so the search's best
candidates (the GA's and the refinement's) are re-run one at a time, in order of their search cost,
and the first that completes its gait cycles alone (and passes the check) is the result. If a
walker fails the check and no later candidate passes it, the first walker is the result; if none
walks, the cheapest is. The pick can be stopped between candidates; a stopped pick has no result
and is run again whole.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import jax
import jax.numpy as jnp
import numpy as np


@dataclasses.dataclass(frozen=True)
class Candidate:
    """A point of the normalized box with the cost the search gave it."""

    label: str  # where it comes from: "ga-1" (the GA's best), "ga-2", ..., "refine-1", ...
    x: np.ndarray
    search_cost: float


@dataclasses.dataclass(frozen=True)
class Pick:
    """The chosen candidate, its cost and walking re-run alone, its check, every candidate re-run."""

    candidate: Candidate
    cost: float
    walked: bool
    tried: tuple[dict, ...]
    check: dict | None = None  # the chosen walker's check (None: no check, or it did not walk)

    @property
    def passed(self) -> bool:
        """It walks alone and passes the check (if there was one)."""
        return self.walked and (self.check is None or bool(self.check["converged"]))


def to_doc(p: Pick) -> dict:
    """A pick as builtins and numpy arrays, for a checkpoint."""
    c = p.candidate
    return {
        "label": c.label,
        "x": np.asarray(c.x, np.float32),
        "search_cost": c.search_cost,
        "cost": p.cost,
        "walked": p.walked,
        "tried": [dict(t) for t in p.tried],
        "check": p.check,
    }


def from_doc(doc: dict) -> Pick:
    """Inverse of `to_doc`."""
    c = Candidate(str(doc["label"]), np.asarray(doc["x"], np.float32), float(doc["search_cost"]))
    tried = tuple(dict(t) for t in doc["tried"])
    return Pick(c, float(doc["cost"]), bool(doc["walked"]), tried, doc["check"])


def pick(
    evaluate: Callable[[jax.Array], dict[str, jax.Array]],
    candidates: Sequence[Candidate],
    limit: int,
    check: Callable[[np.ndarray], dict] | None = None,
    stop: Callable[[], bool] = lambda: False,
) -> Pick | None:
    """Re-run up to `limit` distinct candidates alone, cheapest search cost first, until one walks
    and passes `check` (its result's "converged"); None if `stop()` turns True before the end."""
    seen: set[bytes] = set()
    order = []
    for c in sorted(candidates, key=lambda c: c.search_cost):
        key = np.asarray(c.x, np.float32).tobytes()
        if key not in seen:
            seen.add(key)
            order.append(c)
    tried: list[dict] = []
    first_walker: Pick | None = None
    for c in order[: max(limit, 1)]:
        if stop():
            return None
        m = evaluate(jnp.asarray(c.x, jnp.float32)[None])
        cost, walked = float(np.asarray(m["cost"])[0]), bool(np.asarray(m["walked"])[0])
        tried.append(
            {"label": c.label, "search_cost": c.search_cost, "cost": cost, "walked": walked}
        )
        if not walked:
            continue
        result = None if check is None else check(np.asarray(c.x, np.float32))
        if result is not None:
            tried[-1]["converged"] = result["converged"]
        chosen = Pick(c, cost, True, (), result)
        if result is None or result["converged"]:
            return dataclasses.replace(chosen, tried=tuple(tried))
        first_walker = first_walker or chosen
    if first_walker is not None:
        return dataclasses.replace(first_walker, tried=tuple(tried))
    return Pick(order[0], tried[0]["cost"], False, tuple(tried))
