"""Series-elastic clutch units: anatomical torque signs, latching, release and zero net work."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from walkopt.model import clutch as cl

HIP, KNEE, ANKLE = 0, 1, 2
# Expected sign of the joint torque of a unit in tension, [hip, knee, ankle]:
# + = flexion / dorsiflexion, - = extension / plantarflexion, 0 = not spanned.
ACTIONS = {
    "KHA": (+1, -1, 0),  # hip flexor, knee extensor (rectus femoris)
    "KHP": (-1, +1, 0),  # hip extensor, knee flexor (hamstrings)
    "KEX": (0, -1, 0),  # knee extensor
    "KFL": (0, +1, 0),  # knee flexor
    "AKP": (0, +1, 0),  # knee part of the gastrocnemius: knee flexor
    "ADF": (0, 0, +1),  # ankle dorsiflexor
}


def _drive(q_path, engage_at, unit, k):
    """Engage one unit at sample ``engage_at`` and follow the joint path (T, 3)."""
    lengths = cl.clutch_lengths(q_path)
    engage = jnp.zeros(lengths.shape, bool).at[engage_at, cl.CLUTCHES.index(unit)].set(True)
    k = jnp.full(6, k)

    def step(state, xs):
        length, eng = xs
        state = cl.clutch_update(state, length, eng)
        force = cl.clutch_force(state, length, k)
        return state, (
            cl.clutch_torques(force),
            cl.spring_energy(state, length, k).sum(),
            state.engaged,
            state.rest,
        )

    state0 = cl.init_state(lengths[0], jnp.zeros(6, bool))
    _, out = jax.lax.scan(step, state0, (lengths, engage))
    return lengths, out


@pytest.mark.parametrize("unit", cl.CLUTCHES)
def test_torque_signs_match_anatomy(unit):
    force = jnp.zeros(6).at[cl.CLUTCHES.index(unit)].set(100.0)
    torque = np.asarray(cl.clutch_torques(force))
    np.testing.assert_array_equal(np.sign(torque), ACTIONS[unit])


def test_torques_are_virtual_work_of_lengths():
    rng = np.random.default_rng(0)
    force = rng.uniform(0.0, 500.0, size=(8, 6))
    dq = rng.normal(size=(8, 3))
    dl = np.asarray(cl.clutch_lengths(dq))
    power_joint = np.sum(np.asarray(cl.clutch_torques(force)) * dq, axis=-1)
    np.testing.assert_allclose(power_joint, -np.sum(force * dl, axis=-1), rtol=1e-5, atol=1e-3)


def test_engage_latches_current_length():
    state = cl.init_state(jnp.zeros(6), jnp.zeros(6, bool))
    length = jnp.array([0.01, -0.02, 0.3, -0.3, 0.04, 0.2])
    engage = jnp.array([True, False, True, False, True, False])
    state = cl.clutch_update(state, length, engage)
    np.testing.assert_array_equal(state.engaged, engage)
    np.testing.assert_allclose(state.rest, jnp.where(engage, length, 0.0))
    np.testing.assert_array_equal(cl.clutch_force(state, length, 1e3), 0.0)
    # re-engaging an engaged clutch re-latches it at the new length
    state = cl.clutch_update(state, length + 0.1, jnp.ones(6, bool))
    np.testing.assert_allclose(state.rest, length + 0.1, rtol=1e-6)
    assert bool(state.engaged.all()) and not bool(state.loaded.any())


def test_clutch_never_pushes():
    rng = np.random.default_rng(1)
    shape = (4096, 6)
    state = cl.ClutchState(
        engaged=jnp.asarray(rng.random(shape) < 0.7),
        rest=jnp.asarray(rng.uniform(-2, 2, shape)),
        loaded=jnp.asarray(rng.random(shape) < 0.5),
    )
    length = jnp.asarray(rng.uniform(-2, 2, shape) * 10.0 ** rng.uniform(-6, 2, shape))
    k = jnp.asarray(10.0 ** rng.uniform(0, 6, shape))
    force = np.asarray(cl.clutch_force(state, length, k))
    assert np.all(force >= 0.0)
    slack_or_free = (np.asarray(length) < np.asarray(state.rest)) | ~np.asarray(state.engaged)
    assert np.all(force[slack_or_free] == 0.0)
    stretch = np.asarray(length) - np.asarray(state.rest)
    taut = np.asarray(state.engaged) & (stretch > 0)
    np.testing.assert_allclose(force[taut], (np.asarray(k) * stretch)[taut], rtol=1e-5)


@pytest.mark.parametrize(
    ("unit", "joint", "amplitude"),
    [
        ("KEX", KNEE, 0.5),
        ("ADF", ANKLE, -0.3),
        ("KHA", KNEE, 0.6),
        ("KHP", HIP, 0.4),
        ("KHP", KNEE, -0.5),
    ],
)
def test_closed_path_zero_work_and_release(unit, joint, amplitude):
    """A unit engaged at q0 while the joint follows q0 + A sin(2 pi t) over one period.

    The sign of A makes the first half-period stretch the unit; it must release at the first
    sample at/after the return to q0 (t = 0.5) and stay released while the joint overshoots and
    comes back. Work done on the joint is minus the spring-energy change at every sample.
    """
    n = 4001
    t = jnp.linspace(0.0, 1.0, n)
    q0 = jnp.array([0.3, 0.4, 0.05])
    q_path = jnp.tile(q0, (n, 1)).at[:, joint].add(amplitude * jnp.sin(2 * jnp.pi * t))
    k = 200.0
    lengths, (torque, energy, engaged, rest) = _drive(q_path, 0, unit, k)
    u = cl.CLUTCHES.index(unit)
    torque, energy = np.asarray(torque, np.float64), np.asarray(energy, np.float64)
    q = np.asarray(q_path, np.float64)
    work = np.concatenate(
        [[0.0], np.cumsum(np.sum(0.5 * (torque[1:] + torque[:-1]) * np.diff(q, axis=0), axis=1))]
    )
    e_peak = energy.max()
    assert e_peak == pytest.approx(
        0.5 * k * (abs(amplitude) * abs(cl.ARMS[u, joint])) ** 2, rel=1e-3
    )
    np.testing.assert_allclose(work, -(energy - energy[0]), atol=1e-3 * e_peak)
    assert abs(work[-1]) < 1e-3 * e_peak

    stretch = np.asarray(lengths[:, u] - rest[:, u])
    crossing = 1 + np.argmax(stretch[1:] <= 0.0)  # first sample back at/below the rest point
    assert float(t[crossing]) == pytest.approx(0.5, abs=2.0 / n)
    eng = np.asarray(engaged[:, u])
    assert eng[:crossing].all()
    assert not eng[crossing:].any()
    assert np.all(energy[crossing:] == 0.0)
    assert not np.asarray(engaged)[:, np.arange(6) != u].any()


def test_engaged_clutch_stays_engaged_while_slack():
    """Moving first into slack (never loaded) does not release the clutch."""
    state = cl.init_state(jnp.zeros(6), jnp.ones(6, bool))
    state = cl.clutch_update(state, jnp.full(6, -0.1), jnp.zeros(6, bool))
    assert bool(state.engaged.all()) and not bool(state.loaded.any())
    state = cl.clutch_update(state, jnp.full(6, 0.1), jnp.zeros(6, bool))
    assert bool(state.engaged.all()) and bool(state.loaded.all())
    np.testing.assert_allclose(cl.clutch_force(state, jnp.full(6, 0.1), 50.0), 5.0, rtol=1e-5)
    state = cl.clutch_update(state, jnp.zeros(6), jnp.zeros(6, bool))
    assert not bool(state.engaged.any())
