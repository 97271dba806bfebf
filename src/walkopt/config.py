"""Run configuration: YAML -> validated, frozen `Config` (pydantic v2); no jax import here.

Every key is optional and has the default listed in `docs/configuration.md`, but a config file
must hold at least one. `load_config` raises `ConfigError` with one line naming the file and the
problem (empty file, unknown key by dotted path, wrong type, out of bounds), so the command line can
report bad input without a traceback. Relative paths in a config file (`ga.start` when it names a
parameter file, `output.dir`) are read from the config file's folder.
"""

from __future__ import annotations

import hashlib
import json
import re
import reprlib
from pathlib import Path
from typing import Annotated, Any, Literal, get_args

import yaml
from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from walkopt import files, yaml12
from walkopt.model import declared
from walkopt.model.vocab import (
    DEFAULT_DT,
    DEFAULT_HEIGHT,
    DEFAULT_KNEE_STOP_DEG,
    DEFAULT_MASS,
    DEFAULT_STOP_STIFFNESS,
    HIP_CONTROLLERS,
    MAX_DT,
    MIN_DT,
)


def _list_as_tuple(value: Any) -> Any:
    """Accept a YAML list where the frozen config holds a tuple (strict mode takes no list)."""
    return tuple(value) if isinstance(value, list) else value


GAAlgorithm = Literal["SimpleGA", "MR15_GA", "SAMR_GA", "GESMR_GA"]
ESAlgorithm = Literal["CMA_ES", "Sep_CMA_ES", "SNES", "PGPE"]
GA_ALGORITHMS: tuple[str, ...] = get_args(GAAlgorithm)
ES_ALGORITHMS: tuple[str, ...] = get_args(ESAlgorithm)
"""Distribution-based evosax strategies: allowed in the stages after the first (a GA)."""


class ConfigError(ValueError):
    """A configuration that cannot be used; the message is one line."""


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


class Subject(_Section):
    """The simulated person (the paper's subject: 1.87 m, 81.9 kg)."""

    height_m: float = Field(DEFAULT_HEIGHT, ge=1.0, le=2.5)
    mass_kg: float = Field(DEFAULT_MASS, ge=20.0, le=200.0)


class Simulation(_Section):
    """Rollout settings."""

    timestep_s: float = Field(DEFAULT_DT, ge=MIN_DT, le=MAX_DT)
    """At most 1 ms, the largest step at which most shipped walkers keep their gait (docs/model.md,
    integration: coarse steps for the search's early stages); at least 10 us, 2 million steps for a
    20 s rollout."""
    gait_cycles: int = Field(10, ge=1, le=100)
    time_limit_s: float = Field(20.0, gt=0.0, le=600.0)
    hip_switch_event: Literal["max_knee_extension", "heel_strike"] = "max_knee_extension"
    chunk_s: float = Field(0.5, gt=0.0, le=600.0)
    start_speed_factors: Annotated[tuple[float, ...], BeforeValidator(_list_as_tuple)] = Field(
        (1.0,), min_length=1, max_length=16
    )
    """Each candidate is rolled out from the start state with its velocities scaled by each factor;
    its cost is the worst of them (robustness to the start; [1.0] is the paper's single run)."""
    knee_stop_deg: float = Field(DEFAULT_KNEE_STOP_DEG, ge=0.0, le=10.0)
    """The knee's hyperextension stop, deg of flexion: Geyer & Herr 2010's 5 by default; the bounds
    span the literature's, from 0 (full extension, OpenSim's gait models) to 10 (the lower end of
    the human's midstance flexion peak), their ends a hand choice."""
    stop_stiffness_nm_per_deg: float = Field(DEFAULT_STOP_STIFFNESS, ge=0.3, le=400.0)
    """Every joint stop's stiffness, N*m/deg: 40 by default (docs/model.md, joint limits), from
    Geyer & Herr 2010's 0.3 to 400."""

    @field_validator("start_speed_factors")
    @classmethod
    def _factors_in_range(cls, v: tuple[float, ...]) -> tuple[float, ...]:
        if not all(0.5 <= f <= 1.5 for f in v):
            raise ValueError("every start speed factor must be in [0.5, 1.5]")
        return v


class Control(_Section):
    """The controllers' choices: `hip` picks the hip muscles' control law (docs/model.md, control):
    `paper`, the paper's PD laws (eq. 4-5, 19 parameters), or `reflex`, stance balance gated by
    leg load and swing reflexes after Geyer & Herr 2010 (20 parameters, no default set)."""

    hip: Literal[HIP_CONTROLLERS] = "paper"  # type: ignore[valid-type]


class GA(_Section):
    """Evolution (evosax) settings; the box is the normalized [0, 1]^dim."""

    algorithm: Literal[GA_ALGORITHMS + ES_ALGORITHMS] = "GESMR_GA"  # type: ignore[valid-type]
    """A GA; a later stage may also name a distribution-based strategy (`ES_ALGORITHMS`), whose
    initial std is `mutation_std` and whose other settings are evosax's defaults."""
    population: int = Field(256, ge=4, le=1_000_000)
    generations: int = Field(50, ge=1, le=1_000_000)
    mutation_std: float = Field(0.05, gt=0.0, le=1.0)
    start: str = "literature"
    """The initial population's center: `literature`, `default` (the walking set) or a parameter
    file (`best_params.json` of an earlier run; in a config file, relative to its folder)."""
    init_std: float = Field(0.1, ge=0.0, le=1.0)
    starts: int = Field(1, ge=1, le=1000)
    """A stage after the first starts around the previous stage's best `starts` points (the
    initial population's members in turn around each, the points themselves first): several cells
    of a discovery stage's archive."""
    elite_ratio: float = Field(0.25, gt=0.0, lt=1.0)
    seed: int = Field(0, ge=0, lt=2**32)  # jax.random.key takes a uint32

    @field_validator("start")
    @classmethod
    def _start_known(cls, v: str) -> str:
        if v in ("literature", "default"):
            return v
        if not v.endswith(".json"):
            raise ValueError(
                f"ga.start: must be 'literature', 'default' or a parameter file (.json), got {v!r}"
            )
        return v  # read when the search starts: a run's config.yaml loads anywhere


class Cost(_Section):
    """The cost (paper eq. 6-8); `speed_range_m_s` adds `speed_weight` per m/s of mean walking
    speed outside the range to c_mt, `step_length_range_m` adds `step_length_weight` per m of mean
    step length outside it, `knee_stop_share_range` adds `knee_stop_share_weight` per unit of the
    knee stop's share of the stance knee moment impulse outside it (see
    `walkopt.model.cost.Bands`); null is the paper's cost.
    `half_timestep` scores each candidate by the worse of its cost at the time step and at half of
    it (nominal start), so the search sees whether its gait exists at both."""

    speed_range_m_s: Annotated[tuple[float, float], BeforeValidator(_list_as_tuple)] | None = None
    speed_weight: float = Field(1.0, ge=0.0, le=1000.0)
    step_length_range_m: Annotated[tuple[float, float], BeforeValidator(_list_as_tuple)] | None = (
        None
    )
    step_length_weight: float = Field(1.0, ge=0.0, le=1000.0)
    knee_stop_share_range: (
        Annotated[tuple[float, float], BeforeValidator(_list_as_tuple)] | None
    ) = None
    knee_stop_share_weight: float = Field(1.0, ge=0.0, le=1000.0)
    half_timestep: bool = False

    @field_validator("speed_range_m_s", "step_length_range_m", "knee_stop_share_range")
    @classmethod
    def _range_ordered(
        cls, v: tuple[float, float] | None, info: ValidationInfo
    ) -> tuple[float, float] | None:
        top = {"speed_range_m_s": 5.0, "step_length_range_m": 2.0, "knee_stop_share_range": 1.0}[
            info.field_name
        ]
        if v is not None and not 0.0 <= v[0] < v[1] <= top:
            raise ValueError(
                f"cost.{info.field_name}: must be [low, high] with 0 <= low < high <= {top:g}, "
                f"got {list(v)}"
            )
        return v


class Refine(_Section):
    """Gradient refinement (optax) of the best GA candidates.

    adam / lbfgs follow `jax.grad` of the rollout's cost; smoothed follows, with Adam, the gradient
    of the cost averaged over Gaussian perturbations (std `smoothing_std` in the normalized box),
    estimated from `samples` antithetic pairs of rollouts; alpha blends that estimate with the
    mean of `jax.grad` at the perturbed points (Suh et al. 2022; see `walkopt.opt.refine`).
    """

    method: Literal["adam", "lbfgs", "smoothed", "alpha", "none"] = "smoothed"
    iterations: int = Field(12, ge=0, le=100_000)
    top_k: int = Field(1, ge=1, le=1000)
    learning_rate: float = Field(0.02, gt=0.0, le=100.0)
    max_grad_norm: float = Field(1.0, gt=0.0)
    smoothing_std: float = Field(0.01, gt=0.0, le=0.5)
    samples: int = Field(16, ge=1, le=4096)
    seed: int = Field(0, ge=0, lt=2**32)  # jax.random.key takes a uint32
    window_s: float = Field(0.0, ge=0.0, le=1000.0)
    """Truncated gradient (adam, lbfgs, alpha): the state's derivative is cut every `window_s` of
    simulated time (s; 0 = the whole rollout), see `walkopt.model.sim.run`."""
    event_timing: bool = False
    """The pathwise gradients (adam, lbfgs, alpha) also see how the parameters move the gait
    events in time (`walkopt.model.timing`); the rollouts are unchanged."""


WALKING_DESCRIPTORS = (
    "speed_m_s",
    "step_length_m",
    "knee_stop_share",
    "knee_peak_pct",
    "knee_peak_deg",
    "hip_swing_peak_deg",
    "thigh_swing_peak_deg",
)
"""A rollout's distance over its time and over its steps, its stance knee's stop share, when its
stance knee flexion peaks and how far, its swing hip flexion peak and its swing thigh's peak from
the vertical: defined for fallers too."""
TEST_DESCRIPTORS = ("coordinate_0", "coordinate_1")
PARAMETER_NAMES = tuple(p.name for p in declared.DECLARED)


def _descriptor(name: str) -> str:
    """A descriptor name: a gait measure, a parameter of the walking model, or a coordinate."""
    if name not in (*WALKING_DESCRIPTORS, *PARAMETER_NAMES, *TEST_DESCRIPTORS):
        raise ValueError(
            f"must be a gait measure ({', '.join(WALKING_DESCRIPTORS)}), a parameter name (e.g. "
            f"k_kex) or {' or '.join(TEST_DESCRIPTORS)}, got {_short(name)}"
        )
    return name


Descriptor = Annotated[str, AfterValidator(_descriptor)]


class Discovery(_Section):
    """The discovery stage (`walkopt.opt.discovery`): MAP-Elites over a grid of two gait
    descriptors, from a population around the start; each generation mutates archive members."""

    descriptors: Annotated[tuple[Descriptor, Descriptor], BeforeValidator(_list_as_tuple)] = (
        "speed_m_s",
        "step_length_m",
    )
    """`speed_m_s` (distance / time) and `step_length_m` (distance / steps) of the scored
    rollout; `knee_stop_share`, the hyperextension stop's share of its stance knee's absolute
    moment impulse, stop / (stop + knee units), 0 without either (`model.cost.knee_stop_share`);
    `knee_peak_pct`, when the stance knee flexion peaks, % of the gait cycle after heel strike
    within its first 40 %, the mean over the cycles of both legs but each leg's first (0
    without one; `model.cost.knee_peak_pct`); `knee_peak_deg`, that peak's flexion (deg), the
    same mean; `hip_swing_peak_deg`, the swing hip flexion peak (deg, after 60 % of the cycle),
    the same mean (`model.cost.hip_swing_peak_deg`); `thigh_swing_peak_deg`, the swing thigh's
    peak from the vertical in that window (deg, the hip less the HAT's pitch), the same mean; a
    parameter's name (`model.declared`, of `control.hip`'s controller), its physical value;
    `coordinate_0`, `coordinate_1` (the first two of the normalized box) for the test problems."""
    lower: Annotated[tuple[float, float], BeforeValidator(_list_as_tuple)] = (0.2, 0.2)
    upper: Annotated[tuple[float, float], BeforeValidator(_list_as_tuple)] = (1.8, 1.0)
    bins: Annotated[tuple[int, int], BeforeValidator(_list_as_tuple)] = (16, 16)
    batch: int = Field(1024, ge=4, le=1_000_000)
    """Candidates per generation (and in the initial population)."""
    generations: int = Field(10, ge=1, le=1_000_000)
    init_std: float = Field(0.1, ge=0.0, le=1.0)
    """Std of the initial population around the start in the normalized box (the start is
    member 0)."""
    iso_std: float = Field(0.02, ge=0.0, le=1.0)
    line_std: float = Field(0.2, ge=0.0, le=10.0)
    """Iso+LineDD mutation: x_i + N(0, iso_std) + N(0, line_std) (x_j - x_i)."""
    walker_share: float = Field(0.0, ge=0.0, le=1.0)
    """The share of each generation's parents drawn among the walkers' cells (the rest among all
    cells): where walkers are few, as in a map at 10 gait cycles from one at 3, the map grows
    from them."""
    starts: int = Field(1, ge=1, le=1_000_000)
    """A stage after the first starts around the previous stage's best `starts` points (another
    map's cheapest cells): they are its initial population's first members, re-scored."""
    seed: int = Field(0, ge=0, lt=2**32)

    @model_validator(mode="after")
    def _grid(self) -> Discovery:
        if self.descriptors[0] == self.descriptors[1]:
            raise ValueError(f"discovery.descriptors: must differ, got {list(self.descriptors)}")
        for i, (lo, hi, n) in enumerate(zip(self.lower, self.upper, self.bins, strict=True)):
            if not lo < hi:
                raise ValueError(
                    f"discovery.lower: must be below discovery.upper, got {lo} >= {hi} for "
                    f"{self.descriptors[i]}"
                )
            if not 1 <= n <= 1000:
                raise ValueError(f"discovery.bins: each must be in 1..1000, got {n}")
        return self


class Pick(_Section):
    """The final pick (`walkopt.opt.pick`): up to `candidates` of the best results of the last GA
    stage and the refinement are re-run alone, cheapest first; the first that walks (and, with
    `half_timestep`, keeps its gait at half the time step) is the result."""

    candidates: int = Field(8, ge=1, le=1000)
    half_timestep: bool = True
    """Re-run each walker at dt / 2 (`walkopt.walking.half_step`); a walker whose gait changes by
    more than `half_timestep_tolerance` is passed over while another candidate may still pass."""
    half_timestep_tolerance: float = Field(0.02, gt=0.0, le=1.0)
    restarts: int = Field(0, ge=0, le=4)
    """When no candidate passes, run the last GA stage again at half the time step (restart N at
    dt / 2^N, named <stage>_rN), around the same start and with the same key, each followed by its
    own pick (checked at half its time step), up to this many times; the first walker that passes
    is the result."""


class Output(_Section):
    """Results folder."""

    dir: str = Field("runs/default", min_length=1)
    """In a config file, relative to its folder; the default, relative to the working folder."""
    overwrite: bool = False


class Devices(_Section):
    """Host devices: 0 = one per CPU core, N > 0 = N host CPU devices."""

    count: int = Field(0, ge=0, le=1024)


STAGE_SECTIONS = ("simulation", "cost", "ga", "discovery")  # what a stage may change
_LATER_KEYS = {  # settings added after runs were fingerprinted: hashed only off their defaults
    "simulation": ("knee_stop_deg", "stop_stiffness_nm_per_deg"),
    "cost": ("knee_stop_share_range", "knee_stop_share_weight"),
}
RESERVED_STAGE_NAMES = ("refine", "done")  # the refinement's and the checkpoint's own names
RESTART_SUFFIX = re.compile(r"_r[0-9]+$")  # the stages of restart N are named <stage>_rN
_STAGE = "stage"  # validation context of one stage's merged settings


class SearchStage(_Section):
    """One GA stage of a staged search: its name and what it changes of the top-level settings.

    Each of `simulation`, `cost` and `ga` is a partial section, merged key by key over the
    top-level one; the first stage starts where `ga.start` says, every later one around the
    previous stage's best point (so only the first may set `ga.start`).
    """

    name: str = Field(pattern=r"^[a-z][a-z0-9_]*$", max_length=32)
    kind: Literal["ga", "discovery"] = "ga"
    """`ga`: an evosax GA (`ga`); `discovery`: MAP-Elites (`discovery`)."""
    simulation: dict[str, Any] = {}
    cost: dict[str, Any] = {}
    ga: dict[str, Any] = {}
    discovery: dict[str, Any] = {}


class Config(_Section):
    """The whole run configuration."""

    problem: Literal["walking", "sphere", "rastrigin"] = "walking"
    subject: Subject = Subject()
    simulation: Simulation = Simulation()
    control: Control = Control()
    cost: Cost = Cost()
    ga: GA = GA()
    stages: Annotated[tuple[SearchStage, ...], BeforeValidator(_list_as_tuple)] = Field(
        (), max_length=16
    )
    """Empty: one GA stage with the top-level settings; else these GA stages in order."""
    discovery: Discovery = Discovery()
    refine: Refine = Refine()
    pick: Pick = Pick()
    output: Output = Output()
    devices: Devices = Devices()

    @model_validator(mode="after")
    def _consistent(self, info: ValidationInfo) -> Config:
        if info.context == _STAGE:  # a stage's settings: checked as part of the whole config
            return self
        stages = self.stage_configs()
        first = stages[0][1].ga.algorithm
        if first in ES_ALGORITHMS:
            where = "stages.0.ga.algorithm" if self.stages else "ga.algorithm"
            raise ValueError(
                f"{where}: the first stage must be a GA ({', '.join(GA_ALGORITHMS)}), got {first!r}"
            )
        names = [s.name for s in self.stages]
        for i, name in enumerate(names):
            if RESTART_SUFFIX.search(name):
                raise ValueError(
                    f"stages.{i}.name: {name!r} is reserved: restarts name their stages "
                    "<stage>_r1, <stage>_r2, ..."
                )
            if name in RESERVED_STAGE_NAMES or name in names[:i]:
                why = "is reserved" if name in RESERVED_STAGE_NAMES else "is used twice"
                raise ValueError(f"stages.{i}.name: {name!r} {why}")
            if i and "start" in self.stages[i].ga:
                raise ValueError(
                    f"stages.{i}.ga.start: only the first stage takes a start; later stages "
                    "start from the previous stage's result"
                )
        for i, (_, c) in enumerate(stages):
            fits = set(self.descriptors_of_problem())
            if self.stage_kind(i) == "discovery" and not set(c.discovery.descriptors) <= fits:
                where = f"stages.{i}.discovery.descriptors" if self.stages else "descriptors"
                raise ValueError(
                    f"{where}: {list(c.discovery.descriptors)} do not describe the "
                    f"{self.problem} problem (walking: {', '.join(WALKING_DESCRIPTORS)} or a "
                    f"parameter of control.hip {self.control.hip}; test problems: "
                    f"{', '.join(TEST_DESCRIPTORS)})"
                )
        if self.control.hip != "paper" and stages[0][1].ga.start == "default":
            raise ValueError(
                f"ga.start: 'default' is the paper controller's walking set; control.hip: "
                f"{self.control.hip} has none (start from 'literature' or a parameter file)"
            )
        last = stages[-1][1]  # = self.last_stage(), without merging the stages again
        if self.refine.top_k > last.ga.population:
            raise ValueError(
                f"refine.top_k: must be <= ga.population of the last stage "
                f"({last.ga.population}), got {self.refine.top_k}"
            )
        return self

    def descriptors_of_problem(self) -> tuple[str, ...]:
        """The descriptors a discovery stage of this problem takes: the walking problem's gait
        measures and its hip controller's parameters (physical units), or a test problem's
        coordinates."""
        if self.problem != "walking":
            return TEST_DESCRIPTORS
        return (*WALKING_DESCRIPTORS, *declared.names(self.control.hip))

    def stage_kind(self, i: int) -> str:
        """`ga` or `discovery`: the kind of GA stage i (`ga` when there are no stages)."""
        return self.stages[i].kind if self.stages else "ga"

    def last_stage(self) -> Config:
        """The settings of the last GA stage: those the search's result was scored and picked
        with (the config itself when it has no stages)."""
        return self.stage_configs()[-1][1]

    def stage_configs(self) -> tuple[tuple[str, Config], ...]:
        """(name, settings) of each GA stage: the top-level config with the stage's sections merged
        in and no stages of its own; one stage named `ga` when `stages` is empty."""
        if not self.stages:
            return (("ga", self),)
        out = []
        for i, stage in enumerate(self.stages):
            doc = self.model_dump(exclude={"stages"})
            for section in STAGE_SECTIONS:
                doc[section] = {**doc[section], **getattr(stage, section)}
            try:
                cfg = Config.model_validate(doc, context=_STAGE)
            except ValidationError as e:
                raise ValueError(f"stages.{i}.{_message(e.errors()[0])}") from None
            out.append((stage.name, cfg))
        return tuple(out)

    def to_yaml(self) -> str:
        """The resolved configuration as YAML (every key, defaults filled in)."""
        return yaml.safe_dump(self.model_dump(), sort_keys=False)

    def start(self) -> str:
        """Where the first stage starts: a named parameter set or a parameter file."""
        return self.stage_configs()[0][1].ga.start

    def with_start(self, start: str) -> Config:
        """This config started from `start` (a named set or a .json file), in every stage."""
        update: dict[str, Any] = {"ga": self.ga.model_copy(update={"start": start})}
        if self.stages and "start" in self.stages[0].ga:
            first = self.stages[0]
            ga = {**first.ga, "start": start}
            update["stages"] = (first.model_copy(update={"ga": ga}), *self.stages[1:])
        return self.model_copy(update=update)

    def with_seed(self, seed: int) -> Config:
        """This config with every random seed set to `seed`: the GA's, the discovery's and the
        refinement's, top-level and in every stage that sets its own."""

        def reseeded(stage: SearchStage) -> SearchStage:
            update = {k: {**getattr(stage, k), "seed": seed} for k in ("ga", "discovery")}
            return stage.model_copy(
                update={k: v for k, v in update.items() if "seed" in getattr(stage, k)}
            )

        return self.model_copy(
            update={
                "ga": self.ga.model_copy(update={"seed": seed}),
                "discovery": self.discovery.model_copy(update={"seed": seed}),
                "refine": self.refine.model_copy(update={"seed": seed}),
                "stages": tuple(reseeded(s) for s in self.stages),
            }
        )

    def half_timestep(self, halvings: int = 1) -> Config:
        """This config with its time step halved (`halvings` times)."""
        dt = self.simulation.timestep_s / 2**halvings
        return self.model_copy(
            update={"simulation": self.simulation.model_copy(update={"timestep_s": dt})}
        )

    def fingerprint(self) -> str:
        """Hash of everything that determines the results: all but `output`, and the content of
        the parameter file the search starts from (None when it cannot be read). Settings added
        after runs were fingerprinted (`control`, the joint stops, the knee-stop band) are hashed
        only off their defaults, so those runs keep their fingerprints."""
        doc = self.model_dump(exclude={"output"})
        if self.control == Control():  # the fingerprints of runs from before `control` existed
            del doc["control"]
        for section, keys in _LATER_KEYS.items():  # likewise: those of runs from before these keys
            fields = type(getattr(self, section)).model_fields
            for key in (k for k in keys if doc[section][k] == fields[k].default):
                del doc[section][key]
        start = self.start()
        if start.endswith(".json"):
            try:
                doc["start_sha256"] = hashlib.sha256(Path(start).read_bytes()).hexdigest()
            except OSError:
                doc["start_sha256"] = None
        return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]


_REPR = reprlib.Repr()  # bounded: a value of a million items is cut, not printed
_REPR.maxlevel, _REPR.maxlist, _REPR.maxdict, _REPR.maxstring = 2, 4, 4, 40


def _short(value: Any) -> str:
    """A value on one line, cut short (bounded work whatever its size)."""
    return files.short(_REPR.repr(value), 60)


_EXPECTED = {
    "float_type": "a number",
    "int_type": "an integer",
    "bool_type": "true or false",
    "string_type": "a string",
    "model_type": "a mapping",
    "dict_type": "a mapping",
    "tuple_type": "a list",
}
_KEYED = re.compile(r"^[\w.]+: ")  # a message that already names its key


def _message(error: dict) -> str:
    """One pydantic error -> 'dotted.path: what is wrong'."""
    path = ".".join(str(p) for p in error["loc"])
    kind = error["type"]
    if kind == "extra_forbidden":
        return f"{path}: unknown key"
    if kind == "value_error":
        text = str(error["ctx"]["error"])
        return text if not path or _KEYED.match(text) else f"{path}: {text}"
    if kind in _EXPECTED:
        return f"{path}: expected {_EXPECTED[kind]}, got {_short(error['input'])}"
    if kind == "literal_error":
        return f"{path}: must be {error['ctx']['expected']}, got {_short(error['input'])}"
    ctx = error.get("ctx") or {}
    bounds = {"gt": ">", "ge": ">=", "lt": "<", "le": "<="}
    for key, sign in bounds.items():
        if key in ctx:
            return f"{path}: must be {sign} {ctx[key]}, got {_short(error['input'])}"
    return f"{path}: {error['msg']}, got {_short(error['input'])}"


def parse_config(doc: Any, source: str = "config", folder: str | Path | None = None) -> Config:
    """A parsed YAML document -> Config; raises ConfigError (one line, prefixed with `source`).

    With `folder`, the relative paths the document gives (`ga.start` when it is a parameter file,
    `output.dir`) are made absolute from that folder; without it they stay as given.
    """
    if doc is None:
        doc = {}
    if not isinstance(doc, dict):
        raise ConfigError(
            f"{source}: expected a mapping at the top level, got {type(doc).__name__}"
        )
    try:
        cfg = Config.model_validate(doc)
    except ValidationError as e:
        raise ConfigError(f"{source}: {_message(e.errors()[0])}") from None
    return cfg if folder is None else _paths_from(cfg, Path(folder))


def resolve_path(text: str, folder: str | Path = ".") -> str:
    """A path as a user means it: `~` expanded, a relative path read from `folder`, absolute."""
    return str((Path(folder) / Path(text).expanduser()).resolve())


def _paths_from(cfg: Config, folder: Path) -> Config:
    """`cfg` with the paths it was given (not its defaults) absolute, read from `folder`."""
    update: dict[str, Any] = {}
    if "start" in cfg.ga.model_fields_set and cfg.ga.start.endswith(".json"):
        start = resolve_path(cfg.ga.start, folder)
        update["ga"] = cfg.ga.model_copy(update={"start": start})
    if cfg.stages and str(cfg.stages[0].ga.get("start", "")).endswith(".json"):
        first = cfg.stages[0]
        ga = {**first.ga, "start": resolve_path(first.ga["start"], folder)}
        update["stages"] = (first.model_copy(update={"ga": ga}), *cfg.stages[1:])
    if "dir" in cfg.output.model_fields_set:
        out = resolve_path(cfg.output.dir, folder)
        update["output"] = cfg.output.model_copy(update={"dir": out})
    return cfg.model_copy(update=update)


def load_config(path: str | Path) -> Config:
    """Read and validate a YAML config file; raises ConfigError with a one-line message.

    The file's relative paths are read from its folder (see `parse_config`); an empty file (or one
    holding only comments or null) is an error.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"config file {path} not found") from None
    except UnicodeDecodeError:
        raise ConfigError(f"config file {path} is not UTF-8 text") from None
    except OSError as e:
        raise ConfigError(f"cannot read config file {path}: {e.strerror}") from None
    try:
        doc = yaml12.load(text)
    except yaml12.YAMLError as e:
        raise ConfigError(f"config file {path} is not valid YAML: {e}") from None
    if doc is None:
        raise ConfigError(f"config file {path} is empty")
    return parse_config(doc, str(path), path.parent)
