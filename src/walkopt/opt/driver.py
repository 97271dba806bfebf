"""The search loop: the config's stages in order, each from the last one's result, then the pick.

Each stage scores candidates with the objective of its own settings (`objective_for(stage.cfg)`,
built once per distinct setting); the final pick and the results use the last stage's.

After every unit of work (a generation, an iteration) the checkpoint is saved before history.csv,
so nothing shown as done is lost; `stop()` returning True ends the loop at the next such point and
leaves a checkpoint that `--resume` continues in whatever stage it was written. Only process 0
writes files.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jax
import numpy as np

from walkopt import io as files
from walkopt.config import Config
from walkopt.model import params
from walkopt.opt import checkpoint, display, pick, runs
from walkopt.opt.objective import Objective
from walkopt.opt.runs import RunError
from walkopt.opt.stages import GAStage, Stage, stages


@dataclasses.dataclass(frozen=True)
class Outcome:
    """How a search ended: complete or stopped, its results folder and summary."""

    complete: bool
    run_dir: Path
    summary: dict[str, Any]


@dataclasses.dataclass
class _Books:
    """The driver's running record: history rows, evaluations, wall time, and the saving of both."""

    path: Path
    fingerprint: str
    writer: bool
    history: list[dict]
    evaluations: int
    wall_before: float
    started: float = dataclasses.field(default_factory=time.perf_counter)

    def wall(self) -> float:
        return self.wall_before + time.perf_counter() - self.started

    def save(self, stage: str, plan: tuple[Stage, ...], states: list[Any]) -> None:
        """Checkpoint (every stage's state so far) first, then history.csv."""
        if not self.writer:
            return
        doc = {
            "stage": stage,
            "states": [s.to_numpy(x) for s, x in zip(plan, states)],
            "history": self.history,
            "wall_s": self.wall(),
            "evaluations": self.evaluations,
        }
        checkpoint.save_checkpoint(self.path / "checkpoint.pkl", self.fingerprint, doc)
        runs.write_history(self.path / "history.csv", self.history)


def _objectives(
    plan: tuple[Stage, ...], objective_for: Callable[[Config], Objective]
) -> list[Objective]:
    """Each stage's objective; stages whose settings define the same problem share one."""
    built: dict[str, Objective] = {}
    out = []
    for stage in plan:
        key = json.dumps(
            stage.cfg.model_dump(include={"problem", "subject", "simulation", "cost"}),
            sort_keys=True,
        )
        if key not in built:
            built[key] = objective_for(stage.cfg)
        out.append(built[key])
    return out


def search(
    cfg: Config,
    objective_for: Callable[[Config], Objective],
    resume: bool,
    quiet: bool,
    stop: Callable[[], bool],
) -> Outcome:
    """Run (or resume) the search of `cfg` into `cfg.output.dir`; `objective_for` builds the
    objective of a stage's settings."""
    run_dir = Path(cfg.output.dir)
    writer = jax.process_index() == 0
    plan = stages(cfg)
    objectives = _objectives(plan, objective_for)
    dim = objectives[0].dim
    names = [s.name for s in plan]
    doc = None
    if resume:
        doc = checkpoint.load_checkpoint(run_dir / "checkpoint.pkl", cfg.fingerprint())
    elif writer:
        runs.prepare(run_dir, cfg.output.overwrite)
    if writer and not (run_dir / "config.yaml").exists():
        files.write_text(run_dir / "config.yaml", cfg.to_yaml())
    try:
        books = _Books(
            run_dir,
            cfg.fingerprint(),
            writer,
            list(doc["history"]) if doc else [],
            int(doc["evaluations"]) if doc else 0,
            float(doc["wall_s"]) if doc else 0.0,
        )
        at = (
            len(plan) if doc and doc["stage"] == "done" else names.index(doc["stage"]) if doc else 0
        )
        saved = doc["states"] if doc else []
        states = [plan[i].from_numpy(saved[i], dim) for i in range(len(saved))]
    except (KeyError, TypeError, ValueError, IndexError, AttributeError):
        raise RunError(f"checkpoint {run_dir / 'checkpoint.pkl'} is corrupt") from None
    if doc and writer:
        done = ", ".join(
            f"{s.description} {'{}/{}'.format(*s.progress(x))} done" for s, x in zip(plan, states)
        )
        print(f"resuming {run_dir} in stage {doc['stage']} ({done})", file=sys.stderr)

    complete = True
    with display.progress(quiet or not writer) as bar:
        for i, stage in enumerate(plan):
            if i >= len(states):
                start = plan[i - 1].result(states[i - 1], cfg.pick.candidates) if i else []
                states.append(stage.init(objectives[i], start))
                books.evaluations += stage.init_evaluations
                books.save(stage.name, plan, states)
            task = display.add_stage(bar, stage.description, *stage.progress(states[i]))
            if i < at:
                continue
            tick = time.perf_counter()
            while not stage.done(states[i]):
                if stop():
                    complete = False
                    break
                states[i], row = stage.step(objectives[i], states[i])
                now = time.perf_counter()
                row["rollouts_per_s"] = row.pop("rollouts") / max(now - tick, 1e-9)
                row["wall_s"] = books.wall()
                tick = now
                books.evaluations += row.pop("evaluations")
                books.history.append(row)
                books.save(stage.name, plan, states)
                display.show_row(bar, task, stage.progress(states[i])[0], row)
            if not complete:
                break
    if complete:
        books.save("done", plan, states)
    summary = _finish(cfg, objectives[-1], plan, states, books, complete)
    return Outcome(complete, run_dir, summary)


def _finish(
    cfg: Config,
    objective: Objective,
    plan: tuple[Stage, ...],
    states: list[Any],
    books: _Books,
    complete: bool,
) -> dict[str, Any]:
    """The summary and best_params.json; when complete, the final pick, its trace and metrics.

    The finalists are the last GA stage's and the refinement's results: scored on the objective
    that the pick and the results use (an earlier stage's costs are of another objective).
    """
    ga_stages = [i for i, s in enumerate(plan) if isinstance(s, GAStage)]
    finalists = [
        c
        for s, x in zip(plan[ga_stages[-1] :], states[ga_stages[-1] :])
        for c in s.result(x, cfg.pick.candidates)
    ]
    by_stage = {s.name: s.summary(x) for s, x in zip(plan, states)}
    last = by_stage[plan[ga_stages[-1]].name]
    best = min(finalists, key=lambda c: c.search_cost)
    summary: dict[str, Any] = {
        "problem": objective.name,
        "algorithm": last["algorithm"],
        "refine_method": cfg.refine.method,
        "complete": complete,
        "generations": sum(by_stage[plan[i].name]["generations"] for i in ga_stages),
        "evaluations": books.evaluations,
        "ga_best_cost": last["best_cost"],
        "refined_cost": by_stage.get("refine", {}).get("best_cost"),
        "walked": None,
        "devices": jax.device_count(),
        "processes": jax.process_count(),
        "wall_s": books.wall(),
        "stages": list(by_stage.values()),
    }
    if not books.writer:
        return summary
    run_dir = books.path

    def take(c: pick.Candidate, **extra: Any) -> None:
        """Make c the run's result: its summary fields and, for the walking model, best_params.json."""
        summary.update(
            best_cost=c.search_cost, best_from=c.label, best_x=[float(v) for v in c.x], **extra
        )
        if objective.dim == params.DIM:
            params.save_json(run_dir / "best_params.json", np.asarray(params.to_physical(c.x)))

    # cheapest and most valuable first: a failure in pick/trace/describe keeps the parameters
    take(best)
    files.write_json(run_dir / "summary.json", summary)
    if complete:
        check = objective.check if cfg.pick.half_timestep else None
        chosen = pick.pick(objective.evaluate, finalists, cfg.pick.candidates, check)
        converged = None if chosen.check is None else chosen.check["converged"]
        take(
            chosen.candidate,
            walked=chosen.walked,
            converged=converged,
            half_timestep=chosen.check,
            picked_from=list(chosen.tried),
        )
        if objective.trace is not None:
            files.write_npz(run_dir / "trace.npz", objective.trace(chosen.candidate.x))
        if objective.describe is not None:
            summary = {**objective.describe(chosen.candidate.x), **summary}
        files.write_json(run_dir / "summary.json", summary)
    return summary
