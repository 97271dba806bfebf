"""Time-step convergence of the shipped walkers: a gait that exists at one time step only is a
numerical artifact. With dt halved each walker must still walk its gait cycles, with Table I values
and c_mt within 2 %, and its ledger residual must not grow."""

from pathlib import Path

import numpy as np
import pytest

from walkopt import config
from walkopt.model import params
from walkopt.opt import walking

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
RUNS = sorted(p.parent.name for p in EXAMPLES.glob("*_run/best_params.json"))
TABLE1 = ("speed", "stride_time", "step_length", "mechanical_cost_of_transport")


def _describe(cfg: config.Config, p: np.ndarray) -> dict:
    return walking.walking_objective(cfg).describe(np.asarray(params.to_normalized(p), np.float32))


KNOWN = {  # measured misses (docs/results.md), strict: a fix shows up as a failure to remove this
    "example_run": "its speed changes by 2.9 % when the time step is halved",
}


@pytest.mark.slow
@pytest.mark.parametrize(
    "run",
    [
        pytest.param(r, marks=pytest.mark.xfail(strict=True, reason=KNOWN[r])) if r in KNOWN else r
        for r in RUNS
    ],
)
def test_halving_the_time_step_keeps_the_gait(run):
    cfg = config.load_config(EXAMPLES / run / "config.yaml")
    sim_cfg = cfg.simulation
    half = cfg.model_copy(
        update={"simulation": sim_cfg.model_copy(update={"timestep_s": sim_cfg.timestep_s / 2})}
    )
    p = params.load_json(EXAMPLES / run / "best_params.json")
    _assert_converged(cfg, half, p)


@pytest.mark.slow
def test_halving_the_time_step_keeps_the_default_sets_gait():
    cfg = config.parse_config({"problem": "walking"})
    half = config.parse_config({"problem": "walking", "simulation": {"timestep_s": 0.00025}})
    _assert_converged(cfg, half, params.defaults())


def _assert_converged(cfg: config.Config, half: config.Config, p: np.ndarray) -> None:
    a, b = _describe(cfg, p), _describe(half, p)
    assert a["walked"] and b["walked"], (a["steps"], b["steps"])
    for key in TABLE1:
        assert b[key] == pytest.approx(a[key], rel=0.02), key
    assert abs(b["energy"]["residual_J"]) <= abs(a["energy"]["residual_J"]) + 0.5
