"""The evolution stage: an evosax genetic algorithm (or, after the first stage, a
distribution-based strategy) in the normalized box.

evosax minimizes and has no bounds: each generation asks, clips to [0, 1], evaluates, sanitizes
(NaN/Inf -> FALL_COST) and tells the clipped population; asking and telling are one compiled call
each, compiled once per configuration. The best point so far is kept in `GAState`, so the best
cost never increases. evosax's SimpleGA is not elitist, so for the GAs that point is re-injected
in place of the worst member whenever the new generation found nothing better; a distribution
(CMA-ES, SNES, PGPE) is told only its own samples, its mean starting at the best initial member.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import optax
from evosax.algorithms import (
    CMA_ES,
    GESMR_GA,
    MR15_GA,
    PGPE,
    SAMR_GA,
    SNES,
    Sep_CMA_ES,
    SimpleGA,
)
from evosax.algorithms.base import EvolutionaryAlgorithm
from evosax.algorithms.distribution_based.base import DistributionBasedAlgorithm
from flax import struct

from walkopt.config import GA
from walkopt.mesh import synced
from walkopt.opt.checkpoint import state_from_numpy, state_to_numpy
from walkopt.opt.objective import Objective, counts, sanitize
from walkopt.opt.sharding import constrain_population, place_replicated, replicate

Evaluate = Callable[[jax.Array], dict[str, jax.Array]]


@struct.dataclass
class GAState:
    """Everything the GA carries from one generation to the next."""

    es_state: Any
    es_params: Any
    key: jax.Array
    best_x: jax.Array
    best_cost: jax.Array
    x: jax.Array
    """The last population told, [P, dim], and its sanitized costs `cost` [P]."""
    cost: jax.Array
    generation: jax.Array
    algorithm: EvolutionaryAlgorithm = struct.field(pytree_node=False)


def gesmr_groups(population: int) -> int:
    """Mutation-rate groups for GESMR: the largest divisor of (population - 1) <= its square root.

    GESMR (Kumar 2022) keeps one unmutated elite and splits the other population - 1 members into
    equal groups, each with its own mutation std; this balances the number of groups against the
    members that judge each group's std.
    """
    n = population - 1
    return max(d for d in range(1, math.isqrt(n) + 1) if n % d == 0)


def make_algorithm(cfg: GA, dim: int) -> tuple[EvolutionaryAlgorithm, Any]:
    """The evosax algorithm named by `cfg.algorithm` and its params."""
    algorithm = _algorithm(cfg.algorithm, cfg.population, cfg.mutation_std, cfg.elite_ratio, dim)
    params = algorithm.default_params
    if cfg.algorithm != "SimpleGA":
        params = params.replace(std_init=cfg.mutation_std)
    return algorithm, params


@functools.lru_cache(maxsize=32)
def _algorithm(
    name: str, population: int, mutation_std: float, elite_ratio: float, dim: int
) -> EvolutionaryAlgorithm:
    """One instance per setting that shapes the compiled generation (the jit cache keys on it)."""
    solution = jnp.zeros(dim)
    if name == "SimpleGA":
        algorithm = SimpleGA(
            population, solution, std_schedule=optax.constant_schedule(mutation_std)
        )
    elif name == "GESMR_GA":
        algorithm = GESMR_GA(population, solution, num_groups=gesmr_groups(population))
    elif name in DISTRIBUTIONS:
        return DISTRIBUTIONS[name](population, solution)  # evosax's own elite ratio and rates
    else:
        algorithm = {"MR15_GA": MR15_GA, "SAMR_GA": SAMR_GA}[name](population, solution)
    algorithm.elite_ratio = elite_ratio
    return algorithm


DISTRIBUTIONS = {"CMA_ES": CMA_ES, "Sep_CMA_ES": Sep_CMA_ES, "SNES": SNES, "PGPE": PGPE}


def _is_distribution(algorithm: EvolutionaryAlgorithm) -> bool:
    return isinstance(algorithm, DistributionBasedAlgorithm)


def _strong(tree: Any) -> Any:
    """Cast every leaf to a strongly typed array of its dtype (evosax init leaves weak types)."""
    return jax.tree.map(lambda a: jnp.asarray(a, jnp.asarray(a).dtype), tree)


def _assemble(key: jax.Array, cfg: GA, x: jax.Array, cost: jax.Array, dim: int) -> GAState:
    """GAState from an evaluated population `x` [P, dim] with sanitized `cost` [P]."""
    key, k_es = jax.random.split(key)
    algorithm, params = make_algorithm(cfg, dim)
    best = jnp.argmin(cost)
    if _is_distribution(algorithm):
        es_state = algorithm.init(k_es, x[best], params)
    else:
        es_state = algorithm.init(k_es, x, cost, params)
    state = GAState(
        es_state=es_state,
        es_params=params,
        key=key,
        best_x=x[best],
        best_cost=cost[best],
        x=x,
        cost=cost,
        generation=jnp.asarray(0, jnp.int32),
        algorithm=algorithm,
    )
    return place_replicated(_strong(state))


def init(
    key: jax.Array, objective: Objective, cfg: GA, centers: np.ndarray | None = None
) -> GAState:
    """Evaluate an initial population around objective.x0 (x0 itself is member 0), or around
    each of `centers` [m, dim] in turn (member i around center i mod m; members 0..m-1 the
    centers themselves)."""
    key, k_pop = jax.random.split(key)
    if centers is None:
        centers = np.asarray(objective.x0, np.float32)[None]
    m = min(len(centers), cfg.population)
    around = jnp.asarray(
        np.resize(np.asarray(centers[:m], np.float32), (cfg.population, objective.dim))
    )
    noise = cfg.init_std * jax.random.normal(k_pop, (cfg.population, objective.dim))
    x = jnp.clip(around + noise, 0.0, 1.0).at[:m].set(around[:m])
    cost = sanitize(objective.evaluate(x)["cost"])
    return _assemble(key, cfg, x, cost, objective.dim)


def template(dim: int, cfg: GA) -> GAState:
    """A GAState of the right structure, shapes and dtypes (for restoring a checkpoint)."""
    x = jnp.zeros((cfg.population, dim), jnp.float32)
    return _assemble(jax.random.PRNGKey(0), cfg, x, jnp.zeros(cfg.population), dim)


def to_numpy(state: GAState) -> list[np.ndarray]:
    """The state's arrays, for a checkpoint."""
    return state_to_numpy(state)


def from_numpy(leaves: list[np.ndarray], dim: int, cfg: GA) -> GAState:
    """Inverse of `to_numpy`; raises ValueError if the arrays do not fit this config."""
    return place_replicated(state_from_numpy(leaves, template(dim, cfg), "GA state"))


@synced
@jax.jit
def _ask(state: GAState) -> tuple[jax.Array, GAState]:
    """New population, clipped to the box and split over the devices."""
    key, k_ask = jax.random.split(state.key)
    x, es_state = state.algorithm.ask(k_ask, state.es_state, state.es_params)
    x = constrain_population(jnp.clip(x, 0.0, 1.0))
    return x, replicate(state.replace(es_state=_strong(es_state), key=key))


@synced
@jax.jit
def _tell(
    state: GAState, x: jax.Array, raw_cost: jax.Array, raw_walked: jax.Array
) -> tuple[GAState, dict[str, jax.Array]]:
    """Sanitize; for a GA, re-inject the best so far in place of the worst if nothing beat it;
    tell."""
    key, k_tell = jax.random.split(state.key)
    cost = sanitize(raw_cost)
    walked = raw_walked & jnp.isfinite(raw_cost)

    best, worst = jnp.argmin(cost), jnp.argmax(cost)
    keep_old = state.best_cost < cost[best]
    x_told, cost_told = x, cost
    if not _is_distribution(state.algorithm):
        x_told = x.at[worst].set(jnp.where(keep_old, state.best_x, x[worst]))
        cost_told = cost.at[worst].set(jnp.where(keep_old, state.best_cost, cost[worst]))
    es_state, _ = state.algorithm.tell(k_tell, x_told, cost_told, state.es_state, state.es_params)

    state = state.replace(
        es_state=_strong(es_state),
        key=key,
        best_x=jnp.where(keep_old, state.best_x, x[best]),
        best_cost=jnp.minimum(state.best_cost, cost[best]),
        x=x_told,
        cost=cost_told,
        generation=state.generation + 1,
    )
    info = {
        "best_cost": state.best_cost,
        "generation_best_cost": cost[best],
        "median_cost": jnp.median(cost),
        "frac_walked": jnp.mean(walked),
        "cost": cost,
    }
    return replicate((state, info))


def generation(state: GAState, evaluate: Evaluate) -> tuple[GAState, dict[str, jax.Array]]:
    """One generation: ask -> clip (jitted) -> evaluate -> sanitize -> elitism -> tell (jitted).

    `evaluate` runs between the two compiled halves, so it may be a jitted function or host code
    (the walking objective compacts its batch on the host as walkers fall); with a jitted one the
    three calls are dispatched asynchronously, without a host round trip.
    """
    x, state = _ask(state)
    metrics = evaluate(x)
    state, info = _tell(state, x, jnp.asarray(metrics["cost"]), jnp.asarray(metrics["walked"]))
    return state, info | counts(metrics)


def top_candidates(state: GAState, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Up to k distinct points, best first, and their costs: the best so far, then the population."""
    order = np.argsort(np.asarray(state.cost), kind="stable")
    pool = np.concatenate([np.asarray(state.best_x)[None], np.asarray(state.x)[order]])
    costs = np.concatenate([[float(state.best_cost)], np.asarray(state.cost)[order]])
    _, first = np.unique(pool, axis=0, return_index=True)
    keep = np.sort(first)[:k]
    return pool[keep], costs[keep]
