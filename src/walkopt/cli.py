"""What every command shares: one-line errors with exit status 2, argument parsing that says so
(no abbreviated options, no empty paths), and `--version`.

Bad input never gets a traceback: each entry point catches its known errors and reports them here
as ``PROG: error: MESSAGE`` on one line of stderr.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import sys
from pathlib import Path

EXIT_USAGE = 2


class UsageError(Exception):
    """Bad command-line arguments; the message is one line."""


def version() -> str:
    """The installed walkopt version (the source tree's when it is not installed)."""
    try:
        return importlib.metadata.version("walkopt")
    except importlib.metadata.PackageNotFoundError:
        from walkopt import __version__

        return __version__


class Parser(argparse.ArgumentParser):
    """An argument parser that raises `UsageError` instead of printing the usage and exiting, and
    answers `--version` with `walkopt X.Y.Z`."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, allow_abbrev=False, **kwargs)  # --ov is not --overwrite
        self.add_argument(
            "--version", action="version", version=f"walkopt {version()}", help="print the version"
        )

    def error(self, message: str) -> None:
        raise UsageError(message)


def path(text: str) -> Path:
    """A path argument: not empty (an unset shell variable), `~` expanded."""
    if not text.strip():
        raise argparse.ArgumentTypeError("expected a path, got an empty string")
    return Path(text).expanduser()


def fail(prog: str, message: str) -> int:
    """Print `PROG: error: MESSAGE` (its first line, whitespace folded) on stderr; return 2."""
    lines = str(message).strip().splitlines()
    print(f"{prog}: error: {' '.join(lines[0].split()) if lines else 'error'}", file=sys.stderr)
    return EXIT_USAGE
