"""The report of a results folder: Table I, agreement with human data, figures, animation.

`write_report` writes into RUN_DIR/report/ (or another folder): fig3_fsm.png, fig4_angles_torques.png,
fig5_units.png, gait.gif, report.md (Table I and the agreement tables) and agreement.json (the same
numbers). It reads the results folder and writes nothing else into it.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from walkopt import io
from walkopt.analysis import gait
from walkopt.analysis.export import FORCES, MOTION, write_opensim
from walkopt.analysis.figures import (
    animate,
    plot_activation_power,
    plot_angles_torques,
    plot_energy,
    plot_fsm,
    plot_grf,
    plot_units,
)
from walkopt.model.trace import load as load_trace
from walkopt.model.vocab import JOINTS, UNITS

FIGURES = (
    "fig3_fsm.png",
    "fig4_angles_torques.png",
    "fig5_units.png",
    "fig6_energy.png",
    "fig7_grf.png",
    "fig8_activation_power.png",
)


class ReportError(ValueError):
    """A results folder that cannot be reported on."""


def markdown(result: Mapping[str, Any]) -> str:
    """Table I and the agreement tables of a `analysis.summarize` result, as markdown."""
    g, num = result["gait"], gait.fmt
    lines = [
        "## Table I",
        "",
        gait.table1(g),
        "",
        (
            f"Step time {num(g['step_time'])} s, cadence {num(g['cadence'])} steps/min, "
            f"{g['n_cycles']} {result['leg']}-leg cycles analysed."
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
        ]
    return "\n".join(lines)


def energy_markdown(energy: Mapping[str, Any]) -> str:
    """The energy ledger of the result's rollout (summary.json "energy") as markdown tables."""
    num = gait.fmt

    def total(v: Any) -> float:
        return sum(v.values()) if isinstance(v, Mapping) else v

    rows = [
        ("muscle-tendon units", "mtu_to_skeleton_J"),
        ("clutch units", "clutch_to_skeleton_J"),
        ("joint stops", "stops_J"),
        ("swing ankle PD", "ankle_pd_J"),
        ("ground, normal force", "ground_normal_J"),
        ("ground, sliding friction", "ground_friction_J"),
        ("ground, stiction", "ground_stiction_J"),
    ]
    lines = [
        "## Energy ledger (the cost's rollout, both legs)",
        "",
        "| work on the skeleton by | J |",
        "|---|---|",
        *(f"| {label} | {num(total(energy[key]))} |" for label, key in rows),
        f"| **body kinetic + potential energy change** | {num(energy['body_energy_change_J'])} |",
        f"| **residual (what the books do not explain)** | {num(energy['residual_J'])} |",
        "",
        (
            "| muscle | CE positive (J) | CE negative (J) | PE (J) | BE (J) "
            "| tendon energy change (J) | delivered to the skeleton (J) |"
        ),
        "|---|---|---|---|---|---|---|",
    ]
    for m in energy["ce_positive_J"]:
        cells = (
            energy[k][m]
            for k in (
                "ce_positive_J",
                "ce_negative_J",
                "parallel_elastic_J",
                "buffer_elastic_J",
                "tendon_energy_change_J",
                "mtu_to_skeleton_J",
            )
        )
        lines.append(f"| {m} | " + " | ".join(num(c) for c in cells) + " |")
    return "\n".join(lines) + "\n\n"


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
    trace = load_trace(run_dir / "trace.npz")
    summary_path = run_dir / "summary.json"
    summary = _read_summary(summary_path)
    result = gait.summarize(trace, summary)
    out = run_dir / "report" if out is None else Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plots = (
        plot_fsm,
        plot_angles_torques,
        plot_units,
        plot_energy,
        plot_grf,
        plot_activation_power,
    )
    for name, plot in zip(FIGURES, plots, strict=True):
        plot(trace).savefig(out / name, dpi=110)
    animate(trace, out / "gait.gif")
    figures = "\n".join(f"![{name}]({name})" for name in (*FIGURES, "gait.gif"))
    if "cop_x" in trace:  # traces written before the centre of pressure was recorded have none
        write_opensim(trace, out)
        figures += (
            f"\n\nOpenSim files (gait2392 coordinate names and signs): [{MOTION}]({MOTION}) "
            f"(coordinates), [{FORCES}]({FORCES}) (ground reaction forces per foot)."
        )
    books = energy_markdown(summary["energy"]) if "energy" in summary else ""
    io.write_text(
        out / "report.md",
        f"# Gait report: {run_dir.resolve().name}\n\n{markdown(result)}\n\n{books}"
        f"## Figures\n\n{figures}\n",
    )
    io.write_json(out / "agreement.json", result)
    return out
