"""Results folder of a search run: its artifacts, every file written atomically (`walkopt.io`).

A folder holds config.yaml (resolved), best_params.json (physical values, for the 19 model
parameters), history.csv (one row per GA generation / refinement iteration), trace.npz (rollout of the
best point, when the objective can trace), summary.json and checkpoint.pkl (`opt.checkpoint`), and
later report/ (`walkopt.report`). `--overwrite` replaces the whole folder, but only a folder that
looks like a results folder: a user's unrelated folder is never emptied.
"""

from __future__ import annotations

import csv
import io
import shutil
from pathlib import Path

from walkopt import io as files
from walkopt.config import ConfigError, load_config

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


class RunError(Exception):
    """A results folder or checkpoint that cannot be used; the message is one line."""


def write_history(path: Path, rows: list[dict]) -> None:
    """Write history.csv atomically; missing columns are left empty."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=HISTORY_COLUMNS, extrasaction="ignore")
    writer.writeheader()
    writer.writerows(rows)
    files.write_text(path, buffer.getvalue())


def is_results_folder(path: Path) -> bool:
    """Whether `path` looks like a results folder: a checkpoint, a summary or a walkopt config."""
    if (path / "checkpoint.pkl").is_file() or (path / "summary.json").is_file():
        return True
    try:
        load_config(path / "config.yaml")  # a config.yaml of something else is no sign
    except ConfigError:
        return False
    return True


def prepare(path: str | Path, overwrite: bool) -> Path:
    """Create the results folder; refuse a non-empty one unless `overwrite` (then empty it).

    Only a folder that looks like a results folder (`is_results_folder`) is overwritten: anything
    else is refused, whatever `overwrite` says.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise RunError(f"results path {path} exists and is not a folder")
    if path.is_dir() and any(path.iterdir()):
        if not overwrite:
            resume = (
                f" or --resume {path} to continue it" if (path / "checkpoint.pkl").exists() else ""
            )
            raise RunError(
                f"results folder {path} already exists; use --overwrite to replace it{resume}"
            )
        if not is_results_folder(path):
            raise RunError(
                f"refusing to overwrite {path}: it is not a walkopt results folder (no "
                "checkpoint.pkl, summary.json or walkopt config.yaml); remove it yourself or "
                "choose another folder"
            )
        try:
            for entry in path.iterdir():  # the folder itself stays (it may be a link)
                if entry.is_dir() and not entry.is_symlink():
                    shutil.rmtree(entry)
                else:
                    entry.unlink()
        except OSError as e:
            raise RunError(f"cannot empty results folder {path}: {e.strerror}") from None
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise RunError(f"cannot create results folder {path}: {e.strerror}") from None
    return path
