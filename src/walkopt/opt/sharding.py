"""Population sharding over every device of every process (on the mesh of `walkopt.mesh`), and
joining a multi-process run."""

from __future__ import annotations

import os
from typing import Any

import jax
from jax.sharding import NamedSharding, PartitionSpec

from walkopt.mesh import mesh, population_sharding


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
