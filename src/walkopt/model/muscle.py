"""Hill-type muscle-tendon units: CE curves, activation, CE velocity, MTU geometry, Achilles node.

Paper eq. 1-2 (Endo & Herr): ``F_CE = A F_max f_l(l_CE, l_opt) f_v(v_CE)`` and
``tau dA/dt = S - A``. Curves and constants follow Geyer & Herr 2010 (IEEE TNSRE 18:263), rows of
``data/geyer_herr_2010_parameters.csv`` (group, parameter, value, unit, ..., source, line):

    shared,tau_activation (excitation-contraction first-order time constant),0.01,s,...,176
    shared,w (CE force-length width),0.56,lopt,...,179
    shared,c (residual force at +/-w; used as log(c)),0.05,-,...,180
    shared,N (eccentric force enhancement),1.5,Fmax,...,183
    shared,K (f-v curvature),5,-,...,184   (the eccentric branch uses 7.56 K)

The series elasticity is a linear spring of optimized stiffness (paper II.A.2), not Geyer's
quadratic tendon, so ``eps_ref`` is not used. Every function is elementwise and broadcasts over
legs and batches. Velocities are + when lengthening.
"""

import math
from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
from flax import struct
from jax import Array
from jax.typing import ArrayLike

from walkopt.model import clutch
from walkopt.model.params import Params

TAU_ACT = 0.01  # s, activation time constant tau (eq. 2)
W = 0.56  # CE force-length width, in l_opt
C = 0.05  # f_l at l_CE = l_opt (1 +- w)
N = 1.5  # eccentric force enhancement, in F_max
K = 5.0  # force-velocity curvature
V_ECC_MAX = 4.2  # fastest CE lengthening of a fibre step, in v_max: there f_v = N + 0.01
S_MIN = 0.01  # lower clip of the neural input S (eq. 2)
RHO = 0.5  # Geyer & Herr 2010 rho (pennation / length factor), see Geometry below
SOLVED = 1e-2  # |residual| / F_max below which a fibre step counts as solved (its gradient)
FIBRE_ITERATIONS = 3  # Newton iterations of the backward-Euler fibre step (docs/model.md)


@struct.dataclass
class MuscleConstants:
    """Literature constants of one MTU (SI units, angles in rad in our joint convention).

    ``theta_ref`` is the joint angle at which the MTU length equals ``l_ref = l_slack + l_opt``;
    ``sign`` is +1 when increasing the joint angle lengthens the MTU.
    """

    f_max: float  # N
    l_opt: float  # m
    v_max: float  # l_opt/s
    l_slack: float  # m
    r0: float  # m, moment arm (at its maximum for SOL)
    theta_ref: float  # rad
    sign: float

    @property
    def arm(self) -> float:
        """Effective moment arm rho r0 (m) for both length change and torque (see Geometry)."""
        return RHO * self.r0

    @property
    def l_ref(self) -> float:
        """MTU length at ``theta_ref`` (m): tendon at slack length and CE at optimal length."""
        return self.l_slack + self.l_opt


# SOL rows: Fmax 4000 N (l.196), lopt 0.04 m (l.197), vmax 6 lopt/s (l.198), lslack 0.26 m (l.199),
# r0 (ankle) 0.05 m (l.116), phiref (ankle) -10 deg plantarflexion = 10 deg dorsiflexion (l.118).
SOL = MuscleConstants(
    f_max=4000.0 / RHO,
    l_opt=0.04,
    v_max=6.0,
    l_slack=0.26,
    r0=0.05,
    theta_ref=math.radians(10.0),
    sign=1.0,
)
# SOL row: phimax (ankle) 20 deg plantarflexion (l.117), where the soleus arm is largest.
SOL_THETA_MAX_PF = math.radians(20.0)
# GLU rows (hip extensor): Fmax 1500 N (l.232), lopt 0.11 m (l.233), vmax 12 lopt/s (l.234),
# lslack 0.13 m (l.235), r0 (hip) 0.10 m (l.157), phiref -30 deg (Geyer 150 deg) = 30 deg flexion
# (l.158); hip flexion lengthens it.
HEX = MuscleConstants(
    f_max=1500.0 / RHO,
    l_opt=0.11,
    v_max=12.0,
    l_slack=0.13,
    r0=0.10,
    theta_ref=math.radians(30.0),
    sign=1.0,
)
# HFL rows: Fmax 2000 N (l.238), lopt 0.11 m (l.239), vmax 12 lopt/s (l.240), lslack 0.10 m
# (l.241), r0 (hip) 0.10 m (l.162), phiref 0 deg (Geyer 180 deg) (l.163); hip flexion shortens it.
HFL = MuscleConstants(
    f_max=2000.0 / RHO,
    l_opt=0.11,
    v_max=12.0,
    l_slack=0.10,
    r0=0.10,
    theta_ref=0.0,
    sign=-1.0,
)
MTUS = (SOL, HFL, HEX)  # the literature rows above in `vocab.MUSCLES` order


def f_l(l_ce: ArrayLike, l_opt: ArrayLike) -> Array:
    """CE force-length factor exp(ln(c) |(l_CE - l_opt) / (l_opt w)|^3) (Geyer & Herr 2010)."""
    x = (l_ce - l_opt) / (l_opt * W)
    return jnp.exp(math.log(C) * jnp.abs(x) ** 3)


def f_v(v_ce: ArrayLike, l_opt: ArrayLike, v_max: ArrayLike) -> Array:
    """CE force-velocity factor (Geyer & Herr 2010); v_ce in m/s (+ lengthening), v_max in l_opt/s.

    With v = v_ce / l_opt: concentric (v < 0) (v_max + v) / (v_max - K v), clipped at 0 for
    v < -v_max; eccentric (v >= 0) N + (N - 1)(v - v_max) / (7.56 K v + v_max), which passes N at
    v = v_max and tends to N + (N - 1) / (7.56 K) as v -> inf. f_v(0) = 1.
    """
    v = v_ce / l_opt
    v_con = jnp.minimum(v, 0.0)
    v_ecc = jnp.maximum(v, 0.0)
    con = jnp.maximum((v_max + v_con) / (v_max - K * v_con), 0.0)
    ecc = N + (N - 1.0) * (v_ecc - v_max) / (7.56 * K * v_ecc + v_max)
    return jnp.where(v < 0.0, con, ecc)


def f_pe(l_ce: ArrayLike, l_opt: ArrayLike, f_max: ArrayLike) -> Array:
    """Parallel elasticity F_max ((l_CE - l_opt) / (l_opt w))^2 for l_CE > l_opt, else 0 (N)."""
    return f_max * (jnp.maximum(l_ce - l_opt, 0.0) / (l_opt * W)) ** 2


def f_be(l_ce: ArrayLike, l_opt: ArrayLike, f_max: ArrayLike) -> Array:
    """Buffer elasticity F_max ((l_CE - l_opt (1 - w)) / (l_opt w / 2))^2 below l_opt (1 - w) (N).

    Zero for l_CE >= l_opt (1 - w); it resists CE shortening (Geyer & Herr 2010).
    """
    return f_max * (jnp.maximum(l_opt * (1.0 - W) - l_ce, 0.0) / (l_opt * W / 2.0)) ** 2


def f_se(stretch: ArrayLike, k: ArrayLike) -> Array:
    """Linear tension-only series spring k max(stretch, 0) (N); paper II.A.2: linear SE springs."""
    return k * jnp.maximum(stretch, 0.0)


def activation_step(a: ArrayLike, s: ArrayLike, dt: ArrayLike, tau: float = TAU_ACT) -> Array:
    """Exact step of tau dA/dt = S - A (eq. 2) over dt with S clipped to [0.01, 1]."""
    s = jnp.clip(s, S_MIN, 1.0)
    return a + (s - a) * (1.0 - jnp.exp(-dt / tau))


def ce_power(f_ce: ArrayLike, v_ce: ArrayLike) -> Array:
    """Positive-work rate of the CE max(0, -F_CE v_CE) (W); shortening under tension is positive."""
    return jnp.maximum(-f_ce * v_ce, 0.0)


# Geometry. Geyer & Herr 2010 scale the MTU length change by rho = 0.5 (pennation) while the joint
# torque uses the full arm r0, so joint work and MTU work differ by that factor. Here the effective
# arm rho r0 is used for both (`MuscleConstants.arm`, rho = RHO = 0.5): the CE works over Geyer's
# length range, and joint work equals MTU work exactly, which the energy bookkeeping of the cost
# (W+ of the CEs) requires. To keep Geyer's torque capacity F_max r0, F_max is Geyer's value / rho
# (`MuscleConstants.f_max`); this is the energy-consistent equivalent of Geyer's muscle: the same CE
# excursion per radian and the same maximal joint torque.


def mtu_length_const_arm(
    theta: ArrayLike, theta_ref: ArrayLike, r: ArrayLike, l_ref: ArrayLike, sign: ArrayLike
) -> Array:
    """MTU length l_ref + sign r (theta - theta_ref) (m) of a constant (effective) moment arm r."""
    return l_ref + sign * r * (theta - theta_ref)


def mtu_torque_const_arm(force: ArrayLike, r: ArrayLike, sign: ArrayLike) -> Array:
    """Joint torque -sign r F (N·m) of an MTU tension F (virtual work of the length above)."""
    return -sign * r * force


def soleus_arm(theta_a: ArrayLike) -> Array:
    """Soleus effective ankle moment arm rho r0 cos(theta_pf - theta_max) (m), theta_pf = -theta_a.

    Geyer & Herr 2010 variable lever, largest (r0 = 0.05 m) at 20 deg plantarflexion.
    """
    return SOL.arm * jnp.cos(-theta_a - SOL_THETA_MAX_PF)


def soleus_mtu_length(theta_a: ArrayLike, l_ref: ArrayLike) -> Array:
    """Soleus MTU length (m) of the variable lever of Geyer & Herr 2010 (effective arm rho r0).

    l = l_ref - r0 [sin(theta_pf - theta_max) - sin(theta_ref_pf - theta_max)] with
    theta_pf = -theta_a and theta_ref_pf = -10 deg (10 deg dorsiflexion); dl/dtheta_a equals
    ``soleus_arm``, so dorsiflexion lengthens the soleus.
    """
    theta_ref_pf = -SOL.theta_ref
    return l_ref - SOL.arm * (
        jnp.sin(-theta_a - SOL_THETA_MAX_PF) - math.sin(theta_ref_pf - SOL_THETA_MAX_PF)
    )


def soleus_torque(force: ArrayLike, theta_a: ArrayLike) -> Array:
    """Ankle torque -F r(theta_a) (N·m, plantarflexing) of a tension F on the soleus lever."""
    return -force * soleus_arm(theta_a)


# The three MTUs of a leg, in `vocab.MUSCLES` order [SOL, HFL, HEX].


class MTUConstants(NamedTuple):
    """Per-muscle [SOL, HFL, HEX] constants, from the parameters where they are optimized, and the
    clutch springs that pull on the joints (and the Achilles node) with them.

    Derived from a rollout's parameters once, at its start (`mtu_constants`), and read by the
    stages; under `vmap` each member has its own.
    """

    f_max: Array  # N
    l_opt: Array  # m
    v_max: Array  # l_opt/s
    l_slack: Array  # m
    k_se: Array  # N/m, series spring
    k_clutch: Array  # [6] clutch springs in CLUTCHES order (N/m or N·m/rad)


def mtu_constants(p: Params) -> MTUConstants:
    """F_max, l_opt, v_max, l_slack and tendon k of [SOL, HFL, HEX] (SOL's from p, paper II.C)."""
    return MTUConstants(
        f_max=jnp.stack([p.f_max_ap, jnp.asarray(HFL.f_max), jnp.asarray(HEX.f_max)]),
        l_opt=jnp.stack([p.l_opt_ap, jnp.asarray(HFL.l_opt), jnp.asarray(HEX.l_opt)]),
        v_max=jnp.array([m.v_max for m in MTUS]),
        l_slack=jnp.array([m.l_slack for m in MTUS]),
        k_se=jnp.stack([p.k_achilles, p.k_hfl_se, p.k_hex_se]),
        k_clutch=clutch.spring_constants(p),
    )


def mtu_lengths(q: ArrayLike, l_opt: ArrayLike) -> Array:
    """MTU lengths [..., 3] of SOL, HFL, HEX from leg joint angles [..., 3] (m)."""
    l_ref = l_opt + jnp.array([m.l_slack for m in MTUS])
    hip = q[..., 0]
    return jnp.stack(
        [
            soleus_mtu_length(q[..., 2], l_ref[0]),
            mtu_length_const_arm(hip, HFL.theta_ref, HFL.arm, l_ref[1], HFL.sign),
            mtu_length_const_arm(hip, HEX.theta_ref, HEX.arm, l_ref[2], HEX.sign),
        ],
        axis=-1,
    )


def mtu_joint_torques(f_se: ArrayLike, q: ArrayLike) -> Array:
    """Each MTU's torque [2, 3] on its joint (N·m): SOL on the ankle, HFL and HEX on the hip."""
    return jnp.stack(
        [
            soleus_torque(f_se[:, 0], q[:, 2]),
            mtu_torque_const_arm(f_se[:, 1], HFL.arm, HFL.sign),
            mtu_torque_const_arm(f_se[:, 2], HEX.arm, HEX.sign),
        ],
        axis=-1,
    )


def mtu_torques(f_se: ArrayLike, q: ArrayLike) -> Array:
    """Joint torques [2, 3] (hip, knee, ankle; N·m) of the series-spring tensions f_se [2, 3]."""
    each = mtu_joint_torques(f_se, q)
    hip = each[:, 1] + each[:, 2]
    return jnp.stack([hip, jnp.zeros_like(hip), each[:, 0]], axis=-1)


def tendon_energy(c: MTUConstants, l_ce: ArrayLike, q: ArrayLike) -> Array:
    """Elastic energy 0.5 k max(stretch, 0)^2 [2, 3] of the series springs (J)."""
    stretch = jnp.maximum(mtu_lengths(q, c.l_opt) - l_ce - c.l_slack, 0.0)
    return 0.5 * c.k_se * stretch**2


def _narrow(
    bracket: tuple[Array, Array, Array, Array], l: Array, g: Array
) -> tuple[Array, Array, Array, Array]:
    """Shrink a root bracket (lo, hi, g(lo) >= 0, g(hi) <= 0) of a falling g with a point inside."""
    lo, hi, g_lo, g_hi = bracket
    inside = (l > lo) & (l < hi)
    up = inside & (g > 0.0)
    down = inside & (g <= 0.0)
    return (
        jnp.where(up, l, lo),
        jnp.where(down, l, hi),
        jnp.where(up, g, g_lo),
        jnp.where(down, g, g_hi),
    )


class FibreStart(NamedTuple):
    """What a fibre step starts from."""

    l_ce: Array  # [2, 3] m, fibre lengths at the start of the step
    q: Array  # [2, 3] joint angles (rad)
    cl: clutch.ClutchState  # the clutches (the AKP pulls on the Achilles node)
    act: Array  # [2, 3] activations over the step
    v_ce: Array  # [2, 3] m/s, the fibre velocities of the last step (the Newton start)


class FibreStep(NamedTuple):
    """A backward-Euler fibre step: the new length and what the CE does over the step."""

    l_ce: Array  # [2, 3] m, at the end of the step
    v_ce: Array  # [2, 3] m/s, (l_ce - l_ce,0) / dt
    f_ce: Array  # [2, 3] N, the force the CE transmits at the end of the step (force balance)
    hill_residual: Array  # [2, 3] N, f_ce - A F_max f_l f_v: how far from eq. 1 the step ends


def fibre_step(
    c: MTUConstants, x: FibreStart, dt: float, iterations: int = FIBRE_ITERATIONS
) -> FibreStep:
    """Backward Euler on the fibre's force balance (eq. 1) at the end of the step.

    Solves g(l) = F_bal(l) - A F_max f_l(l) f_v((l - l0) / dt) = 0 for the new fibre length l,
    F_bal = tendon force (minus the AKP clutch for the soleus) - F_PE + F_BE, the force the CE must
    transmit. g falls with l and changes sign on [l0 - dt v_max l_opt, l0 + dt V_ECC_MAX v_max
    l_opt] unless the CE cannot balance the load at any admissible speed (then the step ends at
    the bound). A fixed number of safeguarded Newton steps (each muscle's g depends on its own
    length only, so one jvp gives the diagonal), warm-started at the last step's velocity
    (l0 + dt v_ce), solves it on the piece of g between its kinks (where the tendon or the AKP
    clutch goes slack) that holds the root; where Newton would leave the bracket, the secant of
    the bracket is taken. The force residual is solved, not the velocity one: with a stiff tendon
    F_bal is nearly linear in l.

    The iterations are not differentiated: at the root the gradient is the implicit function
    theorem's. The CE force and velocity returned are the end-of-step values that also set the
    tendon force and the joint torques, so the CE power and the power delivered to the joints come
    from one force: the books close whatever the number of iterations; `hill_residual` says how
    well eq. 1 itself is solved.
    """
    x = x._replace(l_ce=jnp.asarray(x.l_ce))
    l0 = x.l_ce
    balance = _fibre_residual(c, x, dt)
    bracket = _fibre_bracket(c, x, balance, dt)
    l = _fibre_newton(balance, jnp.clip(l0 + dt * x.v_ce, *bracket[:2]), bracket, iterations)
    l = _fibre_implicit(balance, l, l0, c)
    r, f_bal = balance(l)
    return FibreStep(l, (l - l0) / dt, f_bal, r)


def _fibre_residual(
    c: MTUConstants, x: FibreStart, dt: float
) -> Callable[[Array], tuple[Array, Array]]:
    """The backward-Euler force residual g(l), with F_bal."""

    def balance(l_ce: Array) -> tuple[Array, Array]:
        _, f_fib = tendon_forces(c, l_ce, x.q, x.cl)[:2]
        f_bal = f_fib - f_pe(l_ce, c.l_opt, c.f_max) + f_be(l_ce, c.l_opt, c.f_max)
        f_v_end = f_v((l_ce - x.l_ce) / dt, c.l_opt, c.v_max)
        return f_bal - x.act * c.f_max * f_l(l_ce, c.l_opt) * f_v_end, f_bal

    return balance


def _fibre_bracket(
    c: MTUConstants,
    x: FibreStart,
    balance: Callable[[Array], tuple[Array, Array]],
    dt: float,
) -> tuple[Array, Array, Array, Array]:
    """The root bracket of g over the admissible CE speeds, narrowed to the smooth piece."""
    l0, q, cl = x.l_ce, x.q, x.cl
    reach = dt * c.v_max * c.l_opt
    bracket = (l0 - 1.001 * reach, l0 + 1.001 * V_ECC_MAX * reach)
    bracket = (*bracket, balance(bracket[0])[0], balance(bracket[1])[0])
    # g has a kink where the tendon (and, for the soleus, the AKP clutch) goes slack: decide the
    # side of the root there first, so Newton works on a smooth piece
    taut = mtu_lengths(q, c.l_opt) - c.l_slack
    akp = cl.rest[:, 4] - clutch.clutch_lengths(q)[:, 4]
    akp = jnp.where(cl.engaged[:, 4], akp, taut[:, 0])
    for kink in (taut, taut.at[:, 0].set(akp)):
        bracket = _narrow(bracket, kink, balance(jnp.clip(kink, *bracket[:2]))[0])
    return bracket


def _fibre_newton(
    balance: Callable[[Array], tuple[Array, Array]],
    l: Array,
    bracket: tuple[Array, Array, Array, Array],
    iterations: int,
) -> Array:
    """Safeguarded Newton on g from l inside the bracket, the bracket's secant where it leaves."""
    for _ in range(iterations):
        (r, _), (dr, _) = jax.jvp(balance, (l,), (jnp.ones_like(l),))
        bracket = _narrow(bracket, l, r)
        lo, hi, g_lo, g_hi = bracket
        newton = l - r / jnp.where(dr < 0.0, dr, -1.0)
        secant = (lo * g_hi - hi * g_lo) / jnp.where(g_hi < g_lo, g_hi - g_lo, -1.0)
        inside = (dr < 0.0) & (newton > lo) & (newton < hi)
        l = jnp.where(inside, newton, jnp.clip(secant, lo, hi))
    return l


def _fibre_implicit(
    balance: Callable[[Array], tuple[Array, Array]], l: Array, l0: Array, c: MTUConstants
) -> Array:
    """The root l with the implicit function theorem's gradient (l0's where it is no root)."""
    # the iterations are not differentiated: at a root the gradient is the implicit function
    # theorem's, dl = -(dg/dtheta) / (dg/dl), added without changing the value; where the step
    # ended at a bound (the load has no balance) the length moves with l0
    l = jax.lax.stop_gradient(l)
    (r, _), (dr, _) = jax.jvp(balance, (l,), (jnp.ones_like(l),))
    solved = (dr < 0.0) & (jnp.abs(jax.lax.stop_gradient(r)) <= SOLVED * c.f_max)
    implicit = l - (r - jax.lax.stop_gradient(r)) / jax.lax.stop_gradient(
        jnp.where(solved, dr, -1.0)
    )
    return jnp.where(solved, implicit, l + (l0 - jax.lax.stop_gradient(l0)))


def tendon_forces(
    c: MTUConstants, l_ce: ArrayLike, q: ArrayLike, cl: clutch.ClutchState
) -> tuple[Array, Array, Array]:
    """Series-spring tensions [2, 3], fibre forces [2, 3] and clutch forces [2, 6] (N).

    The soleus and the ankle-knee posterior clutch meet the Achilles spring at one massless node
    (paper II.A.1, Fig. 1): F_achilles = F_SOL,fibre + F_AKP, with the AKP unit length = its knee
    term + l_CE,SOL (the node moves with the soleus fibre end).
    """
    f_tendon = f_se(mtu_lengths(q, c.l_opt) - l_ce - c.l_slack, c.k_se)
    f_cl = clutch.clutch_force(cl, clutch.unit_lengths(q, l_ce[:, 0]), c.k_clutch)
    f_fibre = f_tendon.at[:, 0].add(-f_cl[:, 4])
    return f_tendon, f_fibre, f_cl
