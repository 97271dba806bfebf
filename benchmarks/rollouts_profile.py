"""Per-stage profile of the rollout: each stage's time per step from XLA's own profile."""

from __future__ import annotations

import json
import re
import tempfile
from typing import Any

from rollouts_timing import compile_timed, median_time

PARTS = ("mjx", "solve", "fibre")  # named scopes inside the stages (model.dynamics, sim.actuate)
CONTAINER = re.compile(r"(while|conditional|call)\b")  # operations that run others (not counted)


def bench_stages(s: Any, p: Any, population: int, n_steps: int, repeats: int) -> dict[str, Any]:
    """Time per step of each stage from XLA's own profile of the rollout.

    The rollout of `n_steps` is timed plainly (median of `repeats`), then run once under
    `jax.profiler`; every executed XLA operation is attributed to the stage (and the part: `mjx`,
    `solve`, `fibre`) whose `jax.named_scope` its HLO metadata names (`attribute`). Above the
    largest CPU batch the profile is of one batch (`batch`). HLO ops: instructions of one step's
    optimized HLO, fusions' insides too.
    """
    import glob
    import gzip

    import jax
    import jax.numpy as jnp
    import numpy as np

    from walkopt.model import muscle, params, sim, start
    from walkopt.opt.sharding import population_sharding
    from walkopt.walking.batch import max_batch

    size = max_batch(population)
    batch = jnp.asarray(np.tile(np.asarray(p, np.float32), (size, 1)))
    sharding = population_sharding(size)
    if sharding is not None:
        batch = jax.device_put(batch, sharding)
    fn = jax.vmap(lambda q: sim.rollout(s, params.Params.from_vector(q), n_steps).data.qpos)
    compiled, _, _ = compile_timed(fn, batch)
    step_s = median_time(lambda: compiled(batch), repeats) / n_steps
    with tempfile.TemporaryDirectory() as folder:
        jax.profiler.start_trace(folder, create_perfetto_trace=True)
        jax.block_until_ready(compiled(batch))
        jax.profiler.stop_trace()
        (trace,) = glob.glob(f"{folder}/**/perfetto_trace.json.gz", recursive=True)
        with gzip.open(trace) as f:
            events = json.load(f)["traceEvents"]
    durations = [(e["name"], e["dur"]) for e in events if e.get("ph") == "X" and "dur" in e]
    devices = 1 if sharding is None else len(sharding.device_set)
    names = [stage.__name__ for stage in sim.STAGES]
    out = attribute(durations, hlo_scopes(compiled.as_text(), names), names, n_steps, devices,
                    step_s * 1e6)  # fmt: skip
    states = jax.jit(jax.vmap(lambda q: start.init(s, params.Params.from_vector(q))))(batch)

    def one_step(st: Any, q: Any) -> Any:
        pq = params.Params.from_vector(q)
        return sim.step(s, st, pq, muscle.mtu_constants(pq))[0]

    one_step = jax.vmap(one_step)
    return {
        "population": population,
        "batch": size,
        "n_steps": n_steps,
        "step_us": step_s * 1e6,
        "walker_step_us": step_s * 1e6 / size,
        **out,
        "hlo_ops_per_step": _hlo_ops(jax.jit(one_step), states, batch),
    }


def hlo_scopes(hlo: str, names: list[str]) -> dict[str, tuple[str, str]]:
    """Instruction name -> (stage, part) named in its `op_name` metadata ("" where none), from an
    optimized HLO module's text."""
    scopes = {}
    for line in hlo.splitlines():
        head = re.match(r"\s*(?:ROOT )?%?([\w.\-]+) = ", line)
        if head is None:
            continue
        op = re.search(r'op_name="([^"]*)"', line)
        path = op.group(1).split("/") if op else []
        scopes[head.group(1)] = (
            next((c for c in path if c in names), ""),
            next((c for c in path if c in PARTS), ""),
        )
    return scopes


def attribute(
    durations: list[tuple[str, float]],
    scopes: dict[str, tuple[str, str]],
    names: list[str],
    n_steps: int,
    devices: int,
    step_us: float,
) -> dict[str, Any]:
    """Per-stage and per-part µs per step from the profiled operations' durations (µs).

    Only the compiled module's operations count, not the loops that run them. The profiler adds
    its own cost to every operation: the difference between the profiled device time and the
    plain run's (devices x step_us per step) is taken out evenly per operation, and the rest is
    scaled to the plain step time, so the stages add up to `step_us`. "other": operations of the
    loop outside any stage (copies of the carry, the counter).
    """
    keys = [*names, "other"]
    spent, count = dict.fromkeys(keys, 0.0), dict.fromkeys(keys, 0)
    part_time = dict.fromkeys(PARTS, 0.0)
    part_count = dict.fromkeys(PARTS, 0)
    for name, dur in durations:
        if name not in scopes or CONTAINER.match(name):
            continue
        stage, part = scopes[name]
        stage = stage or "other"
        spent[stage] += dur
        count[stage] += 1
        if part:
            part_time[part] += dur
            part_count[part] += 1
    operations = sum(count.values())
    profiled = sum(spent.values())
    overhead = max(profiled - devices * step_us * n_steps, 0.0) / max(operations, 1)
    corrected = {k: max(spent[k] - overhead * count[k], 0.0) for k in keys}
    scale = step_us / max(sum(corrected.values()), 1e-30)
    return {
        "stage_us": {k: v * scale for k, v in corrected.items()},
        "part_us": {k: max(part_time[k] - overhead * part_count[k], 0.0) * scale for k in PARTS},
        "operations_per_step": {k: count[k] / n_steps for k in keys},
        "profiled_step_us": profiled / devices / n_steps,
        "profiler_overhead_us_per_operation": overhead,
    }


def _hlo_ops(fn: Any, *example: Any) -> int:
    """Instructions in the optimized HLO of fn at `example` (all computations)."""
    text = fn.lower(*example).compile().as_text()
    return sum(
        1 for line in text.splitlines() if " = " in line and not line.lstrip().startswith("ROOT")
    )
