"""Results side by side: Table I, agreement with human data and the hip and knee figures of runs.

Reads each run's `report/agreement.json` (written by `python -m walkopt.report RUN`) and prints
one markdown table, a column per run, for docs/results.md.

    python benchmarks/side_by_side.py RUN [RUN ...] [--names A B ...]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from walkopt.model.vocab import JOINTS, UNITS

ROWS: tuple[tuple[str, tuple[str, ...], str], ...] = (
    ("c_mt (Table I)", ("gait", "mechanical_cost_of_transport"), "{:.4f}"),
    ("speed (m/s)", ("gait", "speed"), "{:.2f}"),
    ("stride (s)", ("gait", "stride_time"), "{:.2f}"),
    ("step (m)", ("gait", "step_length"), "{:.2f}"),
    *(
        (f"{j} {kind} r / RMSE", (key, j), "pair")
        for key, kind in (("angle_deg", "angle"), ("moment_nm_per_kg", "moment"))
        for j in JOINTS
    ),
    ("hip range (deg; Winter 32.8, CGM2.3 39.1)", ("hip", "model", "range_deg"), "{:.1f}"),
    (
        "swing hip flexion peak (deg; Winter 21.9, CGM2.3 37.0)",
        ("hip", "model", "swing_flexion_peak_deg"),
        "{:.1f}",
    ),
    (
        "swing thigh peak from the vertical (deg; CGM2.3 26.0)",
        ("hip", "thigh", "model", "swing_flexion_peak_deg"),
        "{:.1f}",
    ),
    ("knee stop share of stance impulse", ("knee", "stop_share_stance"), "{:.2f}"),
    ("stance knee flexion peak (deg)", ("knee", "stance_flexion_peak_deg"), "{:.1f}"),
    ("... at (% of cycle; human ~15)", ("knee", "stance_flexion_peak_pct"), "{:.0f}"),
    *((f"Jaccard {u}", ("units", u, "jaccard"), "{:.2f}") for u in UNITS),
)


def cell(doc: dict, path: tuple[str, ...], form: str) -> str:
    """One table cell: the value at `path` in `doc`, formatted ("pair": r / RMSE), or '-'."""
    for key in path:
        if not isinstance(doc, dict) or key not in doc:
            return "-"
        doc = doc[key]
    if form == "pair":
        return f"{doc['r']:.2f} / {doc['rmse']:.2f}"
    return "-" if doc is None else form.format(doc)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="+", type=Path, help="results folders with report/")
    ap.add_argument("--names", nargs="+", help="column headings (default: the folder names)")
    args = ap.parse_args()
    names = args.names or [r.name for r in args.runs]
    if len(names) != len(args.runs):
        print("side_by_side: error: give one name per run", file=sys.stderr)
        return 2
    docs = []
    for run in args.runs:
        path = run / "report" / "agreement.json"
        try:
            docs.append(json.loads(path.read_text()))
        except (OSError, json.JSONDecodeError) as e:
            print(f"side_by_side: error: cannot read {path}: {e}", file=sys.stderr)
            return 2
    print("| | " + " | ".join(names) + " |")
    print("|---|" + "---|" * len(names))
    for label, path, form in ROWS:
        print(f"| {label} | " + " | ".join(cell(d, path, form) for d in docs) + " |")
    print("| units with Jaccard >= 0.5 | " + " | ".join(timed(d) for d in docs) + " |")
    return 0


def timed(doc: dict) -> str:
    """How many of the nine units' active periods match their EMG with Jaccard >= 0.5."""
    jaccard = [v["jaccard"] for v in doc["units"].values()]
    return f"{sum(j is not None and j >= 0.5 for j in jaccard)} of {len(jaccard)}"


if __name__ == "__main__":
    sys.exit(main())
