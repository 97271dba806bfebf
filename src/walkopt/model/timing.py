"""Event timing for the gradient: zero-valued carriers of where in its step each gait event fell.

The rollout switches its state machines, clutch latches and the cost's last heel strike at whole
time steps, so `jax.grad` of a rollout sees none of the parameters' effect on *when* an event
happens (the pathwise gradient of a hybrid system without its jump terms). With
`SimConfig.event_timing` on, every event also yields a carrier phi (`tangent.crossing`), a number
whose value is exactly 0 and whose derivative is that of the fraction of the step by which the
event, linearly interpolated between the two samples of its threshold signal, preceded the later
sample: for a signal s that crosses 0 upwards between samples s_prev < 0 <= s,

    d phi = ds / (s - s_prev),

the event time's first-order sensitivity -ds / s_dot in steps (the jump terms of hybrid-system
sensitivity analysis, e.g. Hiskens & Pai 2000, with the crossing interpolated within the step).
Each consequence of an event then takes phi times its jump as a derivative only
(`tangent.with_tangent`): a controller output switching from u_a to u_b gets phi (u_b - u_a), a
clutch latching its rest at length L gets -phi dL (dL the length's change over a step), the
cost's last heel strike takes phi of the last step's work, distance and time off. The rollout is
bit for bit unchanged, so its values, the energy books and every metric are the model's own; only
derivatives change. Signals (per leg, `control` thresholds):

  HS       leg load - 1 % BW
  FF       min(heel, ball load) - 0.1 % BW
  TO       0.1 % BW - leg load, at the sample where the leg became unloaded (the event fires 10 ms
           later; the carrier is held until then)
  MAXFLEX  -(knee velocity)
  MAXEXT   knee velocity
  K48      48 deg - knee angle if the knee passed 48 deg in this step, else -(knee velocity) (K48 at
           the swing knee's maximum flexion)

Not carried: the ground points' stick/slip switch and stick anchor, falls, and events at the first
step (the start counts as fully loaded).
"""

from __future__ import annotations

import jax.numpy as jnp
from flax import struct
from jax import Array

from walkopt.model.control import HS_LOAD, KNEE_48, OFF_LOAD, GaitState, LegSignals
from walkopt.model.simconfig import SimConfig
from walkopt.model.tangent import crossing


@struct.dataclass
class TimingState:
    """The previous step's threshold signals, and each leg's pending toe-off carrier."""

    load: Array  # [2, 2] heel and ball loads (N)
    knee: Array  # [2] knee angle (rad)
    unload: Array  # [2] carrier of the leg's last unloading (0 in value)


def init(load: Array, knee: Array) -> TimingState:
    """Timing memory at the start state: its loads [2, 2] and knee angles [2]."""
    return TimingState(load=load, knee=knee, unload=jnp.zeros_like(knee))


def event_phases(
    cfg: SimConfig, ts: TimingState, g: GaitState, sig: LegSignals
) -> tuple[TimingState, Array]:
    """This step's carriers [2, 6] in `vocab.EVENTS` order, and the updated memory.

    g is the gait state at the start of the step (its knee velocity and unloaded time are the
    previous step's); `sig` are this step's signals.
    """
    load, knee, knee_vel, bw = sig.load, sig.knee, sig.knee_vel, cfg.bw
    leg, leg_prev = load.sum(-1), ts.load.sum(-1)
    unload = crossing(OFF_LOAD * bw - leg, OFF_LOAD * bw - leg_prev)
    newly_unloaded = (leg < OFF_LOAD * bw) & (leg_prev >= OFF_LOAD * bw)
    held = jnp.where(newly_unloaded, unload, ts.unload)
    max_flex = crossing(-knee_vel, -g.knee_vel)
    through_48 = (knee < KNEE_48) & (ts.knee >= KNEE_48)
    k48 = jnp.where(through_48, crossing(KNEE_48 - knee, KNEE_48 - ts.knee), max_flex)
    hs = crossing(leg - HS_LOAD * bw, leg_prev - HS_LOAD * bw)
    ff = crossing(load.min(-1) - OFF_LOAD * bw, ts.load.min(-1) - OFF_LOAD * bw)
    max_ext = crossing(knee_vel, g.knee_vel)
    phases = jnp.stack([held, k48, max_ext, hs, ff, max_flex], axis=-1)
    return TimingState(load=load, knee=knee, unload=held), phases
