"""Gait-cycle analysis of a simulation trace and its agreement with human reference data.

A trace is the dict of arrays that the simulator writes to ``trace.npz`` (T samples; see
`walkopt.model.trace`). Everything here is plain numpy on that dict.

Conventions
-----------
- A gait cycle of one leg runs from a heel strike (0 %) to the next heel strike of the same leg
  (100 %); curves are resampled onto the 101-point grid `PCT` = 0, 1, ..., 100 %.
- Leg index 0 = right, 1 = left; per-leg joint vectors are ordered [hip, knee, ankle] (`JOINTS`).
- Joint angles are reported in degrees with Winter's signs: hip flexion +, knee flexion +, ankle
  dorsiflexion +. The model uses the same signs (in radians), so only the unit changes.
- Joint moments are reported as internal moments in N·m/kg with the CGM2.3 (Plug-in-Gait) signs:
  hip + = extensor, knee + = extensor, ankle + = plantarflexor. The model's joint torques are
  flexion/dorsiflexion-positive, hence ``moment = -joint_torque / mass`` for all three joints.
- Human references (``walkopt/data``, see SOURCES.md): Winter's angles (every 2 %, resampled to
  101 points; its ``_sd`` columns are a stored weighting, not an inter-subject SD), CGM2.3
  "Spont" moments (101 points, mean and SD), Perry (1992) EMG on/off windows in % of the cycle.
- EMG windows are half-open intervals [on, off) on the grid; a window with on > off wraps
  around 100 %. The grid is periodic, so the 100 % point takes the value of the 0 % point.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from walkopt import files
from walkopt.model.clutch import ARMS
from walkopt.model.reference import (
    N_POINTS,
    PCT,
    Curve,
    cgm_angles,
    cgm_moments,
    perry_emg,
    winter_angles,
)
from walkopt.model.trace import TraceError
from walkopt.model.vocab import (
    CLUTCHES,
    EVENTS,
    GRAVITY,
    JOINTS,
    LEGS,
    MUSCLES,
    STANCE_PEAK_WINDOW,
    SWING_FROM,
    UNITS,
)

HS = EVENTS.index("HS")

# Perry (1992) muscles whose EMG on-periods correspond to each unit (SOURCES.md mapping).
UNIT_EMG: dict[str, tuple[str, ...]] = {
    "HFL": ("IL",),
    "HEX": ("GMAX_upper",),
    "KHA": ("RF",),
    "KHP": ("BFLH", "SM"),
    "KEX": ("VASlat",),
    "KFL": ("BFSH",),
    "AKP": ("GAS",),
    "SOL": ("SOL",),
    "ADF": ("TA",),
}

# Table I of Endo & Herr: the paper's model and the weight- and height-matched human.
TABLE1_PAPER: dict[str, dict[str, float]] = {
    "model": {
        "speed": 1.20,
        "stride_time": 1.43,
        "step_length": 0.85,
        "mechanical_cost_of_transport": 0.044,
    },
    "human": {
        "speed": 1.27,
        "stride_time": 1.22,
        "step_length": 0.77,
        "mechanical_cost_of_transport": 0.055,
    },
}
STEP_SPEED_EXPONENT = 0.42
"""Preferred human step length over walking speed, s ~ v^0.42 (Kuo 2001, J Biomech Eng 123:264,
from the data of Grieve 1968; data/SOURCES.md), scaled through Table I's human gait."""


def human_step_length(speed: np.ndarray) -> np.ndarray:
    """The human's preferred step length (m) at a speed (m/s): Table I's human step at its speed,
    scaled by (v / v_human)^STEP_SPEED_EXPONENT."""
    human = TABLE1_PAPER["human"]
    return human["step_length"] * (np.asarray(speed) / human["speed"]) ** STEP_SPEED_EXPONENT


def human_stride_time(speed: np.ndarray) -> np.ndarray:
    """The human's stride time (s) at a speed: two preferred steps over the speed."""
    return 2.0 * human_step_length(speed) / np.asarray(speed)


TABLE1_ROWS = (
    ("speed", "walking speed (m/s)"),
    ("stride_time", "stride time (s)"),
    ("step_length", "step length (m)"),
    ("mechanical_cost_of_transport", "mechanical cost of transport (-)"),
)

Trace = Mapping[str, np.ndarray]


def heel_strikes(trace: Trace, leg: int) -> np.ndarray:
    """Sample indices of one leg's heel strikes that are steps.

    As the rollout counts steps, a heel strike counts only after one of the other foot: a foot that
    lands again before the other one has (a stumble) does not start a new gait cycle.
    """
    samples, legs = np.nonzero(trace["events"][:, :, HS])  # in time order
    first_of_run = np.concatenate([[True], legs[1:] != legs[:-1]])
    return samples[first_of_run & (legs == leg)]


def cycles(trace: Trace, leg: int, skip: int = 2, n: int = 10) -> list[slice]:
    """Heel strike to next heel strike of one leg (both samples included), after `skip` start-up
    cycles, at most `n`."""
    hs = heel_strikes(trace, leg)
    return [slice(a, b + 1) for a, b in itertools.pairwise(hs)][skip : skip + n]


def steady_cycles(trace: Trace, leg: int, skip: int = 2, n: int = 10) -> list[slice]:
    """`cycles`, raising TraceError (saying how many heel strikes there are and are needed, and
    whether the walker falls) when there is none."""
    found = cycles(trace, leg, skip, n)
    if not found:
        n_hs = heel_strikes(trace, leg).size
        fall = ", to the walker's fall" if bool(trace.get("fell", False)) else ""
        raise TraceError(
            f"no steady gait cycle of the {LEGS[leg]} leg: the trace ({trace['t'][-1]:.2f} s"
            f"{fall}) has {n_hs} heel strike(s) of it, {skip + 2} needed ({skip} start-up "
            "cycles are skipped)"
        )
    return found


def normalize_cycle(t: np.ndarray, y: np.ndarray, n_points: int = N_POINTS) -> np.ndarray:
    """Linear interpolation of y(t) (first axis = time) onto 0..100 % of [t[0], t[-1]]."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    pct = 100.0 * (t - t[0]) / (t[-1] - t[0])
    grid = np.linspace(0.0, 100.0, n_points)
    flat = y.reshape(y.shape[0], -1)
    out = np.stack([np.interp(grid, pct, col) for col in flat.T], axis=-1)
    return out.reshape((n_points, *y.shape[1:]))


def cycle_average(
    trace: Trace,
    key_fn: Callable[[Trace, int], np.ndarray],
    leg: int,
    skip: int = 2,
    n: int = 10,
    n_points: int = N_POINTS,
) -> Curve:
    """Mean and SD (population, over cycles) of ``key_fn(trace, leg)`` (T, ...) per % gait cycle."""
    signal = np.asarray(key_fn(trace, leg), dtype=float)
    t = trace["t"]
    per_cycle = np.stack(
        [normalize_cycle(t[c], signal[c], n_points) for c in steady_cycles(trace, leg, skip, n)]
    )
    return per_cycle.mean(axis=0), per_cycle.std(axis=0)


def leg_signal(key: str) -> Callable[[Trace, int], np.ndarray]:
    """key_fn selecting trace[key][:, leg]."""
    return lambda trace, leg: trace[key][:, leg]


def gait_metrics(
    trace: Trace, summary: Mapping[str, Any] | None = None, skip: int = 2, n: int = 10
) -> dict[str, Any]:
    """Walking speed (m/s), stride time (s), step time (s), step length (m), cadence (steps/min)
    over the averaged right-leg cycles, plus the mechanical cost of transport from `summary`.

    Speed is the COM displacement over the time spanned by those cycles; a step is the interval
    between consecutive heel strikes of opposite legs inside that span; step length = speed *
    step time.
    """
    cyc = steady_cycles(trace, 0, skip, n)
    t, com_x, events = trace["t"], trace["com_x"], trace["events"]
    first, last = cyc[0].start, cyc[-1].stop - 1
    speed = float((com_x[last] - com_x[first]) / (t[last] - t[first]))
    stride_time = float(np.mean([t[c.stop - 1] - t[c.start] for c in cyc]))
    window = events[first : last + 1, :, HS]
    idx, leg = np.nonzero(window)
    order = np.argsort(idx, kind="stable")
    idx, leg = idx[order], leg[order]
    alternate = leg[1:] != leg[:-1]
    step_time = float(np.mean(np.diff(t[first + idx])[alternate])) if alternate.any() else math.nan
    cot = (summary or {}).get("mechanical_cost_of_transport")
    return {
        "speed": speed,
        "stride_time": stride_time,
        "step_time": step_time,
        "step_length": speed * step_time,
        "cadence": 60.0 / step_time,
        "n_cycles": len(cyc),
        "mechanical_cost_of_transport": None if cot is None else float(cot),
    }


def fmt(value: float | None) -> str:
    """Three decimals, or a dash for a missing value."""
    return "—" if value is None or not math.isfinite(value) else f"{value:.3f}"


def table1(metrics: Mapping[str, Any]) -> str:
    """Markdown Table I: this model, the paper's model and the paper's human side by side."""
    lines = [
        "| quantity | model (this run) | paper model | paper human |",
        "|---|---|---|---|",
    ]
    for key, label in TABLE1_ROWS:
        paper, human = TABLE1_PAPER["model"][key], TABLE1_PAPER["human"][key]
        lines.append(f"| {label} | {fmt(metrics.get(key))} | {fmt(paper)} | {fmt(human)} |")
    return "\n".join(lines)


def emg_mask(windows: list[tuple[float, float]], n_points: int = N_POINTS) -> np.ndarray:
    """Boolean on-period over the % grid from [on, off) windows; on > off wraps around 100 %."""
    grid = np.linspace(0.0, 100.0, n_points)
    mask = np.zeros(n_points, dtype=bool)
    for on, off in windows:
        inside = (grid >= on) & (grid < off) if on <= off else (grid >= on) | (grid < off)
        mask |= inside
    mask[-1] = mask[0]
    return mask


def unit_emg_mask(
    unit: str, emg: Mapping[str, list[tuple[float, float]]] | None = None
) -> np.ndarray:
    """EMG on-period of the muscles mapped to one unit (union over them)."""
    emg = perry_emg() if emg is None else emg
    return emg_mask([w for m in UNIT_EMG[unit] for w in emg[m]])


def agreement(model_mean: np.ndarray, human_mean: np.ndarray) -> dict[str, float]:
    """Pearson r and RMSE of two curves on the same % grid (r is NaN if either is constant)."""
    x, y = np.asarray(model_mean, dtype=float), np.asarray(human_mean, dtype=float)
    if x.shape != y.shape:
        raise ValueError(f"curves on different grids: {x.shape} vs {y.shape}")
    dx, dy = x - x.mean(), y - y.mean()
    denom = math.sqrt(float(np.sum(dx * dx) * np.sum(dy * dy)))
    r = float(np.sum(dx * dy) / denom) if denom > 0.0 else math.nan
    return {"r": r, "rmse": float(np.sqrt(np.mean((x - y) ** 2)))}


def angles_and_torques(trace: Trace) -> dict[str, np.ndarray]:
    """Joint angles in deg (Winter signs) and internal moments in N·m/kg (CGM2.3 signs), (T,2,3)."""
    return {
        "angle_deg": np.degrees(trace["joint_angle"]),
        "moment_nm_per_kg": -np.asarray(trace["joint_torque"], dtype=float) / float(trace["mass"]),
    }


def joint_curves(trace: Trace, leg: int = 0, skip: int = 2, n: int = 10) -> dict[str, Curve]:
    """Cycle mean and SD (101, 3) of "angle_deg" and "moment_nm_per_kg" (see angles_and_torques)."""
    conv = angles_and_torques(trace)
    full = {**trace, **conv}
    return {k: cycle_average(full, leg_signal(k), leg, skip, n) for k in conv}


def human_joint_curves() -> dict[str, dict[str, Curve]]:
    """The human references matching `joint_curves`: Winter angles and CGM2.3 moments per joint."""
    return {"angle_deg": winter_angles(), "moment_nm_per_kg": cgm_moments()}


KNEE_UNITS = ("KHA", "KHP", "KEX", "KFL", "AKP")  # the clutch units that span the knee
KNEE_PARTS = (*KNEE_UNITS, "stop")  # what carries the knee's moment


def knee_moments(trace: Trace) -> dict[str, np.ndarray]:
    """The knee's internal moment (N·m/kg, CGM2.3 signs, (T, 2)) by what carries it: each knee
    unit's, force times its knee arm (`model.clutch.ARMS`: tau = -f arm), and the stop's, the
    joint moment less the units' (the knee has no muscle: the rest is the stop's torque)."""
    force, mass = np.asarray(trace["unit_force"], float), float(trace["mass"])
    out = {u: force[:, :, UNITS.index(u)] * ARMS[CLUTCHES.index(u), 1] / mass for u in KNEE_UNITS}
    total = -np.asarray(trace["joint_torque"], float)[:, :, JOINTS.index("knee")] / mass
    out["stop"] = total - sum(out.values())
    return out


def knee_mechanics(trace: Trace, leg: int = 0, skip: int = 2, n: int = 10) -> dict[str, float]:
    """Who carries the stance knee: the stop's share of the knee's absolute moment impulse over
    the stance samples (vertical ground force > 0) of the steady cycles, |stop| / (|stop| +
    sum |unit|), and the stance knee flexion peak (deg) and when (% of the cycle, within the first
    `STANCE_PEAK_WINDOW` %)."""
    parts = knee_moments(trace)
    span = np.concatenate([np.arange(c.start, c.stop) for c in steady_cycles(trace, leg, skip, n)])
    stance = span[np.asarray(trace["grf"])[span, leg, 1] > 0.0]
    impulse = {k: float(np.abs(v[stance, leg]).sum()) for k, v in parts.items()}
    total = sum(impulse.values())
    knee = joint_curves(trace, leg, skip, n)["angle_deg"][0][: STANCE_PEAK_WINDOW + 1, 1]
    return {
        "stop_share_stance": impulse["stop"] / total if total > 0.0 else math.nan,
        "stance_flexion_peak_deg": float(knee.max()),
        "stance_flexion_peak_pct": float(PCT[np.argmax(knee)]),
    }


def hip_mechanics(curve: np.ndarray) -> dict[str, float]:
    """A mean hip angle curve's (deg over 0..100 % of the cycle, Winter signs) range, and its
    swing flexion peak (deg) and when (%) after `SWING_FROM` %."""
    swing = curve[SWING_FROM:]
    return {
        "range_deg": float(curve.max() - curve.min()),
        "swing_flexion_peak_deg": float(swing.max()),
        "swing_flexion_peak_pct": float(PCT[SWING_FROM + np.argmax(swing)]),
    }


def thigh_angle_deg(trace: Trace, leg: int) -> np.ndarray:
    """Each sample's thigh angle from the vertical (deg, forward +): the hip's flexion less the
    HAT's forward pitch (as the hip controllers read it, `model.start.hip_signals`)."""
    hip = np.asarray(trace["joint_angle"], float)[:, leg, JOINTS.index("hip")]
    return np.degrees(hip - np.asarray(trace["hat_pitch"], float))


def hip_mechanics_against_humans(angle_deg: np.ndarray, thigh_deg: np.ndarray) -> dict[str, Any]:
    """`hip_mechanics` of the model's mean hip angle (deg, (101, 3): `joint_curves`'s "angle_deg"
    mean) beside Winter's and CGM2.3's, and of its mean thigh angle from the vertical (101,
    `thigh_angle_deg`) beside CGM2.3's (its hip flexion less its pelvis's anterior tilt): the
    model's HAT is not tilted like a pelvis, so the thigh compares in one frame."""
    cgm = cgm_angles()
    cgm_hip = np.asarray(cgm["hip"][0], float)
    return {
        "model": hip_mechanics(angle_deg[:, JOINTS.index("hip")]),
        "winter": hip_mechanics(np.asarray(winter_angles()["hip"][0], float)),
        "cgm": hip_mechanics(cgm_hip),
        "thigh": {
            "model": hip_mechanics(thigh_deg),
            "cgm": hip_mechanics(cgm_hip - np.asarray(cgm["pelvis_tilt"][0], float)),
        },
    }


def active_periods(unit_mean_force: np.ndarray, threshold_frac: float = 0.1) -> np.ndarray:
    """Where a unit's mean force exceeds `threshold_frac` of its peak (all False if never loaded)."""
    f = np.asarray(unit_mean_force, dtype=float)
    peak = float(np.max(f))
    return (f > threshold_frac * peak) & (peak > 0.0)


def overlap(active: np.ndarray, emg_on: np.ndarray) -> dict[str, float]:
    """Jaccard index |A∩E|/|A∪E| and the fraction of the active period inside the EMG period."""
    a, e = np.asarray(active, dtype=bool), np.asarray(emg_on, dtype=bool)
    both, either, n_a = np.sum(a & e), np.sum(a | e), np.sum(a)
    return {
        "jaccard": float(both / either) if either else math.nan,
        "inside_emg": float(both / n_a) if n_a else math.nan,
    }


def muscle_cost_of_transport(trace: Trace, skip: int = 2, n: int = 10) -> dict[str, float]:
    """Each muscle's share of the mechanical cost of transport, W+_muscle / (m g D), both legs,
    over the steady right-leg cycles (trace key `ce_power`, W, sampled every `dt_sample`)."""
    found = steady_cycles(trace, 0, skip, n)
    span = slice(found[0].start, found[-1].stop - 1)
    distance = trace["com_x"][span.stop] - trace["com_x"][span.start]
    work = trace["ce_power"][span].sum(axis=(0, 1)) * float(trace["dt_sample"])
    weight = float(trace["mass"]) * GRAVITY
    return {m: float(w / (weight * distance)) for m, w in zip(MUSCLES, work, strict=True)}


def summarize(
    trace: Trace, summary: Mapping[str, Any] | None = None, leg: int = 0, skip: int = 2, n: int = 10
) -> dict[str, Any]:
    """Table I metrics, per-joint angle/moment agreement with Winter/CGM2.3, per-unit EMG overlap.

    RMSE is in deg for angles and N·m/kg for moments; non-finite numbers become None (JSON null).
    """
    curves, refs = joint_curves(trace, leg, skip, n), human_joint_curves()
    joints = {
        kind: {j: agreement(curves[kind][0][:, i], refs[kind][j][0]) for i, j in enumerate(JOINTS)}
        for kind in curves
    }
    force, _ = cycle_average(trace, leg_signal("unit_force"), leg, skip, n)
    emg = perry_emg()
    units = {
        u: overlap(active_periods(force[:, i]), unit_emg_mask(u, emg)) for i, u in enumerate(UNITS)
    }
    out = {
        "leg": LEGS[leg],
        "gait": gait_metrics(trace, summary, skip, n),
        **joints,
        "units": units,
    }
    out["knee"] = knee_mechanics(trace, leg, skip, n)
    thigh, _ = cycle_average(trace, thigh_angle_deg, leg, skip, n)
    out["hip"] = hip_mechanics_against_humans(curves["angle_deg"][0], thigh)
    if "ce_power" in trace:
        out["muscle_cost_of_transport"] = muscle_cost_of_transport(trace, skip, n)
    return files.jsonable(out)
