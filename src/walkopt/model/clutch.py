"""Quasi-passive series-elastic clutch units (paper II.A.1 and Fig. 2).

Each unit is a tension-only linear spring in series with a clutch, acting on a unit length that is
linear in the leg's joint angles q_leg = [hip, knee, ankle] (rad): length = ARMS[u] · q_leg. When
the clutch engages, the spring's rest point is latched at the current length; the spring then
pulls back with force k max(length - rest, 0), and the joint torques follow from virtual work,
tau = -force ARMS[u]. Monoarticular rotational units (KEX, KFL, ADF) have dimensionless +-1 arms,
lengths in rad and k in N·m/rad; biarticular pulley units (KHA, KHP, AKP) have moment arms in m,
lengths in m and k in N/m. A clutch stores and returns energy and never dissipates it.
"""

import jax.numpy as jnp
import numpy as np
from flax import struct
from jax import Array
from jax.typing import ArrayLike

from walkopt.model.params import Params
from walkopt.model.tangent import with_tangent
from walkopt.model.vocab import CLUTCHES

# Rows [hip, knee, ankle]: dlength/dq. Biarticular moment arms from Geyer & Herr 2010 (hamstrings
# hip 0.08 m / knee 0.05 m; gastrocnemius knee 0.05 m) and Geyer's later 3D model (rectus femoris
# hip 0.08 m / knee 0.06 m), see docs/model.md. A positive arm means that increasing that
# angle (flexion, dorsiflexion) lengthens the unit, so its tension opposes that motion.
ARMS = np.array(
    [
        [-0.08, 0.06, 0.0],  # KHA knee-hip anterior: hip flexor + knee extensor
        [0.08, -0.05, 0.0],  # KHP knee-hip posterior: hip extensor + knee flexor
        [0.0, 1.0, 0.0],  # KEX knee extensor: resists flexion
        [0.0, -1.0, 0.0],  # KFL knee flexor: resists extension
        [0.0, -0.05, 0.0],  # AKP ankle-knee posterior, knee part (knee flexor)
        [0.0, 0.0, -1.0],  # ADF ankle dorsiflexor: resists plantarflexion
    ]
)
# A stretch above LOAD_EPS (m or rad: 10 um / 10 urad, far above float32 round-off of lengths of
# order 1 and storing negligible energy) marks the spring as loaded, so that the clutch does not
# release on round-off right after it latched at zero stretch.
LOAD_EPS = 1e-5


@struct.dataclass
class ClutchState:
    """Per-unit clutch state, shape (..., 6) in CLUTCHES order."""

    engaged: Array  # bool, clutch holding the spring's end
    rest: Array  # spring rest length latched at engagement (m or rad)
    loaded: Array  # bool, spring stretched beyond LOAD_EPS since engagement


def clutch_lengths(q_leg: ArrayLike) -> Array:
    """Unit lengths ARMS · q_leg (..., 6) from joint angles (..., 3) [hip, knee, ankle] (rad).

    The AKP length excludes the soleus CE length term, which the caller adds (shared Achilles
    node).
    """
    return jnp.matmul(q_leg, ARMS.T)


def unit_lengths(q_leg: ArrayLike, l_ce_sol: ArrayLike) -> Array:
    """Clutch unit lengths (..., 6): `clutch_lengths`, the AKP unit plus the soleus fibre length.

    The ankle-knee posterior unit ends at the Achilles node, which moves with the soleus fibre end
    (paper II.A.1, Fig. 1), so its length is its knee term + l_CE,SOL (m).
    """
    return clutch_lengths(q_leg).at[..., CLUTCHES.index("AKP")].add(l_ce_sol)


def init_state(lengths: ArrayLike, engaged: ArrayLike) -> ClutchState:
    """State with rests latched at ``lengths`` and nothing loaded."""
    lengths = jnp.asarray(lengths)
    return ClutchState(
        engaged=jnp.broadcast_to(jnp.asarray(engaged, bool), lengths.shape),
        rest=lengths,
        loaded=jnp.zeros(lengths.shape, bool),
    )


def clutch_update(
    state: ClutchState, length: ArrayLike, engage: ArrayLike, latch_shift: ArrayLike | None = None
) -> ClutchState:
    """Advance the clutches to the current ``length`` given a one-sample ``engage`` command.

    An engaged, loaded clutch whose stretch is back to <= 0 releases (paper Fig. 2: "disengaged
    automatically when its series spring returns to its equilibrium position after a
    storage-release cycle"); an engaged clutch whose stretch exceeds LOAD_EPS becomes loaded.
    ``engage`` then latches rest = length and engages, also re-latching an engaged clutch, so it
    must be the state-machine transition, not the state level. `latch_shift` (`model.timing`: the
    engagement's carrier times -dlength over a step) adds its derivative to a latched rest.
    """
    engage = jnp.asarray(engage, bool)
    stretch = length - state.rest
    release = state.engaged & state.loaded & (stretch <= 0.0)
    engaged = state.engaged & ~release
    loaded = engaged & (state.loaded | (stretch > LOAD_EPS))
    return ClutchState(
        engaged=engaged | engage,
        rest=jnp.where(
            engage, length if latch_shift is None else with_tangent(length, latch_shift), state.rest
        ),
        loaded=loaded & ~engage,
    )


def _stretch(state: ClutchState, length: ArrayLike) -> Array:
    """Tensile stretch of engaged springs max(length - rest, 0), zero when disengaged."""
    return jnp.where(state.engaged, jnp.maximum(length - state.rest, 0.0), 0.0)


def clutch_force(state: ClutchState, length: ArrayLike, k: ArrayLike) -> Array:
    """Spring tension k max(length - rest, 0) of engaged units (N or N·m), never pushing."""
    return k * _stretch(state, length)


def clutch_torques(force: ArrayLike) -> Array:
    """Joint torques (..., 3) [hip, knee, ankle] = -force @ ARMS (N·m), by virtual work."""
    return -jnp.matmul(force, ARMS)


def spring_energy(state: ClutchState, length: ArrayLike, k: ArrayLike) -> Array:
    """Elastic energy 0.5 k max(length - rest, 0)^2 of engaged springs (J)."""
    return 0.5 * k * _stretch(state, length) ** 2


def spring_constants(p: Params) -> Array:
    """Clutch spring constants [6] in `CLUTCHES` order (N/m or N·m/rad) from the parameters."""
    return jnp.stack([p.k_kha, p.k_khp, p.k_kex, p.k_kfl, p.k_akp, p.k_adf])
