"""OpenSim files of a trace: the motion as a `.mot` of coordinates, the ground reaction forces as a
`.sto`, so a SCONE or OpenSim user can load the gait in the tools they already use.

Both are OpenSim Storage files (a header ending in `endheader`, then a tab-separated table with a
`time` column), in OpenSim's ground frame: x forward, y up, z to the right.

- `motion.mot` (angles in degrees, `inDegrees=yes`), the coordinate names and signs of gait2392 and
  SCONE's H0918 models: `pelvis_tx`, `pelvis_ty` (the hip joint's position, m), `pelvis_tilt`
  (rotation about z: a forward lean of the trunk is negative), `hip_flexion_r/l` (flexion +),
  `knee_angle_r/l` (extension +, so flexion is negative, as in gait2392), `ankle_angle_r/l`
  (dorsiflexion +). The model's HAT stands for pelvis, trunk, head and arms together.
- `grf.sto`: per foot `{r,l}_ground_force_v{x,y,z}` (N), the point of application
  `{r,l}_ground_force_p{x,y,z}` (m: the centre of pressure on the ground, the foot's lateral
  offset in z) and `{r,l}_ground_torque_{x,y,z}` (N·m, zero: the contact has no free moment); a
  foot without load has zero force and its last centre of pressure.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from walkopt.model import body
from walkopt.model.trace import TraceError

LEGS = ("r", "l")
MOTION, FORCES = "motion.mot", "grf.sto"


def coordinates(trace: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The trace's motion as OpenSim coordinates (deg, and m for the translations)."""
    qpos = np.asarray(trace["qpos"], np.float64)
    angle = np.degrees(np.asarray(trace["joint_angle"], np.float64))  # [T, 2, 3] hip, knee, ankle
    out = {
        "pelvis_tx": qpos[:, 0],
        "pelvis_ty": qpos[:, 1] + body.standing_hip_height(float(trace["height"])),
        "pelvis_tilt": -np.degrees(qpos[:, 2]),
    }
    for i, leg in enumerate(LEGS):
        out[f"hip_flexion_{leg}"] = angle[:, i, 0]
        out[f"knee_angle_{leg}"] = -angle[:, i, 1]
        out[f"ankle_angle_{leg}"] = angle[:, i, 2]
    return out


def ground_forces(trace: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The trace's ground reaction forces per foot as OpenSim external-load columns."""
    if "cop_x" not in trace:
        raise TraceError("the trace has no centre of pressure (cop_x); re-run the search")
    grf = np.asarray(trace["grf"], np.float64)  # [T, 2, 2] (F_x, F_y) per foot
    cop = np.asarray(trace["cop_x"], np.float64)  # [T, 2], NaN without load
    out: dict[str, np.ndarray] = {}
    zero = np.zeros(grf.shape[0])
    for i, leg in enumerate(LEGS):
        loaded = np.isfinite(cop[:, i])
        px = _hold_last(cop[:, i], loaded)
        side = body.LEG_Y_OFFSET * (1.0 if leg == "r" else -1.0)
        out[f"{leg}_ground_force_vx"] = np.where(loaded, grf[:, i, 0], 0.0)
        out[f"{leg}_ground_force_vy"] = np.where(loaded, grf[:, i, 1], 0.0)
        out[f"{leg}_ground_force_vz"] = zero
        out[f"{leg}_ground_force_px"] = px
        out[f"{leg}_ground_force_py"] = zero
        out[f"{leg}_ground_force_pz"] = np.full_like(zero, side)
    for leg in LEGS:
        for axis in "xyz":
            out[f"{leg}_ground_torque_{axis}"] = zero
    return out


def _hold_last(x: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """x with each invalid sample replaced by the last valid one before it (the first valid one
    before any; 0 if none is valid)."""
    if not valid.any():
        return np.zeros_like(x)
    idx = np.where(valid, np.arange(x.size), 0)
    np.maximum.accumulate(idx, out=idx)
    held = x[idx]
    return np.where(np.arange(x.size) < np.argmax(valid), x[np.argmax(valid)], held)


def storage_text(name: str, t: np.ndarray, columns: Mapping[str, np.ndarray], degrees: bool) -> str:
    """An OpenSim Storage (.mot / .sto) file: header, then time and the columns, tab-separated."""
    names = ["time", *columns]
    table = np.column_stack([t, *columns.values()])
    header = (
        f"{name}\nversion=1\nnRows={table.shape[0]}\nnColumns={table.shape[1]}\n"
        f"inDegrees={'yes' if degrees else 'no'}\nendheader\n"
    )
    rows = "\n".join("\t".join(f"{v:.8g}" for v in row) for row in table)
    return header + "\t".join(names) + "\n" + rows + "\n"


def opensim_files(trace: Mapping[str, np.ndarray]) -> dict[str, str]:
    """The texts of motion.mot and grf.sto of the trace, by file name."""
    t = np.asarray(trace["t"], np.float64)
    return {
        MOTION: storage_text("walkopt motion", t, coordinates(trace), degrees=True),
        FORCES: storage_text("walkopt ground reaction forces", t, ground_forces(trace), False),
    }
