"""The walking objective: early termination by compaction changes nothing but the cost of compute;
the cost is eq. 6 for a walker that falls and eq. 8 for one that completes its gait cycles."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from walkopt import config
from walkopt.model import cost, ledger, params, sim
from walkopt.model.start import start_peak
from walkopt.model.state import CyclePeak, Metrics
from walkopt.walking import batch, objective


def _spread(n: int, seed: int = 0) -> np.ndarray:
    x0 = np.asarray(params.to_normalized(params.literature()))
    x = x0 + 0.15 * np.random.default_rng(seed).standard_normal((n, 19))
    return np.asarray(params.to_physical(np.clip(x, 0, 1)), np.float32)


def test_compaction_gives_the_same_metrics_as_the_full_batch(monkeypatch):
    s = sim.build(sim.SimConfig(time_limit=1.0))
    runner = batch.BatchRunner(s, chunk_steps=500, min_bucket=2)
    scattered = batch._scatter._cache_size()  # shared by all runners of this process
    p = _spread(6)
    _, compact = runner.run(p, compact=True)
    _, full = runner.run(p, compact=False)
    assert compact["fell"].any()  # the spread population has early fallers to drop
    for key in ("cost", "distance_m", "steps", "positive_work_J", "fall_time_s"):
        # other batch shapes round differently in float32 (the fibre step's Newton iterations
        # carry it further than a single step did): equal to 1e-3
        np.testing.assert_allclose(compact[key], full[key], rtol=1e-3, atol=1e-6, err_msg=key)
    # compaction compiles once per bucket size, not once per count of walkers still going
    _, other = runner.run(_spread(6, seed=1))
    live_counts = {int((~m["fell"]).sum()) for m in (compact, other)} | {6}
    buckets = {runner.bucket(n, 6) for n in range(1, 7)}
    assert len(live_counts) > 1
    assert batch._scatter._cache_size() - scattered <= len(buckets)
    # a population above the per-device batch limit runs as consecutive batches of the limit
    limit = jax.device_count()
    parts = [runner.run(p[i : i + limit])[1] for i in range(0, len(p), limit)]
    monkeypatch.setattr(batch, "CPU_BATCH_PER_DEVICE", 1)
    _, split = runner.run(p)
    for key in ("cost", "distance_m", "steps"):
        np.testing.assert_array_equal(split[key], np.concatenate([m[key] for m in parts]), key)


def _metrics(**kw) -> Metrics:
    base = {
        "x0": 0.0, "distance": 0.0, "steps": 0, "cycles": 0, "last_leg": 0, "work_ce": 0.0,
        "work_ankle_pd": 0.0, "work_limits": 0.0, "knee_stop_impulse": 0.0,
        "knee_units_impulse": 0.0, "fallen": False, "done": False,
        "fall_time": np.inf, "finish_time": np.inf,
    }  # fmt: skip
    base.update(kw)
    books = ledger.init(np.float32(0.0), np.zeros((2, 3), np.float32), np.zeros((2, 6), np.float32))
    none = CyclePeak(*np.zeros((4, 2)), *np.zeros(2, np.float32), np.int32(0))
    peaks = {k: base.pop(k, none) for k in ("knee_peak", "hip_swing", "thigh_swing")}
    return Metrics(**{k: np.asarray(v) for k, v in base.items()}, **peaks, ledger=books)


def test_cost_is_eq6_for_a_fall_and_eq8_for_a_walker():
    mass = 81.9
    fell = _metrics(distance=2.5, steps=4, cycles=2, work_ce=300.0, fallen=True, fall_time=3.1)
    assert float(cost.cost(fell, mass)) == pytest.approx(10.0 / (2.5 + 4))
    walker = _metrics(
        distance=12.0, steps=20, cycles=10, work_ce=420.0, done=True, finish_time=14.0
    )
    assert float(cost.cost(walker, mass)) == pytest.approx(420.0 / (mass * 9.81 * 12.0))
    # not done within the time limit (standing still) counts as not walking
    still = _metrics(distance=0.05, steps=0, cycles=0, work_ce=1.0)
    assert float(cost.cost(still, mass)) == pytest.approx(10.0 / 0.1)
    assert float(cost.cost(walker, mass)) < float(cost.cost(fell, mass))


def test_speed_band_adds_its_weight_per_m_s_outside_the_band():
    mass = 81.9
    walker = _metrics(
        distance=12.0, steps=20, cycles=10, work_ce=420.0, done=True, finish_time=15.0
    )  # 0.8 m/s
    c_mt = 420.0 / (mass * 9.81 * 12.0)
    assert float(cost.mean_speed(walker)) == pytest.approx(0.8)
    slow = cost.Bands(speed=cost.Band(1.0, 1.5, weight=2.0))
    assert float(cost.cost(walker, mass, slow)) == pytest.approx(c_mt + 2.0 * 0.2)
    fast = cost.Bands(speed=cost.Band(0.5, 0.7, weight=1.0))
    assert float(cost.cost(walker, mass, fast)) == pytest.approx(c_mt + 0.1)
    inside = cost.Bands(speed=cost.Band(0.7, 0.9))
    assert float(cost.cost(walker, mass, inside)) == pytest.approx(c_mt)
    # a fall keeps eq. 6 whatever the band
    fell = _metrics(distance=2.5, steps=4, cycles=2, fallen=True, fall_time=3.1)
    assert float(cost.cost(fell, mass, slow)) == pytest.approx(10.0 / 6.5)
    assert float(cost.mean_speed(fell)) == 0.0


def test_step_length_band_adds_its_weight_per_m_outside_the_band():
    """12 m in 20 steps: 0.6 m per step; with the speed band too, both penalties add."""
    mass = 81.9
    walker = _metrics(
        distance=12.0, steps=20, cycles=10, work_ce=420.0, done=True, finish_time=15.0
    )
    c_mt = 420.0 / (mass * 9.81 * 12.0)
    assert float(cost.mean_step_length(walker)) == pytest.approx(0.6)
    short = cost.Bands(step=cost.Band(0.7, 0.85, weight=0.5))
    assert float(cost.cost(walker, mass, short)) == pytest.approx(c_mt + 0.5 * 0.1)
    long = cost.Bands(step=cost.Band(0.4, 0.5, weight=2.0))
    assert float(cost.cost(walker, mass, long)) == pytest.approx(c_mt + 2.0 * 0.1)
    both = cost.Bands(speed=cost.Band(1.0, 1.5, weight=2.0), step=cost.Band(0.7, 0.85, weight=0.5))
    assert float(cost.cost(walker, mass, both)) == pytest.approx(c_mt + 0.4 + 0.05)
    fell = _metrics(distance=2.5, steps=4, cycles=2, fallen=True, fall_time=3.1)
    assert float(cost.cost(fell, mass, short)) == pytest.approx(10.0 / 6.5)
    assert float(cost.mean_step_length(fell)) == 0.0


def test_the_knee_stop_share_and_its_band():
    """S / (S + U) by hand: 30 / (30 + 90), 0 / 50, 12 / 12, and 0 for a knee that carried nothing
    (0 / 0: a faller at its first step); a band [0, 0.1] of weight 2 adds 2 per unit above 0.1."""
    mass = 81.9
    walkers = _metrics(
        distance=np.full(4, 12.0), steps=np.full(4, 20), cycles=np.full(4, 10),
        work_ce=np.full(4, 420.0), done=np.ones(4, bool), finish_time=np.full(4, 15.0),
        knee_stop_impulse=[30.0, 0.0, 12.0, 0.0], knee_units_impulse=[90.0, 50.0, 0.0, 0.0],
    )  # fmt: skip
    share = np.asarray(cost.knee_stop_share(walkers))
    np.testing.assert_allclose(share, [0.25, 0.0, 1.0, 0.0], rtol=1e-6)
    c_mt = 420.0 / (mass * 9.81 * 12.0)
    knee = cost.Bands(knee_stop=cost.Band(0.0, 0.1, weight=2.0))
    penalty = [2.0 * 0.15, 0.0, 2.0 * 0.9, 0.0]
    np.testing.assert_allclose(cost.cost(walkers, mass, knee), c_mt + np.array(penalty), rtol=1e-5)
    fell = _metrics(distance=2.5, steps=4, cycles=2, fallen=True, fall_time=3.1)
    fell = fell.replace(knee_stop_impulse=np.asarray(5.0))
    assert float(cost.cost(fell, mass, knee)) == pytest.approx(10.0 / 6.5)


def test_a_cycle_peak_by_hand():
    """`sim.cycle_peak` over hand-made samples of one leg (the other never strikes): strikes at 0,
    1 and 2 s. The first cycle is not counted (no stride before it). In the second, with the
    knee's window (the first 40 % of the 1 s stride before), the peak is 30 deg at 1.15 s: 15 %
    of its 1 s stride; a deeper angle at 1.5 s lies beyond it. With the swing hip's window (after
    60 %) the peak is that at 1.8 s, 25 deg at 80 %, and not the deeper one at 1.5 s.
    `cost.knee_peak_pct`, `knee_peak_deg`, `hip_swing_peak_deg` and `thigh_swing_peak_deg` are
    0 before a counted cycle; the last reads its own peak (here given the knee's)."""
    t, angle = 0.01 * np.arange(301), np.zeros(301)
    angle[10], angle[115], angle[150], angle[180] = 0.9, np.radians(30.0), 0.9, np.radians(25.0)
    knee = hip = start_peak(jnp.zeros((), jnp.float32))
    walker = _metrics(done=True)
    for i in range(301):
        strike = np.array([i in (0, 100, 200), False])
        sample = np.array([angle[i], 0.0], np.float32)
        knee = sim.cycle_peak(knee, strike, sample, np.float32(t[i]), sim.KNEE_PEAK_WINDOW)
        hip = sim.cycle_peak(hip, strike, sample, np.float32(t[i]), sim.HIP_SWING_WINDOW)
        if i == 199:
            walker = walker.replace(knee_peak=knee, hip_swing=hip, thigh_swing=knee)
            peaks = (cost.knee_peak_pct, cost.knee_peak_deg, cost.hip_swing_peak_deg)
            peaks += (cost.thigh_swing_peak_deg,)
            assert [float(f(walker)) for f in peaks] == [0.0, 0.0, 0.0, 0.0]
    assert int(knee.count) == int(hip.count) == 1
    walker = walker.replace(knee_peak=knee, hip_swing=hip, thigh_swing=knee)
    np.testing.assert_allclose(float(cost.knee_peak_pct(walker)), 15.0, rtol=1e-4)
    np.testing.assert_allclose(float(cost.knee_peak_deg(walker)), 30.0, rtol=1e-4)
    np.testing.assert_allclose(float(hip.pct_sum), 80.0, rtol=1e-4)
    np.testing.assert_allclose(float(cost.hip_swing_peak_deg(walker)), 25.0, rtol=1e-4)
    np.testing.assert_allclose(float(cost.thigh_swing_peak_deg(walker)), 30.0, rtol=1e-4)


def test_config_speed_band_reaches_the_rollout_cost():
    doc = {"simulation": {"gait_cycles": 2, "time_limit_s": 4.0}}
    free = objective.walking_objective(config.parse_config(doc))
    banded = objective.walking_objective(
        config.parse_config({**doc, "cost": {"speed_range_m_s": [2.0, 3.0], "speed_weight": 1.0}})
    )
    x = params.to_normalized(params.defaults())[None]
    a = {k: np.asarray(v)[0] for k, v in free.evaluate(x).items()}
    b = {k: np.asarray(v)[0] for k, v in banded.evaluate(x).items()}
    assert a["walked"] and b["walked"]
    v = a["distance_m"] / a["sim_time_s"]
    assert a["mean_speed_m_s"] == pytest.approx(v, rel=1e-5) and 0.8 < v < 2.0
    assert a["cost"] == pytest.approx(a["cost_of_transport"], rel=1e-6)
    assert b["cost"] == pytest.approx(a["cost"] + 2.0 - v, rel=1e-5)
    # the differentiable cost carries the band too (its unchunked rollout differs in roundoff)
    g = banded.smooth_cost(jax.numpy.asarray(x[0]))
    assert float(g) == pytest.approx(b["cost"], abs=0.01)
    # a step-length band from the config: D / N outside [0.1, 0.2] m costs its weight per m
    stepped = objective.walking_objective(
        config.parse_config(
            {**doc, "cost": {"step_length_range_m": [0.1, 0.2], "step_length_weight": 2.0}}
        )
    )
    c = {k: np.asarray(v)[0] for k, v in stepped.evaluate(x).items()}
    step = a["distance_m"] / a["steps"]
    assert step > 0.2 and c["cost"] == pytest.approx(a["cost"] + 2.0 * (step - 0.2), rel=1e-5)


def test_a_real_fall_gets_the_fall_cost():
    cfg = config.parse_config({"simulation": {"gait_cycles": 10, "time_limit_s": 3.0}})
    obj = objective.walking_objective(cfg)
    weak = params.defaults()
    weak[params.INDEX["f_max_ap"]] = params.PARAMETERS[params.INDEX["f_max_ap"]].lower
    m = {k: np.asarray(v) for k, v in obj.evaluate(params.to_normalized(weak)[None]).items()}
    assert bool(m["fell"][0]) and not bool(m["walked"][0])
    assert m["cost"][0] == pytest.approx(10.0 / (max(m["distance_m"][0], 0) + m["steps"][0]))


def test_ga_start_picks_the_center_of_the_initial_population():
    for start, physical in (("literature", params.literature()), ("default", params.defaults())):
        obj = objective.walking_objective(config.parse_config({"ga": {"start": start}}))
        np.testing.assert_allclose(params.to_physical(obj.x0), physical, rtol=1e-5)
    assert not np.allclose(params.literature(), params.defaults())


def test_ga_start_from_a_parameter_file(tmp_path):
    start = params.literature()
    start[params.INDEX["kp_h"]] *= 1.1
    params.save_json(tmp_path / "best_params.json", start)
    cfg = config.parse_config({"ga": {"start": str(tmp_path / "best_params.json")}})
    obj = objective.walking_objective(cfg)
    np.testing.assert_allclose(params.to_physical(obj.x0), start, rtol=1e-5)


def test_worse_takes_each_candidates_higher_cost_run():
    a = {"cost": np.array([1.0, 5.0, 2.0]), "steps": np.array([1, 2, 3]), "e": np.zeros((3, 2))}
    b = {"cost": np.array([3.0, 4.0, 2.0]), "steps": np.array([7, 8, 9]), "e": np.ones((3, 2))}
    w = batch.worse(a, b)
    np.testing.assert_array_equal(w["cost"], [3.0, 5.0, 2.0])
    np.testing.assert_array_equal(w["steps"], [7, 2, 3])  # ties keep a
    np.testing.assert_array_equal(w["e"], [[1, 1], [0, 0], [0, 0]])


def test_a_candidates_counts_are_its_rollouts_and_the_seconds_they_simulated():
    """`worst_case` counts each candidate's K rollouts and the seconds they simulated: a faller's
    rollout stops at its fall, so fallers cost less than the time limit."""
    s = sim.build(sim.SimConfig(time_limit=1.0))
    runner = batch.BatchRunner(s, chunk_steps=500, min_bucket=2)
    p, factors = _spread(3), np.array([0.95, 1.0], np.float32)
    m = batch.worst_case(runner, p, factors)
    _, each = runner.run(np.repeat(p, 2, 0), speed=np.tile(factors, 3))
    np.testing.assert_array_equal(m["rollouts"], [2, 2, 2])
    ends = np.where(each["fell"], each["fall_time_s"], 1.0).reshape(3, 2)  # fall or time limit
    np.testing.assert_allclose(m["simulated_s"], ends.sum(-1), atol=4 * s.cfg.dt)
    fell = each["fell"].reshape(3, 2).any(-1)
    assert fell.any() and np.all(m["simulated_s"][fell] < 2.0 - 0.1)
    both = batch.worse(m, m)  # two runs of one candidate: the counts add up
    np.testing.assert_array_equal(both["rollouts"], [4, 4, 4])
    np.testing.assert_allclose(both["simulated_s"], 2 * m["simulated_s"])
    np.testing.assert_array_equal(both["cost"], m["cost"])


def test_keep_latest_runs_once_per_new_array_and_keeps_only_the_latest():
    calls = []
    kept = objective.keep_latest(lambda a: calls.append(a.copy()) or float(a.sum()))
    a, b = np.ones(3, np.float32), np.arange(3, dtype=np.float32)
    assert [kept(a), kept(a.copy()), kept(b), kept(a)] == [3.0, 3.0, 3.0, 3.0]
    assert len(calls) == 3  # a, b, then a again: only the latest result is kept
    kept(a.reshape(1, 3))  # equal bytes, another shape: another call
    kept(a.astype(np.float64))  # another dtype: another call
    assert len(calls) == 5


def test_runners_of_equal_simulation_settings_share_their_compiled_programs():
    """Stages that differ in their cost only (a speed band) run one simulator's programs: a batch
    shape traced and compiled for one stage is not traced again for the next."""
    doc = {"simulation": {"gait_cycles": 1, "time_limit_s": 2.0}}
    plain = batch.batch_runner(config.parse_config(doc))
    banded = batch.batch_runner(
        config.parse_config({**doc, "cost": {"speed_range_m_s": [2.0, 3.0], "speed_weight": 1.0}})
    )
    assert banded.s is plain.s and banded._advance is plain._advance
    p = np.concatenate([params.defaults()[None], _spread(3, seed=2)]).astype(np.float32)
    _, a = plain.run(p)
    compiled = plain._init._cache_size(), plain._advance._cache_size()
    _, b = banded.run(p)
    assert (banded._init._cache_size(), banded._advance._cache_size()) == compiled
    np.testing.assert_array_equal(a["distance_m"], b["distance_m"])
    # the band is the runner's own: a walker (the default set) pays it, a faller does not
    assert a["walked"][0] and b["cost"][0] > a["cost"][0] and not a["walked"].all()
    np.testing.assert_array_equal(b["cost"][~a["walked"]], a["cost"][~a["walked"]])
    # another time step is another simulator, with programs of its own
    halved = batch.batch_runner(config.parse_config({"simulation": {"timestep_s": 0.00025}}))
    assert halved.s is not plain.s and halved._advance is not plain._advance


def test_the_pick_scores_checks_and_describes_a_walker_from_one_run(monkeypatch):
    """The final pick evaluates a walker alone, then its check and the result describe it: one
    batch of its starts serves all three."""
    cfg = config.parse_config(
        {"simulation": {"gait_cycles": 1, "time_limit_s": 1.5, "start_speed_factors": [0.95, 1]}}
    )
    runs = []
    run = batch.BatchRunner.run
    monkeypatch.setattr(
        batch.BatchRunner, "run", lambda self, *a, **k: runs.append(1) or run(self, *a, **k)
    )
    obj = objective.walking_objective(cfg)
    x = np.asarray(obj.x0, np.float32)
    scored = {k: np.asarray(v)[0] for k, v in obj.evaluate(x[None]).items()}
    described = obj.describe(x)
    assert len(runs) == 1
    assert scored["rollouts"] == 2 and "rollouts" not in described  # counts are not results
    for k in ("cost", "distance_m", "steps", "positive_work_J"):
        assert described[k] == pytest.approx(float(scored[k]), rel=1e-6), k
    obj.evaluate(np.stack([x, x]))  # a population is always run
    obj.evaluate(np.stack([x, x]))
    assert len(runs) == 3
    obj.describe(np.clip(x + 0.01, 0, 1))  # another walker
    assert len(runs) == 4


@pytest.mark.slow
def test_half_timestep_cost_is_the_worse_of_both_time_steps():
    """`cost.half_timestep`: each candidate's metrics are those of its worse run, at dt (worst of
    the start speeds) or at dt / 2 (nominal start)."""
    doc = {
        "simulation": {"gait_cycles": 1, "time_limit_s": 1.0, "start_speed_factors": [0.95, 1.0]}
    }
    x = np.clip(params.to_normalized(params.defaults()) + _offsets(), 0, 1).astype(np.float32)
    both = objective.walking_objective(
        config.parse_config({**doc, "cost": {"half_timestep": True}})
    )
    at_dt = objective.walking_objective(config.parse_config(doc))
    half = {
        "simulation": {**doc["simulation"], "timestep_s": 0.00025, "start_speed_factors": [1.0]}
    }
    at_half = objective.walking_objective(config.parse_config(half))
    m, a, h = ({k: np.asarray(v) for k, v in o.evaluate(x).items()} for o in (both, at_dt, at_half))
    assert not np.array_equal(a["cost"], h["cost"])
    np.testing.assert_array_equal(m["cost"], np.maximum(a["cost"], h["cost"]))
    from_half = h["cost"] > a["cost"]
    np.testing.assert_array_equal(
        m["distance_m"], np.where(from_half, h["distance_m"], a["distance_m"])
    )


def _offsets() -> np.ndarray:
    """Three candidates: the default set and two neighbours."""
    return np.array([0.0, 0.02, -0.02], np.float32)[:, None] * np.ones(19, np.float32)
