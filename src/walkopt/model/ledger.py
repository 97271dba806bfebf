"""The energy ledger of a rollout: every joule into the skeleton, and inside every unit.

Each step, `flows` splits the work done on the skeleton by the generalized forces as the
integrator applied them (work = force · displacement, the displacement of the step being
dt · qvel_new) into its sources: each MTU, each clutch, the joint stops, the swing ankle PD, the
ground's normal force, its sliding friction and its stiction spring-damper. A source integrated
implicitly (the dampers of the ground and the stops, the PD's damping) is booked with the force
the integrator applied: f - c Δv. Inside each muscle it
records the work of the CE (positive and negative), of the parallel (PE) and buffer (BE)
elasticity on the fibre end; the series springs' and the clutches' stored energies are read at
the start of each step.

The books: the body's kinetic + potential energy changes by the sum of the work of the sources,
up to `balance`, what the books do not explain (the integrator's own error); per MTU, the net
work delivered to the joints equals its fibre's work minus the change of its tendon's energy, up
to the tendon's discretization. The triceps surae complex (soleus + ankle-knee posterior clutch +
the shared Achilles spring) is one such unit: the clutch's force reaches the ankle through the
Achilles (`muscle.tendon_forces`).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct
from jax import Array

from walkopt.model.vocab import GRAVITY


@struct.dataclass
class Flows:
    """Work (J) over one step or a rollout, both legs summed; per unit in vocab order."""

    mtu: Array  # [3] SOL, HFL, HEX: on the skeleton
    clutch: Array  # [6] KHA, KHP, KEX, KFL, AKP, ADF: on the skeleton
    stops: Array  # joint stops (soft limits), their explicit force
    ankle_pd: Array  # swing ankle PD, its explicit force
    ground_normal: Array  # vertical ground force, explicit
    ground_friction: Array  # horizontal force of sliding points
    ground_stiction: Array  # horizontal force of stuck points (anchor spring-damper)
    ce_pos: Array  # [3] positive CE work (the cost's W+)
    ce_neg: Array  # [3] negative CE work
    pe: Array  # [3] work of the parallel elasticity on the fibre end
    be: Array  # [3] work of the buffer elasticity on the fibre end

    def skeleton(self) -> Array:
        """Total work done on the skeleton (J)."""
        return (
            jnp.sum(self.mtu)
            + jnp.sum(self.clutch)
            + self.stops
            + self.ankle_pd
            + self.ground_normal
            + self.ground_friction
            + self.ground_stiction
        )


@struct.dataclass
class Ledger:
    """A rollout's books: accumulated flows, the body's energy change and the stored energies."""

    work: Flows
    body0: Array  # J, kinetic + potential energy of the body at the start
    body: Array  # J, its change up to the start of the latest step
    balance: Array  # J, body - work on the skeleton up to that step: what the books miss
    tendon0: Array  # [3] J, series-spring energy at the start (SOL, HFL, HEX; both legs)
    tendon: Array  # [3] J, at the start of the latest step
    clutch0: Array  # [6] J, clutch spring energy at the start
    clutch: Array  # [6] J, at the start of the latest step


def zero_flows(dtype: jnp.dtype = jnp.float32) -> Flows:
    """No work yet."""
    z, z3, z6 = jnp.zeros((), dtype), jnp.zeros(3, dtype), jnp.zeros(6, dtype)
    return Flows(z3, z6, z, z, z, z, z, z3, z3, z3, z3)


def body_energy(qvel: Array, mass_matrix: Array, total_mass: float, z_com: Array) -> Array:
    """Kinetic + gravitational potential energy 0.5 qvel^T M qvel + m g z_COM (J)."""
    return 0.5 * qvel @ mass_matrix @ qvel + total_mass * GRAVITY * z_com


def init(body: Array, tendon: Array, clutch: Array) -> Ledger:
    """Open the books with the start's energies (tendon [2, 3], clutch [2, 6] per leg)."""
    t, c = jnp.sum(tendon, axis=0), jnp.sum(clutch, axis=0)
    z = jnp.zeros_like(body)
    return Ledger(zero_flows(body.dtype), body, z, z, t, t, c, c)


def post(books: Ledger, flows: Flows, body: Array, tendon: Array, clutch: Array) -> Ledger:
    """Book one step: energies at its start (body, tendon [2, 3], clutch [2, 6]), then its flows."""
    change = body - books.body0
    return books.replace(
        work=jax.tree.map(jnp.add, books.work, flows),
        body=change,
        balance=change - books.work.skeleton(),
        tendon=jnp.sum(tendon, axis=0),
        clutch=jnp.sum(clutch, axis=0),
    )


def unit_closure(books: Ledger) -> dict[str, Array]:
    """Per MTU unit: net work delivered minus (fibre work - change of tendon energy) (J).

    Zero up to the tendon's discretization; a positive value is energy a unit delivered that its
    fibre and springs did not provide. The soleus unit includes the AKP clutch (shared Achilles).
    """
    w = books.work
    fibre = w.ce_pos + w.ce_neg + w.pe + w.be
    stored = books.tendon - books.tendon0
    sol_clutch = books.clutch[..., 4] - books.clutch0[..., 4]
    return {
        "SOL+AKP": w.mtu[..., 0] + w.clutch[..., 4] - (fibre[..., 0] - stored[..., 0] - sol_clutch),
        "HFL": w.mtu[..., 1] - (fibre[..., 1] - stored[..., 1]),
        "HEX": w.mtu[..., 2] - (fibre[..., 2] - stored[..., 2]),
    }


def summary(books: Ledger) -> dict[str, Array]:
    """The books as named totals (J; per unit in vocab order), for metrics and reports."""
    w = books.work
    return {
        "body_energy_change_J": books.body,
        "residual_J": books.balance,
        "ce_positive_J": w.ce_pos,
        "ce_negative_J": w.ce_neg,
        "parallel_elastic_J": w.pe,
        "buffer_elastic_J": w.be,
        "tendon_energy_change_J": books.tendon - books.tendon0,
        "mtu_to_skeleton_J": w.mtu,
        "clutch_to_skeleton_J": w.clutch,
        "clutch_energy_change_J": books.clutch - books.clutch0,
        "stops_J": w.stops,
        "ankle_pd_J": w.ankle_pd,
        "ground_normal_J": w.ground_normal,
        "ground_friction_J": w.ground_friction,
        "ground_stiction_J": w.ground_stiction,
        **{f"unit_excess_{k}_J": v for k, v in unit_closure(books).items()},
    }
