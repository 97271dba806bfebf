"""benchmarks/robustness.py: one batch for all walkers, one row per start speed, clean bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import yaml

from walkopt.model import params

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks" / "robustness.py"


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(SCRIPT), *args],
        check=False,
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_same_walker_twice_scores_the_same_from_every_start(tmp_path):
    cfg = tmp_path / "short.yaml"
    cfg.write_text(yaml.safe_dump({"simulation": {"time_limit_s": 0.3, "chunk_s": 0.1}}))
    walker = tmp_path / "walker.json"
    params.save_json(walker, params.defaults())
    out = tmp_path / "r.json"
    done = run(str(walker), str(walker), "--config", str(cfg), "--starts", "5", "--json", str(out))
    assert done.returncode == 0, done.stderr[-2000:]
    doc = json.loads(out.read_text())
    np.testing.assert_allclose(doc["factors"], [0.95, 0.975, 1.0, 1.025, 1.05], rtol=1e-6)
    assert doc["knee_stop_deg"] == 5.0 and doc["stop_stiffness_nm_per_deg"] == 40.0  # the config's
    a, b = doc["results"]
    assert len(a["walked_by_start"]) == len(a["steps_by_start"]) == 5
    # 0.3 s is not 10 gait cycles: nobody walks, and the cost is the fall branch 10 / (D + N)
    assert a["fraction_walking"] == 0.0 and a["c_mt_walking_median"] is None
    assert a["speed_walking_median"] is None
    assert a["cost_median"] > 1.0
    for key in (
        "fraction_walking",
        "cost_median",
        "cost_at_1",
        "walked_by_start",
        "steps_by_start",
    ):
        assert a[key] == b[key], key


def test_missing_file_is_a_one_line_error(tmp_path):
    done = run(str(tmp_path / "nope.json"))
    assert done.returncode == 2
    assert done.stderr.strip().count("\n") == 0 and "nope.json" in done.stderr
