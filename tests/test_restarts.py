"""Restarts (`pick.restarts`): when no walker of a pick passes, the last stage runs again at half
the time step, from the same start with the same key, and the first pick that passes is the result;
a stopped restart resumes."""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

from walkopt.config import Config, parse_config
from walkopt.model.vocab import DEFAULT_DT
from walkopt.opt import checkpoint, driver, synthetic
from walkopt.opt.stages import GAStage, RefineStage, stages

DOC = {
    "problem": "sphere",
    "ga": {"algorithm": "SAMR_GA", "population": 8, "generations": 3, "seed": 2},
    "refine": {"method": "none"},
    "pick": {"candidates": 2, "restarts": 2},
    "devices": {"count": 1},
}


def config(out: Path, **changes) -> Config:
    return parse_config({**DOC, **changes, "output": {"dir": str(out)}})


def objective_for(checked: list[np.ndarray], fails: int = 2, built: list[float] | None = None):
    """Sphere objectives whose every point walks and whose check fails its first `fails` calls: by
    default the first run's pick (two candidates) fails, the first restart's first candidate
    passes. `built` collects the time step of each objective built."""

    def build(cfg: Config):
        base = synthetic.sphere()
        if built is not None:
            built.append(cfg.simulation.timestep_s)

        def evaluate(x):
            m = base.evaluate(x)
            return {**m, "walked": jnp.ones_like(m["walked"])}

        def check(x):
            checked.append(np.asarray(x))
            return {"converged": len(checked) > fails}

        return dataclasses.replace(base, evaluate=evaluate, check=check)

    return build


def rows(out: Path) -> list[dict]:
    with open(out / "history.csv") as f:
        return list(csv.DictReader(f))


def never() -> bool:
    return False


def test_restarts_repeat_the_last_stage_at_halved_time_steps_from_its_start_with_its_key():
    cfg = config(Path("unused"), stages=[{"name": "wide"}, {"name": "narrow"}])
    plan = stages(cfg)
    assert [s.name for s in plan] == [
        "wide", "narrow", "refine", "narrow_r1", "refine_r1", "narrow_r2", "refine_r2",
    ]  # fmt: skip
    assert [s.attempt for s in plan] == [0, 0, 0, 1, 1, 2, 2]
    assert [s.index for s in plan if isinstance(s, GAStage)] == [0, 1, 1, 1]  # narrow's key
    assert [s.start_from for s in plan] == [None, 0, 1, 0, 3, 0, 5]  # narrow_rN: from wide
    dt = cfg.simulation.timestep_s
    assert [s.cfg.simulation.timestep_s for s in plan] == [
        dt,
        dt,
        dt,
        dt / 2,
        dt / 2,
        dt / 4,
        dt / 4,
    ]
    assert all(isinstance(plan[i], RefineStage) for i in (2, 4, 6))
    assert [s.start_from for s in stages(config(Path("unused")))] == [None, 0, None, 2, None, 4]
    assert [s.name for s in stages(parse_config({**DOC, "pick": {"restarts": 0}}))] == [
        "ga",
        "refine",
    ]


def test_a_failed_pick_restarts_at_half_the_time_step_and_the_restart_passes(tmp_path):
    checked: list[np.ndarray] = []
    built: list[float] = []
    out = driver.search(
        config(tmp_path / "run"), objective_for(checked, built=built), False, True, never
    )
    s = out.summary
    assert out.complete and s["restarts"] == 1 and len(checked) == 3
    assert s["best_from"] == "ga_r1-1" and s["walked"] and s["converged"]
    assert [t["label"] for t in s["picked_from"]] == ["ga-1", "ga-2", "ga_r1-1"]
    assert [t.get("converged") for t in s["picked_from"]] == [False, False, True]
    assert [x["stage"] for x in s["stages"]] == ["ga", "refine", "ga_r1", "refine_r1"]
    dt = DEFAULT_DT
    assert built == [dt, dt / 2, dt / 4]  # one objective per time step, built before the search
    assert [x.get("timestep_s") for x in s["stages"] if "timestep_s" in x] == [dt, dt / 2]
    history = rows(tmp_path / "run")
    assert [r["stage"] for r in history] == ["ga"] * 3 + ["ga_r1"] * 3
    first, restart = history[:3], history[3:]
    # the same start and key: on the sphere, which has no time step, the same search again
    keep = ("iteration", "best_cost", "median_cost", "frac_walked", "cost")
    assert [{k: r[k] for k in keep} for r in restart] == [{k: r[k] for k in keep} for r in first]
    np.testing.assert_array_equal(checked[2], np.asarray(s["best_x"], np.float32))
    np.testing.assert_array_equal(checked[2], checked[0])  # ga_r1-1 is the point ga-1 was


def test_when_no_restart_passes_the_cheapest_walker_of_all_picks_is_the_result(tmp_path):
    checked: list[np.ndarray] = []
    cfg = config(tmp_path / "run", pick={"candidates": 2, "restarts": 1})
    s = driver.search(cfg, objective_for(checked, fails=99), False, True, never).summary
    assert s["restarts"] == 1 and s["converged"] is False and len(s["picked_from"]) == 4
    firsts = [t for t in s["picked_from"] if t["label"] in ("ga-1", "ga_r1-1")]  # each pick's
    assert s["best_from"] == min(firsts, key=lambda t: t["cost"])["label"]  # first walker


def test_a_run_stopped_in_a_restart_resumes_there_to_the_uninterrupted_result(tmp_path):
    whole = driver.search(config(tmp_path / "whole"), objective_for([]), False, True, never)

    calls = iter(range(1000))
    checked: list[np.ndarray] = []
    # stop() is asked before each generation (3) and each pick candidate (2): the 7th ask comes
    # after the restart's first generation
    stopped = driver.search(
        config(tmp_path / "run"), objective_for(checked), False, True, lambda: next(calls) >= 6
    )
    assert not stopped.complete
    fingerprint = config(tmp_path).fingerprint()
    doc = checkpoint.load_checkpoint(tmp_path / "run" / "checkpoint.pkl", fingerprint)
    assert doc["stage"] == "ga_r1" and len(doc["picks"]) == 1
    assert stopped.summary["best_from"] == "ga-1" and stopped.summary["converged"] is False

    resumed = driver.search(config(tmp_path / "run"), objective_for(checked), True, True, never)
    assert resumed.complete and len(checked) == 3  # the first pick is not run again
    assert resumed.summary["best_x"] == whole.summary["best_x"]
    assert resumed.summary["picked_from"] == whole.summary["picked_from"]
    keep = ("stage", "iteration", "best_cost", "median_cost", "frac_walked", "cost")
    assert [{k: r[k] for k in keep} for r in rows(tmp_path / "run")] == [
        {k: r[k] for k in keep} for r in rows(tmp_path / "whole")
    ]


@pytest.mark.parametrize("restarts", [0, 1])
def test_a_pick_that_passes_runs_no_restart(tmp_path, restarts):
    cfg = config(tmp_path / "run", pick={"candidates": 2, "restarts": restarts})
    s = driver.search(cfg, objective_for([], fails=0), False, True, never).summary
    assert s["restarts"] == 0 and s["best_from"] == "ga-1" and s["converged"]
    assert [x["stage"] for x in s["stages"]] == ["ga", "refine"]


def test_a_staged_run_stopped_in_its_first_stage_keeps_that_stages_best(tmp_path):
    cfg = config(tmp_path / "run", stages=[{"name": "wide"}, {"name": "narrow"}])
    calls = iter(range(1000))
    out = driver.search(cfg, objective_for([]), False, True, lambda: next(calls) >= 2)
    assert not out.complete and out.summary["best_from"].startswith("wide-")
    assert [x["stage"] for x in out.summary["stages"]] == ["wide"]
    assert out.summary["best_cost"] == out.summary["stages"][0]["best_cost"]
