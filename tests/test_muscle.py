"""Hill-MTU curves, activation, CE velocity and geometry against hand-computed values."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from walkopt.model import muscle as m

L_OPT = 0.1  # m
V_MAX = 10.0  # l_opt/s
F_MAX = 1000.0  # N


def test_force_length_peak_and_width():
    assert float(m.f_l(L_OPT, L_OPT)) == pytest.approx(1.0)
    lo, hi = m.f_l(jnp.array([L_OPT * (1 - m.W), L_OPT * (1 + m.W)]), L_OPT)
    assert float(lo) == pytest.approx(0.05, rel=1e-5)
    assert float(hi) == pytest.approx(0.05, rel=1e-5)
    # half width: exp(ln(0.05) / 8) = 0.05 ** 0.125
    assert float(m.f_l(L_OPT * (1 + m.W / 2), L_OPT)) == pytest.approx(0.6877, abs=1e-4)


def test_force_velocity_landmarks():
    v_unit = L_OPT * V_MAX  # m/s
    assert float(m.f_v(0.0, L_OPT, V_MAX)) == pytest.approx(1.0)
    assert float(m.f_v(-v_unit, L_OPT, V_MAX)) == pytest.approx(0.0, abs=1e-7)
    assert float(m.f_v(-3 * v_unit, L_OPT, V_MAX)) == 0.0
    assert float(m.f_v(v_unit, L_OPT, V_MAX)) == pytest.approx(1.5)
    # concentric half speed: (1 - 0.5) / (1 + 5 * 0.5) = 1/7
    assert float(m.f_v(-0.5 * v_unit, L_OPT, V_MAX)) == pytest.approx(1 / 7, rel=1e-5)
    # eccentric limit N + (N - 1) / (7.56 K) = 1.5 + 0.5 / 37.8
    assert float(m.f_v(1e6 * v_unit, L_OPT, V_MAX)) == pytest.approx(1.5 + 0.5 / 37.8, rel=1e-5)


def test_fastest_lengthening_of_a_fibre_step_is_just_above_the_eccentric_plateau():
    """f_v at V_ECC_MAX v_max: N + (N - 1)(4.2 - 1) / (7.56 K 4.2 + 1) = 1.5 + 1.6 / 159.76, 0.01
    above N and below f_v's limit N + (N - 1) / (7.56 K) = N + 0.0132 (reached at infinite speed)."""
    top = float(m.f_v(m.V_ECC_MAX * V_MAX * L_OPT, L_OPT, V_MAX))
    assert top == pytest.approx(1.5 + 1.6 / 159.76, rel=1e-6)
    assert 0.0099 < top - m.N < 0.0132


def test_parallel_and_buffer_elasticity():
    inside = jnp.linspace(L_OPT * (1 - m.W), L_OPT, 11)
    np.testing.assert_array_equal(m.f_pe(inside, L_OPT, F_MAX), 0.0)
    np.testing.assert_array_equal(m.f_be(inside, L_OPT, F_MAX), 0.0)
    assert float(m.f_be(L_OPT * 1.3, L_OPT, F_MAX)) == 0.0
    assert float(m.f_pe(L_OPT * 0.3, L_OPT, F_MAX)) == 0.0
    # half a width beyond l_opt: F_max (0.5)^2
    assert float(m.f_pe(L_OPT * (1 + m.W / 2), L_OPT, F_MAX)) == pytest.approx(250.0, rel=1e-4)
    # a quarter width below l_opt (1 - w): F_max ((w/4) / (w/2))^2
    l_be = L_OPT * (1 - m.W) - L_OPT * m.W / 4
    assert float(m.f_be(l_be, L_OPT, F_MAX)) == pytest.approx(250.0, rel=1e-4)


def test_series_spring_is_tension_only():
    np.testing.assert_allclose(m.f_se(jnp.array([-0.01, 0.0, 0.002]), 5e4), [0.0, 0.0, 100.0])


def test_activation_time_constant():
    a0, tau = 0.01, m.TAU_ACT
    one_step = float(m.activation_step(a0, 1.0, tau))
    a = jnp.asarray(a0)
    for _ in range(100):
        a = m.activation_step(a, 1.0, tau / 100)
    expected = a0 + (1 - a0) * (1 - math.exp(-1))  # 63.2 % of the step
    assert one_step == pytest.approx(expected, rel=1e-6)
    assert float(a) == pytest.approx(expected, rel=1e-5)
    # S is clipped to [0.01, 1]
    assert float(m.activation_step(0.5, 3.0, tau)) == pytest.approx(
        float(m.activation_step(0.5, 1.0, tau))
    )
    assert float(m.activation_step(0.01, -1.0, 1.0)) == pytest.approx(0.01)


def test_ce_power_counts_only_shortening_under_tension():
    np.testing.assert_allclose(
        m.ce_power(jnp.array([100.0, 100.0, 100.0]), jnp.array([0.2, 0.0, -0.2])), [0.0, 0.0, 20.0]
    )


def test_soleus_geometry():
    theta = jnp.linspace(-0.8, 0.5, 27)
    dldtheta = jax.vmap(jax.grad(lambda t: m.soleus_mtu_length(t, m.SOL.l_ref)))(theta)
    np.testing.assert_allclose(dldtheta, m.soleus_arm(theta), rtol=1e-5)
    arm = m.RHO * 0.05  # effective lever rho r0
    assert float(m.soleus_arm(math.radians(-20))) == pytest.approx(arm)
    assert float(m.soleus_arm(m.SOL.theta_ref)) == pytest.approx(arm * math.cos(math.radians(30)))
    assert float(m.soleus_mtu_length(m.SOL.theta_ref, m.SOL.l_ref)) == pytest.approx(0.30)
    # tendon tension plantarflexes: negative (dorsiflexion-positive) ankle torque
    assert float(m.soleus_torque(1000.0, 0.0)) == pytest.approx(
        -1000 * arm * math.cos(math.radians(20))
    )


def test_hip_muscle_geometry():
    # HEX (GLU): l = 0.24 m at 30 deg flexion; flexing 0.1 rad more lengthens it by 0.01 m
    hex_ = m.HEX
    l0 = m.mtu_length_const_arm(hex_.theta_ref, hex_.theta_ref, hex_.r0, hex_.l_ref, hex_.sign)
    l1 = m.mtu_length_const_arm(
        hex_.theta_ref + 0.1, hex_.theta_ref, hex_.r0, hex_.l_ref, hex_.sign
    )
    assert float(l0) == pytest.approx(0.24)
    assert float(l1 - l0) == pytest.approx(0.01, rel=1e-5)
    hfl = m.HFL
    l_hfl = m.mtu_length_const_arm(0.1, hfl.theta_ref, hfl.r0, hfl.l_ref, hfl.sign)
    assert float(l_hfl) == pytest.approx(0.21 - 0.01)
    # hip extensor tension extends (negative torque), hip flexor tension flexes
    assert float(m.mtu_torque_const_arm(500.0, hex_.r0, hex_.sign)) == pytest.approx(-50.0)
    assert float(m.mtu_torque_const_arm(500.0, hfl.r0, hfl.sign)) == pytest.approx(50.0)


def test_constant_arm_torque_is_virtual_work():
    # joint power tau dtheta/dt equals minus the power F dl/dt absorbed by the MTU
    hfl = m.HFL
    length = jax.grad(
        lambda t: m.mtu_length_const_arm(t, hfl.theta_ref, hfl.r0, hfl.l_ref, hfl.sign)
    )
    force = 700.0
    assert float(m.mtu_torque_const_arm(force, hfl.r0, hfl.sign)) == pytest.approx(
        -force * float(length(0.3))
    )
