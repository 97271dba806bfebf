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
import jax.scipy.linalg

from walkopt.model.body import mjx

# Systems per device in one LAPACK LU call. jaxlib 0.10 fans a larger batch of LUs out over XLA's
# intra-op thread pool and waits for it; with one host device per core every pool thread is already
# running a device's step, so the fan-out never runs (512 per device hangs; docs/performance.md).
LU_CHUNK = 256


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
        qacc = solve(mass_matrix + dt * damping, qfrc - d.qfrc_bias)
    qvel = d.qvel + dt * qacc
    d = d.replace(
        qfrc_applied=qfrc, qacc=qacc, qvel=qvel, qpos=d.qpos + dt * qvel, time=d.time + dt
    )
    return d, mass_matrix, qacc


@jax.custom_batching.custom_vmap
def _lu(a: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray, jnp.ndarray]:
    """`lax.linalg.lu` (factors, pivots, permutation); under `vmap`, LU_CHUNK per device a call."""
    return tuple(jax.lax.linalg.lu(a))


@_lu.def_vmap
def _lu_vmap(size: int, batched: list[bool], a: jnp.ndarray) -> tuple[tuple, tuple]:
    """The batch as n consecutive calls of m = ceil(size / n) systems (padded with identities),
    n = ceil(size / (LU_CHUNK devices)): the population is split over the devices along this axis."""
    del batched
    n = -(-size // (LU_CHUNK * jax.device_count()))
    if n == 1:
        return tuple(jax.lax.linalg.lu(a)), (True,) * 3
    m = -(-size // n)
    eye = jnp.broadcast_to(jnp.eye(a.shape[-1], dtype=a.dtype), (n * m - size, *a.shape[1:]))
    # [m, n]: every call takes its share of each device's part of the (leading) population axis
    parts = jnp.moveaxis(jnp.concatenate([a, eye]).reshape(m, n, *a.shape[1:]), 1, 0)
    out = jax.lax.map(lambda x: tuple(jax.lax.linalg.lu(x)), parts)
    out = tuple(jnp.moveaxis(o, 0, 1).reshape(n * m, *o.shape[2:])[:size] for o in out)
    return out, (True,) * 3


def solve(a: jnp.ndarray, b: jnp.ndarray) -> jnp.ndarray:
    """x with a x = b, as `jnp.linalg.solve` computes it (bit for bit), the LU batched by `_lu`.

    One LU of the (stopped) matrix, differentiated through `lax.custom_linear_solve`.
    """
    factors = _lu(jax.lax.stop_gradient(a))[:2]
    return jax.lax.custom_linear_solve(
        lambda x: a @ x,
        b,
        solve=lambda _, x: jax.scipy.linalg.lu_solve(factors, x),
        transpose_solve=lambda _, x: jax.scipy.linalg.lu_solve(factors, x, trans=1),
    )
