"""Results folder of a search run: artifacts and checkpoints, every file written atomically.

A folder holds config.yaml (resolved), best_params.json (physical values, for the 19 model
parameters), history.csv (one row per GA generation / refinement iteration), trace.npz (rollout of the
best point, when the objective can trace), summary.json and checkpoint.pkl. Each file is written to a
temporary name and moved into place with `os.replace`, so a killed run never leaves a torn file.

The checkpoint holds only builtins (numpy arrays as dtype/shape/bytes) and is read back with an
unpickler that refuses every class, so loading one cannot run code. It records the config
fingerprint: a checkpoint written under another config is refused.
"""

from __future__ import annotations

import csv
import io
import json
import os
import pickle
from pathlib import Path
from typing import Any

import numpy as np

ARTIFACTS = (
    "config.yaml",
    "best_params.json",
    "history.csv",
    "trace.npz",
    "summary.json",
    "checkpoint.pkl",
)
HISTORY_COLUMNS = (
    "stage",
    "iteration",
    "best_cost",
    "median_cost",
    "frac_walked",
    "cost",
    "followed_value",
    "grad_norm",
    "accepted",
    "rollouts_per_s",
    "wall_s",
)
CHECKPOINT_FORMAT = 1


class RunError(Exception):
    """A results folder or checkpoint that cannot be used; the message is one line."""


def write_bytes(path: Path, data: bytes) -> None:
    """Write a file atomically (temporary file in the same folder, then os.replace)."""
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def write_text(path: Path, text: str) -> None:
    """Write a text file atomically."""
    write_bytes(path, text.encode())


def write_json(path: Path, doc: Any) -> None:
    """Write a JSON file atomically (NaN/Inf written as null)."""
    write_text(path, json.dumps(_finite(doc), indent=2) + "\n")


def _finite(doc: Any) -> Any:
    if isinstance(doc, float) and not np.isfinite(doc):
        return None
    if isinstance(doc, dict):
        return {k: _finite(v) for k, v in doc.items()}
    if isinstance(doc, list | tuple):
        return [_finite(v) for v in doc]
    return doc


def write_history(path: Path, rows: list[dict]) -> None:
    """Write history.csv atomically; missing columns are left empty."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=HISTORY_COLUMNS, extrasaction="ignore")
    writer.writeheader()
    writer.writerows(rows)
    write_text(path, buffer.getvalue())


def write_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write a .npz archive atomically."""
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **{k: np.asarray(v) for k, v in arrays.items()})
    write_bytes(path, buffer.getvalue())


def prepare(path: str | Path, overwrite: bool) -> Path:
    """Create the results folder; refuse a non-empty one unless `overwrite` (then clear artifacts)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise RunError(f"results path {path} exists and is not a folder")
    if path.is_dir() and any(path.iterdir()):
        if not overwrite:
            raise RunError(
                f"results folder {path} already exists; use --overwrite to replace it "
                f"or --resume {path} to continue it"
            )
        for name in ARTIFACTS:
            (path / name).unlink(missing_ok=True)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise RunError(f"cannot create results folder {path}: {e.strerror}") from None
    return path


def _pack(obj: Any) -> Any:
    """numpy arrays -> ('ndarray', dtype, shape, bytes); containers recursively."""
    if isinstance(obj, np.ndarray | np.generic):
        a = np.asarray(obj)
        return ("ndarray", a.dtype.str, a.shape, a.tobytes(order="C"))
    if isinstance(obj, dict):
        return {k: _pack(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_pack(v) for v in obj]
    return obj


def _unpack(obj: Any) -> Any:
    if isinstance(obj, tuple) and len(obj) == 4 and obj[0] == "ndarray":
        return np.frombuffer(obj[3], dtype=np.dtype(obj[1])).reshape(obj[2]).copy()
    if isinstance(obj, dict):
        return {k: _unpack(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_unpack(v) for v in obj]
    return obj


class _BuiltinsOnly(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        raise pickle.UnpicklingError(f"unexpected object {module}.{name}")


def save_checkpoint(path: Path, fingerprint: str, doc: dict) -> None:
    """Write checkpoint.pkl atomically: `doc` (builtins and numpy arrays) plus the fingerprint."""
    payload = {"format": CHECKPOINT_FORMAT, "fingerprint": fingerprint, **doc}
    write_bytes(path, pickle.dumps(_pack(payload), protocol=pickle.HIGHEST_PROTOCOL))


def load_checkpoint(path: Path, fingerprint: str) -> dict:
    """Read a checkpoint written under the config with this fingerprint; RunError otherwise."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise RunError(f"no checkpoint in {path.parent} (expected {path.name})") from None
    except OSError as e:
        raise RunError(f"cannot read checkpoint {path}: {e.strerror}") from None
    try:
        doc = _unpack(_BuiltinsOnly(io.BytesIO(data)).load())
    except (
        pickle.UnpicklingError,
        EOFError,
        ValueError,
        TypeError,
        IndexError,
        KeyError,
        MemoryError,
    ):
        raise RunError(f"checkpoint {path} is corrupt") from None
    if not isinstance(doc, dict) or doc.get("format") != CHECKPOINT_FORMAT:
        raise RunError(f"checkpoint {path} is corrupt or from another version")
    if doc.get("fingerprint") != fingerprint:
        raise RunError(
            f"checkpoint {path} was written with a different configuration; "
            "resume with the config the run was started with"
        )
    return doc
