"""A run's watchdog: the one owner of SIGINT / SIGTERM, and the way out of a stuck main thread.

The first signal asks the run to stop at its next generation, iteration or pick candidate
(`signum`, read by the run's `stop()`), where the run saves its checkpoint. The main thread of a
search spends most of its time inside XLA, where no Python signal handler runs until the program
returns, so two cases are handled on another thread:
- a second signal: the process exits at once, whatever the main thread is doing;
- no progress (no finished generation, iteration or pick candidate) for `limit_s`: a host device
  stuck at a collective waits for ever, so the process exits with `EXIT_STUCK`.
Either way it prints one line on stderr and the command that goes on: `--resume` when the run has
a checkpoint (which holds every finished generation), else the command that starts it again. The
signals reach the thread through `signal.set_wakeup_fd`, which the interpreter's own C-level handler
writes whatever the main thread is doing. What ends the run is said once (`end`): by the watchdog,
or by the run stopping cleanly, whichever comes first.
"""

from __future__ import annotations

import os
import select
import signal
import sys
import threading
import time
from collections.abc import Mapping
from pathlib import Path
from types import TracebackType
from typing import Any, Self

STALL_ENV = "WALKOPT_STALL_S"
STALL_S = 1800.0
"""Seconds without progress before a run is called stuck: a generation of the default job takes
under a minute on 2 cores, its first one, compiling, a few minutes."""
EXIT_STUCK = 75  # EX_TEMPFAIL: try again later (resume)
POLL_S = 1.0


def stall_limit(environ: Mapping[str, str]) -> float:
    """`WALKOPT_STALL_S` in seconds (> 0), else `STALL_S`; ValueError naming the variable."""
    text = environ.get(STALL_ENV, "").strip()
    if not text:
        return STALL_S
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0.0 or value == float("inf"):
        raise ValueError(f"{STALL_ENV}: must be a number of seconds > 0, got {text!r}")
    return value


class Watchdog:
    """Context manager around a run: it takes SIGINT / SIGTERM (`exit_codes`: signal -> exit
    status) for the run's time; `beat()` marks progress; exits as the module says. `resume`
    continues the run from `checkpoint`, `again` starts it anew (while it has no checkpoint)."""

    def __init__(
        self,
        limit_s: float,
        exit_codes: Mapping[int, int],
        checkpoint: Path,
        resume: str,
        again: str,
    ) -> None:
        self.limit_s, self.exit_codes = limit_s, exit_codes
        self.checkpoint, self.resume, self.again = checkpoint, resume, again
        self.signum: int | None = None  # the first signal: the run is asked to stop
        self.last = time.monotonic()
        self._lock = threading.Lock()
        self._ended = False  # what ends the run has been said
        self._done = threading.Event()
        self._read, self._write = os.pipe()
        os.set_blocking(self._write, False)
        self._previous_fd = -1
        self._previous: dict[int, Any] = {}
        self._thread = threading.Thread(target=self._watch, name="walkopt-watchdog", daemon=True)

    def beat(self) -> None:
        """The run made progress now."""
        self.last = time.monotonic()

    def should_stop(self) -> bool:
        """The run is at a point where it can stop (progress, `beat`): True once a signal came."""
        self.beat()
        return self.signum is not None

    def end(self, text: str) -> bool:
        """Print `text` on stderr as what ends the run, unless that was said already (False)."""
        with self._lock:
            return self._say(text)

    def __enter__(self) -> Self:
        self._previous_fd = signal.set_wakeup_fd(self._write, warn_on_full_buffer=False)
        self._previous = {s: signal.signal(s, self._on_signal) for s in self.exit_codes}
        self._thread.start()
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        with self._lock:
            self._ended = True  # the run is over: the thread exits nothing
        self._done.set()
        self._thread.join()
        for s, handler in self._previous.items():
            signal.signal(s, handler)
        signal.set_wakeup_fd(self._previous_fd)
        os.close(self._read)
        os.close(self._write)

    def _on_signal(self, signum: int, frame: Any) -> None:
        """The first signal asks for a clean stop; a second one is the thread's (`_watch`)."""
        if self.signum is None:
            self.signum = signum

    def _watch(self) -> None:
        """Count the signals and watch the heartbeat until the run ends."""
        seen = 0
        while not self._done.is_set():
            ready, _, _ = select.select([self._read], [], [], POLL_S)
            if ready:
                for signum in os.read(self._read, 64):
                    seen += signum in self.exit_codes
                    if seen >= 2:
                        self._exit("stopped at once by a second signal", self.exit_codes[signum])
            if time.monotonic() - self.last > self.limit_s:
                self._exit(
                    f"no progress for {self.limit_s:g} s (a host device stuck at a collective?)",
                    EXIT_STUCK,
                )

    def _exit(self, why: str, code: int) -> None:
        """Say why and how to go on, then exit without unwinding the main thread (unless the run
        has ended, or is saying how, already)."""
        with self._lock:
            if self._say(how_to_go_on(why, self.checkpoint.is_file(), self.resume, self.again)):
                os._exit(code)

    def _say(self, text: str) -> bool:
        """`end` with the lock held."""
        if self._ended:
            return False
        self._ended = True
        sys.stderr.write(text)
        sys.stderr.flush()
        return True


def how_to_go_on(why: str, saved: bool, resume: str, again: str) -> str:
    """The lines that end a run the watchdog stops: why, and `resume` if it has saved a checkpoint
    (`saved`), else `again`."""
    if saved:
        return f"{why}: the checkpoint holds every finished generation; resume with:\n  {resume}\n"
    return (
        f"{why} before the run saved its first checkpoint: there is nothing to resume; "
        f"start it again with:\n  {again}\n"
    )
