"""The walking simulation: one `step` composed of named stages over a frozen state, and `rollout`.

    step = sense -> gait (events, FSMs, clutch engagement) -> actuate (muscles, clutches, PD, limits)
           -> ground -> integrate (MJX forward dynamics, semi-implicit Euler) -> account (metrics, falls)

Physics runs in MuJoCo MJX (`mjx.forward` for mass matrix, bias forces and accelerations); all
actuation and the ground are applied generalized forces (`qfrc_applied`). The contact and
soft-limit dampers are stiff, so their velocity terms are integrated implicitly: the step solves
(M + dt D) qacc = qfrc_smooth, with D = sum J^T c J the damping of the ground points and limits, then
advances qvel += dt qacc, qpos += dt qvel (MuJoCo's semi-implicit Euler; with D = 0 it is exactly
`mjx.step`). Muscle fibre lengths use a linearly implicit Euler step for the same reason.

A rollout is one `lax.scan` of fixed length. A walker that falls (hip too low, HAT pitch out of
range, a non-finite number) freezes: its state stops changing, so `vmap` over a population stays
uniform and nothing raises inside jit.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct

from walkopt import analysis, body, clutch, contact, control, muscle
from walkopt.body import mjx
from walkopt.params import INDEX

UNITS = analysis.UNITS
MUSCLES = analysis.MUSCLES
FALL_HIP_FRACTION = 0.6  # fall: hip below this fraction of the standing hip height
FALL_PITCH = 1.0  # rad, fall: |HAT pitch| beyond ~57 deg
START_SPEED = 1.27  # m/s, initial forward speed (paper: the human participant's COM speed)
START_STRIDE_S = 1.22  # s, stride time used to turn Winter's % cycle derivatives into rad/s


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """Static simulation settings (hashable)."""

    height: float = body.DEFAULT_HEIGHT
    mass: float = body.DEFAULT_MASS
    dt: float = 0.0005
    gait_cycles: int = 10
    time_limit: float = 20.0
    hip_switch_on_hs: bool = False

    @property
    def n_steps(self) -> int:
        """Number of steps of a full rollout."""
        return round(self.time_limit / self.dt)


class Geometry(NamedTuple):
    """Planar kinematic tree read from the MjModel: per body its parent, offset and joints."""

    parent: tuple[int, ...]
    offset: tuple[tuple[float, float], ...]  # (x, z) in the parent frame
    site_body: tuple[int, ...]
    site_pos: tuple[tuple[float, float], ...]


@struct.dataclass
class Metrics:
    """Per-walker bookkeeping; frozen once the walker falls or completes its gait cycles."""

    x0: jnp.ndarray  # m, start position of the hip
    distance: jnp.ndarray  # m
    steps: jnp.ndarray  # heel strikes, alternating legs (a re-strike of the same foot is no step)
    cycles: jnp.ndarray  # right-leg steps after the start
    last_leg: jnp.ndarray  # leg of the last counted heel strike (0 = right, the start)
    work_ce: jnp.ndarray  # J, positive CE work of the six muscles
    work_ankle_pd: jnp.ndarray  # J, positive work of the swing ankle PD (not a muscle)
    work_limits: jnp.ndarray  # J, absolute work of the soft joint limits (passive structure)
    fallen: jnp.ndarray  # bool
    done: jnp.ndarray  # bool, completed the gait cycles
    fall_time: jnp.ndarray  # s (inf if not fallen)
    finish_time: jnp.ndarray  # s (inf if not done)


@struct.dataclass
class State:
    """Everything a rollout carries: the MJX data and the model's own state."""

    data: mjx.Data
    ground: contact.ContactState  # [4] points: heel_r, toe_r, heel_l, toe_l
    gait: control.GaitState
    clutch: clutch.ClutchState  # [2, 6]
    l_ce: jnp.ndarray  # [2, 3] fibre lengths of SOL, HFL, HEX (m)
    act: jnp.ndarray  # [2, 3] activations
    delay_ap: control.Delay  # soleus fibre force, [n, 2]
    delay_hip: control.Delay  # HAT pitch, rate, thigh angles and rates, [n, 6]
    metrics: Metrics
    i: jnp.ndarray  # step counter


class Out(NamedTuple):
    """Per-step signals (a trace sample)."""

    qpos: jnp.ndarray
    qvel: jnp.ndarray
    joint_torque: jnp.ndarray
    unit_force: jnp.ndarray
    unit_engaged: jnp.ndarray
    activation: jnp.ndarray
    ce_power: jnp.ndarray
    fsm: jnp.ndarray
    events: jnp.ndarray
    grf: jnp.ndarray
    com_x: jnp.ndarray
    node_residual: jnp.ndarray


@dataclasses.dataclass(frozen=True)
class Simulator:
    """A built model: static config, MuJoCo models and derived constants."""

    cfg: SimConfig
    mj: mujoco.MjModel
    mx: mjx.Model
    geo: Geometry
    gp: contact.GroundParams
    lim: contact.JointLimits
    cc: control.ControlConstants
    q0: np.ndarray  # start qpos
    qd0: np.ndarray  # start qvel

    @property
    def bw(self) -> float:
        """Body weight (N)."""
        return self.cfg.mass * contact.G

    @property
    def hip_height(self) -> float:
        """Standing hip height (m)."""
        return body.standing_hip_height(self.cfg.height)


def _geometry(m: mujoco.MjModel) -> Geometry:
    """Read the planar tree; all frames are unrotated and joints sit at the body origins."""
    assert np.allclose(m.body_quat[1:], [1, 0, 0, 0]) and np.allclose(m.jnt_pos, 0)
    sites = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, s) for s in body.SITES]
    return Geometry(
        parent=tuple(int(p) for p in m.body_parentid),
        offset=tuple((float(p[0]), float(p[2])) for p in m.body_pos),
        site_body=tuple(int(m.site_bodyid[s]) for s in sites),
        site_pos=tuple((float(m.site_pos[s][0]), float(m.site_pos[s][2])) for s in sites),
    )


def build(cfg: SimConfig = SimConfig()) -> Simulator:
    """Build the body for the subject and time step of `cfg`."""
    mj = body.mj_model(height=cfg.height, mass=cfg.mass, timestep=cfg.dt)
    geo = _geometry(mj)
    q0, qd0 = initial_qpos_qvel(geo)
    return Simulator(
        cfg=cfg,
        mj=mj,
        mx=mjx.put_model(mj),
        geo=geo,
        gp=contact.ground_params(cfg.mass),
        lim=contact.JointLimits(),
        cc=control.ControlConstants(hip_switch_on_hs=cfg.hip_switch_on_hs),
        q0=q0,
        qd0=qd0,
    )


# ---------------------------------------------------------------------------------------------
# Kinematics of the contact points (planar, matches MuJoCo's site_xpos; see tests)


def _rot(phi: jnp.ndarray, v: tuple[float, float] | jnp.ndarray) -> jnp.ndarray:
    """Rotate an (x, z) vector about +y by phi."""
    c, s = jnp.cos(phi), jnp.sin(phi)
    return jnp.stack([c * v[0] + s * v[1], -s * v[0] + c * v[1]])


def site_positions(geo: Geometry, qpos: jnp.ndarray) -> jnp.ndarray:
    """World (x, z) of the heel and ball points [4, 2] from qpos (joint order of `body.JOINTS`)."""
    # Body 1 (HAT) carries root_x, root_z, root_pitch; bodies 2.. carry one hinge each, with the
    # axis signs of `body.mjcf`: hip -y, knee +y, ankle -y.
    axis = {2: -1.0, 3: 1.0, 4: -1.0, 5: -1.0, 6: 1.0, 7: -1.0}
    pos = {1: jnp.array(geo.offset[1]) + qpos[:2]}
    phi = {1: qpos[2]}
    for b in range(2, len(geo.parent)):
        p = geo.parent[b]
        pos[b] = pos[p] + _rot(phi[p], geo.offset[b])
        phi[b] = phi[p] + axis[b] * qpos[1 + b]
    return jnp.stack(
        [pos[b] + _rot(phi[b], sp) for b, sp in zip(geo.site_body, geo.site_pos, strict=True)]
    )


# ---------------------------------------------------------------------------------------------
# Stages


class Sense(NamedTuple):
    """Kinematic signals of one step."""

    q: jnp.ndarray  # [2, 3] leg joint angles
    qd: jnp.ndarray  # [2, 3]
    pts: jnp.ndarray  # [4, 2] contact point positions
    vel: jnp.ndarray  # [4, 2] contact point velocities
    jac: jnp.ndarray  # [4, 2, 9] contact point Jacobians
    hat: jnp.ndarray  # [2] HAT pitch and rate
    thigh: jnp.ndarray  # [2, 2] thigh angle from vertical (forward +) and rate


def sense(sim: Simulator, s: State) -> Sense:
    """Joint angles, contact-point kinematics and the controllers' body-frame signals."""
    qpos, qvel = s.data.qpos, s.data.qvel
    fk = functools.partial(site_positions, sim.geo)
    jac = jax.jacfwd(fk)(qpos)
    q, qd = qpos[3:].reshape(2, 3), qvel[3:].reshape(2, 3)
    thigh = jnp.stack([q[:, 0] - qpos[2], qd[:, 0] - qvel[2]], axis=-1)
    return Sense(q, qd, fk(qpos), jac @ qvel, jac, jnp.stack([qpos[2], qvel[2]]), thigh)


def gait(
    sim: Simulator, s: State, k: Sense, load: jnp.ndarray
) -> tuple[State, jnp.ndarray, jnp.ndarray]:
    """Gait events, FSM transitions and clutch engagement; returns (state, events, engage)."""
    ev = control.detect_events(s.gait, load, k.q[:, 1], k.qd[:, 1], sim.bw)
    g, before = control.update_fsm(s.gait, ev, load, k.qd[:, 1], sim.cfg.dt, sim.cc, sim.bw)
    return s.replace(gait=g), ev, control.clutch_engage(before, g.fsm)


class Actuation(NamedTuple):
    """Joint torques of all units and the muscle quantities needed to integrate them."""

    torque: jnp.ndarray  # [2, 3] total on hip, knee, ankle (N*m)
    unit_force: jnp.ndarray  # [2, 9] in UNITS order
    ankle_pd: jnp.ndarray  # [2]
    limit: jnp.ndarray  # [2, 3]
    damping: jnp.ndarray  # [2, 3] -dtorque/dqd of the limits and the swing ankle PD
    l_ce: jnp.ndarray  # [2, 3] next fibre lengths
    v_ce: jnp.ndarray  # [2, 3] fibre velocity over the step
    f_ce: jnp.ndarray  # [2, 3]
    stim: jnp.ndarray  # [2, 3]
    node_residual: jnp.ndarray  # [2] Achilles - (soleus fibre + AKP) force balance (N)


def _muscle_constants(p: jnp.ndarray) -> tuple[jnp.ndarray, ...]:
    """Per-muscle [SOL, HFL, HEX] F_max, l_opt, v_max, l_slack, tendon k, from params where optimized."""
    f_max = jnp.stack([p[INDEX["f_max_ap"]], muscle.HFL.f_max, muscle.HEX.f_max])
    l_opt = jnp.stack([p[INDEX["l_opt_ap"]], muscle.HFL.l_opt, muscle.HEX.l_opt])
    v_max = jnp.array([muscle.SOL.v_max, muscle.HFL.v_max, muscle.HEX.v_max])
    l_slack = jnp.array([muscle.SOL.l_slack, muscle.HFL.l_slack, muscle.HEX.l_slack])
    k_se = jnp.stack([p[INDEX["k_achilles"]], p[INDEX["k_hfl_se"]], p[INDEX["k_hex_se"]]])
    return f_max, l_opt, v_max, l_slack, k_se


def _clutch_k(p: jnp.ndarray) -> jnp.ndarray:
    """Clutch spring constants in `clutch.CLUTCHES` order."""
    return jnp.stack([p[INDEX[f"k_{u.lower()}"]] for u in clutch.CLUTCHES])


def mtu_lengths(q: jnp.ndarray, l_opt: jnp.ndarray) -> jnp.ndarray:
    """MTU lengths [..., 3] of SOL, HFL, HEX from leg joint angles [..., 3]."""
    l_ref = l_opt + jnp.array([muscle.SOL.l_slack, muscle.HFL.l_slack, muscle.HEX.l_slack])
    hip = q[..., 0]
    return jnp.stack(
        [
            muscle.soleus_mtu_length(q[..., 2], l_ref[0]),
            muscle.mtu_length_const_arm(
                hip, muscle.HFL.theta_ref, muscle.HFL.arm, l_ref[1], muscle.HFL.sign
            ),
            muscle.mtu_length_const_arm(
                hip, muscle.HEX.theta_ref, muscle.HEX.arm, l_ref[2], muscle.HEX.sign
            ),
        ],
        axis=-1,
    )


def tendon_forces(
    l_ce: jnp.ndarray, q: jnp.ndarray, cl: clutch.ClutchState, p: jnp.ndarray
) -> tuple[jnp.ndarray, jnp.ndarray, jnp.ndarray]:
    """Series-spring tensions [2, 3], fibre forces [2, 3] and clutch forces [2, 6].

    The soleus and the ankle-knee posterior clutch meet the Achilles spring at one massless node
    (paper II.A.1, Fig. 1): F_achilles = F_SOL,fibre + F_AKP, with the AKP unit length = its knee
    term + l_CE,SOL (the node moves with the soleus fibre end).
    """
    _, l_opt, _, l_slack, k_se = _muscle_constants(p)
    f_se = muscle.f_se(mtu_lengths(q, l_opt) - l_ce - l_slack, k_se)
    lengths = clutch.clutch_lengths(q).at[:, 4].add(l_ce[:, 0])
    f_cl = clutch.clutch_force(cl, lengths, _clutch_k(p))
    f_fibre = f_se.at[:, 0].add(-f_cl[:, 4])
    return f_se, f_fibre, f_cl


def actuate(sim: Simulator, s: State, k: Sense, p: jnp.ndarray) -> tuple[State, Actuation]:
    """Stimulation (eq. 3-5), activation (eq. 2), fibre dynamics (eq. 1) and all joint torques."""
    dt, cc = sim.cfg.dt, sim.cc
    f_max, l_opt, v_max, _, _ = _muscle_constants(p)
    fsm = s.gait.fsm
    # delayed sensors
    _, f_fibre0, _ = tendon_forces(s.l_ce, k.q, s.clutch, p)
    delay_ap, f_sol_d = control.delay_push(s.delay_ap, f_fibre0[:, 0], s.i)
    delay_hip, hip_d = control.delay_push(
        s.delay_hip, jnp.concatenate([k.hat, k.thigh.reshape(-1)]), s.i
    )
    s_sol = control.soleus_stimulation(fsm[:, 0], f_sol_d, p[INDEX["g_ap"]], cc)
    hip_p = jnp.stack(
        [p[INDEX[n]] for n in ("kp_h", "kd_h", "theta_h_ref", "kp_t", "kd_t")]
        + [p[INDEX["theta_t_ref"]]]
    )
    s_hfl, s_hex = control.hip_stimulation(fsm[:, 2], hip_d[:2], hip_d[2:].reshape(2, 2), hip_p, cc)
    stim = jnp.stack([s_sol, s_hfl, s_hex], axis=-1)
    act = muscle.activation_step(s.act, stim, dt)

    # fibre velocity from the force balance, linearly implicit in l_ce
    def velocity(l_ce: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
        _, f_fib, _ = tendon_forces(l_ce, k.q, s.clutch, p)
        return muscle.fibre_velocity(l_ce, f_fib, act, f_max, l_opt, v_max)

    (v, f_ce), (dv, _) = jax.jvp(velocity, (s.l_ce,), (jnp.ones_like(s.l_ce),))
    l_ce = s.l_ce + dt * v / (1.0 - dt * jnp.minimum(dv, 0.0))
    v_eff = (l_ce - s.l_ce) / dt

    f_se, f_fibre, f_cl = tendon_forces(l_ce, k.q, s.clutch, p)
    tau_mus = jnp.stack(
        [
            muscle.mtu_torque_const_arm(f_se[:, 1], muscle.HFL.arm, muscle.HFL.sign)
            + muscle.mtu_torque_const_arm(f_se[:, 2], muscle.HEX.arm, muscle.HEX.sign),
            jnp.zeros(2),
            muscle.soleus_torque(f_se[:, 0], k.q[:, 2]),
        ],
        axis=-1,
    )
    pd = control.ankle_pd(fsm[:, 0], k.q[:, 2], k.qd[:, 2], p[INDEX["theta_ref_a"]], cc)
    lim, lim_d = contact.limit_torques(k.q, k.qd, sim.lim)
    torque = tau_mus + clutch.clutch_torques(f_cl) + lim + jnp.zeros((2, 3)).at[:, 2].set(pd)
    # CE force actually produced at the new length and velocity: the node balance check
    f_ce_model = act * f_max * muscle.f_l(l_ce, l_opt) * muscle.f_v(v_eff, l_opt, v_max)
    f_fib_model = f_ce_model + muscle.f_pe(l_ce, l_opt, f_max) - muscle.f_be(l_ce, l_opt, f_max)
    residual = f_se[:, 0] - (f_fib_model[:, 0] + f_cl[:, 4])
    # units in UNITS order: HFL, HEX, KHA, KHP, KEX, KFL, AKP, SOL, ADF
    unit_force = _in_units_order(f_fibre, f_cl)
    pd_damping = jnp.where(fsm[:, 0] == 3, cc.kd_ankle, 0.0)
    damping = lim_d.at[:, 2].add(pd_damping)
    out = Actuation(torque, unit_force, pd, lim, damping, l_ce, v_eff, f_ce, stim, residual)
    return s.replace(act=act, delay_ap=delay_ap, delay_hip=delay_hip), out


def ground(sim: Simulator, s: State, k: Sense) -> tuple[State, jnp.ndarray, jnp.ndarray]:
    """Ground reaction forces [4, 2] (F_x, F_y) and their damping [4, 2] at the contact points."""
    fx, fy, g = contact.ground_forces(s.ground, k.pts, k.vel, sim.gp)
    cx, cy = contact.contact_damping(g, k.pts, sim.gp)
    cy = jnp.where(fy > 0.0, cy, 0.0)
    return s.replace(ground=g), jnp.stack([fx, fy], -1), jnp.stack([cx, cy], -1)


def integrate(
    sim: Simulator,
    d: mjx.Data,
    jac: jnp.ndarray,
    torque: jnp.ndarray,
    leg_damping: jnp.ndarray,
    grf: jnp.ndarray,
    damp: jnp.ndarray,
) -> mjx.Data:
    """MJX forward dynamics under the applied forces, then a semi-implicit Euler step.

    torque, leg_damping: [2, 3] joint torques and their damping -dtau/dqd on the leg joints;
    grf, damp: [4, 2] ground forces at the contact points (Jacobians jac [4, 2, 9]) and their
    damping. Solves (M + dt D) qacc = qfrc_smooth, D = J^T diag(damp) J + diag(leg_damping).
    """
    dt = sim.cfg.dt
    qfrc = jnp.einsum("pci,pc->i", jac, grf).at[3:].add(torque.reshape(-1))
    d = mjx.forward(sim.mx, d.replace(qfrc_applied=qfrc))
    big_d = jnp.einsum("pci,pc,pcj->ij", jac, damp, jac)
    big_d = big_d.at[3:, 3:].add(jnp.diag(leg_damping.reshape(-1)))
    qacc = jnp.linalg.solve(mjx.full_m(sim.mx, d) + dt * big_d, d.qfrc_smooth)
    qvel = d.qvel + dt * qacc
    return d.replace(qacc=qacc, qvel=qvel, qpos=d.qpos + dt * qvel, time=d.time + dt)


def account(sim: Simulator, s: State, new: State, ev: jnp.ndarray, a: Actuation, k: Sense) -> State:
    """Metrics of the step; a fallen or finished walker keeps its previous state (freezes)."""
    dt, m = sim.cfg.dt, s.metrics
    active = ~m.fallen & ~m.done
    hs = ev[:, 3]
    step_r = hs[0] & (m.last_leg == 1)
    step_l = hs[1] & (m.last_leg == 0)
    steps = m.steps + step_r.astype(m.steps.dtype) + step_l.astype(m.steps.dtype)
    cycles = m.cycles + step_r.astype(m.cycles.dtype)
    last_leg = jnp.where(step_r, 0, jnp.where(step_l, 1, m.last_leg))
    work_ce = m.work_ce + dt * jnp.sum(muscle.ce_power(a.f_ce, a.v_ce))
    work_pd = m.work_ankle_pd + dt * jnp.sum(jnp.maximum(a.ankle_pd * k.qd[:, 2], 0.0))
    work_lim = m.work_limits + dt * jnp.sum(jnp.abs(a.limit * k.qd))
    t = new.data.time
    x = new.data.qpos[0]
    done = cycles >= sim.cfg.gait_cycles
    finite = jnp.all(jnp.isfinite(new.data.qpos)) & jnp.all(jnp.isfinite(new.data.qvel))
    finite &= jnp.all(jnp.isfinite(new.l_ce))
    low = new.data.qpos[1] + sim.hip_height < FALL_HIP_FRACTION * sim.hip_height
    fell = ~finite | low | (jnp.abs(new.data.qpos[2]) > FALL_PITCH)
    metrics = Metrics(
        x0=m.x0,
        distance=jnp.where(finite, x - m.x0, m.distance),
        steps=steps,
        cycles=cycles,
        last_leg=last_leg,
        work_ce=work_ce,
        work_ankle_pd=work_pd,
        work_limits=work_lim,
        fallen=fell & ~done,
        done=done,
        fall_time=jnp.where(fell & ~done, t, jnp.inf),
        finish_time=jnp.where(done, t, jnp.inf),
    )
    new = jax.tree.map(lambda o, n: jnp.where(active & ~fell, n, o), s, new)
    frozen_metrics = jax.tree.map(lambda o, n: jnp.where(active, n, o), m, metrics)
    return new.replace(metrics=frozen_metrics, i=s.i + 1)


def step(sim: Simulator, s: State, p: jnp.ndarray) -> tuple[State, Out]:
    """Advance one time step with physical parameters p [19]."""
    k = sense(sim, s)
    s1, grf, damp = ground(sim, s, k)
    s1, ev, engage = gait(sim, s1, k, grf[:, 1].reshape(2, 2))
    s1, a = actuate(sim, s1, k, p)
    s1 = s1.replace(clutch=_clutch_update(s1.clutch, k.q, s.l_ce, engage))
    d = integrate(sim, s1.data, k.jac, a.torque, a.damping, grf, damp)
    s1 = s1.replace(data=d, l_ce=a.l_ce)
    s1 = account(sim, s, s1, ev, a, k)
    out = Out(
        qpos=s.data.qpos,
        qvel=s.data.qvel,
        joint_torque=a.torque,
        unit_force=a.unit_force,
        unit_engaged=_engaged(s, a),
        activation=s.act,
        ce_power=muscle.ce_power(a.f_ce, a.v_ce),
        fsm=s.gait.fsm,
        events=ev,
        grf=grf.reshape(2, 2, 2).sum(1),
        com_x=s.data.subtree_com[1, 0],
        node_residual=a.node_residual,
    )
    return s1, out


def _clutch_update(
    cl: clutch.ClutchState, q: jnp.ndarray, l_ce_sol: jnp.ndarray, engage: jnp.ndarray
) -> clutch.ClutchState:
    """Latch/release the clutches at the current unit lengths."""
    return clutch.clutch_update(cl, clutch.clutch_lengths(q).at[:, 4].add(l_ce_sol[:, 0]), engage)


def _engaged(s: State, a: Actuation) -> jnp.ndarray:
    """Unit active flags [2, 9] in UNITS order: clutch engaged, or muscle stimulated above 0.05."""
    return _in_units_order(a.stim > 0.05, s.clutch.engaged)


def _in_units_order(muscles: jnp.ndarray, clutches: jnp.ndarray) -> jnp.ndarray:
    """Per-muscle [..., 3] (SOL, HFL, HEX) and per-clutch [..., 6] values -> [..., 9] in UNITS order."""
    return jnp.concatenate(
        [muscles[..., 1:3], clutches[..., :5], muscles[..., :1], clutches[..., 5:]], axis=-1
    )


# ---------------------------------------------------------------------------------------------
# Initial state


def _winter(pct: float) -> tuple[np.ndarray, np.ndarray]:
    """Winter's hip/knee/ankle angles (rad) and rates (rad/s) at `pct` % of the gait cycle."""
    ref = analysis.winter_angles()
    grid = analysis.PCT
    out_q, out_qd = [], []
    for key in ("hip", "knee", "ankle"):
        y = np.radians(ref[key][0])
        dy = np.gradient(y, grid) * 100.0 / START_STRIDE_S
        out_q.append(np.interp(pct, grid, y))
        out_qd.append(np.interp(pct, grid, dy))
    return np.array(out_q), np.array(out_qd)


def initial_qpos_qvel(geo: Geometry) -> tuple[np.ndarray, np.ndarray]:
    """Start pose: right heel strike (Winter 0 %), left leg at 50 %, hip forward at 1.27 m/s.

    Winter's hip angles are relative to the pelvis; the HAT pitch is chosen (bisection) so that the
    right heel and the left ball touch the ground together (double support at heel strike), and
    the root height puts them at z = 0.
    """
    (qr, qdr), (ql, qdl) = _winter(0.0), _winter(50.0)
    qvel = np.concatenate([[START_SPEED, 0.0, 0.0], qdr, qdl])

    def pose(pitch: float) -> tuple[np.ndarray, np.ndarray]:
        qpos = np.concatenate([[0.0, 0.0, pitch], qr, ql])
        return qpos, np.asarray(site_positions(geo, jnp.asarray(qpos)))

    lo, hi = -0.3, 0.3  # heel_r above toe_l at lo, below at hi (leaning rotates the legs back)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        pts = pose(mid)[1]
        lo, hi = (mid, hi) if pts[0, 1] > pts[3, 1] else (lo, mid)
    qpos, pts = pose(0.5 * (lo + hi))
    qpos[1] = -min(pts[0, 1], pts[3, 1])
    return qpos, qvel


def _equilibrium_l_ce(q: jnp.ndarray, act: jnp.ndarray, p: jnp.ndarray) -> jnp.ndarray:
    """Fibre lengths [2, 3] where tendon force equals isometric fibre force (bisection + Newton)."""
    f_max, l_opt, _, l_slack, k_se = _muscle_constants(p)
    l_mtu = mtu_lengths(q, l_opt)

    def residual(l_ce: jnp.ndarray) -> jnp.ndarray:
        f_t = muscle.f_se(l_mtu - l_ce - l_slack, k_se)
        f_iso = act * f_max * muscle.f_l(l_ce, l_opt) + muscle.f_pe(l_ce, l_opt, f_max)
        return f_t - f_iso + muscle.f_be(l_ce, l_opt, f_max)

    def bisect(_: int, lohi: tuple[jnp.ndarray, jnp.ndarray]) -> tuple[jnp.ndarray, jnp.ndarray]:
        lo, hi = lohi
        mid = 0.5 * (lo + hi)
        pos = residual(mid) > 0.0  # tendon pulls harder than the fibre: fibre must be longer
        return jnp.where(pos, mid, lo), jnp.where(pos, hi, mid)

    lo, hi = jax.lax.fori_loop(
        0,
        40,
        bisect,
        (jnp.broadcast_to(0.3 * l_opt, (2, 3)), jnp.broadcast_to(2.0 * l_opt, (2, 3))),
    )
    # one Newton step from the (non-differentiable) bisection gives the implicit-function gradient
    l_b = jax.lax.stop_gradient(0.5 * (lo + hi))
    r, dr = jax.jvp(residual, (l_b,), (jnp.ones_like(l_b),))
    return l_b - r / jnp.where(dr == 0.0, 1.0, dr)


def init(sim: Simulator, p: jnp.ndarray, speed_factor: jnp.ndarray | float = 1.0) -> State:
    """The start state for physical parameters p: right heel strike, left leg in pre-swing.

    speed_factor scales all start velocities (1.0: the human data at 1.27 m/s).
    """
    d = mjx.make_data(sim.mx)
    qvel = jnp.asarray(sim.qd0, d.qvel.dtype) * speed_factor
    d = d.replace(qpos=jnp.asarray(sim.q0, d.qpos.dtype), qvel=qvel)
    d = mjx.forward(sim.mx, d)
    q = d.qpos[3:].reshape(2, 3)
    act = jnp.full((2, 3), sim.cc.s0)
    l_ce = _equilibrium_l_ce(q, act, p)
    # right leg just struck (ankle 1, knee 4, hip 2); left leg in pre-swing (ankle 2, knee 1, hip 2)
    fsm = jnp.array([[1, 4, 2], [2, 1, 2]], jnp.int32)
    engaged = jnp.array([[0, 0, 1, 0, 0, 1], [0, 0, 0, 0, 1, 0]], bool)  # KEX+ADF right; AKP left
    lengths = clutch.clutch_lengths(q).at[:, 4].add(l_ce[:, 0])
    k = sense(sim, State(d, None, None, None, l_ce, act, None, None, None, jnp.int32(0)))
    _, f_fibre, _ = tendon_forces(l_ce, q, clutch.init_state(lengths, engaged), p)
    hip_sig = jnp.concatenate([k.hat, k.thigh.reshape(-1)])
    zero = jnp.zeros((), d.qpos.dtype)
    return State(
        data=d,
        ground=contact.init_contact(k.pts[:, 0]),
        gait=control.GaitState(
            fsm=fsm,
            stance=jnp.array([True, True]),
            flat=jnp.array([False, True]),
            stance_time=jnp.zeros(2),
            unloaded_time=jnp.zeros(2),
            knee_vel=k.qd[:, 1],
            flexed=jnp.zeros(2, bool),
        ),
        clutch=clutch.init_state(lengths, engaged),
        l_ce=l_ce,
        act=act,
        delay_ap=control.delay_init(f_fibre[:, 0], sim.cc.delay_ap, sim.cfg.dt),
        delay_hip=control.delay_init(hip_sig, sim.cc.delay_hip, sim.cfg.dt),
        metrics=Metrics(
            x0=d.qpos[0],
            distance=zero,
            steps=jnp.int32(0),
            cycles=jnp.int32(0),
            last_leg=jnp.int32(0),
            work_ce=zero,
            work_ankle_pd=zero,
            work_limits=zero,
            fallen=jnp.array(False),
            done=jnp.array(False),
            fall_time=zero + jnp.inf,
            finish_time=zero + jnp.inf,
        ),
        i=jnp.int32(0),
    )


# ---------------------------------------------------------------------------------------------
# Rollouts


def run(sim: Simulator, s: State, p: jnp.ndarray, n_steps: int, remat: bool = False) -> State:
    """Advance n_steps (a `lax.scan` without outputs); `remat` checkpoints each step for `jax.grad`."""

    def body_fn(c: State, _: None) -> tuple[State, None]:
        return step(sim, c, p)[0], None

    fn = jax.checkpoint(body_fn) if remat else body_fn
    return jax.lax.scan(fn, s, None, length=n_steps)[0]


def rollout(
    sim: Simulator, p: jnp.ndarray, n_steps: int | None = None, remat: bool = False
) -> State:
    """A full rollout from the start state; returns the final state (its metrics)."""
    return run(sim, init(sim, p), p, n_steps or sim.cfg.n_steps, remat)


def record(
    sim: Simulator,
    p: jnp.ndarray,
    n_steps: int | None = None,
    every: int = 4,
    speed_factor: jnp.ndarray | float = 1.0,
) -> tuple[State, Out]:
    """A rollout that also returns every `every`-th step's signals; events are OR-ed in between."""
    n = n_steps or sim.cfg.n_steps

    def inner(c: State, _: None) -> tuple[State, Out]:
        return step(sim, c, p)

    def outer(c: State, _: None) -> tuple[State, Out]:
        c, o = jax.lax.scan(inner, c, None, length=every)
        return c, jax.tree.map(lambda x: x[0], o)._replace(events=o.events.any(0))

    return jax.lax.scan(outer, init(sim, p, speed_factor), None, length=n // every)


def trace_arrays(sim: Simulator, out: Out, every: int) -> dict[str, np.ndarray]:
    """A recorded `Out` -> the trace dictionary (`trace.npz` format; see analysis.TRACE_KEYS)."""
    o = jax.tree.map(np.asarray, out)
    n = o.qpos.shape[0]
    dt = sim.cfg.dt * every
    return {
        "t": np.arange(n) * dt,
        "dt_sample": np.float64(dt),
        "qpos": o.qpos,
        "qvel": o.qvel,
        "joint_angle": o.qpos[:, 3:].reshape(n, 2, 3),
        "joint_torque": o.joint_torque,
        "unit_force": o.unit_force,
        "unit_engaged": o.unit_engaged,
        "activation": o.activation,
        "ce_power": o.ce_power,
        "fsm": o.fsm,
        "events": o.events,
        "grf": o.grf,
        "com_x": o.com_x,
        "hat_pitch": o.qpos[:, 2],
        "node_residual": o.node_residual,
        "mass": np.float64(sim.cfg.mass),
        "height": np.float64(sim.cfg.height),
    }
