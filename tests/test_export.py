"""OpenSim export: a recorded rollout as motion.mot and grf.sto, read back with a plain parser."""

from __future__ import annotations

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from walkopt.analysis import export
from walkopt.model import body, kinematics, params, sim, trace
from walkopt.model.params import Params
from walkopt.model.trace import TraceError

EVERY = 4


SIM = sim.build(sim.SimConfig(time_limit=0.8))


@pytest.fixture(scope="module")
def recorded() -> dict[str, np.ndarray]:
    """0.8 s of the default set's walk from the start state (a step and a half)."""
    s = SIM
    p = Params.from_vector(jnp.asarray(params.defaults(), jnp.float32))
    _, out = jax.jit(lambda p: sim.record(s, p, every=EVERY))(p)
    return trace.arrays(s.cfg, out, EVERY)


def write_opensim(recorded: dict[str, np.ndarray], folder: Path) -> tuple[Path, Path]:
    """motion.mot and grf.sto of a trace, written into `folder`."""
    for name, text in export.opensim_files(recorded).items():
        (folder / name).write_text(text)
    return folder / export.MOTION, folder / export.FORCES


def read_storage(path: Path) -> tuple[dict[str, str], list[str], np.ndarray]:
    """(header fields, column names, table) of an OpenSim Storage file, by hand."""
    lines = path.read_text().splitlines()
    end = lines.index("endheader")
    fields = dict(line.split("=", 1) for line in lines[1:end])
    names = lines[end + 1].split("\t")
    table = np.array([[float(v) for v in line.split("\t")] for line in lines[end + 2 :]])
    return {"name": lines[0], **fields}, names, table


def test_motion_file_has_opensim_header_columns_and_signs(recorded, tmp_path):
    motion, _ = write_opensim(recorded, tmp_path)
    header, names, table = read_storage(motion)
    assert header["version"] == "1" and header["inDegrees"] == "yes"
    assert int(header["nRows"]) == table.shape[0] == recorded["t"].size
    assert int(header["nColumns"]) == table.shape[1] == len(names) == 10
    assert names[0] == "time" and {"pelvis_tilt", "hip_flexion_r", "knee_angle_l"} <= set(names)
    col = {n: table[:, i] for i, n in enumerate(names)}
    np.testing.assert_allclose(col["time"], recorded["t"], atol=1e-7)
    q = recorded["qpos"]
    hip = body.standing_hip_height(float(recorded["height"]))
    np.testing.assert_allclose(col["pelvis_ty"], q[:, 1] + hip, rtol=1e-6, atol=1e-6)
    assert 0.7 * hip < col["pelvis_ty"].min() and col["pelvis_ty"].max() < 1.05 * hip
    np.testing.assert_allclose(col["pelvis_tilt"], -np.degrees(q[:, 2]), atol=1e-5)
    # gait2392: knee flexion is negative; the model's knee (flexion +) is -knee_angle
    np.testing.assert_allclose(col["knee_angle_r"], -np.degrees(q[:, 4]), atol=1e-5)
    np.testing.assert_allclose(col["ankle_angle_l"], np.degrees(q[:, 8]), atol=1e-5)
    assert np.median(col["knee_angle_r"]) < 0.0  # a walking knee is flexed most of the time


def test_force_file_carries_the_ground_reaction_at_the_centre_of_pressure(recorded, tmp_path):
    _, forces = write_opensim(recorded, tmp_path)
    header, names, table = read_storage(forces)
    assert header["inDegrees"] == "no" and len(names) == 1 + 2 * 9
    col = {n: table[:, i] for i, n in enumerate(names)}
    grf = recorded["grf"]
    loaded = np.isfinite(recorded["cop_x"][:, 1])
    assert loaded.any() and (~loaded).any()  # the left foot pushes off and swings
    np.testing.assert_allclose(col["l_ground_force_vy"][loaded], grf[loaded, 1, 1], rtol=1e-6)
    np.testing.assert_allclose(col["l_ground_force_vx"][loaded], grf[loaded, 1, 0], rtol=1e-6)
    assert np.all(col["l_ground_force_vy"][~loaded] == 0.0)
    # double support at the start: both feet carry body weight together
    weight = float(recorded["mass"]) * 9.81
    total = col["r_ground_force_vy"] + col["l_ground_force_vy"]
    assert 0.5 * weight < np.median(total) < 1.5 * weight
    # the centre of pressure lies between the foot's heel and ball while it is loaded
    sites = jax.vmap(lambda q: kinematics.site_positions(SIM.geo, q))(jnp.asarray(recorded["qpos"]))
    heel, ball = np.asarray(sites[:, 2, 0]), np.asarray(sites[:, 3, 0])
    px = col["l_ground_force_px"]
    assert np.all((px[loaded] >= heel[loaded] - 1e-4) & (px[loaded] <= ball[loaded] + 1e-4))
    assert np.all(col["r_ground_force_pz"] == body.LEG_Y_OFFSET)
    assert np.all(col["l_ground_force_pz"] == -body.LEG_Y_OFFSET)
    assert not np.isnan(table).any()


def test_hold_last_fills_unloaded_samples():
    x = np.array([np.nan, np.nan, 1.0, 2.0, np.nan, np.nan, 3.0, np.nan])
    held = export._hold_last(x, np.isfinite(x))
    np.testing.assert_array_equal(held, [1.0, 1.0, 1.0, 2.0, 2.0, 2.0, 3.0, 3.0])
    assert np.all(export._hold_last(np.full(3, np.nan), np.zeros(3, bool)) == 0.0)


def test_a_trace_without_centre_of_pressure_is_refused(recorded):
    old = {k: v for k, v in recorded.items() if k != "cop_x"}
    with pytest.raises(TraceError, match="cop_x"):
        export.ground_forces(old)


def test_a_recorded_trace_has_the_shapes_the_format_names(recorded):
    """Every array a rollout records is one of the trace format's, of the shape it names, so
    `trace.load` takes what the search writes (and refuses a wrong shape)."""
    assert set(recorded) <= set(trace.SHAPES)
    assert trace.check(recorded) is None
    wrong = {**recorded, "power_clutch": recorded["power_clutch"][:, :5]}
    assert trace.check(wrong).startswith("power_clutch has shape")
