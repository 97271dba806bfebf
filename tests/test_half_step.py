"""Time-step convergence of the shipped walkers: a gait that exists at one time step only is a
numerical artifact. With dt halved each walker must still walk its gait cycles, with Table I values
and c_mt within 2 %, and its ledger residual must not grow."""

from pathlib import Path

import numpy as np
import pytest

from walkopt import config
from walkopt.model import params, trace
from walkopt.walking import half_step
from walkopt.walking import objective as walking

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
    for key in half_step.TABLE1:
        assert b[key] == pytest.approx(a[key], rel=0.02), key
    assert check["converged"]
    assert abs(b["residual_J"]) <= abs(a["residual_J"]) + 0.5


def test_the_check_traces_a_walker_only_if_it_completes_its_cycles(monkeypatch):
    """A walker that does not complete its cycles cannot converge: its table has no Table I values
    and no stance knee, and no trace is recorded for it (the trace is most of a check's time); nor
    for a walker whose table is asked for untraced."""
    traced = []
    arrays = trace.arrays
    monkeypatch.setattr(trace, "arrays", lambda *a, **k: traced.append(1) or arrays(*a, **k))
    x = np.asarray(params.to_normalized(params.defaults()), np.float32)
    unfinished = walking.walking_objective(
        config.parse_config({"simulation": {"gait_cycles": 2, "time_limit_s": 1.0}})
    )
    t = half_step.table(unfinished, x)
    assert not t["walked"] and t["steps"] >= 1 and not traced
    assert all(t[k] is None for k in half_step.TABLE1)
    assert t["stance_knee"].startswith("not computed")
    assert np.isfinite(t["residual_J"]) and t["ce_positive_J"] > 0.0
    walker = walking.walking_objective(
        config.parse_config({"simulation": {"gait_cycles": 1, "time_limit_s": 2.0}})
    )
    t = half_step.table(walker, x, traced=False)  # the rollout's values only
    assert t["walked"] and not traced and t["mechanical_cost_of_transport"] > 0.0
    assert all(t[k] is None for k in half_step.TABLE1[:-1])
    assert t["stance_knee"] == "not computed: not traced"
    t = half_step.table(walker, x)
    assert t["walked"] and len(traced) == 1  # describe and the stance knee share one trace
    assert not str(t["stance_knee"]).startswith("not computed")


def test_the_check_traces_at_dt_only_a_walker_that_completes_its_cycles_at_half_of_it(
    monkeypatch,
):
    """The check runs dt / 2 first; a walker that does not finish there fails without a trace at
    dt (its verdict needs none), and one that finishes is traced at both."""
    made = {}
    build = walking.walking_objective

    def tagged(cfg, runner=None):
        obj = build(cfg, runner)
        made[id(obj)] = cfg.simulation.timestep_s
        return obj

    monkeypatch.setattr(walking, "walking_objective", tagged)
    cfg = config.parse_config({"simulation": {"gait_cycles": 1, "time_limit_s": 2.0}})
    dt = cfg.simulation.timestep_s
    for half_walks in (False, True):
        calls = []

        def table(obj, x, traced=True, half_walks=half_walks, calls=calls):
            calls.append((made[id(obj)], traced))
            walked = made[id(obj)] == dt or half_walks
            return {"walked": walked, **{k: 1.0 if walked else None for k in half_step.TABLE1}}

        monkeypatch.setattr(half_step, "table", table)
        check = walking.walking_objective(cfg).check(np.zeros(params.DIM, np.float32))
        assert calls == [(dt / 2, True), (dt, half_walks)]
        assert check["converged"] is half_walks
