"""The trace format: per-sample signals of one rollout, as written to ``trace.npz``.

`arrays` turns a recorded `sim.Out` into the dictionary; `load` reads one back and checks its keys
and their shapes (`SHAPES`). The `power_*` arrays are the energy ledger's flows (model/ledger.py) of
the sampled step, in W, both legs summed. Samples run from t = 0 to the end of the rollout; per-leg
arrays are [T, 2, ...] with the orders of `vocab` (JOINTS, UNITS, MUSCLES, EVENTS).
"""

from __future__ import annotations

import zipfile
import zlib
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import jax
import numpy as np

from walkopt.model.vocab import CLUTCHES, EVENTS, JOINTS, LEGS, MUSCLES, UNITS

if TYPE_CHECKING:
    from walkopt.model.sim import Out
    from walkopt.model.state import SimConfig

TRACE_KEYS = (
    "t",
    "dt_sample",
    "qpos",
    "qvel",
    "joint_angle",
    "joint_torque",
    "unit_force",
    "unit_engaged",
    "activation",
    "fsm",
    "events",
    "grf",
    "com_x",
    "hat_pitch",
    "mass",
    "height",
)


# The size of each named axis; "sample" is the trace's own length, that of `t`.
AXES = {
    "leg": len(LEGS),
    "joint": len(JOINTS),  # also one state machine per joint (fsm)
    "unit": len(UNITS),
    "muscle": len(MUSCLES),
    "clutch": len(CLUTCHES),
    "event": len(EVENTS),
    "coordinate": 3 + len(LEGS) * len(JOINTS),  # x, z, pitch, then each leg's joints
    "force": 2,  # (F_x, F_y)
}
# Every array of the format by its axes (() a scalar); keys not in TRACE_KEYS are optional.
SHAPES: dict[str, tuple[str, ...]] = {
    "t": ("sample",),
    "dt_sample": (),
    "qpos": ("sample", "coordinate"),
    "qvel": ("sample", "coordinate"),
    "joint_angle": ("sample", "leg", "joint"),
    "joint_torque": ("sample", "leg", "joint"),
    "unit_force": ("sample", "leg", "unit"),
    "unit_engaged": ("sample", "leg", "unit"),
    "activation": ("sample", "leg", "muscle"),
    "ce_power": ("sample", "leg", "muscle"),
    "fsm": ("sample", "leg", "joint"),
    "events": ("sample", "leg", "event"),
    "grf": ("sample", "leg", "force"),
    "cop_x": ("sample", "leg"),
    "com_x": ("sample",),
    "hat_pitch": ("sample",),
    "node_residual": ("sample", "leg"),
    "hill_residual": ("sample", "leg", "muscle"),
    "mass": (),
    "height": (),
    "fell": (),
    "gait_cycles": (),
    "power_mtu": ("sample", "muscle"),
    "power_clutch": ("sample", "clutch"),
    "power_stops": ("sample",),
    "power_ankle_pd": ("sample",),
    "power_ground_normal": ("sample",),
    "power_ground_friction": ("sample",),
    "power_ground_stiction": ("sample",),
    "power_ce_pos": ("sample", "muscle"),
    "power_ce_neg": ("sample", "muscle"),
    "power_pe": ("sample", "muscle"),
    "power_be": ("sample", "muscle"),
}
FLAGS = ("unit_engaged", "events", "fell")  # boolean arrays; all others are numbers
POSITIVE = ("dt_sample", "mass", "height")  # scalars that must be positive and finite


class TraceError(ValueError):
    """A trace file or trace that cannot be analysed (missing file or key, a wrong shape, too few
    gait cycles)."""


def load(path: str | Path) -> dict[str, np.ndarray]:
    """Read ``trace.npz`` into a dict; raises TraceError naming the file and the missing or
    malformed key."""
    path = Path(path)
    if not path.exists():
        raise TraceError(f"trace file not found: {path}")
    if not path.is_file():
        raise TraceError(f"trace file {path} is not a file")
    foreign = f"{path} is not a walkopt trace file"
    try:
        loaded = np.load(path, allow_pickle=False)
        trace = None  # a bare .npy array
        if isinstance(loaded, np.lib.npyio.NpzFile):
            with loaded:
                trace = {k: np.asarray(loaded[k]) for k in loaded.files}
    except OSError as err:
        raise TraceError(f"cannot read trace file {path}: {err.strerror or err}") from err
    except (EOFError, zipfile.BadZipFile, zlib.error) as err:
        raise TraceError(f"cannot read trace file {path}: torn or not an archive ({err})") from err
    except ValueError as err:  # pickled objects (numpy's guess for any unknown format)
        raise TraceError(f"{foreign} (not an .npz archive of plain arrays)") from err
    if trace is None:
        raise TraceError(f"{foreign} (one array, not an .npz archive of arrays)")
    missing = [k for k in TRACE_KEYS if k not in trace]
    if len(missing) == len(TRACE_KEYS):
        raise TraceError(
            f"{foreign} (none of the trace keys; its keys: {', '.join(trace) or 'none'})"
        )
    if missing:
        raise TraceError(f"trace file {path} lacks key(s): {', '.join(missing)}")
    problem = check(trace)
    if problem:
        raise TraceError(f"trace file {path}: {problem}")
    return trace


def check(trace: Mapping[str, np.ndarray]) -> str | None:
    """What is wrong with a trace's arrays (shape, kind, scale; the first problem), or None."""
    t = np.asarray(trace["t"])
    if t.ndim != 1 or t.size < 2 or t.dtype.kind not in "iuf":
        return f"t holds {t.dtype} of shape {t.shape}, expected at least 2 times (sample,)"
    sizes = {**AXES, "sample": t.size}
    for key, axes in SHAPES.items():
        if key not in trace:
            continue
        value = np.asarray(trace[key])
        expected = tuple(sizes[a] for a in axes)
        if value.shape != expected:
            named = f" = ({', '.join(axes)})" if axes else " (a scalar)"
            return f"{key} has shape {value.shape}, expected {expected}{named}"
        if value.dtype.kind not in ("b" if key in FLAGS else "biuf"):
            return (
                f"{key} holds {value.dtype}, expected {'booleans' if key in FLAGS else 'numbers'}"
            )
    late = ~(np.diff(t) > 0.0)
    if late.any():
        i = int(np.argmax(late)) + 1
        return f"t does not increase: sample {i} is at {t[i]} s, after {t[i - 1]} s"
    for key in POSITIVE:
        if not (np.isfinite(trace[key]) and trace[key] > 0.0):
            return f"{key} must be a positive number, found {trace[key]}"
    return None


def arrays(cfg: SimConfig, out: Out, every: int) -> dict[str, np.ndarray]:
    """A recorded `Out` (one sample every `every` steps) -> the trace dictionary."""
    o = type(out)(*(jax.tree.map(np.asarray, x) for x in out))
    n = o.qpos.shape[0]
    dt = cfg.dt * every
    return {
        "t": np.arange(n) * dt,
        "dt_sample": np.float64(dt),
        "qpos": o.qpos,
        "qvel": o.qvel,
        "joint_angle": o.qpos[:, 3:].reshape(n, 2, 3),
        "joint_torque": o.joint_torque,
        "unit_force": o.unit_force,
        "unit_engaged": o.unit_engaged,
        "activation": o.activation,
        "ce_power": o.ce_power,
        "fsm": o.fsm,
        "events": o.events,
        "grf": o.grf,
        "cop_x": o.cop_x,
        "com_x": o.com_x,
        "hat_pitch": o.qpos[:, 2],
        "node_residual": o.node_residual,
        "hill_residual": o.hill_residual,
        "mass": np.float64(cfg.mass),
        "height": np.float64(cfg.height),
        **{f"power_{k}": v / cfg.dt for k, v in vars(o.flows).items()},
    }
