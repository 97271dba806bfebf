"""Planar forward kinematics of the walker: body frames and contact points from qpos.

The tree is read once from the MjModel (`geometry`); `frames` then gives every body's origin and
pitch in the sagittal (x, z) plane and matches MuJoCo's xpos / site_xpos (tests). All functions
broadcast over leading axes of qpos, so one implementation serves the physics (with the contact
points' Jacobian in closed form, `site_jacobian`) and the drawings of a whole trace.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import mujoco
import numpy as np

from walkopt.model import body

# Body 1 (HAT) carries root_x, root_z, root_pitch; bodies 2.. carry one hinge each, with the axis
# signs of `body.mjcf`: hip -y, knee +y, ankle -y (so flexion and dorsiflexion are positive).
AXIS_SIGN = {2: -1.0, 3: 1.0, 4: -1.0, 5: -1.0, 6: 1.0, 7: -1.0}


class Geometry(NamedTuple):
    """Planar kinematic tree read from the MjModel: per body its parent and offset; the sites."""

    parent: tuple[int, ...]
    offset: tuple[tuple[float, float], ...]  # (x, z) in the parent frame
    site_body: tuple[int, ...]
    site_pos: tuple[tuple[float, float], ...]


def geometry(m: mujoco.MjModel) -> Geometry:
    """Read the planar tree; all frames are unrotated and joints sit at the body origins."""
    assert np.allclose(m.body_quat[1:], [1, 0, 0, 0]) and np.allclose(m.jnt_pos, 0)
    sites = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, s) for s in body.SITES]
    return Geometry(
        parent=tuple(int(p) for p in m.body_parentid),
        offset=tuple((float(p[0]), float(p[2])) for p in m.body_pos),
        site_body=tuple(int(m.site_bodyid[s]) for s in sites),
        site_pos=tuple((float(m.site_pos[s][0]), float(m.site_pos[s][2])) for s in sites),
    )


def rotate(phi: jnp.ndarray, v: tuple[float, float]) -> jnp.ndarray:
    """Rotate an (x, z) vector about +y by phi: [..., 2]."""
    c, s = jnp.cos(phi), jnp.sin(phi)
    return jnp.stack([c * v[0] + s * v[1], -s * v[0] + c * v[1]], axis=-1)


def frames(
    geo: Geometry, qpos: jnp.ndarray
) -> tuple[dict[int, jnp.ndarray], dict[int, jnp.ndarray]]:
    """World origin (x, z) [..., 2] and pitch [...] of every body from qpos [..., 9]."""
    qpos = jnp.asarray(qpos)
    pos = {1: jnp.asarray(geo.offset[1]) + qpos[..., :2]}
    phi = {1: qpos[..., 2]}
    for b in range(2, len(geo.parent)):
        p = geo.parent[b]
        pos[b] = pos[p] + rotate(phi[p], geo.offset[b])
        phi[b] = phi[p] + AXIS_SIGN[b] * qpos[..., 1 + b]
    return pos, phi


def _sites(
    geo: Geometry, pos: dict[int, jnp.ndarray], phi: dict[int, jnp.ndarray]
) -> list[jnp.ndarray]:
    """World (x, z) [..., 2] of each contact point from the body frames."""
    return [pos[b] + rotate(phi[b], sp) for b, sp in zip(geo.site_body, geo.site_pos, strict=True)]


def site_positions(geo: Geometry, qpos: jnp.ndarray) -> jnp.ndarray:
    """World (x, z) of the heel and ball points [..., 4, 2] (order of `body.SITES`)."""
    return jnp.stack(_sites(geo, *frames(geo, qpos)), axis=-2)


def _perp(v: jnp.ndarray) -> jnp.ndarray:
    """d rotate(phi, v) / d phi: (v_z, -v_x) for the (x, z) vector v [..., 2]."""
    return jnp.stack([v[..., 1], -v[..., 0]], axis=-1)


def site_jacobian(geo: Geometry, qpos: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
    """The contact points [..., 4, 2] and their Jacobian d(x, z) / d qpos [..., 4, 2, nq].

    A hinge (and the root's pitch) turns every point below it about the hinge's origin o, so
    d p / d phi = (p_z - o_z, o_x - p_x); each joint's angle enters phi with its `AXIS_SIGN`.
    """
    pos, phi = frames(geo, qpos)
    points = _sites(geo, pos, phi)
    zero = jnp.zeros_like(qpos[..., :2])
    unit = (zero.at[..., 0].set(1.0), zero.at[..., 1].set(1.0))  # root_x, root_z
    columns = []
    for b, p in zip(geo.site_body, points, strict=True):
        col = [*unit] + [zero] * (qpos.shape[-1] - 2)
        col[2] = _perp(p - pos[1])
        while b > 1:
            col[1 + b] = AXIS_SIGN[b] * _perp(p - pos[b])
            b = geo.parent[b]
        columns.append(jnp.stack(col, axis=-1))
    return jnp.stack(points, axis=-2), jnp.stack(columns, axis=-3)
