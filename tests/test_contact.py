"""Ground contact: hand values of eq. 8-9, a body dropped onto the ground, a block pushed across it."""

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from walkopt import config
from walkopt.model import contact, kinematics, muscle, params, sim, start
from walkopt.walking import settings

GP = contact.ground_params(80.0)
BW = 80.0 * contact.G


def test_vertical_force_hand_values():
    # 5 mm deep, sinking at 0.03 m/s: k * 0.005 * (1 + 1) = BW
    assert float(contact.vertical_force(-0.005, -0.03, GP)) == pytest.approx(BW, rel=1e-6)
    # rising at v_max: relaxed to zero; above ground: zero
    assert float(contact.vertical_force(-0.005, 0.03, GP)) == 0.0
    assert float(contact.vertical_force(0.002, -1.0, GP)) == 0.0
    assert float(contact.vertical_force(-0.01, 0.0, GP)) == pytest.approx(BW, rel=1e-6)


def test_friction_slides_sticks_and_breaks_away():
    pos = jnp.array([[0.3, -0.005]])
    st = contact.init_contact(pos[:, 0])
    # sliding forward fast: kinetic friction opposes with mu_slide F_y
    fx, fy, st1 = contact.ground_forces(st, pos, jnp.array([[0.5, 0.0]]), GP)
    assert float(fx[0]) == pytest.approx(-GP.mu_slide * float(fy[0]), rel=1e-6)
    assert not bool(st1.stick[0])
    # slower than v_lim: sticks, anchored where it is; a small displacement is pulled back
    _, _, st2 = contact.ground_forces(st1, pos, jnp.array([[0.005, 0.0]]), GP)
    assert bool(st2.stick[0]) and float(st2.anchor[0]) == pytest.approx(0.3)
    moved = pos.at[0, 0].add(0.002)
    fx3, _, st3 = contact.ground_forces(st2, moved, jnp.zeros((1, 2)), GP)
    assert float(fx3[0]) == pytest.approx(-GP.k_x * 0.002, rel=1e-5) and bool(st3.stick[0])
    # beyond mu_stick F_y the stiction breaks and the point slides again
    far = pos.at[0, 0].add(0.05)
    _, _, st4 = contact.ground_forces(st3, far, jnp.array([[0.02, 0.0]]), GP)
    assert not bool(st4.stick[0])
    # off the ground: no force, no sticking
    fx5, fy5, st5 = contact.ground_forces(st2, jnp.array([[0.3, 0.01]]), jnp.zeros((1, 2)), GP)
    assert float(fx5[0]) == 0.0 and float(fy5[0]) == 0.0 and not bool(st5.stick[0])


def test_pushed_block_feels_kinetic_friction():
    """A 10 kg block on one contact point, pushed with 1.5 mu_stick m g: friction = mu_slide F_y."""
    m, dt = 10.0, 1e-4
    gp = contact.ground_params(m)
    push = 1.5 * gp.mu_stick * m * contact.G

    def step(c, _):
        x, z, vx, vz, st = c
        fx, fy, st = contact.ground_forces(st, jnp.array([[x, z]]), jnp.array([[vx, vz]]), gp)
        cx, cy = contact.contact_damping(st, jnp.array([[x, z]]), jnp.array([[vx, vz]]), fy, gp)
        vz = vz + dt * (fy[0] - m * contact.G) / (m + dt * cy[0])  # the dampers implicit
        vx = vx + dt * (fx[0] + push) / (m + dt * cx[0])
        return (x + dt * vx, z + dt * vz, vx, vz, st), (fx[0], fy[0], vx, st.stick[0])

    c0 = (0.0, -0.01, 0.0, 0.0, contact.init_contact(jnp.zeros(1)))
    _, (fx, fy, vx, stick) = jax.lax.scan(step, c0, None, length=5000)
    fx, fy, vx, stick = map(np.asarray, (fx, fy, vx, stick))
    assert stick[:50].all()  # at rest it sticks first, then the push breaks it away
    sliding = ~stick
    assert sliding[-3000:].all() and (vx[sliding] > gp.v_lim).all()
    np.testing.assert_allclose(fx[sliding], -gp.mu_slide * fy[sliding], rtol=1e-5)
    # net horizontal acceleration (push - mu m g) / m
    accel = np.diff(vx[-1000:]).mean() / dt
    assert accel == pytest.approx(push / m - gp.mu_slide * contact.G, rel=0.02)


def test_stops_push_back_only_beyond_range_and_damp_only_while_pushing():
    lim = contact.JointLimits()
    tau, damping = contact.limit_torques(jnp.array([0.1, 0.5, 0.0]), jnp.zeros(3), lim)
    assert np.all(np.asarray(tau) == 0.0) and np.all(np.asarray(damping) == 0.0)
    # the knee 2 deg beyond its hyperextension stop (at 5 deg of flexion): 40 N*m/deg * 2 deg
    knee = np.radians(5.0 - 2.0)
    tau, damping = contact.limit_torques(jnp.array([0.0, knee, 0.0]), jnp.zeros(3), lim)
    assert float(tau[1]) == pytest.approx(80.0, rel=1e-3)
    assert float(damping[1]) == pytest.approx(lim.k * np.radians(2.0) / lim.w_max, rel=1e-3)
    # body weight at 10 cm in front of the knee (80 N*m) holds it no more than 2 deg beyond
    assert lim.k * np.radians(2.0) >= 80.0 * (1 - 1e-3)
    # leaving the stop faster than w_max: the stop neither pulls nor brakes
    tau, damping = contact.limit_torques(
        jnp.array([0.0, knee, 0.0]), jnp.array([0.0, 1.5 * lim.w_max, 0.0]), lim
    )
    assert float(tau[1]) == 0.0 and float(damping[1]) == 0.0


@pytest.mark.parametrize(
    ("knee_stop_deg", "nm_per_deg", "torque"),
    [(0.0, 40.0, 0.0), (10.0, 40.0, 40.0 * 7.0), (10.0, 0.3, 0.3 * 7.0)],
)
def test_the_knee_stop_pushes_from_the_set_angle_with_the_set_stiffness(
    knee_stop_deg, nm_per_deg, torque
):
    """The knee at rest at 3 deg of flexion: a stop at 0 deg does not push, one at 10 deg pushes
    k * 7 deg (N*m/deg * deg, by hand)."""
    lim = contact.joint_limits(knee_stop_deg, nm_per_deg)
    q = jnp.array([0.0, np.radians(3.0), 0.0])
    tau, _ = contact.limit_torques(q, jnp.zeros(3), lim)
    assert float(tau[1]) == pytest.approx(torque, rel=1e-5, abs=1e-9)
    assert float(tau[0]) == float(tau[2]) == 0.0


def test_the_config_sets_the_simulators_joint_stops():
    """config -> SimConfig -> sim.build; the defaults are `JointLimits()`'s, field for field."""
    cfg = config.parse_config(
        {"simulation": {"knee_stop_deg": 0.0, "stop_stiffness_nm_per_deg": 0.3}}
    )
    lim, default = sim.build(settings.sim_config(cfg)).lim, contact.JointLimits()
    hip, _, ankle = default.lower
    assert lim == dataclasses.replace(default, lower=(hip, 0.0, ankle), k=0.3 * 180.0 / math.pi)
    assert sim.build(settings.sim_config(config.parse_config({}))).lim == default


def _stance_knee_min_deg(knee_stop_deg: float) -> float:
    """The smallest knee flexion (deg) of a loaded leg of the default set in its first 1.5 s."""
    s = sim.build(sim.SimConfig(time_limit=1.5, knee_stop_deg=knee_stop_deg))
    p = params.Params.from_vector(jnp.asarray(params.defaults(), jnp.float32))
    _, out = jax.jit(lambda q: sim.record(s, q))(p)
    knee = np.degrees(np.asarray(out.qpos)[:, 3:].reshape(-1, 2, 3)[:, :, 1])
    return float(knee[np.isfinite(np.asarray(out.cop_x))].min())


def test_a_stance_knee_stops_where_the_knee_stop_is():
    """With the stop at 0 deg a stance knee extends further than with it at 10 deg; either way it
    reaches its stop and stops within 7 deg beyond it (measured: 2.5 deg at 0, 6.0 at 10)."""
    at_0, at_10 = _stance_knee_min_deg(0.0), _stance_knee_min_deg(10.0)
    assert at_0 < at_10 - 5.0, (at_0, at_10)
    for stop, lowest in ((0.0, at_0), (10.0, at_10)):
        assert stop - 7.0 < lowest < stop, (stop, lowest)


def test_kinetic_friction_never_reverses_a_point_within_a_step():
    """An impact's friction impulse mu F_y dt can exceed a light foot's momentum; implicitly
    integrated (the friction as the damper c = mu F_y / |v|) the point slows, never reverses."""
    pos, vel = jnp.array([[0.0, -0.02]]), jnp.array([[-2.0, -1.0]])
    st = contact.init_contact(pos[:, 0])
    fx, fy, st = contact.ground_forces(st, pos, vel, GP)
    cx, _ = contact.contact_damping(st, pos, vel, fy, GP)
    m, dt = 1.2, 5e-4
    assert abs(float(fx[0])) * dt > m * 2.0  # explicitly, friction alone would reverse it
    assert float(cx[0]) == pytest.approx(GP.mu_slide * float(fy[0]) / 2.0, rel=1e-6)
    v_new = -2.0 + dt * float(fx[0]) / (m + dt * float(cx[0]))
    assert -2.0 < v_new <= 0.0


# -- the whole body dropped onto the ground, joints held by a stiff PD (a rigid statue) -----------


def _drop(dt: float, seconds: float, kp: float = 3000.0, kd: float = 60.0, height: float = 0.05):
    """Drop the body from `height`, leg joints held by a PD (knees at 10 deg, inside their range,
    feet flat); returns traces."""
    s = sim.build(sim.SimConfig(dt=dt))
    p = params.Params.from_vector(jnp.asarray(params.defaults(), jnp.float32))
    st = start.init(s, p)
    ref = jnp.radians(jnp.array([5.0, 10.0, 5.0]))  # thigh 5 deg forward, shank 5 back, foot flat
    qpos = jnp.concatenate([jnp.array([0.0, height, 0.0]), ref, ref])
    st = st.replace(data=st.data.replace(qpos=qpos, qvel=jnp.zeros(9)))
    st = st.replace(ground=contact.init_contact(kinematics.site_positions(s.geo, qpos)[:, 0]))

    mtu = muscle.mtu_constants(p)

    def body(c, _):
        x = sim.ground(s, sim.sense(s, sim.Step(s0=c, s=c, p=p, mtu=mtu)))
        tau = -kp * (x.k.q - ref) - kd * x.k.qd
        z, z2, z6 = jnp.zeros((2, 3)), jnp.zeros(2), jnp.zeros((2, 6))
        a = sim.Actuation(
            torque=tau, unit_force=jnp.zeros((2, 9)), ankle_pd=z2, limit=z, damping=z + kd,
            limit_damping=z, l_ce=c.l_ce, v_ce=z, f_ce=z, stim=z, node_residual=z2,
            hill_residual=z, f_se=z, f_cl=z6, pe_work=z, be_work=z,
        )  # fmt: skip
        x = sim.integrate(s, x.replace(a=a, engage=jnp.zeros((2, 6), bool)))
        return x.s, (x.grf, x.k.pts, x.s.data.qpos)

    n = round(seconds / dt)
    _, (grf, pts, qpos) = jax.jit(lambda c: jax.lax.scan(body, c, None, length=n))(st)
    return s, np.asarray(grf), np.asarray(pts), np.asarray(qpos)


def test_dropped_body_rests_on_its_weight_without_drift():
    s, grf, pts, _ = _drop(0.0005, 2.5)
    weight = s.cfg.mass * contact.G
    fy_total = grf[:, :, 1].sum(-1)
    assert fy_total[-200:].mean() == pytest.approx(weight, rel=0.01)
    # stiction holds: the contact points do not creep during the last 1.5 s
    drift = np.abs(pts[-1, :, 0] - pts[-3000, :, 0]).max()
    assert drift < 1e-3
    assert np.abs(grf[-200:, :, 0].sum(-1)).mean() < 0.01 * weight


@pytest.mark.slow  # two full drops
def test_halving_the_time_step_changes_a_drop_by_a_few_percent():
    kw = {"seconds": 1.0, "kp": 400.0, "kd": 10.0, "height": 0.03}
    _, g1, _, q1 = _drop(0.0005, **kw)
    _, g2, _, q2 = _drop(0.00025, **kw)
    g2, q2 = g2[::2], q2[1::2]  # forces before / positions after the same instants
    f1, f2 = g1[:, :, 1].sum(-1), g2[:, :, 1].sum(-1)
    assert np.sqrt(np.mean((f1 - f2) ** 2)) / np.sqrt(np.mean(f1**2)) < 0.05
    # joint trajectories (root height, pitch and the six leg joints): error vs. their excursion
    for j in [1, 2, 3, 4, 5, 6, 7, 8]:
        excursion = np.ptp(q1[:, j])
        assert np.abs(q1[:, j] - q2[:, j]).max() < 0.05 * excursion + 1e-5, j
