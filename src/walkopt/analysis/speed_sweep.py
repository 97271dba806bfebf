"""The speed sweep's file, sweep.csv, as `walkopt.sweep` writes it and `walkopt.report` reads it."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

SWEEP = "sweep.csv"
COLUMNS = (
    "cell_speed_m_s",
    "cell",
    "tried",
    "passed",
    "speed",
    "stride_time",
    "step_length",
    "mechanical_cost_of_transport",
    "max_change",
    "map_cost",
)
"""One row per speed column of a map: the column's center, the verified walker's cell (or the last
one tried), how many were tried, whether one passed, its Table I values at the reported time step,
its largest change at half the step and its cost in the map."""


class Sweep(NamedTuple):
    """A speed sweep (sweep.csv, `walkopt.sweep`): per speed column, its verified walker's Table I
    values at the reported time step; NaN where no walker of the column passed."""

    column: np.ndarray  # [N] the column's centre (m/s)
    passed: np.ndarray  # [N] bool
    speed: np.ndarray  # [N] m/s
    stride_time: np.ndarray  # [N] s
    step_length: np.ndarray  # [N] m
    c_mt: np.ndarray  # [N]
