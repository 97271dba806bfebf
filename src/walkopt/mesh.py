"""The device mesh: a population split along its first axis over every device of every process.

Below both the walking problem (its batch runner places its populations so) and the optimizers
(which ask XLA to keep them so inside jit, `opt.sharding`).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import ParamSpec, TypeVar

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


A = ParamSpec("A")
R = TypeVar("R")


def synced(program: Callable[A, R]) -> Callable[A, R]:
    """`program` (a jitted function), returning only once its results are computed.

    A program split over host CPU devices that is queued behind another (its input still being
    computed) can leave one device waiting at its collective for good: 200 chained calls of a
    jitted sort over 2 host devices stop at the first all-gather every time on a busy 2-core
    machine, and finish when each call is waited for (tests/test_mesh.py). So every program of a
    population split over devices runs alone: one in flight at a time.
    """

    @functools.wraps(program)
    def run(*args: A.args, **kwargs: A.kwargs) -> R:
        return jax.block_until_ready(program(*args, **kwargs))

    return run
