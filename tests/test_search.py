"""`python -m walkopt.search` end to end on the sphere problem (in-process)."""

from __future__ import annotations

import csv
import itertools
import json
import pickle
from pathlib import Path

import numpy as np
import pytest
import yaml

from walkopt import search
from walkopt.config import load_config
from walkopt.model import params
from walkopt.opt import runs

CONFIG = {
    "problem": "sphere",
    "ga": {"algorithm": "SAMR_GA", "population": 16, "generations": 6, "seed": 3},
    "refine": {"method": "lbfgs", "iterations": 4, "top_k": 2},
    "devices": {"count": 1},
}


@pytest.fixture(autouse=True, scope="module")
def _compilation_cache(tmp_path_factory):
    """Keep jax's persistent compilation cache of these in-process runs out of the home folder."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("WALKOPT_CACHE_DIR", str(tmp_path_factory.mktemp("jax-cache")))
        yield


@pytest.fixture
def config(tmp_path) -> Path:
    path = tmp_path / "sphere.yaml"
    path.write_text(yaml.safe_dump(CONFIG))
    return path


def run(config: Path, out: Path, *extra: str) -> int:
    return search.main([str(config), "--out", str(out), "--quiet", *extra])


def history(out: Path) -> list[dict]:
    with open(out / "history.csv") as f:
        return list(csv.DictReader(f))


def test_sphere_run_writes_every_artifact(config, tmp_path, capsys):
    out = tmp_path / "run"
    assert run(config, out) == 0
    stdout = capsys.readouterr().out
    assert f"results: {out}" in stdout
    for name in runs.ARTIFACTS:  # map.csv only after a discovery stage
        assert (out / name).is_file() == (name != "map.csv"), name
    assert not list(out.glob(".*.tmp"))

    resolved = load_config(out / "config.yaml")
    assert resolved.ga.population == 16 and resolved.output.dir == str(out)

    rows = history(out)
    assert tuple(rows[0]) == runs.HISTORY_COLUMNS
    ga_rows = [r for r in rows if r["stage"] == "ga"]
    assert [int(r["iteration"]) for r in ga_rows] == list(range(1, 7))
    best = [float(r["best_cost"]) for r in ga_rows]
    assert all(b <= a for a, b in itertools.pairwise(best))
    assert {r["stage"] for r in rows} >= {"refine-1", "refine-2"}

    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] and summary["generations"] == 6
    assert summary["ga_best_cost"] == pytest.approx(best[-1])
    assert summary["best_cost"] <= summary["ga_best_cost"]
    assert summary["best_cost"] == pytest.approx(
        summary["cost"], rel=1e-5
    )  # describe() of the best
    assert summary["evaluations"] == 16 * 7 + sum(r["stage"] != "ga" for r in rows) + 2
    # the final pick: the refined point is below the sphere's "walked" threshold (1e-3) and the
    # cheapest candidate, so it is the first re-run alone and the result
    tried = summary["picked_from"]
    assert summary["walked"] and [t["label"] for t in tried] == [summary["best_from"]]
    assert summary["best_from"].startswith("refine-") and tried[0]["cost"] < 1e-3

    physical = params.load_json(out / "best_params.json")
    np.testing.assert_allclose(params.to_normalized(physical), summary["best_x"], atol=1e-5)
    trace = np.load(out / "trace.npz")
    assert trace["cost"][-1] == pytest.approx(summary["best_cost"], rel=1e-4, abs=1e-9)


def test_existing_folder_is_not_overwritten_without_the_flag(config, tmp_path, capsys):
    out = tmp_path / "run"
    assert run(config, out) == 0
    before = (out / "summary.json").read_text()
    capsys.readouterr()
    assert run(config, out) == 2
    err = capsys.readouterr().err
    assert "already exists" in err and "--overwrite" in err and err.count("\n") == 1
    assert (out / "summary.json").read_text() == before
    assert run(config, out, "--overwrite") == 0


def test_same_seed_same_result(config, tmp_path):
    assert run(config, tmp_path / "a") == 0
    assert run(config, tmp_path / "b") == 0
    a = json.loads((tmp_path / "a" / "summary.json").read_text())
    b = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert a["best_x"] == b["best_x"] and a["best_cost"] == b["best_cost"]


def test_resume_refuses_foreign_or_corrupt_checkpoint(config, tmp_path, capsys):
    out = tmp_path / "run"
    assert run(config, out) == 0
    other = tmp_path / "other.yaml"
    other.write_text(yaml.safe_dump({**CONFIG, "ga": {**CONFIG["ga"], "seed": 4}}))
    capsys.readouterr()
    assert search.main([str(other), "--resume", str(out), "--quiet"]) == 2
    assert "different configuration" in capsys.readouterr().err

    ckpt = out / "checkpoint.pkl"
    good = ckpt.read_bytes()
    for corrupt in (good[: len(good) // 2], b"garbage", pickle.dumps({"format": 1})):
        ckpt.write_bytes(corrupt)
        assert search.main([str(config), "--resume", str(out), "--quiet"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err
    assert search.main([str(config), "--resume", str(tmp_path / "nothing"), "--quiet"]) == 2
    assert "no checkpoint" in capsys.readouterr().err


def test_resume_of_a_finished_run_changes_nothing(config, tmp_path):
    out = tmp_path / "run"
    assert run(config, out) == 0
    before = json.loads((out / "summary.json").read_text())
    assert search.main([str(config), "--resume", str(out), "--quiet"]) == 0
    after = json.loads((out / "summary.json").read_text())
    assert after["best_x"] == before["best_x"] and after["evaluations"] == before["evaluations"]


def test_params_file_sets_the_start_point(config, tmp_path, capsys):
    # start exactly at the sphere's minimum (0.3 in the normalized box): the GA cannot improve on it
    start = np.asarray(params.to_physical(np.full(params.DIM, 0.3)))
    params.save_json(tmp_path / "start.json", start)
    out = tmp_path / "run"
    assert run(config, out, "--params", str(tmp_path / "start.json")) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["ga_best_cost"] < 1e-9

    (tmp_path / "bad.json").write_text(json.dumps({"k_kex": -5.0}))
    capsys.readouterr()
    assert run(config, tmp_path / "run2", "--params", str(tmp_path / "bad.json")) == 2
    assert "outside" in capsys.readouterr().err
    assert not (tmp_path / "run2").exists()


def test_a_later_stage_runs_a_distribution_strategy_and_resumes(tmp_path):
    """GA stage, then CMA-ES around its best: the second stage improves on the first, the summary
    names both algorithms, and resuming the finished run (its checkpoint holds the CMA-ES state)
    changes nothing."""
    doc = {
        **CONFIG,
        "refine": {"method": "none"},
        "stages": [
            {"name": "wide", "ga": {"generations": 3}},
            {"name": "cma", "ga": {"algorithm": "CMA_ES", "mutation_std": 0.05, "generations": 8}},
        ],
    }
    config = tmp_path / "staged.yaml"
    config.write_text(yaml.safe_dump(doc))
    out = tmp_path / "run"
    assert run(config, out) == 0
    rows = history(out)
    assert [r["stage"] for r in rows] == ["wide"] * 3 + ["cma"] * 8
    first, last = float(rows[2]["best_cost"]), float(rows[-1]["best_cost"])
    assert last < first
    summary = json.loads((out / "summary.json").read_text())
    ga_stages = [s for s in summary["stages"] if s["stage"] != "refine"]
    assert [(s["stage"], s["algorithm"]) for s in ga_stages] == [
        ("wide", "SAMR_GA"),
        ("cma", "CMA_ES"),
    ]
    assert summary["best_cost"] <= last
    assert search.main([str(config), "--resume", str(out), "--quiet"]) == 0
    again = json.loads((out / "summary.json").read_text())
    assert again["best_x"] == summary["best_x"]


def test_an_unverified_result_is_explained_in_one_line():
    assert search._unverified({"walked": True, "converged": True}, 0.02) is None
    assert search._unverified({"walked": None, "converged": None}, 0.02) is None  # a test problem
    assert "not a walker" in search._unverified({"walked": False, "converged": None}, 0.02)
    why = search._unverified({"walked": True, "converged": False}, 0.02)
    assert "not a verified walker" in why and "by more than 2%" in why and "\n" not in why
