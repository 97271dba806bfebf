"""The simulator: kinematics against MuJoCo C, vmap against single runs, compile once, NaN isolation,
the shared Achilles node, falls, and gradients against finite differences."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from jax import enable_x64

from walkopt.model import body, clutch, cost, kinematics, muscle, params, sim, start
from walkopt.model.params import Params


@pytest.fixture(scope="module")
def s() -> sim.Simulator:
    return sim.build(sim.SimConfig(dt=0.0005, time_limit=1.0))


def _p(n: int = 1, seed: int = 0, spread: float = 0.05) -> np.ndarray:
    """n physical parameter vectors near the defaults (the first is the default)."""
    x0 = np.asarray(params.to_normalized(params.defaults()))
    x = x0 + spread * np.random.default_rng(seed).standard_normal((n, 19))
    x[0] = x0
    return np.asarray(params.to_physical(np.clip(x, 0, 1)), np.float32)


def test_contact_point_kinematics_match_mujoco(s):
    rng = np.random.default_rng(1)
    d = mujoco.MjData(s.mj)
    for _ in range(5):
        q = rng.uniform(-0.8, 0.8, 9)
        d.qpos[:] = q
        mujoco.mj_kinematics(s.mj, d)
        ours = np.asarray(kinematics.site_positions(s.geo, jnp.asarray(q)))
        ids = [
            mujoco.mj_name2id(s.mj, mujoco.mjtObj.mjOBJ_SITE, n)
            for n in ("heel_r", "toe_r", "heel_l", "toe_l")
        ]
        np.testing.assert_allclose(ours, d.site_xpos[ids][:, [0, 2]], atol=1e-5)


def test_contact_point_jacobian_matches_mujoco(s):
    """`site_jacobian` in closed form against MuJoCo C's mj_jacSite (x and z rows) and jacfwd."""
    rng = np.random.default_rng(2)
    d = mujoco.MjData(s.mj)
    jac_c = np.zeros((3, s.mj.nv))
    ids = [mujoco.mj_name2id(s.mj, mujoco.mjtObj.mjOBJ_SITE, n) for n in body.SITES]
    for _ in range(5):
        q = rng.uniform(-0.8, 0.8, 9)
        d.qpos[:] = q
        mujoco.mj_kinematics(s.mj, d)
        mujoco.mj_comPos(s.mj, d)
        pts, jac = (np.asarray(a) for a in kinematics.site_jacobian(s.geo, jnp.asarray(q)))
        np.testing.assert_allclose(pts, kinematics.site_positions(s.geo, jnp.asarray(q)), atol=0)
        for k, site in enumerate(ids):
            mujoco.mj_jacSite(s.mj, d, jac_c, None, site)
            np.testing.assert_allclose(jac[k], jac_c[[0, 2]], atol=1e-5)
        ad = jax.jacfwd(lambda x: kinematics.site_positions(s.geo, x))(jnp.asarray(q, jnp.float32))
        np.testing.assert_allclose(jac, ad, atol=1e-5)


def test_start_pose_is_double_support_at_right_heel_strike(s):
    pts = np.asarray(kinematics.site_positions(s.geo, jnp.asarray(s.q0)))
    assert abs(pts[0, 1]) < 1e-6 and abs(pts[3, 1]) < 1e-6  # right heel and left ball on the ground
    assert pts[1, 1] > 0 and pts[2, 1] > 0  # right ball and left heel above it
    assert s.qd0[0] == pytest.approx(1.27)


def test_vmap_equals_stacked_single_rollouts_and_compiles_once(s):
    p = _p(3)
    batch = jax.jit(jax.vmap(lambda p: sim.rollout(s, Params.from_vector(p), 300)))
    single = jax.jit(lambda p: sim.rollout(s, Params.from_vector(p), 300))
    b = batch(jnp.asarray(p))
    for i in range(3):
        one = single(jnp.asarray(p[i]))
        np.testing.assert_allclose(b.data.qpos[i], one.data.qpos, rtol=1e-4, atol=1e-5)
        np.testing.assert_allclose(b.metrics.work_ce[i], one.metrics.work_ce, rtol=1e-4, atol=1e-5)
    batch(jnp.asarray(_p(3, seed=7)))  # new values, same shapes: no new compilation
    assert batch._cache_size() == 1 and single._cache_size() == 1


def test_nan_member_falls_and_leaves_the_rest_untouched(s):
    p = _p(4)
    clean = jax.jit(jax.vmap(lambda p: sim.rollout(s, Params.from_vector(p), 300)))(jnp.asarray(p))
    bad = p.copy()
    bad[2, params.INDEX["k_kex"]] = np.nan
    dirty = jax.jit(jax.vmap(lambda p: sim.rollout(s, Params.from_vector(p), 300)))(
        jnp.asarray(bad)
    )
    assert bool(dirty.metrics.fallen[2]) and not bool(clean.metrics.fallen[2])
    keep = np.array([0, 1, 3])
    np.testing.assert_array_equal(dirty.data.qpos[keep], clean.data.qpos[keep])
    np.testing.assert_array_equal(dirty.metrics.work_ce[keep], clean.metrics.work_ce[keep])
    assert np.isfinite(np.asarray(dirty.metrics.distance)).all()


def test_fall_freezes_the_walker(s):
    """A walker released with its hip far too low falls at once and then stops changing."""
    p = Params.from_vector(jnp.asarray(_p(1)[0]))
    st = start.init(s, p)
    st = st.replace(data=st.data.replace(qpos=st.data.qpos.at[1].set(-0.5)))
    st1 = sim.run(s, st, p, 5)
    st2 = sim.run(s, st1, p, 50)
    assert bool(st1.metrics.fallen) and float(st1.metrics.fall_time) == pytest.approx(s.cfg.dt)
    np.testing.assert_array_equal(st1.data.qpos, st2.data.qpos)
    assert float(cost.cost(st2.metrics, s.cfg.mass)) == pytest.approx(10.0 / 0.1)


def test_achilles_node_force_balance_holds_during_a_rollout(s):
    """Achilles force = soleus fibre force (CE from its f_l, f_v and state) + AKP clutch force.

    The residual is zero up to the time discretization while the CE works inside its force-
    velocity range; it is not while the fibre is saturated (it cannot push, and it lengthens at
    most at its eccentric cap), which is rare under load.
    """
    _, out = jax.jit(lambda p: sim.record(s, Params.from_vector(p), 1600, every=1))(
        jnp.asarray(_p(1)[0])
    )
    achilles = np.asarray(out.unit_force[:, :, 7]) + np.asarray(out.unit_force[:, :, 6])
    residual = np.abs(np.asarray(out.node_residual))
    loaded = achilles > 200.0
    assert loaded.mean() > 0.3  # the soleus and the AKP clutch actually load the node
    ratio = residual[loaded] / achilles[loaded]
    assert np.median(ratio) < 1e-3
    assert np.mean(ratio < 0.02) > 0.95


def test_isometric_soleus_with_engaged_clutch_returns_what_it_stores():
    """l_CE fixed, AKP engaged, knee and ankle driven round a closed loop: zero net work, and the
    work done on the joints equals the elastic energy of the Achilles and AKP springs throughout."""
    p = jnp.asarray(_p(1)[0])
    k_a, k_akp = p[params.INDEX["k_achilles"]], p[params.INDEX["k_akp"]]
    phase = jnp.linspace(0.0, 2 * jnp.pi, 4001)
    q = jnp.stack([0.2 + 0 * phase, 0.3 - 0.25 * jnp.sin(phase), 0.1 * jnp.sin(phase)], -1)
    q2 = jnp.stack([q, q], 1)  # both legs
    l_opt = jnp.array([p[params.INDEX["l_opt_ap"]], muscle.HFL.l_opt, muscle.HEX.l_opt])
    l_ce = muscle.mtu_lengths(q2[0], l_opt) - jnp.array([muscle.SOL.l_slack, 0.1, 0.13]) - 0.002
    lengths0 = clutch.unit_lengths(q2[0], l_ce[:, 0])
    cl = clutch.init_state(lengths0, jnp.array([[0, 0, 0, 0, 1, 0]] * 2, bool))

    c = muscle.mtu_constants(Params.from_vector(p))

    def torques(qq):
        f_se, _, f_cl = muscle.tendon_forces(c, l_ce, qq, cl)
        ankle = muscle.soleus_torque(f_se[:, 0], qq[:, 2])
        return clutch.clutch_torques(f_cl).at[:, 2].add(ankle)[0], f_se[0, 0], f_cl[0, 4]

    tau, f_t, f_akp = jax.vmap(torques)(q2)
    dq = jnp.diff(q, axis=0)
    work_on = -jnp.cumsum(jnp.sum(0.5 * (tau[1:] + tau[:-1]) * dq, -1))  # work done on the springs
    energy = 0.5 * f_t**2 / k_a + 0.5 * f_akp**2 / k_akp
    assert float(f_t.max()) > 100.0
    np.testing.assert_allclose(work_on, energy[1:] - energy[0], atol=2e-3 * float(energy.max()))
    assert abs(float(work_on[-1])) < 1e-3 * float(energy.max())


def test_gradient_matches_central_differences_on_a_short_horizon():
    """x64, 50 steps (25 ms of loading response, before foot flat): d(W+/(m g D))/dp vs central
    differences."""
    with enable_x64():
        s64 = sim.build(sim.SimConfig(dt=0.0005, time_limit=1.0))
        x0 = jnp.asarray(params.to_normalized(params.defaults()), jnp.float64)

        def c_mt(x):
            m = sim.rollout(s64, Params.from_vector(params.to_physical(x)), 50).metrics
            return cost.cost_of_transport(m.work_ce, s64.cfg.mass, m.distance)

        g = jax.jit(jax.grad(c_mt))(x0)
        f = jax.jit(c_mt)
        assert np.isfinite(np.asarray(g)).all()
        h = 1e-5
        checked = 0
        for i in range(19):
            e = jnp.zeros(19).at[i].set(h)
            fd = (f(x0 + e) - f(x0 - e)) / (2 * h)
            if abs(float(fd)) > 1e-6 * abs(float(f(x0))):
                checked += 1
                assert float(g[i]) == pytest.approx(float(fd), rel=0.03), params.NAMES[i]
        assert checked >= 5


@pytest.mark.slow
def test_truncated_gradient_cuts_the_state_derivative_at_window_starts(s):
    """`window` = 20 of 40 steps: the same values, and the gradient of a rollout whose dynamic
    state (all but the accumulated metrics) is cut (`stop_gradient`) by hand at steps 0 and 20;
    not the full gradient, and not zero."""
    q0 = jnp.asarray(_p()[0])

    def work(q, window=0):
        return sim.rollout(s, Params.from_vector(q), 40, window=window).metrics.work_ce

    def by_hand(q):
        pp = Params.from_vector(q)

        def cut(st):
            return jax.lax.stop_gradient(st).replace(metrics=st.metrics)

        st = sim.run(s, cut(start.init(s, pp)), pp, 20)
        return sim.run(s, cut(st), pp, 20).metrics.work_ce

    both = jax.jit(
        lambda q: [jax.value_and_grad(f)(q) for f in (lambda q: work(q, 20), by_hand, work)]
    )
    (v_cut, g_cut), (v_hand, g_hand), (v_full, g_full) = both(q0)
    assert float(v_cut) == float(v_hand) == float(v_full) > 0.0
    np.testing.assert_allclose(g_cut, g_hand, rtol=1e-5, atol=1e-9)
    assert float(jnp.linalg.norm(g_cut - g_full)) > 1e-3 * float(jnp.linalg.norm(g_full))
