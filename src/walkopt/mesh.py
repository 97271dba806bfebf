"""The device mesh: a population split along its first axis over every device of every process.

Below both the walking problem (its batch runner places its populations so) and the optimizers
(which ask XLA to keep them so inside jit, `opt.sharding`).
"""

from __future__ import annotations

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

POPULATION_AXIS = "population"


def mesh() -> Mesh:
    """Every device of every process, along the population axis."""
    return Mesh(np.array(jax.devices()), (POPULATION_AXIS,))


def population_sharding(size: int) -> NamedSharding | None:
    """Split a population of `size` over every device along its first axis; None if not useful."""
    n = len(jax.devices())
    if n == 1 or size % n:
        return None
    return NamedSharding(mesh(), PartitionSpec(POPULATION_AXIS))
