"""Parameter files: every one of the 19 parameters named exactly once, and every kind of broken
file a one-line error naming the file and the field, exit 2, before any rollout (a table of cases,
then a property test over generated broken files, in-process and once in a subprocess)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from walkopt import evaluate
from walkopt.model import params
from walkopt.walking import objective as walking

ROOT = Path(__file__).resolve().parents[1]
PROG = "walkopt.evaluate"


def listed(values: np.ndarray | None = None) -> dict:
    """A parameter document in the format of `save_json` (the default set unless given)."""
    values = params.defaults() if values is None else values
    return {
        "parameters": [
            {"name": p.name, "unit": p.unit, "value": float(v), "lower": p.lower, "upper": p.upper}
            for p, v in zip(params.PARAMETERS, values, strict=True)
        ],
        "normalized": [float(v) for v in np.asarray(params.to_normalized(values))],
    }


def flat() -> dict:
    """A flat {name: value} parameter document of the default set."""
    return {p.name: p.default for p in params.PARAMETERS}


def edited(doc: dict, which: str, /, **entry) -> dict:
    """`doc` (list format) with the entry of parameter `which` updated by `entry`."""
    out = json.loads(json.dumps(doc))
    for e in out["parameters"]:
        if e["name"] == which:
            e.update(entry)
    return out


def without(doc: dict, *names: str) -> dict:
    out = json.loads(json.dumps(doc))
    if "parameters" in out:
        out["parameters"] = [e for e in out["parameters"] if e["name"] not in names]
    else:
        out = {k: v for k, v in out.items() if k not in names}
    return out


def text(doc) -> bytes:
    return json.dumps(doc).encode()


FLAT_TEXT = json.dumps(flat())
KD_H = f'"kd_h": {flat()["kd_h"]}'  # as it stands in FLAT_TEXT
assert KD_H in FLAT_TEXT
ENTRY = json.dumps(listed()["parameters"][8])  # k_kex

# (case, file content, what the one-line message says besides the file name)
BAD: list[tuple[str, bytes | None, str]] = [
    ("missing one name (list)", text(without(listed(), "k_kex")), "missing 1 of the 19 parameters: k_kex"),
    ("missing two names (flat)", text(without(flat(), "kp_h", "kd_t")), "missing 2 of the 19 parameters: kp_h, kd_t"),
    ("empty object", b"{}", "missing 19 of the 19 parameters: k_hfl_se, k_hex_se"),
    ("empty parameters list", b'{"parameters": []}', "missing 19 of the 19 parameters"),
    ("only partial (flat, old style)", b'{"k_kex": 700.0}', "missing 18 of the 19 parameters"),
    ("duplicated entry (list)", text({"parameters": [*listed()["parameters"], listed()["parameters"][8]]}), "'k_kex' is given more than once"),
    ("duplicated key (flat)", (FLAT_TEXT[:-1] + ', "k_kex": 700.0}').encode(), "'k_kex' is given more than once"),
    ("duplicated key, same value (flat)", (FLAT_TEXT[:-1] + ', "kd_h": 0.586}').encode(), "'kd_h' is given more than once"),
    ("name is a list", text(edited(listed(), "k_kex", name=["k_kex"])), 'parameters[8]: a parameter name must be a string, got ["k_kex"]'),
    ("name is a number", text(edited(listed(), "k_kex", name=7)), "parameters[8]: a parameter name must be a string, got 7"),
    ("name is null", text(edited(listed(), "k_kex", name=None)), "parameters[8]: a parameter name must be a string, got null"),
    ("entry without name", text({"parameters": [{"value": 1.0}]}), "parameters[0] has no 'name'"),
    ("entry without value", text({"parameters": [{"name": "k_kex", "unit": "N*m/rad"}]}), "'k_kex': its entry has no 'value'"),
    ("entry key misspelt", text(edited(listed(), "k_kex", valeu=700.0)), "'k_kex': unknown key 'valeu' in its entry"),
    ("entry gives value twice", ('{"parameters": [' + ENTRY[:-1] + ', "value": 1.0}]}').encode(), "'k_kex': its entry gives 'value' more than once"),
    ("entry is a number", b'{"parameters": [5]}', "parameters[0] must be an object, got 5"),
    ("parameters is an object", b'{"parameters": {"k_kex": 700}}', "'parameters' must be a list of objects"),
    ("parameters key twice", ('{"parameters": [], ' + text(listed()).decode()[1:]).encode(), "key 'parameters' is given more than once"),
    ("unknown top-level key", text({**listed(), "comment": "hi"}), "unknown key 'comment' next to 'parameters'"),
    ("value is a string", text(edited(listed(), "k_kex", value="700")), "'k_kex' must be a finite number, got \"700\""),
    ("value is true", text(edited(listed(), "k_kex", value=True)), "'k_kex' must be a finite number, got true"),
    ("value is null", text(edited(listed(), "k_kex", value=None)), "'k_kex' must be a finite number, got null"),
    ("value is a list", text(edited(listed(), "k_kex", value=[700.0])), "'k_kex' must be a finite number, got [700.0]"),
    ("value is an object (flat)", text({**flat(), "k_kex": {"value": 700}}), "'k_kex' must be a finite number, got {\"value\": 700}"),
    ("value NaN", text(edited(listed(), "kd_h", value=math.nan)), "'kd_h' must be a finite number, got NaN"),
    ("value Infinity", text(edited(listed(), "kd_h", value=math.inf)), "'kd_h' must be a finite number, got Infinity"),
    ("value -Infinity (flat)", text({**flat(), "kd_h": -math.inf}), "'kd_h' must be a finite number, got -Infinity"),
    ("value 1e400 (reads as inf)", FLAT_TEXT.replace(KD_H, '"kd_h": 1e400').encode(), "'kd_h' must be a finite number, got Infinity"),
    ("value 10**400 (integer beyond float)", FLAT_TEXT.replace(KD_H, f'"kd_h": {10**400}').encode(), "'kd_h' must be a finite number, got 1000000000"),
    ("integer of 5000 digits", FLAT_TEXT.replace(KD_H, f'"kd_h": {"9" * 5000}').encode(), "is not valid JSON: Exceeds the limit"),
    ("value below bounds", text(edited(listed(), "k_kex", value=-5.0)), "'k_kex' = -5.0 N*m/rad is outside [10.0, 5000.0]"),
    ("value above bounds (flat)", text({**flat(), "theta_t_ref": 0.81}), "'theta_t_ref' = 0.81 rad is outside [0.0, 0.8]"),
    ("value zero for a log parameter", text({**flat(), "g_ap": 0}), "'g_ap' = 0 1/N is outside [1.5e-05, 0.0015]"),
    ("unknown name (list)", text(edited(listed(), "k_kex", name="k_knee")), "parameters[8]: unknown parameter 'k_knee'"),
    ("unknown name (flat)", text({**flat(), "k_knee": 1.0}), "unknown parameter 'k_knee'"),
    ("name with a newline", text({**flat(), "k_\nkex": 1.0}), "unknown parameter 'k_\\nkex'"),
    ("name differs in case", text({**without(flat(), "k_kex"), "K_KEX": 700.0}), "unknown parameter 'K_KEX'"),
    ("unit kN/m for N/m", text(edited(listed(), "k_hfl_se", unit="kN/m")), "'k_hfl_se': unit \"kN/m\" is not its unit \"N/m\""),
    ("unit N/m for N*m/rad", text(edited(listed(), "k_kex", unit="N/m")), "'k_kex': unit \"N/m\" is not its unit \"N*m/rad\""),
    ("unit deg for rad", text(edited(listed(), "theta_t_ref", unit="deg", value=0.5)), "'theta_t_ref': unit \"deg\" is not its unit \"rad\""),
    ("unit null", text(edited(listed(), "kd_t", unit=None)), "'kd_t': unit null is not its unit \"s/rad\""),
    ("unit a number", text(edited(listed(), "kd_t", unit=1)), "'kd_t': unit 1 is not its unit \"s/rad\""),
    ("not UTF-8 (Latin-1 byte)", b'{"k_kex": 700.0, "note\xe9": 1}', "is not UTF-8 text (byte 22)"),
    ("not UTF-8 (UTF-16 file)", FLAT_TEXT.encode("utf-16"), "is not UTF-8 text (byte 0)"),
    ("not UTF-8 (truncated multibyte)", b'{"k_kex\xc3": 1}', "is not UTF-8 text (byte 7)"),
    ("UTF-8 with BOM", b"\xef\xbb\xbf" + FLAT_TEXT.encode(), "is not valid JSON: Unexpected UTF-8 BOM"),
    ("not JSON", b"{not json", "is not valid JSON: Expecting property name enclosed in double quotes (line 1)"),
    ("truncated JSON", FLAT_TEXT[:-30].encode(), "is not valid JSON"),
    ("trailing comma", (FLAT_TEXT[:-1] + ",}").encode(), "is not valid JSON"),
    ("empty file", b"", "is empty"),
    ("whitespace only", b" \n\t\n", "is empty"),
    ("nested too deeply", b"[" * 100_000, "is not valid JSON: nested too deeply"),
    ("top level a list", b"[1, 2]", "expected a JSON object, got [1, 2]"),
    ("top level a string", b'"k_kex"', 'expected a JSON object, got "k_kex"'),
    ("top level null", b"null", "expected a JSON object, got null"),
    ("file missing", None, "cannot read parameter file"),
]  # fmt: skip


def one_line_error(capsys, argv: list[str]) -> str:
    """Run `walkopt.evaluate` in-process; it must exit 2 with one stderr line and no output."""
    code = evaluate.main(argv)
    out, err = capsys.readouterr()
    assert code == 2, (code, err)
    assert out == "" and err.count("\n") == 1 and err.endswith("\n"), err
    assert err.startswith(f"{PROG}: error: ") and "Traceback" not in err
    return err.strip()


@pytest.fixture()
def no_rollout(monkeypatch):
    """A rollout started by mistake fails the test at once instead of simulating."""

    def refuse(*args, **kwargs):
        raise AssertionError("a rollout started")

    monkeypatch.setattr(walking, "walking_objective", refuse)


@pytest.mark.parametrize(("case", "content", "expected"), BAD, ids=[b[0] for b in BAD])
def test_bad_parameter_file_is_one_line_exit_2(
    tmp_path, capsys, no_rollout, case, content, expected
):
    path = tmp_path / "p.json"
    if content is not None:
        path.write_bytes(content)
    err = one_line_error(capsys, ["--params", str(path), "--json"])
    assert f"parameter file {path}" in err
    assert expected in err, err


def test_a_folder_is_not_a_parameter_file(tmp_path, capsys, no_rollout):
    err = one_line_error(capsys, ["--params", str(tmp_path)])
    assert f"cannot read parameter file {tmp_path}: Is a directory" in err


def test_save_json_round_trips_and_flat_files_load(tmp_path):
    values = params.literature()
    params.save_json(tmp_path / "p.json", values)
    np.testing.assert_array_equal(params.load_json(tmp_path / "p.json"), values)
    (tmp_path / "flat.json").write_text(json.dumps(flat()))
    np.testing.assert_array_equal(params.load_json(tmp_path / "flat.json"), params.defaults())
    no_units = {"parameters": [{"name": n, "value": v} for n, v in flat().items()]}
    (tmp_path / "bare.json").write_text(json.dumps(no_units))  # a unit is optional
    np.testing.assert_array_equal(params.load_json(tmp_path / "bare.json"), params.defaults())


def test_shipped_parameter_files_load():
    files = sorted(ROOT.glob("examples/*/best_params.json"))
    assert files
    for path in files:
        assert np.isfinite(params.load_json(path)).all(), path


# -- property test: generated broken files -----------------------------------------------------

NAME = st.sampled_from(params.NAMES)
NOT_A_NUMBER = st.one_of(
    st.text(max_size=4),
    st.booleans(),
    st.none(),
    st.lists(st.floats(0, 1), max_size=2),
    st.dictionaries(st.sampled_from(["value", "x"]), st.integers(0, 3), max_size=1),
    st.sampled_from([math.nan, math.inf, -math.inf]),
)
NOT_A_NAME = st.one_of(
    st.integers(), st.none(), st.booleans(), st.lists(NAME, min_size=1, max_size=2)
)
WRONG_UNIT = st.one_of(
    st.sampled_from(["kN/m", "N", "m", "deg", "", "N/mm", "rad/s", "N*m/deg"]),
    st.none(),
    st.integers(),
)


@st.composite
def outside(draw, name: str) -> float:
    """A finite value outside the bounds of `name`."""
    p = params.PARAMETERS[params.INDEX[name]]
    if draw(st.booleans()):
        return p.upper * draw(st.sampled_from([1.01, 2.0, 1e3])) + 1e-9
    return p.lower - abs(p.lower) * draw(st.sampled_from([0.01, 0.5, 2.0])) - 1e-3


@st.composite
def breakage(draw, doc: dict) -> dict | bytes:
    """One way to break a valid document (the result is a document or raw file bytes)."""
    entries = doc.get("parameters")
    name = draw(NAME)
    kind = draw(
        st.sampled_from(
            ["missing", "duplicate", "value", "bounds", "unknown", "encoding", "syntax"]
            + (["name_type", "unit"] if entries is not None else ["duplicate_key"])
        )
    )
    event(kind)
    out = json.loads(json.dumps(doc))
    if kind == "missing":
        return without(out, *draw(st.lists(NAME, min_size=1, max_size=19, unique=True)))
    if kind in ("duplicate", "duplicate_key"):  # repeat a name the file holds (never heals)
        if entries is not None:
            present = [e for e in entries if isinstance(e.get("name"), str)]
            if present:
                copy = dict(draw(st.sampled_from(present)))
                out["parameters"].insert(draw(st.integers(0, len(entries))), copy)
            return out  # with nothing left to repeat, it is already broken (names missing)
        if not out:
            return out
        key = draw(st.sampled_from(sorted(out)))
        return (json.dumps(out)[:-1] + f", {json.dumps(key)}: {json.dumps(out[key])}}}").encode()
    if kind in ("value", "bounds"):
        value = draw(NOT_A_NUMBER) if kind == "value" else draw(outside(name))
        return edited(out, name, value=value) if entries is not None else {**out, name: value}
    if kind == "unknown":
        unknown = draw(st.text(min_size=1, max_size=8).filter(lambda n: n not in params.INDEX))
        if entries is not None:
            return edited(out, name, name=unknown)
        return (
            {**without(out, name), unknown: 1.0} if draw(st.booleans()) else {**out, unknown: 1.0}
        )
    if kind == "name_type":
        return edited(out, name, name=draw(NOT_A_NAME))
    if kind == "unit":
        unit = draw(WRONG_UNIT.filter(lambda u: u != params.PARAMETERS[params.INDEX[name]].unit))
        return edited(out, name, unit=unit)
    raw = json.dumps(out, indent=draw(st.sampled_from([None, 2])))
    if kind == "encoding":
        how = draw(st.sampled_from(["utf-16", "utf-32", "latin-1", "cut"]))
        if how == "latin-1":  # a non-ASCII character where JSON allows one: a key's text
            return raw.replace(
                '"name"' if entries is not None else f'"{name}"', '"n\u00e9"', 1
            ).encode("latin-1")
        if how == "cut":  # a multibyte character cut short
            at = draw(st.integers(1, len(raw) - 1))
            return raw[:at].encode() + "\u00e9".encode()[:1] + raw[at:].encode()
        return raw.encode(how)
    at = draw(st.integers(0, raw.rindex("}") - 1))  # syntax: cut short before the last brace
    return raw[:at].encode()


@st.composite
def broken_file(draw) -> bytes:
    """A parameter file with 1-3 breakages of a valid one (either format)."""
    doc: dict | bytes = listed() if draw(st.booleans()) else flat()
    for _ in range(draw(st.integers(1, 3))):
        doc = draw(breakage(doc))
        if isinstance(doc, bytes):  # raw bytes: no further edit applies
            return doc
    return json.dumps(doc).encode()


@settings(
    max_examples=50,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(content=broken_file())
def test_generated_broken_parameter_files_exit_2_in_one_line(capsys, no_rollout, content):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "p.json"
        path.write_bytes(content)
        err = one_line_error(capsys, ["--params", str(path), "--json"])
        assert f"parameter file {path}" in err


def test_broken_parameter_file_in_a_subprocess(tmp_path):
    path = tmp_path / "p.json"
    path.write_text(json.dumps(edited(listed(), "k_hfl_se", unit="kN/m")))
    done = subprocess.run(
        [sys.executable, "-m", PROG, "--params", str(path), "--json"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 2, done.stderr
    assert done.stdout == "" and "Traceback" not in done.stderr
    assert done.stderr.count("\n") == 1
    assert done.stderr.startswith(f"{PROG}: error: parameter file {path}: 'k_hfl_se': unit")
