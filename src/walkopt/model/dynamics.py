"""The rigid-body quantities a step needs from MJX, and the step's semi-implicit Euler update.

The body has no MuJoCo actuators, tendons, contacts, constraints, springs or dampers (`body`), so
of `mjx.forward` the step needs only the position stages (kinematics, centres of mass, composite
inertia) and the bias forces (velocities, recursive Newton-Euler): gravity and Coriolis. The
factorization, the constraint solver and the accelerations of `mjx.forward` are left out: the step
solves its own system, with the implicit damping of the ground and the limits in it.
"""

from __future__ import annotations

import jax.numpy as jnp

from walkopt.model.body import mjx


def smooth(mx: mjx.Model, d: mjx.Data) -> mjx.Data:
    """Kinematics, subtree centres of mass, the mass matrix (qM) and the bias forces (qfrc_bias)."""
    d = mjx.kinematics(mx, d)
    d = mjx.com_pos(mx, d)
    d = mjx.crb(mx, d)
    d = mjx.com_vel(mx, d)
    return mjx.rne(mx, d)


def spd_solve(a: jnp.ndarray, b: jnp.ndarray) -> jnp.ndarray:
    """x with a x = b, for a symmetric positive definite a [n, n] of small static n.

    An unrolled Cholesky factorization a = L L^T and the two triangular substitutions, written as
    scalar jnp operations: under `vmap` each is one elementwise operation over the population,
    which XLA fuses and vectorizes. `jnp.linalg.solve` would call LAPACK's batched LU, which on
    CPU splits the batch over the intra-op thread pool and waits for it; with one host device per
    core every pool thread can be running a device's step, and a large enough batch (512 walkers
    per device on 2 cores) then waits forever. M + dt D is positive definite: M is, and D is a sum
    of J^T c J with c >= 0.
    """
    n = a.shape[-1]
    low: list[list[jnp.ndarray]] = [[] for _ in range(n)]
    for j in range(n):
        diag = jnp.sqrt(a[j, j] - sum(low[j][k] ** 2 for k in range(j)))
        low[j].append(diag)
        for i in range(j + 1, n):
            low[i].append((a[i, j] - sum(low[i][k] * low[j][k] for k in range(j))) / diag)
    y: list[jnp.ndarray] = []
    for i in range(n):  # L y = b
        y.append((b[i] - sum(low[i][k] * y[k] for k in range(i))) / low[i][i])
    x: list[jnp.ndarray] = [jnp.zeros(())] * n
    for i in reversed(range(n)):  # L^T x = y
        x[i] = (y[i] - sum(low[k][i] * x[k] for k in range(i + 1, n))) / low[i][i]
    return jnp.stack(x)


def euler(
    mx: mjx.Model, d: mjx.Data, qfrc: jnp.ndarray, damping: jnp.ndarray, dt: float
) -> tuple[mjx.Data, jnp.ndarray, jnp.ndarray]:
    """One semi-implicit Euler step with the damping matrix D [nv, nv] integrated implicitly.

    (M + dt D) qacc = qfrc - qfrc_bias;  qvel' = qvel + dt qacc;  qpos' = qpos + dt qvel'
    (the body's joints are all slide and hinge, so qpos and qvel have the same layout). With D = 0
    this is `mjx.step` under MuJoCo's Euler integrator. Returns the advanced data (its kinematic
    fields still those of the step start), the step start's mass matrix and qacc.
    """
    d = smooth(mx, d)
    mass_matrix = mjx.full_m(mx, d)
    qacc = spd_solve(mass_matrix + dt * damping, qfrc - d.qfrc_bias)
    qvel = d.qvel + dt * qacc
    d = d.replace(
        qfrc_applied=qfrc, qacc=qacc, qvel=qvel, qpos=d.qpos + dt * qvel, time=d.time + dt
    )
    return d, mass_matrix, qacc
