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
import numpy as np

from walkopt.model.body import mjx

Entry = jnp.ndarray | None  # one matrix entry of an unrolled factorization; None: zero by structure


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
    this is `mjx.step` under MuJoCo's Euler integrator. D must couple only dofs of one branch (a
    dof and its ancestors), as M does: the ground's J^T c J and the joints' own damping do. Returns
    the advanced data (its kinematic fields still those of the step start), the step start's mass
    matrix and qacc.
    """
    with jax.named_scope("mjx"):
        d = smooth(mx, d)
        mass_matrix = mjx.full_m(mx, d)
    with jax.named_scope("solve"):
        qacc = solve(mass_matrix + dt * damping, qfrc - d.qfrc_bias, tuple(mx.dof_parentid))
    qvel = d.qvel + dt * qacc
    d = d.replace(
        qfrc_applied=qfrc, qacc=qacc, qvel=qvel, qpos=d.qpos + dt * qvel, time=d.time + dt
    )
    return d, mass_matrix, qacc


def branch_pattern(parent: tuple[int, ...]) -> np.ndarray:
    """[nv, nv] True where dofs i and j lie on one branch (one is the other or its ancestor): the
    entries of the mass matrix that the kinematic tree lets be non-zero."""
    n = len(parent)
    pattern = np.eye(n, dtype=bool)
    for i in range(n):
        j = parent[i]
        while j >= 0:
            pattern[i, j] = pattern[j, i] = True
            j = parent[j]
    return pattern


def solve(a: jnp.ndarray, b: jnp.ndarray, parent: tuple[int, ...]) -> jnp.ndarray:
    """x with a x = b for a symmetric positive definite a [nv, nv] with the tree's branch pattern.

    A Cholesky factorization unrolled into scalar operations, eliminating the dofs from the leaves
    to the root (the order of MuJoCo's `mj_factorM`), where the tree's pattern has no fill-in:
    entries off the pattern are zero by structure and never read. Differentiated through
    `lax.custom_linear_solve` (the factorization itself is not).
    """
    factor = _cholesky(jax.lax.stop_gradient(a), parent)
    return jax.lax.custom_linear_solve(
        lambda x: a @ x, b, solve=lambda _, x: _substitute(factor, x), symmetric=True
    )


def _cholesky(a: jnp.ndarray, parent: tuple[int, ...]) -> list[list[Entry]]:
    """L [n][n] with P a P^T = L L^T, P the leaves-first order (row k of L is dof n - 1 - k)."""
    n, pattern = len(parent), branch_pattern(parent)
    dof = list(range(n))[::-1]
    low: list[list[Entry]] = [[None] * n for _ in range(n)]
    for j in range(n):
        diag = a[..., dof[j], dof[j]] - sum(
            low[j][k] ** 2 for k in range(j) if low[j][k] is not None
        )
        low[j][j] = jnp.sqrt(diag)
        for i in range(j + 1, n):
            products = [low[i][k] * low[j][k] for k in range(j) if _both(low, i, j, k)]
            if pattern[dof[i], dof[j]] or products:
                entry = a[..., dof[i], dof[j]] if pattern[dof[i], dof[j]] else 0.0
                low[i][j] = (entry - sum(products)) / low[j][j]
    return low


def _both(low: list[list[Entry]], i: int, j: int, k: int) -> bool:
    """Whether L[i][k] L[j][k] is a product of two structurally non-zero entries."""
    return low[i][k] is not None and low[j][k] is not None


def _substitute(low: list[list[Entry]], b: jnp.ndarray) -> jnp.ndarray:
    """x with L L^T (P x) = P b: forward, then backward substitution."""
    n = len(low)
    y: list[jnp.ndarray] = []
    for i in range(n):
        known = sum(low[i][k] * y[k] for k in range(i) if low[i][k] is not None)
        y.append((b[..., n - 1 - i] - known) / low[i][i])
    x: list[jnp.ndarray] = [jnp.zeros(())] * n
    for i in reversed(range(n)):
        known = sum(low[k][i] * x[k] for k in range(i + 1, n) if low[k][i] is not None)
        x[i] = (y[i] - known) / low[i][i]
    return jnp.stack(x[::-1], axis=-1)
