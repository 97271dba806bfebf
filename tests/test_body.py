"""Tests of the walker body: anthropometry, MJCF structure, sign conventions, MJX vs MuJoCo C."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx

from walkopt import body as body_cli
from walkopt.model import body

H, M = 1.87, 81.9


def _limb(height: float, mass: float, mass_f: float, len_f: float, com_f: float, rg_f: float):
    """(mass, length, COM from proximal, inertia) of a de Leva limb segment, by hand."""
    length = len_f * height
    m = mass_f * mass
    return m, length, com_f * length, m * (rg_f * length) ** 2


def _hat(height: float, mass: float):
    """(mass, COM above the hip, inertia) of trunk + head + 2 arms, by hand."""
    lt, lh, lua, lfa, lha = (f * height for f in (0.3055, 0.1168, 0.1618, 0.1545, 0.0495))
    # (mass fraction, COM height above the hip, length, rg fraction)
    parts = [
        (0.4346, lt - 0.4486 * lt, lt, 0.347),
        (0.0694, lt + lh - 0.5976 * lh, lh, 0.376),
        (2 * 0.0271, lt - 0.5772 * lua, lua, 0.269),
        (2 * 0.0162, lt - lua - 0.4574 * lfa, lfa, 0.265),
        (2 * 0.0061, lt - lua - lfa - 0.79 * lha, lha, 0.513),
    ]
    m = sum(f for f, *_ in parts) * mass
    z = sum(f * z for f, z, *_ in parts) * mass / m
    inertia = sum(f * mass * ((rg * L) ** 2 + (zi - z) ** 2) for f, zi, L, rg in parts)
    return m, z, inertia


def _kinematics(model: mujoco.MjModel, **qpos: float) -> mujoco.MjData:
    """MjData after mj_kinematics with the named joints set."""
    data = mujoco.MjData(model)
    for name, value in qpos.items():
        data.qpos[model.joint(name).qposadr[0]] = value
    mujoco.mj_kinematics(model, data)
    return data


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return body.mj_model()


@pytest.mark.parametrize("height,mass", [(1.87, 81.9), (1.60, 55.0)])
def test_total_mass_matches_subject(height: float, mass: float) -> None:
    model = body.mj_model(height, mass)
    assert model.body_mass.sum() == pytest.approx(mass, rel=1e-3)
    seg = body.segments(height, mass)
    legs = 2 * (seg["thigh"].mass + seg["shank"].mass + seg["foot"].mass)
    assert seg["hat"].mass + legs == pytest.approx(mass, rel=1e-12)


def test_structure(model: mujoco.MjModel) -> None:
    assert model.nq == model.nv == 9
    assert tuple(model.joint(i).name for i in range(model.njnt)) == body.JOINTS
    assert [model.joint(j).qposadr[0] for j in body.JOINTS] == list(range(9))
    assert tuple(model.site(i).name for i in range(model.nsite)) == body.SITES
    assert tuple(model.body(i).name for i in range(1, model.nbody)) == body.BODIES
    assert not model.jnt_limited.any()
    assert not model.dof_damping.any() and not model.dof_armature.any()
    assert model.nu == 0
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    assert model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    np.testing.assert_allclose(model.opt.gravity, [0, 0, -9.81])
    assert model.opt.timestep == 0.0005
    assert not model.geom_contype.any() and not model.geom_conaffinity.any()
    # All rotations about y and the root slides in x and z: the dynamics are planar.
    hinges = model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE
    np.testing.assert_allclose(np.abs(model.jnt_axis[hinges]), [[0, 1, 0]] * 7)


def test_segment_masses_lengths_com_inertia(model: mujoco.MjModel) -> None:
    thigh = _limb(H, M, 0.1416, 0.2425, 0.4095, 0.329)
    shank = _limb(H, M, 0.0433, 0.2493, 0.4395, 0.246)
    foot = _limb(H, M, 0.0137, 0.1482, 0.4415, 0.245)
    hat_m, hat_z, hat_i = _hat(H, M)
    assert hat_m == pytest.approx(0.6028 * M)
    seg = body.segments(H, M)
    for name, ref in (("thigh", thigh), ("shank", shank), ("foot", foot)):
        s = seg[name]
        np.testing.assert_allclose((s.mass, s.length, s.com, s.inertia), ref, rtol=1e-9)
    np.testing.assert_allclose((seg["hat"].mass, seg["hat"].com, seg["hat"].inertia),
                               (hat_m, hat_z, hat_i), rtol=1e-9)  # fmt: skip

    data = _kinematics(model)
    hip_z = 0.2425 * H + 0.2493 * H + 0.039 * H
    for leg in body.LEGS:
        hip, knee, ankle = (data.body(f"{b}_{leg}").xpos for b in ("thigh", "shank", "foot"))
        assert hip[2] == pytest.approx(hip_z)
        assert np.linalg.norm(knee - hip) == pytest.approx(thigh[1])
        assert np.linalg.norm(ankle - knee) == pytest.approx(shank[1])
        heel, toe = data.site(f"heel_{leg}").xpos, data.site(f"toe_{leg}").xpos
        np.testing.assert_allclose([heel[2], toe[2]], 0, atol=1e-12)  # soles on the ground
        assert toe[0] - heel[0] == pytest.approx(0.75 * foot[1])
        assert ankle[0] - heel[0] == pytest.approx(0.18 * foot[1])
        # COMs: thigh and shank on the segment axis, foot on the heel-toe line.
        com = {b: data.body(f"{b}_{leg}").xipos[[0, 2]] for b in ("thigh", "shank", "foot")}
        np.testing.assert_allclose(com["thigh"], [0, hip_z - thigh[2]], atol=1e-12)
        np.testing.assert_allclose(com["shank"], [0, knee[2] - shank[2]], atol=1e-12)
        np.testing.assert_allclose(com["foot"], [heel[0] + foot[2], 0], atol=1e-12)
        for name, ref in (("thigh", thigh), ("shank", shank), ("foot", foot)):
            b = model.body(f"{name}_{leg}")
            assert b.mass[0] == pytest.approx(ref[0])
            np.testing.assert_allclose(b.inertia, ref[3])
    np.testing.assert_allclose(data.body("hat").xipos, [0, 0, hip_z + hat_z])
    assert model.body("hat").mass[0] == pytest.approx(hat_m)
    np.testing.assert_allclose(model.body("hat").inertia, hat_i)


def test_joint_sign_conventions(model: mujoco.MjModel) -> None:
    rest = _kinematics(model)
    hip = _kinematics(model, hip_r=0.3)
    knee = _kinematics(model, knee_r=0.3)
    ankle = _kinematics(model, ankle_r=0.2)
    pitch = _kinematics(model, root_pitch=0.2)
    thigh_len, shank_len = 0.2425 * H, 0.2493 * H
    assert hip.body("shank_r").xpos[0] == pytest.approx(thigh_len * np.sin(0.3))
    assert hip.body("shank_l").xpos[0] == pytest.approx(0)  # the other leg does not move
    assert knee.body("foot_r").xpos[0] == pytest.approx(-shank_len * np.sin(0.3))
    toe_x = 0.57 * 0.1482 * H
    h_a = 0.039 * H
    rise = toe_x * np.sin(0.2) + h_a * (1 - np.cos(0.2))
    assert ankle.site("toe_r").xpos[2] - rest.site("toe_r").xpos[2] == pytest.approx(rise)
    assert pitch.body("hat").xipos[0] == pytest.approx(_hat(H, M)[1] * np.sin(0.2))


def test_mjx_matches_mujoco_c(model: mujoco.MjModel) -> None:
    """200 Euler steps with smooth applied generalized forces: MJX (float32) vs MuJoCo C."""
    steps = 200
    qpos0 = np.array([0.0, 0.01, 0.1, 0.3, 0.2, -0.1, -0.2, 0.1, 0.05])
    qvel0 = np.array([1.2, -0.1, 0.3, 1.0, -2.0, 0.5, -1.0, 1.5, -0.5])
    t = np.arange(steps)[:, None] * model.opt.timestep
    amp = np.array([20.0, 30.0, 10.0, 30.0, 20.0, 10.0, 40.0, 15.0, 50.0])
    freq = np.linspace(2.0, 6.0, 9)
    qfrc = amp * np.sin(2 * np.pi * freq * t + np.arange(9))

    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = qpos0, qvel0
    ref = np.empty((steps, 9))
    for k in range(steps):
        data.qfrc_applied[:] = qfrc[k]
        mujoco.mj_step(model, data)
        ref[k] = data.qpos

    mx = mjx.put_model(model)
    dx = mjx.make_data(mx).replace(qpos=jnp.asarray(qpos0), qvel=jnp.asarray(qvel0))

    @jax.jit
    def rollout(d: mjx.Data, forces: jax.Array) -> jax.Array:
        def step(d: mjx.Data, f: jax.Array) -> tuple[mjx.Data, jax.Array]:
            d = mjx.step(mx, d.replace(qfrc_applied=f))
            return d, d.qpos

        return jax.lax.scan(step, d, forces)[1]

    qpos = np.asarray(rollout(dx, jnp.asarray(qfrc)))
    assert qpos.dtype == np.float32
    assert np.abs(ref[-1] - qpos0).max() > 0.1  # the model actually moved
    np.testing.assert_allclose(qpos, ref, atol=1e-4, rtol=0)


def test_cli_writes_loadable_model(tmp_path, capsys) -> None:
    out = tmp_path / "walker.xml"
    assert (
        body_cli.main(
            ["--out", str(out), "--height", "1.6", "--mass", "55", "--timestep", "2.5e-4"]
        )
        == 0
    )
    assert str(out) in capsys.readouterr().out
    model = mujoco.MjModel.from_xml_path(str(out))
    assert model.nq == model.nv == 9
    assert tuple(model.site(i).name for i in range(model.nsite)) == body.SITES
    assert model.opt.timestep == 2.5e-4
    assert model.body_mass.sum() == pytest.approx(55.0, rel=1e-3)


@pytest.mark.parametrize(
    ("bad", "why"),
    [
        (["--height", "-1"], "--height: must be >= 1.0, got -1.0"),
        (["--height", "inf"], "--height: Input should be a finite number"),
        (["--height", "100"], "--height: must be <= 2.5, got 100.0"),
        (["--mass", "abc"], "--mass: not a number: 'abc'"),
        (["--mass", "1e308"], "--mass: must be <= 200.0, got 1e+308"),
        (["--timestep", "0"], "--timestep: must be >= 1e-05, got 0.0"),
        (["--timestep", "0.002"], "--timestep: must be <= 0.001, got 0.002"),
    ],
)
def test_cli_holds_values_to_the_configs_bounds(tmp_path, capsys, bad: list[str], why) -> None:
    # the bounds of subject.height_m, subject.mass_kg and simulation.timestep_s: no MJCF of
    # inf / NaN values that MuJoCo then refuses
    out = tmp_path / "walker.xml"
    assert body_cli.main(["--out", str(out), *bad]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("walkopt.body: error: argument --")
    assert why in err
    assert not out.exists()
