"""The step's rigid-body update (`model.dynamics.euler`) against MuJoCo C as the oracle."""

import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from walkopt.model import body, dynamics
from walkopt.model.body import mjx

STEPS = 200
QPOS0 = np.array([0.0, 0.01, 0.1, 0.3, 0.2, -0.1, -0.2, 0.1, 0.05])
QVEL0 = np.array([1.2, -0.1, 0.3, 1.0, -2.0, 0.5, -1.0, 1.5, -0.5])


def _forces(model: mujoco.MjModel) -> np.ndarray:
    """Smooth applied generalized forces [STEPS, 9] that move every joint."""
    t = np.arange(STEPS)[:, None] * model.opt.timestep
    amp = np.array([20.0, 30.0, 10.0, 30.0, 20.0, 10.0, 40.0, 15.0, 50.0])
    return amp * np.sin(2 * np.pi * np.linspace(2.0, 6.0, 9) * t + np.arange(9))


@pytest.mark.parametrize("damped", [False, True])
def test_euler_step_matches_mujoco_c(damped: bool) -> None:
    """200 steps: D = 0 against mj_step (Euler); a diagonal D against mj_step with that joint
    damping: MuJoCo's Euler integrator applies its force -D qvel and treats it implicitly,
    (M + dt D) qacc = f - c - D qvel, which is `euler` with D and the force f - D qvel."""
    model = body.mj_model()
    damping = np.linspace(5.0, 60.0, 9) if damped else np.zeros(9)
    qfrc = _forces(model)
    oracle = body.mj_model()
    oracle.dof_damping[:] = damping
    data = mujoco.MjData(oracle)
    data.qpos[:], data.qvel[:] = QPOS0, QVEL0
    ref = np.empty((STEPS, 2, 9))
    for k in range(STEPS):
        data.qfrc_applied[:] = qfrc[k]
        mujoco.mj_step(oracle, data)
        ref[k] = data.qpos, data.qvel

    mx = mjx.put_model(model)  # no damping in the model: D enters the step only
    d0 = mjx.make_data(mx).replace(qpos=jnp.asarray(QPOS0), qvel=jnp.asarray(QVEL0))
    big_d = jnp.diag(jnp.asarray(damping, jnp.float32))

    @jax.jit
    def rollout(d: mjx.Data, forces: jax.Array) -> jax.Array:
        def step(d: mjx.Data, f: jax.Array) -> tuple[mjx.Data, jax.Array]:
            d = dynamics.euler(mx, d, f - big_d @ d.qvel, big_d, model.opt.timestep)[0]
            return d, jnp.stack([d.qpos, d.qvel])

        return jax.lax.scan(step, d, forces)[1]

    out = np.asarray(rollout(d0, jnp.asarray(qfrc, jnp.float32)))
    assert np.abs(ref[-1, 0] - QPOS0).max() > 0.1  # the model actually moved
    np.testing.assert_allclose(out[:, 0], ref[:, 0], atol=1e-4, rtol=0)
    np.testing.assert_allclose(out[:, 1], ref[:, 1], atol=2e-3, rtol=0)


def test_smooth_gives_mass_matrix_bias_and_com_of_mujoco_c() -> None:
    """The mass matrix, bias forces and the whole-body centre of mass at a moving pose."""
    model = body.mj_model()
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = QPOS0, QVEL0
    mujoco.mj_forward(model, data)
    full = np.zeros((9, 9))
    mujoco.mj_fullM(model, data, full)
    mx = mjx.put_model(model)
    d = mjx.make_data(mx).replace(qpos=jnp.asarray(QPOS0), qvel=jnp.asarray(QVEL0))
    d = jax.jit(dynamics.smooth)(mx, d)
    np.testing.assert_allclose(np.asarray(mjx.full_m(mx, d)), full, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(np.asarray(d.qfrc_bias), data.qfrc_bias, rtol=1e-4, atol=1e-3)
    np.testing.assert_allclose(np.asarray(d.subtree_com[1]), data.subtree_com[1], atol=1e-6)


def test_mass_matrix_and_ground_damping_keep_the_branch_pattern() -> None:
    """Off the tree's branch pattern (the two legs' dofs) MuJoCo C's mass matrix is exactly zero at
    random poses, and so is the model's ground damping J^T c J: the pattern the solve relies on."""
    from walkopt.model import sim

    model = body.mj_model()
    pattern = dynamics.branch_pattern(tuple(model.dof_parentid))
    assert (~pattern).sum() == 18  # the 3 x 3 blocks that couple one leg's joints to the other's
    data, full = mujoco.MjData(model), np.zeros((9, 9))
    rng = np.random.default_rng(0)
    s = sim.build()
    for _ in range(5):
        data.qpos[:] = QPOS0 + rng.normal(0.0, 0.5, 9)
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, full)
        assert np.all(full[~pattern] == 0.0)
        jac = np.asarray(
            jax.jacfwd(lambda q: sim.kinematics.site_positions(s.geo, q))(
                jnp.asarray(data.qpos, jnp.float32)
            )
        )
        c = rng.uniform(0.0, 1e4, (4, 2))
        assert np.all(np.einsum("pci,pc,pcj->ij", jac, c, jac)[~pattern] == 0.0)


def _branch_systems(size: int) -> tuple[jax.Array, jax.Array]:
    """`size` symmetric positive definite systems M + dt J^T c J of the walker at random poses."""
    model, rng = body.mj_model(), np.random.default_rng(1)
    pattern = dynamics.branch_pattern(tuple(model.dof_parentid))
    data, full = mujoco.MjData(model), np.zeros((9, 9))
    a = np.empty((size, 9, 9))
    for k in range(size):
        data.qpos[:] = QPOS0 + rng.normal(0.0, 0.5, 9)
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, full)
        jac = rng.normal(size=(2, 9)) * pattern[3 + 3 * (k % 2)]  # a point on one leg
        a[k] = full + 5e-4 * jac.T @ np.diag(rng.uniform(0.0, 1e5, 2)) @ jac
    return jnp.asarray(a, jnp.float32), jnp.asarray(rng.normal(size=(size, 9)), jnp.float32)


def test_solve_matches_a_dense_solve_in_value_and_gradient() -> None:
    """The unrolled Cholesky against float64 numpy (value) and `jnp.linalg.solve` (gradient
    through both operands) on the walker's own systems, under `vmap`."""
    a, b = _branch_systems(64)
    parent = tuple(body.mj_model().dof_parentid)
    w = jnp.linspace(-1.0, 1.0, 9)

    def loss(fn, a, b):
        return jnp.sum(jax.vmap(fn)(a, b) * w)

    x = np.asarray(jax.jit(jax.vmap(lambda a, b: dynamics.solve(a, b, parent)))(a, b))
    ref = np.linalg.solve(np.asarray(a, np.float64), np.asarray(b, np.float64)[..., None])[..., 0]
    np.testing.assert_allclose(x, ref, rtol=1e-4, atol=1e-4 * np.abs(ref).max())
    ours = jax.jit(
        jax.grad(lambda a, b: loss(lambda a, b: dynamics.solve(a, b, parent), a, b), (0, 1))
    )(a, b)
    dense = jax.jit(jax.grad(lambda a, b: loss(jnp.linalg.solve, a, b), (0, 1)))(a, b)
    for g, h in zip(ours, dense, strict=True):
        np.testing.assert_allclose(
            np.asarray(g), np.asarray(h), rtol=2e-3, atol=2e-3 * np.abs(np.asarray(h)).max()
        )


LARGE_BATCH = """
import jax, jax.numpy as jnp
from walkopt.model import params, sim
from walkopt.opt.sharding import population_sharding
s = sim.build(sim.SimConfig(time_limit=0.05))
batch = jax.device_put(jnp.tile(jnp.asarray(params.defaults(), jnp.float32), (1024, 1)),
                       population_sharding(1024))
out = jax.jit(jax.vmap(lambda q: sim.rollout(s, params.Params.from_vector(q))))(batch)
print(jax.device_count(), bool(jnp.isfinite(out.data.qpos).all()))
"""


@pytest.mark.slow  # 1024 walkers in one call
def test_a_batch_of_512_walkers_per_host_device_steps() -> None:
    """1024 walkers on 2 host devices in one call (with a LAPACK LU of 512 systems per device in one
    call this never finished: its thread-pool fan-out waited on threads busy with the step)."""
    env = {**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=2"}
    done = subprocess.run(
        [sys.executable, "-c", LARGE_BATCH],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split() == ["2", "True"]
