"""Figures of a gait: Endo & Herr Figs. 3-5 for a trace, and a stick-figure animation.

fig3 (FSM states over two steady cycles), fig4 (joint angles and moments vs Winter / CGM2.3),
fig5 (unit forces/torques vs Perry EMG on-periods). The plotting functions return matplotlib
Figures without pyplot state (rendered by the Agg canvas), so the notebook shows the same figures
inline.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from walkopt.analysis import gait
from walkopt.analysis.gait import Trace
from walkopt.model import reference
from walkopt.model.reference import PCT
from walkopt.model.trace import TraceError
from walkopt.model.vocab import EVENTS, JOINTS, LEGS, UNITS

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


def stick_points(qpos: np.ndarray, height: float) -> dict[str, np.ndarray]:
    """Points (x, z) in m of the stick figure for qpos (..., 9), from the model's kinematics.

    "hip", "neck", "vertex" (..., 2) and "knee", "ankle", "heel", "toe" (..., 2 legs, 2).
    """
    # imported here: the model pulls in MuJoCo/MJX/JAX, which the other figures do not need
    from walkopt.model import body, kinematics

    geo = kinematics.geometry(body.mj_model(height))
    pos, phi = ({b: np.asarray(v) for b, v in d.items()} for d in kinematics.frames(geo, qpos))
    sites = np.asarray(kinematics.site_positions(geo, qpos))
    trunk = body.LENGTH_FRACTION["Trunk"] * height
    hat = body.segments(height)["hat"].length
    return {
        "hip": pos[1],
        "neck": pos[1] + np.asarray(kinematics.rotate(phi[1], (0.0, trunk))),
        "vertex": pos[1] + np.asarray(kinematics.rotate(phi[1], (0.0, hat))),
        "knee": np.stack([pos[_body(f"shank_{leg}")] for leg in body.LEGS], axis=-2),
        "ankle": np.stack([pos[_body(f"foot_{leg}")] for leg in body.LEGS], axis=-2),
        "heel": sites[..., [body.SITES.index(f"heel_{leg}") for leg in body.LEGS], :],
        "toe": sites[..., [body.SITES.index(f"toe_{leg}") for leg in body.LEGS], :],
    }


def _body(name: str) -> int:
    """MuJoCo body id of a walker body (0 is the world)."""
    from walkopt.model import body

    return body.BODIES.index(name) + 1


def _mean_sd(ax: Axes, mean: np.ndarray, sd: np.ndarray, style: Mapping[str, Any]) -> None:
    """A mean curve over % gait cycle with a ±1 SD band."""
    ax.fill_between(PCT, mean - sd, mean + sd, color=style["color"], alpha=0.25, linewidth=0)
    ax.plot(PCT, mean, color=style["color"], label=style["label"])


def _cycle_figure(
    nrows: int, ncols: int, figsize: tuple[float, float], title: str
) -> tuple[Figure, np.ndarray]:
    """A grid of % gait cycle panels sharing the x axis, labelled on the bottom row."""
    fig = Figure(figsize=figsize, layout="constrained")
    axes = fig.subplots(nrows, ncols, sharex=True, squeeze=False)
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
    cyc = gait.cycles(trace, leg, skip, n_cycles)
    if not cyc:
        raise TraceError(f"no steady gait cycle of the {LEGS[leg]} leg to plot")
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
    curves, refs = gait.joint_curves(trace, leg, skip, n), gait.human_joint_curves()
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
    for k, muscle in enumerate(gait.UNIT_EMG[unit]):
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
    mean, sd = gait.cycle_average(trace, gait.leg_signal("unit_force"), leg, skip, n)
    emg = reference.perry_emg()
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
    pts = stick_points(trace["qpos"][frames], float(trace["height"]))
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


ENERGY_SOURCES = {  # trace power_* keys -> label; per-unit arrays are summed over their units
    "power_mtu": "muscle-tendon units",
    "power_clutch": "clutch units",
    "power_stops": "joint stops",
    "power_ankle_pd": "swing ankle PD",
    "power_ground_normal": "ground, normal",
    "power_ground_friction": "ground, friction",
    "power_ground_stiction": "ground, stiction",
}


def plot_energy(trace: Trace, leg: int = 0, skip: int = 2, n: int = 10) -> Figure:
    """Power into the skeleton by source, and inside the muscles, over the gait cycle (both legs)."""
    fig, axes = _cycle_figure(2, 1, (7, 6), "power into the skeleton (top) and inside the muscles")
    for key, label in ENERGY_SOURCES.items():
        mean, _ = gait.cycle_average(trace, lambda tr, _, k=key: _total(tr[k]), leg, skip, n)
        axes[0, 0].plot(PCT, mean, label=label)
    _cycle_axes(axes[0, 0], "power (W)", "where the skeleton's energy comes from (+) and goes (-)")
    axes[0, 0].legend(fontsize=7, frameon=False, ncol=2)
    for key, label in (("power_ce_pos", "CE, positive"), ("power_ce_neg", "CE, negative")):
        mean, _ = gait.cycle_average(trace, lambda tr, _, k=key: _total(tr[k]), leg, skip, n)
        axes[1, 0].plot(PCT, mean, label=label)
    _cycle_axes(axes[1, 0], "power (W)", "muscle fibres (all six CEs)")
    axes[1, 0].legend(fontsize=7, frameon=False)
    return fig


def _total(x: np.ndarray) -> np.ndarray:
    """Sum over any unit axis: [T, ...] -> [T]."""
    return np.asarray(x).reshape(len(x), -1).sum(-1)
