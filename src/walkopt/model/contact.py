"""Ground contact of the heel and ball points (Endo & Herr eq. 8-9; Geyer & Herr 2010) and soft joint limits.

Vertical force (paper eq. 8, Geyer & Herr 2010 appendix):
    F_y = max(0, k_y * pen * (1 - v_y / v_max)),  pen = max(0, -z) >= 0, v_y the upward velocity,
so a sinking point is pushed harder and a rising one relaxes; k_y = BW / 0.01 m, v_max = 0.03 m/s.
Horizontal force (paper eq. 9): kinetic friction mu_slide * F_y opposing the sliding velocity; once the
point slows below v_lim = 0.01 m/s it sticks to an anchor latched at that instant,
    F_x = -k_x * dx * (1 + sgn(dx) * v_x / v_max_x),  dx = x - x_anchor,  k_x = BW / 0.1 m,
and returns to sliding when |F_x| exceeds mu_stick * F_y. Constants: data/geyer_herr_2010_parameters.csv
rows "ground". The stick flag and anchor are state; a point off the ground always slides.
"""

from __future__ import annotations

import dataclasses
import math

import jax.numpy as jnp
from flax import struct

from walkopt.model.vocab import DEFAULT_KNEE_STOP_DEG, DEFAULT_STOP_STIFFNESS
from walkopt.model.vocab import GRAVITY as G


@dataclasses.dataclass(frozen=True)
class GroundParams:
    """Ground-contact constants (Geyer & Herr 2010, BodyMechParams.m lines 269-295)."""

    k_y: float  # N/m, vertical stiffness = BW / 0.01 m
    k_x: float  # N/m, stiction stiffness = BW / 0.1 m
    v_max_y: float = 0.03  # m/s, vertical relaxation speed
    v_max_x: float = 0.03  # m/s, horizontal stiction relaxation speed
    mu_slide: float = 0.8
    mu_stick: float = 0.9
    v_lim: float = 0.01  # m/s, slide -> stick speed


def ground_params(mass: float) -> GroundParams:
    """Geyer & Herr 2010 ground constants scaled to the body weight of `mass` kg."""
    bw = mass * G
    return GroundParams(k_y=bw / 0.01, k_x=bw / 0.1)


@struct.dataclass
class ContactState:
    """Per contact point: whether it sticks, and the x position of its stick anchor (m)."""

    stick: jnp.ndarray  # bool [..., n_points]
    anchor: jnp.ndarray  # float [..., n_points]


def init_contact(x: jnp.ndarray) -> ContactState:
    """All points sliding, anchors at the current x."""
    return ContactState(stick=jnp.zeros(x.shape, bool), anchor=x)


def vertical_force(z: jnp.ndarray, vz: jnp.ndarray, gp: GroundParams) -> jnp.ndarray:
    """Paper eq. 8: F_y = max(0, k_y pen (1 - v_z / v_max)) while penetrating (N)."""
    pen = jnp.maximum(-z, 0.0)
    return jnp.maximum(gp.k_y * pen * (1.0 - vz / gp.v_max_y), 0.0)


def stiction_force(dx: jnp.ndarray, vx: jnp.ndarray, gp: GroundParams) -> jnp.ndarray:
    """Geyer & Herr 2010 stiction spring-damper to the anchor: -k_x dx (1 + sgn(dx) v_x / v_max) (N)."""
    return -gp.k_x * dx * (1.0 + jnp.sign(dx) * vx / gp.v_max_x)


def ground_forces(
    state: ContactState, pos: jnp.ndarray, vel: jnp.ndarray, gp: GroundParams
) -> tuple[jnp.ndarray, jnp.ndarray, ContactState]:
    """Ground reaction (F_x, F_y) of each point from its position/velocity (..., n, 2) as (x, z).

    Transitions are evaluated before the forces: a sliding point on the ground that is slower than
    v_lim sticks (anchor latched at its x); a sticking point whose stiction force exceeds
    mu_stick F_y slides again; a point off the ground slides. The sliding direction uses
    clip(v_x / v_lim, -1, 1), which equals sgn(v_x) whenever the point actually slides (|v_x| >= v_lim).
    """
    x, z = pos[..., 0], pos[..., 1]
    vx, vz = vel[..., 0], vel[..., 1]
    fy = vertical_force(z, vz, gp)
    on_ground = fy > 0.0
    start = on_ground & ~state.stick & (jnp.abs(vx) < gp.v_lim)
    anchor = jnp.where(start, x, state.anchor)
    fx_stick = stiction_force(x - anchor, vx, gp)
    stick = on_ground & (state.stick | start) & (jnp.abs(fx_stick) <= gp.mu_stick * fy)
    fx_slide = -gp.mu_slide * fy * jnp.clip(vx / gp.v_lim, -1.0, 1.0)
    fx = jnp.where(stick, fx_stick, fx_slide)
    return fx, fy, ContactState(stick=stick, anchor=jnp.where(stick, anchor, x))


def contact_damping(
    state: ContactState, pos: jnp.ndarray, vel: jnp.ndarray, fy: jnp.ndarray, gp: GroundParams
) -> tuple[jnp.ndarray, jnp.ndarray]:
    """Damping -dF_x/dv_x, -dF_y/dv_y (N*s/m, >= 0) of each point, for implicit integration.

    Vertical: k_y pen / v_max_y where the ground pushes. Horizontal: the stiction damper of a
    stuck point, and for a sliding point the friction written as a damper, F_x = -c v_x with
    c = mu_slide F_y / max(|v_x|, v_lim) (the same force as `ground_forces` at the step's start).
    Integrated implicitly, kinetic friction then never reverses a point's velocity within a step
    (explicitly, an impact's friction impulse mu F_y dt can exceed the foot's momentum and do
    positive work).
    """
    x, z = pos[..., 0], pos[..., 1]
    pen = jnp.maximum(-z, 0.0)
    pushing = fy > 0.0
    c_y = jnp.where(pushing, gp.k_y * pen / gp.v_max_y, 0.0)
    c_stick = gp.k_x * jnp.abs(x - state.anchor) / gp.v_max_x
    c_slide = gp.mu_slide * fy / jnp.maximum(jnp.abs(vel[..., 0]), gp.v_lim)
    c_x = jnp.where(state.stick, c_stick, jnp.where(pushing, c_slide, 0.0))
    return c_x, c_y


def _lower(knee_stop_deg: float) -> tuple[float, float, float]:
    """Lower ends [hip, knee, ankle] (rad): hip -50 deg, knee `knee_stop_deg`, ankle -40 deg."""
    return tuple(math.radians(a) for a in (-50.0, knee_stop_deg, -40.0))


def _per_rad(nm_per_deg: float) -> float:
    """A stiffness in N*m/deg as N*m/rad."""
    return nm_per_deg * 180.0 / math.pi


@dataclasses.dataclass(frozen=True)
class JointLimits:
    """Joint stops as one-sided spring-dampers (the Geyer & Herr 2010 form), stiff enough to be
    structure rather than support.

    tau = k d (1 - d_dot / w_max), clipped so the stop never pulls, with d >= 0 the excursion into
    the stop. Ranges per joint [hip, knee, ankle] in rad, flexion/dorsiflexion positive: hip
    -50..120 deg, knee 5..150 deg (the hyperextension stop at 5 deg of flexion, Geyer & Herr 2010;
    `simulation.knee_stop_deg` moves it), ankle -40..25 deg. Stiffness: Geyer & Herr's
    0.3 N*m/deg lets body weight sink a stance knee 10-20 deg into its stop, where the stop's
    damping (w_max = 1 deg/s) then carries the leg like a viscous brake. Here k = 40 N*m/deg
    (2292 N*m/rad; `simulation.stop_stiffness_nm_per_deg` sets it): a hyperextending moment of
    body weight at 10 cm in front of the knee (80 N*m) holds it 2 deg beyond the stop.
    w_max = 1 rad/s: the damping equals the spring at 1 rad/s into the stop, and is zero wherever
    the stop does not push (so it never brakes a joint leaving its stop). Hand choices, stated in
    docs/model.md.
    """

    lower: tuple[float, float, float] = _lower(DEFAULT_KNEE_STOP_DEG)
    upper: tuple[float, float, float] = tuple(math.radians(a) for a in (120.0, 150.0, 25.0))
    k: float = _per_rad(DEFAULT_STOP_STIFFNESS)  # N*m/rad
    w_max: float = 1.0  # rad/s


def joint_limits(knee_stop_deg: float, stiffness_nm_per_deg: float) -> JointLimits:
    """The stops with the knee's hyperextension stop at `knee_stop_deg` and stiffness in N*m/deg."""
    return JointLimits(lower=_lower(knee_stop_deg), k=_per_rad(stiffness_nm_per_deg))


def limit_torques(
    q: jnp.ndarray, qd: jnp.ndarray, lim: JointLimits
) -> tuple[jnp.ndarray, jnp.ndarray]:
    """Stop torques and their damping -dtau/dqd (zero where the stop does not push), (..., 3)."""
    lo, hi = jnp.asarray(lim.lower), jnp.asarray(lim.upper)
    below = jnp.maximum(lo - q, 0.0)  # excursion below the range: pushes +
    above = jnp.maximum(q - hi, 0.0)  # excursion above the range: pushes -
    tau_lo = jnp.maximum(lim.k * below * (1.0 - qd / lim.w_max), 0.0)
    tau_hi = jnp.maximum(lim.k * above * (1.0 + qd / lim.w_max), 0.0)
    damping = jnp.where(tau_lo > 0.0, lim.k * below / lim.w_max, 0.0) + jnp.where(
        tau_hi > 0.0, lim.k * above / lim.w_max, 0.0
    )
    return tau_lo - tau_hi, damping
