"""Command line: the GA -> refinement search with a live progress display and resumable results.

    python -m walkopt.search CONFIG [--resume RUN_DIR] [--overwrite] [--out DIR] [--params FILE]
                                    [--quiet]

Bad input (config, parameter file, results folder, checkpoint) is reported in one line on stderr with
exit status 2. SIGINT / SIGTERM finish the current generation or iteration, save the checkpoint and
partial results and exit with 130 / 143; `--resume RUN_DIR` continues such a run, and gives the same
result as an uninterrupted one. XLA flags are set before jax is imported, and jax's persistent
compilation cache lives in $WALKOPT_CACHE_DIR (default ~/.cache/walkopt/jax).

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
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from walkopt.config import Config, ConfigError, load_config
from walkopt.runs import RunError

EXIT_USAGE = 2
EXIT_SIGNAL = {signal.SIGINT: 130, signal.SIGTERM: 143}


class UsageError(Exception):
    """Bad command-line arguments; the message is one line."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse would print the usage and exit
        raise UsageError(f"{self.prog}: {message}")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m walkopt.search", description="GA + gradient search.")
    parser.add_argument("config", help="YAML config file")
    parser.add_argument("--resume", metavar="RUN_DIR", help="continue the run in this folder")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing folder")
    parser.add_argument("--out", metavar="DIR", help="results folder (default: output.dir)")
    parser.add_argument("--params", metavar="FILE", help="start from this parameter file (JSON)")
    parser.add_argument("--quiet", action="store_true", help="no progress display")
    return parser


def set_device_flags(count: int) -> None:
    """Ask XLA for `count` host CPU devices (0: one per core); only before jax is imported."""
    flags = os.environ.get("XLA_FLAGS", "")
    if "jax" in sys.modules or "xla_force_host_platform_device_count" in flags:
        return
    n = count or os.cpu_count() or 1
    os.environ["XLA_FLAGS"] = f"{flags} --xla_force_host_platform_device_count={n}".strip()


def cache_dir() -> Path:
    """Where jax's persistent compilation cache lives."""
    return Path(os.environ.get("WALKOPT_CACHE_DIR") or Path.home() / ".cache" / "walkopt" / "jax")


class _Stop:
    """Signal handler: the first SIGINT/SIGTERM asks for a clean stop, a second one exits at once."""

    def __init__(self) -> None:
        self.signum: int | None = None

    def __call__(self, signum: int, frame: Any) -> None:
        if self.signum is not None:
            os._exit(EXIT_SIGNAL.get(signum, 1))
        self.signum = signum


def _fail(message: str) -> int:
    print(message.splitlines()[0] if message else "error", file=sys.stderr)
    return EXIT_USAGE


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    try:
        args = _parser().parse_args(argv)
        if args.resume and args.out:
            raise UsageError("python -m walkopt.search: use either --resume or --out")
        cfg = load_config(args.config)
    except (UsageError, ConfigError) as e:
        return _fail(str(e))
    output = cfg.output.model_copy(
        update={
            "dir": args.resume or args.out or cfg.output.dir,
            "overwrite": cfg.output.overwrite or args.overwrite,
        }
    )
    cfg = cfg.model_copy(update={"output": output})

    set_device_flags(cfg.devices.count)
    import jax

    from walkopt.objective import initialize_distributed
    from walkopt.params import ParamsError

    try:
        initialize_distributed()
    except (ValueError, RuntimeError) as e:
        return _fail(f"cannot join the multi-process run: {e}")
    stop = _Stop()
    previous = {s: signal.signal(s, stop) for s in EXIT_SIGNAL}
    try:
        with _persistent_cache(jax):
            return _run(cfg, args, stop)
    except (RunError, ParamsError, ConfigError) as e:
        return _fail(str(e))
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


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


def _run(cfg: Config, args: argparse.Namespace, stop: _Stop) -> int:
    """Build the objective, open the results folder, run GA -> refine, write the results."""
    import dataclasses

    import jax
    import numpy as np
    from rich.console import Console

    from walkopt import ga, params, pick, refine, runs
    from walkopt.objective import make_objective

    objective = make_objective(cfg)
    if args.params:
        if objective.dim != params.DIM:
            raise params.ParamsError(f"--params needs a {params.DIM}-parameter problem")
        x0 = np.asarray(params.to_normalized(params.load_json(args.params)), np.float32)
        objective = dataclasses.replace(objective, x0=x0)

    run_dir = Path(cfg.output.dir)
    ckpt_path = run_dir / "checkpoint.pkl"
    fingerprint = cfg.fingerprint()
    writer = jax.process_index() == 0
    if args.resume:
        doc = runs.load_checkpoint(ckpt_path, fingerprint)
    else:
        if writer:
            runs.prepare(run_dir, cfg.output.overwrite)
        doc = None
    if writer and not (run_dir / "config.yaml").exists():
        runs.write_text(run_dir / "config.yaml", cfg.to_yaml())

    console = Console(stderr=True)
    try:
        ga_state = ga.from_numpy(doc["ga"], objective.dim, cfg.ga) if doc else None
        history: list[dict] = list(doc["history"]) if doc else []
        stage = doc["stage"] if doc else "ga"
        wall_before = float(doc["wall_s"]) if doc else 0.0
        evaluations = int(doc["evaluations"]) if doc else 0
        done_refine: list[dict] = list(doc["refine"]["results"]) if doc else []
        r_index = int(doc["refine"]["index"]) if doc else 0
        r_leaves = doc["refine"]["state"] if doc else None
        r_state = refine.from_numpy(r_leaves, objective.dim, cfg.refine) if r_leaves else None
    except (KeyError, TypeError, ValueError, IndexError):
        raise RunError(f"checkpoint {ckpt_path} is corrupt") from None
    if doc and writer:
        print(
            f"resuming {run_dir} at stage {stage}, GA generation {int(ga_state.generation)}, "
            f"refinement candidate {r_index + 1}",
            file=sys.stderr,
        )

    start = time.perf_counter()
    tick = [start]
    current: dict[str, Any] = {"refine": r_state}

    def wall() -> float:
        return wall_before + time.perf_counter() - start

    def lap() -> float:
        now = time.perf_counter()
        seconds, tick[0] = now - tick[0], now
        return seconds

    def save(stage_now: str) -> None:
        if not writer:
            return
        r = current["refine"]
        runs.save_checkpoint(
            ckpt_path,
            fingerprint,
            {
                "stage": stage_now,
                "ga": ga.to_numpy(ga_state),
                "history": history,
                "wall_s": wall(),
                "evaluations": evaluations,
                "refine": {
                    "index": r_index,
                    "state": None if r is None else refine.to_numpy(r),
                    "results": done_refine,
                },
            },
        )
        runs.write_history(run_dir / "history.csv", history)

    progress = _progress(console, args.quiet or not writer)
    with progress:
        # -- GA ------------------------------------------------------------------------------
        if ga_state is None:
            ga_state = jax.block_until_ready(
                ga.init(jax.random.PRNGKey(cfg.ga.seed), objective, cfg.ga)
            )
            evaluations += cfg.ga.population
            lap()
            save("ga")
        task = progress.add_task(
            f"GA {cfg.ga.algorithm}",
            total=cfg.ga.generations,
            completed=int(ga_state.generation),
            best=f"{float(ga_state.best_cost):.5g}",
            walking="-",
            rate="-",
        )

        def on_generation(state: ga.GAState, info: dict) -> bool:
            nonlocal ga_state, evaluations
            ga_state = jax.block_until_ready(state)
            evaluations += cfg.ga.population
            rate = cfg.ga.population / max(lap(), 1e-9)
            row = {
                "stage": "ga",
                "iteration": int(state.generation),
                "best_cost": float(info["best_cost"]),
                "median_cost": float(info["median_cost"]),
                "frac_walked": float(info["frac_walked"]),
                "cost": float(info["generation_best_cost"]),
                "rollouts_per_s": rate,
                "wall_s": wall(),
            }
            history.append(row)
            save("ga")
            progress.update(
                task,
                completed=row["iteration"],
                best=f"{row['best_cost']:.5g}",
                walking=f"{row['frac_walked']:.0%}",
                rate=f"{rate:.3g}",
            )
            return stop.signum is None

        if stage == "ga":
            ga_state = ga.evolve(ga_state, objective.evaluate, cfg.ga.generations, on_generation)
            stage = "refine"

        # -- refinement ----------------------------------------------------------------------
        if cfg.refine.method == "none" or cfg.refine.iterations == 0:
            candidates = np.zeros((0, objective.dim), np.float32)
        else:
            candidates = ga.top_candidates(ga_state, cfg.refine.top_k)[0]
        r_task = progress.add_task(
            f"refine {cfg.refine.method}",
            total=len(candidates) * cfg.refine.iterations,
            completed=r_index * cfg.refine.iterations,
            best="-",
            walking="-",
            rate="-",
        )

        def on_iter(state: refine.RefineState, info: dict) -> bool:
            nonlocal evaluations
            current["refine"] = jax.block_until_ready(state)
            evaluations += 1
            seconds = lap()
            row = {
                "stage": f"refine-{r_index + 1}",
                "iteration": int(state.iteration),
                "best_cost": float(state.cost),
                "frac_walked": float(state.walked),
                "cost": float(info["candidate_cost"]),
                "followed_value": float(info["value"]),
                "grad_norm": float(info["grad_norm"]),
                "accepted": bool(info["accepted"]),
                "rollouts_per_s": refine.rollouts_per_step(cfg.refine) / max(seconds, 1e-9),
                "wall_s": wall(),
            }
            history.append(row)
            save("refine")
            progress.update(
                r_task,
                completed=r_index * cfg.refine.iterations + row["iteration"],
                best=f"{row['best_cost']:.5g}",
                walking="yes" if state.walked else "no",
                rate=f"{row['rollouts_per_s']:.3g}",
            )
            return stop.signum is None

        while stop.signum is None and stage == "refine" and r_index < len(candidates):
            if current["refine"] is None:
                current["refine"] = jax.block_until_ready(
                    refine.refine_init(objective, candidates[r_index], cfg.refine)
                )
                evaluations += 1
                lap()
                save("refine")
            state = refine.improve(objective, current["refine"], cfg.refine, on_iter)
            unfinished = int(state.iteration) < cfg.refine.iterations and not bool(state.done)
            if stop.signum is not None and unfinished:
                break
            done_refine.append(
                {
                    "x": np.asarray(jax.nn.sigmoid(state.z)),
                    "cost": float(state.cost),
                    "walked": bool(state.walked),
                }
            )
            r_index += 1
            current["refine"] = None
            save("refine")

    complete = stop.signum is None
    if complete:
        save("done")
    finalists = [
        pick.Candidate(f"ga-{i + 1}", x, float(c))
        for i, (x, c) in enumerate(zip(*ga.top_candidates(ga_state, cfg.pick.candidates)))
    ]
    finalists += [
        pick.Candidate(f"refine-{i + 1}", np.asarray(r["x"]), r["cost"])
        for i, r in enumerate(done_refine)
    ]
    best = min(finalists, key=lambda c: c.search_cost)
    summary = {
        "problem": objective.name,
        "algorithm": cfg.ga.algorithm,
        "refine_method": cfg.refine.method,
        "complete": complete,
        "generations": int(ga_state.generation),
        "evaluations": evaluations,
        "ga_best_cost": float(ga_state.best_cost),
        "refined_cost": min((r["cost"] for r in done_refine), default=None),
        "walked": None,
        "devices": jax.device_count(),
        "processes": jax.process_count(),
        "wall_s": wall(),
    }

    def take(c: pick.Candidate, **extra: Any) -> None:
        """Make c the run's result: its summary fields and, for the walking model, best_params.json."""
        summary.update(
            best_cost=c.search_cost, best_from=c.label, best_x=[float(v) for v in c.x], **extra
        )
        if objective.dim == params.DIM:
            params.save_json(run_dir / "best_params.json", np.asarray(params.to_physical(c.x)))

    if writer:
        # cheapest and most valuable first: a failure in pick/trace/describe keeps the parameters
        take(best)
        runs.write_json(run_dir / "summary.json", summary)
        if complete:
            chosen = pick.pick(objective.evaluate, finalists, cfg.pick.candidates)
            best = chosen.candidate
            take(best, walked=chosen.walked, picked_from=list(chosen.tried))
            if objective.trace is not None:
                runs.write_npz(run_dir / "trace.npz", objective.trace(best.x))
            if objective.describe is not None:
                summary = {**objective.describe(best.x), **summary}
            runs.write_json(run_dir / "summary.json", summary)

    if not complete:
        code = EXIT_SIGNAL.get(stop.signum, 1)
        print(
            f"interrupted: checkpoint saved in {run_dir}; resume with:\n"
            f"  python -m walkopt.search {args.config} --resume {run_dir}",
            file=sys.stderr,
        )
        return code
    if writer:
        print(f"results: {run_dir}")
        print(
            f"best cost {best.search_cost:.6g} from {best.label} (GA {summary['ga_best_cost']:.6g}, "
            f"refined {_fmt(summary['refined_cost'])}), "
            f"walks alone: {'yes' if summary['walked'] else 'no'}, "
            f"{evaluations} evaluations in {summary['wall_s']:.1f} s"
        )
    return 0


def _fmt(value: float | None) -> str:
    return "-" if value is None else f"{value:.6g}"


def _progress(console: Any, disable: bool) -> Any:
    """The live display: stage, done/total, best cost, fraction walking, rollouts/s, ETA."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("best {task.fields[best]}"),
        TextColumn("walking {task.fields[walking]}"),
        TextColumn("{task.fields[rate]} rollouts/s"),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
        console=console,
        disable=disable,
    )


if __name__ == "__main__":
    sys.exit(main())
