"""The rigid-body quantities a step needs from MJX, and the step's semi-implicit Euler update.

The body has no MuJoCo actuators, tendons, contacts, constraints, springs or dampers (`body`), so
of `mjx.forward` the step needs only the position stages (kinematics, centres of mass, composite
inertia) and the bias forces (velocities, recursive Newton-Euler): gravity and Coriolis. The
factorization, the constraint solver and the accelerations of `mjx.forward` are left out: the step
solves its own system, with the implicit damping of the ground and the limits in it.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from walkopt.model.body import mjx


def smooth(mx: mjx.Model, d: mjx.Data) -> mjx.Data:
    """Kinematics, subtree centres of mass, the mass matrix (qM) and the bias forces (qfrc_bias)."""
    d = mjx.kinematics(mx, d)
    d = mjx.com_pos(mx, d)
    d = mjx.crb(mx, d)
    d = mjx.com_vel(mx, d)
    return mjx.rne(mx, d)


def euler(
    mx: mjx.Model, d: mjx.Data, qfrc: jnp.ndarray, damping: jnp.ndarray, dt: float
) -> tuple[mjx.Data, jnp.ndarray, jnp.ndarray]:
    """One semi-implicit Euler step with the damping matrix D [nv, nv] integrated implicitly.

    (M + dt D) qacc = qfrc - qfrc_bias;  qvel' = qvel + dt qacc;  qpos' = qpos + dt qvel'
    (the body's joints are all slide and hinge, so qpos and qvel have the same layout). With D = 0
    this is `mjx.step` under MuJoCo's Euler integrator. Returns the advanced data (its kinematic
    fields still those of the step start), the step start's mass matrix and qacc.
    """
    with jax.named_scope("mjx"):
        d = smooth(mx, d)
        mass_matrix = mjx.full_m(mx, d)
    with jax.named_scope("solve"):
        qacc = jnp.linalg.solve(mass_matrix + dt * damping, qfrc - d.qfrc_bias)
    qvel = d.qvel + dt * qacc
    d = d.replace(
        qfrc_applied=qfrc, qacc=qacc, qvel=qvel, qpos=d.qpos + dt * qvel, time=d.time + dt
    )
    return d, mass_matrix, qacc
