"""Figures of a gait: Endo & Herr Figs. 3-5 for a trace, the energy flows, the ground reaction
forces, activations and joint powers, and a stick-figure animation.

fig3 (FSM states over two steady cycles), fig4 (joint angles and moments vs Winter / CGM2.3),
fig5 (unit forces/torques vs Perry EMG on-periods), fig6 (energy flows, both legs summed), fig7
(ground reaction force vs Winter), fig8 (activations, joint powers vs CGM2.3), fig9 (a discovery
stage's map of gaits, map.csv, with Table I's gaits). The plotting
functions return matplotlib Figures without pyplot state (rendered by the Agg canvas), so the
notebook shows the same figures inline; `animate` returns the GIF's bytes.
"""

from __future__ import annotations

import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.axes import Axes
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure

from walkopt.analysis import gait
from walkopt.analysis.gait import Trace
from walkopt.analysis.speed_sweep import Sweep
from walkopt.model import declared, reference
from walkopt.model.reference import PCT
from walkopt.model.trace import TraceError
from walkopt.model.vocab import EVENTS, JOINTS, LEGS, MUSCLES, UNITS

FSM_NAMES = ("ankle", "knee", "hip")
FSM_STATES = (3, 4, 2)
STATE_LABELS = (  # per FSM, state 1, 2, ...: when it runs and what it engages (model/control.py)
    ("1 HS-FF: dorsiflexor clutch", "2 FF-TO: soleus feedback", "3 swing: ankle PD"),
    (
        "1 max flex-TO: ankle-knee post.",
        "2 TO-48°: knee-hip anterior",
        "3 48°-max ext: knee-hip post., flexor",
        "4 max ext-max flex: extensor",
    ),
    ("1 swing: thigh PD", "2 stance: HAT PD"),
)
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
MUSCLE_NAMES = {
    "SOL": "soleus",
    "HFL": "hip flexor",
    "HEX": "hip extensor",
}  # rows with PLOT_JOINTS
MODEL_STYLE = {"color": "black", "label": "model", "band": "model ± 1 SD over cycles"}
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


def _mean_sd(
    ax: Axes, mean: np.ndarray, sd: np.ndarray, style: Mapping[str, Any], floor: float = -np.inf
) -> None:
    """A mean curve over % gait cycle with a ±1 SD band (its lower edge not below `floor`); the
    legend names the band as `style["band"]` says, if it does."""
    low = np.maximum(mean - sd, floor)
    ax.plot(PCT, mean, color=style["color"], label=style["label"])  # above the band (zorder)
    band = style.get("band", "_nolegend_")
    ax.fill_between(PCT, low, mean + sd, color=style["color"], alpha=0.25, linewidth=0, label=band)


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
    cyc = gait.steady_cycles(trace, leg, skip, n_cycles)
    span = slice(cyc[0].start, cyc[-1].stop)
    t, fsm, events = trace["t"][span], trace["fsm"][span, leg], trace["events"][span, leg]
    fig = Figure(figsize=(8, 6.5), layout="constrained")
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
        ax.set_yticks(range(1, n_states + 1), STATE_LABELS[i], fontsize=7)
        ax.set_ylim(0.5, n_states + 0.5)
        ax.set_ylabel(f"{name} state")
    axes[0].legend(loc="lower left", bbox_to_anchor=(0.0, 1.02), ncol=3, fontsize=7, frameon=False)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"state machines of the {LEGS[leg]} leg, {len(cyc)} steady cycles", fontsize=10)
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
    humans = {  # the legend's names of the human curve and band
        "angle_deg": ("human (Winter)", "Winter ± its sd column (a weighting, not an SD)"),
        "moment_nm_per_kg": ("human (CGM2.3)", "CGM2.3 ± 1 SD"),
    }
    n_cyc, metrics = len(gait.cycles(trace, leg, skip, n)), gait.gait_metrics(trace, None, skip, n)
    title = (
        f"{LEGS[leg]} leg, mean ± SD over {n_cyc} cycles: model stride "
        f"{metrics['stride_time']:.2f} s at {metrics['speed']:.2f} m/s; Winter stride "
        f"{reference.WINTER_STRIDE} s at {reference.WINTER_SPEED} m/s\nCGM2.3 at spontaneous "
        "speed; dashed: toe off, model (black) and Winter (grey)"
    )
    fig, axes = _cycle_figure(3, 2, (9, 8.4), title)
    to_model, to_human = toe_off_pct(trace, leg, skip, n), human_toe_off_pct()
    for ax in axes.flat:
        ax.axvline(to_human, color=HUMAN_STYLE["color"], linestyle="--", linewidth=1)
        ax.axvline(to_model, color=MODEL_STYLE["color"], linestyle="--", linewidth=1)
    for col, kind in enumerate(refs):
        mean, sd = curves[kind]
        label, band = humans[kind]
        human = {**HUMAN_STYLE, "label": label, "band": band}
        for row, joint in enumerate(PLOT_JOINTS):
            ax, j = axes[row, col], JOINTS.index(joint)
            _mean_sd(ax, *refs[kind][joint], human)
            _mean_sd(ax, mean[:, j], sd[:, j], MODEL_STYLE)
            _cycle_axes(ax, ylabels[kind], titles[kind][joint])
    entries = {}  # label -> artist: one legend for both columns, clear of the curves
    for ax in axes[0]:
        entries.update((label, h) for h, label in zip(*ax.get_legend_handles_labels(), strict=True))
    labels = sorted(entries, key=lambda label: not label.startswith(MODEL_STYLE["label"]))
    fig.legend(
        [entries[k] for k in labels],
        labels,
        loc="outside lower center",
        ncol=3,
        fontsize=8,
        frameon=False,
    )
    return fig


def plot_knee(trace: Trace, leg: int = 0, skip: int = 2, n: int = 10) -> Figure:
    """Fig. 11: the knee's internal moment split by what carries it (the five knee units and the
    stop, `gait.knee_moments`), their sum, and CGM2.3's knee moment."""
    parts = gait.knee_moments(trace)
    mech = gait.knee_mechanics(trace, leg, skip, n)
    title = (
        f"{LEGS[leg]} leg, knee extensor moment by carrier (mean over steady cycles)\nthe stop "
        f"carries {100 * mech['stop_share_stance']:.0f} % of the stance knee's absolute moment; "
        f"stance flexion peak {mech['stance_flexion_peak_deg']:.1f} deg at "
        f"{mech['stance_flexion_peak_pct']:.0f} % (human about 15 %)"
    )
    fig, axes = _cycle_figure(1, 1, (9, 4.2), title)
    ax = axes[0, 0]
    _mean_sd(ax, *gait.human_joint_curves()["moment_nm_per_kg"]["knee"], {
        **HUMAN_STYLE, "label": "human (CGM2.3)", "band": "CGM2.3 ± 1 SD"
    })  # fmt: skip
    total = gait.joint_curves(trace, leg, skip, n)["moment_nm_per_kg"][0][:, 1]
    ax.plot(PCT, total, color="black", linewidth=2, label="model, knee moment")
    for i, (name, signal) in enumerate(parts.items()):
        mean, _ = gait.cycle_average(
            {**trace, "part": signal}, gait.leg_signal("part"), leg, skip, n
        )
        style = "--" if name == "stop" else "-"
        ax.plot(PCT, mean, style, color=f"C{i}", linewidth=1, label=name)
    ax.axvline(toe_off_pct(trace, leg, skip, n), color="black", linestyle=":", linewidth=1)
    _cycle_axes(ax, "moment (N·m/kg)", "knee extensor moment")
    fig.legend(loc="outside lower center", ncol=5, fontsize=8, frameon=False)
    return fig


def toe_off_pct(trace: Trace, leg: int = 0, skip: int = 2, n: int = 10) -> float:
    """The model's mean toe off, in % of its steady gait cycles (NaN if no cycle has one)."""
    to = EVENTS.index("TO")
    pct = []
    for c in gait.cycles(trace, leg, skip, n):
        hits = np.flatnonzero(trace["events"][c, leg, to])
        if hits.size:
            pct.append(100.0 * hits[0] / (c.stop - c.start - 1))
    return float(np.mean(pct)) if pct else float("nan")


def human_toe_off_pct() -> float:
    """Winter's toe off: the first % after mid-cycle where the vertical GRF falls below 5 % BW."""
    fy = reference.winter_grf()["y"][0]
    return float(PCT[np.argmax((PCT > 40.0) & (fy < 0.05))])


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
        name = reference.muscle_names().get(muscle, muscle)
        ax.text(100.0, level, f" {name}", fontsize=7, va="center", color="tab:red")


def plot_units(trace: Trace, leg: int = 0, skip: int = 2, n: int = 10) -> Figure:
    """Fig. 5: force/torque of the nine units, mean ± SD over cycles, with EMG on-periods."""
    mean, sd = gait.cycle_average(trace, gait.leg_signal("unit_force"), leg, skip, n)
    emg = reference.perry_emg()
    n_cyc = len(gait.cycles(trace, leg, skip, n))
    title = (
        f"{LEGS[leg]} leg: unit force or torque, mean ± SD over {n_cyc} cycles (every unit pulls "
        "one way: bands stop at 0)\nred bars: EMG on-periods (Perry 1992); dotted: 10 % of the "
        "unit's peak, the threshold of its active period\nthe knee extensor and flexor and the "
        "ankle dorsiflexor are rotary clutch springs (N·m), the others linear units (N)"
    )
    fig, axes = _cycle_figure(3, 3, (12, 8.4), title)
    for i, (ax, unit) in enumerate(zip(axes.flat, UNITS, strict=True)):
        _mean_sd(ax, mean[:, i], sd[:, i], MODEL_STYLE, floor=0.0)
        ax.axhline(0.1 * float(np.max(mean[:, i])), color="black", linestyle=":", linewidth=0.8)
        top = float(np.max(mean[:, i] + sd[:, i]))
        _emg_bars(ax, unit, emg, 1.1 * top if top > 0.0 else 1.0)
        unit_symbol = "N·m" if unit in TORQUE_UNITS else "N"
        _cycle_axes(
            ax,
            f"{'torque' if unit in TORQUE_UNITS else 'force'} ({unit_symbol})",
            f"{unit}: {UNIT_LABELS[unit]}",
        )
    return fig


def plot_grf(trace: Trace, leg: int = 0, skip: int = 2, n: int = 10) -> Figure:
    """Ground reaction force of one foot (body weights) over the gait cycle vs Winter's."""
    weight = float(trace["mass"]) * 9.81
    human = reference.winter_grf()
    n_cyc = len(gait.cycles(trace, leg, skip, n))
    title = (
        f"{LEGS[leg]} foot: ground reaction force, model mean ± SD over {n_cyc} cycles\nvs "
        f"Winter ({reference.WINTER_SPEED} m/s); dashed: toe off, model (black) and Winter (grey)"
    )
    fig, axes = _cycle_figure(2, 1, (7, 6), title)
    for row, (axis, label) in enumerate((("y", "vertical"), ("x", "fore-aft (+ forward)"))):
        k = "xy".index(axis)
        mean, sd = gait.cycle_average(
            trace, lambda tr, lg, k=k: tr["grf"][:, lg, k] / weight, leg, skip, n
        )
        ax = axes[row, 0]
        _mean_sd(ax, *human[axis], {**HUMAN_STYLE, "label": "human (Winter)"})
        _mean_sd(ax, mean, sd, MODEL_STYLE)
        ax.axvline(human_toe_off_pct(), color=HUMAN_STYLE["color"], linestyle="--", linewidth=1)
        ax.axvline(toe_off_pct(trace, leg, skip, n), color="black", linestyle="--", linewidth=1)
        _cycle_axes(ax, "force (body weights)", f"{label} ground reaction force")
    axes[0, 0].legend(fontsize=8, frameon=False)
    return fig


def plot_activation_power(trace: Trace, leg: int = 0, skip: int = 2, n: int = 10) -> Figure:
    """Muscle activations (left) and joint powers (W/kg, right) over the gait cycle; the joint
    powers against CGM2.3's."""
    n_cyc = len(gait.cycles(trace, leg, skip, n))
    title = (
        f"{LEGS[leg]} leg, mean ± SD over {n_cyc} cycles: muscle activation (left) and "
        "joint power, + generated (right; human: CGM2.3)"
    )
    fig, axes = _cycle_figure(3, 2, (9, 8), title)
    act_mean, act_sd = gait.cycle_average(trace, gait.leg_signal("activation"), leg, skip, n)
    mass = float(trace["mass"])

    def power(tr: Trace, lg: int) -> np.ndarray:
        """Joint torque x angular velocity per kg (the same sign convention: + is generated)."""
        return tr["joint_torque"][:, lg] * tr["qvel"][:, 3 + 3 * lg : 6 + 3 * lg] / mass

    pow_mean, pow_sd = gait.cycle_average(trace, power, leg, skip, n)
    human = reference.cgm_powers()
    for row, (muscle, joint) in enumerate(zip(MUSCLE_NAMES, PLOT_JOINTS, strict=True)):
        i, j = MUSCLES.index(muscle), JOINTS.index(joint)
        _mean_sd(axes[row, 0], act_mean[:, i], act_sd[:, i], MODEL_STYLE, floor=0.0)
        _cycle_axes(axes[row, 0], "activation", MUSCLE_NAMES[muscle])
        axes[row, 0].set_ylim(0.0, 1.05)
        _mean_sd(axes[row, 1], *human[joint], {**HUMAN_STYLE, "label": "human (CGM2.3)"})
        _mean_sd(axes[row, 1], pow_mean[:, j], pow_sd[:, j], MODEL_STYLE)
        _cycle_axes(axes[row, 1], "power (W/kg)", f"{joint} power")
    axes[0, 1].legend(fontsize=8, frameon=False)
    return fig


def animate(trace: Trace, seconds: float = 10.0, fps: int = 20) -> bytes:
    """Stick-figure GIF (640 px wide) of the first `seconds` of walking, camera following the hip:
    right leg blue, left orange, each foot's ground reaction force as an arrow from its centre of
    pressure (1 m per body weight), gait events named as they happen; the GIF file's bytes."""
    t = trace["t"]
    stride = max(1, round(1.0 / (fps * float(trace["dt_sample"]))))
    frames = np.flatnonzero(t - t[0] <= seconds)[::stride]
    pts = stick_points(trace["qpos"][frames], float(trace["height"]))
    fig = Figure(figsize=(8, 6), dpi=80)
    fig.subplots_adjust(left=0.02, right=0.98, bottom=0.06, top=0.98)
    ax = fig.subplots()
    ax.set_aspect("equal")
    ax.set_ylim(-0.1, 1.1 * float(trace["height"]))
    ax.set_yticks([])
    ground = np.arange(np.floor(pts["hip"][:, 0].min()) - 2.0, pts["hip"][:, 0].max() + 2.0, 0.5)
    ax.axhline(0.0, color="0.3", linewidth=1)
    ax.plot(ground, np.zeros_like(ground), "|", color="0.3", markersize=8)
    (hat,) = ax.plot([], [], color="black", linewidth=5, solid_capstyle="round")
    (head,) = ax.plot([], [], "o", color="black", markersize=16)
    colours = ("tab:blue", "tab:orange")
    legs = [
        ax.plot([], [], color=c, linewidth=3, label=f"{leg} leg")[0]
        for c, leg in zip(colours, LEGS, strict=True)
    ]
    weight = float(trace["mass"]) * 9.81
    grf, cop = trace["grf"][frames] / weight, trace.get("cop_x")
    arrows = [
        ax.plot([], [], color=c, linewidth=2.5, marker="o", markevery=[0], alpha=0.8)[0]
        for c in colours
    ]
    ax.legend(loc="upper right", fontsize=9, frameon=False)
    clock = ax.text(0.02, 0.95, "", transform=ax.transAxes, va="top", fontsize=11)
    said = ax.text(0.02, 0.88, "", transform=ax.transAxes, va="top", fontsize=10)
    # the events of the samples between two frames, so none is skipped
    events = np.logical_or.reduceat(trace["events"], frames, axis=0)

    def draw(k: int) -> None:
        hip, neck, vertex = pts["hip"][k], pts["neck"][k], pts["vertex"][k]
        hat.set_data([hip[0], neck[0]], [hip[1], neck[1]])
        head.set_data([0.5 * (neck[0] + vertex[0])], [0.5 * (neck[1] + vertex[1])])
        for lg, line in enumerate(legs):
            chain = [hip] + [pts[p][k, lg] for p in ("knee", "ankle", "heel", "toe", "ankle")]
            line.set_data(*np.array(chain).T)
            x0 = np.nan if cop is None else cop[frames[k], lg]
            arrows[lg].set_data([x0, x0 + grf[k, lg, 0]], [0.0, grf[k, lg, 1]])
        ax.set_xlim(hip[0] - 1.2, hip[0] + 1.2)
        clock.set_text(f"t = {t[frames[k]]:.2f} s")
        happened = [
            f"{LEGS[lg]} {EVENT_LABELS[e]}"
            for lg in range(2)
            for i, e in enumerate(EVENTS)
            if events[k, lg, i]
        ]
        if happened:
            said.set_text(", ".join(happened))

    with tempfile.TemporaryDirectory() as tmp:  # the writer takes a file name only
        gif = Path(tmp) / "gait.gif"
        FuncAnimation(fig, draw, frames=len(frames)).save(str(gif), writer=PillowWriter(fps=fps))
        return gif.read_bytes()


ENERGY_SOURCES = {  # trace power_* keys -> label; per-unit arrays are summed over their units
    "power_mtu": "muscle-tendon units",
    "power_clutch": "clutch units",
    "power_stops": "joint stops",
    "power_ankle_pd": "swing ankle PD",
    "power_ground_normal": "ground, normal",
    "power_ground_friction": "ground, friction",
    "power_ground_stiction": "ground, stiction",
}

CE_FLOWS = {"power_ce_pos": "CE, positive", "power_ce_neg": "CE, negative"}


def plot_energy(trace: Trace, leg: int = 0, skip: int = 2, n: int = 10) -> Figure:
    """Power into the skeleton by source, and inside the muscles, both legs summed: the mean over
    the steady cycles of `leg`, or over time for a trace with none (a faller's)."""
    missing = [k for k in (*ENERGY_SOURCES, *CE_FLOWS) if k not in trace]
    if missing:
        raise TraceError(f"the trace has no energy flows ({', '.join(missing)})")
    n_cyc = len(gait.cycles(trace, leg, skip, n))
    if n_cyc:
        x = PCT

        def curve(key: str) -> np.ndarray:
            """The cycle mean of a flow, both legs summed."""
            return gait.cycle_average(trace, lambda tr, _: _total(tr[key]), leg, skip, n)[0]

        over = (
            f"mean over {n_cyc} {LEGS[leg]}-leg cycles (0 % = its heel strike); each leg's stance "
            f"adds its own\npeaks, so there are two per cycle: the {LEGS[leg]} leg's after 0 %, "
            f"the {LEGS[1 - leg]} leg's after about 50 %"
        )
    else:
        x, over = trace["t"], "over the whole rollout (no steady gait cycle to average over)"

        def curve(key: str) -> np.ndarray:
            """A flow over time, both legs summed."""
            return _total(trace[key])

    title = (
        f"power into the skeleton (top) and inside the muscles (bottom), both legs summed\n{over}"
    )
    fig, axes = _cycle_figure(2, 1, (7, 6.6), title)
    for key, label in ENERGY_SOURCES.items():
        axes[0, 0].plot(x, curve(key), label=label)
    _cycle_axes(
        axes[0, 0],
        "power, both legs (W)",
        "where the skeleton's energy comes from (+) and goes (-)",
    )
    for key, label in CE_FLOWS.items():
        axes[1, 0].plot(x, curve(key), label=label)
    _cycle_axes(
        axes[1, 0], "power, both legs (W)", "muscle fibres (all six CEs: 3 muscles x 2 legs)"
    )
    for ax in axes[:, 0]:
        ax.legend(fontsize=7, frameon=False, ncol=2)
    if not n_cyc:
        axes[1, 0].set_xlim(x[0], x[-1])
        axes[1, 0].set_xlabel("time (s)")
    return fig


def _total(x: np.ndarray) -> np.ndarray:
    """Sum over any unit axis: [T, ...] -> [T]."""
    return np.asarray(x).reshape(len(x), -1).sum(-1)


DESCRIPTOR_LABELS = {  # a map descriptor -> its name and unit, and Table I's key of it
    "speed_m_s": ("speed", "m/s", "speed"),
    "step_length_m": ("step length", "m", "step_length"),
}
MEASURE_LABELS = {  # the other gait measures a map may span -> their names and units
    "knee_stop_share": ("knee stop's share", ""),
    "knee_peak_pct": ("stance knee flexion peak's time", "% of cycle"),
    "knee_peak_deg": ("stance knee flexion peak", "deg"),
    "hip_swing_peak_deg": ("swing hip flexion peak", "deg"),
    "thigh_swing_peak_deg": ("swing thigh peak from the vertical", "deg"),
}
PARAMETER_UNITS = {p.name: p.unit for p in declared.DECLARED}  # a map over a parameter's value


class GaitMap(NamedTuple):
    """A discovery stage's map of gaits (map.csv), one entry per occupied cell, cheapest first."""

    descriptors: tuple[str, str]
    centre: np.ndarray  # [N, 2] the cell's centre
    value: np.ndarray  # [N, 2] the member's descriptors
    cost: np.ndarray  # [N]
    c_mt: np.ndarray  # [N], NaN for a faller
    walked: np.ndarray  # [N] bool

    def best_walker(self) -> int | None:
        """The index of the walker of lowest c_mt (None when no cell holds a walker)."""
        if not self.walked.any():
            return None
        return int(np.argmin(np.where(self.walked, self.c_mt, np.inf)))


def best_walker_text(gait_map: GaitMap) -> str:
    """The best walker's c_mt and descriptors, in words ("no walker" when none)."""
    best = gait_map.best_walker()
    if best is None:
        return "no walker"
    where = []
    for name, value in zip(gait_map.descriptors, gait_map.value[best], strict=True):
        label, unit = _descriptor(name)
        where.append(f"{label} {value:.2f} {unit}".rstrip())
    return f"best walker's c_mt {gait.fmt(gait_map.c_mt[best])} at {', '.join(where)}"


def _descriptor(name: str) -> tuple[str, str]:
    """A descriptor's name in words and its unit: a gait measure's, a parameter's name and
    declared unit, else the name itself without a unit."""
    if name in DESCRIPTOR_LABELS:
        return DESCRIPTOR_LABELS[name][:2]
    return MEASURE_LABELS.get(name, (name, PARAMETER_UNITS.get(name, "")))


def _cell_size(centre: np.ndarray) -> np.ndarray:
    """The grid's cell size per axis: the smallest gap between distinct centres (an axis with one
    centre takes the other's, 1 when neither has two)."""
    gaps = [np.diff(np.unique(c)) for c in centre.T]
    size = [float(g.min()) if g.size else np.nan for g in gaps]
    return np.nan_to_num(np.where(np.isnan(size), size[::-1], size), nan=1.0)


def _squares(centre: np.ndarray, size: np.ndarray) -> np.ndarray:
    """The corners [N, 4, 2] of a square of `size` around each centre."""
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * 0.5 * size
    return centre[:, None, :] + corners


def _table1_points(ax: Axes, descriptors: tuple[str, str]) -> None:
    """Table I's model and human gaits, marked and labelled, when the descriptors are theirs."""
    if set(descriptors) != set(DESCRIPTOR_LABELS):
        return
    keys = [DESCRIPTOR_LABELS[d][2] for d in descriptors]
    for who, marker in (("model", "*"), ("human", "D")):
        x, y = (gait.TABLE1_PAPER[who][k] for k in keys)
        ax.plot(x, y, marker, color="black", markersize=9, linestyle="none")
        ax.annotate(f"Table I {who}", (x, y), xytext=(6, 6), textcoords="offset points")


def plot_map(gait_map: GaitMap) -> Figure:
    """Fig. 9: the map of gaits, c_mt of each walker cell over the two descriptors, fallers' cells
    grey, and Table I's model and human gaits."""
    m, best = gait_map, gait_map.best_walker()
    squares = _squares(m.centre, _cell_size(m.centre))
    fig = Figure(figsize=(7, 5.5), layout="constrained")
    ax = fig.subplots()
    edges = {"edgecolors": "white", "linewidths": 0.5}
    if not m.walked.all():
        label = "fallers' cells (stepping stones: no c_mt)"
        ax.add_collection(
            PolyCollection(squares[~m.walked], facecolors="0.8", label=label, **edges)
        )
        fig.legend(loc="outside lower center", fontsize=8, frameon=False)
    if best is not None:
        walkers = PolyCollection(squares[m.walked], array=m.c_mt[m.walked], **edges)
        ax.add_collection(walkers)
        fig.colorbar(walkers, ax=ax, label="c_mt (walkers)")
    ax.autoscale_view()
    _table1_points(ax, m.descriptors)
    for axis, name in zip((ax.xaxis, ax.yaxis), m.descriptors, strict=True):
        label, unit = _descriptor(name)
        axis.set_label_text(f"{label} ({unit})" if unit else label)
    counts = f"{len(m.cost)} cells, {int(m.walked.sum())} walkers"
    ax.set_title(f"map of gaits: {counts}\n{best_walker_text(m)}", fontsize=10)
    return fig


def plot_sweep(sweep: Sweep) -> Figure:
    """Fig. 10: the verified walkers' step length, stride time and c_mt over their speed, beside
    the human's preferred relation (`gait.human_step_length`) and Table I's gaits."""
    fig = Figure(figsize=(11, 3.6), layout="constrained")
    axes = fig.subplots(1, 3)
    ok = sweep.passed
    v = np.linspace(0.7, 1.7, 50)
    panels = (
        ("step length (m)", sweep.step_length, gait.human_step_length(v), "step_length"),
        ("stride time (s)", sweep.stride_time, gait.human_stride_time(v), "stride_time"),
        ("c_mt", sweep.c_mt, None, "mechanical_cost_of_transport"),
    )
    for ax, (label, model, relation, key) in zip(axes, panels, strict=True):
        ax.plot(sweep.speed[ok], model[ok], "o-", color="C0", label="model, verified walkers")
        if relation is not None:
            ax.plot(v, relation, "--", color="0.4", label="human, s ~ v^0.42 (Kuo 2001)")
        for who, marker in (("model", "*"), ("human", "D")):
            point = gait.TABLE1_PAPER[who]
            ax.plot(point["speed"], point[key], marker, color="black", linestyle="none")
        ax.set_xlabel("speed (m/s)")
        ax.set_ylabel(label)
    axes[0].legend(fontsize=8, frameon=False)
    for who in ("model", "human"):
        point = gait.TABLE1_PAPER[who]
        where = (point["speed"], point["mechanical_cost_of_transport"])
        axes[2].annotate(f"Table I {who}", where, xytext=(6, 6), textcoords="offset points")
    fig.suptitle(
        f"speed sweep: {int(ok.sum())} of {len(ok)} speed columns with a verified walker",
        fontsize=10,
    )
    return fig
