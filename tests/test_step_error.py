"""benchmarks/step_error.py's helpers: delay-buffer resampling, the controller's step, lockstep."""

from __future__ import annotations

import importlib
from pathlib import Path

import numpy as np
import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
DT_REF = 2.5e-4
DELAY = 5e-3


@pytest.fixture
def se(monkeypatch):
    """The benchmark module (its folder on the path, as when run as a script)."""
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    return importlib.import_module("step_error")


def ring(signal, n: int, i: int) -> np.ndarray:
    """A ring buffer [n, 2] at counter i whose slot (i - k) % n holds signal(-k DT_REF)."""
    buf = np.zeros((n, 2))
    for k in range(1, n + 1):
        buf[(i - k) % n] = signal(-k * DT_REF)
    return buf


def linear(t: float) -> np.ndarray:
    """A linear signal of two channels."""
    return np.array([1.0 + 30.0 * t, -2.0 + 7.0 * t])


@pytest.mark.parametrize("h", [5e-4, 1e-3, 2e-3, 4e-3])
def test_resampling_keeps_a_linear_signal_at_the_times_it_is_read(se, h):
    buf = ring(linear, round(DELAY / DT_REF), i=37)
    out = se.resample_delay(buf, 37, DT_REF, DELAY, h)
    assert out.shape == (max(1, round(DELAY / h)), 2)
    for j, row in enumerate(out):
        assert row == pytest.approx(linear(-DELAY + j * h), abs=1e-12)


def test_resampling_at_the_same_step_is_the_ring_in_reading_order(se):
    n, i = round(DELAY / DT_REF), 45
    buf = np.random.default_rng(0).normal(size=(n, 2))
    out = se.resample_delay(buf, i, DT_REF, DELAY, DT_REF)
    assert np.allclose(out, buf[(i + np.arange(n)) % n], rtol=0.0, atol=1e-12)


def test_a_quadratic_error_gives_the_step_of_its_tolerance(se):
    hs = [5e-4, 1e-3, 2e-3, 4e-3]
    c = np.array([[1e6], [4e6], [5e4]])  # norm = c h^2 at three states
    norm = c * np.array(hs) ** 2
    steps = se.controller_steps(norm, hs, 1.0)
    assert steps[:2] == pytest.approx(np.sqrt(1.0 / c[:2, 0]))  # 1 ms; 0.5 ms
    assert steps[2] == hs[-1]  # within tolerance at every tested step: capped
    assert se.controller_steps(norm, hs, 0.01)[0] == pytest.approx(1e-4)  # extrapolated below


def test_a_lockstep_batch_in_one_phase_steps_as_one_walker(se):
    hstar = np.array([1e-3, 2e-3, 4e-4, 3e-3])
    alone = se.lockstep_mean_step(hstar, np.arange(4)[:, None])
    assert alone == pytest.approx(1.0 / np.mean(1.0 / hstar))
    same = np.repeat(np.arange(4)[:, None], 16, axis=1)
    assert se.lockstep_mean_step(hstar, same) == pytest.approx(alone)
    spread = np.tile(np.arange(4), (3, 1))  # every phase at once: the smallest step throughout
    assert se.lockstep_mean_step(hstar, spread) == pytest.approx(4e-4)
