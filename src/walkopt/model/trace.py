"""The trace format: per-sample signals of one rollout, as written to ``trace.npz``.

`arrays` turns a recorded `sim.Out` into the dictionary; `load` reads one back and checks its keys.
The `power_*` arrays are the energy ledger's flows (model/ledger.py) of the sampled step, in W.
Samples run from t = 0 to the end of the rollout; per-leg arrays are [T, 2, ...] with the orders
of `vocab` (JOINTS, UNITS, MUSCLES, EVENTS).
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from typing import TYPE_CHECKING

import jax
import numpy as np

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


class TraceError(ValueError):
    """A trace file or trace that cannot be analysed (missing file or key, too few gait cycles)."""


def load(path: str | Path) -> dict[str, np.ndarray]:
    """Read ``trace.npz`` into a dict; raises TraceError naming the missing file or key."""
    path = Path(path)
    if not path.is_file():
        raise TraceError(f"trace file not found: {path}")
    try:
        with np.load(path, allow_pickle=False) as npz:
            trace = {k: np.asarray(npz[k]) for k in npz.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        raise TraceError(f"cannot read trace file {path}: {err}") from err
    missing = [k for k in TRACE_KEYS if k not in trace]
    if missing:
        raise TraceError(f"trace file {path} lacks key(s): {', '.join(missing)}")
    return trace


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
