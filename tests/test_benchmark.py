"""benchmarks/rollouts.py on tiny settings: it runs and its JSON figures are consistent."""

from __future__ import annotations

import importlib
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
SCRIPT = BENCHMARKS / "rollouts.py"  # the entry point; its measurements are in rollouts_*.py
TINY = ["--populations", "1", "2", "--seconds", "0.05", "--repeats", "1", "--devices", "2"]
N_STEPS = 100  # 0.05 s at dt = 0.5 ms
STAGE_NAMES = ("sense", "ground", "gait", "actuate", "integrate", "account")


def load(monkeypatch, name: str):
    """A module of benchmarks/ (they import each other as the script's folder is on the path)."""
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    return importlib.import_module(name)


def run_script(tmp_path: Path, *extra: str) -> tuple[dict, str]:
    """Run the benchmark with two host devices; returns its JSON and stdout."""
    path = tmp_path / "bench.json"
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    done = subprocess.run(
        [sys.executable, str(SCRIPT), *TINY, "--json", str(path), *extra],
        check=False,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(path.read_text()), done.stdout


def check_rows(rows: list[dict]) -> None:
    """Each population row: positive figures that agree with each other."""
    assert [r["population"] for r in rows] == [1, 2]
    for r in rows:
        assert r["run_s"] > 0 and r["compile_s"] > 0
        assert r["rollouts_per_s"] == pytest.approx(r["population"] / r["run_s"])
        assert r["steps_per_s"] == pytest.approx(r["rollouts_per_s"] * N_STEPS)


@pytest.mark.slow  # the benchmark end to end; what --quick reads stays
def test_tiny_sweep_and_native_baseline(tmp_path):
    doc, out = run_script(
        tmp_path,
        "--no-device-sweep",
        "--skip-early",
        "--skip-grad",
        "--skip-profile",
        "--skip-tail",
        "--skip-compile",
    )
    required = {"devices", "native_c_steps_per_s", "results", "one_device"}
    required |= {"early_termination", "gradient"}
    assert required <= doc.keys()
    assert doc["devices"] == 2 and doc["n_steps"] == N_STEPS
    check_rows(doc["results"])
    # two devices split P = 2 but not P = 1
    assert [r["sharded"] for r in doc["results"]] == [False, True]
    native = doc["native_c"]
    assert native["batch"] == 2  # the largest population measured (256 is not in the sweep)
    assert doc["native_c_steps_per_s"] == pytest.approx(2 * N_STEPS / native["run_s"])
    ratio = doc["results"][1]["steps_per_s"] / doc["native_c_steps_per_s"]
    assert doc["full_to_c_ratio"] == pytest.approx(ratio)
    assert doc["one_device"] == [] and doc["early_termination"] is None and doc["gradient"] is None
    assert doc["profile"] == [] and doc["tail"] == [] and doc["compile"] is None
    # targets: each goal with the value it compares; not measured -> no verdict
    t = doc["targets"]
    assert t["full_to_c_ratio"]["value"] == doc["full_to_c_ratio"]
    assert t["full_to_c_ratio"]["met"] == (doc["full_to_c_ratio"] >= 0.5)
    assert t["rollouts_per_s_14s_P256"]["value"] is None  # P = 256 was not measured
    for key in ("gradient_to_forward", "compile_cold_s", "compile_cached_s", "gpu_steps_per_s"):
        assert t[key]["value"] is None and t[key]["met"] is None
    assert "| full_to_c_ratio | >= 0.5 |" in out
    assert "| population | rollouts/s | steps/s | compile s | ratio to C |" in out
    assert f"| 2 | {doc['results'][1]['rollouts_per_s']:.4g} |" in out


def test_quick_measures_only_what_the_targets_read(monkeypatch):
    bench = load(monkeypatch, "rollouts")
    skipped = ("no_device_sweep", "skip_early", "skip_profile", "skip_tail")
    measured = ("skip_native", "skip_grad", "skip_compile")
    quick = bench.settings(bench._parser().parse_args(["--quick"]), gpu=False)
    assert quick.populations == [256] and quick.seconds == 1.0 and quick.repeats == 3
    assert all(getattr(quick, k) for k in skipped)
    assert not any(getattr(quick, k) for k in measured) and quick.gradient_batch == 0
    gpu = bench.settings(bench._parser().parse_args(["--quick"]), gpu=True)
    assert gpu.populations == [256, 16384]
    # the default is the full sweep, everything measured
    full = bench.settings(bench._parser().parse_args([]), gpu=False)
    assert full.populations == [1, 16, 64, 256, 1024, 4096] and full.seconds == 14.0
    assert not any(getattr(full, k) for k in skipped + measured) and full.gradient_batch == 16
    # explicit settings win over --quick's
    mine = bench._parser().parse_args(["--quick", "--populations", "1", "--repeats", "1"])
    assert bench.settings(mine, gpu=False).populations == [1] and mine.repeats == 1


def test_every_cpu_target_comes_from_what_quick_measures(monkeypatch):
    bench = load(monkeypatch, "rollouts")
    # a --quick run's JSON, only the parts it measures: the P = 256 row, native C (the ratio),
    # one rollout's gradient and the compile; nothing of the sweep, profile, early run or tail
    doc = {
        "backend": "cpu",
        "dt": 5e-4,
        "results": [{"population": 256, "steps_per_s": 2.8e5}],
        "ratio_population": 256,
        "full_to_c_ratio": 0.35,
        "gradient": {"ratio": 12.0, "batch": None},
        "compile": {"cold_s": 20.0, "cached_s": 5.0},
    }
    t = bench.targets(doc)
    assert set(t) == set(bench.TARGETS)
    values = {k: v["value"] for k, v in t.items()}
    assert values == pytest.approx(
        {
            "rollouts_per_s_14s_P256": 2.8e5 / 28000,
            "full_to_c_ratio": 0.35,
            "gradient_to_forward": 12.0,
            "compile_cold_s": 20.0,
            "compile_cached_s": 5.0,
            "gpu_steps_per_s": None,
        }
    )
    met = {k: v["met"] for k, v in t.items()}
    assert met == {
        "rollouts_per_s_14s_P256": False,
        "full_to_c_ratio": False,
        "gradient_to_forward": False,
        "compile_cold_s": True,
        "compile_cached_s": True,
        "gpu_steps_per_s": None,
    }


def test_profile_attribution_by_hand(monkeypatch):
    bench = load(monkeypatch, "rollouts_profile")
    hlo = """
  %fusion.1 = f32[2]{0} fusion(%p), kind=kLoop, metadata={op_name="jit(f)/while/body/actuate/fibre/add"}
  %fusion.2 = f32[2]{0} fusion(%p), kind=kLoop, metadata={op_name="jit(f)/while/body/integrate/mjx/mul"}
  %copy.3 = f32[2]{0} copy(%fusion.2)
  ROOT %while.4 = (f32[2]{0}) while(%t), condition=%c, body=%b, metadata={op_name="jit(f)/while"}
"""
    names = ["actuate", "integrate"]
    scopes = bench.hlo_scopes(hlo, names)
    assert scopes == {
        "fusion.1": ("actuate", "fibre"),
        "fusion.2": ("integrate", "mjx"),
        "copy.3": ("", ""),
        "while.4": ("", ""),
    }
    # 2 steps on 1 device: the profiled operations take 4, 7 and 2 us per step (13); the loop
    # (it runs the others) and a host event are not counted. The plain step takes 10 us, so the
    # profiler added (26 - 20) / 6 = 1 us per operation.
    ops = [("fusion.1", 4.0), ("fusion.2", 7.0), ("copy.3", 2.0)]
    durations = [*ops, *ops, ("while.4", 100.0), ("PjitFunction", 50.0)]
    out = bench.attribute(durations, scopes, names, 2, 1, 10.0)
    assert out["profiler_overhead_us_per_operation"] == pytest.approx(1.0)
    assert out["stage_us"] == pytest.approx({"actuate": 3.0, "integrate": 6.0, "other": 1.0})
    assert out["part_us"] == pytest.approx({"mjx": 6.0, "solve": 0.0, "fibre": 3.0})
    assert out["operations_per_step"] == {"actuate": 1, "integrate": 1, "other": 1}
    assert out["profiled_step_us"] == pytest.approx(13.0)
    # two devices: each step's device time is twice its wall time
    two = bench.attribute(durations, scopes, names, 2, 2, 5.0)
    assert two["stage_us"] == pytest.approx({"actuate": 1.5, "integrate": 3.0, "other": 0.5})


@pytest.mark.slow  # the splitting itself: test_problem.py, test_compaction_...
def test_a_population_above_the_batch_limit_is_also_timed_in_one_call(monkeypatch):
    bench = load(monkeypatch, "rollouts_timing")
    import jax

    from walkopt.model import params, sim
    from walkopt.walking import batch

    monkeypatch.setattr(batch, "CPU_BATCH_PER_DEVICE", 1)
    s = sim.build(sim.SimConfig(time_limit=0.01))
    row = bench.bench_population(s, params.defaults(), 2 * jax.device_count(), 1)
    assert row["batches"] == 2
    assert row["steps_per_s"] == pytest.approx(row["population"] * 20 / row["run_s"])
    assert row["one_call_steps_per_s"] > 0 and row["one_call_compile_s"] > 0


@pytest.mark.slow
def test_tiny_full_run(tmp_path):
    smoke = Path(__file__).resolve().parents[1] / "configs" / "smoke.yaml"
    doc, _ = run_script(
        tmp_path,
        "--early-population",
        "4",
        "--profile-populations",
        "2",
        "--tail-config",
        str(smoke),
    )
    check_rows(doc["results"])
    check_rows(doc["one_device"])
    assert not any(r["sharded"] for r in doc["one_device"])
    e = doc["early_termination"]
    assert e["population"] == 4 and e["chunk_s"] > 0
    assert e["compact_s"] > 0 and e["no_compact_s"] > 0
    assert e["speedup"] == pytest.approx(e["no_compact_s"] / e["compact_s"])
    assert 0.0 <= e["fell_fraction"] <= 1.0 and 0.0 < e["simulated_fraction"] <= 1.0 + 1e-3
    # a 0.05 s limit is rounded up to one whole chunk
    assert e["horizon_s"] == pytest.approx(math.ceil(0.05 / e["chunk_s"]) * e["chunk_s"])
    g = doc["gradient"]
    assert g["n_steps"] == N_STEPS and g["grad_finite"]
    assert g["ratio"] == pytest.approx(g["grad_s"] / g["forward_s"])
    assert g["grad_s"] > 0 and g["forward_s"] > 0
    assert g["batch"] == 16 and g["batch_ratio"] == pytest.approx(
        g["batch_grad_s"] / g["batch_forward_s"]
    )
    # the per-stage profile: the stages' times add up to the step's, per walker is per step / P
    (prof,) = doc["profile"]
    assert prof["population"] == 2 and list(prof["stage_us"]) == [*STAGE_NAMES, "other"]
    assert sum(prof["stage_us"].values()) == pytest.approx(prof["step_us"])
    assert prof["walker_step_us"] == pytest.approx(prof["step_us"] / 2)
    assert prof["hlo_ops_per_step"] > 100
    # the tail: one generation per stage of the smoke job, the tail a part of it
    assert [t["stage"] for t in doc["tail"]] == ["discover", "speed"]
    for t in doc["tail"]:
        assert 0.0 <= t["tail_s"] <= t["generation_s"]
        assert t["tail_share"] == pytest.approx(t["tail_s"] / t["generation_s"])
        assert t["rollouts"] == t["candidates"] == 8
    # compile: cold and cached in fresh processes; the cache makes the second one faster
    c = doc["compile"]
    assert c["population"] == 2 and 0 < c["cached_s"] < c["cold_s"]
    assert doc["targets"]["compile_cached_s"]["value"] == c["cached_s"]
