"""Population sharding over every device of every process (on the mesh of `walkopt.mesh`), and
joining a multi-process run."""

from __future__ import annotations

import os
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax.experimental import multihost_utils
from jax.sharding import NamedSharding, PartitionSpec

from walkopt.mesh import mesh, population_sharding
from walkopt.opt.objective import Objective


def constrain_population(x: jax.Array) -> jax.Array:
    """Inside jit: ask XLA to split the population `x` [P, dim] over the devices."""
    sharding = population_sharding(x.shape[0])
    return x if sharding is None else jax.lax.with_sharding_constraint(x, sharding)


def replicate(tree: Any) -> Any:
    """Inside jit: keep a whole copy of every leaf on every device (small state, read by the host)."""
    if len(jax.devices()) == 1:
        return tree
    everywhere = NamedSharding(mesh(), PartitionSpec())
    return jax.tree.map(lambda a: jax.lax.with_sharding_constraint(a, everywhere), tree)


def place_replicated(tree: Any) -> Any:
    """On the host: put a copy of every leaf on every device, as `replicate` leaves them.

    Then a jitted function fed its own output sees the same input placement on every call and
    compiles once.
    """
    if len(jax.devices()) == 1:
        return tree
    return jax.device_put(tree, NamedSharding(mesh(), PartitionSpec()))


def shard_population(x: np.ndarray) -> jax.Array:
    """A host population (the same in every process) -> one global array split over the devices."""
    x = np.asarray(x)
    sharding = population_sharding(x.shape[0])
    if sharding is None:
        return jnp.asarray(x)
    return jax.make_array_from_callback(x.shape, sharding, lambda index: x[index])


def evaluate_sharded(objective: Objective, x: np.ndarray) -> dict[str, np.ndarray]:
    """Evaluate a host population split over all devices of all processes; every process gets all."""
    metrics = objective.evaluate(shard_population(x))
    if jax.process_count() == 1:
        return {k: np.asarray(v) for k, v in metrics.items()}
    return {
        k: np.asarray(multihost_utils.process_allgather(v, tiled=True)) for k, v in metrics.items()
    }


DISTRIBUTED_ENV = ("WALKOPT_COORDINATOR", "WALKOPT_NUM_PROCESSES", "WALKOPT_PROCESS_ID")
"""Environment variables that start a multi-process run: coordinator host:port, count, this id."""


def initialize_distributed() -> bool:
    """Join a multi-process run if WALKOPT_COORDINATOR etc. are set; True if it did."""
    address, count, rank = (os.environ.get(name) for name in DISTRIBUTED_ENV)
    if not address:
        return False
    jax.distributed.initialize(
        coordinator_address=address, num_processes=int(count or 1), process_id=int(rank or 0)
    )
    return True
