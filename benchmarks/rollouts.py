"""Rollouts per second of the full walking model (JAX/MJX) against native MuJoCo C.

    python benchmarks/rollouts.py                  # populations 1..4096 (CPU), 14 s rollouts
    python benchmarks/rollouts.py --quick          # populations 1..4096, 1 s rollouts
    python benchmarks/rollouts.py --json bench.json --populations 256 --seconds 14 --repeats 3
    python benchmarks/rollouts.py --json bench.json  # on a GPU machine: populations 1..16384

Every figure is the median of --repeats runs after compilation; compile time is reported apart.
- Full model: `jax.jit(jax.vmap(sim.rollout))` of --seconds simulated time (14 s ~ 10 gait cycles
  at the paper's 1.43 s stride; 28000 steps at dt = 0.5 ms) for each population, the batch split
  over all devices when their number divides it. On CPU a population above 256 per device runs
  as consecutive batches of that size, as in the search (`batches`), and also in one call
  (`one_call_steps_per_s`). A walker that falls is frozen but still computed, so this is the
  cost of full-length rollouts; steps/s = P * n_steps / time.
- One device: the same sweep (--quick: the reference population only) in a subprocess started
  with --devices 1 (jax fixes the device count when it is imported); the speedup of all devices.
- Native MuJoCo C: `mujoco.rollout` (one thread per core) stepping the same MJCF for the same time
  step and number of steps, physics only (no controls, no applied forces), as many rollouts as the
  reference population (256, or the largest measured); the full model's steps/s over it.
- Early termination: one GA generation of random walkers around the literature set (many fall early)
  with `opt.walking.BatchRunner.run` compacting the survivors every chunk vs advancing the full batch.
- Gradient: `jax.grad` of one rollout's cost of transport (checkpointed steps) vs the forward run,
  and the same for a batch of 16 rollouts (vmapped, as the refinement's alpha method runs them).
- Per-stage profile (P = 1, 16, 256, 1024; --quick: 1 and 256): the time per step of each stage of
  `sim.step` (sense, ground, gait, actuate, integrate, account) and of its costly parts (the MJX
  rigid-body stages, the linear solve, the fibre step), from XLA's own profile of the rollout
  (`jax.profiler`, operations attributed by their named scopes); the operations executed per
  step and the instructions in the step's optimized HLO.
- Tail: one generation of each stage of the default job (`--tail-config`), chunk by chunk; the
  share of its wall time spent while fewer than 10 % of its rollouts are still going.
- Compile: the P = 256 rollout's trace + compile time in two fresh processes sharing a new
  persistent compilation cache (cold, then cached).
- Targets: each goal of the performance issue with its measured value and whether it is met.
Memory: the increase of the process's peak RSS during a measurement (0 when below an earlier peak)
and XLA's compiled temporary buffer size.

On CPU the devices are host devices (`--xla_force_host_platform_device_count`, one per core unless
--devices says otherwise or XLA_FLAGS already sets it); on GPU they are the visible GPUs, and the
one-device run sees only the first of them.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from walkopt.search import set_device_flags

POPULATIONS_CPU = (1, 16, 64, 256, 1024, 4096)
POPULATIONS_GPU = (1, 16, 64, 256, 1024, 4096, 16384)
POPULATIONS_QUICK = (1, 16, 64, 256, 1024, 4096)
PROFILE_POPULATIONS, PROFILE_POPULATIONS_QUICK = (1, 16, 256, 1024), (1, 256)
PROFILE_STEPS = 500
REFERENCE_POPULATION = 256  # population of the native C comparison and the headline ratio
SECONDS, SECONDS_QUICK = 14.0, 1.0
REPEATS, REPEATS_QUICK = 3, 2
EARLY_POPULATION = 256
GRADIENT_BATCH = 16  # rollouts of the batched gradient measurement (refine.samples' default)
EARLY_SPREAD = 0.1  # std of the normalized random walkers around the literature set
SEED = 0
TAIL_CONFIG = "configs/default.yaml"
TAIL_LIVE = 0.1  # "the tail": the part of a generation when fewer than this share is still going
TARGETS = {  # the performance goals: value key -> (goal, "min" = at least / "max" = at most)
    "rollouts_per_s_14s_P256": (30.0, "min"),
    "full_to_c_ratio": (0.5, "min"),
    "gradient_to_forward": (5.0, "max"),
    "compile_cold_s": (60.0, "max"),
    "compile_cached_s": (10.0, "max"),
    "gpu_steps_per_s": (1.0e6, "min"),
}
ONLY_SWEEP = [  # flags of a subprocess that measures the population sweep alone
    "--no-device-sweep",
    "--skip-native",
    "--skip-early",
    "--skip-grad",
    "--skip-profile",
    "--skip-compile",
    "--skip-tail",
]
DEVICE_FLAG = re.compile(r"--xla_force_host_platform_device_count=\S+")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add = parser.add_argument
    add("--quick", action="store_true", help="populations 1-256, 1 s, 2 repeats")
    add("--json", metavar="PATH", help="also write the results as JSON")
    add("--populations", type=int, nargs="+", help="population sizes (default by backend)")
    add("--seconds", type=float, help=f"simulated time per rollout (default {SECONDS})")
    add("--repeats", type=int, help=f"timed runs per figure, median (default {REPEATS})")
    add("--devices", type=int, default=0, help="host CPU devices (default: one per core)")
    add("--params", metavar="FILE", help="physical parameter file (default: the literature set)")
    add("--early-population", type=int, default=EARLY_POPULATION, help="GA generation size")
    add("--no-device-sweep", action="store_true", help="skip the one-device subprocess")
    add("--skip-native", action="store_true", help="skip the native MuJoCo C baseline")
    add("--skip-early", action="store_true", help="skip the early-termination measurement")
    add("--skip-grad", action="store_true", help="skip the gradient measurement")
    add("--skip-profile", action="store_true", help="skip the per-stage profile")
    add("--profile-populations", type=int, nargs="+", help="populations of the per-stage profile")
    add("--skip-compile", action="store_true", help="skip the cold / cached compile measurement")
    add("--skip-tail", action="store_true", help="skip the default job's generation tail")
    add("--tail-config", default=TAIL_CONFIG, help="staged config of the tail measurement")
    add("--cache-dir", help="use jax's persistent compilation cache in this folder")
    return parser


def peak_rss_mib() -> float:
    """Peak resident memory of this process so far (MiB; Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def median_time(fn: Callable[[], Any], repeats: int) -> float:
    """Median wall time (s) of `repeats` calls of fn, waiting for the device results."""
    import jax

    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        jax.block_until_ready(fn())
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def compile_timed(fn: Callable, *example: Any) -> tuple[Any, float, int | None]:
    """(compiled fn, trace + compile seconds, XLA temp bytes or None) of jax.jit(fn) at `example`."""
    import jax

    start = time.perf_counter()
    compiled = jax.jit(fn).lower(*example).compile()
    seconds = time.perf_counter() - start
    stats = compiled.memory_analysis()
    stats = stats[0] if isinstance(stats, list | tuple) else stats
    return compiled, seconds, getattr(stats, "temp_size_in_bytes", None)


def bench_population(s: Any, p: Any, population: int, repeats: int) -> dict[str, Any]:
    """Full-length rollouts of a population of copies of p, split over the devices if they divide it.

    Run as the search runs it (consecutive batches of `max_batch` on CPU) and, if that takes more
    than one batch, also in one call (`one_call_*`)."""
    from walkopt.opt.walking import max_batch

    size = max_batch(population)
    batches = -(-population // size)
    rss0 = peak_rss_mib()
    run_s, compile_s, temp, sharded = _timed_call(s, p, size, batches, repeats)
    row = {
        "population": population,
        "batches": batches,
        "rollouts_per_s": population / run_s,
        "steps_per_s": population * s.cfg.n_steps / run_s,
        "compile_s": compile_s,
        "run_s": run_s,
        "sharded": sharded,
        "temp_bytes": temp,
        "peak_rss_delta_mib": peak_rss_mib() - rss0,
    }
    if batches > 1:
        one_s, one_compile_s, one_temp, _ = _timed_call(s, p, population, 1, repeats)
        row |= {
            "one_call_steps_per_s": population * s.cfg.n_steps / one_s,
            "one_call_compile_s": one_compile_s,
            "one_call_temp_bytes": one_temp,
        }
    return row


def _timed_call(
    s: Any, p: Any, size: int, calls: int, repeats: int
) -> tuple[float, float, int | None, bool]:
    """Median seconds of `calls` consecutive rollout calls of `size` copies of p; compile seconds,
    XLA temporaries and whether the batch is split over the devices."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    from walkopt.model import params, sim
    from walkopt.opt.sharding import population_sharding

    batch = jnp.asarray(np.tile(np.asarray(p, np.float32), (size, 1)))
    sharding = population_sharding(size)
    if sharding is not None:
        batch = jax.device_put(batch, sharding)
    compiled, compile_s, temp = compile_timed(
        jax.vmap(lambda q: sim.rollout(s, params.Params.from_vector(q), s.cfg.n_steps)), batch
    )
    run_s = median_time(lambda: [compiled(batch) for _ in range(calls)], repeats)
    return run_s, compile_s, temp, sharding is not None


def bench_native(s: Any, batch: int, repeats: int, chunk: int = 1000) -> dict[str, Any]:
    """Native MuJoCo C rollouts of the same model, start state, time step and number of steps."""
    import mujoco
    import numpy as np
    from mujoco import rollout

    m, n = s.mj, s.cfg.n_steps
    threads = os.cpu_count() or 1
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = s.q0, s.qd0
    mujoco.mj_forward(m, d)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    x0 = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, x0, spec)
    x0 = np.tile(x0, (batch, 1))
    datas = [mujoco.MjData(m) for _ in range(threads)]
    lengths = [chunk] * (n // chunk) + ([n % chunk] if n % chunk else [])
    buffers = {k: np.empty((batch, k, x0.shape[1])) for k in set(lengths)}
    rss0 = peak_rss_mib()
    with rollout.Rollout(nthread=threads) as pool:

        def run() -> np.ndarray:
            x = x0
            for k in lengths:  # chunks of steps keep the state output small
                pool.rollout(m, datas, x, nstep=k, state=buffers[k])
                x = buffers[k][:, -1]
            return x

        run_s = median_time(run, repeats)
    return {
        "batch": batch,
        "threads": threads,
        "steps_per_s": batch * n / run_s,
        "run_s": run_s,
        "peak_rss_delta_mib": peak_rss_mib() - rss0,
    }


def bench_early(s: Any, center: Any, population: int, repeats: int) -> dict[str, Any]:
    """GA generation time with and without compaction of the survivors (random walkers).

    Every run is a new population, as in a GA, so a cost that depends on how many walkers are
    still going after each chunk (a recompilation, say) shows in the timed runs too.
    """
    import numpy as np

    from walkopt.config import Config
    from walkopt.model import params
    from walkopt.opt.walking import BatchRunner

    rng = np.random.default_rng(SEED)

    def population_() -> np.ndarray:
        z = rng.standard_normal((population, params.DIM))
        return np.asarray(params.to_physical(np.clip(center + EARLY_SPREAD * z, 0.0, 1.0)), "f4")

    pops = [population_() for _ in range(repeats + 1)]
    chunk_s = float(Config().simulation.chunk_s)
    runner = BatchRunner(s, max(1, round(chunk_s / s.cfg.dt)))
    out: dict[str, Any] = {"population": population, "chunk_s": chunk_s}
    for name, compact in (("compact", True), ("no_compact", False)):
        start = time.perf_counter()
        _, m = runner.run(pops[0], compact=compact)  # compiles every batch size it meets
        out[f"{name}_first_s"] = time.perf_counter() - start
        timed = iter(pops[1:])
        out[f"{name}_s"] = median_time(
            lambda c=compact, it=timed: runner.run(next(it), c)[0], repeats
        )
    out["speedup"] = out["no_compact_s"] / out["compact_s"]
    out["fell_fraction"] = float(np.mean(m["fell"]))
    out["walked_fraction"] = float(np.mean(m["walked"]))
    fall = m["fall_time_s"][m["fell"]]
    out["median_fall_time_s"] = float(np.median(fall)) if fall.size else None
    # the runner advances whole chunks, so its horizon is the time limit rounded up to a chunk
    horizon = math.ceil(s.cfg.n_steps / runner.chunk_steps) * runner.chunk_steps * s.cfg.dt
    out["horizon_s"] = horizon
    out["mean_sim_time_s"] = float(np.mean(m["sim_time_s"]))
    out["simulated_fraction"] = out["mean_sim_time_s"] / horizon
    return out


def bench_gradient(s: Any, p: Any, repeats: int) -> dict[str, Any]:
    """jax.grad of one rollout's cost of transport against the forward rollout."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    from walkopt.model import cost, params, sim

    n = s.cfg.n_steps

    def transport_cost(q: jax.Array) -> jax.Array:
        m = sim.rollout(s, params.Params.from_vector(q), n, remat=True).metrics
        return cost.cost_of_transport(m.work_ce, s.cfg.mass, m.distance)

    q = jnp.asarray(p, jnp.float32)
    rss0 = peak_rss_mib()
    fwd, fwd_compile, fwd_temp = compile_timed(transport_cost, q)
    grad, grad_compile, grad_temp = compile_timed(jax.grad(transport_cost), q)
    fwd_s = median_time(lambda: fwd(q), repeats)
    grad_s = median_time(lambda: grad(q), repeats)
    # per rollout of a batch, as the refinement's alpha method differentiates its samples
    qs = jnp.tile(q, (GRADIENT_BATCH, 1))
    fwd_b = compile_timed(jax.vmap(transport_cost), qs)[0]
    grad_b = compile_timed(jax.vmap(jax.grad(transport_cost)), qs)[0]
    fwd_b_s = median_time(lambda: fwd_b(qs), repeats)
    grad_b_s = median_time(lambda: grad_b(qs), repeats)
    return {
        "n_steps": n,
        "forward_s": fwd_s,
        "grad_s": grad_s,
        "ratio": grad_s / fwd_s,
        "forward_compile_s": fwd_compile,
        "grad_compile_s": grad_compile,
        "forward_temp_bytes": fwd_temp,
        "grad_temp_bytes": grad_temp,
        "grad_finite": bool(np.all(np.isfinite(np.asarray(grad(q))))),
        "peak_rss_delta_mib": peak_rss_mib() - rss0,
        "batch": GRADIENT_BATCH,
        "batch_forward_s": fwd_b_s,
        "batch_grad_s": grad_b_s,
        "batch_ratio": grad_b_s / fwd_b_s,
    }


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

    from walkopt.model import params, sim, start
    from walkopt.opt.sharding import population_sharding
    from walkopt.opt.walking import max_batch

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
    one_step = jax.vmap(lambda st, q: sim.step(s, st, params.Params.from_vector(q))[0])
    return {
        "population": population,
        "batch": size,
        "n_steps": n_steps,
        "step_us": step_s * 1e6,
        "walker_step_us": step_s * 1e6 / size,
        **out,
        "hlo_ops_per_step": _hlo_ops(jax.jit(one_step), states, batch),
    }


PARTS = ("mjx", "solve", "fibre")  # named scopes inside the stages (model.dynamics, sim.actuate)
CONTAINER = re.compile(r"(while|conditional|call)\b")  # operations that run others (not counted)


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


def sweep_subprocess(
    args: argparse.Namespace, populations: list[int], extra: list[str], env: dict | None = None
) -> list[dict]:
    """The population sweep alone, run in a fresh process with `extra` flags."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "sweep.json"
        cmd = [sys.executable, str(Path(__file__).resolve()), "--json", str(path), *ONLY_SWEEP]
        cmd += ["--populations", *map(str, populations)]
        cmd += ["--seconds", str(args.seconds), "--repeats", str(args.repeats), *extra]
        cmd += ["--params", args.params] if args.params else []
        done = subprocess.run(cmd, check=False, env=env, capture_output=True, text=True)
        if done.returncode:
            sys.exit(f"benchmark subprocess {' '.join(extra)} failed:\n{done.stderr[-2000:]}")
        return json.loads(path.read_text())["results"]


def one_device_sweep(args: argparse.Namespace, populations: list[int], gpu: bool) -> list[dict]:
    """The population sweep re-run in a subprocess that has a single device."""
    env = dict(os.environ, XLA_FLAGS=DEVICE_FLAG.sub("", os.environ.get("XLA_FLAGS", "")).strip())
    if gpu:
        env["CUDA_VISIBLE_DEVICES"] = env.get("CUDA_VISIBLE_DEVICES", "0").split(",")[0]
    return sweep_subprocess(args, populations, ["--devices", "1"], env)


def bench_compile(args: argparse.Namespace, population: int) -> dict[str, Any]:
    """Trace + compile seconds of the population's rollout in two fresh processes sharing a new
    persistent compilation cache: the first compiles (cold), the second reads the cache."""
    with tempfile.TemporaryDirectory() as cache:
        extra = ["--cache-dir", cache, "--devices", str(args.devices)]
        cold, cached = (sweep_subprocess(args, [population], extra)[0] for _ in range(2))
    return {"population": population, "cold_s": cold["compile_s"], "cached_s": cached["compile_s"]}


def bench_tail(config: str) -> list[dict[str, Any]]:
    """Per GA stage of a staged config: one generation's wall time, and the share of it spent while
    fewer than TAIL_LIVE of its rollouts are still going.

    The population is the stage's, drawn around the first stage's start with the stage's
    init_std (a later stage really starts around the previous one's best); all its rollouts
    (candidates x start speeds) run in one compacting batch, as in the search. A first generation
    compiles the batch shapes; the second is timed, chunk by chunk.
    """
    import numpy as np

    from walkopt.config import load_config
    from walkopt.model import params
    from walkopt.opt import walking

    stages = load_config(config).stage_configs()
    x0 = np.asarray(params.to_normalized(walking.start_point(stages[0][1])))
    rng = np.random.default_rng(SEED)
    out = []
    for name, cfg in stages:
        runner = walking.batch_runner(cfg)
        factors = np.asarray(cfg.simulation.start_speed_factors, np.float32)

        def population(cfg: Any = cfg) -> np.ndarray:
            z = rng.standard_normal((cfg.ga.population, params.DIM))
            return np.asarray(params.to_physical(np.clip(x0 + cfg.ga.init_std * z, 0, 1)), "f4")

        walking.worst_case(runner, population(), factors)
        marks: list[tuple[float, int, int]] = []

        def mark(live: int, size: int, marks: list = marks) -> None:
            marks.append((time.perf_counter(), live, size))

        start = time.perf_counter()
        m = walking.worst_case(runner, population(), factors, mark)
        end = time.perf_counter()
        ends = [t for t, _, _ in marks[1:]] + [end]
        tail = sum(e - t for (t, live, size), e in zip(marks, ends) if live < TAIL_LIVE * size)
        out.append(
            {
                "stage": name,
                "candidates": cfg.ga.population,
                "rollouts": cfg.ga.population * len(factors),
                "generation_s": end - start,
                "tail_s": tail,
                "tail_share": tail / (end - start),
                "chunks": len(marks),
                "walked_fraction": float(np.mean(m["walked"])),
            }
        )
    return out


def targets(doc: dict[str, Any]) -> dict[str, Any]:
    """Each goal with its measured value (None: not measured here) and whether it is met."""
    ref = next((r for r in doc["results"] if r["population"] == doc["ratio_population"]), None)
    steps_14s = 14.0 / doc["dt"]
    values = {
        "rollouts_per_s_14s_P256": (
            ref["steps_per_s"] / steps_14s if ref and ref["population"] == 256 else None
        ),
        "full_to_c_ratio": doc["full_to_c_ratio"],
        "gradient_to_forward": doc["gradient"]["ratio"] if doc["gradient"] else None,
        "compile_cold_s": doc["compile"]["cold_s"] if doc["compile"] else None,
        "compile_cached_s": doc["compile"]["cached_s"] if doc["compile"] else None,
        "gpu_steps_per_s": (
            max(r["steps_per_s"] for r in doc["results"]) if doc["backend"] == "gpu" else None
        ),
    }
    out = {}
    for key, (goal, kind) in TARGETS.items():
        v = values[key]
        met = None if v is None else (v >= goal if kind == "min" else v <= goal)
        out[key] = {"value": v, "goal": goal, "kind": kind, "met": met}
    return out


def _mib(n: int | None) -> str:
    return "n/a" if n is None else f"{n / 2**20:.3g}"


def report(doc: dict[str, Any]) -> None:
    """Print the results as markdown."""
    native = doc["native_c_steps_per_s"]
    single = {r["population"]: r for r in doc["one_device"]}
    print(
        f"backend {doc['backend']}, {doc['devices']} device(s), {doc['seconds']} s simulated = "
        f"{doc['n_steps']} steps of {doc['dt'] * 1e3:g} ms, median of {doc['repeats']}\n"
    )
    print(
        "| population | rollouts/s | steps/s | compile s | ratio to C | 1-device steps/s | speedup |"
    )
    print("|---|---|---|---|---|---|---|")
    for r in doc["results"]:
        ratio = f"{r['steps_per_s'] / native:.3f}" if native else "n/a"
        one = single.get(r["population"])
        one_s = f"{one['steps_per_s']:.4g}" if one else "n/a"
        speed = f"{r['steps_per_s'] / one['steps_per_s']:.2f}" if one else "n/a"
        print(
            f"| {r['population']} | {r['rollouts_per_s']:.4g} | {r['steps_per_s']:.4g} | "
            f"{r['compile_s']:.1f} | {ratio} | {one_s} | {speed} |"
        )
    print("\n| population | run s | XLA temp MiB | peak RSS +MiB |\n|---|---|---|---|")
    for r in doc["results"]:
        print(
            f"| {r['population']} | {r['run_s']:.3g} | {_mib(r['temp_bytes'])} | "
            f"{r['peak_rss_delta_mib']:.0f} |"
        )
    calls = [r for r in doc["results"] if "one_call_steps_per_s" in r]
    if calls:
        print(
            "\n| population | batches | steps/s | in one call: steps/s | compile s | XLA temp MiB |"
        )
        print("|---|---|---|---|---|---|")
    for r in calls:
        print(
            f"| {r['population']} | {r['batches']} | {r['steps_per_s']:.4g} | "
            f"{r['one_call_steps_per_s']:.4g} | {r['one_call_compile_s']:.1f} | "
            f"{_mib(r['one_call_temp_bytes'])} |"
        )
    if native:
        c = doc["native_c"]
        print(
            f"\nnative MuJoCo C ({c['threads']} threads, {c['batch']} rollouts): {native:.4g} "
            f"steps/s; full model / C at P = {doc['ratio_population']}: {doc['full_to_c_ratio']:.4f}"
        )
    e = doc["early_termination"]
    if e:
        fall = "n/a" if e["median_fall_time_s"] is None else f"{e['median_fall_time_s']:.2f} s"
        print(
            f"\nearly termination, P = {e['population']}, chunk {e['chunk_s']} s: "
            f"{e['fell_fraction']:.0%} fell (median at {fall}), "
            f"{e['simulated_fraction']:.0%} of the walker-time simulated; generation "
            f"{e['compact_s']:.3g} s compacted vs {e['no_compact_s']:.3g} s full batch "
            f"({e['speedup']:.2f}x; first runs with compilation {e['compact_first_s']:.1f} / "
            f"{e['no_compact_first_s']:.1f} s)"
        )
    if doc["profile"]:
        names, parts = list(doc["profile"][0]["stage_us"]), list(doc["profile"][0]["part_us"])
        print(
            "\n| population | "
            + " | ".join(names)
            + " | step µs | per walker µs | "
            + " | ".join(f"of which {n}" for n in parts)
            + " | operations | HLO ops |"
        )
        print("|---" * (len(names) + len(parts) + 5) + "|")
        for r in doc["profile"]:
            cells = " | ".join(f"{r['stage_us'][n]:.0f}" for n in names)
            inner = " | ".join(f"{r['part_us'][n]:.0f}" for n in parts)
            ops = sum(r["operations_per_step"].values())
            print(
                f"| {r['population']} | {cells} | {r['step_us']:.0f} | "
                f"{r['walker_step_us']:.2f} | {inner} | {ops:.0f} | {r['hlo_ops_per_step']} |"
            )
    for t in doc["tail"]:
        print(
            f"\ngeneration tail, stage {t['stage']} ({t['candidates']} candidates, {t['rollouts']} "
            f"rollouts): {t['generation_s']:.1f} s, of which {t['tail_s']:.1f} s "
            f"({t['tail_share']:.0%}) with fewer than {TAIL_LIVE:.0%} still going; "
            f"{t['walked_fraction']:.0%} walked"
        )
    c = doc["compile"]
    if c:
        print(
            f"\ncompile of the P = {c['population']} rollout in a fresh process: cold "
            f"{c['cold_s']:.1f} s, from the persistent cache {c['cached_s']:.1f} s"
        )
    g = doc["gradient"]
    if g:
        print(
            f"\ngradient of one {g['n_steps']}-step rollout: {g['grad_s']:.3g} s vs forward "
            f"{g['forward_s']:.3g} s ({g['ratio']:.2f}x); compile {g['grad_compile_s']:.1f} / "
            f"{g['forward_compile_s']:.1f} s; XLA temp {_mib(g['grad_temp_bytes'])} / "
            f"{_mib(g['forward_temp_bytes'])} MiB; finite: {g['grad_finite']}; a batch of "
            f"{g['batch']}: {g['batch_grad_s']:.3g} s vs {g['batch_forward_s']:.3g} s "
            f"({g['batch_ratio']:.2f}x)"
        )


def _print_targets(doc: dict[str, Any]) -> None:
    print("\n| target | goal | measured | met |\n|---|---|---|---|")
    for key, t in doc["targets"].items():
        goal = f"{'>=' if t['kind'] == 'min' else '<='} {t['goal']:g}"
        value = "not measured" if t["value"] is None else f"{t['value']:.4g}"
        met = "n/a" if t["met"] is None else ("yes" if t["met"] else "no")
        print(f"| {key} | {goal} | {value} | {met} |")


def main() -> None:
    """Parse arguments, run the measurements, print them (and write the JSON)."""
    args = _parser().parse_args()
    set_device_flags(args.devices)
    import jax
    import numpy as np

    from walkopt.model import params, sim

    if args.cache_dir:
        jax.config.update("jax_compilation_cache_dir", args.cache_dir)
    gpu = jax.default_backend() == "gpu"
    populations = args.populations or list(
        POPULATIONS_QUICK if args.quick else POPULATIONS_GPU if gpu else POPULATIONS_CPU
    )
    if args.seconds is None:
        args.seconds = SECONDS_QUICK if args.quick else SECONDS
    if args.repeats is None:
        args.repeats = REPEATS_QUICK if args.quick else REPEATS
    p = params.load_json(args.params) if args.params else params.literature()
    s = sim.build(sim.SimConfig(time_limit=args.seconds))
    reference = REFERENCE_POPULATION if REFERENCE_POPULATION in populations else max(populations)

    results = [bench_population(s, p, P, args.repeats) for P in populations]
    native = None if args.skip_native else bench_native(s, reference, args.repeats)
    early = None
    if not args.skip_early:
        center = np.asarray(params.to_normalized(p))
        early = bench_early(s, center, args.early_population, args.repeats)
    gradient = None if args.skip_grad else bench_gradient(s, p, args.repeats)
    profile = []
    if not args.skip_profile:
        sizes = args.profile_populations or (
            PROFILE_POPULATIONS_QUICK if args.quick else PROFILE_POPULATIONS
        )
        steps = min(PROFILE_STEPS, s.cfg.n_steps)
        profile = [bench_stages(s, p, P, steps, args.repeats) for P in sizes]
    tail = [] if args.skip_tail else bench_tail(args.tail_config)
    compiled = None if args.skip_compile else bench_compile(args, reference)
    one_device: list[dict] = []
    if not args.no_device_sweep:
        swept = [reference] if args.quick else populations
        one_device = one_device_sweep(args, swept, gpu) if jax.device_count() > 1 else list(results)

    ref_row = next(r for r in results if r["population"] == reference)
    ratio = None if native is None else ref_row["steps_per_s"] / native["steps_per_s"]
    doc = {
        "backend": jax.default_backend(),
        "devices": jax.device_count(),
        "seconds": args.seconds,
        "dt": s.cfg.dt,
        "n_steps": s.cfg.n_steps,
        "repeats": args.repeats,
        "native_c_steps_per_s": None if native is None else native["steps_per_s"],
        "native_c": native,
        "ratio_population": reference,
        "full_to_c_ratio": ratio,
        "results": results,
        "one_device": one_device,
        "early_termination": early,
        "gradient": gradient,
        "profile": profile,
        "tail": tail,
        "compile": compiled,
    }
    doc["targets"] = targets(doc)
    report(doc)
    _print_targets(doc)
    if args.json:
        Path(args.json).write_text(json.dumps(doc, indent=2))


if __name__ == "__main__":
    main()
