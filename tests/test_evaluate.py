"""`python -m walkopt.evaluate`: one rollout's metrics as JSON, a trace file, one-line errors."""

import json

import numpy as np
import pytest

from walkopt import evaluate
from walkopt.model import params
from walkopt.model import trace as trace_format

KEYS = (
    "distance_m", "steps", "gait_cycles", "fell", "fall_time_s", "sim_time_s", "positive_work_J",
    "cost_of_transport", "cost", "ankle_pd_work_J", "joint_limit_work_J",
)  # fmt: skip


@pytest.fixture()
def short_config(tmp_path):
    path = tmp_path / "short.yaml"
    path.write_text("simulation:\n  time_limit_s: 0.6\n  gait_cycles: 1\n")
    return path


def test_json_metrics_and_trace(short_config, tmp_path, capsys):
    trace = tmp_path / "trace.npz"
    code = evaluate.main(["--config", str(short_config), "--json", "--trace", str(trace)])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert set(KEYS) <= set(out)
    assert out["distance_m"] > 0.0 and out["sim_time_s"] > 0.0 and out["positive_work_J"] > 0.0
    # cost follows eq. 6: fell or not done -> 10 / (D + N); done -> W+ / (m g D)
    if out["walked"]:
        assert out["cost"] == pytest.approx(out["cost_of_transport"])
    else:
        assert out["cost"] == pytest.approx(10.0 / (out["distance_m"] + out["steps"]), rel=1e-5)
    tr = trace_format.load(trace)
    assert tr["unit_force"].shape[1:] == (2, 9) and tr["fsm"].shape[1:] == (2, 3)
    assert np.isfinite(tr["joint_torque"]).all()


def test_parameter_file_is_used(short_config, tmp_path, capsys):
    p = params.defaults()
    p[params.INDEX["f_max_ap"]] = 3000.0
    path = tmp_path / "p.json"
    params.save_json(path, p)
    assert evaluate.main(["--config", str(short_config), "--params", str(path), "--json"]) == 0
    weak = json.loads(capsys.readouterr().out)
    assert evaluate.main(["--config", str(short_config), "--json"]) == 0
    default = json.loads(capsys.readouterr().out)
    assert weak["positive_work_J"] != default["positive_work_J"]


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--config", "missing.yaml"], "missing.yaml"),
        (["--params", "missing.json"], "missing.json"),
    ],
)
def test_missing_files_are_one_line_errors(args, needle, capsys):
    assert evaluate.main(args) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and "\n" not in err and "Traceback" not in err


def test_wrong_config_key_and_bad_params(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("simulation:\n  time_step: 0.001\n")
    assert evaluate.main(["--config", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert "time_step" in err and "\n" not in err
    out_of_bounds = tmp_path / "p.json"
    out_of_bounds.write_text(json.dumps({"k_kex": -5.0}))
    assert evaluate.main(["--params", str(out_of_bounds)]) == 2
    err = capsys.readouterr().err.strip()
    assert "k_kex" in err and "\n" not in err
    garbage = tmp_path / "g.json"
    garbage.write_text("{not json")
    assert evaluate.main(["--params", str(garbage)]) == 2
    assert "not valid JSON" in capsys.readouterr().err
