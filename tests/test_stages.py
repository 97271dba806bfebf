"""The stage protocol on the sphere: every stage's `State` says how far it is, the same through a
checkpoint, and this module's views of it (`done`, `summary_of`, `history_row`, `description`)
are the same for every stage."""

from __future__ import annotations

import numpy as np

from walkopt.config import parse_config
from walkopt.opt import checkpoint, synthetic
from walkopt.opt.stages import (
    SEARCH_STAGES,
    Step,
    description,
    done,
    history_row,
    stages,
    summary_of,
)

DOC = {
    "problem": "sphere",
    "stages": [
        {
            "name": "map",
            "kind": "discovery",
            "discovery": {
                "descriptors": ["coordinate_0", "coordinate_1"],
                "lower": [0, 0],
                "upper": [1, 1],
                "bins": [3, 3],
                "batch": 16,
                "generations": 2,
            },
        },
        {"name": "narrow", "ga": {"algorithm": "SAMR_GA", "generations": 3, "population": 8}},
    ],
    "refine": {"method": "adam", "iterations": 2, "top_k": 2, "learning_rate": 0.05},
    "pick": {"restarts": 0},
    "devices": {"count": 1},
}


def same_view(a, b) -> bool:
    return (a.iteration, a.total, a.summary) == (b.iteration, b.total, b.summary)


def test_every_stage_counts_its_work_and_keeps_its_view_through_a_checkpoint():
    objective = synthetic.sphere()
    plan = stages(parse_config(DOC))
    assert [description(s) for s in plan] == ["map (MAP-Elites)", "narrow (SAMR_GA)", "refine adam"]
    states, rows = [], []
    for stage in plan:
        start = [] if stage.start_from is None else plan[stage.start_from].result(states[-1], 4)
        state = stage.init(objective, start)
        assert state.iteration == 0 and not done(state)
        while not done(state):
            before = state.iteration
            state, step = stage.step(objective, state)
            assert isinstance(step, Step) and state.iteration == before + 1
            doc = checkpoint._unpack(checkpoint._pack(stage.to_doc(state)))  # as saved
            assert same_view(stage.from_doc(doc, objective.dim), state)
            rows.append(history_row(step, 0.5, 9.0))
        assert state.iteration == state.total
        states.append(state)
    summaries = [summary_of(s, x) for s, x in zip(plan, states)]
    assert [list(s) for s in summaries] == [
        ["stage", "algorithm", "generations", "best_cost", "cells", "walker_cells", "timestep_s"],
        ["stage", "algorithm", "generations", "best_cost", "timestep_s"],
        ["stage", "method", "refined", "best_cost"],
    ]
    assert [s["generations"] for s in summaries[:2]] == [2, 3] and summaries[2]["refined"] == 2
    assert [r["stage"] for r in rows] == ["map"] * 2 + ["narrow"] * 3 + ["refine-1"] * 2 + [
        "refine-2"
    ] * 2
    assert [r["iteration"] for r in rows] == [1, 2, 1, 2, 3, 1, 2, 1, 2]
    for row in rows:  # stage, iteration, the stage's own columns, then the pace and wall time
        assert list(row)[:2] == ["stage", "iteration"] and list(row)[-2:] == [
            "rollouts_per_s",
            "wall_s",
        ]
        assert row["wall_s"] == 9.0 and np.isfinite(row["best_cost"])
    assert all(isinstance(s, SEARCH_STAGES) for s in plan[:2])
