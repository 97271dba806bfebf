"""State machines fed synthetic gait signals; reflex and PD laws at hand-computed points."""

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from sequences import visits

from walkopt.model import control, muscle, params, reference
from walkopt.model.simconfig import SimConfig
from walkopt.model.vocab import GRAVITY

BW = 800.0
DT = 0.001
CFG = SimConfig(mass=BW / GRAVITY, dt=DT)  # its bw is BW


def _percent(n_cycles: int = 2, period: float = 1.1) -> np.ndarray:
    """% of the gait cycle at each sample of n cycles, from 99 % (in swing, just before HS)."""
    t = np.arange(0.0, n_cycles * period, DT)
    return (100.0 * t / period + 99.0) % 100.0


def _synthetic_cycles(n_cycles: int = 2, period: float = 1.1):
    """Heel/ball loads and Winter's knee angle over n cycles starting just before heel strike."""
    pct = _percent(n_cycles, period)
    heel = np.where(pct < 45.0, 0.6 * BW, 0.0)
    ball = np.where((pct > 8.0) & (pct < 60.0), 0.7 * BW, 0.0)
    knee_deg = np.interp(pct, reference.PCT, reference.winter_angles()["knee"][0])
    knee = np.radians(knee_deg)
    knee_vel = np.gradient(knee, DT)
    return np.stack([heel, ball], -1), knee, knee_vel


def _late_swing(knee_vel: float) -> control.GaitState:
    """One leg in late swing (ankle 3, knee 4, hip 2), its knee moving at knee_vel."""
    return control.GaitState(
        fsm=jnp.array([[3, 4, 2]]),
        stance=jnp.array([False]),
        flat=jnp.array([False]),
        stance_time=jnp.zeros(1),
        unloaded_time=jnp.zeros(1),
        knee_vel=jnp.array([knee_vel]),
        flexed=jnp.array([False]),
    )


def _run(hip_switch_on_hs: bool = False, cycles: tuple | None = None):
    """FSM states, events and clutch engagements [T, ...] fed `cycles` (default synthetic)."""
    load, knee, knee_vel = _synthetic_cycles() if cycles is None else cycles
    cfg = dataclasses.replace(CFG, hip_switch_on_hs=hip_switch_on_hs)
    g = _late_swing(knee_vel[0])

    def step(g, signals):
        ld, kn, kv = signals
        sig = control.LegSignals(ld[None], kn[None], kv[None])
        ev = control.detect_events(cfg, g, sig)
        g, before, _ = control.update_fsm(cfg, g, ev, sig)
        return g, (g.fsm[0], ev[0], control.clutch_engage(before, g.fsm)[0])

    signals = (jnp.asarray(load), jnp.asarray(knee), jnp.asarray(knee_vel))
    _, (states, events, engages) = jax.lax.scan(step, g, signals)
    return np.asarray(states), np.asarray(events), np.asarray(engages)


def test_fsms_visit_states_in_the_papers_order():
    states, events, _ = _run()
    assert visits(states[:, 0]) == [3, 1, 2, 3, 1, 2, 3]  # ankle: HS -> 1, FF -> 2, TO -> 3
    assert visits(states[:, 1]) == [4, 1, 2, 3, 4, 1, 2, 3, 4]  # knee: MAXFLEX, TO, K48, MAXEXT
    assert visits(states[:, 2]) == [2, 1, 2, 1, 2]  # hip: TO -> thigh PD, MAXEXT -> HAT PD
    # per cycle the events come in the order of Fig. 3: HS, FF, MAXFLEX, TO, K48, MAXEXT
    order = [control.EVENTS[j] for i, j in zip(*np.nonzero(events), strict=True)]
    assert order[:12] == ["HS", "FF", "MAXFLEX", "TO", "K48", "MAXEXT"] * 2


def test_max_stance_flexion_waits_for_foot_flat():
    """A knee velocity reversal between heel strike and foot flat (the impact transient) is not the
    stance maximum; the first one after foot flat is, and a knee with none hands over at toe off."""
    load, knee, knee_vel = _synthetic_cycles(n_cycles=1)
    pct = _percent(n_cycles=1)
    wiggle = (pct > 1.5) & (pct < 3.0)  # 15 ms of extension before foot flat (8 %)
    _, events, _ = _run(cycles=(load, knee, np.where(wiggle, -0.5, knee_vel)))
    fired = pct[events[:, control.EVENTS.index("MAXFLEX")]]
    # once, where Winter's stance knee peaks (13-16 % of the cycle)
    assert fired.shape == (1,) and 12.0 < fired[0] < 17.0
    # a stance knee that only extends: no MAXFLEX, and toe off takes the knee FSM 4 -> 1 -> 2
    g = _late_swing(-1.0).replace(
        fsm=jnp.array([[2, 4, 2]]), stance=jnp.array([True]), flat=jnp.array([True]),
        stance_time=jnp.array([0.5]), unloaded_time=jnp.array([0.02]),
    )  # fmt: skip
    sig = control.LegSignals(jnp.zeros((1, 2)), jnp.array([0.2]), jnp.array([-1.0]))
    ev = control.detect_events(CFG, g, sig)
    new, before, _ = control.update_fsm(CFG, g, ev, sig)
    assert bool(ev[0, 0]) and int(new.fsm[0, 1]) == 2
    engage = np.asarray(control.clutch_engage(before, new.fsm))[0]
    assert engage[0] and not engage[4]  # KHA engages at toe off, AKP does not


def test_k48_fires_when_the_swing_knee_extends_through_48_deg():
    _, knee, _ = _synthetic_cycles()
    _, events, _ = _run()
    i = np.flatnonzero(events[:, control.EVENTS.index("K48")])[0]
    assert math.degrees(knee[i]) < 48.0 <= math.degrees(knee[i - 1])


def test_hip_switch_variant_uses_heel_strike():
    states, events, _ = _run(hip_switch_on_hs=True)
    hs = np.flatnonzero(events[:, control.EVENTS.index("HS")])
    to = np.flatnonzero(events[:, control.EVENTS.index("TO")])
    # thigh control from TO up to the next HS, HAT control from HS to TO
    assert (states[to[0] : hs[1], 2] == 1).all()
    assert states[hs[1], 2] == 2


def test_clutches_engage_on_state_entry_only():
    states, _, engages = _run()
    # ADF (index 5) engages once per heel strike, AKP (4) once per max stance flexion
    assert engages[:, 5].sum() == 2 and engages[:, 4].sum() == 2
    # KHP and KFL engage together on knee state 3
    np.testing.assert_array_equal(engages[:, 1], engages[:, 3])
    entry3 = np.flatnonzero(np.diff(states[:, 1]) != 0) + 1
    entry3 = entry3[states[entry3, 1] == 3]
    np.testing.assert_array_equal(np.flatnonzero(engages[:, 1]), entry3)


def test_soleus_feedback_only_between_foot_flat_and_toe_off():
    cc = control.ControlConstants()
    f = jnp.array([1000.0, 1000.0, 1000.0])
    s = control.soleus_stimulation(jnp.array([1, 2, 3]), f, 3e-4, cc)
    np.testing.assert_allclose(s, [cc.s0, cc.s0 + 0.3, cc.s0], rtol=1e-6)
    assert float(control.soleus_stimulation(jnp.array(2), 1e6, 3e-4, cc)) == 1.0


def test_hip_pd_picks_the_muscle_by_sign():
    cc = control.ControlConstants()
    gains = {"kp_h": 2.0, "kd_h": 0.2, "theta_h_ref": 0.1, "kp_t": 3.0, "kd_t": 0.3}
    vector = np.array([gains.get(n, 0.4 if n == "theta_t_ref" else 1.0) for n in params.NAMES])
    p = params.Params.from_vector(vector)
    hat = jnp.array([0.2, 0.5])  # leaning 0.1 rad beyond the reference, pitching forward
    thigh = jnp.array([[0.0, 0.0], [0.0, 0.0]])
    s_hfl, s_hex = control.hip_stimulation(jnp.array([2, 1]), hat, thigh, p, cc)
    # stance (hip 2): u = 2 * 0.1 + 0.2 * 0.5 = 0.3 -> extensor
    assert float(s_hex[0]) == pytest.approx(cc.s0 + 0.3) and float(s_hfl[0]) == pytest.approx(
        control.S_MIN
    )
    # swing (hip 1): thigh 0.4 rad behind its reference: u = -1.2 -> flexor saturates
    assert float(s_hfl[1]) == 1.0 and float(s_hex[1]) == pytest.approx(control.S_MIN)


def test_ankle_pd_only_in_swing():
    cc = control.ControlConstants()
    tau, damping = control.ankle_pd(
        jnp.array([1, 2, 3]), jnp.zeros(3), jnp.array([0.0, 0.0, 1.0]), 0.1, cc
    )
    np.testing.assert_allclose(tau, [0.0, 0.0, cc.kp_ankle * 0.1 - cc.kd_ankle], rtol=1e-6)
    np.testing.assert_array_equal(damping, [0.0, 0.0, cc.kd_ankle])


def test_delay_returns_the_value_from_n_steps_ago():
    d = control.delay_init(jnp.zeros(2), 0.020, 0.0005)
    assert d.buf.shape == (40, 2)
    out = []
    for i in range(100):
        d, y = control.delay_push(d, jnp.array([i, -i], jnp.float32), jnp.int32(i))
        out.append(np.asarray(y))
    out = np.array(out)
    np.testing.assert_array_equal(out[40:, 0], np.arange(60))
    np.testing.assert_array_equal(out[:40, 0], 0.0)


def _reflex_params(**gains: float) -> params.Params:
    """Reflex-controller params: `gains` by name, 1.0 for every other parameter."""
    sp = params.space("reflex")
    return sp.params(np.array([gains.get(n, 1.0) for n in sp.names]))


def test_reflex_stance_balance_is_the_hat_pd_scaled_by_leg_load():
    cc = control.ControlConstants()
    p = _reflex_params(kp_h=2.0, kd_h=0.2, theta_h_ref=0.1)
    hat = jnp.array([0.2, 0.5])  # u = 2 * 0.1 + 0.2 * 0.5 = 0.3 at full load
    muscles = jnp.zeros((2, 2))
    load = jnp.array([0.5, 2.0])  # half the body weight; twice it (the gate stops at 1)
    s_hfl, s_hex = control.reflex_hip_stimulation(
        jnp.array([2, 2]), hat, load, muscles, jnp.zeros(2), p, cc
    )
    np.testing.assert_allclose(s_hex, [cc.s0 + 0.15, cc.s0 + 0.3], rtol=1e-6)
    np.testing.assert_allclose(s_hfl, control.S_MIN)
    # leaning back: the flexor takes over, in proportion to the load
    s_hfl, s_hex = control.reflex_hip_stimulation(
        jnp.array([2, 2]), jnp.array([-0.1, 0.0]), load, muscles, jnp.zeros(2), p, cc
    )  # u = 2 * (-0.2) = -0.4
    np.testing.assert_allclose(s_hfl, [cc.s0 + 0.2, cc.s0 + 0.4], rtol=1e-6)
    np.testing.assert_allclose(s_hex, control.S_MIN)


def test_reflex_swing_laws_at_hand_computed_points():
    """Swing (hip 1): HFL from its stretch beyond l_off and the lean at toe off, HEX from its own
    force; the stance balance and the leg's load play no part."""
    cc = control.ControlConstants()
    p = _reflex_params(k_lean=0.5, g_hfl=0.4, l_off_hfl=0.6, g_hex=0.3, theta_h_ref=0.1)
    muscles = jnp.array([[0.9, 0.5], [0.5, 0.0]])  # in l_opt and F_max; leg 1 short of l_off
    lean_to = jnp.array([0.3, 0.1])
    s_hfl, s_hex = control.reflex_hip_stimulation(
        jnp.array([1, 1]), jnp.array([0.5, 1.0]), jnp.ones(2), muscles, lean_to, p, cc
    )
    # leg 0: 0.01 + 0.5 * (0.3 - 0.1) + 0.4 * (0.9 - 0.6) = 0.23; leg 1: S0 (no stretch, no lean)
    np.testing.assert_allclose(s_hfl, [cc.s0 + 0.1 + 0.12, cc.s0], rtol=1e-5)
    np.testing.assert_allclose(s_hex, [cc.s0 + 0.15, cc.s0], rtol=1e-5)


def test_reflex_spaces_share_all_but_the_swing_laws():
    paper, reflex = params.space("paper"), params.space("reflex")
    assert (paper.dim, reflex.dim) == (19, 20)
    assert set(paper.names) - set(reflex.names) == {"kp_t", "kd_t", "theta_t_ref"}
    assert set(reflex.names) - set(paper.names) == {"k_lean", "g_hfl", "l_off_hfl", "g_hex"}
    x = np.linspace(0.0, 1.0, reflex.dim)
    np.testing.assert_allclose(reflex.to_normalized(reflex.to_physical(x)), x, atol=1e-6)
    p = reflex.params(reflex.literature())
    assert p.kp_t is None and float(p.g_hfl) == pytest.approx(0.35)
    with pytest.raises(params.ParamsError, match="no default parameter set"):
        reflex.defaults()


def test_reflex_signals_are_the_hip_muscles_in_their_own_units():
    """HFL fibre length over its l_opt (0.11 m), HEX fibre force over its F_max (GH2010's GLU)."""
    c = muscle.mtu_constants(_reflex_params())
    l_ce = jnp.array([[0.04, 0.099, 0.2], [0.04, 0.11, 0.2]])
    f_fibre = jnp.array([[1.0, 2.0, 0.5 * muscle.HEX.f_max], [1.0, 2.0, 0.0]])
    np.testing.assert_allclose(
        control.reflex_signals(c, l_ce, f_fibre), [[0.9, 0.5], [1.0, 0.0]], rtol=1e-6
    )
