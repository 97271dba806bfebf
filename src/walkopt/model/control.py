"""Gait events, the ankle/knee/hip state machines, reflexes and PD laws (Endo & Herr II.B, Fig. 2).

Per leg, FSM states are integers [ankle (1..3), knee (1..4), hip (1..2)]. Transitions (paper II.B.3),
applied in this order each step so that events of one step can chain (heel strike and foot flat
often coincide: ankle 3 -> 1 -> 2, Fig. 3 caption):
  ankle 3 -> 1  at HS       (ankle dorsiflexor clutch engages)
  ankle 1 -> 2  at FF       (soleus positive force feedback on, eq. 3)
  ankle 2 -> 3  at TO       (feedback off; low-gain ankle PD to theta_ref,a)
  knee  4 -> 1  at MAXFLEX  (max stance knee flexion; ankle-knee posterior clutch engages). Also at
                             TO if the stance knee never reached a maximum after foot flat, so the
                             swing FSM runs (no clutch engages: the state is left in the same step)
  knee  1 -> 2  at TO       (knee-hip anterior clutch engages)
  knee  2 -> 3  at K48      (knee below 48 deg after max swing flexion; knee-hip posterior and knee
                             flexor clutches engage), and at HS if the swing knee never flexed
  knee  3 -> 4  at MAXEXT   (max swing knee extension; knee extensor clutch engages). Also at HS if
                             the knee is still extending when the foot lands, so the stance knee
                             always has its extensor spring (a robustness choice; the paper's Fig. 3
                             sequence always has MAXEXT first).
  hip   1 -> 2  at MAXEXT   (paper II.B.3; or HS, the Discussion's variant, by config), and at HS in
                             any case, so a leg never lands under thigh control
  hip   2 -> 1  at TO
Hip state 1 runs the thigh PD (eq. 5), state 2 the HAT PD (eq. 4); under `control.hip: reflex`,
state 1 runs the swing reflexes and state 2 the HAT PD gated by leg load
(`reflex_hip_stimulation`).

Gait events (bool per leg), thresholds. The knee events are the ones the knee FSM waits for, so
they are read in its state (a knee velocity sign change elsewhere is not "max stance flexion"):
  HS      leg load (heel + ball vertical force) rises above 1 % of body weight while in swing
  TO      leg load below 0.1 % BW for 10 ms in a row while in stance, after at least 0.1 s of
          stance (a foot that chatters on the ground does not take off)
  FF      in stance, heel and ball both loaded (> 0.1 % BW each), once per stance
  MAXFLEX knee state 4, in stance, after foot flat: knee velocity changes sign from + (flexing) to
          <= 0. Waiting for foot flat (the paper's Fig. 3 order HS, FF, max flexion) skips the
          reversal of the impact transient 15-20 ms after heel strike, when the knee has flexed by
          ~1 deg of its ~6 deg of loading-response flexion; the ankle-knee posterior clutch then
          latches at the true maximum
  K48     knee state 2, in swing, after the swing knee's maximum flexion (its velocity changed sign
          from + to <= 0 since toe off): knee angle below 48 deg (if the swing knee never flexes
          past 48 deg this fires at its maximum flexion)
  MAXEXT  knee state 3, in swing: knee velocity changes sign from - (extending) to >= 0
"""

from __future__ import annotations

import dataclasses
import functools
import math
import operator
from typing import NamedTuple

import jax.numpy as jnp
from flax import struct

from walkopt.model.muscle import S_MIN, MTUConstants
from walkopt.model.params import Params
from walkopt.model.simconfig import SimConfig
from walkopt.model.tangent import with_tangent
from walkopt.model.vocab import EVENTS

HS_LOAD = 0.01  # BW, heel-strike threshold on leg load
OFF_LOAD = 0.001  # BW, toe-off / point-loaded threshold
MIN_STANCE_S = 0.1  # s, a stance shorter than this does not end (contact chatter at landing)
TO_UNLOADED_S = 0.01  # s, the leg must stay unloaded this long for a toe off
KNEE_48 = math.radians(48.0)
S_MAX = 1.0


@dataclasses.dataclass(frozen=True)
class ControlConstants:
    """Controller constants that are not optimized (literature, Geyer & Herr 2010)."""

    s0: float = 0.01  # pre-stimulation of all muscles (GH2010 S0_SOL)
    delay_ap: float = 0.020  # s, soleus force feedback delay (GH2010 LongDelay)
    delay_hip: float = 0.005  # s, hip PD delay (GH2010 ShortDelay)
    kp_ankle: float = (
        20.0  # N*m/rad, low-gain swing ankle PD (hand choice: ~1/40 of stance stiffness)
    )
    kd_ankle: float = 1.0  # N*m*s/rad, swing ankle PD (damping ratio ~0.8 with the foot's inertia)


@struct.dataclass
class GaitState:
    """Event-detector memory and the three FSMs of each leg."""

    fsm: jnp.ndarray  # int [2, 3]: ankle, knee, hip
    stance: jnp.ndarray  # bool [2]
    flat: jnp.ndarray  # bool [2], foot flat already seen in this stance
    stance_time: jnp.ndarray  # float [2], s since heel strike
    unloaded_time: jnp.ndarray  # float [2], s the leg has been unloaded (< 0.1 % BW)
    knee_vel: jnp.ndarray  # float [2], knee velocity of the previous step (rad/s)
    flexed: jnp.ndarray  # bool [2], the swing knee passed its maximum flexion since toe off


class LegSignals(NamedTuple):
    """This step's signals of each leg that the gait events are read from."""

    load: jnp.ndarray  # [2, 2] heel and ball loads (N)
    knee: jnp.ndarray  # [2] knee angle (rad)
    knee_vel: jnp.ndarray  # [2] knee velocity (rad/s)


def detect_events(cfg: SimConfig, g: GaitState, sig: LegSignals) -> jnp.ndarray:
    """Gait events [2, 6] in EVENTS order from this step's signals and the detector's memory."""
    load, knee, knee_vel, bw = sig.load, sig.knee, sig.knee_vel, cfg.bw
    leg_load = load.sum(-1)
    hs = ~g.stance & (leg_load > HS_LOAD * bw)
    unloaded = leg_load < OFF_LOAD * bw
    to = g.stance & unloaded & (g.unloaded_time >= TO_UNLOADED_S) & (g.stance_time >= MIN_STANCE_S)
    stance = (g.stance | hs) & ~to
    knee_state = g.fsm[..., 1]
    ff = stance & ~g.flat & jnp.all(load > OFF_LOAD * bw, axis=-1)
    maxflex = (knee_state == 4) & stance & g.flat & (g.knee_vel > 0.0) & (knee_vel <= 0.0)
    k48 = (knee_state == 2) & ~stance & _swing_max_flexion(g, knee_vel) & (knee < KNEE_48)
    maxext = (knee_state == 3) & ~stance & (g.knee_vel < 0.0) & (knee_vel >= 0.0)
    return jnp.stack([to, k48, maxext, hs, ff, maxflex], axis=-1)


def _swing_max_flexion(g: GaitState, knee_vel: jnp.ndarray) -> jnp.ndarray:
    """The swing knee has reached (now or earlier since toe off) its maximum flexion."""
    return g.flexed | ((g.knee_vel > 0.0) & (knee_vel <= 0.0))


def _go(
    state: jnp.ndarray,
    src: int,
    dst: int,
    events: tuple[jnp.ndarray, ...],
    phases: tuple[jnp.ndarray, ...] | None,
    carried: tuple[jnp.ndarray, jnp.ndarray] | None,
) -> tuple[jnp.ndarray, tuple[jnp.ndarray, jnp.ndarray] | None]:
    """One FSM transition src -> dst on any of `events`; with `phases` (their `model.timing`
    carriers) the first fired event's carrier is added to `carried` = (entered, left) [..., 5] at
    dst and src."""
    fire = (state == src) & functools.reduce(operator.or_, events)
    if carried is not None:
        phase = phases[-1]
        for event, p in zip(events[-2::-1], phases[-2::-1], strict=True):
            phase = jnp.where(event, p, phase)
        d = jnp.where(fire, phase, 0.0)
        carried = (carried[0].at[..., dst].add(d), carried[1].at[..., src].add(d))
    return jnp.where(fire, dst, state), carried


@struct.dataclass
class Switching:
    """`model.timing` carriers of one step's FSM transitions per leg, FSM and state [2, 3, 5] (the
    state's number indexes the last axis): `entered` sums the transitions into a state, `weight`
    is entered minus left, the correction to the state's 0/1 indicator."""

    entered: jnp.ndarray
    weight: jnp.ndarray


def update_fsm(
    cfg: SimConfig,
    g: GaitState,
    ev: jnp.ndarray,
    sig: LegSignals,
    phases: jnp.ndarray | None = None,
) -> tuple[GaitState, jnp.ndarray, Switching | None]:
    """Apply the transitions of the module docstring; returns the new state, the FSM [2, 3] before
    and, given the events' carriers `phases` [2, 6] (`model.timing`), the transitions' carriers.

    The loads and the knee velocity of `sig` become the detector's memory.
    """
    n = len(EVENTS)
    on = dict(zip(EVENTS, (ev[..., i] for i in range(n)), strict=True))
    ph = (
        None
        if phases is None
        else dict(zip(EVENTS, (phases[..., i] for i in range(n)), strict=True))
    )

    def fsm(state: jnp.ndarray, *moves: tuple) -> tuple[jnp.ndarray, Switching | None]:
        zero = jnp.zeros((*state.shape, 5), jnp.result_type(float))
        carried = None if ph is None else (zero, zero)
        for src, dst, names in moves:
            phs = None if ph is None else tuple(ph[e] for e in names)
            state, carried = _go(state, src, dst, tuple(on[e] for e in names), phs, carried)
        return state, carried

    hip_on = ("HS",) if cfg.hip_switch_on_hs else ("HS", "MAXEXT")
    a, ca = fsm(g.fsm[..., 0], (3, 1, ("HS",)), (1, 2, ("FF",)), (2, 3, ("TO",)))
    k, ck = fsm(
        g.fsm[..., 1],
        (4, 1, ("MAXFLEX", "TO")),
        (1, 2, ("TO",)),
        (2, 3, ("K48", "HS")),
        (3, 4, ("MAXEXT", "HS")),
    )
    h, ch = fsm(g.fsm[..., 2], (1, 2, hip_on), (2, 1, ("TO",)))
    switching = None
    if ph is not None:
        entered, left = (jnp.stack([c[i] for c in (ca, ck, ch)], axis=-2) for i in range(2))
        switching = Switching(entered=entered, weight=entered - left)
    to, hs, ff = on["TO"], on["HS"], on["FF"]
    stance = (g.stance | hs) & ~to
    swing = ~stance & ~to
    new = g.replace(
        flexed=swing & _swing_max_flexion(g, sig.knee_vel),
        fsm=jnp.stack([a, k, h], axis=-1),
        stance=stance,
        flat=stance & (g.flat | ff),
        stance_time=jnp.where(stance & ~hs, g.stance_time + cfg.dt, 0.0),
        knee_vel=sig.knee_vel,
        unloaded_time=jnp.where(
            sig.load.sum(-1) < OFF_LOAD * cfg.bw, g.unloaded_time + cfg.dt, 0.0
        ),
    )
    return new, g.fsm, switching


CLUTCH_ENTRIES = ((1, 2), (1, 3), (1, 4), (1, 3), (1, 1), (0, 1))
"""(FSM, state) whose entry engages each clutch, in clutch order (KHA, KHP, KEX, KFL, AKP, ADF):
KHA on knee state 2, KHP and KFL on knee 3, KEX on knee 4, AKP on knee 1, ADF on ankle 1."""


def clutch_engage(before: jnp.ndarray, after: jnp.ndarray) -> jnp.ndarray:
    """Clutch engage events [2, 6] in clutch order from FSM entries (`CLUTCH_ENTRIES`)."""
    return jnp.stack(
        [(after[..., j] == s) & (before[..., j] != s) for j, s in CLUTCH_ENTRIES], axis=-1
    )


def clutch_entry_phases(sw: Switching) -> jnp.ndarray:
    """The `model.timing` carriers [2, 6] of the entries that engage each clutch."""
    return jnp.stack([sw.entered[..., j, s] for j, s in CLUTCH_ENTRIES], axis=-1)


def soleus_stimulation(
    ankle_state: jnp.ndarray,
    f_sol_delayed: jnp.ndarray,
    g_ap: jnp.ndarray,
    cc: ControlConstants,
    weight: jnp.ndarray | None = None,
) -> jnp.ndarray:
    """Paper eq. 3: S = S0 + G F_SOL(t - 20 ms) in ankle state 2 (FF to TO), else S0.

    `weight`: the `Switching.weight` carrier of ankle state 2 (`model.timing`), if any."""
    feedback = g_ap * f_sol_delayed
    s = jnp.where(ankle_state == 2, cc.s0 + feedback, cc.s0)
    if weight is not None:
        s = with_tangent(s, weight * feedback)
    return jnp.clip(s, S_MIN, S_MAX)


def hat_pd(hat: jnp.ndarray, p: Params) -> jnp.ndarray:
    """Paper eq. 4's u = k_p,H (theta_H - theta_H,ref) + k_d,H theta_H_dot of the delayed HAT
    (pitch, rate)."""
    return p.kp_h * (hat[0] - p.theta_h_ref) + p.kd_h * hat[1]


def hip_stimulation(
    hip_state: jnp.ndarray,
    hat: jnp.ndarray,
    thigh: jnp.ndarray,
    p: Params,
    cc: ControlConstants,
    weight: jnp.ndarray | None = None,
) -> tuple[jnp.ndarray, jnp.ndarray]:
    """Paper eq. 4-5 -> (S_HFL, S_HEX) per leg.

    hat = delayed (pitch, pitch rate) of the HAT, forward lean +; thigh = delayed (angle, rate) [2, 2]
    of each thigh w.r.t. the vertical, forward +; the gains and references are p's kp_h, kd_h,
    theta_h_ref (HAT) and kp_t, kd_t, theta_t_ref (thigh). u = k_p (theta - theta_ref) +
    k_d theta_dot: u > 0 (leaning/swung too far forward) stimulates the extensor, u < 0 the flexor.
    `weight`: the `Switching.weight` carrier of hip state 2 (`model.timing`), if any.
    """
    u_hat = hat_pd(hat, p)
    u_thigh = p.kp_t * (thigh[..., 0] - p.theta_t_ref) + p.kd_t * thigh[..., 1]
    u = jnp.where(hip_state == 2, u_hat, u_thigh)
    if weight is not None:
        u = with_tangent(u, weight * (u_hat - u_thigh))
    return jnp.clip(cc.s0 - u, S_MIN, S_MAX), jnp.clip(cc.s0 + u, S_MIN, S_MAX)


@struct.dataclass
class ReflexState:
    """The reflex hip controller's memory (`control.hip: reflex`)."""

    delay: Delay  # [n, 2, 2] per leg: HFL fibre length (l_opt), HEX fibre force (F_max)
    lean_to: jnp.ndarray  # [2] the delayed HAT pitch at each leg's last toe off (rad)


def reflex_signals(c: MTUConstants, l_ce: jnp.ndarray, f_fibre: jnp.ndarray) -> jnp.ndarray:
    """The reflex hip controller's muscle signals [2, 2] from the fibre lengths and forces [2, 3]:
    HFL fibre length (l_opt), HEX fibre force (F_max)."""
    return jnp.stack([l_ce[:, 1] / c.l_opt[1], f_fibre[:, 2] / c.f_max[2]], axis=-1)


def reflex_hip_stimulation(
    hip_state: jnp.ndarray,
    hat: jnp.ndarray,
    load: jnp.ndarray,
    muscles: jnp.ndarray,
    lean_to: jnp.ndarray,
    p: Params,
    cc: ControlConstants,
    weight: jnp.ndarray | None = None,
) -> tuple[jnp.ndarray, jnp.ndarray]:
    """Reflex hip control after Geyer & Herr 2010 (docs/model.md) -> (S_HFL, S_HEX) per leg.

    Hip state 2 (stance): eq. 4's HAT PD u scaled by the leg's load, g = min(1, F_leg / BW)
    (`load`, [2]): S_HEX = S0 + g u, S_HFL = S0 - g u. Hip state 1 (swing):
    S_HFL = S0 + k_lean (theta_TO - theta_h_ref) + g_hfl (l_HFL / l_opt - l_off_hfl)^+ and
    S_HEX = S0 + g_hex F_HEX / F_max, with `muscles` [2, 2] the delayed HFL fibre length in l_opt
    and HEX fibre force in F_max, and theta_TO = `lean_to`. `weight`: the `Switching.weight`
    carrier of hip state 2 (`model.timing`), if any.
    """
    u = hat_pd(hat, p) * jnp.minimum(load, 1.0)
    stretch = jnp.maximum(muscles[:, 0] - p.l_off_hfl, 0.0)
    swing_hfl = cc.s0 + p.k_lean * (lean_to - p.theta_h_ref) + p.g_hfl * stretch
    swing_hex = cc.s0 + p.g_hex * muscles[:, 1]
    stance = hip_state == 2
    out = []
    for on, off in ((cc.s0 - u, swing_hfl), (cc.s0 + u, swing_hex)):
        s = jnp.where(stance, on, off)
        if weight is not None:
            s = with_tangent(s, weight * (on - off))
        out.append(jnp.clip(s, S_MIN, S_MAX))
    return out[0], out[1]


def ankle_pd(
    ankle_state: jnp.ndarray,
    q: jnp.ndarray,
    qd: jnp.ndarray,
    ref: jnp.ndarray,
    cc: ControlConstants,
    weight: jnp.ndarray | None = None,
) -> tuple[jnp.ndarray, jnp.ndarray]:
    """Low-gain swing ankle PD (paper II.B.1), active in ankle state 3 only: its torque (N*m,
    dorsiflexion +) and its damping kd (N*m*s/rad, which the step integrates implicitly).

    `weight`: the `Switching.weight` carrier of ankle state 3 (`model.timing`), if any."""
    on = ankle_state == 3
    pd = cc.kp_ankle * (ref - q) - cc.kd_ankle * qd
    tau, damping = jnp.where(on, pd, 0.0), jnp.where(on, cc.kd_ankle, 0.0)
    if weight is not None:
        tau = with_tangent(tau, weight * pd)
        damping = with_tangent(damping, weight * cc.kd_ankle)
    return tau, damping


@struct.dataclass
class Delay:
    """A ring buffer delaying a signal by its length times the time step."""

    buf: jnp.ndarray  # [n, ...]


def delay_init(x: jnp.ndarray, seconds: float, dt: float) -> Delay:
    """A buffer of round(seconds / dt) copies of x (at least 1)."""
    n = max(1, round(seconds / dt))
    return Delay(buf=jnp.broadcast_to(x, (n, *jnp.shape(x))).astype(jnp.result_type(x, float)))


def delay_push(d: Delay, x: jnp.ndarray, i: jnp.ndarray) -> tuple[Delay, jnp.ndarray]:
    """Read the value written n steps ago at step i, then store x in its slot."""
    slot = i % d.buf.shape[0]
    return Delay(buf=d.buf.at[slot].set(x)), d.buf[slot]
