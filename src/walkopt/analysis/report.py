"""The report of a results folder: Table I, agreement with human data, figures, animation.

`write_report` writes into RUN_DIR/report/ (or another folder): fig3_fsm.png to
fig8_activation_power.png, gait.gif, the OpenSim files, report.md (Table I, the agreement tables,
the energy ledger) and agreement.json (the same numbers); for a run with a discovery stage (its
map.csv) also fig9_map.png and report.md's map of gaits, and for a swept one (sweep.csv,
`walkopt.sweep`) fig10_sweep.png and its table. It reads the results folder and writes
nothing else into it. Every input is read and checked, and every file made in memory, before the
first file is written; a part that needs what the trace lacks (steady gait cycles, say) is left
out, and report.md says which and why.
"""

from __future__ import annotations

import csv
import io as _io
import json
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple, TypeVar

import numpy as np
from matplotlib.figure import Figure

from walkopt import config, files, manifest
from walkopt.analysis import gait
from walkopt.analysis.export import FORCES, MOTION, opensim_files
from walkopt.analysis.figures import (
    GaitMap,
    animate,
    best_walker_text,
    plot_activation_power,
    plot_angles_torques,
    plot_energy,
    plot_fsm,
    plot_grf,
    plot_knee,
    plot_map,
    plot_sweep,
    plot_units,
)
from walkopt.analysis.speed_sweep import COLUMNS as SWEEP_COLUMNS
from walkopt.analysis.speed_sweep import SWEEP as SWEEP_CSV
from walkopt.analysis.speed_sweep import Sweep
from walkopt.model.trace import TraceError
from walkopt.model.trace import load as load_trace
from walkopt.model.vocab import (
    CLUTCHES,
    DEFAULT_KNEE_STOP_DEG,
    DEFAULT_STOP_STIFFNESS,
    JOINTS,
    MUSCLES,
    UNITS,
)

FIGURES: dict[str, Callable[[gait.Trace], Figure]] = {
    "fig3_fsm.png": plot_fsm,
    "fig4_angles_torques.png": plot_angles_torques,
    "fig5_units.png": plot_units,
    "fig6_energy.png": plot_energy,
    "fig7_grf.png": plot_grf,
    "fig8_activation_power.png": plot_activation_power,
    "fig11_knee.png": plot_knee,
}
ANIMATION, AGREEMENT, MARKDOWN = "gait.gif", "agreement.json", "report.md"
MAP_CSV, MAP_FIGURE = "map.csv", "fig9_map.png"  # a discovery stage's map of gaits, its figure
SWEEP_FIGURE = "fig10_sweep.png"  # the speed sweep of sweep.csv (`walkopt.sweep`)
OUTPUTS = (*FIGURES, MAP_FIGURE, SWEEP_FIGURE, ANIMATION, MOTION, FORCES, AGREEMENT, MARKDOWN)
ANALYSIS = (  # what `gait.summarize` gives, for the list of parts not computed
    "Table I's speed, stride time and step length, the agreement with human data (its tables "
    "and agreement.json) and c_mt by muscle"
)

ENERGY_ROWS = (  # work on the skeleton: label, summary.json "energy" key
    ("muscle-tendon units", "mtu_to_skeleton_J"),
    ("clutch units", "clutch_to_skeleton_J"),
    ("joint stops", "stops_J"),
    ("swing ankle PD", "ankle_pd_J"),
    ("ground, normal force", "ground_normal_J"),
    ("ground, sliding friction", "ground_friction_J"),
    ("ground, stiction", "ground_stiction_J"),
)
MUSCLE_COLUMNS = (  # the per-muscle table's columns: "energy" key, heading
    ("ce_positive_J", "CE positive (J)"),
    ("ce_negative_J", "CE negative (J)"),
    ("parallel_elastic_J", "PE (J)"),
    ("buffer_elastic_J", "BE (J)"),
    ("tendon_energy_change_J", "tendon energy change (J)"),
    ("mtu_to_skeleton_J", "delivered to the skeleton (J)"),
)
# What the report reads of "energy": per key the names of its entries (() for one number).
ENERGY_KEYS: dict[str, tuple[str, ...]] = {
    **{key: () for _, key in ENERGY_ROWS},
    "body_energy_change_J": (),
    "residual_J": (),
    **{key: MUSCLES for key, _ in MUSCLE_COLUMNS},
    "clutch_to_skeleton_J": CLUTCHES,
}
COST_KEY = "mechanical_cost_of_transport"
# What the report reads of map.csv, besides each descriptor and its cell's centre, cell_<name>.
MAP_COLUMNS = ("cost", "c_mt", "walked")

T = TypeVar("T")


class ReportError(ValueError):
    """A results folder that cannot be reported on."""


class Report(NamedTuple):
    """A report made in memory: its files' bytes by name, and one line per reason some parts were
    not computed (the parts, then why)."""

    files: dict[str, bytes]
    not_computed: list[str]


def _table1(metrics: Mapping[str, Any], caption: str) -> list[str]:
    """The Table I section's lines: heading, table, caption."""
    return ["## Table I", "", gait.table1(metrics), "", caption]


def _knee_lines(knee: Mapping[str, float]) -> list[str]:
    """The stance knee's lines of report.md: who carries it, its flexion peak (fig11_knee.png)."""
    num = gait.fmt
    return [
        "",
        (
            f"Stance knee (fig11_knee.png): the stop carries {num(knee['stop_share_stance'])} of "
            "the knee's absolute moment impulse over stance (the rest: the five knee units); "
            f"flexion peak {num(knee['stance_flexion_peak_deg'])} deg at "
            f"{knee['stance_flexion_peak_pct']:.0f} % of the cycle (human: about 15 %)."
        ),
    ]


def _hip_lines(hip: Mapping[str, Any] | None) -> list[str]:
    """The hip's lines of report.md: its range and swing flexion peak beside Winter's and
    CGM2.3's, and the thigh's from the vertical beside CGM2.3's."""
    if hip is None:  # an agreement.json from before the hip's line
        return []
    lines = ["", f"Hip: {_range_and_peak(hip, 'flexion')}."]
    if "thigh" in hip:  # an agreement.json from before the thigh's line
        lines += [
            "",
            (
                f"Thigh from the vertical (the hip less the HAT's pitch; CGM2.3: the hip less "
                f"the pelvis's anterior tilt): {_range_and_peak(hip['thigh'], 'angle')}."
            ),
        ]
    return lines


def _range_and_peak(hip: Mapping[str, Mapping[str, float]], what: str) -> str:
    """An angle's range and swing peak, the model's beside the human references' in `hip`."""
    num = gait.fmt
    refs = (("winter", "Winter"), ("cgm", "CGM2.3"))
    humans = [(name, hip[key]) for key, name in refs if key in hip]
    m = hip["model"]
    ranges = ", ".join(f"{name}: {num(h['range_deg'])}" for name, h in humans)
    peaks = ", ".join(
        f"{name}: {num(h['swing_flexion_peak_deg'])} deg at {h['swing_flexion_peak_pct']:.0f} %"
        for name, h in humans
    )
    return (
        f"range {num(m['range_deg'])} deg ({ranges}); swing {what} peak "
        f"{num(m['swing_flexion_peak_deg'])} deg at {m['swing_flexion_peak_pct']:.0f} % of the "
        f"cycle ({peaks})"
    )


def _joint_row(joint: str, angle: Mapping[str, float], moment: Mapping[str, float]) -> str:
    """A row of the joint agreement table: angle and moment r and RMSE."""
    num = gait.fmt
    return (
        f"| {joint} | {num(angle['r'])} | {num(angle['rmse'])} | {num(moment['r'])} | "
        f"{num(moment['rmse'])} |"
    )


def markdown(result: Mapping[str, Any]) -> str:
    """Table I and the agreement tables of a `analysis.summarize` result, as markdown."""
    g, num = result["gait"], gait.fmt
    lines = [
        *_table1(
            g,
            f"Step time {num(g['step_time'])} s, cadence {num(g['cadence'])} steps/min, "
            f"{g['n_cycles']} {result['leg']}-leg cycles analysed (speed, stride, step: the "
            "trace's steady cycles; c_mt: summary.json's, the cost's rollout).",
        ),
        "",
        "## Joint angles and moments vs human data",
        "",
        (
            "Angles vs Winter (deg), internal moments vs CGM2.3 (N·m/kg); r = Pearson correlation "
            "of the mean curves over 0..100 % gait cycle."
        ),
        "",
        "| joint | angle r | angle RMSE (deg) | moment r | moment RMSE (N·m/kg) |",
        "|---|---|---|---|---|",
    ]
    lines += [_joint_row(j, result["angle_deg"][j], result["moment_nm_per_kg"][j]) for j in JOINTS]
    lines += _knee_lines(result["knee"])
    lines += _hip_lines(result.get("hip"))
    lines += [
        "",
        "## Unit activity vs EMG on-periods (Perry 1992)",
        "",
        "Active = mean force above 10 % of its peak. Jaccard = |active ∩ EMG| / |active ∪ EMG|.",
        "",
        "| unit | EMG muscle(s) | Jaccard | fraction of active period inside EMG |",
        "|---|---|---|---|",
    ]
    for u in UNITS:
        o = result["units"][u]
        muscles = ", ".join(gait.UNIT_EMG[u])
        lines.append(f"| {u} | {muscles} | {num(o['jaccard'])} | {num(o['inside_emg'])} |")
    if "muscle_cost_of_transport" in result:
        shares = result["muscle_cost_of_transport"]
        lines += [
            "",
            "## Mechanical cost of transport by muscle (steady cycles, both legs)",
            "",
            "| " + " | ".join(shares) + " | total |",
            "|---" * (len(shares) + 1) + "|",
            "| "
            + " | ".join(num(v) for v in shares.values())
            + f" | {num(sum(shares.values()))} |",
            "",
            (
                f"The total is not Table I's c_mt: it is over the trace's {g['n_cycles']} steady "
                "cycles from the nominal start (the first 2 skipped), Table I's is summary.json's, "
                "the cost's rollout: all its gait cycles from t = 0 (start-up included), from "
                "the worst of the config's start speeds."
            ),
        ]
    return "\n".join(lines)


def energy_markdown(energy: Mapping[str, Any]) -> str:
    """The energy ledger of the result's rollout (summary.json "energy") as markdown tables."""
    num = gait.fmt

    def total(v: Any) -> float | None:
        """A number, or the sum of a per-unit table (None if any entry is)."""
        values = list(v.values()) if isinstance(v, Mapping) else [v]
        return None if None in values else sum(values)

    lines = [
        "## Energy ledger (the cost's rollout, both legs)",
        "",
        "| work on the skeleton by | J |",
        "|---|---|",
        *(f"| {label} | {num(total(energy[key]))} |" for label, key in ENERGY_ROWS),
        f"| **body kinetic + potential energy change** | {num(energy['body_energy_change_J'])} |",
        f"| **residual (what the books do not explain)** | {num(energy['residual_J'])} |",
        "",
        "| muscle | " + " | ".join(heading for _, heading in MUSCLE_COLUMNS) + " |",
        "|---" * (len(MUSCLE_COLUMNS) + 1) + "|",
    ]
    for m in MUSCLES:
        cells = (num(energy[key][m]) for key, _ in MUSCLE_COLUMNS)
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def map_markdown(gait_map: GaitMap) -> str:
    """The map of gaits section of report.md: its figure and one line."""
    counts = f"{len(gait_map.cost)} cells, {int(gait_map.walked.sum())} walker cells"
    return (
        f"## Map of gaits\n\n![{MAP_FIGURE}]({MAP_FIGURE})\n\n{MAP_CSV} (the discovery stage's "
        f"archive, its scored rollouts): {counts}; {best_walker_text(gait_map)}."
    )


def _shown(found: Any) -> str:
    """A value found where another was expected, as JSON, cut to 40 characters."""
    shown = json.dumps(found)
    return shown if len(shown) <= 40 else shown[:37] + "..."


def _is_number(value: Any) -> bool:
    """A JSON number, or null (how summary.json writes NaN)."""
    return value is None or (isinstance(value, int | float) and not isinstance(value, bool))


def read_summary(path: Path) -> dict[str, Any]:
    """summary.json as a dict ({} when absent); ReportError naming the file and the key when it
    cannot be read or a field the report reads is malformed."""
    if not path.exists():
        return {}
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise ReportError(f"cannot read {path}: {err.strerror}") from err
    except ValueError as err:
        raise ReportError(f"cannot read {path}: not JSON ({err})") from err
    if not isinstance(doc, dict):
        raise ReportError(f"{path} does not hold a JSON object")

    def malformed(key: str, expected: str, found: Any) -> ReportError:
        return ReportError(f"{path}: key {key}: expected {expected}, found {_shown(found)}")

    if not _is_number(doc.get(COST_KEY)):
        raise malformed(COST_KEY, "a number or null", doc[COST_KEY])
    if "energy" not in doc:
        return doc
    energy = doc["energy"]
    if not isinstance(energy, dict):
        raise malformed("energy", "an object", energy)
    for key, names in ENERGY_KEYS.items():
        if key not in energy:
            raise ReportError(f"{path}: key energy.{key}: missing")
        value = energy[key]
        if not names and not _is_number(value):
            raise malformed(f"energy.{key}", "a number", value)
        if names and not (
            isinstance(value, dict)
            and sorted(value) == sorted(names)
            and all(_is_number(v) for v in value.values())
        ):
            raise malformed(f"energy.{key}", f"an object of numbers {', '.join(names)}", value)
    return doc


def _map_descriptors(path: Path, header: Sequence[str]) -> tuple[str, str]:
    """The two descriptors of a map.csv header; ReportError naming a column it lacks."""
    for column in MAP_COLUMNS:
        if column not in header:
            raise ReportError(f"{path}: column {column}: missing")
    named = [c.removeprefix("cell_") for c in header if c.startswith("cell_")]
    if len(named) != 2:
        raise ReportError(
            f"{path}: columns cell_<descriptor>: expected 2 (the cells' centres), found "
            f"{len(named)}"
        )
    for name in named:
        if name not in header:
            raise ReportError(f"{path}: column {name}: missing (the members' {name})")
    return named[0], named[1]


def _map_number(path: Path, line: int, column: str, text: str | None, nan: bool = False) -> float:
    """A number of map.csv, finite (or NaN where `nan`); ReportError naming file, column, line."""
    text = text or ""  # a short row's missing value: None
    try:
        value = float(text)
    except ValueError:
        value = math.inf  # not a number: refused below
    if math.isfinite(value) or (nan and math.isnan(value)):
        return value
    expected = "a number or nan" if nan else "a finite number"
    raise ReportError(
        f"{path}: column {column}, line {line}: expected {expected}, found {_shown(text)}"
    )


def _map_row(
    path: Path, line: int, row: Mapping[str, str | None], descriptors: tuple[str, str]
) -> tuple[list[float], list[float], float, float, bool]:
    """One map.csv row: its centre, descriptors, cost, c_mt (finite for a walker) and walked."""
    if row["walked"] not in ("True", "False"):
        found = _shown(row["walked"] or "")
        raise ReportError(
            f"{path}: column walked, line {line}: expected True or False, found {found}"
        )
    walked = row["walked"] == "True"

    def number(column: str, nan: bool = False) -> float:
        """The row's number in `column`."""
        return _map_number(path, line, column, row[column], nan)

    return (
        [number(f"cell_{d}") for d in descriptors],
        [number(d) for d in descriptors],
        number("cost"),
        number("c_mt", nan=not walked),
        walked,
    )


def read_map(path: Path) -> GaitMap | None:
    """map.csv (a discovery stage's map of gaits), checked; None when absent; ReportError naming
    the file (and the column) when it cannot be read or a column the report reads is malformed."""
    if not path.exists():
        return None
    try:
        with path.open(newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            descriptors = _map_descriptors(path, reader.fieldnames or ())
            rows = [_map_row(path, reader.line_num, row, descriptors) for row in reader]
    except OSError as err:
        raise ReportError(f"cannot read {path}: {err.strerror}") from err
    except (csv.Error, UnicodeDecodeError) as err:
        raise ReportError(f"cannot read {path}: not a CSV text file ({err})") from err
    if not rows:
        raise ReportError(f"{path} holds no cell (a header only)")
    centre, value, cost, c_mt, walked = (np.asarray(column) for column in zip(*rows, strict=True))
    return GaitMap(descriptors, centre, value, cost, c_mt, walked.astype(bool))


def _png(fig: Figure) -> bytes:
    """A figure as PNG bytes."""
    buffer = _io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    return buffer.getvalue()


def read_sweep(path: Path) -> Sweep | None:
    """sweep.csv (`walkopt.sweep`), checked; None when absent; ReportError naming the file, the
    column and the line of a malformed value."""
    if not path.exists():
        return None
    try:
        with path.open(newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            if tuple(reader.fieldnames or ()) != SWEEP_COLUMNS:
                raise ReportError(f"{path}: expected the columns {', '.join(SWEEP_COLUMNS)}")
            rows = [(reader.line_num, row) for row in reader]
    except OSError as err:
        raise ReportError(f"cannot read {path}: {err.strerror}") from err
    except (csv.Error, UnicodeDecodeError) as err:
        raise ReportError(f"cannot read {path}: not a CSV text file ({err})") from err
    columns: dict[str, list] = {name: [] for name in Sweep._fields}
    for line, row in rows:
        if row["passed"] not in ("True", "False"):
            found = _shown(row["passed"] or "")
            raise ReportError(
                f"{path}: column passed, line {line}: expected True or False, found {found}"
            )
        passed = row["passed"] == "True"
        columns["passed"].append(passed)
        columns["column"].append(_map_number(path, line, "cell_speed_m_s", row["cell_speed_m_s"]))
        for field, column in zip(Sweep._fields[2:], SWEEP_COLUMNS[4:8], strict=True):
            text = row[column] if passed else (row[column] or "nan")
            columns[field].append(_map_number(path, line, column, text, nan=not passed))
    return Sweep(**{k: np.asarray(v, bool if k == "passed" else float) for k, v in columns.items()})


def sweep_markdown(sweep: Sweep) -> str:
    """The speed sweep section of report.md: its figure and a row per speed column."""
    lines = [
        "## Speed sweep",
        "",
        f"![{SWEEP_FIGURE}]({SWEEP_FIGURE})",
        "",
        (
            f"{SWEEP_CSV} (`walkopt.sweep`): per speed column of the map, the cheapest walker "
            "that keeps its gait at half the time step; its values at the reported step."
        ),
        "",
        "| column (m/s) | verified | speed (m/s) | stride (s) | step (m) | c_mt |",
        "|---|---|---|---|---|---|",
    ]
    for i, column in enumerate(sweep.column):
        values = (sweep.speed, sweep.stride_time, sweep.step_length, sweep.c_mt)
        cells = [gait.fmt(float(v[i])) if sweep.passed[i] else "-" for v in values]
        verified = "yes" if sweep.passed[i] else "no"
        lines.append(f"| {column:.2f} | {verified} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def read_inputs(
    run_dir: Path,
) -> tuple[gait.Trace, dict[str, Any], GaitMap | None, Sweep | None]:
    """The trace, summary.json ({} when absent), map.csv and sweep.csv (None when absent) of a
    results folder, checked; ReportError or TraceError (both one line, naming the file) for a
    folder that cannot be reported on."""
    if not run_dir.exists():
        raise ReportError(f"results folder not found: {run_dir}")
    if not run_dir.is_dir():
        raise ReportError(f"{run_dir} is not a folder (a results folder holds trace.npz)")
    trace = load_trace(run_dir / "trace.npz")
    summary = read_summary(run_dir / "summary.json")
    return trace, summary, read_map(run_dir / MAP_CSV), read_sweep(run_dir / SWEEP_CSV)


def build_report(
    run_dir: Path,
    trace: gait.Trace,
    summary: Mapping[str, Any],
    gait_map: GaitMap | None = None,
    sweep: Sweep | None = None,
) -> Report:
    """Every file of the report of a results folder from its checked inputs (`read_inputs`), in
    memory."""
    left_out: dict[str, list[str]] = {}  # why -> the parts left out for it

    def attempt(part: str, make: Callable[[], T]) -> T | None:
        """make(), or None when the trace lacks what the part needs (noted in `left_out`)."""
        try:
            return make()
        except TraceError as err:
            left_out.setdefault(str(err), []).append(part)
            return None

    made = {
        name: attempt(name, lambda plot=plot: _png(plot(trace))) for name, plot in FIGURES.items()
    }
    made[ANIMATION] = animate(trace)
    opensim = attempt(f"{MOTION} and {FORCES}", lambda: opensim_files(trace)) or {}
    made.update((name, text.encode()) for name, text in opensim.items())
    result = attempt(ANALYSIS, lambda: gait.summarize(trace, summary))
    left_out.update(_summary_gaps(run_dir / "summary.json", summary))
    not_computed = [f"{'; '.join(parts)}. Why: {why}" for why, parts in left_out.items()]

    sections = [f"# Gait report: {run_dir.resolve().name}", *controller_line(run_dir)]
    if not_computed:
        sections.append("\n".join(["## Not computed", "", *(f"- {line}" for line in not_computed)]))
    if result is None:
        caption = "Speed, stride and step need steady gait cycles (see Not computed)."
        sections.append("\n".join(_table1({COST_KEY: summary.get(COST_KEY)}, caption)))
    else:
        sections.append(markdown(result))
        made[AGREEMENT] = (json.dumps(result, indent=2) + "\n").encode()  # jsonable already
    if "energy" in summary:
        sections.append(energy_markdown(summary["energy"]))
    if gait_map is not None:
        made[MAP_FIGURE] = _png(plot_map(gait_map))
        sections.append(map_markdown(gait_map))
    if sweep is not None:
        made[SWEEP_FIGURE] = _png(plot_sweep(sweep))
        sections.append(sweep_markdown(sweep))
    sections.append(_figures_markdown(made, bool(opensim)))
    made[MARKDOWN] = ("\n\n".join(sections) + "\n").encode()
    return Report({k: v for k, v in made.items() if v is not None}, not_computed)


HIP_CONTROLLERS = {
    "paper": "the paper's PD laws, eq. 4-5",
    "reflex": "stance balance gated by leg load and swing reflexes after Geyer & Herr 2010",
}


def controller_line(run_dir: Path) -> list[str]:
    """The report's line naming the run's hip controller (`control.hip` of its config.yaml) and,
    where they differ from the model's, its joint stops; none when no config loads."""
    try:
        cfg = config.load_config(run_dir / "config.yaml")
    except config.ConfigError:
        return []
    hip, sim = cfg.control.hip, cfg.simulation
    line = f"Hip controller: `{hip}` ({HIP_CONTROLLERS[hip]}; docs/model.md, control)."
    stops = (sim.knee_stop_deg, sim.stop_stiffness_nm_per_deg)
    if stops != (DEFAULT_KNEE_STOP_DEG, DEFAULT_STOP_STIFFNESS):
        line += (
            f" Joint stops: the knee's at {stops[0]:g} deg of flexion, {stops[1]:g} N·m/deg"
            f" (the model's: {DEFAULT_KNEE_STOP_DEG:g} deg, {DEFAULT_STOP_STIFFNESS:g} N·m/deg)."
        )
    return [line]


def _summary_gaps(summary_path: Path, summary: Mapping[str, Any]) -> dict[str, list[str]]:
    """What the report leaves out for what summary.json lacks: why -> the parts left out."""
    gaps: dict[str, list[str]] = {}
    if not summary_path.exists():
        gaps[f"there is no {summary_path}"] = ["Table I's c_mt", "the energy ledger"]
    elif "energy" not in summary:
        gaps[f"{summary_path} has no energy ledger (key energy)"] = ["the energy ledger"]
    if COST_KEY in summary and summary[COST_KEY] is None:
        gaps[f"{summary_path} gives none (the walker does not complete its cycles)"] = [
            "Table I's c_mt"
        ]
    return gaps


def _figures_markdown(files: Mapping[str, bytes | None], opensim: bool) -> str:
    """The report's Figures section: the figures made, and the OpenSim files if written."""
    figures = "\n".join(
        f"![{name}]({name})" for name in (*FIGURES, ANIMATION) if files.get(name) is not None
    )
    if opensim:
        figures += (
            f"\n\nOpenSim files (gait2392 coordinate names and signs): [{MOTION}]({MOTION}) "
            f"(coordinates), [{FORCES}]({FORCES}) (ground reaction forces per foot)."
        )
    return f"## Figures\n\n{figures}"


def write_report(run_dir: str | Path, out: str | Path | None = None) -> tuple[Path, list[str]]:
    """The report of a results folder, written into `out` (RUN_DIR/report by default) once all of
    it is made; returns the folder and the lines saying what was not computed and why. A file of an
    earlier report that this one does not have is removed."""
    run_dir = Path(run_dir)
    trace, summary, gait_map, sweep = read_inputs(run_dir)
    out = run_dir / "report" if out is None else Path(out)
    existing = next(p for p in (out, *out.parents) if p.exists())
    if not existing.is_dir():  # found before the report is made, not after
        raise ReportError(f"cannot create folder {out}: {existing} is a file")
    report = build_report(run_dir, trace, summary, gait_map, sweep)
    try:
        out.mkdir(parents=True, exist_ok=True)
        _own(run_dir, out)
    except OSError as err:
        raise ReportError(f"cannot create folder {out}: {err.strerror}") from err
    for name in OUTPUTS:
        path = out / name
        try:
            if name in report.files:
                files.write_bytes(path, report.files[name])
            else:
                path.unlink(missing_ok=True)
        except OSError as err:
            raise ReportError(f"cannot write {path}: {err.strerror}") from err
    return out, report.not_computed


def _own(run_dir: Path, out: Path) -> None:
    """List the report's files in the results folder's manifest when the report lies inside a
    folder walkopt created, so that `--overwrite` replaces them with the run's."""
    try:
        inside = out.resolve().relative_to(run_dir.resolve())
        owned = manifest.read(run_dir)
    except (ValueError, manifest.ManifestError):  # elsewhere, or not walkopt's manifest
        return
    if owned is not None:
        manifest.add(run_dir, [str(inside / name) for name in OUTPUTS])
