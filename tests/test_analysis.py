"""Gait-cycle analysis on synthetic traces whose cycles, curves and signs are known by construction."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from walkopt.analysis import gait as analysis
from walkopt.model import reference, vocab
from walkopt.model import trace as trace_format
from walkopt.model.reference import PCT
from walkopt.model.trace import TRACE_KEYS, TraceError
from walkopt.model.vocab import EVENTS

DT = 0.01
HS = EVENTS.index("HS")


def make_trace(
    right_hs: np.ndarray, left_hs: np.ndarray, t_end: float, speed: float = 1.2, mass: float = 70.0
) -> dict[str, np.ndarray]:
    """A trace with all keys, heel strikes at the given times (s) and COM moving at `speed`."""
    t = np.arange(0.0, t_end + DT / 2, DT)
    n = t.size
    events = np.zeros((n, 2, 6), dtype=bool)
    for leg, times in enumerate((right_hs, left_hs)):
        events[np.round(np.asarray(times) / DT).astype(int), leg, HS] = True
    return {
        "t": t,
        "dt_sample": np.array(DT),
        "qpos": np.zeros((n, 9)),
        "qvel": np.zeros((n, 9)),
        "joint_angle": np.zeros((n, 2, 3)),
        "joint_torque": np.zeros((n, 2, 3)),
        "unit_force": np.zeros((n, 2, 9)),
        "unit_engaged": np.zeros((n, 2, 9), dtype=bool),
        "activation": np.zeros((n, 2, 3)),
        "fsm": np.ones((n, 2, 3), dtype=np.int8),
        "events": events,
        "grf": np.zeros((n, 2, 2)),
        "com_x": speed * t,
        "hat_pitch": np.zeros(n),
        "mass": np.array(mass),
        "height": np.array(1.8),
    }


def regular_trace(n_cycles: int = 6, stride: float = 1.0, left_offset: float = 0.5, **kw):
    """Right heel strikes every `stride` s from t = 0, left ones `left_offset` s later."""
    right = stride * np.arange(n_cycles + 1)
    left = right[:-1] + left_offset
    return make_trace(right, left, right[-1], **kw)


def phase_of(trace: dict[str, np.ndarray], leg: int) -> np.ndarray:
    """Piecewise-linear gait phase (0..1 within each cycle) from that leg's heel strikes."""
    hs_t = trace["t"][analysis.heel_strikes(trace, leg)]
    return np.mod(np.interp(trace["t"], hs_t, np.arange(hs_t.size)), 1.0)


def test_heel_strikes_and_cycles_segment_the_trace():
    tr = regular_trace(n_cycles=6)  # right HS at samples 0, 100, ..., 600
    np.testing.assert_array_equal(analysis.heel_strikes(tr, 0), np.arange(0, 601, 100))
    np.testing.assert_array_equal(analysis.heel_strikes(tr, 1), np.arange(50, 551, 100))
    assert analysis.cycles(tr, 0, skip=2, n=3) == [
        slice(200, 301),
        slice(300, 401),
        slice(400, 501),
    ]
    assert analysis.cycles(tr, 0, skip=2, n=10) == [slice(s, s + 101) for s in (200, 300, 400, 500)]
    assert analysis.cycles(tr, 1, skip=0, n=10)[0] == slice(50, 151)
    # a stumble: the right foot lands again at 320 before the left one does; no new cycle
    tr["events"][320, 0, analysis.HS] = True
    np.testing.assert_array_equal(analysis.heel_strikes(tr, 0), np.arange(0, 601, 100))
    assert analysis.cycles(tr, 0, skip=6) == []


def test_normalize_cycle_maps_time_onto_percent():
    t = np.linspace(2.0, 3.0, 37)
    y = np.stack([t, 2.0 * t], axis=-1)[:, None, :]  # (37, 1, 2)
    out = analysis.normalize_cycle(t, y)
    assert out.shape == (101, 1, 2)
    np.testing.assert_allclose(out[:, 0, 0], 2.0 + PCT / 100.0, atol=1e-12)
    np.testing.assert_allclose(out[:, 0, 1], 4.0 + 2.0 * PCT / 100.0, atol=1e-12)


def test_cycle_average_of_a_sine_with_uneven_cycles():
    # cycles of different durations; amplitude 1 + 0.1 k in cycle k
    durations = [0.9, 1.1, 1.0, 1.2, 0.8, 1.0, 1.1]
    right = np.concatenate([[0.0], np.cumsum(durations)])
    tr = make_trace(right, right[:-1] + 0.4, right[-1])
    k = np.floor(np.interp(tr["t"], right, np.arange(right.size))).clip(0, len(durations) - 1)
    amp = 1.0 + 0.1 * k
    sig = amp * np.sin(2 * np.pi * phase_of(tr, 0))
    tr["activation"][:, 0, 0] = sig
    mean, sd = analysis.cycle_average(tr, lambda trace, leg: trace["activation"][:, leg, 0], 0)
    used = 1.0 + 0.1 * np.arange(2, 7)  # skip 2 start-up cycles, keep the 5 left
    sine = np.sin(2 * np.pi * PCT / 100.0)
    np.testing.assert_allclose(mean, used.mean() * sine, atol=2e-3)
    np.testing.assert_allclose(sd, used.std() * np.abs(sine), atol=2e-3)


def test_agreement_identical_and_quarter_shifted_sines():
    x = 2 * np.pi * PCT / 100.0
    a = 3.0
    same = analysis.agreement(a * np.sin(x), a * np.sin(x))
    assert same["r"] == pytest.approx(1.0) and same["rmse"] == pytest.approx(0.0, abs=1e-12)
    shifted = analysis.agreement(a * np.sin(x), a * np.sin(x + np.pi / 2))  # 25 % of the cycle
    assert shifted["r"] == pytest.approx(0.0, abs=1e-12)  # cos 90 deg
    assert shifted["rmse"] == pytest.approx(a)  # rms of A (sin - cos) = A
    assert math.isnan(analysis.agreement(np.ones(101), np.sin(x))["r"])


def test_overlap_of_active_20_40_and_emg_30_50_is_one_third():
    force = np.where((PCT >= 20) & (PCT < 40), 5.0, 0.0)
    active = analysis.active_periods(force)
    assert active.sum() == 20
    emg = analysis.emg_mask([(30.0, 50.0)])
    o = analysis.overlap(active, emg)
    assert o["jaccard"] == pytest.approx(1.0 / 3.0)
    assert o["inside_emg"] == pytest.approx(0.5)
    assert not analysis.active_periods(np.zeros(101)).any()


def test_active_periods_threshold_is_relative_to_peak():
    force = 100.0 * np.sin(np.pi * PCT / 100.0)  # > 10 N where sin > 0.1: 3.2 .. 96.8 %
    active = analysis.active_periods(force, threshold_frac=0.1)
    assert not active[3] and active[4] and active[96] and not active[97]


def test_emg_mask_wraps_around_100_percent():
    wrapped = analysis.emg_mask([(94.0, 24.0)])
    split = analysis.emg_mask([(0.0, 24.0), (94.0, 100.0)])
    np.testing.assert_array_equal(wrapped, split)
    assert wrapped[0] and wrapped[23] and not wrapped[24] and wrapped[94] and wrapped[100]
    assert wrapped.sum() == 24 + 6 + 1


def test_reference_loaders():
    winter = reference.winter_angles()
    assert all(m.shape == (101,) and s.shape == (101,) for m, s in winter.values())
    assert winter["hip"][0][0] == pytest.approx(19.33)  # 0 % row
    assert winter["hip"][0][1] == pytest.approx((19.33 + 18.92) / 2)  # between the 0 and 2 % rows
    assert winter["knee"][0].max() == pytest.approx(64.86)  # swing peak at 72 %
    cgm = reference.cgm_moments()
    assert cgm["hip"][0][0] == pytest.approx(0.2291) and cgm["ankle"][0][50] == pytest.approx(
        1.2521
    )
    emg = reference.perry_emg()
    assert emg["GMAX_upper"] == [(0.0, 24.0), (94.0, 100.0)]
    assert emg["IL"] == [(60.0, 72.0)]
    assert all(m in emg for muscles in analysis.UNIT_EMG.values() for m in muscles)
    assert tuple(analysis.UNIT_EMG) == vocab.UNITS


def test_model_to_cgm_sign_conversion():
    tr = regular_trace(mass=50.0)
    tr["joint_angle"][:] = 0.5  # rad: flexion / dorsiflexion
    tr["joint_torque"][:] = 10.0  # N*m flexing every joint
    conv = analysis.angles_and_torques(tr)
    np.testing.assert_allclose(conv["angle_deg"], np.degrees(0.5))
    np.testing.assert_allclose(conv["moment_nm_per_kg"], -0.2)  # extensor/plantarflexor-negative


def test_gait_metrics_from_heel_strikes_and_com():
    # right HS every 1.0 s, left 0.4 s after: steps alternate 0.4 / 0.6 s
    tr = regular_trace(n_cycles=8, stride=1.0, left_offset=0.4, speed=1.2)
    m = analysis.gait_metrics(tr, {"mechanical_cost_of_transport": 0.05})
    assert m["speed"] == pytest.approx(1.2)
    assert m["stride_time"] == pytest.approx(1.0)
    assert m["step_time"] == pytest.approx(0.5)
    assert m["step_length"] == pytest.approx(0.6)
    assert m["cadence"] == pytest.approx(120.0)
    assert m["n_cycles"] == 6
    assert m["mechanical_cost_of_transport"] == 0.05
    assert analysis.gait_metrics(tr)["mechanical_cost_of_transport"] is None


def test_table1_lists_ours_next_to_the_paper():
    md = analysis.table1({"speed": 1.234, "stride_time": 1.1, "step_length": 0.7})
    assert "| walking speed (m/s) | 1.234 | 1.200 | 1.270 |" in md
    assert "| mechanical cost of transport (-) | — | 0.044 | 0.055 |" in md


def test_summarize_human_curves_agree_with_themselves():
    tr = regular_trace(n_cycles=6, mass=60.0)
    phase = np.stack([phase_of(tr, 0), phase_of(tr, 1)], axis=1)
    winter, cgm = reference.winter_angles(), reference.cgm_moments()
    for j, joint in enumerate(vocab.JOINTS):
        tr["joint_angle"][..., j] = np.radians(np.interp(100 * phase, PCT, winter[joint][0]))
        tr["joint_torque"][..., j] = -60.0 * np.interp(100 * phase, PCT, cgm[joint][0])
    sol = vocab.UNITS.index("SOL")
    tr["unit_force"][..., sol] = np.where((phase > 0.025) & (phase < 0.515), 1e3, 0.0)
    out = analysis.summarize(tr, {"mechanical_cost_of_transport": 0.05})
    json.dumps(out, allow_nan=False)
    for kind in ("angle_deg", "moment_nm_per_kg"):
        for joint in vocab.JOINTS:
            assert out[kind][joint]["r"] > 0.995
    assert out["angle_deg"]["knee"]["rmse"] < 1.0
    assert out["units"]["SOL"]["jaccard"] == pytest.approx(1.0)
    assert out["units"]["HFL"]["jaccard"] == 0.0  # never loaded, EMG on 60-72 %
    assert out["units"]["HFL"]["inside_emg"] is None  # no active period: null in JSON
    assert out["gait"]["stride_time"] == pytest.approx(1.0)


def test_load_trace_errors_name_the_problem(tmp_path):
    with pytest.raises(TraceError, match="not found"):
        trace_format.load(tmp_path / "trace.npz")
    tr = regular_trace()
    del tr["grf"]
    np.savez(tmp_path / "partial.npz", **tr)
    with pytest.raises(TraceError, match="grf"):
        trace_format.load(tmp_path / "partial.npz")
    (tmp_path / "bad.npz").write_bytes(b"not a zip archive")
    with pytest.raises(TraceError, match="bad.npz is not a walkopt trace file"):
        trace_format.load(tmp_path / "bad.npz")
    np.savez(tmp_path / "ok.npz", **regular_trace())
    assert set(trace_format.load(tmp_path / "ok.npz")) == set(TRACE_KEYS)


def test_too_few_cycles_is_a_trace_error():
    tr = regular_trace(n_cycles=2)
    with pytest.raises(TraceError, match="3 heel strike"):
        analysis.gait_metrics(tr)


def test_muscle_cost_of_transport_by_hand():
    # 6 cycles of 1 s at 1.2 m/s; the steady cycles 2..5 span 4 s and 4.8 m. Each soleus does 70 W
    # of positive CE work, each hip flexor 35 W, the extensors none:
    # SOL: 2 * 70 W * 4 s / (70 kg * g * 4.8 m) = 560 / (70 * 9.81 * 4.8) = 0.16989...
    trace = regular_trace(6, mass=70.0)
    power = np.zeros((trace["t"].size, 2, 3))
    power[..., vocab.MUSCLES.index("SOL")] = 70.0
    power[..., vocab.MUSCLES.index("HFL")] = 35.0
    trace["ce_power"] = power
    shares = analysis.muscle_cost_of_transport(trace, skip=2, n=10)
    assert shares["SOL"] == pytest.approx(560.0 / (70.0 * vocab.GRAVITY * 4.8), rel=1e-9)
    assert shares["HFL"] == pytest.approx(shares["SOL"] / 2, rel=1e-9)
    assert shares["HEX"] == 0.0
