"""The report CLI on the example results folder, its error handling, and the stick-figure kinematics."""

from __future__ import annotations

import csv
import json
import shutil
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
from PIL import Image

from walkopt import report
from walkopt.analysis import figures, gait, speed_sweep
from walkopt.analysis.report import FIGURES, ReportError, markdown, read_map, read_sweep
from walkopt.model import body, params
from walkopt.model.reference import WINTER_STRIDE
from walkopt.model.trace import AXES, SHAPES

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "example_run"


def pose(**angles: float) -> np.ndarray:
    """qpos with the given named coordinates set (others 0)."""
    names = ("x", "z", "pitch", "hip_r", "knee_r", "ankle_r", "hip_l", "knee_l", "ankle_l")
    q = np.zeros(9)
    for name, value in angles.items():
        q[names.index(name)] = value
    return q


def test_stick_points_match_mujoco_for_random_poses():
    """The drawing uses the model's kinematics: joint centres and contact points as MuJoCo C puts them."""
    m = body.mj_model(1.87)
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    qpos = rng.uniform(-0.6, 0.6, (5, 9))
    pts = figures.stick_points(qpos, 1.87)
    for k, q in enumerate(qpos):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        xz = lambda a: a[[0, 2]]
        np.testing.assert_allclose(pts["hip"][k], xz(d.xpos[1]), atol=1e-5)
        for leg, side in enumerate(body.LEGS):
            np.testing.assert_allclose(
                pts["knee"][k, leg], xz(d.xpos[m.body(f"shank_{side}").id]), atol=1e-5
            )
            np.testing.assert_allclose(
                pts["ankle"][k, leg], xz(d.xpos[m.body(f"foot_{side}").id]), atol=1e-5
            )
            np.testing.assert_allclose(
                pts["heel"][k, leg], xz(d.site_xpos[m.site(f"heel_{side}").id]), atol=1e-5
            )
            np.testing.assert_allclose(
                pts["toe"][k, leg], xz(d.site_xpos[m.site(f"toe_{side}").id]), atol=1e-5
            )


def test_stick_figure_signs():
    seg = body.segments(1.87)
    zero = figures.stick_points(pose(), 1.87)
    hip_z = body.standing_hip_height(1.87)
    np.testing.assert_allclose(zero["hip"], [0.0, hip_z], atol=1e-6)
    np.testing.assert_allclose(zero["vertex"], [0.0, hip_z + seg["hat"].length], atol=1e-6)
    np.testing.assert_allclose(zero["heel"][..., 1], 0.0, atol=1e-6)  # standing on the ground
    # hip flexion puts the knee in front; trunk lean puts the neck in front of the hip
    assert figures.stick_points(pose(hip_r=0.3), 1.87)["knee"][0, 0] > 0.1
    assert figures.stick_points(pose(pitch=0.2), 1.87)["neck"][0] > 0.05
    # knee flexion swings the shank back; dorsiflexion raises the toe above the heel
    p = figures.stick_points(pose(knee_r=0.5, ankle_l=0.2), 1.87)
    assert p["ankle"][0, 0] < p["knee"][0, 0]
    assert p["toe"][1, 1] > p["heel"][1, 1]


def test_cli_writes_figures_animation_report_and_agreement(tmp_path):
    run = tmp_path / "run"
    shutil.copytree(EXAMPLE, run)
    before = json.loads((run / "summary.json").read_text())
    assert report.main([str(run)]) == 0
    out = run / "report"
    for name in (*FIGURES, "gait.gif", "report.md", "agreement.json"):
        assert (out / name).stat().st_size > 0, name
    with Image.open(out / "gait.gif") as gif:
        assert gif.n_frames == pytest.approx(10.0 * 20, abs=2)  # ~10 s at 20 frames/s
        assert gif.size[0] >= 640
    assert (out / "gait.gif").stat().st_size <= 3 * 2**20
    md = (out / "report.md").read_text()
    assert "| walking speed (m/s) |" in md and "| SOL | SOL |" in md
    # the results folder is read, not written: only report/ is new
    assert json.loads((run / "summary.json").read_text()) == before
    agreement = json.loads((out / "agreement.json").read_text())
    assert (
        agreement["gait"]["mechanical_cost_of_transport"] == before["mechanical_cost_of_transport"]
    )
    assert -1.0 <= agreement["angle_deg"]["knee"]["r"] <= 1.0
    assert agreement["angle_deg"]["hip"]["r"] > 0.5  # the example run's hip follows Winter's
    assert not list(run.glob(".*.tmp"))


def test_out_option_and_missing_summary(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    shutil.copy(EXAMPLE / "trace.npz", run / "trace.npz")
    out = tmp_path / "elsewhere"
    assert report.main([str(run), "--out", str(out)]) == 0
    assert (out / "report.md").exists() and not (run / "report").exists()
    assert sorted(p.name for p in run.iterdir()) == ["trace.npz"]


def test_missing_folder_exits_2_with_one_line(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "walkopt.report", str(tmp_path / "nope")],
        check=False,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1
    assert "results folder not found" in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.parametrize("broken", ["trace", "summary", "no_trace"])
def test_bad_input_exits_2(tmp_path, capsys, broken):
    run = tmp_path / "run"
    shutil.copytree(EXAMPLE, run)
    if broken == "trace":
        (run / "trace.npz").write_bytes(b"\x00garbage")
    elif broken == "summary":
        (run / "summary.json").write_text("{not json")
    else:
        (run / "trace.npz").unlink()
    summary_before = (run / "summary.json").read_text()
    assert report.main([str(run)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith("walkopt.report: error:")
    assert (run / "summary.json").read_text() == summary_before


def test_toe_off_markers_model_and_winter():
    from test_analysis import regular_trace

    from walkopt.model.vocab import EVENTS

    trace = regular_trace(n_cycles=6, stride=1.0)
    to = EVENTS.index("TO")
    for start in np.flatnonzero(trace["events"][:, 0, EVENTS.index("HS")])[:-1]:
        trace["events"][start + 60, 0, to] = True  # 0.6 s into a 1 s stride (samples of 10 ms)
    assert figures.toe_off_pct(trace) == pytest.approx(60.0)
    assert 58.0 <= figures.human_toe_off_pct() <= 64.0  # Winter's stance is ~60-62 % of the cycle


def run_report(*args: str | Path) -> subprocess.CompletedProcess:
    """`python -m walkopt.report ARGS` in a real process."""
    return subprocess.run(
        [sys.executable, "-m", "walkopt.report", *map(str, args)],
        check=False,
        capture_output=True,
        text=True,
        timeout=300,
    )


def one_line_error(proc: subprocess.CompletedProcess) -> str:
    """The error line of a command refused as bad input (exit 2, one stderr line, no traceback)."""
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("walkopt.report: error: "), proc.stderr
    return lines[0]


def example_arrays() -> dict[str, np.ndarray]:
    """The example run's trace arrays."""
    with np.load(EXAMPLE / "trace.npz") as npz:
        return {k: npz[k] for k in npz.files}


def run_with_trace(tmp_path: Path, arrays: dict[str, np.ndarray]) -> Path:
    """A results folder holding the example's summary.json and a trace of these arrays."""
    run = tmp_path / "run"
    run.mkdir()
    shutil.copy(EXAMPLE / "summary.json", run / "summary.json")
    np.savez(run / "trace.npz", **arrays)
    return run


def short_run(tmp_path: Path) -> Path:
    """A results folder of the example's first second of walking: no steady cycle, a cheap
    report."""
    arrays = example_arrays()
    n = arrays["t"].size
    keep = arrays["t"] <= 1.0
    return run_with_trace(
        tmp_path, {k: v[keep] if v.ndim and len(v) == n else v for k, v in arrays.items()}
    )


@pytest.mark.parametrize(
    ("key", "reshape", "found", "expected"),
    [
        ("unit_force", lambda a: a[:, :, :8], "({n}, 2, 8)", "({n}, 2, 9) = (sample, leg, unit)"),
        ("events", lambda a: a[:-10], "({m}, 2, 6)", "({n}, 2, 6) = (sample, leg, event)"),
        ("joint_angle", lambda a: a.reshape(-1, 3, 2), "({n}, 3, 2)", "({n}, 2, 3)"),
    ],
)
def test_a_trace_of_wrong_shapes_is_a_one_line_error(tmp_path, key, reshape, found, expected):
    """Item 1: the right keys with wrong shapes: the key, the shape found and the one expected
    (n: the example trace's samples, m = n - 10)."""
    arrays = example_arrays()
    n = arrays["t"].size
    found, expected = (x.format(n=n, m=n - 10) for x in (found, expected))
    arrays[key] = reshape(arrays[key])
    run = run_with_trace(tmp_path, arrays)
    line = one_line_error(run_report(run))
    assert str(run / "trace.npz") in line and f"{key} has shape {found}" in line
    assert f"expected {expected}" in line
    assert not (run / "report").exists()


def test_a_malformed_energy_ledger_is_refused_before_any_file_is_written(tmp_path):
    """Item 2: summary.json's energy.stops_J not a number: its file and key, and no report."""
    run = tmp_path / "run"
    shutil.copytree(EXAMPLE, run, ignore=shutil.ignore_patterns("report"))
    summary = json.loads((run / "summary.json").read_text())
    summary["energy"]["stops_J"] = "abc"
    (run / "summary.json").write_text(json.dumps(summary))
    line = one_line_error(run_report(run))
    assert f"{run / 'summary.json'}: key energy.stops_J: expected a number" in line
    assert not (run / "report").exists()


@pytest.mark.parametrize("broken", ["out_is_a_file", "out_under_a_file", "foreign_npz", "pickled"])
def test_file_errors_name_the_file_and_the_problem(tmp_path, broken):
    """Item 3: no raw "[Errno N]" text, no numpy advice to allow pickles: the path and the problem."""
    run = tmp_path / "run"
    run.mkdir()
    shutil.copy(EXAMPLE / "trace.npz", run / "trace.npz")
    taken = tmp_path / "taken"
    taken.write_text("a file where the report folder would go")
    out = {"out_is_a_file": taken, "out_under_a_file": taken / "report"}.get(broken)
    if broken == "foreign_npz":
        np.savez(run / "trace.npz", a=np.arange(3), b=np.ones((2, 2)))
    elif broken == "pickled":
        np.savez(run / "trace.npz", allow_pickle=True, t=np.array([{"t": 0.0}], dtype=object))
    line = one_line_error(run_report(run, *(() if out is None else ("--out", out))))
    assert "Errno" not in line and "pickle" not in line
    if out is None:
        assert f"{run / 'trace.npz'} is not a walkopt trace file" in line
    else:
        assert line.endswith(f"cannot create folder {out}: {taken} is a file")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run", "taken"]


def test_a_gait_without_steady_cycles_gets_a_report_of_what_needs_none(tmp_path):
    """Item 4: the first second of the example walk (no steady cycle): exit 0, report.md with the
    energy ledger, Fig. 6 over time, the animation and the OpenSim files, and what is left out and
    why on stdout and in report.md; a stale figure of an earlier report is gone."""
    run = short_run(tmp_path)
    (run / "report").mkdir()
    for stale in ("fig3_fsm.png", "fig9_map.png"):  # no map.csv here: not a discovery run
        (run / "report" / stale).write_bytes(b"an earlier report's")
    proc = run_report(run)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    out = run / "report"
    written = sorted(p.name for p in out.iterdir())
    assert written == ["fig6_energy.png", "gait.gif", "grf.sto", "motion.mot", "report.md"]
    md = (out / "report.md").read_text()
    assert "## Not computed" in md and "## Energy ledger" in md
    c_mt = json.loads((EXAMPLE / "summary.json").read_text())["mechanical_cost_of_transport"]
    assert f"| mechanical cost of transport (-) | {c_mt:.3f} |" in md
    assert "![fig6_energy.png](fig6_energy.png)" in md and "fig3_fsm.png)" not in md
    assert "Map of gaits" not in md and "map.csv" not in md and "fig9" not in md
    why = "0 heel strike(s) of it, 4 needed"
    assert why in md
    said = [line for line in proc.stdout.splitlines() if line.startswith("not computed: ")]
    assert len(said) == 1 and why in said[0]
    assert all(name in said[0] for name in FIGURES if name != "fig6_energy.png")


def test_by_muscle_cost_says_why_its_total_is_not_table_one():
    """Item 5: the by-muscle total (trace, steady cycles, nominal start) next to Table I's c_mt
    (summary.json, the cost's whole rollout from the worst start) says why they differ."""
    from test_analysis import regular_trace

    trace = regular_trace(6)
    trace["ce_power"] = np.full((trace["t"].size, 2, 3), 10.0)
    md = markdown(gait.summarize(trace, {"mechanical_cost_of_transport": 0.05}))
    lines = md.splitlines()
    total = next(i for i, line in enumerate(lines) if line.startswith("| SOL | HFL | HEX | total"))
    why = lines[total + 4]
    assert why.startswith("The total is not Table I's c_mt")
    assert "4 steady cycles" in why and "nominal start" in why and "worst" in why


def test_fig4_names_both_strides_and_the_model_band_and_fig6_its_legs():
    """Item 6: Fig. 4's title gives the model's stride and Winter's, its legend the model's SD
    band; Fig. 6 says that both legs are summed and why there are two peaks a cycle."""
    from test_analysis import regular_trace

    trace = regular_trace(6, stride=1.2)
    fig4 = figures.plot_angles_torques(trace)
    title = fig4._suptitle.get_text()
    assert "model stride 1.20 s" in title and f"Winter stride {WINTER_STRIDE} s" in title
    labels = [t.get_text() for t in fig4.legends[0].get_texts()]
    assert "model ± 1 SD over cycles" in labels and "model" in labels

    n = trace["t"].size
    for key, axes in SHAPES.items():
        if key.startswith("power_"):
            trace[key] = np.ones((n, *(AXES[a] for a in axes[1:])))
    fig6 = figures.plot_energy(trace)
    title = fig6._suptitle.get_text()
    assert "both legs summed" in title and "two per cycle" in title
    assert all(ax.get_ylabel() == "power, both legs (W)" for ax in fig6.axes)


def test_the_reports_files_join_the_runs_manifest_and_overwrite_replaces_them(tmp_path):
    """A report inside a folder walkopt created is walkopt's: listed in the manifest, so that
    `--overwrite` removes it with the run's files, while a user's file in report/ stays."""
    from walkopt import manifest
    from walkopt.opt import runs

    run = short_run(tmp_path)
    manifest.add(run, runs.ARTIFACTS)  # as a search leaves it
    (run / "report").mkdir()
    (run / "report" / "mine.txt").write_text("my notes\n")
    assert run_report(run).returncode == 0
    owned = manifest.read(run)
    assert "report/report.md" in owned and "report/mine.txt" not in owned
    assert "report/fig9_map.png" in owned  # listed though not written: a later report may
    runs.prepare(run, overwrite=True).keep()
    assert sorted(p.name for p in (run / "report").iterdir()) == ["mine.txt"]


# A discovery stage's map.csv as the search writes it (`discovery.table`, `driver._map_rows`):
# cheapest first; the cheapest walker (cost 0.070, a speed band's penalty on top of its c_mt) is
# not the most economical one (c_mt 0.060), which the map calls the best.
MAP_ROWS = (  # cell, its centre (speed, step), the member's (speed, step), cost, c_mt, walked
    (100, 1.15, 0.70, 1.16, 0.71, 0.070, 0.065, True),
    (101, 1.25, 0.70, 1.22, 0.68, 0.080, 0.060, True),
    (120, 1.15, 0.80, 1.13, 0.82, 0.090, 0.075, True),
    (140, 1.05, 0.90, 1.07, 0.93, 0.100, 0.080, True),
    (10, 0.45, 0.30, 0.44, 0.31, 0.500, float("nan"), False),
    (30, 0.65, 0.40, 0.62, 0.42, 0.600, float("nan"), False),
)
MAP_HEADER = (
    "cell",
    "cell_speed_m_s",
    "cell_step_length_m",
    "speed_m_s",
    "step_length_m",
    "cost",
    "c_mt",
    "walked",
)


def write_map(run: Path, drop: str | None = None, **replace: object) -> Path:
    """MAP_ROWS as RUN/map.csv with the 19 parameters, without column `drop`, and the first
    row's values of `replace` (column=value) in place of its own."""
    rows = [
        {**dict(zip(MAP_HEADER, r, strict=True)), **dict.fromkeys(params.NAMES, 1.0)}
        for r in MAP_ROWS
    ]
    rows[0].update(replace)
    header = [c for c in rows[0] if c != drop]
    with (run / "map.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=header, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    return run / "map.csv"


def test_a_discovery_run_gets_its_map_of_gaits(tmp_path):
    """A results folder with map.csv: fig9_map.png, and report.md's map section with its figure,
    the counts and the best walker (lowest c_mt) with its speed and step length."""
    run = short_run(tmp_path)
    write_map(run)
    proc = run_report(run)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    with Image.open(run / "report" / "fig9_map.png") as png:
        assert png.format == "PNG" and png.size[0] >= 600
    md = (run / "report" / "report.md").read_text()
    section = md[md.index("## Map of gaits") :].split("\n## ")[0].strip().splitlines()
    assert section[2] == "![fig9_map.png](fig9_map.png)"
    assert "6 cells, 4 walker cells" in section[4]
    assert "best walker's c_mt 0.060 at speed 1.22 m/s, step length 0.68 m" in section[4]
    assert md.count("fig9_map.png") == 2  # once, in its section: not in the Figures list
    assert "map" not in "".join(line for line in proc.stdout.splitlines() if "not computed" in line)


def test_the_map_figure_names_its_cells_walkers_colour_and_table_one_gaits(tmp_path):
    """Fig. 9's title (cells, walkers, the best walker's c_mt), its colour bar, the fallers'
    legend and Table I's model and human gaits at the paper's speed and step length."""
    fig = figures.plot_map(read_map(write_map(tmp_path)))
    ax, bar = fig.axes
    assert "6 cells, 4 walkers" in ax.get_title() and "c_mt 0.060" in ax.get_title()
    assert bar.get_ylabel() == "c_mt (walkers)"
    assert "stepping stones" in fig.legends[0].get_texts()[0].get_text()
    marked = {t.get_text(): t.xy for t in ax.texts}
    assert sorted(marked) == ["Table I human", "Table I model"]
    for who in ("model", "human"):
        paper = gait.TABLE1_PAPER[who]
        assert marked[f"Table I {who}"] == (paper["speed"], paper["step_length"])
    assert ax.get_xlabel() == "speed (m/s)" and ax.get_ylabel() == "step length (m)"
    other = read_map(write_map(tmp_path))._replace(descriptors=("coordinate_0", "coordinate_1"))
    assert not figures.plot_map(other).axes[0].texts  # not a walking map: no Table I gaits
    kex = read_map(write_map(tmp_path))._replace(descriptors=("k_kex", "knee_peak_pct"))
    ax = figures.plot_map(kex).axes[0]  # a map over a parameter: its declared unit
    assert ax.get_xlabel() == "k_kex (N*m/rad)"
    assert ax.get_ylabel() == "stance knee flexion peak's time (% of cycle)"
    assert (
        "at k_kex 1.22 N*m/rad, stance knee flexion peak's time 0.68 % of cycle" in ax.get_title()
    )
    knee = kex._replace(descriptors=("knee_peak_deg", "knee_stop_share"))
    ax = figures.plot_map(knee).axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == (
        "stance knee flexion peak (deg)",
        "knee stop's share",
    )


@pytest.mark.parametrize(
    ("drop", "replace", "says"),
    [
        ("c_mt", {}, "column c_mt: missing"),
        (None, {"cost": "abc"}, 'column cost, line 2: expected a finite number, found "abc"'),
    ],
)
def test_a_malformed_map_is_refused_before_any_file_is_written(tmp_path, drop, replace, says):
    """A map.csv without a column the report reads, or with a cost that is not a number: one
    line naming the file and the column, exit 2, and no report."""
    run = tmp_path / "run"
    shutil.copytree(EXAMPLE, run, ignore=shutil.ignore_patterns("report"))
    path = write_map(run, drop, **replace)
    line = one_line_error(run_report(run))
    assert f"{path}: {says}" in line
    assert not (run / "report").exists()


@pytest.mark.parametrize(
    ("drop", "replace", "says"),
    [
        ("cell_step_length_m", {}, "columns cell_<descriptor>: expected 2"),
        ("speed_m_s", {}, "column speed_m_s: missing"),
        (None, {"walked": "yes"}, "column walked, line 2: expected True or False"),
        (None, {"c_mt": "nan"}, "column c_mt, line 2: expected a finite number"),  # a walker's
        (None, {"speed_m_s": ""}, 'column speed_m_s, line 2: expected a finite number, found ""'),
    ],
)
def test_read_map_names_the_column_and_line(tmp_path, drop, replace, says):
    """What else read_map refuses, in process."""
    path = write_map(tmp_path, drop, **replace)
    with pytest.raises(ReportError) as err:
        read_map(path)
    assert str(err.value).startswith(f"{path}: {says}")
    assert read_map(tmp_path / "absent.csv") is None


# A sweep.csv as `walkopt.sweep` writes it: a column with no verified walker, then two walkers.
SWEEP_ROWS = (
    (0.85, 86, 3, False, "", "", "", "", "", 0.06),
    (1.05, 136, 1, True, 1.05, 1.25, 0.66, 0.058, 0.004, 0.059),
    (1.25, 170, 2, True, 1.26, 1.18, 0.74, 0.066, 0.011, 0.069),
)


def write_sweep(run: Path, **replace: object) -> Path:
    """SWEEP_ROWS as RUN/sweep.csv, the first walker's values of `replace` in place of its own."""
    rows = [dict(zip(speed_sweep.COLUMNS, r, strict=True)) for r in SWEEP_ROWS]
    rows[1].update(replace)
    with (run / "sweep.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=speed_sweep.COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    return run / "sweep.csv"


def test_a_swept_run_gets_its_speed_sweep_beside_the_human_relation(tmp_path):
    """fig10_sweep.png, and report.md's sweep table: a row per column, '-' where none passed;
    the figure's human curve is s = 0.77 m (v / 1.27 m/s)^0.42 (Kuo 2001), by hand at 1.0 m/s."""
    run = short_run(tmp_path)
    write_sweep(run)
    proc = run_report(run)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    with Image.open(run / "report" / "fig10_sweep.png") as png:
        assert png.format == "PNG"
    md = (run / "report" / "report.md").read_text()
    table = md[md.index("## Speed sweep") :].split("\n## ")[0].strip().splitlines()[-3:]
    assert table == [
        "| 0.85 | no | - | - | - | - |",
        "| 1.05 | yes | 1.050 | 1.250 | 0.660 | 0.058 |",
        "| 1.25 | yes | 1.260 | 1.180 | 0.740 | 0.066 |",
    ]
    assert gait.human_step_length(1.0) == pytest.approx(0.77 * (1.0 / 1.27) ** 0.42)
    assert gait.human_stride_time(1.27) == pytest.approx(2 * 0.77 / 1.27)
    fig = figures.plot_sweep(read_sweep(run / "sweep.csv"))
    step = fig.axes[0].lines[0]
    assert list(step.get_xdata()) == [1.05, 1.26] and list(step.get_ydata()) == [0.66, 0.74]
    assert "2 of 3 speed columns" in fig.texts[0].get_text()


def test_a_malformed_sweep_is_refused_before_any_file_is_written(tmp_path):
    """A verified walker without a speed: one line naming the file, column and line; no report."""
    run = tmp_path / "run"
    shutil.copytree(EXAMPLE, run, ignore=shutil.ignore_patterns("report"))
    path = write_sweep(run, speed="")
    line = one_line_error(run_report(run))
    assert f"{path}: column speed, line 3: expected a finite number" in line
    assert not (run / "report").exists()
    write_sweep(run, passed="maybe")
    with pytest.raises(ReportError, match="column passed, line 3: expected True or False"):
        read_sweep(path)


def test_the_knee_moment_is_its_units_and_the_stop():
    """The example walker's knee moment split by carrier: the parts sum to the joint moment; where
    the knee is clear of its stops the stop's part vanishes (so the units' arms and signs account
    for all of it), and on the hyperextension stop (knee below 5 deg) it is a flexor moment. Its
    stance knee rests on the stop for about a third of the knee's moment (32 %), with its flexion
    peak early (4 % of the cycle, the human's about 15 %)."""
    trace = dict(np.load(EXAMPLE / "trace.npz"))
    parts = gait.knee_moments(trace)
    assert tuple(parts) == gait.KNEE_PARTS
    total = -trace["joint_torque"][:, :, 1] / float(trace["mass"])
    np.testing.assert_allclose(sum(parts.values()), total, atol=1e-9)
    knee = np.degrees(trace["joint_angle"][:, :, 1])
    clear, on = (knee > 5.05) & (knee < 149.9), knee < 4.95
    assert clear.sum() > 1000 and on.sum() > 100
    assert np.abs(parts["stop"][clear]).max() < 1e-4 * np.abs(total).max()
    assert parts["stop"][on].max() <= 1e-6 and parts["stop"][on].min() < -0.1
    mech = gait.knee_mechanics(trace)
    assert 0.25 < mech["stop_share_stance"] < 0.4
    assert mech["stance_flexion_peak_pct"] == 4.0
    fig = figures.plot_knee(trace)
    labels = [line.get_label() for line in fig.axes[0].lines]
    assert {"human (CGM2.3)", "model, knee moment", *gait.KNEE_PARTS} <= set(labels)


def test_the_hip_range_and_swing_flexion_peak_against_winters():
    """The example walker's hip swings through 66 deg (Winter's: 32.8) and flexes to 46 deg at 79 %
    of the cycle in swing (Winter's: 21.9 deg at 88 %); Winter's figures are its curve's own."""
    trace = dict(np.load(EXAMPLE / "trace.npz"))
    curve = gait.joint_curves(trace)["angle_deg"][0]
    hip = gait.hip_mechanics_against_humans(curve, curve[:, 0])
    assert hip["winter"]["range_deg"] == pytest.approx(32.82)
    assert hip["winter"]["swing_flexion_peak_deg"] == pytest.approx(21.87)
    assert hip["winter"]["swing_flexion_peak_pct"] == 88.0
    assert 60.0 < hip["model"]["range_deg"] < 68.0
    assert 42.0 < hip["model"]["swing_flexion_peak_deg"] < 50.0
    assert hip["model"]["range_deg"] == pytest.approx(curve[:, 0].max() - curve[:, 0].min())
    text = markdown(gait.summarize(trace))
    assert "Hip: range 65.5" in text and "(Winter: 32.820, CGM2.3: 39.108)" in text


def test_the_thigh_angle_is_the_hip_less_the_hat_pitch_and_cgms_the_hip_less_the_pelvis_tilt():
    """The thigh from the vertical: a HAT pitched 0.1 rad forward throughout lowers the thigh's
    curve by 5.73 deg and keeps its range; CGM2.3's thigh is its hip flexion less its pelvis's
    anterior tilt (at 0 %: 36.08 - 12.29 deg; swing peak 26.01 deg at 86 %)."""
    trace = dict(np.load(EXAMPLE / "trace.npz"))
    trace["hat_pitch"] = np.full_like(trace["hat_pitch"], 0.1)
    hip_deg = np.degrees(trace["joint_angle"][:, 0, 0])
    np.testing.assert_allclose(gait.thigh_angle_deg(trace, 0), hip_deg - 5.7296, atol=1e-3)
    hip = gait.summarize(trace)["hip"]
    assert hip["thigh"]["model"]["range_deg"] == pytest.approx(hip["model"]["range_deg"])
    drop = hip["model"]["swing_flexion_peak_deg"] - hip["thigh"]["model"]["swing_flexion_peak_deg"]
    assert drop == pytest.approx(5.7296, abs=1e-3)
    cgm = gait.hip_mechanics_against_humans(np.zeros((101, 3)), np.zeros(101))
    assert cgm["cgm"]["swing_flexion_peak_deg"] == pytest.approx(37.0497)
    assert cgm["thigh"]["cgm"]["swing_flexion_peak_deg"] == pytest.approx(26.0137)
    assert cgm["thigh"]["cgm"]["swing_flexion_peak_pct"] == 86.0
    assert "Thigh from the vertical" in markdown(gait.summarize(trace))


def test_the_report_names_the_hip_controller_and_changed_stops(tmp_path):
    from walkopt.analysis import report as report_mod
    from walkopt.model.vocab import HIP_CONTROLLERS

    assert tuple(report_mod.HIP_CONTROLLERS) == HIP_CONTROLLERS
    (tmp_path / "config.yaml").write_text("control:\n  hip: reflex\n")
    assert report_mod.controller_line(tmp_path)[0].startswith("Hip controller: `reflex`")
    (tmp_path / "config.yaml").write_text("control:\n  hip: pid\n")
    assert report_mod.controller_line(tmp_path) == []
    assert "Hip controller: `paper`" in report_mod.controller_line(EXAMPLE)[0]
    assert "Joint stops" not in report_mod.controller_line(EXAMPLE)[0]  # the model's own stops
    (tmp_path / "config.yaml").write_text("simulation:\n  knee_stop_deg: 0\n")
    line = report_mod.controller_line(tmp_path)[0]
    assert "the knee's at 0 deg of flexion, 40 N·m/deg (the model's: 5 deg, 40 N·m/deg)" in line
