"""The discovery stage: the MAP-Elites archive by hand, the stage on a known problem, and a
discovery stage run, stopped and resumed to the identical archive."""

from __future__ import annotations

import csv
import json
import pickle
from pathlib import Path

import numpy as np
import pytest

from walkopt import search
from walkopt.config import ConfigError, parse_config
from walkopt.opt import archive, discovery, driver, synthetic
from walkopt.problems import make_objective

GRID = archive.Grid((0.0, 0.0), (1.0, 2.0), (2, 4))


@pytest.fixture(autouse=True, scope="module")
def _compilation_cache(tmp_path_factory):
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("WALKOPT_CACHE_DIR", str(tmp_path_factory.mktemp("jax-cache")))
        yield


def test_cells_by_hand():
    desc = np.array([[0.1, 0.1], [0.9, 1.9], [0.5, 0.5], [-3.0, 9.0], [np.nan, 0.1]])
    # bins: d0 in [0, 0.5) -> 0, [0.5, 1) -> 1; d1 in steps of 0.5; out of range -> the edge
    assert GRID.index(desc).tolist() == [0, 7, 5, 3, -1]
    np.testing.assert_allclose(GRID.centers()[5], [0.75, 0.75])


def test_insert_keeps_the_cheapest_per_cell():
    a = archive.empty(GRID, dim=3, descriptors=2)
    x = np.arange(12, dtype=np.float32).reshape(4, 3)
    desc = np.array([[0.1, 0.1], [0.2, 0.2], [0.9, 1.9], [0.3, 0.3]])
    cost = np.array([5.0, 3.0, 1.0, np.nan])  # two in cell 0 (3 wins), a NaN dropped
    walked = np.array([False, True, True, True])
    a, changed = archive.insert(a, GRID, x, cost, desc, walked, np.array([0.1, 0.2, 0.3, 0.4]))
    assert changed == 2 and a.filled.tolist() == [0, 7]
    np.testing.assert_array_equal(a.x[0], x[1])
    assert a.cost[0] == 3.0 and a.walked[0] and a.extra[0] == 0.2
    again, changed = archive.insert(
        a, GRID, x[:1], np.array([3.0]), desc[:1], walked[:1], np.array([9.0])
    )
    assert changed == 0 and again.extra[0] == 0.2  # a tie keeps the member
    assert a.cost[0] == 3.0  # the archive given is unchanged (a new one is returned)
    better, _ = archive.insert(a, GRID, x[:1], np.array([2.0]), desc[:1], walked[:1], [7.0])
    assert better.cost[0] == 2.0 and a.cost[0] == 3.0
    assert [int(c) for c in archive.best(better, 5)] == [7, 0]


def test_ask_mutates_members_along_iso_and_line_directions():
    a = archive.empty(GRID, dim=2, descriptors=2)
    pts = np.array([[0.2, 0.2], [0.6, 0.8]], np.float32)
    desc = np.array([[0.1, 0.1], [0.9, 1.9]])
    a, _ = archive.insert(a, GRID, pts, np.ones(2), desc, np.ones(2, bool), np.ones(2))
    rng = np.random.default_rng(0)
    same = archive.ask(rng, a, 50, iso_std=0.0, line_std=0.0)
    assert {tuple(p) for p in same.tolist()} <= {tuple(p) for p in pts.tolist()}
    line = archive.ask(rng, a, 500, iso_std=0.0, line_std=0.5)
    # every point lies on the line through the two members (or is one of them)
    d = pts[1] - pts[0]
    cross = (line[:, 0] - pts[0, 0]) * d[1] - (line[:, 1] - pts[0, 1]) * d[0]
    inside = (line > 0.0).all(1) & (line < 1.0).all(1)
    assert np.abs(cross[inside]).max() < 1e-5 and line.min() >= 0.0 and line.max() <= 1.0


def test_ask_draws_a_share_of_parents_among_the_walkers():
    """Three cells, one a walker: with walker_share 0.5 the first half of the batch are copies
    of the walker (no noise, so i = j gives the walker itself), the rest come from any cell; a
    map without walkers, or a share of 0, draws as before."""
    a = archive.empty(GRID, dim=2, descriptors=2)
    pts = np.array([[0.2, 0.2], [0.6, 0.8], [0.9, 0.1]], np.float32)
    desc = np.array([[0.1, 0.1], [0.9, 1.9], [0.9, 0.1]])
    walked = np.array([False, True, False])
    a, _ = archive.insert(a, GRID, pts, np.ones(3), desc, walked, np.ones(3))
    x = archive.ask(np.random.default_rng(1), a, 400, 0.0, 0.0, walker_share=0.5)
    assert (x[:200] == pts[1]).all()
    rest = {tuple(p) for p in x[200:].tolist()}
    assert rest == {tuple(p) for p in pts.tolist()}
    plain = archive.ask(np.random.default_rng(1), a, 400, 0.0, 0.2)
    shared = archive.ask(np.random.default_rng(1), a, 400, 0.0, 0.2, walker_share=0.0)
    assert np.array_equal(plain, shared)
    fallers = np.zeros(3, bool)
    none = archive.insert(
        archive.empty(GRID, 2, 2), GRID, pts, np.ones(3), desc, fallers, np.ones(3)
    )[0]
    np.testing.assert_array_equal(
        archive.ask(np.random.default_rng(2), none, 50, 0.01, 0.2, walker_share=1.0),
        archive.ask(np.random.default_rng(2), none, 50, 0.01, 0.2),
    )


def sphere_config(out: Path, generations: int = 8) -> dict:
    return {
        "problem": "sphere",
        "stages": [
            {
                "name": "map",
                "kind": "discovery",
                "discovery": {
                    "descriptors": ["coordinate_0", "coordinate_1"],
                    "lower": [0, 0],
                    "upper": [1, 1],
                    "bins": [5, 5],
                    "batch": 64,
                    "generations": generations,
                    "init_std": 0.05,
                    "iso_std": 0.1,
                },
            },
            {"name": "ga", "ga": {"generations": 3, "population": 16, "starts": 4}},
        ],
        "refine": {"method": "none"},
        "output": {"dir": str(out)},
        "devices": {"count": 1},
    }


def test_discovery_spreads_over_the_map_and_finds_the_minimum():
    """Sphere (minimum 0 at 0.3) from a start in one corner's cell: the archive fills the whole
    5 x 5 grid of the first two coordinates, and its best cell costs under 15 % of the start's."""
    cfg = parse_config(sphere_config(Path("unused"), 30)).stage_configs()[0][1]
    objective = synthetic.sphere()
    state = discovery.init(objective, cfg, np.full(19, 0.05, np.float32))
    first = state.archive.filled.size
    costs = []
    for _ in range(30):
        state, row = discovery.generation(objective, cfg, state)
        costs.append(row["best_cost"])
    assert first <= 4 and state.archive.filled.size == 25
    assert costs == sorted(costs, reverse=True)  # an elitist archive never loses its best
    assert costs[-1] < 0.15 * float(objective.evaluate(np.full((1, 19), 0.05))["cost"][0])


def test_a_discovery_run_resumes_to_the_identical_archive(tmp_path):
    straight = tmp_path / "straight"
    cfg = parse_config(sphere_config(straight))
    out = driver.search(cfg, make_objective, False, True, lambda: False)
    assert out.complete
    calls = {"n": 0}

    def stop_after_three() -> bool:
        calls["n"] += 1
        return calls["n"] > 3

    stopped = tmp_path / "stopped"
    cfg2 = parse_config(sphere_config(stopped))
    assert not driver.search(cfg2, make_objective, False, True, stop_after_three).complete
    doc = pickle.loads((stopped / "checkpoint.pkl").read_bytes())
    assert "map" in json.dumps(doc["stage"])  # stopped inside the discovery stage
    assert driver.search(cfg2, make_objective, True, True, lambda: False).complete
    rows = [list(csv.reader((d / "map.csv").open())) for d in (straight, stopped)]
    assert rows[0] == rows[1] and len(rows[0]) == 26  # header and 25 cells, bit for bit
    history = [list(csv.DictReader((d / "history.csv").open())) for d in (straight, stopped)]
    drop = ("rollouts_per_s", "sim_s_per_s", "wall_s")
    assert [{k: v for k, v in r.items() if k not in drop} for r in history[0]] == [
        {k: v for k, v in r.items() if k not in drop} for r in history[1]
    ]
    summary = json.loads((straight / "summary.json").read_text())
    assert summary["stages"][0]["algorithm"] == "MAP-Elites"
    assert summary["stages"][0]["cells"] == 25


def test_a_second_map_starts_from_every_cell_of_the_first():
    """A discovery stage after another takes the first map's `discovery.starts` cheapest cells as
    its initial population's first members, re-scored on its own problem; the rest are copies
    around them in turn. With one start it is the first stage's initialization."""
    cfg = parse_config(sphere_config(Path("unused"), 5)).stage_configs()[0][1]
    objective = synthetic.sphere()
    first = discovery.init(objective, cfg, np.full((1, 19), 0.05, np.float32))
    for _ in range(5):
        first, _ = discovery.generation(objective, cfg, first)
    cells = discovery.result(first, 100, "discover")
    assert len(cells) == first.archive.filled.size > 4
    d = cfg.discovery.model_copy(update={"starts": 100, "batch": 64, "init_std": 0.0})
    second = discovery.init(
        objective, cfg.model_copy(update={"discovery": d}), [c.x for c in cells]
    )
    a = second.archive
    assert a.filled.size == len(cells)  # every cell again, each with its own member
    assert sorted(a.cost[a.filled]) == pytest.approx(sorted(c.search_cost for c in cells))
    alone = discovery.init(objective, cfg, np.full((1, 19), 0.05, np.float32))
    again = discovery.init(objective, cfg, np.full(19, 0.05, np.float32))
    assert np.array_equal(alone.archive.x, again.archive.x)


def test_a_run_with_two_maps_hands_the_first_maps_cells_to_the_second(tmp_path):
    """The driver gives a discovery stage the previous stage's best `discovery.starts` points:
    the second map, started from all 25 cells with no noise, begins with the first map's best."""
    doc = sphere_config(tmp_path / "run", 6)
    second = {**doc["stages"][0], "name": "map2"}
    second["discovery"] = {**second["discovery"], "starts": 25, "init_std": 0.0, "generations": 1}
    doc["stages"].insert(1, second)
    out = driver.search(parse_config(doc), make_objective, False, True, lambda: False)
    assert out.complete
    stages = {s["stage"]: s for s in out.summary["stages"]}
    assert (
        stages["map2"]["cells"] == 25 and stages["map2"]["best_cost"] <= stages["map"]["best_cost"]
    )
    rows = list(csv.DictReader((tmp_path / "run" / "history.csv").open()))
    assert [r["stage"] for r in rows].count("map2") == 1


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"starts": 0}, "discovery.starts: must be >= 1"),
        ({"walker_share": 1.5}, "discovery.walker_share: must be <= 1"),
        ({"descriptors": ["speed_m_s", "speed_m_s"]}, "discovery.descriptors: must differ"),
        ({"descriptors": ["speed", "step_length_m"]}, "discovery.descriptors.0: must be"),
        ({"descriptors": ["speed_m_s", "knee_share"]}, "discovery.descriptors.1: must be"),
        ({"descriptors": ["k_kx", "knee_peak_pct"]}, "discovery.descriptors.0: must be a gait"),
        ({"bins": [0, 4]}, "discovery.bins: each must be in 1..1000, got 0"),
        ({"bins": [4]}, "discovery.bins"),
        ({"lower": [1.0, 0.2], "upper": [0.5, 1.0]}, "discovery.lower: must be below"),
        ({"batch": 2}, "discovery.batch: must be >= 4, got 2"),
        ({"iso_std": -1}, "discovery.iso_std: must be >= 0.0"),
        ({"emitters": 3}, "discovery.emitters: unknown key"),
    ],
)
def test_bad_discovery_settings_are_one_line_errors(tmp_path, capsys, change, message):
    doc = {"stages": [{"name": "map", "kind": "discovery", "discovery": change}]}
    with pytest.raises(ConfigError, match=message) as info:
        parse_config(doc)
    assert "\n" not in str(info.value)
    path = tmp_path / "c.yaml"
    path.write_text(json.dumps(doc))  # JSON is YAML
    assert search.main([str(path), "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message.split(":")[0] in err


@pytest.mark.parametrize(
    "name",
    [
        "knee_stop_share",
        "knee_peak_pct",
        "knee_peak_deg",
        "hip_swing_peak_deg",
        "thigh_swing_peak_deg",
    ],
)
def test_the_joint_descriptors_are_the_rollouts_metrics(name: str):
    """The descriptors are the metrics `knee_stop_share`, `knee_peak_pct`, `knee_peak_deg`,
    `hip_swing_peak_deg` and `thigh_swing_peak_deg` (`walkopt.model.cost`)."""
    m = {name: np.array([0.25, 0.0, 1.0, 0.0], np.float32)}
    knee = {"descriptors": ["speed_m_s", name], "lower": [0.6, 0.0]}
    knee.update(upper=[1.6, 0.5], bins=[10, 10])
    cfg = parse_config({"stages": [{"name": "map", "kind": "discovery", "discovery": knee}]})
    m.update(distance_m=np.full(4, 12.0), sim_time_s=np.full(4, 10.0))
    m.update(cost=np.full(4, 0.05), walked=np.ones(4, bool))
    stage = cfg.stage_configs()[0][1]
    _, desc, _, _ = discovery._score(m, np.zeros((4, 19), np.float32), stage, make_objective(stage))
    np.testing.assert_allclose(desc, [[1.2, 0.25], [1.2, 0.0], [1.2, 1.0], [1.2, 0.0]], rtol=1e-6)


@pytest.mark.parametrize(("hip", "name"), [("paper", "k_kex"), ("reflex", "g_hfl")])
def test_a_parameter_descriptor_is_its_physical_value(hip: str, name: str):
    """A map over a parameter of the walking model: the descriptor is the member's physical
    value, e.g. k_kex in N*m/rad (log-scaled between 10 and 5000: x 0.5 is sqrt(10 * 5000))."""
    from walkopt.model import declared

    spec = {"descriptors": [name, "knee_peak_pct"], "lower": [10.0, 0.0], "upper": [5000.0, 40.0]}
    doc = {
        "control": {"hip": hip},
        "stages": [{"name": "m", "kind": "discovery", "discovery": spec}],
    }
    stage = parse_config(doc).stage_configs()[0][1]
    objective = make_objective(stage)
    i = declared.names(hip).index(name)
    x = np.full((3, objective.dim), 0.5, np.float32)
    x[:, i] = [0.0, 0.5, 1.0]
    p = next(p for p in declared.DECLARED if p.name == name)
    m = {"cost": np.full(3, 0.05), "walked": np.ones(3, bool), "knee_peak_pct": np.full(3, 12.0)}
    _, desc, _, _ = discovery._score(m, x, stage, objective)
    middle = np.sqrt(p.lower * p.upper) if p.log else (p.lower + p.upper) / 2
    np.testing.assert_allclose(desc[:, 0], [p.lower, middle, p.upper], rtol=1e-5)
    np.testing.assert_allclose(desc[:, 1], 12.0)


def test_descriptors_must_fit_the_problem():
    with pytest.raises(ConfigError, match="do not describe the sphere problem"):
        parse_config({"problem": "sphere", "stages": [{"name": "d", "kind": "discovery"}]})
    knee = {"descriptors": ["coordinate_0", "knee_stop_share"]}
    with pytest.raises(ConfigError, match="do not describe the walking problem"):
        parse_config({"stages": [{"name": "d", "kind": "discovery", "discovery": knee}]})
    for hip, other in (("paper", "g_hfl"), ("reflex", "kp_t")):  # the other controller's
        spec = {"descriptors": [other, "knee_stop_share"]}
        doc = {
            "control": {"hip": hip},
            "stages": [{"name": "d", "kind": "discovery", "discovery": spec}],
        }
        with pytest.raises(ConfigError, match=f"parameter of control.hip {hip}"):
            parse_config(doc)
    with pytest.raises(ConfigError, match="do not describe the sphere problem"):
        spec = {"descriptors": ["k_kex", "coordinate_1"]}
        parse_config(
            {"problem": "sphere", "stages": [{"name": "d", "kind": "discovery", "discovery": spec}]}
        )


MAP = Path(__file__).resolve().parents[1] / "benchmarks" / "results"
MAP = MAP / "discovery_curriculum_seed0_map.csv"


def test_a_cell_of_the_map_is_a_parameter_set():
    from walkopt.model import params

    rows = list(csv.DictReader(MAP.open()))
    row = rows[3]
    p = params.from_map(MAP, int(row["cell"]))
    np.testing.assert_allclose(p, [float(row[n]) for n in params.NAMES], rtol=1e-6)
    with pytest.raises(params.ParamsError, match="has no cell 99999"):
        params.from_map(MAP, 99999)


@pytest.mark.parametrize("edge", [0.0, 1.0])
def test_a_point_on_the_box_edge_round_trips_through_a_parameter_file(tmp_path, edge):
    """to_physical of the box's edge is the bound in float32, a hair outside it in float64; the
    search presses against l_opt_ap's lower bound, so its best_params.json must load."""
    from walkopt.model import params

    physical = np.asarray(params.to_physical(np.full(params.DIM, edge, np.float32)))
    params.save_json(tmp_path / "p.json", physical)
    loaded = params.load_json(tmp_path / "p.json")
    bound = [p.upper if edge else p.lower for p in params.PARAMETERS]
    np.testing.assert_allclose(loaded, bound, rtol=1e-6)
    assert all(p.lower <= v <= p.upper for p, v in zip(params.PARAMETERS, loaded, strict=True))


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--map", str(MAP)], "--map and --cell go together"),
        (["--cell", "3"], "--map and --cell go together"),
        (["--map", str(MAP), "--cell", "99999"], f"map {MAP} has no cell 99999"),
        (["--params", "p.json", "--map", str(MAP), "--cell", "1"], "use either --params or"),
    ],
)
def test_evaluate_a_cell_bad_input(capsys, args, message):
    from walkopt import evaluate

    assert evaluate.main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err
