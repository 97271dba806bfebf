"""Results folders: `--overwrite` removes only the files walkopt lists as its own, refuses a folder
walkopt did not create, and a run that fails before its first checkpoint leaves the folder as it
was."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest

from walkopt import manifest, search
from walkopt.config import parse_config
from walkopt.opt import driver, runs, synthetic

ROOT = Path(__file__).resolve().parents[1]


def walkopt_run(path: Path) -> Path:
    """A results folder of an earlier run: walkopt's files, a report, and a user's note."""
    runs.prepare(path, overwrite=False)
    for name in runs.ARTIFACTS:
        (path / name).write_text(f"old {name}\n")
    (path / "report").mkdir()
    (path / "report" / "report.md").write_text("# old report\n")
    manifest.add(path, ["report/report.md"])
    (path / "notes.txt").write_text("mine\n")
    (path / "report" / "my_figure.svg").write_text("<svg/>\n")
    return path


def snapshot(path: Path) -> dict[str, str]:
    return {str(p.relative_to(path)): p.read_text() for p in path.rglob("*") if p.is_file()}


def test_overwrite_removes_walkopts_files_only(tmp_path):
    out = walkopt_run(tmp_path / "run")
    runs.prepare(out, overwrite=True).keep()
    assert snapshot(out) == {
        "notes.txt": "mine\n",
        "report/my_figure.svg": "<svg/>\n",
        manifest.NAME: (out / manifest.NAME).read_text(),
    }
    assert manifest.read(out) == runs.ARTIFACTS  # the new run's files, not the old report's


def test_a_failed_run_leaves_the_folder_as_it_was(tmp_path):
    out = walkopt_run(tmp_path / "run")
    before = snapshot(out)
    prepared = runs.prepare(out, overwrite=True)
    (out / "config.yaml").write_text("the new run's\n")
    (out / "checkpoint.pkl").write_text("the new run's\n")
    prepared.undo()
    assert snapshot(out) == before


def test_search_that_fails_before_its_first_checkpoint_restores_the_folder(tmp_path):
    out = walkopt_run(tmp_path / "run")
    before = snapshot(out)

    def broken(x):
        raise RuntimeError("the objective failed")

    def objective_for(cfg):
        return dataclasses.replace(synthetic.sphere(), evaluate=broken)

    cfg = parse_config(
        {"problem": "sphere", "output": {"dir": str(out), "overwrite": True}, "devices": {}}
    )
    with pytest.raises(RuntimeError, match="the objective failed"):
        driver.search(cfg, objective_for, resume=False, quiet=True, stop=lambda: False)
    assert snapshot(out) == before


def test_a_run_killed_early_leaves_files_aside_that_the_next_overwrite_clears(tmp_path):
    out = walkopt_run(tmp_path / "run")
    runs.prepare(out, overwrite=True)  # killed: neither keep nor undo
    assert (out / runs.PREVIOUS / "summary.json").read_text() == "old summary.json\n"
    runs.prepare(out, overwrite=True).keep()
    assert not (out / runs.PREVIOUS).exists() and (out / "notes.txt").exists()


def test_overwrite_through_a_link_works_in_the_folder_it_names(tmp_path):
    target = walkopt_run(tmp_path / "target")
    link = tmp_path / "link"
    link.symlink_to(target, target_is_directory=True)
    runs.prepare(link, overwrite=True).keep()
    assert link.is_symlink() and (target / "notes.txt").exists()
    assert not (target / "summary.json").exists()


@pytest.mark.parametrize(
    "contents",
    [
        {"notes.txt": "mine\n", "src/main.py": "print(1)\n"},
        {"config.yaml": "output:\n  dir: .\n", "notes.txt": "mine\n", "data/x.csv": "1,2\n"},
        {"summary.json": "{}", "checkpoint.pkl": "x", "report/report.md": "# a run?\n"},
    ],
    ids=["unrelated", "a-users-walkopt-config", "walkopt-names-no-manifest"],
)
@pytest.mark.parametrize("overwrite", [True, False])
def test_a_folder_walkopt_did_not_create_is_refused(tmp_path, contents, overwrite):
    folder = tmp_path / "mine"
    for name, text in contents.items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_text(text)
    before = snapshot(folder)
    with pytest.raises(runs.RunError) as info:
        runs.prepare(folder, overwrite=overwrite)
    message = str(info.value)
    assert message == (
        f"refusing to use {folder}: it is not empty and walkopt did not create it (no "
        f"{manifest.NAME}); choose another folder"
    )
    assert snapshot(folder) == before


@pytest.mark.parametrize(
    "text", ["not json", '{"files": ["../../etc/passwd"]}', '{"files": "x"}', "[]"]
)
def test_a_corrupt_manifest_is_refused(tmp_path, text):
    out = walkopt_run(tmp_path / "run")
    (out / manifest.NAME).write_text(text)
    before = snapshot(out)
    with pytest.raises(runs.RunError, match=f"refusing to overwrite {out}: .*{manifest.NAME}"):
        runs.prepare(out, overwrite=True)
    assert snapshot(out) == before


def test_without_overwrite_nothing_is_touched(tmp_path):
    out = walkopt_run(tmp_path / "run")
    before = snapshot(out)
    with pytest.raises(runs.RunError, match="already exists; use --overwrite"):
        runs.prepare(out, overwrite=False)
    assert snapshot(out) == before
    (tmp_path / "file").write_text("x")
    with pytest.raises(runs.RunError, match="is not a folder"):
        runs.prepare(tmp_path / "file", overwrite=True)
    assert runs.prepare(tmp_path / "new" / "run", overwrite=False).path.is_dir()
    (tmp_path / "empty").mkdir()
    runs.prepare(tmp_path / "empty", overwrite=False)  # an empty folder becomes walkopt's
    assert manifest.read(tmp_path / "empty") == runs.ARTIFACTS


def test_overwrite_keeps_a_users_files_in_a_real_search(tmp_path):
    """The reported case: `p/` with the user's commented config (`output.dir: .`), notes.txt and
    data/; `search p/config.yaml --overwrite` refuses it and deletes nothing."""
    p = tmp_path / "p"
    (p / "data").mkdir(parents=True)
    text = (ROOT / "configs" / "sphere.yaml").read_text().replace("../runs/sphere", ".")
    (p / "config.yaml").write_text("# my notes on this run\n" + text)
    (p / "notes.txt").write_text("mine\n")
    (p / "data" / "x.csv").write_text("1,2\n")
    before = snapshot(p)
    cmd = [sys.executable, "-m", "walkopt.search", str(p / "config.yaml"), "--overwrite"]
    done = subprocess.run(
        cmd, check=False, capture_output=True, text=True, timeout=300, cwd=tmp_path
    )
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr == (
        f"walkopt.search: error: refusing to use {p}: it is not empty and walkopt did not create it"
        f" (no {manifest.NAME}); choose another folder\n"
    )
    assert snapshot(p) == before


def test_search_refuses_a_folder_it_did_not_create(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("WALKOPT_CACHE_DIR", str(tmp_path / "jax-cache"))
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "thesis.tex").write_text("\\documentclass{article}\n")
    config = ROOT / "configs" / "sphere.yaml"
    assert search.main([str(config), "--out", str(folder), "--overwrite", "--quiet"]) == 2
    out, err = capsys.readouterr()
    assert err.count("\n") == 1 and "Traceback" not in out + err
    assert err.startswith(f"walkopt.search: error: refusing to use {folder}")
    assert [p.name for p in folder.iterdir()] == ["thesis.tex"]
