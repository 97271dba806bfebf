"""``python -m walkopt.search CONFIG``: the staged search with a live display and resumable results.

    python -m walkopt.search CONFIG [--resume RUN_DIR] [--overwrite] [--out DIR] [--params FILE]
                                    [--seed N] [--quiet]

Bad input (config, parameter file, results folder, checkpoint) is reported in one line on stderr with
exit status 2. SIGINT / SIGTERM finish the current generation or iteration, save the checkpoint and
partial results and exit with 130 / 143; `--resume RUN_DIR` continues such a run, and gives the same
result as an uninterrupted one. A second signal ends the run at once, wherever its main thread is
(inside XLA too), and `WALKOPT_STALL_S` seconds without progress end it with exit 75: both are the
watchdog's (`walkopt.watchdog`, which owns the signals), and print the command that goes on. XLA
flags are set before jax is imported, and jax's persistent compilation cache lives in
$WALKOPT_CACHE_DIR (default ~/.cache/walkopt/jax).

Several processes can share one run (each evaluates its part of every population): set
WALKOPT_COORDINATOR=host:port, WALKOPT_NUM_PROCESSES and WALKOPT_PROCESS_ID in each; process 0 writes
the results.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from walkopt import cli, watchdog
from walkopt.config import Config, ConfigError, load_config, resolve_path

PROG = "walkopt.search"
EXIT_SIGNAL = {signal.SIGINT: 130, signal.SIGTERM: 143}


def _parser() -> argparse.ArgumentParser:
    parser = cli.Parser(prog=f"python -m {PROG}", description="GA + gradient search.")
    parser.add_argument("config", type=cli.path, help="YAML config file")
    parser.add_argument(
        "--resume", type=cli.path, metavar="RUN_DIR", help="continue the run in this folder"
    )
    parser.add_argument(
        "--overwrite", action="store_true", help="replace the walkopt files of an earlier run"
    )
    parser.add_argument(
        "--out", type=cli.path, metavar="DIR", help="results folder (default: output.dir)"
    )
    parser.add_argument(
        "--params",
        type=cli.path,
        metavar="FILE",
        help="start from this parameter file (.json; replaces the first stage's ga.start)",
    )
    parser.add_argument(
        "--seed",
        type=int,
        metavar="N",
        help="set every random seed of the config (ga, discovery, refine, each stage) to N",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress display")
    return parser


# XLA aborts the process when the host devices' threads meet a collective more than a minute
# apart (warned at 20 s, killed 40 s later). On a machine busy with other work that happens to a
# healthy search; a search whose device is stuck for good is still stopped, after 10 minutes, and
# resumes from its checkpoint (`--resume`).
COLLECTIVE_WAIT_S = {
    "xla_cpu_collective_call_warn_stuck_timeout_seconds": 120,
    "xla_cpu_collective_call_terminate_timeout_seconds": 600,
}


def set_device_flags(count: int) -> None:
    """Ask XLA for `count` host CPU devices (0: one per core), whose collectives wait for each
    other however busy the machine (`COLLECTIVE_WAIT_S`); only before jax is imported."""
    flags = os.environ.get("XLA_FLAGS", "")
    if "jax" in sys.modules:
        return
    extra = [f"--{k}={v}" for k, v in COLLECTIVE_WAIT_S.items() if k not in flags]
    if "xla_force_host_platform_device_count" not in flags:
        extra.insert(0, f"--xla_force_host_platform_device_count={count or os.cpu_count() or 1}")
    os.environ["XLA_FLAGS"] = " ".join([flags, *extra]).strip()


def cache_dir() -> Path:
    """Where jax's persistent compilation cache lives."""
    return Path(os.environ.get("WALKOPT_CACHE_DIR") or Path.home() / ".cache" / "walkopt" / "jax")


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    try:
        args = _parser().parse_args(argv)
        if args.resume is not None and args.out is not None:
            raise cli.UsageError("use either --resume or --out")
        if args.resume is not None and args.overwrite:
            raise cli.UsageError("use either --resume or --overwrite")
        if args.params is not None and args.params.suffix != ".json":
            raise cli.UsageError(f"--params: expected a parameter file (.json), got {args.params}")
        if args.seed is not None and not 0 <= args.seed < 2**32:
            raise cli.UsageError(f"--seed: must be in 0..{2**32 - 1}, got {args.seed}")
        cfg = load_config(args.config)
        stall_s = watchdog.stall_limit(os.environ)
    except (cli.UsageError, ConfigError, ValueError) as e:
        return cli.fail(PROG, str(e))
    if args.seed is not None:  # recorded in config.yaml and the fingerprint, as --params
        cfg = cfg.with_seed(args.seed)
    if args.params is not None:  # recorded: config.yaml, summary.json and the fingerprint
        cfg = cfg.with_start(resolve_path(str(args.params)))
    output = cfg.output.model_copy(
        update={
            "dir": str(args.resume or args.out or cfg.output.dir),
            "overwrite": cfg.output.overwrite or args.overwrite,
        }
    )
    cfg = cfg.model_copy(update={"output": output})

    set_device_flags(cfg.devices.count)
    import jax

    from walkopt.model.params import ParamsError
    from walkopt.opt.runs import RunError
    from walkopt.opt.sharding import initialize_distributed

    try:
        initialize_distributed()
    except (ValueError, RuntimeError) as e:
        return cli.fail(PROG, f"cannot join the multi-process run: {e}")
    run_dir = Path(cfg.output.dir)
    dog = watchdog.Watchdog(
        stall_s, EXIT_SIGNAL, run_dir / "checkpoint.pkl", *_commands(args, run_dir)
    )
    try:
        with dog, _persistent_cache(jax):
            return _run(cfg, args, dog)
    except (RunError, ParamsError, ConfigError) as e:
        return cli.fail(PROG, str(e))


def _commands(args: argparse.Namespace, run_dir: Path) -> tuple[str, str]:
    """The commands that resume the run from its checkpoint, and that start it again."""
    same = f" --params {args.params}" if args.params is not None else ""
    same += f" --seed {args.seed}" if args.seed is not None else ""
    resume = f"python -m {PROG} {args.config} --resume {run_dir}{same}"
    return resume, f"python -m {PROG} {args.config} --out {run_dir} --overwrite{same}"


@contextlib.contextmanager
def _persistent_cache(jax: Any) -> Iterator[None]:
    """jax's persistent compilation cache in `cache_dir()` for the run, and off again after it.

    Called in-process (tests, notebooks), a run must not leave the cache on: compiled programs of a
    later x64 computation in the same process would be looked up in it under float32 keys.
    """
    from jax.experimental.compilation_cache import compilation_cache

    before = jax.config.jax_compilation_cache_dir
    jax.config.update("jax_compilation_cache_dir", str(cache_dir()))
    try:
        yield
    finally:
        jax.config.update("jax_compilation_cache_dir", before)
        compilation_cache.reset_cache()


def _run(cfg: Config, args: argparse.Namespace, dog: watchdog.Watchdog) -> int:
    """Build the objective, run the search under the watchdog, report how it ended."""
    import jax

    from walkopt.opt import driver
    from walkopt.problems import make_objective

    out = driver.search(cfg, make_objective, args.resume is not None, args.quiet, dog.should_stop)
    if not out.complete:
        dog.end(f"interrupted: checkpoint saved in {out.run_dir}; resume with:\n  {dog.resume}\n")
        return EXIT_SIGNAL.get(dog.signum, 1)
    if jax.process_index() == 0:
        s = out.summary
        refined = "-" if s["refined_cost"] is None else f"{s['refined_cost']:.6g}"
        print(f"results: {out.run_dir}")
        yes = {True: "yes", False: "no", None: "not checked"}
        print(
            f"best cost {s['best_cost']:.6g} from {s['best_from']} (GA {s['ga_best_cost']:.6g}, "
            f"refined {refined}), walks alone: {yes[s['walked']]}, same gait at half the time "
            f"step: {yes[s.get('converged')]}, {s['evaluations']} evaluations in {s['wall_s']:.1f} s"
            + (f" (restarts: {s['restarts']})" if s["restarts"] else "")
        )
        why = _unverified(s, cfg.pick.half_timestep_tolerance)
        if why:
            print(why)
    return 0


def _unverified(summary: dict, tolerance: float) -> str | None:
    """Why a walking result is not a verified walker, in one line (None when it is one)."""
    if summary["walked"] is False:
        return (
            "the result is not a walker: alone it falls or does not complete its gait cycles "
            "(every candidate picked is in summary.json's picked_from); search longer"
        )
    if summary.get("converged") is False:
        return (
            "the result is not a verified walker: at half the time step it falls or its speed, "
            f"stride, step or c_mt change by more than {tolerance:.0%} (summary.json's "
            "half_timestep); a short search such as the smoke job often ends so"
        )
    return None


if __name__ == "__main__":
    sys.exit(main())
