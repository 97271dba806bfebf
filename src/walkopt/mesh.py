"""The device mesh: a population split along its first axis over every device of every process.

Below both the walking problem (its batch runner places its populations so) and the optimizers
(which ask XLA to keep them so inside jit, `opt.sharding`).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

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


class synced:  # lower case: used as a decorator, like functools.cache
    """A jitted program that returns only once its results are computed; its other attributes
    (`lower`, `_cache_size`, ...) are the program's.

    A program split over host CPU devices that is queued behind another (its input still being
    computed) can leave one device waiting at its collective for good: 200 chained calls of a
    jitted sort over 2 host devices stop at the first all-gather every time on a busy 2-core
    machine, and finish when each call is waited for (tests/test_mesh.py). So every program of a
    population split over devices runs alone: one in flight at a time.
    """

    def __init__(self, program: Callable[..., Any]) -> None:
        self.program = program
        functools.update_wrapper(self, program)

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return jax.block_until_ready(self.program(*args, **kwargs))

    def __getattr__(self, name: str) -> Any:
        return getattr(self.program, name)
