"""The watchdog owns a run's signals: the first asks for a clean stop, a second ends the run at once
(stuck where no Python signal handler runs, or not), and `WALKOPT_STALL_S` without progress ends it;
each says once how to go on, and the checkpoint it leaves resumes (subprocesses on the sphere
problem); before the first checkpoint it says how to start the run again."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from walkopt import watchdog

ROOT = Path(__file__).resolve().parents[1]
SPHERE = ROOT / "configs" / "sphere.yaml"

# The population `CALL` (the first: before the run's first checkpoint) blocks the main thread: as
# XLA would when `MASK` (the signals are masked there; they go to another thread, whose C-level
# handler still writes the wakeup fd), else in Python, where signal handlers still run.
STUCK = """
import dataclasses, signal, sys, time
from pathlib import Path
from walkopt import problems, search
real = problems.make_objective
def stuck(cfg):
    objective, calls = real(cfg), [0]
    def evaluate(x):
        calls[0] += 1
        if calls[0] == CALL:
            if MASK:
                signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
            Path(sys.argv[1]).touch()
            time.sleep(600)
        return objective.evaluate(x)
    return dataclasses.replace(objective, evaluate=evaluate)
problems.make_objective = stuck
sys.exit(search.main(sys.argv[2:]))
"""


def start_stuck(
    tmp_path: Path, stall_s: str, call: int = 3, mask: bool = True
) -> tuple[subprocess.Popen, Path, Path]:
    marker, run = tmp_path / "stuck", tmp_path / "run"
    env = {**os.environ, watchdog.STALL_ENV: stall_s}
    script = STUCK.replace("CALL", str(call)).replace("MASK", str(mask))
    argv = [sys.executable, "-c", script, str(marker), str(SPHERE), "--out", str(run), "--quiet"]
    proc = subprocess.Popen(argv, env=env, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    return proc, marker, run


def wait_for(marker: Path, proc: subprocess.Popen, timeout: float = 240.0) -> None:
    start = time.monotonic()
    while not marker.exists():
        assert proc.poll() is None, proc.stderr.read()
        assert time.monotonic() - start < timeout, "the run never reached its third population"
        time.sleep(0.2)


def run_ok(argv: list[str], tmp_path: Path) -> None:
    done = subprocess.run(
        argv, check=False, capture_output=True, text=True, cwd=tmp_path, timeout=300
    )
    assert done.returncode == 0, done.stderr


def assert_resumes(run: Path, tmp_path: Path) -> None:
    assert (run / "checkpoint.pkl").is_file()
    run_ok(
        [sys.executable, "-m", "walkopt.search", str(SPHERE), "--resume", str(run), "--quiet"],
        tmp_path,
    )
    assert (run / "summary.json").is_file()


def second_signal(proc: subprocess.Popen, signum: int = signal.SIGINT) -> tuple[int, str]:
    """Two signals: the first asks for a clean stop, which the run blocked cannot give."""
    proc.send_signal(signum)
    time.sleep(2.0)
    assert proc.poll() is None
    proc.send_signal(signum)
    code = proc.wait(timeout=30)
    return code, proc.stderr.read()


def test_a_stalled_run_exits_with_the_resume_command(tmp_path):
    proc, marker, run = start_stuck(tmp_path, "20")  # above the first population's compile
    wait_for(marker, proc)
    code = proc.wait(timeout=90)
    err = proc.stderr.read()
    assert code == watchdog.EXIT_STUCK, err
    assert "no progress for 20 s" in err and f"--resume {run}" in err, err
    assert_resumes(run, tmp_path)


def test_a_second_signal_ends_a_stuck_run_at_once(tmp_path):
    proc, marker, run = start_stuck(tmp_path, "600")
    wait_for(marker, proc)
    code, err = second_signal(proc)
    assert code == 130, err
    assert "stopped at once by a second signal" in err and f"--resume {run}" in err, err
    assert err.count("resume with") == 1, err
    assert_resumes(run, tmp_path)


def test_the_watchdog_alone_ends_a_responsive_run_on_a_second_signal(tmp_path):
    # the main thread runs Python signal handlers (it sleeps in Python), and still only the
    # watchdog acts on the second signal: the resume command comes once, with the exit status
    proc, marker, run = start_stuck(tmp_path, "600", mask=False)
    wait_for(marker, proc)
    code, err = second_signal(proc, signal.SIGTERM)
    assert code == 143, err
    assert err.count("resume with") == 1 and f"--resume {run}" in err, err
    assert "stopped at once by a second signal" in err and "interrupted" not in err, err


def test_a_second_signal_before_the_first_checkpoint_says_start_again(tmp_path):
    proc, marker, run = start_stuck(tmp_path, "600", call=1)
    wait_for(marker, proc)
    code, err = second_signal(proc)
    assert code == 130, err
    assert not (run / "checkpoint.pkl").exists()
    assert "--resume" not in err and "every finished generation" not in err, err
    why, again = err.splitlines()[-2:]
    assert why == (
        "stopped at once by a second signal before the run saved its first checkpoint: there "
        "is nothing to resume; start it again with:"
    )
    assert again == f"  python -m walkopt.search {SPHERE} --out {run} --overwrite"
    run_ok([sys.executable, *again.split()[1:], "--quiet"], tmp_path)  # it does
    assert (run / "summary.json").is_file()


# The watchdog alone, without a run: it stalls at once.
ALONE = """
import sys, time
from pathlib import Path
from walkopt import watchdog
with watchdog.Watchdog(0.2, {2: 130}, Path(sys.argv[1]), "RESUME", "AGAIN"):
    time.sleep(60)
"""


@pytest.mark.parametrize("saved", [False, True])
def test_a_stall_says_how_to_go_on_from_what_was_saved(tmp_path, saved):
    checkpoint = tmp_path / "checkpoint.pkl"
    if saved:
        checkpoint.write_bytes(b"")
    done = subprocess.run(
        [sys.executable, "-c", ALONE, str(checkpoint)],
        check=False,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == watchdog.EXIT_STUCK
    why = "no progress for 0.2 s (a host device stuck at a collective?)"
    assert done.stderr == watchdog.how_to_go_on(why, saved, "RESUME", "AGAIN")
    assert done.stderr == (
        f"{why}: the checkpoint holds every finished generation; resume with:\n  RESUME\n"
        if saved
        else f"{why} before the run saved its first checkpoint: there is nothing to resume; start "
        "it again with:\n  AGAIN\n"
    )


@pytest.mark.parametrize(("text", "limit"), [("", watchdog.STALL_S), (" 5 ", 5.0), ("0.5", 0.5)])
def test_stall_limit_reads_the_environment(text, limit):
    assert watchdog.stall_limit({watchdog.STALL_ENV: text}) == limit
    assert watchdog.stall_limit({}) == watchdog.STALL_S


@pytest.mark.parametrize("text", ["abc", "0", "-3", "inf", "nan"])
def test_a_bad_stall_limit_is_a_one_line_error(tmp_path, text):
    env = {**os.environ, watchdog.STALL_ENV: text}
    done = subprocess.run(
        [sys.executable, "-m", "walkopt.search", str(SPHERE), "--out", str(tmp_path / "r")],
        check=False,
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert done.stderr == (
        f"walkopt.search: error: {watchdog.STALL_ENV}: must be a number of seconds > 0, "
        f"got {text!r}\n"
    )
    assert not (tmp_path / "r").exists()
