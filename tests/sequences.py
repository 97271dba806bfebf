"""Test helper: the sequence of states a signal visits."""

import numpy as np


def visits(x: np.ndarray) -> list[int]:
    """The sequence of distinct consecutive values."""
    return [int(v) for i, v in enumerate(x) if i == 0 or v != x[i - 1]]
