"""The live progress display of a search: one bar per stage with its best cost and pace."""

from __future__ import annotations

from typing import Any

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)


def progress(disable: bool) -> Progress:
    """Stage, done/total, best cost, fraction walking, rollouts/s, elapsed and remaining time."""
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
        console=Console(stderr=True),
        disable=disable,
    )


def add_stage(p: Progress, description: str, done: int, total: int) -> TaskID:
    """A bar for one stage."""
    return p.add_task(description, total=total, completed=done, best="-", walking="-", rate="-")


def show_row(p: Progress, task: TaskID, done: int, row: dict[str, Any], population: bool) -> None:
    """Show a history row on its stage's bar: the fraction walking of a population, or whether
    the one point walks."""
    walking = row["frac_walked"]
    p.update(
        task,
        completed=done,
        best=f"{row['best_cost']:.5g}",
        walking=f"{walking:.0%}" if population else ("yes" if walking else "no"),
        rate=f"{row['rollouts_per_s']:.3g}",
    )
