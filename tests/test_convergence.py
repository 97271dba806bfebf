"""Time-step convergence of the shipped walkers: a gait that exists at one time step only is a
numerical artifact. With dt halved each walker must still walk its gait cycles, with Table I values
and c_mt within 2 %, and its ledger residual must not grow."""

from pathlib import Path

import numpy as np
import pytest

from walkopt import config
from walkopt.model import params
from walkopt.opt import convergence, walking

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
RUNS = sorted(p.parent.name for p in EXAMPLES.glob("*_run/best_params.json"))


@pytest.mark.slow
@pytest.mark.parametrize("run", RUNS)
def test_halving_the_time_step_keeps_the_gait(run):
    cfg = config.load_config(EXAMPLES / run / "config.yaml").last_stage()
    _assert_converged(cfg, params.load_json(EXAMPLES / run / "best_params.json"))


@pytest.mark.slow
def test_halving_the_time_step_keeps_the_default_sets_gait():
    _assert_converged(config.parse_config({"problem": "walking"}), params.defaults())


def _assert_converged(cfg: config.Config, p: np.ndarray) -> None:
    """The final pick's check, and the ledger residual does not grow."""
    check = walking.walking_objective(cfg).check(np.asarray(params.to_normalized(p), np.float32))
    a, b = check["dt"], check["dt/2"]
    assert a["walked"] and b["walked"], (a["steps"], b["steps"])
    for key in convergence.TABLE1:
        assert b[key] == pytest.approx(a[key], rel=0.02), key
    assert check["converged"]
    assert abs(b["residual_J"]) <= abs(a["residual_J"]) + 0.5
