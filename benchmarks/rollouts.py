"""Rollouts per second of the full walking model (JAX/MJX) against native MuJoCo C.

    python benchmarks/rollouts.py                  # the full sweep: populations 1..4096 (CPU), 14 s
    python benchmarks/rollouts.py --quick          # the performance targets only: P = 256, 1 s
    python benchmarks/rollouts.py --json bench.json --populations 256 --seconds 14 --repeats 3
    python benchmarks/rollouts.py --json bench.json  # on a GPU machine: populations 1..16384

--quick measures only what the performance targets read (the last table of the report), 1-s
rollouts, median of 3: the P = 256 row (on a GPU also P = 16384, the largest), the native C
baseline, the gradient of one rollout (no batch) and the cold / cached compile. It skips the
one-device sweep, early termination, the per-stage profile and the generation tail (their JSON
keys are empty: [] or None). The former --quick (the full sweep at 1-s rollouts) is
`--seconds 1 --repeats 2 --profile-populations 1 256`.

Every figure is the median of --repeats runs after compilation; compile time is reported apart.
The measurements, by module (all in benchmarks/):
- Full model (rollouts_timing): `jax.jit(jax.vmap(sim.rollout))` of --seconds simulated time (14 s
  ~ 10 gait cycles at the paper's 1.43 s stride; 28000 steps at dt = 0.5 ms) for each population,
  the batch split over all devices when their number divides it. On CPU a population above 256
  per device runs as consecutive batches of that size, as in the search (`batches`), and also in
  one call (`one_call_steps_per_s`). A walker that falls is frozen but still computed, so this is
  the cost of full-length rollouts; steps/s = P * n_steps / time.
- One device (here): the same sweep in a subprocess started with --devices 1 (jax fixes the
  device count when it is imported); the speedup of all devices.
- Native MuJoCo C (rollouts_timing): `mujoco.rollout` (one thread per core) stepping the same MJCF
  for the same time step and number of steps, physics only (no controls, no applied forces), as
  many rollouts as the reference population (256, or the largest measured); the full model's
  steps/s over it.
- Gradient (rollouts_timing): `jax.grad` of one rollout's cost of transport (checkpointed steps)
  vs the forward run, and the same for a batch of 16 rollouts (vmapped, as the refinement's alpha
  method runs them).
- Per-stage profile (rollouts_profile; P = 1, 16, 256, 1024): the time per step of each stage of
  `sim.step` (sense, ground, gait, actuate, integrate, account) and of its costly parts (the MJX
  rigid-body stages, the linear solve, the fibre step), from XLA's own profile of the rollout
  (`jax.profiler`, operations attributed by their named scopes); the operations executed per
  step and the instructions in the step's optimized HLO.
- Early termination (rollouts_search): one GA generation of random walkers around the literature
  set (many fall early) with `walking.batch.BatchRunner.run` compacting the survivors every chunk vs
  advancing the full batch.
- Tail (rollouts_search): one generation of each stage of the default job (`--tail-config`), chunk
  by chunk; the share of its wall time spent while fewer than 10 % of its rollouts are still going.
- Compile (here): the P = 256 rollout's trace + compile time in two fresh processes sharing a new
  persistent compilation cache (cold, then cached).
- Targets (here): each goal of the performance issue with its measured value and whether it is met.
Memory: the increase of the process's peak RSS during a measurement (0 when below an earlier peak)
and XLA's compiled temporary buffer size.

On CPU the devices are host devices (`--xla_force_host_platform_device_count`, one per core unless
--devices says otherwise or XLA_FLAGS already sets it); on GPU they are the visible GPUs, and the
one-device run sees only the first of them.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

# the measurements, by what they measure (benchmarks/, this script's folder, is on the import path)
from rollouts_profile import bench_stages
from rollouts_search import TAIL_LIVE, bench_early, bench_tail
from rollouts_timing import GRADIENT_BATCH, bench_gradient, bench_native, bench_population

from walkopt.search import set_device_flags

POPULATIONS_CPU = (1, 16, 64, 256, 1024, 4096)
POPULATIONS_GPU = (1, 16, 64, 256, 1024, 4096, 16384)
POPULATIONS_QUICK, POPULATIONS_QUICK_GPU = (256,), (256, 16384)  # what the targets read
PROFILE_POPULATIONS = (1, 16, 256, 1024)
PROFILE_STEPS = 500
REFERENCE_POPULATION = 256  # population of the native C comparison and the headline ratio
SECONDS, SECONDS_QUICK = 14.0, 1.0
REPEATS, REPEATS_QUICK = 3, 3
EARLY_POPULATION = 256
TAIL_CONFIG = "configs/default.yaml"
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
    add("--quick", action="store_true", help="the targets only: P = 256, 1 s, 3 repeats")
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


def sweep_subprocess(
    args: argparse.Namespace,
    populations: list[int],
    extra: list[str],
    env: dict | None = None,
    repeats: int | None = None,
) -> list[dict]:
    """The population sweep alone, run in a fresh process with `extra` flags (and `repeats`
    timed runs, default args.repeats)."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "sweep.json"
        cmd = [sys.executable, str(Path(__file__).resolve()), "--json", str(path), *ONLY_SWEEP]
        cmd += ["--populations", *map(str, populations)]
        cmd += ["--seconds", str(args.seconds), "--repeats", str(repeats or args.repeats), *extra]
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
    persistent compilation cache: the first compiles (cold), the second reads the cache. (Each also
    runs the rollout once, unread.)"""
    with tempfile.TemporaryDirectory() as cache:
        extra = ["--cache-dir", cache, "--devices", str(args.devices)]
        cold, cached = (sweep_subprocess(args, [population], extra, None, 1)[0] for _ in range(2))
    return {"population": population, "cold_s": cold["compile_s"], "cached_s": cached["compile_s"]}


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
            f"{_mib(g['forward_temp_bytes'])} MiB; finite: {g['grad_finite']}"
            + (
                f"; a batch of {g['batch']}: {g['batch_grad_s']:.3g} s vs "
                f"{g['batch_forward_s']:.3g} s ({g['batch_ratio']:.2f}x)"
                if g["batch"]
                else ""
            )
        )


def _print_targets(doc: dict[str, Any]) -> None:
    print("\n| target | goal | measured | met |\n|---|---|---|---|")
    for key, t in doc["targets"].items():
        goal = f"{'>=' if t['kind'] == 'min' else '<='} {t['goal']:g}"
        value = "not measured" if t["value"] is None else f"{t['value']:.4g}"
        met = "n/a" if t["met"] is None else ("yes" if t["met"] else "no")
        print(f"| {key} | {goal} | {value} | {met} |")


def settings(args: argparse.Namespace, gpu: bool) -> argparse.Namespace:
    """Fill in what the command line left to the backend and to --quick (in place): populations,
    seconds, repeats and the gradient's batch. --quick measures only what the targets read: the
    reference population (on a GPU also the largest), native C, one rollout's gradient (no batch)
    and the compile; it skips the one-device sweep, early termination, profile and tail."""
    if args.quick:
        default = POPULATIONS_QUICK_GPU if gpu else POPULATIONS_QUICK
        args.no_device_sweep = args.skip_early = args.skip_profile = args.skip_tail = True
    else:
        default = POPULATIONS_GPU if gpu else POPULATIONS_CPU
    args.populations = args.populations or list(default)
    if args.seconds is None:
        args.seconds = SECONDS_QUICK if args.quick else SECONDS
    if args.repeats is None:
        args.repeats = REPEATS_QUICK if args.quick else REPEATS
    args.gradient_batch = 0 if args.quick else GRADIENT_BATCH
    return args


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
    settings(args, gpu)
    populations = args.populations
    p = params.load_json(args.params) if args.params else params.literature()
    s = sim.build(sim.SimConfig(time_limit=args.seconds))
    reference = REFERENCE_POPULATION if REFERENCE_POPULATION in populations else max(populations)

    results = [bench_population(s, p, P, args.repeats) for P in populations]
    native = None if args.skip_native else bench_native(s, reference, args.repeats)
    early = None
    if not args.skip_early:
        center = np.asarray(params.to_normalized(p))
        early = bench_early(s, center, args.early_population, args.repeats)
    gradient = None
    if not args.skip_grad:
        gradient = bench_gradient(s, p, args.repeats, args.gradient_batch)
    profile = []
    if not args.skip_profile:
        sizes = args.profile_populations or PROFILE_POPULATIONS
        steps = min(PROFILE_STEPS, s.cfg.n_steps)
        profile = [bench_stages(s, p, P, steps, args.repeats) for P in sizes]
    tail = [] if args.skip_tail else bench_tail(args.tail_config)
    compiled = None if args.skip_compile else bench_compile(args, reference)
    one_device: list[dict] = []
    if not args.no_device_sweep:
        many = jax.device_count() > 1
        one_device = one_device_sweep(args, populations, gpu) if many else list(results)

    ref_row = next(r for r in results if r["population"] == reference)
    ratio = None if native is None else ref_row["steps_per_s"] / native["steps_per_s"]
    doc = {
        "backend": jax.default_backend(),
        "devices": jax.device_count(),
        "seconds": args.seconds,
        "dt": s.cfg.dt,
        "n_steps": s.cfg.n_steps,
        "repeats": args.repeats,
        "quick": args.quick,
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
