"""Full rollouts of the default parameter set and of the shipped walkers (examples/*_run, found by
the search), each under its own run's simulation config: per leg and cycle, from the leg's second
toe off on, the events come in the paper's order TO -> 48 deg -> max extension -> HS -> FF -> max
stance flexion (Fig. 3), and so the knee FSM visits 2, 3, 4, 1 and the ankle FSM 3, 1, 2."""

import dataclasses
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from sequences import visits

from walkopt import config
from walkopt.model import control, cost, params, sim
from walkopt.walking import settings

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
ORDER = ["TO", "K48", "MAXEXT", "HS", "FF", "MAXFLEX"]


RUNS = sorted(p.parent.name for p in EXAMPLES.glob("*_run/best_params.json"))


@pytest.mark.parametrize("run", ["defaults", *RUNS])
def test_event_sequence_per_cycle_follows_the_paper(run: str):
    if run == "defaults":
        cfg, walker = sim.SimConfig(), params.defaults()
    else:
        cfg = settings.sim_config(config.load_config(EXAMPLES / run / "config.yaml"))
        walker = params.load_json(EXAMPLES / run / "best_params.json")
    s = sim.build(dataclasses.replace(cfg, time_limit=8.0))
    p = jnp.asarray(walker, jnp.float32)
    st, out = jax.jit(lambda p: sim.record(s, params.Params.from_vector(p), every=1))(p)
    events, fsm = np.asarray(out.events), np.asarray(out.fsm)
    for leg in (0, 1):
        # from the second toe off of the leg on (its first swing starts from the human start
        # posture, not from the model's own stance), whole cycles in the paper's order
        second_to = int(np.flatnonzero(events[:, leg, 0])[1])
        t, e = np.nonzero(events[second_to:, leg, :])
        seq = [control.EVENTS[j] for j in e[np.argsort(t, kind="stable")]]
        cycles = len(seq) // len(ORDER)
        assert cycles >= 3, (leg, seq)
        assert seq[: cycles * len(ORDER)] == ORDER * cycles, (leg, seq)
        after = fsm[second_to + 1 :, leg]  # fsm is sampled before the step
        knee, ankle = visits(after[:, 1]), visits(after[:, 0])
        assert knee[: 4 * cycles] == [2, 3, 4, 1] * cycles, (leg, knee)
        assert ankle[: 3 * cycles] == [3, 1, 2] * cycles, (leg, ankle)
    assert int(st.metrics.steps) >= 8
    q = np.asarray(out.qpos)[:, 3:].reshape(-1, 2, 3)
    knee = _cycle_peaks(events, q[:, :, 1], sim.KNEE_PEAK_WINDOW)
    hip = _cycle_peaks(events, q[:, :, 0], sim.HIP_SWING_WINDOW)
    pitch = np.asarray(out.qpos)[:, 2:3]
    thigh = _cycle_peaks(events, q[:, :, 0] - pitch, sim.HIP_SWING_WINDOW)
    np.testing.assert_allclose(float(cost.knee_peak_pct(st.metrics)), knee[:, 1].mean(), atol=0.2)
    peak = float(cost.knee_peak_deg(st.metrics))
    np.testing.assert_allclose(peak, np.degrees(knee[:, 0]).mean(), atol=0.05)
    swing = float(cost.hip_swing_peak_deg(st.metrics))
    np.testing.assert_allclose(swing, np.degrees(hip[:, 0]).mean(), atol=0.05)
    swing = float(cost.thigh_swing_peak_deg(st.metrics))
    np.testing.assert_allclose(swing, np.degrees(thigh[:, 0]).mean(), atol=0.05)


def _cycle_peaks(events: np.ndarray, angle: np.ndarray, window: tuple[float, float]) -> np.ndarray:
    """Each counted cycle's peak (rad) and its time (% of the cycle) [n, 2] by the definition of
    `sim.cycle_peak`, from a trace sampled every step: per leg, from its second counted heel
    strike on, the first largest angle within the window (fractions of the stride before), over
    the stride that follows."""
    hs = events[:, :, control.EVENTS.index("HS")]
    strikes, last = ([], []), 0
    for i in range(len(hs)):
        counted = [leg for leg in (0, 1) if hs[i, leg] and leg != last]
        for leg in counted:
            strikes[leg].append(i)
        last = counted[0] if counted else last
    out = []
    for leg in (0, 1):
        s = strikes[leg]
        for before, start, end in zip(s, s[1:], s[2:]):
            lo = start + int(np.ceil(window[0] * (start - before) - 1e-6))
            hi = min(start + int(np.floor(window[1] * (start - before) + 1e-6)), end - 1)
            i = lo + int(np.argmax(angle[lo : hi + 1, leg]))
            out.append((angle[i, leg], 100.0 * (i - start) / (end - start)))
    return np.array(out)


@pytest.mark.slow
def test_the_rollouts_stance_knee_impulses_are_its_traces():
    """The default job's walker over the report's traced rollout (the cost's 10 cycles and 3 more,
    sampled every step): the rollout's accumulated stance knee impulses are the trace's knee moment
    split (`knee_moments`: the units' part and the stop's, the rest) summed over the stance
    samples of both legs, up to float32 rounding (1e-4 found); their stop share is the report's
    (`knee_mechanics`: leg 0 over the steady cycles 2-12) within 0.04. What the report leaves out
    is the start: the first stance from the human posture rests more on the stop (the whole
    rollout's share is within 0.04 of the steady cycles'). The rollout's cycle peaks (the stance
    knee's timing, the swing hip's flexion: means of each cycle's peak) are the report's (the peak
    of the steady cycles' mean curve, right leg) within 2 % of the cycle and 1.5 deg."""
    from walkopt.analysis import gait
    from walkopt.model import cost
    from walkopt.walking import objective

    run = EXAMPLES / "default_run"
    cfg = settings.sim_config(config.load_config(run / "config.yaml"))
    long = objective.trace_simulator(sim.build(cfg))
    p = params.Params.from_vector(jnp.asarray(params.load_json(run / "best_params.json")))
    st, out = jax.jit(lambda p: sim.record(long, p, every=1))(p)
    tr = objective.trace_arrays(long, st, out, 1)
    assert bool(st.metrics.done) and int(st.metrics.cycles) == 13
    parts = gait.knee_moments(tr)
    stance = tr["grf"][:, :, 1] > 0.0
    weight = float(tr["mass"]) * float(tr["dt_sample"])  # N·m/kg per sample -> N·m·s
    stop = weight * np.abs(parts["stop"][stance]).sum()
    units = weight * sum(np.abs(parts[u][stance]).sum() for u in gait.KNEE_UNITS)
    np.testing.assert_allclose(st.metrics.knee_stop_impulse, stop, rtol=1e-3)
    np.testing.assert_allclose(st.metrics.knee_units_impulse, units, rtol=1e-3)
    share = float(cost.knee_stop_share(st.metrics))
    mechanics = gait.knee_mechanics(tr)
    report = mechanics["stop_share_stance"]
    assert 0.2 < report < 0.4 and abs(share - report) < 0.04, (share, report)
    knee, flexion = mechanics["stance_flexion_peak_pct"], mechanics["stance_flexion_peak_deg"]
    hip = gait.hip_mechanics(gait.joint_curves(tr)["angle_deg"][0][:, 0])["swing_flexion_peak_deg"]
    assert abs(float(cost.knee_peak_pct(st.metrics)) - knee) < 2.0, knee
    assert abs(float(cost.knee_peak_deg(st.metrics)) - flexion) < 1.0, flexion
    assert abs(float(cost.hip_swing_peak_deg(st.metrics)) - hip) < 1.5, hip
    thigh = gait.summarize(tr)["hip"]["thigh"]["model"]["swing_flexion_peak_deg"]
    assert abs(float(cost.thigh_swing_peak_deg(st.metrics)) - thigh) < 1.5, thigh
