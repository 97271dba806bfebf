"""`python -m walkopt.evaluate`: one rollout's metrics as JSON, a trace file, one-line errors."""

import json
import subprocess
import sys

import numpy as np
import pytest

from walkopt import evaluate
from walkopt.model import params
from walkopt.model import trace as trace_format

KEYS = (
    "distance_m", "steps", "gait_cycles", "fell", "fall_time_s", "sim_time_s", "positive_work_J",
    "cost_of_transport", "cost", "ankle_pd_work_J", "joint_limit_work_J", "knee_stop_impulse_Nms",
    "knee_units_impulse_Nms", "knee_stop_share", "knee_peak_pct", "knee_peak_deg",
    "hip_swing_peak_deg",
    "thigh_swing_peak_deg",
)  # fmt: skip


@pytest.fixture()
def short_config(tmp_path):
    path = tmp_path / "short.yaml"
    path.write_text("simulation:\n  time_limit_s: 0.6\n  gait_cycles: 1\n")
    return path


@pytest.mark.slow  # a full rollout and its trace through the CLI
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


def test_unwritable_trace_is_one_line_error_in_a_subprocess(tmp_path):
    """Checked before the rollout: exit 2, one stderr line, no traceback, nothing printed."""
    trace = tmp_path / "absent" / "t.npz"
    done = subprocess.run(
        [sys.executable, "-m", "walkopt.evaluate", "--json", "--trace", str(trace)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    assert done.stderr == (
        f"walkopt.evaluate: error: cannot write trace {trace}: folder {trace.parent} does not exist\n"
    )


def test_trace_into_a_file_or_onto_a_folder_is_refused(tmp_path, capsys):
    (tmp_path / "file").write_text("")
    for trace, needle in [
        (tmp_path / "file" / "t.npz", f"{tmp_path / 'file'} is not a folder"),
        (tmp_path, "it is a folder"),
    ]:
        assert evaluate.main(["--trace", str(trace)]) == 2
        out, err = capsys.readouterr()
        assert out == "" and err.count("\n") == 1 and needle in err and str(trace) in err


def test_text_output_is_tables_with_the_names_explained(short_config, capsys):
    assert evaluate.main(["--config", str(short_config)]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert lines[0].startswith("scored rollout") and "{" not in out
    assert max(map(len, lines)) < 160  # the ledger no longer prints as one dict
    cost = next(line for line in lines if line.split()[0] == "cost")
    assert "the search's cost" in cost
    ledger = lines.index("energy ledger (J, whole scored rollout; walkopt.model.ledger)")
    header = lines[ledger + 1 :]
    assert any(line.split() == ["SOL", "HFL", "HEX"] for line in header)
    assert any(line.split() == ["KHA", "KHP", "KEX", "KFL", "AKP", "ADF"] for line in header)
    assert any(line.split()[0] == "residual_J" for line in header)
