"""The walking simulation: `step` is a list of stages over one frozen pytree, `run` a `lax.scan`.

    step = sense -> ground -> gait -> actuate -> integrate -> account

Each stage is `f(sim, x) -> x` on a `Step`: the state at the start of the step (`s0`), the state
being advanced (`s`), the parameters and the signals the stages hand on (kinematics, ground
forces, events, actuation). Physics runs in MuJoCo MJX (`model.dynamics`: mass matrix, bias forces
and accelerations); all actuation and the ground are applied generalized forces (`qfrc_applied`).
The contact and soft-limit dampers are stiff, so their velocity terms are integrated implicitly:
the step solves (M + dt D) qacc = qfrc_smooth, with D = sum J^T c J the damping of the ground
points and limits, then advances qvel += dt qacc, qpos += dt qvel (MuJoCo's semi-implicit Euler;
with D = 0 it is exactly `mjx.step`). Muscle fibre lengths take a backward-Euler step for
the same reason.

A rollout is one `lax.scan` of fixed length. A walker that falls (hip too low, HAT pitch out of
range, a non-finite number) freezes: its state stops changing, so `vmap` over a population stays
uniform and nothing raises inside jit.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
from flax import struct

from walkopt.model import (
    body,
    clutch,
    contact,
    control,
    dynamics,
    kinematics,
    ledger,
    muscle,
    start,
    tangent,
    timing,
)
from walkopt.model.body import mjx
from walkopt.model.params import Params
from walkopt.model.state import CyclePeak, SimConfig, Simulator, State
from walkopt.model.vocab import STANCE_PEAK_WINDOW, SWING_FROM

FALL_HIP_FRACTION = 0.6  # fall: hip below this fraction of the standing hip height
FALL_PITCH = 1.0  # rad, fall: |HAT pitch| beyond ~57 deg


def build(cfg: SimConfig | None = None) -> Simulator:
    """Build the body for the subject, time step and joint stops of `cfg` (default: `SimConfig()`)."""
    cfg = SimConfig() if cfg is None else cfg
    mj = body.mj_model(height=cfg.height, mass=cfg.mass, timestep=cfg.dt)
    geo = kinematics.geometry(mj)
    q0, qd0 = start.initial_qpos_qvel(geo)
    return Simulator(
        cfg=cfg,
        mj=mj,
        mx=mjx.put_model(mj),
        geo=geo,
        gp=contact.ground_params(cfg.mass),
        lim=contact.joint_limits(cfg.knee_stop_deg, cfg.stop_stiffness_nm_per_deg),
        cc=control.ControlConstants(),
        q0=q0,
        qd0=qd0,
    )


class Sense(NamedTuple):
    """Kinematic signals of one step."""

    q: jnp.ndarray  # [2, 3] leg joint angles
    qd: jnp.ndarray  # [2, 3]
    pts: jnp.ndarray  # [4, 2] contact point positions
    vel: jnp.ndarray  # [4, 2] contact point velocities
    jac: jnp.ndarray  # [4, 2, 9] contact point Jacobians
    hip: jnp.ndarray  # [6] HAT pitch and rate, thigh angles and rates (`start.hip_signals`)


class Actuation(NamedTuple):
    """Joint torques of all units and the muscle quantities needed to integrate them."""

    torque: jnp.ndarray  # [2, 3] total on hip, knee, ankle (N*m)
    unit_force: jnp.ndarray  # [2, 9] in UNITS order
    ankle_pd: jnp.ndarray  # [2]
    limit: jnp.ndarray  # [2, 3]
    damping: jnp.ndarray  # [2, 3] -dtorque/dqd of the limits and the swing ankle PD
    limit_damping: jnp.ndarray  # [2, 3] the limits' part of it
    l_ce: jnp.ndarray  # [2, 3] next fibre lengths
    v_ce: jnp.ndarray  # [2, 3] fibre velocity over the step
    f_ce: jnp.ndarray  # [2, 3]
    stim: jnp.ndarray  # [2, 3]
    node_residual: jnp.ndarray  # [2] Achilles - (soleus fibre + AKP) force balance (N): the
    # soleus's hill_residual, Achilles - AKP - (F_PE - F_BE) - A F_max f_l f_v
    hill_residual: jnp.ndarray  # [2, 3] m/s, how far the fibre step is from solving eq. 1
    f_se: jnp.ndarray  # [2, 3] series-spring tensions (N)
    f_cl: jnp.ndarray  # [2, 6] clutch forces (N or N·m)
    pe_work: jnp.ndarray  # [2, 3] J, work of the parallel elasticity on the fibre end
    be_work: jnp.ndarray  # [2, 3] J, work of the buffer elasticity on the fibre end


@struct.dataclass
class Step:
    """One step in the making: the stages fill in their signals and advance `s`."""

    s0: State  # the state at the start of the step
    s: State  # the state being advanced
    p: Params
    mtu: muscle.MTUConstants  # the muscles' constants of p, derived once per rollout (`run`)
    k: Sense | None = None
    grf: jnp.ndarray | None = None  # [4, 2] ground forces (F_x, F_y) at the contact points
    ground_damping: jnp.ndarray | None = None  # [4, 2] their damping -dF/dv
    events: jnp.ndarray | None = None  # [2, 6] bool, `vocab.EVENTS` order
    phases: jnp.ndarray | None = None  # [2, 6] their timing carriers (`model.timing`), if on
    switching: control.Switching | None = None  # the FSM transitions' carriers, if on
    engage: jnp.ndarray | None = None  # [2, 6] bool, clutches engaging this step
    a: Actuation | None = None
    flows: ledger.Flows | None = None  # work of every source over the step
    energy: tuple[jnp.ndarray, ...] | None = None  # body, tendon, clutch energy at the step start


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
    cop_x: jnp.ndarray  # [2] centre of pressure of each foot (m; NaN without load)
    com_x: jnp.ndarray
    node_residual: jnp.ndarray
    hill_residual: jnp.ndarray
    flows: ledger.Flows  # work of every source over the step (J)


# ---------------------------------------------------------------------------------------------
# Stages


def sense(sim: Simulator, x: Step) -> Step:
    """Joint angles, contact-point kinematics and the controllers' body-frame signals."""
    qpos, qvel = x.s.data.qpos, x.s.data.qvel
    pts, jac = kinematics.site_jacobian(sim.geo, qpos)
    q, qd = qpos[3:].reshape(2, 3), qvel[3:].reshape(2, 3)
    k = Sense(q, qd, pts, jac @ qvel, jac, start.hip_signals(qpos, qvel))
    return x.replace(k=k)


def ground(sim: Simulator, x: Step) -> Step:
    """Ground reaction forces [4, 2] (F_x, F_y) and their damping [4, 2] at the contact points."""
    fx, fy, g = contact.ground_forces(x.s.ground, x.k.pts, x.k.vel, sim.gp)
    cx, cy = contact.contact_damping(g, x.k.pts, x.k.vel, fy, sim.gp)
    return x.replace(
        s=x.s.replace(ground=g),
        grf=jnp.stack([fx, fy], -1),
        ground_damping=jnp.stack([cx, cy], -1),
    )


def gait(sim: Simulator, x: Step) -> Step:
    """Gait events, FSM transitions and which clutches engage."""
    s = x.s
    sig = control.LegSignals(x.grf[:, 1].reshape(2, 2), x.k.q[:, 1], x.k.qd[:, 1])
    ev = control.detect_events(sim.cfg, s.gait, sig)
    ts, ph = s.timing, None
    if sim.cfg.event_timing:
        ts, ph = timing.event_phases(sim.cfg, ts, s.gait, sig)
    g, before, sw = control.update_fsm(sim.cfg, s.gait, ev, sig, ph)
    return x.replace(
        s=s.replace(gait=g, timing=ts),
        events=ev,
        phases=ph,
        switching=sw,
        engage=control.clutch_engage(before, g.fsm),
    )


def actuate(sim: Simulator, x: Step) -> Step:
    """Stimulation (eq. 3-5), activation (eq. 2), fibre dynamics (eq. 1) and all joint torques."""
    dt, cc, s, k, p, c = sim.cfg.dt, sim.cc, x.s, x.k, x.p, x.mtu
    fsm = s.gait.fsm
    # delayed sensors
    _, f_fibre0, _ = muscle.tendon_forces(c, s.l_ce, k.q, s.clutch)
    delay_ap, f_sol_d = control.delay_push(s.delay_ap, f_fibre0[:, 0], s.i)
    delay_hip, hip_d = control.delay_push(s.delay_hip, k.hip, s.i)
    w = None if x.switching is None else x.switching.weight  # [2, 3, 5] (`model.timing`)
    w_sol, w_pd, w_hat = (None, None, None) if w is None else (w[:, 0, 2], w[:, 0, 3], w[:, 2, 2])
    s_sol = control.soleus_stimulation(fsm[:, 0], f_sol_d, p.g_ap, cc, w_sol)
    s_hfl, s_hex, reflex = _hip_stimulation(sim, x, hip_d, f_fibre0, w_hat)
    stim = jnp.stack([s_sol, s_hfl, s_hex], axis=-1)
    act = muscle.activation_step(s.act, stim, dt)

    with jax.named_scope("fibre"):
        x0 = muscle.FibreStart(s.l_ce, k.q, s.clutch, act, s.v_ce)
        fib = muscle.fibre_step(c, x0, dt, sim.cfg.fibre_iterations)
    l_ce, v_eff = fib.l_ce, fib.v_ce
    f_se, f_fibre, f_cl = muscle.tendon_forces(c, l_ce, k.q, s.clutch)
    pd, pd_damping = control.ankle_pd(fsm[:, 0], k.q[:, 2], k.qd[:, 2], p.theta_ref_a, cc, w_pd)
    lim, lim_d = contact.limit_torques(k.q, k.qd, sim.lim)
    torque = (
        muscle.mtu_torques(f_se, k.q)
        + clutch.clutch_torques(f_cl)
        + lim
        + jnp.zeros((2, 3)).at[:, 2].set(pd)
    )
    a = Actuation(
        torque=torque,
        unit_force=_in_units_order(f_fibre, f_cl),
        ankle_pd=pd,
        limit=lim,
        damping=lim_d.at[:, 2].add(pd_damping),
        limit_damping=lim_d,
        l_ce=l_ce,
        v_ce=v_eff,
        f_ce=fib.f_ce,
        stim=stim,
        node_residual=fib.hill_residual[:, 0],
        hill_residual=fib.hill_residual,
        f_se=f_se,
        f_cl=f_cl,
        pe_work=-muscle.f_pe(l_ce, c.l_opt, c.f_max) * (l_ce - s.l_ce),
        be_work=muscle.f_be(l_ce, c.l_opt, c.f_max) * (l_ce - s.l_ce),
    )
    return x.replace(
        s=s.replace(act=act, delay_ap=delay_ap, delay_hip=delay_hip, reflex=reflex), a=a
    )


def _hip_stimulation(
    sim: Simulator, x: Step, hip_d: jnp.ndarray, f_fibre: jnp.ndarray, w: jnp.ndarray | None
) -> tuple[jnp.ndarray, jnp.ndarray, control.ReflexState | None]:
    """(S_HFL, S_HEX) of the hip controller `sim.cfg.hip_control` from the delayed hip signals
    `hip_d` and this step's fibre forces, and the reflex controller's next memory (or None)."""
    hip_state, hat_d = x.s.gait.fsm[:, 2], hip_d[:2]
    if sim.cfg.hip_control != "reflex":
        thigh_d = hip_d[2:].reshape(2, 2)
        return (*control.hip_stimulation(hip_state, hat_d, thigh_d, x.p, sim.cc, w), None)
    r = x.s.reflex
    signals = control.reflex_signals(x.mtu, x.s.l_ce, f_fibre)
    delay, muscles = control.delay_push(r.delay, signals, x.s.i)
    lean_to = jnp.where(x.events[:, control.EVENTS.index("TO")], hat_d[0], r.lean_to)
    load = _leg_grf(x.grf)[:, 1] / sim.bw
    stim = control.reflex_hip_stimulation(hip_state, hat_d, load, muscles, lean_to, x.p, sim.cc, w)
    return (*stim, r.replace(delay=delay, lean_to=lean_to))


def integrate(sim: Simulator, x: Step) -> Step:
    """Latch the clutches, advance the fibres, and step the body: MJX dynamics, semi-implicit Euler.

    Solves (M + dt D) qacc = qfrc_smooth, D = J^T diag(c) J + diag(leg damping), with the ground
    forces at the contact points (Jacobians J) and the joint torques applied as qfrc_applied; the
    energy of the step start and the work of every source over the step go to the ledger.
    """
    dt, k, a, s = sim.cfg.dt, x.k, x.a, x.s
    shift = None
    if x.switching is not None:  # the latch moved to the interpolated event time (model.timing)
        dl = clutch.unit_lengths(dt * k.qd, a.l_ce[:, 0] - x.s0.l_ce[:, 0])  # over the step
        shift = -control.clutch_entry_phases(x.switching) * dl
    cl = clutch.clutch_update(s.clutch, clutch.unit_lengths(k.q, x.s0.l_ce[:, 0]), x.engage, shift)
    qfrc = jnp.einsum("pci,pc->i", k.jac, x.grf).at[3:].add(a.torque.reshape(-1))
    big_d = jnp.einsum("pci,pc,pcj->ij", k.jac, x.ground_damping, k.jac)
    big_d = big_d.at[3:, 3:].add(jnp.diag(a.damping.reshape(-1)))
    d0 = s.data
    d, mass_matrix, qacc = dynamics.euler(sim.mx, d0, qfrc, big_d, dt)
    energy = (
        ledger.body_energy(d0.qvel, mass_matrix, sim.total_mass, d.subtree_com[1, 2]),
        muscle.tendon_energy(x.mtu, x.s0.l_ce, k.q),
        clutch.spring_energy(
            x.s0.clutch, clutch.unit_lengths(k.q, x.s0.l_ce[:, 0]), x.mtu.k_clutch
        ),
    )
    flows = _flows(x, 0.5 * dt * (d0.qvel + d.qvel), dt * qacc)
    return x.replace(
        s=s.replace(data=d, l_ce=a.l_ce, v_ce=a.v_ce, clutch=cl), flows=flows, energy=energy
    )


def _flows(x: Step, dq: jnp.ndarray, dqvel: jnp.ndarray) -> ledger.Flows:
    """Work of every source over the step: its force as applied (explicit part, plus the implicit
    damping's correction -c dv) times dq = dt (qvel + qvel_new) / 2.

    With the midpoint velocity the work of the applied forces equals the kinetic energy change of
    the semi-implicit Euler step exactly (for the mass matrix of the step), so what the books miss
    is the integrator's treatment of gravity, the bias forces and the configuration's change.
    """
    k, a = x.k, x.a
    dq_leg, dqvel_leg = dq[3:].reshape(2, 3), dqvel[3:].reshape(2, 3)
    dp, dpv = k.jac @ dq, k.jac @ dqvel  # [4, 2] contact-point displacements, velocity changes
    f_pt = x.grf - x.ground_damping * dpv  # ground forces as applied
    stick = x.s.ground.stick
    mtu = muscle.mtu_joint_torques(a.f_se, k.q) * dq_leg[:, jnp.array([2, 0, 0])]
    stops = a.limit - a.limit_damping * dqvel_leg
    pd = a.ankle_pd - (a.damping - a.limit_damping)[:, 2] * dqvel_leg[:, 2]
    ce = -a.f_ce * (a.l_ce - x.s0.l_ce)
    return ledger.Flows(
        mtu=jnp.sum(mtu, axis=0),
        clutch=jnp.sum(-a.f_cl * (dq_leg @ clutch.ARMS.T), axis=0),
        stops=jnp.sum(stops * dq_leg),
        ankle_pd=jnp.sum(pd * dq_leg[:, 2]),
        ground_normal=jnp.sum(f_pt[:, 1] * dp[:, 1]),
        ground_friction=jnp.sum(jnp.where(stick, 0.0, f_pt[:, 0] * dp[:, 0])),
        ground_stiction=jnp.sum(jnp.where(stick, f_pt[:, 0] * dp[:, 0], 0.0)),
        ce_pos=jnp.sum(jnp.maximum(ce, 0.0), axis=0),
        ce_neg=jnp.sum(jnp.minimum(ce, 0.0), axis=0),
        pe=jnp.sum(a.pe_work, axis=0),
        be=jnp.sum(a.be_work, axis=0),
    )


def account(sim: Simulator, x: Step) -> Step:
    """Metrics of the step; a fallen or finished walker keeps its previous state (freezes)."""
    dt, s, new, a, k = sim.cfg.dt, x.s0, x.s, x.a, x.k
    m = s.metrics
    active = ~m.fallen & ~m.done
    hs = x.events[:, 3]
    step_r = hs[0] & (m.last_leg == 1)
    step_l = hs[1] & (m.last_leg == 0)
    steps = m.steps + step_r.astype(m.steps.dtype) + step_l.astype(m.steps.dtype)
    cycles = m.cycles + step_r.astype(m.cycles.dtype)
    strike, q0 = jnp.stack([step_r, step_l]), s.data.qpos[3:].reshape(2, 3)
    thigh = k.hip[2:].reshape(2, 2)[:, 0]  # from the vertical (`start.hip_signals`)
    last_leg = jnp.where(step_r, 0, jnp.where(step_l, 1, m.last_leg))
    work_ce = m.work_ce + jnp.sum(x.flows.ce_pos)
    work_pd = m.work_ankle_pd + dt * jnp.sum(jnp.maximum(a.ankle_pd * k.qd[:, 2], 0.0))
    work_lim = m.work_limits + dt * jnp.sum(jnp.abs(a.limit * k.qd))
    stop, units = _knee_impulses(x)
    t = new.data.time
    xh = new.data.qpos[0]
    done = cycles >= sim.cfg.gait_cycles
    if x.phases is not None:  # the last heel strike at its interpolated time (model.timing)
        back = jnp.where(done & ~m.done, x.phases[0, control.EVENTS.index("HS")], 0.0)
        work_ce = tangent.with_tangent(work_ce, -back * jnp.sum(x.flows.ce_pos))
        xh = tangent.with_tangent(xh, -back * (xh - s.data.qpos[0]))
        t = tangent.with_tangent(t, -back * dt)
    finite = jnp.all(jnp.isfinite(new.data.qpos)) & jnp.all(jnp.isfinite(new.data.qvel))
    finite &= jnp.all(jnp.isfinite(new.l_ce))
    low = new.data.qpos[1] + sim.hip_height < FALL_HIP_FRACTION * sim.hip_height
    fell = ~finite | low | (jnp.abs(new.data.qpos[2]) > FALL_PITCH)
    metrics = m.replace(
        distance=jnp.where(finite, xh - m.x0, m.distance),
        steps=steps,
        cycles=cycles,
        last_leg=last_leg,
        work_ce=work_ce,
        work_ankle_pd=work_pd,
        work_limits=work_lim,
        knee_stop_impulse=m.knee_stop_impulse + dt * stop,
        knee_units_impulse=m.knee_units_impulse + dt * units,
        knee_peak=cycle_peak(m.knee_peak, strike, q0[:, 1], s.data.time, KNEE_PEAK_WINDOW),
        hip_swing=cycle_peak(m.hip_swing, strike, q0[:, 0], s.data.time, HIP_SWING_WINDOW),
        thigh_swing=cycle_peak(m.thigh_swing, strike, thigh, s.data.time, HIP_SWING_WINDOW),
        ledger=ledger.post(m.ledger, x.flows, *x.energy),
        fallen=fell & ~done,
        done=done,
        fall_time=jnp.where(fell & ~done, t, jnp.inf),
        finish_time=jnp.where(done, t, jnp.inf),
    )
    new = jax.tree.map(lambda o, n: jnp.where(active & ~fell, n, o), s, new)
    frozen_metrics = jax.tree.map(lambda o, n: jnp.where(active, n, o), m, metrics)
    return x.replace(s=new.replace(metrics=frozen_metrics, i=s.i + 1))


def _knee_impulses(x: Step) -> tuple[jnp.ndarray, jnp.ndarray]:
    """The stance knee's |stop torque| and sum |unit torque| (N·m), unit torque = -f_cl ARMS[u, 1],
    summed over the legs in stance (vertical ground force > 0)."""
    stance = _leg_grf(x.grf)[:, 1] > 0.0
    units = jnp.sum(jnp.abs(x.a.f_cl * clutch.ARMS[:, 1]), axis=-1)  # ADF's knee arm is 0
    stop = jnp.abs(x.a.limit[:, 1])
    return jnp.sum(jnp.where(stance, stop, 0.0)), jnp.sum(jnp.where(stance, units, 0.0))


KNEE_PEAK_WINDOW = (0.0, STANCE_PEAK_WINDOW / 100.0)  # of the stride, the stance knee's peak
HIP_SWING_WINDOW = (SWING_FROM / 100.0, 1.0)  # of the stride, the swing hip's flexion peak


def cycle_peak(
    k: CyclePeak,
    strike: jnp.ndarray,
    angle: jnp.ndarray,
    t: jnp.ndarray,
    window: tuple[float, float],
) -> CyclePeak:
    """A joint angle's cycle peak after the sample `angle` [2] (rad) at time t (the step's start,
    a trace sample) with counted heel strikes `strike` [2]. Within `window` (fractions of the
    leg's last stride after its strike) the largest angle is the cycle's peak; at the leg's next
    strike its value and its time after the strike, in % of the stride that ends, are counted. A
    leg's first cycle (no stride before it to size the window) is not counted, nor the start."""
    since = t - k.strike
    inside = (since >= window[0] * k.stride) & (since <= window[1] * k.stride)
    higher = inside & (angle > k.angle)
    counted = strike & jnp.isfinite(k.stride) & jnp.isfinite(k.angle)  # a stride: a strike before
    pct = 100.0 * (k.time - k.strike) / jnp.where(counted, since, 1.0)
    first = angle if window[0] == 0.0 else jnp.full_like(angle, -jnp.inf)  # the strike's sample
    return CyclePeak(
        strike=jnp.where(strike, t, k.strike),
        stride=jnp.where(strike, since, k.stride),
        angle=jnp.where(strike, first, jnp.where(higher, angle, k.angle)),
        time=jnp.where(strike | higher, t, k.time),
        value_sum=k.value_sum + jnp.sum(jnp.where(counted, k.angle, 0.0)),
        pct_sum=k.pct_sum + jnp.sum(jnp.where(counted, pct, 0.0)),
        count=k.count + jnp.sum(counted).astype(k.count.dtype),
    )


def _leg_grf(grf: jnp.ndarray) -> jnp.ndarray:
    """Each foot's ground force [2, 2] (F_x, F_y): its heel's and toe's of `grf` [4, 2]."""
    return grf.reshape(2, 2, 2).sum(1)


STAGES = (sense, ground, gait, actuate, integrate, account)


def step(sim: Simulator, s: State, p: Params, mtu: muscle.MTUConstants) -> tuple[State, Out]:
    """Advance one time step: the stages in order, then this step's trace sample.

    `mtu` is `muscle.mtu_constants(p)`, derived once per rollout by its caller.
    """
    x = Step(s0=s, s=s, p=p, mtu=mtu)
    for stage in STAGES:
        with jax.named_scope(stage.__name__):  # names the stage's operations in XLA profiles
            x = stage(sim, x)
    return x.s, output(x)


def output(x: Step) -> Out:
    """The trace sample of a finished step (state at its start, forces during it)."""
    s, a = x.s0, x.a
    return Out(
        qpos=s.data.qpos,
        qvel=s.data.qvel,
        joint_torque=a.torque,
        unit_force=a.unit_force,
        unit_engaged=_in_units_order(a.stim > 0.05, s.clutch.engaged),
        activation=s.act,
        ce_power=muscle.ce_power(a.f_ce, a.v_ce),
        fsm=s.gait.fsm,
        events=x.events,
        grf=_leg_grf(x.grf),
        cop_x=_centre_of_pressure(x.k.pts, x.grf),
        com_x=s.data.subtree_com[1, 0],
        node_residual=a.node_residual,
        hill_residual=a.hill_residual,
        flows=x.flows,
    )


def _centre_of_pressure(pts: jnp.ndarray, grf: jnp.ndarray) -> jnp.ndarray:
    """Each foot's centre of pressure sum(F_y x) / sum(F_y) over its heel and ball [2] (m), from
    the contact points [4, 2] and their forces [4, 2]; NaN where the foot carries no load."""
    fy, px = grf[:, 1].reshape(2, 2), pts[:, 0].reshape(2, 2)
    load = jnp.sum(fy, axis=1)
    return jnp.where(
        load > 0.0, jnp.sum(fy * px, axis=1) / jnp.where(load > 0.0, load, 1.0), jnp.nan
    )


def _in_units_order(muscles: jnp.ndarray, clutches: jnp.ndarray) -> jnp.ndarray:
    """Per-muscle [..., 3] (SOL, HFL, HEX) and per-clutch [..., 6] values -> [..., 9] in UNITS order."""
    return jnp.concatenate(
        [muscles[..., 1:3], clutches[..., :5], muscles[..., :1], clutches[..., 5:]], axis=-1
    )


# ---------------------------------------------------------------------------------------------
# Rollouts


def run(
    sim: Simulator, s: State, p: Params, n_steps: int, remat: bool = False, window: int = 0
) -> State:
    """Advance n_steps (a `lax.scan` without outputs); `remat` checkpoints each step for `jax.grad`.

    `window` > 0 truncates the gradient (truncated backpropagation through time): every `window`
    steps the derivative of the dynamic state (body, muscles, clutches, gait) is cut
    (`stop_gradient`) while the accumulated metrics keep theirs, so `jax.grad` of a metric sums
    each step's contribution's sensitivity to the parameters through at most `window` steps of
    dynamics. The values are unchanged.
    """

    mtu = muscle.mtu_constants(p)

    def body_fn(c: State, _: None) -> tuple[State, None]:
        if window:
            cut = c.i % window == 0
            dynamic = c.replace(metrics=None)  # the metrics are not cut
            dynamic = jax.tree.map(lambda a: jnp.where(cut, jax.lax.stop_gradient(a), a), dynamic)
            c = dynamic.replace(metrics=c.metrics)
        return step(sim, c, p, mtu)[0], None

    fn = jax.checkpoint(body_fn) if remat else body_fn
    return jax.lax.scan(fn, s, None, length=n_steps)[0]


def rollout(
    sim: Simulator,
    p: Params,
    n_steps: int | None = None,
    remat: bool = False,
    window: int = 0,
) -> State:
    """A full rollout from the start state; returns the final state (its metrics)."""
    return run(sim, start.init(sim, p), p, n_steps or sim.cfg.n_steps, remat, window)


def record(
    sim: Simulator,
    p: Params,
    n_steps: int | None = None,
    every: int = 4,
    speed_factor: jnp.ndarray | float = 1.0,
) -> tuple[State, Out]:
    """A rollout that also returns every `every`-th step's signals; events are OR-ed in between."""
    n, mtu = n_steps or sim.cfg.n_steps, muscle.mtu_constants(p)

    def inner(c: State, _: None) -> tuple[State, Out]:
        return step(sim, c, p, mtu)

    def outer(c: State, _: None) -> tuple[State, Out]:
        c, o = jax.lax.scan(inner, c, None, length=every)
        return c, jax.tree.map(lambda x: x[0], o)._replace(events=o.events.any(0))

    return jax.lax.scan(outer, start.init(sim, p, speed_factor), None, length=n // every)
