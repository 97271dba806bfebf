"""Odd and bad input to the commands and loaders: a one-line error and exit 2, or the value the user
meant, never a traceback, a hang, a silent guess or a lost file (commands run in subprocesses)."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from walkopt.config import ConfigError, load_config
from walkopt.model import params

ROOT = Path(__file__).resolve().parents[1]
SPHERE = ROOT / "configs" / "sphere.yaml"


def command(module: str, *args: str, cwd: Path, env: dict | None = None, timeout: float = 300):
    """Run `python -m walkopt.MODULE ARGS` in a subprocess; its (exit status, stdout, stderr)."""
    done = subprocess.run(
        [sys.executable, "-m", f"walkopt.{module}", *args],
        check=False,
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=cwd,
        env=env,
    )
    return done.returncode, done.stdout, done.stderr


def one_line_error(code: int, out: str, err: str, prog: str) -> str:
    """The message of a one-line exit-2 error (asserted)."""
    assert code == 2 and "Traceback" not in out + err, err
    assert err.count("\n") == 1 and err.startswith(f"walkopt.{prog}: error: "), err
    return err[len(f"walkopt.{prog}: error: ") :].rstrip("\n")


def snapshot(path: Path) -> dict[str, bytes]:
    return {str(p.relative_to(path)): p.read_bytes() for p in path.rglob("*") if p.is_file()}


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    """A finished sphere run (a few seconds)."""
    tmp = tmp_path_factory.mktemp("finished")
    code, _, err = command("search", str(SPHERE), "--out", str(tmp / "run"), "--quiet", cwd=tmp)
    assert code == 0, err
    return tmp / "run"


# -- search: empty paths, abbreviations, resume ------------------------------------------------


@pytest.mark.parametrize("flag", ["--resume", "--out", "--params"])
def test_an_empty_path_is_refused_and_output_dir_is_untouched(tmp_path, finished, flag):
    config = tmp_path / "c.yaml"
    config.write_text(SPHERE.read_text().replace("../runs/sphere", str(finished)))
    before = snapshot(finished)
    code, out, err = command("search", str(config), flag, "", "--overwrite", cwd=tmp_path)
    assert one_line_error(code, out, err, "search") == (
        f"argument {flag}: expected a path, got an empty string"
    )
    assert snapshot(finished) == before


def test_an_abbreviated_option_is_not_taken_for_another(tmp_path, finished):
    before = snapshot(finished)
    code, out, err = command("search", str(SPHERE), "--out", str(finished), "--ov", cwd=tmp_path)
    assert one_line_error(code, out, err, "search") == "unrecognized arguments: --ov"
    assert snapshot(finished) == before


def test_resuming_a_finished_run_writes_nothing(tmp_path, finished):
    before = snapshot(finished)
    code, out, err = command("search", str(SPHERE), "--resume", str(finished), cwd=tmp_path)
    assert code == 0 and err == f"nothing to resume: {finished} holds a finished run\n"
    assert f"results: {finished}" in out
    assert snapshot(finished) == before  # summary.json bit for bit (its wall_s too)
    both = ("--resume", str(finished), "--overwrite")
    code, out, err = command("search", str(SPHERE), *both, cwd=tmp_path)
    assert one_line_error(code, out, err, "search") == "use either --resume or --overwrite"
    assert snapshot(finished) == before


def test_params_is_recorded_in_the_config_summary_and_fingerprint(tmp_path):
    start = tmp_path / "start.json"
    params.save_json(start, params.to_physical(np.full(params.DIM, 0.4)))
    run = tmp_path / "run"
    code, out, err = command(
        "search", str(SPHERE), "--out", str(run), "--params", "start.json", "--quiet", cwd=tmp_path
    )
    assert code == 0, err
    assert load_config(run / "config.yaml").ga.start == str(start)
    assert json.loads((run / "summary.json").read_text())["start"] == str(start)
    # its checkpoint belongs to the run from start.json: resumed without it, it is foreign
    code, out, err = command("search", str(SPHERE), "--resume", str(run), cwd=tmp_path)
    assert "was written with a different configuration" in one_line_error(code, out, err, "search")


def test_seed_sets_every_seed_and_is_recorded(tmp_path, finished):
    run = tmp_path / "run"
    code, _, err = command(
        "search", str(SPHERE), "--out", str(run), "--seed", "7", "--quiet", cwd=tmp_path
    )
    assert code == 0, err
    cfg = load_config(run / "config.yaml")
    assert (cfg.ga.seed, cfg.discovery.seed, cfg.refine.seed) == (7, 7, 7)
    seeded = json.loads((run / "summary.json").read_text())["best_cost"]
    assert seeded != json.loads((finished / "summary.json").read_text())["best_cost"]
    code, out, err = command("search", str(SPHERE), "--out", str(run), "--seed", "-1", cwd=tmp_path)
    assert one_line_error(code, out, err, "search") == "--seed: must be in 0..4294967295, got -1"


# -- a run fails before it removes anything ----------------------------------------------------


def test_a_tiny_time_step_fails_before_the_folder_is_touched(tmp_path, finished):
    tiny = tmp_path / "tiny.yaml"
    tiny.write_text("simulation:\n  timestep_s: 1e-30\n")
    before = snapshot(finished)
    code, out, err = command(
        "search", str(tiny), "--out", str(finished), "--overwrite", cwd=tmp_path
    )
    assert one_line_error(code, out, err, "search") == (
        f"{tiny}: simulation.timestep_s: must be >= 1e-05, got 1e-30"
    )
    assert snapshot(finished) == before
    code, out, err = command("evaluate", "--config", str(tiny), cwd=tmp_path)
    assert "simulation.timestep_s: must be >= 1e-05" in one_line_error(code, out, err, "evaluate")


# -- YAML read as the user means it -------------------------------------------------------------


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "c.yaml"
    path.write_text(text)
    return path


def test_yaml_numbers_are_read_as_written(tmp_path):
    cfg = load_config(write(tmp_path, "ga:\n  generations: 010\n  population: 0x40\n"))
    assert cfg.ga.generations == 10 and cfg.ga.population == 64  # YAML 1.1: 010 is 8


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("ga:\n  generations: 1:30\n", "ga.generations: expected an integer, got '1:30'"),
        ("output:\n  overwrite: yes\n", "output.overwrite: expected true or false, got 'yes'"),
        ("ga:\n  seed: 1\n  seed: 2\n", "is not valid YAML: key 'seed' is given more than once"),
        ("ga: {seed: 1}\nga: {seed: 2}\n", "is not valid YAML: key 'ga' is given more than once"),
    ],
)
def test_yaml_11_readings_are_errors_naming_the_key(tmp_path, text, message):
    with pytest.raises(ConfigError, match=message.replace("(", r"\(")) as info:
        load_config(write(tmp_path, text))
    assert "\n" not in str(info.value)


def test_a_home_folder_path_is_expanded(tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    cfg = load_config(write(tmp_path, "output:\n  dir: ~/runs/x\n"))
    assert cfg.output.dir == str(tmp_path / "home" / "runs" / "x")


def test_a_first_stages_start_is_read_from_the_config_folder(tmp_path, monkeypatch):
    folder = tmp_path / "configs"
    folder.mkdir()
    params.save_json(folder / "start.json", params.defaults())
    text = "stages:\n  - name: one\n    ga:\n      start: start.json\n"
    (folder / "c.yaml").write_text(text)
    monkeypatch.chdir(tmp_path)
    cfg = load_config(Path("configs") / "c.yaml")
    assert cfg.stages[0].ga["start"] == str(folder / "start.json") == cfg.start()


def billion_laughs(levels: int = 9) -> str:
    text = 'a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]\n'
    for i in range(1, levels):
        text += f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]\n"
    return text


def test_an_alias_bomb_is_refused_at_once(tmp_path):
    bomb = write(tmp_path, billion_laughs())
    assert len(bomb.read_text()) < 600
    started = time.perf_counter()
    code, out, err = command("search", str(bomb), cwd=tmp_path, timeout=60)
    message = one_line_error(code, out, err, "search")
    assert message == (
        f"config file {bomb} is not valid YAML: its aliases expand to more than 100000 values "
        "(line 1)"
    )
    assert time.perf_counter() - started < 30  # the interpreter and imports; the check is instant


# -- parameter files --------------------------------------------------------------------------


def test_a_parameter_file_of_many_repeated_keys_is_read_in_linear_time(tmp_path):
    path = tmp_path / "p.json"
    path.write_text("{" + ", ".join(['"k_kex": 100.0'] * 300_000) + "}")
    started = time.perf_counter()
    with pytest.raises(params.ParamsError, match="'k_kex' is given more than once"):
        params.load_json(path)
    assert time.perf_counter() - started < 10  # quadratic: hours


def test_contradictory_bounds_and_normalized_are_errors(tmp_path):
    doc = json.loads(json.dumps(_listed()))
    doc["parameters"][3]["lower"] = 1.0
    path = tmp_path / "p.json"
    path.write_text(json.dumps(doc))
    name = params.NAMES[3]
    with pytest.raises(params.ParamsError, match=f"'{name}': lower bound 1.0 is not the model's"):
        params.load_json(path)
    doc = _listed()
    doc["parameters"][0]["value"] *= 2.0  # edited by hand, normalized left behind
    path.write_text(json.dumps(doc))
    with pytest.raises(params.ParamsError, match=f"'{params.NAMES[0]}': 'normalized' lists"):
        params.load_json(path)
    doc = _listed()
    doc["normalized"] = doc["normalized"][:5]
    path.write_text(json.dumps(doc))
    with pytest.raises(params.ParamsError, match="'normalized' must be a list of 19"):
        params.load_json(path)


def _listed() -> dict:
    doc_path = ROOT / "examples" / "example_run" / "best_params.json"
    return json.loads(doc_path.read_text())


# -- evaluate -----------------------------------------------------------------------------------


def test_evaluate_reads_no_start_point(tmp_path):
    """A config whose ga.start names a missing file: evaluate runs the given (or default) set."""
    config = write(
        tmp_path, "ga:\n  start: ../gone.json\nsimulation:\n  time_limit_s: 0.3\n  gait_cycles: 1\n"
    )
    p = tmp_path / "p.json"
    params.save_json(p, params.defaults())
    code, out, err = command(
        "evaluate", "--config", str(config), "--params", str(p), "--json", cwd=tmp_path
    )
    assert code == 0, err
    assert json.loads(out)["distance_m"] > 0.0


REFLEX = "control:\n  hip: reflex\nsimulation:\n  time_limit_s: 0.3\n  gait_cycles: 1\n"


def test_an_unknown_hip_controller_is_a_one_line_error(tmp_path):
    config = write(tmp_path, "control:\n  hip: pid\n")
    message = one_line_error(
        *command("evaluate", "--config", str(config), cwd=tmp_path), "evaluate"
    )
    assert "control.hip" in message and "'paper'" in message and "'reflex'" in message


def test_a_parameter_file_of_the_other_hip_controller_is_refused(tmp_path):
    """A paper-controller file given to the reflex controller, and the reverse."""
    paper, reflex = tmp_path / "paper.json", tmp_path / "reflex.json"
    params.save_json(paper, params.defaults())
    params.save_json(reflex, params.space("reflex").literature(), params.space("reflex"))
    config = write(tmp_path, REFLEX)
    run = command("evaluate", "--config", str(config), "--params", str(paper), cwd=tmp_path)
    message = one_line_error(*run, "evaluate")
    assert "'kp_t' is a parameter of control.hip: paper, not reflex" in message, message
    message = one_line_error(
        *command("evaluate", "--params", str(reflex), cwd=tmp_path), "evaluate"
    )
    assert "'k_lean' is a parameter of control.hip: reflex, not paper" in message, message
    code, _, err = command(
        "evaluate", "--config", str(config), "--params", str(reflex), cwd=tmp_path
    )
    assert code == 0, err


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("simulation:\n  knee_stop_deg: 12\n", "simulation.knee_stop_deg: must be <= 10.0, got 12"),
        (
            "simulation:\n  stop_stiffness_nm_per_deg: 0.1\n",
            "simulation.stop_stiffness_nm_per_deg: must be >= 0.3, got 0.1",
        ),
    ],
)
def test_joint_stops_out_of_bounds_are_one_line_errors(tmp_path, text, message):
    config = write(tmp_path, text)
    code, out, err = command("search", str(config), cwd=tmp_path)
    assert one_line_error(code, out, err, "search") == f"{config}: {message}"
    code, out, err = command("evaluate", "--config", str(config), cwd=tmp_path)
    assert message in one_line_error(code, out, err, "evaluate")


def test_the_reflex_controller_has_no_default_set(tmp_path):
    config = write(tmp_path, REFLEX + "ga:\n  start: default\n")
    message = one_line_error(*command("search", str(config), cwd=tmp_path), "search")
    assert "control.hip: reflex has none" in message, message
    message = one_line_error(
        *command("evaluate", "--config", str(write(tmp_path, REFLEX)), cwd=tmp_path), "evaluate"
    )
    assert "control.hip: reflex has no default parameter set" in message, message


@pytest.mark.parametrize(
    ("trace", "why"),
    [
        ("/proc/x.npz", "cannot create a file in /proc"),
        ("missing/x.npz", "folder missing does not exist"),
        (".", "it is a folder"),
    ],
)
def test_an_unwritable_trace_is_refused_before_the_rollout(tmp_path, trace, why):
    code, out, err = command("evaluate", "--trace", trace, cwd=tmp_path, timeout=120)
    message = one_line_error(code, out, err, "evaluate")
    assert message.startswith(f"cannot write trace {trace}: {why}")
    assert out == ""  # no rollout ran


# -- property test: generated YAML at the loader ------------------------------------------------

KEY = st.sampled_from(
    ["ga", "seed", "generations", "population", "simulation", "timestep_s", "dir", "output", "a"]
)
SCALAR = st.sampled_from(
    ["010", "0o17", "0x1F", "1:30", "yes", "no", "on", "~", "null", "", ".inf", "-.inf", ".nan",
     "1e-30", "5e-4", "2001-12-14", "1_000", "'quoted'", "!!python/object:os.system", "*undefined",
     "[1, 2]", "{a: 1}", "? complex", "<<: *x"]
)  # fmt: skip


@st.composite
def yaml_text(draw) -> str:
    """A small YAML document of odd scalars, anchors, aliases and repeated keys."""
    lines, anchors = [], []
    for _ in range(draw(st.integers(1, 8))):
        indent = "  " * draw(st.integers(0, 2))
        key = draw(KEY)
        kind = draw(st.sampled_from(["scalar", "anchor", "alias", "mapping"]))
        if kind == "anchor":
            name = f"x{len(anchors)}"
            anchors.append(name)
            lines.append(f"{indent}{key}: &{name} [{draw(SCALAR)}, {draw(SCALAR)}]")
        elif kind == "alias" and anchors:
            refs = ", ".join(
                f"*{draw(st.sampled_from(anchors))}" for _ in range(draw(st.integers(1, 9)))
            )
            lines.append(f"{indent}{key}: [{refs}]")
        elif kind == "mapping":
            lines.append(f"{indent}{key}:")
        else:
            lines.append(f"{indent}{key}: {draw(SCALAR)}")
    return "\n".join(lines) + "\n"


@settings(
    max_examples=300, deadline=1000, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(text=st.one_of(yaml_text(), st.just(billion_laughs()), st.text(max_size=60)))
def test_generated_yaml_loads_or_fails_in_one_line_quickly(tmp_path, text):
    path = tmp_path / "g.yaml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    try:
        cfg = load_config(path)
    except ConfigError as e:
        assert "\n" not in str(e) and str(path) in str(e)
    else:
        assert cfg.fingerprint()


@settings(max_examples=200, deadline=1000)
@given(
    doc=st.dictionaries(
        st.one_of(st.sampled_from(params.NAMES), st.text(max_size=5)),
        st.one_of(st.floats(allow_nan=True), st.integers(), st.text(max_size=3), st.none()),
        max_size=25,
    )
)
def test_generated_parameter_files_load_or_fail_in_one_line_quickly(doc):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "p.json"
        path.write_text(json.dumps(doc))
        try:
            values = params.load_json(path)
        except params.ParamsError as e:
            assert "\n" not in str(e) and str(path) in str(e)
        else:
            assert np.isfinite(values).all()
