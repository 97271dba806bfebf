"""The discovery stage's archive: MAP-Elites over a grid of gait descriptors (Mouret & Clune 2015).

The grid cuts each descriptor's range into equal bins; a cell keeps the cheapest candidate whose
descriptors fall in it, walker or faller, so gaits of every speed and step length stay alive as
stepping stones. New candidates are Iso+LineDD mutations of archive members chosen uniformly
(Vassiliades & Mouret 2018): x_i + N(0, iso_std) + N(0, line_std) (x_j - x_i), for two members i,
j, in the normalized box. The archive is numpy arrays, changed only by returning a new one, and its
random numbers come from (seed, generation), so a resumed search asks the same candidates.
"""

from __future__ import annotations

import dataclasses

import numpy as np

EMPTY = np.inf  # the cost of an empty cell


@dataclasses.dataclass(frozen=True)
class Grid:
    """The descriptor space: per descriptor its [lower, upper) range and number of bins."""

    lower: tuple[float, ...]
    upper: tuple[float, ...]
    bins: tuple[int, ...]

    @property
    def cells(self) -> int:
        return int(np.prod(self.bins))

    def index(self, desc: np.ndarray) -> np.ndarray:
        """Cell of each descriptor row [P, D] (values outside the range go to the edge bins);
        -1 for a row with a non-finite value."""
        desc = np.asarray(desc, np.float64)
        lower, upper, bins = (
            np.asarray(v, np.float64) for v in (self.lower, self.upper, self.bins)
        )
        finite = np.isfinite(desc).all(axis=1)
        scaled = (np.where(np.isfinite(desc), desc, lower) - lower) / (upper - lower) * bins
        b = np.clip(np.floor(scaled), 0, bins - 1).astype(np.int64)
        flat = np.ravel_multi_index(b.T, self.bins)
        return np.where(finite, flat, -1)

    def centers(self) -> np.ndarray:
        """Each cell's center [cells, D], in cell order."""
        edges = [
            lo + (np.arange(n) + 0.5) * (hi - lo) / n
            for lo, hi, n in zip(self.lower, self.upper, self.bins, strict=True)
        ]
        mesh = np.meshgrid(*edges, indexing="ij")
        return np.stack([m.ravel() for m in mesh], axis=1)


@dataclasses.dataclass(frozen=True)
class Archive:
    """The best candidate per cell: x [cells, dim], cost [cells] (inf: empty), descriptors
    [cells, D], walked [cells] and a number kept with it, `extra` [cells] (the walking model's
    c_mt; NaN where none)."""

    x: np.ndarray
    cost: np.ndarray
    desc: np.ndarray
    walked: np.ndarray
    extra: np.ndarray

    @property
    def filled(self) -> np.ndarray:
        """Indices of the occupied cells."""
        return np.flatnonzero(np.isfinite(self.cost))

    def to_doc(self) -> dict[str, np.ndarray]:
        return dataclasses.asdict(self)

    @staticmethod
    def from_doc(doc: dict, grid: Grid, dim: int) -> Archive:
        """Inverse of `to_doc`; raises ValueError if the arrays do not fit the grid."""
        a = Archive(
            np.asarray(doc["x"], np.float32),
            np.asarray(doc["cost"], np.float64),
            np.asarray(doc["desc"], np.float64),
            np.asarray(doc["walked"], bool),
            np.asarray(doc["extra"], np.float64),
        )
        expected = empty(grid, dim, len(grid.bins))
        for field in dataclasses.fields(Archive):
            if getattr(a, field.name).shape != getattr(expected, field.name).shape:
                raise ValueError(f"archive {field.name} does not fit the grid")
        return a


def empty(grid: Grid, dim: int, descriptors: int) -> Archive:
    """An archive with every cell empty."""
    n = grid.cells
    return Archive(
        np.zeros((n, dim), np.float32),
        np.full(n, EMPTY),
        np.full((n, descriptors), np.nan),
        np.zeros(n, bool),
        np.full(n, np.nan),
    )


def insert(
    archive: Archive,
    grid: Grid,
    x: np.ndarray,
    cost: np.ndarray,
    desc: np.ndarray,
    walked: np.ndarray,
    extra: np.ndarray,
) -> tuple[Archive, int]:
    """The archive with each candidate placed in its cell where it is cheaper than the cell's
    member (the cheapest of a batch's candidates per cell; a tie keeps the member); and how many
    cells changed. Candidates with a non-finite cost or descriptor are dropped."""
    x, desc, walked = np.asarray(x), np.asarray(desc, np.float64), np.asarray(walked, bool)
    cost, extra = np.asarray(cost, np.float64), np.asarray(extra, np.float64)
    cell = grid.index(desc)
    ok = np.flatnonzero((cell >= 0) & np.isfinite(cost))
    order = ok[np.lexsort((cost[ok], cell[ok]))]  # by cell, cheapest first
    first = order[np.r_[True, cell[order][1:] != cell[order][:-1]]] if order.size else order
    better = first[cost[first] < archive.cost[cell[first]]]
    new = {f.name: getattr(archive, f.name).copy() for f in dataclasses.fields(Archive)}
    c = cell[better]
    new["x"][c] = x[better]
    new["cost"][c] = cost[better]
    new["desc"][c] = desc[better]
    new["walked"][c] = walked[better]
    new["extra"][c] = extra[better]
    return Archive(**new), int(better.size)


def ask(
    rng: np.random.Generator,
    archive: Archive,
    n: int,
    iso_std: float,
    line_std: float,
    walker_share: float = 0.0,
) -> np.ndarray:
    """n Iso+LineDD mutations of archive members, clipped to the box [n, dim]: the first
    round(walker_share n) parent pairs drawn uniformly among the walkers' cells (if any walk), the
    others among all cells."""
    filled = archive.filled
    i = filled[rng.integers(filled.size, size=n)]
    j = filled[rng.integers(filled.size, size=n)]
    walkers = filled[archive.walked[filled]]
    m = round(walker_share * n) if walkers.size else 0
    if m:  # no draws without walkers or a share: the stream of a map without them is unchanged
        i[:m] = walkers[rng.integers(walkers.size, size=m)]
        j[:m] = walkers[rng.integers(walkers.size, size=m)]
    xi, xj = archive.x[i].astype(np.float64), archive.x[j].astype(np.float64)
    iso = rng.normal(0.0, iso_std, xi.shape)
    line = rng.normal(0.0, line_std, (n, 1))
    return np.clip(xi + iso + line * (xj - xi), 0.0, 1.0).astype(np.float32)


def best(archive: Archive, k: int) -> np.ndarray:
    """The cells of the k cheapest members, cheapest first."""
    filled = archive.filled
    return filled[np.argsort(archive.cost[filled], kind="stable")[:k]]
