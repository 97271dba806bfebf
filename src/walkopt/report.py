"""``python -m walkopt.report RUN_DIR [--out DIR]``: figures, animation, report.md of a results folder.

Writes into RUN_DIR/report/ (or --out): fig3_fsm.png (FSM states over two steady cycles, after
Endo & Herr Fig. 3), fig4_angles_torques.png (joint angles and moments vs Winter / CGM2.3, Fig. 4),
fig5_units.png (unit forces/torques vs Perry EMG on-periods, Fig. 5), gait.gif (stick figure) and
report.md (Table I and the agreement numbers). The agreement numbers are also merged into
RUN_DIR/summary.json under "agreement". Bad input gives a one-line error and exit status 2.
The plotting functions return matplotlib Figures without pyplot state (rendered by the Agg canvas),
so the notebook shows the same figures inline.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from walkopt import analysis
from walkopt.analysis import EVENTS, JOINTS, PCT, UNITS, Trace

FSM_NAMES = ("ankle", "knee", "hip")
FSM_STATES = (3, 4, 2)
EVENT_LABELS = {
    "TO": "toe off",
    "K48": "knee 48° after max swing flexion",
    "MAXEXT": "max swing knee extension",
    "HS": "heel strike",
    "FF": "foot flat",
    "MAXFLEX": "max stance knee flexion",
}
EVENT_MARKERS = dict(zip(EVENTS, ("^", "D", "s", "o", "v", "*"), strict=True))
UNIT_LABELS = {
    "HFL": "hip flexor",
    "HEX": "hip extensor",
    "KHA": "knee-hip anterior",
    "KHP": "knee-hip posterior",
    "KEX": "knee extensor",
    "KFL": "knee flexor",
    "AKP": "ankle-knee posterior",
    "SOL": "ankle plantar flexor (SOL)",
    "ADF": "ankle dorsiflexor",
}
TORQUE_UNITS = ("KEX", "KFL", "ADF")
PLOT_JOINTS = ("ankle", "knee", "hip")  # Fig. 4 row order, as in the paper
MODEL_STYLE = {"color": "black", "label": "model"}
HUMAN_STYLE = {"color": "0.6", "label": "human"}
FIGURES = ("fig3_fsm.png", "fig4_angles_torques.png", "fig5_units.png")


class ReportError(ValueError):
    """A results folder that cannot be reported on."""


def body_geometry(height: float) -> dict[str, float]:
    """Drawing geometry (m) of the walker model of `height`, from `walkopt.body`.

    Keys: hat (hip to vertex), trunk (hip to neck), thigh, shank, foot lengths; ankle_height of the
    ankle above the sole; heel_x, toe_x of the contact points along the sole from the ankle;
    hip_height, the standing hip height that root_z = 0 stands for.
    """
    # imported here: walkopt.body pulls in MuJoCo/MJX/JAX, which the figures and the CLI's error
    # paths do not need
    from walkopt import body

    seg = body.segments(height)
    lengths = {name: s.length for name, s in seg.items()}
    return {
        **lengths,
        "trunk": body.LENGTH_FRACTION["Trunk"] * height,
        "ankle_height": body.ANKLE_HEIGHT_FRACTION * height,
        "heel_x": body.HEEL_X_FRACTION * lengths["foot"],
        "toe_x": body.TOE_X_FRACTION * lengths["foot"],
        "hip_height": body.standing_hip_height(height),
    }


def _direction(angle: np.ndarray) -> np.ndarray:
    """Unit vector at `angle` from vertical-down, positive forward (+x): (sin, -cos)."""
    return np.stack([np.sin(angle), -np.cos(angle)], axis=-1)


def stick_points(qpos: np.ndarray, geometry: Mapping[str, float]) -> dict[str, np.ndarray]:
    """Forward kinematics of the planar body from qpos (..., 9) -> points (x, z) in m.

    Hip at (root_x, hip_height + root_z); the HAT points up, leaning forward by the pitch p.
    Segment angles from vertical-down, forward +: thigh = hip - p (a vertical thigh under a trunk
    leaning by p is hip flexion p), shank = thigh - knee (flexion swings the shank back); the sole,
    perpendicular to the shank at zero ankle angle, makes angle shank + ankle with the horizontal
    (toe up +). Returns "hip", "neck", "vertex" (..., 2) and "knee", "ankle", "heel", "toe"
    (..., 2 legs, 2).
    """
    q = np.asarray(qpos, dtype=float)
    hip = np.stack([q[..., 0], geometry["hip_height"] + q[..., 1]], axis=-1)
    pitch = q[..., 2]
    up_hat = np.stack([np.sin(pitch), np.cos(pitch)], axis=-1)
    leg = q[..., 3:9].reshape((*q.shape[:-1], 2, 3))
    thigh = leg[..., 0] - pitch[..., None]
    shank = thigh - leg[..., 1]
    foot = shank + leg[..., 2]
    knee = hip[..., None, :] + geometry["thigh"] * _direction(thigh)
    ankle = knee + geometry["shank"] * _direction(shank)
    along = np.stack([np.cos(foot), np.sin(foot)], axis=-1)
    sole = ankle - geometry["ankle_height"] * np.stack([-np.sin(foot), np.cos(foot)], axis=-1)
    return {
        "hip": hip,
        "neck": hip + geometry["trunk"] * up_hat,
        "vertex": hip + geometry["hat"] * up_hat,
        "knee": knee,
        "ankle": ankle,
        "heel": sole + geometry["heel_x"] * along,
        "toe": sole + geometry["toe_x"] * along,
    }


def _mean_sd(ax: Axes, mean: np.ndarray, sd: np.ndarray, style: Mapping[str, Any]) -> None:
    """A mean curve over % gait cycle with a ±1 SD band."""
    ax.fill_between(PCT, mean - sd, mean + sd, color=style["color"], alpha=0.25, linewidth=0)
    ax.plot(PCT, mean, color=style["color"], label=style["label"])


def _cycle_figure(
    nrows: int, ncols: int, figsize: tuple[float, float], title: str
) -> tuple[Figure, np.ndarray]:
    """A grid of % gait cycle panels sharing the x axis, labelled on the bottom row."""
    fig = Figure(figsize=figsize, layout="constrained")
    axes = fig.subplots(nrows, ncols, sharex=True)
    for ax in axes[-1]:
        ax.set_xlim(0.0, 100.0)
        ax.set_xlabel("gait cycle (%)")
    fig.suptitle(title, fontsize=10)
    return fig, axes


def _cycle_axes(ax: Axes, ylabel: str, title: str) -> None:
    """Labels and the zero line of a % gait cycle panel."""
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.axhline(0.0, color="0.85", linewidth=0.8, zorder=0)


def plot_fsm(trace: Trace, leg: int = 0, skip: int = 2, n_cycles: int = 2) -> Figure:
    """Fig. 3: ankle, knee and hip FSM states vs time over steady cycles, gait events marked."""
    cyc = analysis.cycles(trace, leg, skip, n_cycles)
    if not cyc:
        raise analysis.TraceError(f"no steady gait cycle of the {analysis.LEGS[leg]} leg to plot")
    span = slice(cyc[0].start, cyc[-1].stop)
    t, fsm, events = trace["t"][span], trace["fsm"][span, leg], trace["events"][span, leg]
    fig = Figure(figsize=(7, 6), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    for i, (ax, name, n_states) in enumerate(zip(axes, FSM_NAMES, FSM_STATES, strict=True)):
        ax.plot(t, fsm[:, i], color="black", drawstyle="steps-post", linewidth=1.2)
        for e, event in enumerate(EVENTS):
            hit = events[:, e]
            ax.plot(
                t[hit],
                fsm[hit, i],
                linestyle="none",
                marker=EVENT_MARKERS[event],
                markersize=7,
                label=EVENT_LABELS[event],
            )
        ax.set_yticks(range(1, n_states + 1))
        ax.set_ylim(0.5, n_states + 0.5)
        ax.set_ylabel(f"{name} state")
    axes[0].legend(loc="lower left", bbox_to_anchor=(0.0, 1.02), ncol=3, fontsize=7, frameon=False)
    axes[-1].set_xlabel("time (s)")
    return fig


def plot_angles_torques(trace: Trace, leg: int = 0, skip: int = 2, n: int = 10) -> Figure:
    """Fig. 4: joint angles (deg) and internal moments (N·m/kg), model mean ± SD vs human data."""
    curves, refs = analysis.joint_curves(trace, leg, skip, n), analysis.human_joint_curves()
    ylabels = {"angle_deg": "angle (deg)", "moment_nm_per_kg": "moment (N·m/kg)"}
    titles = {
        "angle_deg": {"hip": "hip flexion", "knee": "knee flexion", "ankle": "ankle dorsiflexion"},
        "moment_nm_per_kg": {
            "hip": "hip extensor moment",
            "knee": "knee extensor moment",
            "ankle": "ankle plantarflexor moment",
        },
    }
    sources = {"angle_deg": "Winter", "moment_nm_per_kg": "CGM2.3"}
    fig, axes = _cycle_figure(3, 2, (9, 8), "model mean ± SD over gait cycles vs human mean ± SD")
    for col, kind in enumerate(refs):
        mean, sd = curves[kind]
        human = {**HUMAN_STYLE, "label": f"human ({sources[kind]})"}
        for row, joint in enumerate(PLOT_JOINTS):
            ax, j = axes[row, col], JOINTS.index(joint)
            _mean_sd(ax, *refs[kind][joint], human)
            _mean_sd(ax, mean[:, j], sd[:, j], MODEL_STYLE)
            _cycle_axes(ax, ylabels[kind], titles[kind][joint])
        axes[0, col].legend(fontsize=8, frameon=False)
    return fig


def _emg_bars(ax: Axes, unit: str, emg: Mapping[str, list[tuple[float, float]]], y: float) -> None:
    """Perry EMG on-periods of a unit's muscles as thick bars with round ends at height y."""
    for k, muscle in enumerate(analysis.UNIT_EMG[unit]):
        level = y * (1.0 + 0.08 * k)
        for on, off in emg[muscle]:
            pieces = [(on, off)] if on <= off else [(on, 100.0), (0.0, off)]
            for a, b in pieces:
                ax.plot(
                    [a, b],
                    [level, level],
                    color="tab:red",
                    linewidth=3,
                    marker="o",
                    markersize=4,
                    solid_capstyle="butt",
                )
        ax.text(100.0, level, f" {muscle}", fontsize=7, va="center", color="tab:red")


def plot_units(trace: Trace, leg: int = 0, skip: int = 2, n: int = 10) -> Figure:
    """Fig. 5: force/torque of the nine units, mean ± SD over cycles, with EMG on-periods."""
    mean, sd = analysis.cycle_average(trace, analysis.leg_signal("unit_force"), leg, skip, n)
    emg = analysis.perry_emg()
    title = "unit force/torque, mean ± SD over gait cycles; red bars: EMG on-periods (Perry 1992)"
    fig, axes = _cycle_figure(3, 3, (11, 8), title)
    for i, (ax, unit) in enumerate(zip(axes.flat, UNITS, strict=True)):
        _mean_sd(ax, mean[:, i], sd[:, i], MODEL_STYLE)
        top = float(np.max(mean[:, i] + sd[:, i]))
        _emg_bars(ax, unit, emg, 1.1 * top if top > 0.0 else 1.0)
        unit_symbol = "N·m" if unit in TORQUE_UNITS else "N"
        _cycle_axes(
            ax,
            f"{'torque' if unit in TORQUE_UNITS else 'force'} ({unit_symbol})",
            f"{unit}: {UNIT_LABELS[unit]}",
        )
    return fig


def animate(trace: Trace, path: str | Path, seconds: float = 10.0, fps: int = 20) -> None:
    """Stick-figure GIF of the first `seconds` of walking, camera following the hip."""
    t = trace["t"]
    stride = max(1, round(1.0 / (fps * float(trace["dt_sample"]))))
    frames = np.flatnonzero(t - t[0] <= seconds)[::stride]
    pts = stick_points(trace["qpos"][frames], body_geometry(float(trace["height"])))
    fig = Figure(figsize=(4, 3.4), dpi=60, layout="constrained")
    ax = fig.subplots()
    ax.set_aspect("equal")
    ax.set_ylim(-0.1, 1.1 * float(trace["height"]))
    ax.set_yticks([])
    ground = np.arange(np.floor(pts["hip"][:, 0].min()) - 2.0, pts["hip"][:, 0].max() + 2.0, 0.5)
    ax.axhline(0.0, color="0.3", linewidth=1)
    ax.plot(ground, np.zeros_like(ground), "|", color="0.3", markersize=8)
    (hat,) = ax.plot([], [], color="black", linewidth=4, solid_capstyle="round")
    (head,) = ax.plot([], [], "o", color="black", markersize=12)
    legs = [ax.plot([], [], color=c, linewidth=2.5)[0] for c in ("tab:blue", "tab:orange")]
    clock = ax.text(0.02, 0.95, "", transform=ax.transAxes, va="top", fontsize=9)

    def draw(k: int) -> None:
        hip, neck, vertex = pts["hip"][k], pts["neck"][k], pts["vertex"][k]
        hat.set_data([hip[0], neck[0]], [hip[1], neck[1]])
        head.set_data([0.5 * (neck[0] + vertex[0])], [0.5 * (neck[1] + vertex[1])])
        for lg, line in enumerate(legs):
            chain = [hip] + [pts[p][k, lg] for p in ("knee", "ankle", "heel", "toe", "ankle")]
            line.set_data(*np.array(chain).T)
        ax.set_xlim(hip[0] - 1.0, hip[0] + 1.0)
        clock.set_text(f"t = {t[frames[k]]:.2f} s")

    FuncAnimation(fig, draw, frames=len(frames)).save(str(path), writer=PillowWriter(fps=fps))


def markdown(result: Mapping[str, Any]) -> str:
    """Table I and the agreement tables of a `analysis.summarize` result, as markdown."""
    gait, num = result["gait"], analysis.fmt
    lines = [
        "## Table I",
        "",
        analysis.table1(gait),
        "",
        (
            f"Step time {num(gait['step_time'])} s, cadence {num(gait['cadence'])} steps/min, "
            f"{gait['n_cycles']} {result['leg']}-leg cycles analysed."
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
    for j in JOINTS:
        a, m = result["angle_deg"][j], result["moment_nm_per_kg"][j]
        lines.append(
            f"| {j} | {num(a['r'])} | {num(a['rmse'])} | {num(m['r'])} | {num(m['rmse'])} |"
        )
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
        muscles = ", ".join(analysis.UNIT_EMG[u])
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
        ]
    return "\n".join(lines)


def _write_json_atomic(path: Path, doc: Mapping[str, Any]) -> None:
    """json.dump to a temporary file next to `path`, then os.replace it."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(doc, indent=2))
    os.replace(tmp, path)


def _read_summary(path: Path) -> dict[str, Any]:
    """summary.json as a dict ({} when absent); ReportError when unreadable."""
    if not path.exists():
        return {}
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise ReportError(f"cannot read {path}: {err}") from err
    if not isinstance(doc, dict):
        raise ReportError(f"{path} does not hold a JSON object")
    return doc


def write_report(run_dir: str | Path, out: str | Path | None = None) -> Path:
    """All figures, gait.gif and report.md of a results folder; returns the output folder."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ReportError(f"results folder not found: {run_dir}")
    trace = analysis.load_trace(run_dir / "trace.npz")
    summary_path = run_dir / "summary.json"
    summary = _read_summary(summary_path)
    result = analysis.summarize(trace, summary)
    out = run_dir / "report" if out is None else Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for name, plot in zip(FIGURES, (plot_fsm, plot_angles_torques, plot_units), strict=True):
        plot(trace).savefig(out / name, dpi=110)
    animate(trace, out / "gait.gif")
    figures = "\n".join(f"![{name}]({name})" for name in (*FIGURES, "gait.gif"))
    (out / "report.md").write_text(
        f"# Gait report: {run_dir.resolve().name}\n\n{markdown(result)}\n\n## Figures\n\n{figures}\n"
    )
    _write_json_atomic(summary_path, {**summary, "agreement": result})
    return out


def main(argv: list[str] | None = None) -> int:
    """CLI entry point; returns the exit status."""
    parser = argparse.ArgumentParser(
        prog="python -m walkopt.report", description=__doc__.split("\n")[0]
    )
    parser.add_argument("run_dir", type=Path, help="results folder holding trace.npz")
    parser.add_argument("--out", type=Path, default=None, help="output folder (RUN_DIR/report)")
    args = parser.parse_args(argv)
    try:
        out = write_report(args.run_dir, args.out)
    except (OSError, ValueError) as err:
        print(f"walkopt.report: error: {' '.join(str(err).split())}", file=sys.stderr)
        return 2
    print(f"report written to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
