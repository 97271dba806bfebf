"""`walkopt.sweep`: a map's speed columns checked as the pick checks, resumed, and its bad input."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from walkopt import manifest, sweep
from walkopt.config import parse_config
from walkopt.model import params

SETTINGS = {  # a short walk at a coarse step, checked at 1 ms and 0.5 ms within 6 %
    "simulation": {"timestep_s": 0.001, "gait_cycles": 3, "time_limit_s": 6.0},
    "pick": {"half_timestep_tolerance": 0.06},
}


def _run(tmp_path: Path, rows: list[tuple[int, float, float, bool, object]]) -> Path:
    """A results folder with a config and a map of (cell, column speed, cost, walked, params)."""
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.yaml").write_text(parse_config(SETTINGS).to_yaml())
    names = list(params.NAMES)
    with open(run / "map.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["cell", "cell_speed_m_s", "cell_step_length_m", "cost", "walked", *names])
        for cell, speed, cost, walked, point in rows:
            w.writerow([cell, speed, 0.6, cost, walked, *map(float, point)])
    manifest.add(run, ["config.yaml", "map.csv"])
    return run


def _read(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.slow  # three sweeps end to end; the bad-argument tests stay
def test_a_walker_column_is_verified_and_a_faller_column_is_not(tmp_path, capsys):
    walker, faller = params.defaults(), params.literature()
    run = _run(
        tmp_path,
        [
            (1, 1.15, 0.07, True, walker),
            (2, 0.85, 0.05, True, faller),  # marked a walker, but it falls at 10 cycles
            (3, 0.85, 0.06, True, walker),  # the column's second: tried after the faller
            (4, 1.25, 0.03, False, walker),  # a faller's cell is never tried
            (5, 0.45, 0.04, True, walker),  # outside --low
        ],
    )
    assert sweep.main([str(run), "--tries", "1"]) == 0
    rows = _read(run / "sweep.csv")
    assert [(r["cell_speed_m_s"], r["cell"], r["passed"]) for r in rows] == [
        ("0.85", "2", "False"),
        ("1.15", "1", "True"),
    ]
    walked = rows[1]
    assert 0.5 < float(walked["speed"]) < 2.0 and float(walked["max_change"]) <= 0.06
    assert 0.02 < float(walked["mechanical_cost_of_transport"]) < 0.2
    assert "sweep.csv" in manifest.read(run)
    # resumed: the columns done are kept, and only with --overwrite redone (with 2 tries, the
    # 0.85 column's second cell, the walker, passes)
    before = (run / "sweep.csv").read_bytes()
    assert sweep.main([str(run), "--tries", "2"]) == 0
    assert (run / "sweep.csv").read_bytes() == before
    assert sweep.main([str(run), "--tries", "2", "--overwrite"]) == 0
    again = _read(run / "sweep.csv")
    assert [(r["cell"], r["tried"], r["passed"]) for r in again] == [
        ("3", "2", "True"),
        ("1", "1", "True"),
    ]
    assert again[1] == walked  # the same walker checked again gives the same row


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--low", "1.2", "--high", "1.0"], "--low and --high: need 0 <= low <= high"),
        (["--tries", "0"], "--tries: must be in 1..1000"),
        (["--speed", "1"], "unrecognized arguments: --speed"),
    ],
)
def test_bad_arguments_are_one_line_errors(tmp_path, capsys, args, message):
    run = _run(tmp_path, [])
    assert sweep.main([str(run), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_a_run_without_a_map_or_config_is_a_one_line_error(tmp_path, capsys):
    run = _run(tmp_path, [])
    (run / "map.csv").unlink()
    assert sweep.main([str(run)]) == 2
    assert "map.csv does not exist: the run has no discovery stage" in capsys.readouterr().err
    (run / "config.yaml").unlink()
    assert sweep.main([str(run)]) == 2
    assert "config.yaml" in capsys.readouterr().err
    (run / "map.csv").write_text("a,b\n1,2\n")
    (run / "config.yaml").write_text(parse_config(SETTINGS).to_yaml())
    assert sweep.main([str(run)]) == 2
    assert "is not a map of speeds (no column cell, cell_speed_m_s" in capsys.readouterr().err
