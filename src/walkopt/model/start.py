"""The start of a rollout: right heel strike with Winter's pose and rates, muscles in equilibrium.

Right heel strike with Winter's angles at 0 % (right) and 50 % (left), rates from their derivative
at a 1.22 s stride, 1.27 m/s forward; the HAT pitch is chosen so that the right heel and the left
ball touch the ground together (double support at heel strike). Fibre lengths start where tendon
force equals isometric fibre force at the pre-stimulation.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from walkopt.model import clutch, contact, control, kinematics, ledger, muscle, reference, timing
from walkopt.model.body import mjx
from walkopt.model.kinematics import Geometry
from walkopt.model.params import Params
from walkopt.model.state import CyclePeak, Metrics, Simulator, State

START_SPEED = 1.27  # m/s, initial forward speed (paper: the human participant's COM speed)
START_STRIDE_S = 1.22  # s, stride time used to turn Winter's % cycle derivatives into rad/s


def _winter(pct: float) -> tuple[np.ndarray, np.ndarray]:
    """Winter's hip/knee/ankle angles (rad) and rates (rad/s) at `pct` % of the gait cycle."""
    ref = reference.winter_angles()
    grid = reference.PCT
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
        return qpos, np.asarray(kinematics.site_positions(geo, jnp.asarray(qpos)))

    lo, hi = -0.3, 0.3  # heel_r above toe_l at lo, below at hi (leaning rotates the legs back)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        pts = pose(mid)[1]
        lo, hi = (mid, hi) if pts[0, 1] > pts[3, 1] else (lo, mid)
    qpos, pts = pose(0.5 * (lo + hi))
    qpos[1] = -min(pts[0, 1], pts[3, 1])
    return qpos, qvel


def equilibrium_l_ce(c: muscle.MTUConstants, q: jnp.ndarray, act: jnp.ndarray) -> jnp.ndarray:
    """Fibre lengths [2, 3] where tendon force equals isometric fibre force (bisection + Newton)."""
    l_mtu = muscle.mtu_lengths(q, c.l_opt)

    def residual(l_ce: jnp.ndarray) -> jnp.ndarray:
        f_t = muscle.f_se(l_mtu - l_ce - c.l_slack, c.k_se)
        f_iso = act * c.f_max * muscle.f_l(l_ce, c.l_opt) + muscle.f_pe(l_ce, c.l_opt, c.f_max)
        return f_t - f_iso + muscle.f_be(l_ce, c.l_opt, c.f_max)

    def bisect(_: int, lohi: tuple[jnp.ndarray, jnp.ndarray]) -> tuple[jnp.ndarray, jnp.ndarray]:
        lo, hi = lohi
        mid = 0.5 * (lo + hi)
        pos = residual(mid) > 0.0  # tendon pulls harder than the fibre: fibre must be longer
        return jnp.where(pos, mid, lo), jnp.where(pos, hi, mid)

    lo, hi = jax.lax.fori_loop(
        0,
        40,
        bisect,
        (jnp.broadcast_to(0.3 * c.l_opt, (2, 3)), jnp.broadcast_to(2.0 * c.l_opt, (2, 3))),
    )
    # one Newton step from the (non-differentiable) bisection gives the implicit-function gradient
    l_b = jax.lax.stop_gradient(0.5 * (lo + hi))
    r, dr = jax.jvp(residual, (l_b,), (jnp.ones_like(l_b),))
    return l_b - r / jnp.where(dr == 0.0, 1.0, dr)


def hip_signals(qpos: jnp.ndarray, qvel: jnp.ndarray) -> jnp.ndarray:
    """The hip controllers' body-frame signals [6]: HAT pitch and rate, each thigh's angle and rate.

    Thigh angles are from the vertical, forward + (hip angle - HAT pitch).
    """
    q, qd = qpos[3:].reshape(2, 3), qvel[3:].reshape(2, 3)
    thigh = jnp.stack([q[:, 0] - qpos[2], qd[:, 0] - qvel[2]], axis=-1)
    return jnp.concatenate([jnp.stack([qpos[2], qvel[2]]), thigh.reshape(-1)])


def init(sim: Simulator, p: Params, speed_factor: jnp.ndarray | float = 1.0) -> State:
    """The start state for physical parameters p: right heel strike, left leg in pre-swing.

    speed_factor scales all start velocities (1.0: the human data at 1.27 m/s).
    """
    d = mjx.make_data(sim.mx)
    qvel = jnp.asarray(sim.qd0, d.qvel.dtype) * speed_factor
    d = d.replace(qpos=jnp.asarray(sim.q0, d.qpos.dtype), qvel=qvel)
    d = mjx.forward(sim.mx, d)
    q = d.qpos[3:].reshape(2, 3)
    act, c = jnp.full((2, 3), sim.cc.s0), muscle.mtu_constants(p)
    l_ce = equilibrium_l_ce(c, q, act)
    # right leg just struck (ankle 1, knee 4, hip 2); left leg in pre-swing (ankle 2, knee 1, hip 2)
    fsm = jnp.array([[1, 4, 2], [2, 1, 2]], jnp.int32)
    engaged = jnp.array([[0, 0, 1, 0, 0, 1], [0, 0, 0, 0, 1, 0]], bool)  # KEX+ADF right; AKP left
    cl = clutch.init_state(clutch.unit_lengths(q, l_ce[:, 0]), engaged)
    _, f_fibre, _ = muscle.tendon_forces(c, l_ce, q, cl)
    pts = kinematics.site_positions(sim.geo, d.qpos)
    return State(
        data=d,
        ground=contact.init_contact(pts[:, 0]),
        gait=_start_gait(fsm, d),
        # the start counts as fully loaded: no event at the first step carries a timing
        timing=timing.init(jnp.full((2, 2), sim.bw, d.qpos.dtype), q[:, 1])
        if sim.cfg.event_timing
        else None,
        clutch=cl,
        l_ce=l_ce,
        v_ce=jnp.zeros_like(l_ce),  # the start is isometric (`equilibrium_l_ce`)
        act=act,
        delay_ap=control.delay_init(f_fibre[:, 0], sim.cc.delay_ap, sim.cfg.dt),
        delay_hip=control.delay_init(hip_signals(d.qpos, d.qvel), sim.cc.delay_hip, sim.cfg.dt),
        reflex=_start_reflex(sim, d, c, l_ce, f_fibre) if sim.cfg.hip_control == "reflex" else None,
        metrics=_start_metrics(sim, d, l_ce, cl, c),
        i=jnp.int32(0),
    )


def _start_reflex(
    sim: Simulator, d: mjx.Data, c: muscle.MTUConstants, l_ce: jnp.ndarray, f_fibre: jnp.ndarray
) -> control.ReflexState:
    """The reflex hip controller's memory at the start: its signals as they are, the HAT pitch as
    the lean at the last toe off."""
    return control.ReflexState(
        delay=control.delay_init(
            control.reflex_signals(c, l_ce, f_fibre), sim.cc.delay_hip, sim.cfg.dt
        ),
        lean_to=jnp.full(2, d.qpos[2]),
    )


def _start_gait(fsm: jnp.ndarray, d: mjx.Data) -> control.GaitState:
    """The gait state at the start: both feet in stance, the left one flat."""
    return control.GaitState(
        fsm=fsm,
        stance=jnp.array([True, True]),
        flat=jnp.array([False, True]),
        stance_time=jnp.zeros(2),
        unloaded_time=jnp.zeros(2),
        knee_vel=d.qvel[3:].reshape(2, 3)[:, 1],
        flexed=jnp.zeros(2, bool),
    )


def _start_metrics(
    sim: Simulator, d: mjx.Data, l_ce: jnp.ndarray, cl: clutch.ClutchState, c: muscle.MTUConstants
) -> Metrics:
    """The metrics at the start: nothing walked or done yet, the energy ledger at its start."""
    q, zero = d.qpos[3:].reshape(2, 3), jnp.zeros((), d.qpos.dtype)
    return Metrics(
        x0=d.qpos[0],
        distance=zero,
        steps=jnp.int32(0),
        cycles=jnp.int32(0),
        last_leg=jnp.int32(0),
        work_ce=zero,
        work_ankle_pd=zero,
        work_limits=zero,
        knee_stop_impulse=zero,
        knee_units_impulse=zero,
        knee_peak=start_peak(zero),
        hip_swing=start_peak(zero),
        thigh_swing=start_peak(zero),
        ledger=ledger.init(
            ledger.body_energy(d.qvel, mjx.full_m(sim.mx, d), sim.total_mass, d.subtree_com[1, 2]),
            muscle.tendon_energy(c, l_ce, q),
            clutch.spring_energy(cl, clutch.unit_lengths(q, l_ce[:, 0]), c.k_clutch),
        ),
        fallen=jnp.array(False),
        done=jnp.array(False),
        fall_time=zero + jnp.inf,
        finish_time=zero + jnp.inf,
    )


def start_peak(zero: jnp.ndarray) -> CyclePeak:
    """A cycle peak before any heel strike: nothing counted (the start is half a cycle)."""
    nan = jnp.full(2, jnp.nan, zero.dtype)
    return CyclePeak(nan, nan, nan - jnp.inf, jnp.zeros(2, zero.dtype), zero, zero, jnp.int32(0))
