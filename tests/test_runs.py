"""Results folders: `--overwrite` replaces a whole results folder, and never empties anything else."""

from __future__ import annotations

from pathlib import Path

import pytest

from walkopt import search
from walkopt.config import Config
from walkopt.opt import runs

ROOT = Path(__file__).resolve().parents[1]


def old_run(path: Path, *markers: str) -> Path:
    """A results folder of an earlier run: the given artifacts, a report/ and a stray file."""
    path.mkdir(parents=True)
    for name in markers:
        text = Config().to_yaml() if name == "config.yaml" else "{}"
        (path / name).write_text(text)
    (path / "report").mkdir()
    (path / "report" / "report.md").write_text("# old report\n")
    (path / "notes.txt").write_text("left over\n")
    return path


def snapshot(path: Path) -> dict[str, str]:
    return {str(p.relative_to(path)): p.read_text() for p in path.rglob("*") if p.is_file()}


@pytest.mark.parametrize(
    "markers", [("config.yaml",), ("summary.json",), ("checkpoint.pkl",), runs.ARTIFACTS]
)
def test_overwrite_replaces_the_whole_results_folder(tmp_path, markers):
    out = old_run(tmp_path / "run", *markers)
    assert runs.prepare(out, overwrite=True) == out
    assert out.is_dir() and not any(out.iterdir())  # report/ and stray files are gone too


def test_overwrite_through_a_link_empties_the_folder_it_names(tmp_path):
    target = old_run(tmp_path / "target", "summary.json")
    link = tmp_path / "link"
    link.symlink_to(target, target_is_directory=True)
    runs.prepare(link, overwrite=True)
    assert link.is_symlink() and target.is_dir() and not any(target.iterdir())


@pytest.mark.parametrize(
    "contents",
    [
        {"notes.txt": "mine\n", "src/main.py": "print(1)\n"},
        {"config.yaml": "site_name: my docs\ntheme: material\n", "index.md": "# Hi\n"},
        {"config.yaml": "", "data.csv": "1,2\n"},
        {"report/report.md": "# not a run\n"},
    ],
    ids=["unrelated", "foreign-config.yaml", "empty-config.yaml", "only-report"],
)
def test_overwrite_refuses_a_folder_that_is_not_a_results_folder(tmp_path, contents):
    folder = tmp_path / "mine"
    for name, text in contents.items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_text(text)
    before = snapshot(folder)
    with pytest.raises(runs.RunError) as info:
        runs.prepare(folder, overwrite=True)
    message = str(info.value)
    assert message.startswith(f"refusing to overwrite {folder}: it is not a walkopt results folder")
    assert "\n" not in message
    assert snapshot(folder) == before


def test_without_overwrite_nothing_is_touched(tmp_path):
    out = old_run(tmp_path / "run", *runs.ARTIFACTS)
    before = snapshot(out)
    with pytest.raises(runs.RunError, match="already exists; use --overwrite"):
        runs.prepare(out, overwrite=False)
    assert snapshot(out) == before
    (tmp_path / "file").write_text("x")
    with pytest.raises(runs.RunError, match="is not a folder"):
        runs.prepare(tmp_path / "file", overwrite=True)
    assert runs.prepare(tmp_path / "new" / "run", overwrite=False).is_dir()


def test_search_refuses_to_overwrite_an_unrelated_folder(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("WALKOPT_CACHE_DIR", str(tmp_path / "jax-cache"))
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "thesis.tex").write_text("\\documentclass{article}\n")
    config = ROOT / "configs" / "sphere.yaml"
    assert search.main([str(config), "--out", str(folder), "--overwrite", "--quiet"]) == 2
    out, err = capsys.readouterr()
    assert err.count("\n") == 1 and "Traceback" not in out + err
    assert err.startswith(f"walkopt.search: error: refusing to overwrite {folder}")
    assert [p.name for p in folder.iterdir()] == ["thesis.tex"]
