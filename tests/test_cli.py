"""What every entry point shares: `--version`, help texts without markup, console scripts."""

from __future__ import annotations

import importlib
import importlib.metadata
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from walkopt import body, cli, evaluate, report, search, sweep

ROOT = Path(__file__).resolve().parents[1]
ENTRY_POINTS = {
    "search": search,
    "evaluate": evaluate,
    "report": report,
    "sweep": sweep,
    "body": body,
}
VERSION = importlib.metadata.version("walkopt")


@pytest.mark.parametrize("name", sorted(ENTRY_POINTS))
def test_version(name, capsys):
    with pytest.raises(SystemExit) as done:
        ENTRY_POINTS[name].main(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out == f"walkopt {VERSION}\n"
    assert cli.version() == VERSION


@pytest.mark.parametrize("name", sorted(ENTRY_POINTS))
def test_help_prints_without_backticks(name, capsys):
    with pytest.raises(SystemExit) as done:
        ENTRY_POINTS[name].main(["--help"])
    assert done.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: python -m walkopt.{name} ")
    assert "`" not in out and "--version" in out
    description = out.split("\n\n")[1]
    assert description.strip() and not description.startswith(" ")


def test_console_scripts_point_at_the_entry_points():
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts == {f"walkopt-{n}": f"walkopt.{n}:main" for n in ENTRY_POINTS}
    for target in scripts.values():
        module, function = target.split(":")
        assert (
            getattr(importlib.import_module(module), function)
            is ENTRY_POINTS[module.split(".")[1]].main
        )


def _script(name: str) -> str | None:
    """The installed console script (next to this Python, else on PATH)."""
    here = Path(sys.executable).parent / name
    return str(here) if here.exists() else shutil.which(name)


@pytest.mark.parametrize("name", sorted(ENTRY_POINTS))
def test_console_script_version_and_exit_status(name):
    script = _script(f"walkopt-{name}")
    if script is None:
        pytest.skip("console scripts not installed (pip install -e .)")
    done = subprocess.run([script, "--version"], capture_output=True, text=True, check=False)
    assert (done.returncode, done.stdout, done.stderr) == (0, f"walkopt {VERSION}\n", "")
    done = subprocess.run([script, "--bogus"], capture_output=True, text=True, check=False)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    assert done.stderr.startswith(f"walkopt.{name}: error: ")  # argparse's one line
