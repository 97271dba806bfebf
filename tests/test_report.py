"""The report CLI on the example results folder, its error handling, and the stick-figure kinematics."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
from PIL import Image

from walkopt import report
from walkopt.analysis import figures
from walkopt.analysis.report import FIGURES
from walkopt.model import body

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "example_run"


def pose(**angles: float) -> np.ndarray:
    """qpos with the given named coordinates set (others 0)."""
    names = ("x", "z", "pitch", "hip_r", "knee_r", "ankle_r", "hip_l", "knee_l", "ankle_l")
    q = np.zeros(9)
    for name, value in angles.items():
        q[names.index(name)] = value
    return q


def test_stick_points_match_mujoco_for_random_poses():
    """The drawing uses the model's kinematics: joint centres and contact points as MuJoCo C puts them."""
    m = body.mj_model(1.87)
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    qpos = rng.uniform(-0.6, 0.6, (5, 9))
    pts = figures.stick_points(qpos, 1.87)
    for k, q in enumerate(qpos):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        xz = lambda a: a[[0, 2]]
        np.testing.assert_allclose(pts["hip"][k], xz(d.xpos[1]), atol=1e-5)
        for leg, side in enumerate(body.LEGS):
            np.testing.assert_allclose(
                pts["knee"][k, leg], xz(d.xpos[m.body(f"shank_{side}").id]), atol=1e-5
            )
            np.testing.assert_allclose(
                pts["ankle"][k, leg], xz(d.xpos[m.body(f"foot_{side}").id]), atol=1e-5
            )
            np.testing.assert_allclose(
                pts["heel"][k, leg], xz(d.site_xpos[m.site(f"heel_{side}").id]), atol=1e-5
            )
            np.testing.assert_allclose(
                pts["toe"][k, leg], xz(d.site_xpos[m.site(f"toe_{side}").id]), atol=1e-5
            )


def test_stick_figure_signs():
    seg = body.segments(1.87)
    zero = figures.stick_points(pose(), 1.87)
    hip_z = body.standing_hip_height(1.87)
    np.testing.assert_allclose(zero["hip"], [0.0, hip_z], atol=1e-6)
    np.testing.assert_allclose(zero["vertex"], [0.0, hip_z + seg["hat"].length], atol=1e-6)
    np.testing.assert_allclose(zero["heel"][..., 1], 0.0, atol=1e-6)  # standing on the ground
    # hip flexion puts the knee in front; trunk lean puts the neck in front of the hip
    assert figures.stick_points(pose(hip_r=0.3), 1.87)["knee"][0, 0] > 0.1
    assert figures.stick_points(pose(pitch=0.2), 1.87)["neck"][0] > 0.05
    # knee flexion swings the shank back; dorsiflexion raises the toe above the heel
    p = figures.stick_points(pose(knee_r=0.5, ankle_l=0.2), 1.87)
    assert p["ankle"][0, 0] < p["knee"][0, 0]
    assert p["toe"][1, 1] > p["heel"][1, 1]


def test_cli_writes_figures_animation_report_and_agreement(tmp_path):
    run = tmp_path / "run"
    shutil.copytree(EXAMPLE, run)
    before = json.loads((run / "summary.json").read_text())
    assert report.main([str(run)]) == 0
    out = run / "report"
    for name in (*FIGURES, "gait.gif", "report.md", "agreement.json"):
        assert (out / name).stat().st_size > 0, name
    with Image.open(out / "gait.gif") as gif:
        assert gif.n_frames == pytest.approx(10.0 * 20, abs=2)  # ~10 s at 20 frames/s
        assert gif.size[0] >= 640
    assert (out / "gait.gif").stat().st_size <= 3 * 2**20
    md = (out / "report.md").read_text()
    assert "| walking speed (m/s) |" in md and "| SOL | SOL |" in md
    # the results folder is read, not written: only report/ is new
    assert json.loads((run / "summary.json").read_text()) == before
    agreement = json.loads((out / "agreement.json").read_text())
    assert (
        agreement["gait"]["mechanical_cost_of_transport"] == before["mechanical_cost_of_transport"]
    )
    assert -1.0 <= agreement["angle_deg"]["knee"]["r"] <= 1.0
    assert agreement["angle_deg"]["hip"]["r"] > 0.5  # the example run's hip follows Winter's
    assert not list(run.glob(".*.tmp"))


def test_out_option_and_missing_summary(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    shutil.copy(EXAMPLE / "trace.npz", run / "trace.npz")
    out = tmp_path / "elsewhere"
    assert report.main([str(run), "--out", str(out)]) == 0
    assert (out / "report.md").exists() and not (run / "report").exists()
    assert sorted(p.name for p in run.iterdir()) == ["trace.npz"]


def test_missing_folder_exits_2_with_one_line(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "walkopt.report", str(tmp_path / "nope")],
        check=False,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1
    assert "results folder not found" in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.parametrize("broken", ["trace", "summary", "no_trace"])
def test_bad_input_exits_2(tmp_path, capsys, broken):
    run = tmp_path / "run"
    shutil.copytree(EXAMPLE, run)
    if broken == "trace":
        (run / "trace.npz").write_bytes(b"\x00garbage")
    elif broken == "summary":
        (run / "summary.json").write_text("{not json")
    else:
        (run / "trace.npz").unlink()
    summary_before = (run / "summary.json").read_text()
    assert report.main([str(run)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith("walkopt.report: error:")
    assert (run / "summary.json").read_text() == summary_before


def test_toe_off_markers_model_and_winter():
    from test_analysis import regular_trace

    from walkopt.model.vocab import EVENTS

    trace = regular_trace(n_cycles=6, stride=1.0)
    to = EVENTS.index("TO")
    for start in np.flatnonzero(trace["events"][:, 0, EVENTS.index("HS")])[:-1]:
        trace["events"][start + 60, 0, to] = True  # 0.6 s into a 1 s stride (samples of 10 ms)
    assert figures.toe_off_pct(trace) == pytest.approx(60.0)
    assert 58.0 <= figures.human_toe_off_pct() <= 64.0  # Winter's stance is ~60-62 % of the cycle
