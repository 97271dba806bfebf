"""`configs/smoke.yaml`: the walking search end to end, every artifact written."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from walkopt import search
from walkopt.model import params

ROOT = Path(__file__).resolve().parents[1]


def test_smoke_config_runs_end_to_end(tmp_path, capsys):
    out = tmp_path / "smoke"
    assert search.main([str(ROOT / "configs" / "smoke.yaml"), "--out", str(out), "--quiet"]) == 0
    for name in (
        "config.yaml", "best_params.json", "history.csv", "trace.npz", "summary.json", "map.csv"
    ):  # fmt: skip
        assert (out / name).is_file(), name
    summary = json.loads((out / "summary.json").read_text())
    for key in ("cost", "distance_m", "steps", "gait_cycles", "ga_best_cost", "refined_cost"):
        assert key in summary, key
    # the refinement only accepts steps that lower its own evaluation of the cost; the GA scored
    # the same point inside a population batch, which may differ in the last float32 digits
    assert summary["refined_cost"] <= summary["ga_best_cost"] * (1 + 1e-2)
    assert summary["best_cost"] == min(summary["ga_best_cost"], summary["refined_cost"])
    best = params.load_json(out / "best_params.json")
    assert best.shape == (19,) and np.isfinite(best).all()
    rows = list(csv.DictReader((out / "history.csv").open()))
    assert [r["stage"] for r in rows[:3]] == ["discover", "discover", "speed"]
    assert all(int(r["cells"]) >= 1 for r in rows[:2])
    assert all(r["stage"].startswith("refine") for r in rows[3:]) and len(rows) == 5
    # the search stages report the seconds their rollouts simulated per wall second
    assert all(float(r["sim_s_per_s"]) > 0 for r in rows[:3])
    assert all(r["sim_s_per_s"] == "" for r in rows[3:])
    assert [s["stage"] for s in summary["stages"]] == ["discover", "speed", "refine"]
    cells = list(csv.DictReader((out / "map.csv").open()))
    assert len(cells) == summary["stages"][0]["cells"] >= 1
    assert set(params.NAMES) <= set(cells[0]) and {"speed_m_s", "step_length_m"} <= set(cells[0])
    assert summary["generations"] == 3
    # the final pick chooses among the last GA stage's and the refinement's results only
    assert summary["best_from"].split("-")[0] in ("speed", "refine")
    assert all(t["label"].split("-")[0] in ("speed", "refine") for t in summary["picked_from"])
    trace = np.load(out / "trace.npz")
    assert trace["unit_force"].shape[1:] == (2, 9)

    # the result reproduces: its config and parameters through walkopt.evaluate give its cost
    # (the last stage's settings, with the speed band)
    from walkopt import evaluate

    code = evaluate.main(
        ["--config", str(out / "config.yaml"), "--params", str(out / "best_params.json"), "--json"]
    )
    assert code == 0
    again = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert again["cost"] == pytest.approx(summary["cost"], rel=1e-6)
    assert again["walked"] == summary["walked"]
