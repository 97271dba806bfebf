"""Event timing for the gradient: the carriers' values and derivatives by hand, the state machines'
carriers against a time shift of synthetic gait signals, and a rollout left bit for bit unchanged."""

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from test_control import BW, CFG, DT, _late_swing, _synthetic_cycles

from walkopt import config
from walkopt.model import control, params, sim, tangent, timing
from walkopt.model.params import Params
from walkopt.walking import objective as walking

WALKER = Path(__file__).parents[1] / "examples" / "example_run" / "best_params.json"


def test_crossing_is_zero_with_the_interpolated_crossing_times_derivative():
    s_prev, s = jnp.array([-0.3, 0.2]), jnp.array([0.1, -0.1])
    value, d = jax.jvp(lambda v: tangent.crossing(v, s_prev), (s,), (jnp.ones(2),))
    np.testing.assert_array_equal(value, [0.0, 0.0])
    # a rise of 0.4 over the step: ds = 1 moves the crossing 1 / 0.4 of a step; a fall: nothing
    np.testing.assert_allclose(d, [2.5, 0.0], rtol=1e-6)


def test_with_tangent_keeps_the_value_and_adds_the_derivative():
    def f(a):
        return tangent.with_tangent(a**2, 3.0 * a)

    assert float(f(2.0)) == 4.0
    assert float(jax.grad(f)(2.0)) == pytest.approx(4.0 + 3.0)  # d(a^2) + d(3a)


def _carriers(theta: jax.Array, n_cycles: int = 2) -> tuple[jax.Array, jax.Array, jax.Array]:
    """FSM states, events and the transitions' `entered` carriers [T, ...] of one leg fed the
    synthetic cycles delayed by theta seconds (linear interpolation between the samples)."""
    load, knee, knee_vel = _synthetic_cycles(n_cycles)
    # loads ramp linearly over 10 ms between -0.2 BW (a signal, not a force) and their stance
    # value, so that each threshold is crossed between two samples on the same straight line
    ramp = np.ones(10) / 10
    lifted = np.where(load > 0.0, load, -0.2 * BW)
    load = np.stack([np.convolve(x, ramp, mode="same") for x in lifted.T], -1)
    # and the knee angle is smoothed (Gaussian, 10 ms), so its velocity has no steps
    kernel = np.exp(-0.5 * (np.arange(-40, 41) / 10.0) ** 2)
    knee = np.convolve(np.pad(knee, 40, mode="edge"), kernel / kernel.sum(), mode="valid")
    knee_vel = np.gradient(knee, DT)
    t = np.arange(load.shape[0]) * DT

    def shifted(x):
        return jnp.interp(t - theta, t, jnp.asarray(x))

    signals = (
        jnp.stack([shifted(load[:, 0]), shifted(load[:, 1])], -1),
        shifted(knee),
        shifted(knee_vel),
    )
    g0 = _late_swing(knee_vel[0])
    ts0 = timing.init(jnp.full((1, 2), 0.0), jnp.asarray(knee[:1]))

    def step(carry, sig):
        g, ts = carry
        ld, kn, kv = (x[None] for x in sig)
        sig = control.LegSignals(ld, kn, kv)
        ev = control.detect_events(CFG, g, sig)
        ts, ph = timing.event_phases(CFG, ts, g, sig)
        g, _, sw = control.update_fsm(CFG, g, ev, sig, ph)
        return (g, ts), (g.fsm[0], ev[0], sw.entered[0])

    _, out = jax.lax.scan(step, (g0, ts0), signals)
    return out


def test_every_transition_carries_its_events_time_shift():
    """Delaying the signals by theta delays every event by theta: each FSM entry's carrier has
    derivative -1 / dt (a step's fraction, by which the event precedes its sample, per second of
    delay), every other entry none."""
    theta = 0.37 * DT  # inside a sampling interval, where the interpolation is differentiable
    states, events, _ = (np.asarray(x) for x in _carriers(theta))
    d_entered = np.asarray(jax.jacfwd(lambda th: _carriers(th)[2])(jnp.asarray(theta)))
    entries = 0
    for fsm, n_states in enumerate((3, 4, 2)):
        changed = np.flatnonzero(np.diff(states[:, fsm]) != 0) + 1
        for i in changed:
            new = states[i, fsm]
            assert d_entered[i, fsm, new] == pytest.approx(-1.0 / DT, rel=0.05), (fsm, new, i)
            entries += 1
        others = np.ones(d_entered.shape[0], bool)
        others[changed] = False
        np.testing.assert_array_equal(d_entered[others, fsm], 0.0)
    assert entries >= 2 * (3 + 4 + 2) - 2  # two cycles of every transition (one may be cut off)
    assert events.any(0).all()  # all six events fired


@pytest.fixture(scope="module")
def two_sims() -> tuple[sim.Simulator, sim.Simulator]:
    cfg = sim.SimConfig(dt=0.0005, time_limit=1.0)
    return sim.build(cfg), sim.build(sim.SimConfig(dt=0.0005, time_limit=1.0, event_timing=True))


@pytest.mark.slow  # 2000 steps twice, with and without the timing carriers
def test_event_timing_leaves_the_rollout_unchanged(two_sims):
    """2000 steps (heel strike, foot flat, toe off and the swing events of both legs): every
    state leaf but the timing memory is bit-identical with and without the carriers."""
    p = Params.from_vector(jnp.asarray(params.defaults(), jnp.float32))
    a, b = (jax.jit(lambda q, s=s: sim.rollout(s, q, 2000))(p) for s in two_sims)
    assert int(a.metrics.steps) >= 1
    for u, v in zip(
        jax.tree.leaves(a.replace(timing=None)),
        jax.tree.leaves(b.replace(timing=None)),
        strict=True,
    ):
        np.testing.assert_array_equal(np.asarray(u), np.asarray(v))


@pytest.mark.slow
def test_with_event_timing_the_gradient_follows_the_cost_across_event_moves():
    """The walking objective at the shipped walker over one gait cycle: the central difference of
    its cost with h = 0.01 of the normalized box moves the gait events by several time steps. The
    differentiable cost's gradient with `refine.event_timing` points where that difference points
    (cosine > 0.9) and has the same value; without, it sees none of the event moves (< 0.8)."""
    x0 = np.asarray(params.to_normalized(params.load_json(WALKER)), np.float32)
    doc = {"problem": "walking", "simulation": {"gait_cycles": 1, "time_limit_s": 2.6}}
    plain = walking.walking_objective(config.parse_config(doc))
    timed = walking.walking_objective(
        config.parse_config({**doc, "refine": {"method": "adam", "event_timing": True}})
    )
    h = 0.01
    eye = h * np.eye(19, dtype=np.float32)
    fd = np.asarray(plain.evaluate(np.concatenate([x0 + eye, x0 - eye]))["cost"])
    fd = (fd[:19] - fd[19:]) / (2 * h)
    assert np.isfinite(fd).all()

    def cosine(objective):
        value, g = jax.value_and_grad(objective.smooth_cost)(jnp.asarray(x0))
        g = np.asarray(g)
        return float(value), float(g @ fd / (np.linalg.norm(g) * np.linalg.norm(fd)))

    (v_timed, c_timed), (v_plain, c_plain) = cosine(timed), cosine(plain)
    assert v_timed == v_plain
    assert c_timed > 0.9
    assert c_plain < 0.8
