"""The optimized parameters of the model (Endo & Herr, section II.C) as spaces and files.

Every parameter, declared once in `walkopt.model.declared`, has a name, unit, two values, bounds,
scale, source and, for the hip's swing laws, the hip controller it belongs to (`control.hip`). A
`Space` is one controller's parameters: the paper's 19 (`PAPER`, whose names the module-level
functions use) or the reflex controller's 20 (the thigh PD's three replaced by four swing reflex
gains). Optimizers see a normalized vector x in [0, 1]^dim; `Space.to_physical` /
`to_normalized` map both ways; `save_json` / `load_json` keep names and units.

Two parameter sets: `literature` (Geyer & Herr 2010, "GH2010", where it has a value, reasoned hand
choices otherwise: `source` says which; the search starts there) and `defaults`, the paper
controller's shipped walking set (docs/results.md, "The walking default set"). The reflex
controller has no default set.
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import json
import math
from collections.abc import Mapping
from pathlib import Path

import jax.numpy as jnp
import numpy as np
from flax import struct
from jax import Array

from walkopt import files
from walkopt.model import declared
from walkopt.model.declared import DECLARED, Parameter
from walkopt.model.vocab import HIP_CONTROLLERS


@struct.dataclass
class Params:
    """The physical parameters as named fields (units and sources in `DECLARED`).

    The stages read parameters by field; `from_vector` maps an optimizer's flat vector (in its
    `Space`'s order) onto the fields, so the order lives in one place. The fields of the other hip
    controller are None.
    """

    k_hfl_se: Array
    k_hex_se: Array
    k_achilles: Array
    k_adf: Array
    k_akp: Array
    k_kha: Array
    k_khp: Array
    k_kfl: Array
    k_kex: Array
    f_max_ap: Array
    l_opt_ap: Array
    g_ap: Array
    theta_ref_a: Array
    kp_h: Array
    kd_h: Array
    theta_h_ref: Array
    kp_t: Array | None = None
    kd_t: Array | None = None
    theta_t_ref: Array | None = None
    k_lean: Array | None = None
    g_hfl: Array | None = None
    l_off_hfl: Array | None = None
    g_hex: Array | None = None

    @classmethod
    def from_vector(cls, p: Array, space: Space | None = None) -> Params:
        """Physical vector [..., dim] in the order of `space` (default: the paper's) -> fields."""
        p = jnp.asarray(p)
        names = (space or PAPER).names
        return cls(**{name: p[..., i] for i, name in enumerate(names)})


class ParamsError(ValueError):
    """A parameter file or vector that cannot be used (missing name, out of bounds, unreadable)."""


@dataclasses.dataclass(frozen=True, eq=False)
class Space:
    """The optimized parameters of one hip controller and their normalized box [0, 1]^dim: log-
    scaled between the bounds for stiffnesses and gains, linear for angles and lengths."""

    hip: str
    parameters: tuple[Parameter, ...]

    @functools.cached_property
    def names(self) -> tuple[str, ...]:
        """The parameters' names in vector order."""
        return tuple(p.name for p in self.parameters)

    @property
    def dim(self) -> int:
        """How many parameters are optimized."""
        return len(self.parameters)

    @functools.cached_property
    def index(self) -> dict[str, int]:
        """Each name's place in the vector."""
        return {name: i for i, name in enumerate(self.names)}

    @functools.cached_property
    def _box(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(a, b, log): each coordinate maps [0, 1] onto [a, b], in log space where `log`."""
        lo, hi = (np.array([getattr(p, k) for p in self.parameters]) for k in ("lower", "upper"))
        log = np.array([p.log for p in self.parameters])
        a = np.where(log, np.log(np.where(log, lo, 1.0)), lo)
        b = np.where(log, np.log(np.where(log, hi, 1.0)), hi)
        return a, b, log

    def to_physical(self, x: jnp.ndarray) -> jnp.ndarray:
        """Normalized [0, 1]^dim -> physical values (log or linear between the bounds)."""
        a, b, log = self._box
        y = a + jnp.asarray(x) * (b - a)
        return jnp.where(log, jnp.exp(y), y)

    def to_normalized(self, p: jnp.ndarray) -> jnp.ndarray:
        """Physical values -> normalized [0, 1]^dim (inverse of `to_physical`)."""
        a, b, log = self._box
        p = jnp.asarray(p)
        y = jnp.where(log, jnp.log(jnp.where(log, p, 1.0)), p)
        return (y - a) / (b - a)

    def literature(self) -> np.ndarray:
        """The literature physical parameter vector (where the search starts by default)."""
        return np.array([p.literature for p in self.parameters])

    def defaults(self) -> np.ndarray:
        """The shipped walking set; only the paper's controller has one."""
        if self.hip != "paper":
            raise ParamsError(
                f"control.hip: {self.hip} has no default parameter set: start from 'literature' "
                "or a parameter file"
            )
        return np.array([p.default for p in self.parameters])

    def params(self, p: Array) -> Params:
        """Physical vector [..., dim] -> `Params`."""
        return Params.from_vector(p, self)

    def save(self, path: str | Path, x: np.ndarray) -> None:
        """Write the point x (in the box) as a parameter file of its physical values."""
        save_json(path, np.asarray(self.to_physical(x)), self)

    def named(self, x: np.ndarray) -> dict[str, float | list[float]]:
        """The point x [dim] (in the box) as its named physical values; a batch [P, dim], each
        name's P values."""
        p = np.asarray(self.to_physical(x), float)
        return dict(zip(self.names, p.T.tolist(), strict=True))


SPACES = {hip: Space(hip, declared.parameters(hip)) for hip in HIP_CONTROLLERS}
PAPER = SPACES["paper"]
"""The paper's 19 parameters; the module-level names below are its."""
PARAMETERS, NAMES, DIM, INDEX = PAPER.parameters, PAPER.names, PAPER.dim, PAPER.index
to_physical, to_normalized = PAPER.to_physical, PAPER.to_normalized
defaults, literature = PAPER.defaults, PAPER.literature
_HIP_OF = {p.name: p.hip for p in DECLARED}


def space(hip: str) -> Space:
    """The parameter space of hip controller `hip` (`HIP_CONTROLLERS`)."""
    return SPACES[hip]


def save_json(path: str | Path, physical: np.ndarray, sp: Space = PAPER) -> None:
    """Write a parameter file atomically: names, units, values (physical), the normalized vector."""
    physical = np.asarray(physical, dtype=float)
    doc = {
        "parameters": [
            {"name": p.name, "unit": p.unit, "value": float(v), "lower": p.lower, "upper": p.upper}
            for p, v in zip(sp.parameters, physical, strict=True)
        ],
        "normalized": [float(v) for v in np.asarray(sp.to_normalized(physical))],
    }
    files.write_json(Path(path), doc)


class _Object(dict):
    """A JSON object that remembers the keys it was given more than once (json's pairs hook)."""

    repeated: tuple[str, ...] = ()


def _object(pairs: list[tuple[str, object]]) -> _Object:
    obj = _Object(pairs)
    if len(obj) < len(pairs):  # linear: a file of a million keys is read in a second
        seen: set[str] = set()
        obj.repeated = tuple(dict.fromkeys(k for k, _ in pairs if k in seen or seen.add(k)))
    return obj


def _short(value: object) -> str:
    """A value from a file as JSON, on one line and cut short."""
    return files.short(json.dumps(value), 40)


_ENTRY_KEYS = ("name", "unit", "value", "lower", "upper")  # what save_json writes per parameter


def load_json(path: str | Path, sp: Space = PAPER) -> np.ndarray:
    """Read a parameter file -> physical vector; the file names each parameter of `sp` once.

    Accepts the format of `save_json` (a "parameters" list of {name, unit, value, lower, upper}
    objects; a unit, if given, must be the parameter's declared unit) or a flat {name: value}
    object. Raises ParamsError with a one-line message naming the file and the problem: unreadable,
    not UTF-8, not JSON, a missing, repeated or unknown name, a value that is not a finite number
    or is out of bounds, a wrong unit.
    """
    where = f"parameter file {path}"
    return from_doc(_read_json(path, where), where, sp)


def _read_json(path: str | Path, where: str) -> _Object:
    """A parameter file's JSON object (`where` names it in errors)."""
    try:
        data = Path(path).read_bytes()
    except OSError as e:
        raise ParamsError(f"cannot read {where}: {e.strerror}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ParamsError(f"{where} is not UTF-8 text (byte {e.start})") from None
    if not text.strip():
        raise ParamsError(f"{where} is empty")
    try:
        doc = json.loads(text, object_pairs_hook=_object)
    except json.JSONDecodeError as e:
        raise ParamsError(f"{where} is not valid JSON: {e.msg} (line {e.lineno})") from None
    except (ValueError, RecursionError) as e:  # an integer too long to read, nesting too deep
        reason = "nested too deeply" if isinstance(e, RecursionError) else str(e).split(":")[0]
        raise ParamsError(f"{where} is not valid JSON: {reason}") from None
    if not isinstance(doc, dict):
        raise ParamsError(f"{where}: expected a JSON object, got {_short(doc)}")
    return doc


def from_map(path: str | Path, cell: int, sp: Space = PAPER) -> np.ndarray:
    """The physical parameters of one cell of a discovery stage's map.csv (its named columns)."""
    where = f"map {path}"
    try:
        with open(path, encoding="utf-8", newline="") as f:
            row = next((r for r in csv.DictReader(f) if r.get("cell") == str(cell)), None)
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        raise ParamsError(f"cannot read {where}: {getattr(e, 'strerror', None) or e}") from None
    if row is None:
        raise ParamsError(f"{where} has no cell {cell}")
    return from_map_row(row, path, sp)


def from_map_row(row: Mapping[str, str | None], path: str | Path, sp: Space = PAPER) -> np.ndarray:
    """The physical parameters of a row already read from the map.csv at `path` (its named
    columns)."""
    where = f"map {path}: cell {row.get('cell')}"
    doc = _Object()
    for name in sp.names:
        try:
            doc[name] = float(row[name])
        except (KeyError, TypeError, ValueError):
            raise ParamsError(f"{where} has no number in column {name!r}") from None
    return from_doc(doc, where, sp)


def from_doc(doc: _Object, where: str, sp: Space = PAPER) -> np.ndarray:
    """A parameter document (see `load_json`) -> physical vector; `where` names it in errors."""
    if "parameters" in doc:  # the format of save_json
        given = _listed_entries(doc, where, sp)
    else:  # a flat {name: value} object
        if doc.repeated:
            raise ParamsError(f"{where}: {doc.repeated[0]!r} is given more than once")
        given = [(_known(name, where, sp), value, {}) for name, value in doc.items()]

    out = np.full(sp.dim, np.nan)
    seen: set[str] = set()
    for name, value, entry in given:
        at = f"{where}: {name!r}"
        if name in seen:
            raise ParamsError(f"{at} is given more than once")
        seen.add(name)
        out[sp.index[name]] = _checked_value(sp.parameters[sp.index[name]], value, entry, at)
    missing = [n for n in sp.names if n not in seen]
    if missing:
        raise ParamsError(
            f"{where}: missing {len(missing)} of the {sp.dim} parameters: {', '.join(missing)}"
        )
    if "normalized" in doc:
        _check_normalized(doc["normalized"], out, where, sp)
    return out


def _known(name: object, at: str, sp: Space) -> str:
    """A parameter name of `sp`, checked (`at` names its place in errors)."""
    if not isinstance(name, str):
        raise ParamsError(f"{at}: a parameter name must be a string, got {_short(name)}")
    if name in _HIP_OF and name not in sp.index:
        raise ParamsError(
            f"{at}: {name!r} is a parameter of control.hip: {_HIP_OF[name]}, not {sp.hip} "
            "(a file of the other hip controller?)"
        )
    if name not in sp.index:
        raise ParamsError(f"{at}: unknown parameter {name!r}")
    return name


def _listed_entries(doc: _Object, where: str, sp: Space) -> list[tuple[str, object, dict]]:
    """(name, value, the entry) in file order from a document in the format of save_json."""
    extra = [k for k in doc if k not in ("parameters", "normalized")]
    if doc.repeated:
        raise ParamsError(f"{where}: key {doc.repeated[0]!r} is given more than once")
    if extra:
        raise ParamsError(f"{where}: unknown key {extra[0]!r} next to 'parameters'")
    entries = doc["parameters"]
    if not isinstance(entries, list):
        raise ParamsError(f"{where}: 'parameters' must be a list of objects")
    return [
        _entry(entry, f"{where}: parameters[{i}]", where, sp) for i, entry in enumerate(entries)
    ]


def _entry(entry: object, at: str, where: str, sp: Space) -> tuple[str, object, dict]:
    """One checked entry of a save_json document's 'parameters' list: (name, value, entry)."""
    if not isinstance(entry, dict):
        raise ParamsError(f"{at} must be an object, got {_short(entry)}")
    if "name" not in entry:
        raise ParamsError(f"{at} has no 'name'")
    name = _known(entry["name"], at, sp)
    at = f"{where}: {name!r}"
    if entry.repeated:
        raise ParamsError(f"{at}: its entry gives {entry.repeated[0]!r} more than once")
    unknown = [k for k in entry if k not in _ENTRY_KEYS]
    if unknown:
        raise ParamsError(f"{at}: unknown key {unknown[0]!r} in its entry")
    if "value" not in entry:
        raise ParamsError(f"{at}: its entry has no 'value'")
    return name, entry["value"], entry


def _checked_value(p: Parameter, value: object, entry: dict, at: str) -> float:
    """A parameter's value checked against its entry's unit and bounds, clipped to its range."""
    if "unit" in entry and entry["unit"] != p.unit:
        unit = entry["unit"]
        raise ParamsError(f"{at}: unit {_short(unit)} is not its unit {json.dumps(p.unit)}")
    for key, bound in (("lower", p.lower), ("upper", p.upper)):
        if key in entry and _number(entry[key]) != bound:
            raise ParamsError(
                f"{at}: {key} bound {_short(entry[key])} is not the model's {bound:g} "
                "(a file of another model version?)"
            )
    number = _number(value)
    if number is None or not math.isfinite(number):
        raise ParamsError(f"{at} must be a finite number, got {_short(value)}")
    slack = BOUND_ROUNDING * (p.upper - p.lower)
    if not p.lower - slack <= number <= p.upper + slack:
        raise ParamsError(f"{at} = {_short(value)} {p.unit} is outside [{p.lower}, {p.upper}]")
    return min(max(number, p.lower), p.upper)


BOUND_ROUNDING = 1e-6
"""A value this far (of its range) outside a bound is the float32 rounding of the bound itself
(`to_physical` of the box's edge), and is read as the bound."""
NORMALIZED_TOLERANCE = 1e-4
"""How far a file's `normalized` may be from its values' (float32 rounding is about 1e-7)."""


def _number(value: object) -> float | None:
    """A JSON number as a float (an integer beyond float range is inf); None for anything else."""
    if not isinstance(value, int | float) or isinstance(value, bool):
        return None
    try:
        return float(value)
    except OverflowError:
        return math.inf


def _check_normalized(listed: object, physical: np.ndarray, where: str, sp: Space) -> None:
    """A file's `normalized` vector must be its values' (a hand-edited value left it behind)."""
    numbers = [_number(v) for v in listed] if isinstance(listed, list) else []
    if len(numbers) != sp.dim or any(v is None or not math.isfinite(v) for v in numbers):
        raise ParamsError(f"{where}: 'normalized' must be a list of {sp.dim} finite numbers")
    expected = np.asarray(sp.to_normalized(physical), dtype=float)
    for p, v, e in zip(sp.parameters, numbers, expected, strict=True):
        if abs(v - e) > NORMALIZED_TOLERANCE:
            raise ParamsError(
                f"{where}: {p.name!r}: 'normalized' lists {v:.6g} but its value gives {e:.6g}; "
                "make them agree or remove 'normalized'"
            )
