"""The search loop: the config's stages in order, each from the last one's result, then the pick;
when the pick finds no walker that passes, the last stage again at half the time step
(`pick.restarts`).

Each stage scores candidates with the objective of its own settings (`objective_for(stage.cfg)`,
built once per distinct setting); a run's pick and result use its last stage's. A run of the
stages (the first, or a restart) ends with its own pick; the first pick that passes ends the search,
and if none does, the cheapest walker of all picks is the result.

After every unit of work (a generation, an iteration) the checkpoint is saved before history.csv,
so nothing shown as done is lost; `stop()` returning True ends the loop at the next such point (or
between two candidates of a pick) and leaves a checkpoint that `--resume` continues in whatever
stage it was written. Only process 0 writes files.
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

from walkopt import files
from walkopt.config import Config
from walkopt.opt import checkpoint, discovery, display, pick, runs
from walkopt.opt.objective import Objective
from walkopt.opt.runs import RunError
from walkopt.opt.stages import (
    SEARCH_STAGES,
    DiscoveryStage,
    RefineStage,
    Stage,
    State,
    description,
    done,
    history_row,
    stages,
    summary_of,
)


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
    prepared: runs.Prepared | None  # an overwritten run's files, kept until the first save
    started: float = dataclasses.field(default_factory=time.perf_counter)

    def wall(self) -> float:
        return self.wall_before + time.perf_counter() - self.started

    def save(
        self, stage: str, plan: tuple[Stage, ...], states: list[State], picks: list[pick.Pick]
    ) -> None:
        """Checkpoint (every stage's state and every pick so far) first, then history.csv."""
        if not self.writer:
            return
        doc = {
            "stage": stage,
            "states": [s.to_doc(x) for s, x in zip(plan, states)],
            "picks": [pick.to_doc(p) for p in picks],
            "history": self.history,
            "wall_s": self.wall(),
            "evaluations": self.evaluations,
        }
        checkpoint.save_checkpoint(self.path / "checkpoint.pkl", self.fingerprint, doc)
        runs.write_history(self.path / "history.csv", self.history)
        if self.prepared is not None:
            self.prepared.keep()
            self.prepared = None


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
    doc = None
    prepared = None
    if resume:
        doc = checkpoint.load_checkpoint(run_dir / "checkpoint.pkl", cfg.fingerprint())
        if isinstance(doc, dict) and doc.get("stage") == "done":
            return _finished(run_dir)
    elif writer:
        prepared = runs.prepare(run_dir, cfg.output.overwrite)
    try:
        if writer and not (run_dir / "config.yaml").exists():
            files.write_text(run_dir / "config.yaml", cfg.to_yaml())
        return _search(cfg, objectives, plan, doc, prepared, quiet, stop)
    except BaseException:
        if prepared is not None:
            prepared.undo()  # failed before its first checkpoint: the folder as it was
        raise


def _finished(run_dir: Path) -> Outcome:
    """A finished run, resumed: its results as they are, nothing written."""
    try:
        summary = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        raise RunError(f"{run_dir} holds a finished run whose summary.json is unreadable") from None
    if jax.process_index() == 0:
        print(f"nothing to resume: {run_dir} holds a finished run", file=sys.stderr)
    return Outcome(True, run_dir, summary)


def _search(
    cfg: Config,
    objectives: list[Objective],
    plan: tuple[Stage, ...],
    doc: dict[str, Any] | None,
    prepared: runs.Prepared | None,
    quiet: bool,
    stop: Callable[[], bool],
) -> Outcome:
    """The stages and picks of `search`, from the checkpoint `doc` if resumed."""
    run_dir = Path(cfg.output.dir)
    writer = jax.process_index() == 0
    books, at, states, picks = _restore(cfg, plan, doc, prepared, writer, objectives[0].dim)
    if doc and writer:
        ran = ", ".join(
            f"{description(s)} {x.iteration}/{x.total} done" for s, x in zip(plan, states)
        )
        print(f"resuming {run_dir} in stage {doc['stage']} ({ran})", file=sys.stderr)

    complete = True
    with display.progress(quiet or not writer) as bar:
        for i, stage in enumerate(plan):
            if i >= len(states):
                _start_stage(cfg, objectives[i], plan, i, states, books, picks)
            task = display.add_stage(bar, description(stage), states[i].iteration, states[i].total)
            if i >= at and not _run_stage(
                objectives[i], plan, i, states, books, picks, bar, task, stop
            ):
                complete = False
                break
            if i + 1 < len(plan) and plan[i + 1].attempt == stage.attempt:
                continue  # the pick comes after the last stage of a run
            if len(picks) <= stage.attempt and not _pick_run(
                cfg, objectives[i], plan, stage, states, books, picks, stop
            ):
                complete = False
                break
            if picks[stage.attempt].passed:
                break
    if complete:
        books.save("done", plan, states, picks)
    scored = _scored_with(plan, objectives, states, picks)
    summary = _finish(cfg, scored, plan, states, books, complete, picks)
    return Outcome(complete, run_dir, summary)


def _restore(
    cfg: Config,
    plan: tuple[Stage, ...],
    doc: dict[str, Any] | None,
    prepared: runs.Prepared | None,
    writer: bool,
    dim: int,
) -> tuple[_Books, int, list[State], list[pick.Pick]]:
    """The books, the stage to go on in, the states and the picks of the checkpoint `doc` (or of
    a fresh run)."""
    run_dir = Path(cfg.output.dir)
    names = [s.name for s in plan]
    try:
        books = _Books(
            run_dir,
            cfg.fingerprint(),
            writer,
            list(doc["history"]) if doc else [],
            int(doc["evaluations"]) if doc else 0,
            float(doc["wall_s"]) if doc else 0.0,
            prepared,
        )
        at = (
            len(plan) if doc and doc["stage"] == "done" else names.index(doc["stage"]) if doc else 0
        )
        saved = doc["states"] if doc else []
        states = [plan[i].from_doc(saved[i], dim) for i in range(len(saved))]
        picks = [pick.from_doc(p) for p in doc.get("picks", [])] if doc else []
    except (KeyError, TypeError, ValueError, IndexError, AttributeError):
        raise RunError(f"checkpoint {run_dir / 'checkpoint.pkl'} is corrupt") from None
    return books, at, states, picks


def _start_stage(
    cfg: Config,
    objective: Objective,
    plan: tuple[Stage, ...],
    i: int,
    states: list[State],
    books: _Books,
    picks: list[pick.Pick],
) -> None:
    """Start stage i (from its start stage's result) and save the checkpoint."""
    stage = plan[i]
    j = stage.start_from
    start = [] if j is None else plan[j].result(states[j], max(cfg.pick.candidates, stage.starts))
    states.append(stage.init(objective, start))
    books.evaluations += stage.init_evaluations
    books.save(stage.name, plan, states, picks)


def _run_stage(
    objective: Objective,
    plan: tuple[Stage, ...],
    i: int,
    states: list[State],
    books: _Books,
    picks: list[pick.Pick],
    bar: Any,
    task: Any,
    stop: Callable[[], bool],
) -> bool:
    """Step stage i until it is done, saving and showing each step; False if stopped."""
    stage = plan[i]
    tick = time.perf_counter()
    while not done(states[i]):
        if stop():
            return False
        states[i], step = stage.step(objective, states[i])
        now = time.perf_counter()
        row = history_row(step, max(now - tick, 1e-9), books.wall())
        tick = now
        books.evaluations += step.evaluations
        books.history.append(row)
        books.save(stage.name, plan, states, picks)
        display.show_row(bar, task, states[i].iteration, row, isinstance(stage, SEARCH_STAGES))
    return True


def _pick_run(
    cfg: Config,
    objective: Objective,
    plan: tuple[Stage, ...],
    stage: Stage,
    states: list[State],
    books: _Books,
    picks: list[pick.Pick],
    stop: Callable[[], bool],
) -> bool:
    """The pick of the run of the stages that `stage` ends, saved; False if stopped."""
    _finish(cfg, objective, plan, states, books, False, picks)  # the result so far
    chosen = _pick(cfg, objective, plan, states, stage.attempt, stop)
    if chosen is None:
        return False
    picks.append(chosen)
    books.save(stage.name, plan, states, picks)
    if books.writer and not chosen.passed and stage.attempt < cfg.pick.restarts:
        again = next(s for s in plan if s.attempt == stage.attempt + 1)
        print(
            "the pick found no walker that passes; restart "
            f"{stage.attempt + 1} of {cfg.pick.restarts}: {again.name} at a time "
            f"step of {again.cfg.simulation.timestep_s * 1e3:g} ms",
            file=sys.stderr,
        )
    return True


def _scored_with(
    plan: tuple[Stage, ...],
    objectives: list[Objective],
    states: list[State],
    picks: list[pick.Pick],
) -> Objective:
    """The objective the result was scored with: that of its pick's run of the stages (before the
    first pick, the latest stage's)."""
    if not picks:
        return objectives[len(states) - 1]
    chosen = _chosen(picks)
    attempt = next(i for i, p in enumerate(picks) if p is chosen)
    return objectives[max(i for i, s in enumerate(plan) if s.attempt == attempt)]


def _results(
    plan: tuple[Stage, ...], states: list[State], k: int, attempt: int
) -> list[pick.Candidate]:
    """The results of one run of the stages, all scored on one objective: those of its last GA
    stage that has a state and of the stages after it (the refinement)."""
    ran = [(s, x) for s, x in zip(plan, states) if s.attempt == attempt]
    last = max(j for j, (s, _) in enumerate(ran) if isinstance(s, SEARCH_STAGES))
    return [c for s, x in ran[last:] for c in s.result(x, k)]


def _pick(
    cfg: Config,
    objective: Objective,
    plan: tuple[Stage, ...],
    states: list[State],
    attempt: int,
    stop: Callable[[], bool],
) -> pick.Pick | None:
    """The pick of one run of the stages (None if stopped)."""
    check = objective.check if cfg.pick.half_timestep else None
    finalists = _results(plan, states, cfg.pick.candidates, attempt)
    return pick.pick(objective.evaluate, finalists, cfg.pick.candidates, check, stop)


def _chosen(picks: list[pick.Pick]) -> pick.Pick:
    """The search's result among the picks: the first that passed, else the cheapest walker alone,
    else the first."""
    walkers = [p for p in picks if p.walked]
    return next(
        (p for p in picks if p.passed), min(walkers, key=lambda p: p.cost, default=picks[0])
    )


def _map_rows(stage: DiscoveryStage, state: State, objective: Objective) -> list[dict]:
    """A discovery stage's archive as map.csv rows; points as the objective's named parameters, if
    it names them (the walking model: its physical parameters)."""
    rows = discovery.table(state.inner, stage.cfg)
    if objective.parameters is None:
        return rows
    for row in rows:
        x = np.asarray([row.pop(f"x{i}") for i in range(objective.dim)], np.float32)
        row.update(objective.parameters(x))
    return rows


def _finish(
    cfg: Config,
    objective: Objective,
    plan: tuple[Stage, ...],
    states: list[State],
    books: _Books,
    complete: bool,
    picks: list[pick.Pick],
) -> dict[str, Any]:
    """The summary and best_params.json of the result so far (a pick's, or before the first pick
    the best point of the latest stages); when complete, also the result's trace and metrics."""
    ran = list(zip(plan, states))
    summary = _summary(cfg, objective, ran, books, complete)
    if not books.writer:
        return summary
    run_dir = books.path
    mapped = [(s, x) for s, x in ran if isinstance(s, DiscoveryStage)]
    if mapped:
        runs.write_map(run_dir / "map.csv", _map_rows(*mapped[-1], objective))
    if not picks:
        attempt = [s for s, _ in ran if isinstance(s, SEARCH_STAGES)][-1].attempt
        latest = _results(plan, states, cfg.pick.candidates, attempt)
        _take(summary, objective, run_dir, min(latest, key=lambda c: c.search_cost))
        files.write_json(run_dir / "summary.json", summary)
        return summary
    chosen = _chosen(picks)
    _take(
        summary,
        objective,
        run_dir,
        chosen.candidate,
        walked=chosen.walked,
        converged=None if chosen.check is None else chosen.check["converged"],
        half_timestep=chosen.check,
        picked_from=[t for p in picks for t in p.tried],
    )
    # cheapest and most valuable first: a failure in trace/describe keeps the parameters
    files.write_json(run_dir / "summary.json", summary)
    if complete:
        if objective.trace is not None:
            files.write_npz(run_dir / "trace.npz", objective.trace(chosen.candidate.x))
        if objective.describe is not None:
            summary = {**objective.describe(chosen.candidate.x), **summary}
        files.write_json(run_dir / "summary.json", summary)
    return summary


def _summary(
    cfg: Config,
    objective: Objective,
    ran: list[tuple[Stage, State]],
    books: _Books,
    complete: bool,
) -> dict[str, Any]:
    """The summary's fields of the stages run so far (the result's are added by `_take`)."""
    by_stage = {s.name: summary_of(s, x) for s, x in ran}
    ga_ran = [s for s, _ in ran if isinstance(s, SEARCH_STAGES)]
    last = by_stage[ga_ran[-1].name]
    refined = [by_stage[s.name] for s, _ in ran if isinstance(s, RefineStage)]
    return {
        "problem": objective.name,
        "algorithm": last["algorithm"],
        "refine_method": cfg.refine.method,
        "start": cfg.start(),
        "complete": complete,
        "generations": sum(by_stage[s.name]["generations"] for s in ga_ran),
        "evaluations": books.evaluations,
        "ga_best_cost": last["best_cost"],
        "refined_cost": refined[-1]["best_cost"] if refined else None,
        "restarts": ga_ran[-1].attempt,
        "walked": None,
        "devices": jax.device_count(),
        "processes": jax.process_count(),
        "wall_s": books.wall(),
        "stages": list(by_stage.values()),
    }


def _take(
    summary: dict[str, Any],
    objective: Objective,
    run_dir: Path,
    c: pick.Candidate,
    **extra: Any,
) -> None:
    """Make c the run's result: its summary fields and, if the objective saves its points (the
    walking model), best_params.json."""
    summary.update(
        best_cost=c.search_cost, best_from=c.label, best_x=[float(v) for v in c.x], **extra
    )
    if objective.save is not None:
        objective.save(run_dir / "best_params.json", c.x)
