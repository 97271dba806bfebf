"""Broken walking-problem configs, generated from the shipped staged configs and run through
`python -m walkopt.search` in a real subprocess: exit 2, one line on stderr naming the config (or
the start file it names), no traceback, nothing simulated and no results folder."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from walkopt.config import ES_ALGORITHMS, STAGE_SECTIONS
from walkopt.model.vocab import MAX_DT, MIN_DT

ROOT = Path(__file__).resolve().parents[1]
PROG = "walkopt.search"
BASES = {
    name: yaml.safe_load((ROOT / "configs" / name).read_text())
    for name in ("default.yaml", "smoke.yaml")
}

# values that are wrong for the field whatever else the config says: out of bounds or wrong type
BAD_VALUES: dict[tuple[str, str], list] = {
    ("simulation", "timestep_s"): [MAX_DT * 1.1, MIN_DT / 2, 0, -1e-4, "fast", None],
    ("simulation", "gait_cycles"): [0, 101, 2.5, "ten"],
    ("simulation", "time_limit_s"): [0, 601, None],
    ("simulation", "hip_switch_event"): ["toe_off", 3],
    ("simulation", "chunk_s"): [0, -1.0],
    ("simulation", "start_speed_factors"): [[2.0], [], "1.0", [0.4, 1.0], [1.0] * 17],
    ("cost", "speed_range_m_s"): [[1.4, 1.1], [1.0], [0.0, 6.0], "fast"],
    ("cost", "speed_weight"): [-1, 1e4, "heavy"],
    ("cost", "half_timestep"): ["yes please", 1],
    ("cost", "step_length_range_m"): [[0.9, 0.7], [0.7], [0.5, 2.5], "long"],
    ("cost", "step_length_weight"): [-1, 1e4, "heavy"],
    ("cost", "knee_stop_share_range"): [[0.5, 0.1], [0.1], [0.0, 1.5], "low"],
    ("cost", "knee_stop_share_weight"): [-1, 1e4, "heavy"],
    ("ga", "population"): [2, 0, 16.5, "many", True],
    ("ga", "generations"): [0, -1],
    ("ga", "mutation_std"): [0, 1.5],
    ("ga", "init_std"): [-0.1, 2],
    ("ga", "elite_ratio"): [0, 1.0],
    ("ga", "seed"): [-1, 2**32, 2**70, 0.5],
    ("ga", "algorithm"): ["CMAES", "GA", 1],
    ("subject", "height_m"): [0.5, 3.0, "tall"],
    ("subject", "mass_kg"): [10, 500],
    ("pick", "candidates"): [0, 1001],
    ("pick", "half_timestep"): ["yes please", 1],
    ("pick", "half_timestep_tolerance"): [0, 2],
    ("refine", "method"): ["sgd", None],
    ("refine", "top_k"): [0, 1001],
    ("refine", "samples"): [0],
    ("refine", "smoothing_std"): [0, 1],
    ("output", "dir"): [""],
}
FIELDS = sorted(BAD_VALUES)


def _stages(doc: dict) -> list[dict]:
    """The config's stages list (created with one stage if it has none)."""
    if not isinstance(doc.get("stages"), list):
        doc["stages"] = [{"name": "only"}]
    return doc["stages"]


def _section(node: dict, key: str) -> dict:
    """node[key], created if absent; a throwaway dict where an earlier breakage put a non-mapping
    there (so the edit cannot heal it)."""
    value = node.setdefault(key, {})
    return value if isinstance(value, dict) else {}


@st.composite
def breakage(draw, doc: dict, folder: Path) -> dict | bytes:
    """One way to break a valid walking config (a document, or raw file bytes)."""
    kind = draw(
        st.sampled_from(
            [
                "field",
                "stage_field",
                "unknown_key",
                "stage_unknown_key",
                "stage_name",
                "later_start",
                "first_stage_es",
                "stage_section_type",
                "start_file",
                "top_k",
                "encoding",
                "syntax",
            ]
        )
    )
    event(kind)
    out = json.loads(json.dumps(doc))
    if kind in ("field", "stage_field"):
        section, key = draw(st.sampled_from(FIELDS))
        value = draw(st.sampled_from(BAD_VALUES[(section, key)]))
        if kind == "stage_field" and section in STAGE_SECTIONS:
            stage = draw(st.sampled_from(_stages(out)))
            _section(stage, section)[key] = value
        else:
            _section(out, section)[key] = value
        return out
    if kind == "unknown_key":
        section = draw(st.sampled_from([None, "simulation", "cost", "ga", "pick", "refine"]))
        target = out if section is None else _section(out, section)
        target[draw(st.sampled_from(["colour", "populaton", "speed", "dt"]))] = 1
        return out
    if kind == "stage_unknown_key":
        stage = draw(st.sampled_from(_stages(out)))
        where = draw(st.sampled_from([None, *STAGE_SECTIONS]))
        (stage if where is None else _section(stage, where))["bogus"] = 1
        return out
    if kind == "stage_name":
        stages = _stages(out)
        how = draw(st.sampled_from(["pattern", "reserved", "duplicate", "missing"]))
        if how == "duplicate":
            stages.append(dict(draw(st.sampled_from(stages))))
        else:
            stage = draw(st.sampled_from(stages))
            if how == "missing":
                stage.pop("name", None)  # an earlier breakage may have taken it
            else:
                stage["name"] = {"pattern": "Fast Stage", "reserved": "refine"}[how]
        return out
    if kind == "later_start":
        stages = _stages(out)
        stages.append({"name": "late_start", "ga": {"start": "default"}})
        return out
    if kind == "first_stage_es":
        _section(_stages(out)[0], "ga")["algorithm"] = draw(st.sampled_from(ES_ALGORITHMS))
        return out
    if kind == "stage_section_type":
        stage = draw(st.sampled_from(_stages(out)))
        stage[draw(st.sampled_from(STAGE_SECTIONS))] = draw(st.sampled_from([[1], 5, "x"]))
        return out
    if kind == "start_file":
        how = draw(st.sampled_from(["absent", "not_json", "not_params", "wrong_suffix"]))
        path = folder / ("start.txt" if how == "wrong_suffix" else f"start_{how}.json")
        if how == "not_json":
            path.write_text("{not json")
        elif how == "not_params":
            path.write_text(json.dumps({"k_bogus": 1.0}))
        _section(out, "ga")["start"] = path.name
        out.pop("stages", None)  # the start belongs to the first (here: only) stage
        return out
    if kind == "top_k":
        _section(out, "ga")["population"] = 8
        out.pop("stages", None)
        _section(out, "refine")["top_k"] = 9
        return out
    raw = yaml.safe_dump(out)
    if kind == "encoding":
        return raw.replace("problem", "probl\u00e9m", 1).encode("latin-1")
    return (raw + "ga: [1, 2\n").encode()  # syntax: an unclosed list


@st.composite
def broken_config(draw, folder: Path) -> tuple[str, bytes]:
    """(base name, file bytes): a shipped walking config with 1-3 breakages."""
    name = draw(st.sampled_from(sorted(BASES)))
    doc: dict | bytes = json.loads(json.dumps(BASES[name]))
    for _ in range(draw(st.integers(1, 3))):
        doc = draw(breakage(doc, folder))
        if isinstance(doc, bytes):
            break
    if isinstance(doc, dict):
        output = doc.setdefault("output", {})
        if output.get("dir") != "":  # an emptied dir is itself the breakage
            output["dir"] = "run"
        doc = yaml.safe_dump(doc).encode()
    return name, doc


@settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(data=st.data())
def test_broken_walking_configs_exit_2_in_one_line_in_a_subprocess(data):
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        _, content = data.draw(broken_config(folder))
        path = folder / "c.yaml"
        path.write_bytes(content)
        done = subprocess.run(
            [sys.executable, "-m", PROG, str(path)],
            capture_output=True,
            cwd=folder,
            timeout=120,
            check=False,
        )
        err = done.stderr.decode()
        assert done.returncode == 2, err
        assert "Traceback" not in err and done.stdout == b""
        assert err.count("\n") == 1, err
        assert err.startswith(f"{PROG}: error: ") and str(folder) in err, err  # names the file
        assert not (folder / "run").exists()
