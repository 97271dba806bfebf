"""Interrupted runs (SIGKILL, SIGINT, SIGTERM) resume to exactly the uninterrupted result."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from walkopt.config import load_config
from walkopt.opt import checkpoint as runs

GENERATIONS = 200
CONFIG = {
    "problem": "sphere",
    "ga": {"algorithm": "SAMR_GA", "population": 16, "generations": GENERATIONS, "seed": 5},
    "refine": {"method": "adam", "iterations": 5, "top_k": 2, "learning_rate": 0.05},
    "devices": {"count": 1},
}
STAGED = {  # two GA stages (the second around the first's best) and the refinement
    **CONFIG,
    "ga": {**CONFIG["ga"], "generations": 100},
    "stages": [{"name": "wide"}, {"name": "narrow", "ga": {"mutation_std": 0.01, "seed": 7}}],
}
DETERMINISTIC = ("stage", "iteration", "best_cost", "median_cost", "frac_walked", "cost",
                 "grad_norm", "accepted")  # fmt: skip


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("resume")
    (path / "c.yaml").write_text(yaml.safe_dump(CONFIG))
    (path / "staged.yaml").write_text(yaml.safe_dump(STAGED))
    return path


def env(workdir: Path) -> dict:
    return {**os.environ, "WALKOPT_CACHE_DIR": str(workdir / "jax-cache")}


def start(workdir: Path, out: Path, *extra: str, config: str = "c.yaml") -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "walkopt.search", str(workdir / config), "--quiet", *extra]
        + ([] if "--resume" in extra else ["--out", str(out)]),
        env=env(workdir),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def finish(proc: subprocess.Popen) -> tuple[int, str, str]:
    out, err = proc.communicate(timeout=180)
    return proc.returncode, out, err


@pytest.fixture(scope="module")
def uninterrupted(workdir) -> Path:
    out = workdir / "straight"
    code, _, err = finish(start(workdir, out))
    assert code == 0, err
    return out


def checkpoint(out: Path, config: str = "c.yaml") -> dict | None:
    fingerprint = load_config(out.parent / config).fingerprint()
    try:
        return runs.load_checkpoint(out / "checkpoint.pkl", fingerprint)
    except runs.RunError:
        return None


def wait_for_generation(
    proc: subprocess.Popen, out: Path, generations: int, config: str = "c.yaml"
) -> None:
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        doc = checkpoint(out, config)
        if doc is not None and len(doc["history"]) >= generations:
            assert proc.poll() is None, "the run finished before it could be interrupted"
            return
        time.sleep(0.005)
    raise AssertionError("no checkpoint appeared")


def history(out: Path) -> list[tuple]:
    with open(out / "history.csv") as f:
        return [tuple(row[c] for c in DETERMINISTIC) for row in csv.DictReader(f)]


def ga_generation(doc: dict) -> int:
    return sum(row["stage"] == "ga" for row in doc["history"])


def test_sigkill_then_resume_matches_uninterrupted_run(workdir, uninterrupted):
    out = workdir / "killed"
    proc = start(workdir, out)
    wait_for_generation(proc, out, 5)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)

    doc = checkpoint(out)
    saved = ga_generation(doc)
    assert 5 <= saved < GENERATIONS and doc["stage"] == "ga"
    # the checkpoint is written before history.csv: nothing shown as done is lost
    assert saved - 1 <= len(history(out)) <= saved

    code, stdout, err = finish(start(workdir, out, "--resume", str(out)))
    assert code == 0, err
    # it resumed at the checkpointed generation: only the generation in flight is recomputed
    assert f" {saved}/{GENERATIONS} done" in err
    assert (out / "best_params.json").read_text() == (
        uninterrupted / "best_params.json"
    ).read_text()
    assert history(out) == history(uninterrupted)
    assert f"results: {out}" in stdout


def test_staged_run_killed_in_its_second_stage_resumes_there(workdir):
    straight = workdir / "staged-straight"
    code, _, err = finish(start(workdir, straight, config="staged.yaml"))
    assert code == 0, err
    rows = list(csv.DictReader((straight / "history.csv").open()))
    wide = [float(r["best_cost"]) for r in rows if r["stage"] == "wide"]
    narrow = [float(r["best_cost"]) for r in rows if r["stage"] == "narrow"]
    assert len(wide) == len(narrow) == 100
    # the second stage starts around the first one's best point (member 0 of its population)
    assert narrow[0] <= wide[-1]

    out = workdir / "staged-killed"
    proc = start(workdir, out, config="staged.yaml")
    wait_for_generation(proc, out, 105, "staged.yaml")
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    doc = checkpoint(out, "staged.yaml")
    assert doc["stage"] == "narrow"
    code, _, err = finish(start(workdir, out, "--resume", str(out), config="staged.yaml"))
    assert code == 0, err
    assert "in stage narrow" in err
    assert history(out) == history(straight)
    assert (out / "best_params.json").read_text() == (straight / "best_params.json").read_text()


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_saves_a_resumable_checkpoint(workdir, uninterrupted, signum, code):
    out = workdir / f"signal-{signum}"
    proc = start(workdir, out)
    wait_for_generation(proc, out, 3)
    proc.send_signal(signum)
    returncode, _, err = finish(proc)
    assert returncode == code
    assert "Traceback" not in err and f"--resume {out}" in err
    assert err.count("resume with") == 1  # the run's own message: the watchdog stays silent

    doc = checkpoint(out)
    assert doc is not None and 3 <= ga_generation(doc) < GENERATIONS
    summary = (out / "summary.json").read_text()
    assert '"complete": false' in summary
    assert (out / "best_params.json").exists()
    if signum != signal.SIGINT:
        return  # resuming after SIGTERM is the same path as after SIGINT

    returncode, _, err = finish(start(workdir, out, "--resume", str(out)))
    assert returncode == 0, err
    assert (out / "best_params.json").read_text() == (
        uninterrupted / "best_params.json"
    ).read_text()
    assert history(out) == history(uninterrupted)


def test_checkpoint_keeps_arrays_exactly(tmp_path):
    arrays = [
        np.float32(1.5),
        np.arange(6, dtype=np.int32).reshape(2, 3),
        np.array([1, 2], np.uint32),
    ]
    doc = {"stage": "ga", "ga": [np.asarray(a) for a in arrays], "history": [{"cost": 0.5}]}
    runs.save_checkpoint(tmp_path / "c.pkl", "abc", doc)
    back = runs.load_checkpoint(tmp_path / "c.pkl", "abc")
    for a, b in zip(doc["ga"], back["ga"], strict=True):
        assert a.shape == b.shape and a.dtype == b.dtype
        np.testing.assert_array_equal(a, b)
    assert back["history"] == doc["history"]
    with pytest.raises(runs.RunError, match="different configuration"):
        runs.load_checkpoint(tmp_path / "c.pkl", "other")
