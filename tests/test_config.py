"""Config loading: defaults, one-line errors for every kind of bad input, and a CLI that never
shows a traceback (property test over mutated configs and parameter files)."""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from walkopt import search
from walkopt.config import Config, ConfigError, load_config, parse_config
from walkopt.model import params

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True, scope="module")
def _compilation_cache(tmp_path_factory):
    """Keep jax's persistent compilation cache of these in-process runs out of the home folder."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("WALKOPT_CACHE_DIR", str(tmp_path_factory.mktemp("jax-cache")))
        yield


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "c.yaml"
    path.write_text(text)
    return path


def test_default_yaml_is_the_search_from_the_literature_set():
    cfg = load_config(ROOT / "configs" / "default.yaml")
    stages = cfg.stage_configs()
    assert [name for name, _ in stages] == ["discover", "map", "walk", "economy", "robust"]
    assert [cfg.stage_kind(i) for i in range(5)] == ["discovery", "discovery"] + ["ga"] * 3
    first, second = stages[0][1], stages[1][1]
    assert [c.ga.algorithm for _, c in stages[2:]] == ["SAMR_GA", "CMA_ES", "CMA_ES"]
    assert first.ga.start == "literature"  # nothing found by an earlier search
    assert (first.simulation.gait_cycles, second.simulation.gait_cycles) == (3, 10)
    for maps in first.cost, second.cost:  # the maps span every speed and step length
        assert maps.speed_range_m_s is None and maps.step_length_range_m is None
    assert second.discovery.starts >= 256  # every cell of the first map (16 x 16)
    assert [c.simulation.timestep_s for _, c in stages] == [0.001] * 4 + [0.0005]
    # the stages at human speed score each candidate from the worst of three starts
    assert all(len(c.simulation.start_speed_factors) == 3 for _, c in stages[2:])
    assert all(c.cost.speed_range_m_s == (1.1, 1.4) for _, c in stages[2:])
    assert all(c.cost.step_length_range_m == (0.72, 0.85) for _, c in stages[2:])
    assert cfg.output.dir == str(ROOT / "runs" / "default")  # ../runs/default from configs/
    polish = load_config(ROOT / "configs" / "polish.yaml")  # the previous main job
    assert polish.start() == "default" and polish.pick.restarts == 2


def test_shipped_configs_load():
    smoke = load_config(ROOT / "configs" / "smoke.yaml")
    assert (smoke.problem, smoke.ga.population, smoke.ga.generations) == ("walking", 8, 2)
    assert [name for name, _ in smoke.stage_configs()] == ["discover", "speed"]
    assert [smoke.stage_kind(i) for i in range(2)] == ["discovery", "ga"]
    assert (smoke.refine.iterations, smoke.simulation.time_limit_s) == (2, 3.0)
    assert smoke.simulation.gait_cycles == 1
    sphere = load_config(ROOT / "configs" / "sphere.yaml")
    assert (sphere.problem, sphere.ga.population, sphere.ga.generations) == ("sphere", 32, 20)


def test_every_shipped_config_loads_from_any_working_folder(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)  # a config's paths (ga.start, output.dir): from its own folder
    loaded = {p.stem: load_config(p) for p in sorted((ROOT / "configs").glob("*.yaml"))}
    assert {"default", "paper", "smoke", "sphere"} <= set(loaded)
    for name, cfg in loaded.items():
        if cfg.ga.start.endswith(".json"):
            assert Path(cfg.ga.start).is_absolute() and Path(cfg.ga.start).is_file(), name
            params.load_json(cfg.ga.start)
        assert Path(cfg.output.dir) == ROOT / "runs" / name, name
    assert loaded["polish"].ga.start == "default" and loaded["paper"].ga.start == "literature"
    assert loaded["default"].start() == "literature"


def test_relative_paths_are_read_from_the_config_folder(monkeypatch, tmp_path):
    folder = tmp_path / "configs"
    folder.mkdir()
    params.save_json(tmp_path / "start.json", params.defaults())
    path = folder / "c.yaml"
    path.write_text("ga:\n  start: ../start.json\noutput:\n  dir: out/run\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    cfg = load_config(path)
    assert cfg.ga.start == str(tmp_path / "start.json") and Path(cfg.ga.start).is_file()
    assert cfg.output.dir == str(folder / "out" / "run")
    monkeypatch.chdir(tmp_path)
    assert load_config(Path("configs") / "c.yaml") == cfg  # however the file is named
    assert load_config(Path("configs") / "c.yaml").fingerprint() == cfg.fingerprint()
    # parse_config without a folder keeps the paths as given
    doc = yaml.safe_load(path.read_text())
    assert parse_config(doc).ga.start == "../start.json"
    assert parse_config(doc).output.dir == "out/run"
    # a results folder's config.yaml (resolved, absolute paths) loads anywhere as the same config
    (elsewhere / "config.yaml").write_text(cfg.to_yaml())
    again = load_config(elsewhere / "config.yaml")
    assert again == cfg and again.fingerprint() == cfg.fingerprint()


def test_absolute_paths_named_sets_and_defaults_stay(tmp_path):
    start = tmp_path / "abs.json"
    cfg = load_config(write(tmp_path, f"ga:\n  start: {start}\noutput:\n  dir: {tmp_path}/o\n"))
    assert (cfg.ga.start, cfg.output.dir) == (str(start), str(tmp_path / "o"))
    cfg = load_config(write(tmp_path, "ga:\n  start: default\n"))
    assert cfg.ga.start == "default"
    assert cfg.output.dir == "runs/default"  # the built-in default: from the working folder


def test_fingerprint_follows_the_resolved_start_file(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for folder in (a, b):
        folder.mkdir()
        (folder / "c.yaml").write_text("ga:\n  start: p.json\n")
    # the same text names two different files: two different runs
    assert load_config(a / "c.yaml").fingerprint() != load_config(b / "c.yaml").fingerprint()


def test_partial_config_fills_defaults(tmp_path):
    cfg = load_config(write(tmp_path, "ga:\n  population: 16\n"))
    assert cfg.ga.population == 16
    assert cfg.ga.generations == 50
    assert cfg.subject.mass_kg == 81.9


@pytest.mark.parametrize("text", ["", "\n\n", "# only a comment\n", "null\n", "~\n", "---\n"])
def test_empty_file_is_an_error(tmp_path, text):
    with pytest.raises(ConfigError) as info:
        load_config(write(tmp_path, text))
    assert str(info.value) == f"config file {tmp_path / 'c.yaml'} is empty"


def test_largest_seed_loads(tmp_path):
    cfg = load_config(write(tmp_path, f"ga:\n  seed: {2**32 - 1}\nrefine:\n  seed: {2**32 - 1}\n"))
    assert cfg.ga.seed == cfg.refine.seed == 2**32 - 1


def test_exponent_without_dot_is_a_number(tmp_path):
    # YAML 1.1 (PyYAML's own loader) reads 5e-4 as the string "5e-4"; the config reads YAML 1.2.
    cfg = load_config(
        write(tmp_path, "simulation:\n  timestep_s: 2.5e-4\nga:\n  mutation_std: 1e-2\n")
    )
    assert cfg.simulation.timestep_s == 2.5e-4
    assert cfg.ga.mutation_std == 0.01


def test_a_later_stage_may_use_a_distribution_strategy(tmp_path):
    text = "stages:\n  - name: a\n  - name: b\n    ga:\n      algorithm: CMA_ES\n"
    cfg = load_config(write(tmp_path, text))
    assert [c.ga.algorithm for _, c in cfg.stage_configs()] == ["GESMR_GA", "CMA_ES"]


def test_yaml_round_trip():
    cfg = parse_config({"problem": "sphere", "ga": {"population": 12, "algorithm": "SAMR_GA"}})
    assert parse_config(yaml.safe_load(cfg.to_yaml())) == cfg


def test_config_is_frozen():
    with pytest.raises(ValueError):
        Config().ga.population = 3


def test_fingerprint_ignores_output_only():
    base = Config()
    moved = parse_config({"output": {"dir": "elsewhere", "overwrite": True}})
    reseeded = parse_config({"ga": {"seed": 1}})
    assert base.fingerprint() == moved.fingerprint()
    assert base.fingerprint() != reseeded.fingerprint()


FINGERPRINTS = {  # before the joint-stop settings existed (commit 409dde8)
    "defaults": "514aedc79524317e",
    "configs/default.yaml": "8198d047dae7ae50",
    "configs/polish.yaml": "5db632465f790175",
    "configs/reflex.yaml": "31ee40bfc399d269",
    "configs/smoke.yaml": "007e6d46fbc4286b",
    "examples/map_job_run/config.yaml": "08701173168a4a52",
}


def test_joint_stops_enter_the_fingerprint_only_off_their_defaults():
    """Runs from before the joint-stop settings and the knee-stop band keep their fingerprints;
    another stop or a band changes it."""
    assert Config().fingerprint() == FINGERPRINTS["defaults"]
    for path in [k for k in FINGERPRINTS if k != "defaults"]:
        assert load_config(ROOT / path).fingerprint() == FINGERPRINTS[path], path
    stops = {"knee_stop_deg": 5.0, "stop_stiffness_nm_per_deg": 40.0}
    assert parse_config({"simulation": stops}).fingerprint() == FINGERPRINTS["defaults"]
    for key, value in (("knee_stop_deg", 0.0), ("stop_stiffness_nm_per_deg", 400.0)):
        other = parse_config({"simulation": {key: value}}).fingerprint()
        assert other != FINGERPRINTS["defaults"], key
    band = {"knee_stop_share_range": None, "knee_stop_share_weight": 1.0}
    assert parse_config({"cost": band}).fingerprint() == FINGERPRINTS["defaults"]
    for key, value in (("knee_stop_share_range", [0.0, 0.1]), ("knee_stop_share_weight", 0.2)):
        other = parse_config({"cost": {key: value}}).fingerprint()
        assert other != FINGERPRINTS["defaults"], key


BAD = [
    ("ga:\n  populaton: 16\n", "ga.populaton: unknown key"),
    ("colour: red\n", "colour: unknown key"),
    ("ga:\n  population: many\n", "ga.population: expected an integer, got 'many'"),
    ("ga:\n  population: true\n", "ga.population: expected an integer, got True"),
    ("ga:\n  population: 16.5\n", "ga.population: expected an integer, got 16.5"),
    ("ga:\n  population: 2\n", "ga.population: must be >= 4, got 2"),
    ("simulation:\n  timestep_s: 0.01\n", "simulation.timestep_s: must be <= 0.001, got 0.01"),
    ("simulation:\n  timestep_s: 0.0015\n", "simulation.timestep_s: must be <= 0.001, got 0.0015"),
    ("simulation:\n  timestep_s: 0\n", "simulation.timestep_s: must be >= 1e-05, got 0"),
    ("simulation:\n  timestep_s: 1e-30\n", "simulation.timestep_s: must be >= 1e-05, got 1e-30"),
    ("subject:\n  height_m: .nan\n", "subject.height_m: Input should be a finite number"),
    ("ga:\n  elite_ratio: 1.0\n", "ga.elite_ratio: must be < 1.0, got 1.0"),
    (f"ga:\n  seed: {2**70}\n", f"ga.seed: must be < 4294967296, got {2**70}"),
    (f"ga:\n  seed: {2**32}\n", "ga.seed: must be < 4294967296, got 4294967296"),
    ("ga:\n  seed: -1\n", "ga.seed: must be >= 0, got -1"),
    (f"refine:\n  seed: {2**70}\n", f"refine.seed: must be < 4294967296, got {2**70}"),
    (f"refine:\n  seed: {2**32}\n", "refine.seed: must be < 4294967296, got 4294967296"),
    ("refine:\n  seed: -3\n", "refine.seed: must be >= 0, got -3"),
    ("refine:\n  seed: 1.5\n", "refine.seed: expected an integer, got 1.5"),
    (
        "refine:\n  method: sgd\n",
        "refine.method: must be 'adam', 'lbfgs', 'smoothed', 'alpha' or 'none', got 'sgd'",
    ),
    ("problem: running\n", "problem: must be 'walking', 'sphere' or 'rastrigin'"),
    ("ga:\n  start: hand\n", "ga.start: must be 'literature', 'default' or a parameter file"),
    ("cost:\n  speed_range_m_s: [1.5, 1.0]\n", "cost.speed_range_m_s: must be [low, high]"),
    ("cost:\n  speed_range_m_s: [1.0]\n", "cost.speed_range_m_s"),
    ("cost:\n  speed_weight: -1\n", "cost.speed_weight: must be >= 0.0, got -1"),
    ("cost:\n  speed: 1.2\n", "cost.speed: unknown key"),
    ("pick:\n  candidates: 0\n", "pick.candidates: must be >= 1, got 0"),
    ("ga:\n  algorithm: CMA_ES\n", "ga.algorithm: the first stage must be a GA"),
    (
        "stages:\n  - name: a\n    ga:\n      algorithm: SNES\n",
        "stages.0.ga.algorithm: the first stage must be a GA",
    ),
    ("ga:\n  algorithm: CMAES\n", "ga.algorithm: must be 'SimpleGA'"),
    ("ga: 5\n", "ga: expected a mapping, got 5"),
    ("output:\n  overwrite: maybe\n", "output.overwrite: expected true or false, got 'maybe'"),
    ("- 1\n- 2\n", "expected a mapping at the top level, got list"),
    ("ga:\n  population: [1, 2\n", "is not valid YAML"),
    (
        "ga:\n  population: 8\nrefine:\n  top_k: 9\n",
        "refine.top_k: must be <= ga.population of the last stage (8), got 9",
    ),
    ("simulation:\n  start_speed_factors: [2.0]\n", "simulation.start_speed_factors: every"),
    ("pick:\n  half_timestep: yes please\n", "pick.half_timestep: expected true or false"),
    ("pick:\n  half_timestep_tolerance: 0\n", "pick.half_timestep_tolerance: must be > 0.0"),
    ("stages:\n  name: a\n", "stages: expected a list, got {'name': 'a'}"),
    ("stages:\n  - ga:\n      generations: 2\n", "stages.0.name: Field required"),
    ("stages:\n  - name: Fast\n", "stages.0.name: String should match pattern"),
    ("stages:\n  - name: a\n  - name: a\n", "stages.1.name: 'a' is used twice"),
    ("stages:\n  - name: refine\n", "stages.0.name: 'refine' is reserved"),
    ("stages:\n  - name: speed_r1\n", "stages.0.name: 'speed_r1' is reserved: restarts name"),
    ("pick:\n  restarts: -1\n", "pick.restarts: must be >= 0"),
    ("stages:\n  - name: a\n    colour: red\n", "stages.0.colour: unknown key"),
    ("stages:\n  - name: a\n    ga: [1]\n", "stages.0.ga: expected a mapping, got [1]"),
    ("stages:\n  - name: a\n    ga:\n      popsize: 8\n", "stages.0.ga.popsize: unknown key"),
    (
        "stages:\n  - name: a\n    ga:\n      population: 2\n",
        "stages.0.ga.population: must be >= 4, got 2",
    ),
    (
        "stages:\n  - name: a\n    simulation:\n      timestep_s: 1\n",
        "stages.0.simulation.timestep_s: must be <= 0.001, got 1",
    ),
    (
        "stages:\n  - name: a\n  - name: b\n    ga:\n      start: default\n",
        "stages.1.ga.start: only the first stage takes a start",
    ),
    (
        "stages:\n  - name: a\n    ga:\n      population: 8\nrefine:\n  top_k: 9\n",
        "refine.top_k: must be <= ga.population of the last stage (8), got 9",
    ),
]


@pytest.mark.parametrize(("text", "expected"), BAD)
def test_bad_config_one_line_error(tmp_path, text, expected):
    with pytest.raises(ConfigError) as info:
        load_config(write(tmp_path, text))
    message = str(info.value)
    assert expected in message
    assert "\n" not in message
    assert str(tmp_path / "c.yaml") in message


def test_missing_and_unreadable_files(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "absent.yaml")
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path)
    binary = tmp_path / "b.yaml"
    binary.write_bytes(b"\xff\xfe\x00ga")
    with pytest.raises(ConfigError, match="not UTF-8"):
        load_config(binary)


def one_line_failure(capsys, argv: list[str]) -> str:
    assert search.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    return err


def test_cli_exit_2_on_bad_input(capsys, tmp_path):
    assert "not found" in one_line_failure(capsys, [str(tmp_path / "absent.yaml")])
    bad = write(tmp_path, "ga:\n  populaton: 16\n")
    assert "ga.populaton: unknown key" in one_line_failure(capsys, [str(bad)])
    assert "unrecognized arguments" in one_line_failure(capsys, [str(bad), "--bogus"])
    assert "required" in one_line_failure(capsys, [])
    absent = write(tmp_path, f"ga:\n  start: {tmp_path / 'no.json'}\n")
    assert "cannot read parameter file" in one_line_failure(capsys, [str(absent)])
    relative = write(tmp_path, "ga:\n  start: no.json\n")  # from the config's folder, not cwd
    assert f"cannot read parameter file {tmp_path / 'no.json'}" in one_line_failure(
        capsys, [str(relative)]
    )
    assert "is empty" in one_line_failure(capsys, [str(write(tmp_path, "# nothing\n"))])
    seed = write(tmp_path, f"refine:\n  seed: {2**70}\n")
    assert "refine.seed: must be < 4294967296" in one_line_failure(capsys, [str(seed)])


# -- property test: whatever the config / parameter file, the CLI runs or exits 2 in one line ------

TINY = {
    "problem": "sphere",
    "ga": {"population": 8, "generations": 2, "seed": 0},
    "refine": {"method": "adam", "iterations": 2, "top_k": 1},
    "devices": {"count": 1},
}
VALUES = st.one_of(
    st.sampled_from([-1, 0, 1, 2, 4, 5, 9, 2**40]),
    st.sampled_from([-0.5, 0.0, 1e-9, 0.01, 0.3, 0.99, 1.5, 1e6, math.nan, math.inf]),
    st.sampled_from(["", "sphere", "rastrigin", "SAMR_GA", "lbfgs", "none", "x" * 300, "5e-4"]),
    st.booleans(),
    st.none(),
    st.lists(st.integers(0, 3), max_size=2),
    st.dictionaries(st.sampled_from(["a", "population"]), st.integers(0, 3), max_size=1),
)
VALID = {
    ("problem",): ["sphere", "rastrigin"],
    ("ga", "population"): [8, 12],
    ("ga", "generations"): [1, 3],
    ("ga", "algorithm"): ["SimpleGA", "MR15_GA", "SAMR_GA", "GESMR_GA"],
    ("ga", "mutation_std"): [0.01, 0.2],
    ("ga", "init_std"): [0.0, 0.3],
    ("ga", "elite_ratio"): [0.1, 0.5],
    ("ga", "seed"): [1, 7],
    ("refine", "method"): ["adam", "lbfgs", "none"],
    ("refine", "iterations"): [0, 3],
    ("refine", "top_k"): [1, 2],
    ("refine", "learning_rate"): [0.1, "5e-2"],
    ("refine", "max_grad_norm"): [0.5],
    ("subject", "mass_kg"): [60.0, 100],
    ("simulation", "timestep_s"): [0.001],
    ("output", "dir"): ["ignored"],
    ("devices", "count"): [0, 2],
    ("unknown",): [1],
    ("ga", "populaton"): [8],
}
PATHS = list(VALID)
MUTATION = st.sampled_from(PATHS).flatmap(
    lambda path: st.tuples(st.just(path), st.one_of(st.sampled_from(VALID[path]), VALUES))
)
SAFE_INT = {"population": 12, "generations": 3, "iterations": 3}


def mutate(doc: dict, path: tuple[str, ...], value) -> dict:
    """Set doc[path] = value; sizes that would make a valid run slow are kept small."""
    if (
        path[-1] in SAFE_INT
        and isinstance(value, int)
        and not isinstance(value, bool)
        and value > 9
    ):
        value = SAFE_INT[path[-1]]
    if path == ("problem",) and value == "walking":
        value = "rastrigin"
    out = json.loads(json.dumps(doc))
    node = out
    for key in path[:-1]:
        if not isinstance(node.get(key), dict):
            node[key] = {}
        node = node[key]
    node[path[-1]] = value
    return out


PARAM_DOCS = st.one_of(
    st.none(),
    st.none(),
    st.just("{not json"),
    st.just("[1, 2]"),
    st.dictionaries(
        st.sampled_from([*params.NAMES[:4], "k_unknown"]),
        st.one_of(
            st.floats(allow_nan=True, allow_infinity=True),
            st.sampled_from([p.default for p in params.PARAMETERS[:4]]),
            st.text(max_size=3),
            st.booleans(),
        ),
        max_size=3,
    ).map(json.dumps),
)


@settings(
    max_examples=30,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(
    mutations=st.lists(MUTATION, max_size=3),
    param_text=PARAM_DOCS,
)
def test_cli_runs_or_exits_2_in_one_line(capsys, mutations, param_text):
    doc = TINY
    for path, value in mutations:
        doc = mutate(doc, path, value)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cfg_path = tmp / "c.yaml"
        cfg_path.write_text(yaml.safe_dump(doc))
        argv = [str(cfg_path), "--out", str(tmp / "run"), "--quiet"]
        if param_text is not None:
            (tmp / "p.json").write_text(param_text)
            argv += ["--params", str(tmp / "p.json")]
        code = search.main(argv)
        event(f"exit {code}")
        out, err = capsys.readouterr()
        assert "Traceback" not in out + err
        if code == 0:
            assert (tmp / "run" / "summary.json").exists()
        else:
            assert code == 2
            assert err.count("\n") == 1, err


def test_with_seed_sets_every_seed_and_leaves_the_rest():
    cfg = Config.model_validate(
        {
            "ga": {"seed": 1},
            "stages": [
                {"name": "a", "kind": "discovery", "discovery": {"seed": 2, "batch": 8}},
                {"name": "b", "ga": {"generations": 3}},
                {"name": "c", "ga": {"seed": 4}},
            ],
        }
    )
    seeded = cfg.with_seed(9)
    assert (seeded.ga.seed, seeded.discovery.seed, seeded.refine.seed) == (9, 9, 9)
    assert [s.discovery for s in seeded.stages] == [{"seed": 9, "batch": 8}, {}, {}]
    assert [s.ga for s in seeded.stages] == [{}, {"generations": 3}, {"seed": 9}]
    assert {stage: c.ga.seed for stage, c in seeded.stage_configs()} == {"a": 9, "b": 9, "c": 9}
    assert seeded.fingerprint() != cfg.fingerprint()
