"""Two processes on localhost (one CPU device each) share a population: same fitness, same search."""

from __future__ import annotations

import csv
import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from walkopt.opt.synthetic import rastrigin

EVALUATE = """
import sys
import numpy as np
from walkopt.opt.sharding import initialize_distributed, population_sharding
from walkopt.opt.synthetic import rastrigin
initialize_distributed()
import jax
import jax.numpy as jnp
from jax.experimental import multihost_utils
print("INIT_OK", flush=True)


def shard_population(x):
    # a host population (the same in every process) -> one global array split over the devices
    sharding = population_sharding(x.shape[0])
    if sharding is None:
        return jnp.asarray(x)
    return jax.make_array_from_callback(x.shape, sharding, lambda index: x[index])


def evaluate_sharded(objective, x):
    # a host population evaluated split over all devices of all processes; every process gets all
    metrics = objective.evaluate(shard_population(x))
    if jax.process_count() == 1:
        return {k: np.asarray(v) for k, v in metrics.items()}
    gather = multihost_utils.process_allgather
    return {k: np.asarray(gather(v, tiled=True)) for k, v in metrics.items()}


x = np.random.default_rng(0).random((8, 19), dtype=np.float32)
local = [s.data.shape for s in shard_population(x).addressable_shards]
print("PROCESSES", jax.process_count(), "DEVICES", len(jax.devices()), "LOCAL", local, flush=True)
np.save(sys.argv[1], evaluate_sharded(rastrigin(), x)["cost"])
"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def launch(args: list[str], tmp_path: Path, rank: int | None, port: int) -> subprocess.Popen:
    env = {
        **os.environ,
        "XLA_FLAGS": "--xla_force_host_platform_device_count=1",
        "WALKOPT_CACHE_DIR": str(tmp_path / "jax-cache"),
    }
    if rank is not None:
        env |= {
            "WALKOPT_COORDINATOR": f"127.0.0.1:{port}",
            "WALKOPT_NUM_PROCESSES": "2",
            "WALKOPT_PROCESS_ID": str(rank),
        }
    return subprocess.Popen(
        [sys.executable, *args], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def run_pair(args: list[list[str]], tmp_path: Path) -> list[tuple[int, str, str]]:
    port = free_port()
    procs = [launch(a, tmp_path, rank, port) for rank, a in enumerate(args)]
    results = []
    for proc in procs:
        try:
            out, err = proc.communicate(timeout=180)
        except subprocess.TimeoutExpired:
            for p in procs:
                p.kill()
            raise
        results.append((proc.returncode, out, err))
    return results


def test_two_processes_evaluate_a_sharded_population(tmp_path):
    results = run_pair(
        [["-c", EVALUATE, str(tmp_path / f"cost{rank}.npy")] for rank in range(2)], tmp_path
    )
    if not all("INIT_OK" in out for _, out, _ in results):
        reasons = " | ".join(err.strip().splitlines()[-1] for _, _, err in results if err.strip())
        pytest.skip(f"jax.distributed cannot start on this machine's CPUs: {reasons}")
    for code, out, err in results:
        assert code == 0, err
        assert "PROCESSES 2 DEVICES 2 LOCAL [(4, 19)]" in out  # each process holds half

    x = np.random.default_rng(0).random((8, 19), dtype=np.float32)
    expected = np.asarray(rastrigin().evaluate(x)["cost"])
    for rank in range(2):
        np.testing.assert_allclose(np.load(tmp_path / f"cost{rank}.npy"), expected, rtol=1e-6)


def history(path: Path) -> list[dict]:
    with open(path / "history.csv") as f:
        return [
            {k: v for k, v in row.items() if k not in ("rollouts_per_s", "sim_s_per_s", "wall_s")}
            for row in csv.DictReader(f)
        ]


@pytest.mark.slow  # two searches, one in two processes
def test_two_process_search_matches_one_process(tmp_path):
    config = tmp_path / "c.yaml"
    config.write_text(
        yaml.safe_dump(
            {
                "problem": "sphere",
                "ga": {"algorithm": "SAMR_GA", "population": 16, "generations": 4},
                "refine": {"method": "lbfgs", "iterations": 2, "top_k": 1},
                "devices": {"count": 1},
            }
        )
    )
    search = ["-m", "walkopt.search", str(config), "--quiet", "--out"]
    results = run_pair([[*search, str(tmp_path / "pair")]] * 2, tmp_path)
    failed = [err.strip() for _, _, err in results if "cannot join the multi-process run" in err]
    if failed:
        pytest.skip(f"jax.distributed cannot start on this machine's CPUs: {failed[0]}")
    for code, _, err in results:
        assert code == 0, err
    assert "results:" in results[0][1] and "results:" not in results[1][1]  # process 0 reports

    single = launch([*search, str(tmp_path / "single")], tmp_path, None, 0)
    _, err = single.communicate(timeout=180)
    assert single.returncode == 0, err
    pair = json.loads((tmp_path / "pair" / "summary.json").read_text())
    one = json.loads((tmp_path / "single" / "summary.json").read_text())
    assert pair["best_x"] == one["best_x"] and pair["best_cost"] == one["best_cost"]
    assert history(tmp_path / "pair") == history(tmp_path / "single")


TWO_DEVICES = """
import jax
from walkopt.opt import ga
from walkopt.config import GA
from walkopt.opt.sharding import population_sharding
from walkopt.opt.synthetic import sphere
objective, cfg = sphere(), GA(population=16)
state = ga.init(jax.random.PRNGKey(0), objective, cfg)
sizes = []
for _ in range(3):
    state, info = ga.generation(state, objective.evaluate)
    sizes.append((ga._ask._cache_size(), ga._tell._cache_size()))
restored = ga.from_numpy(ga.to_numpy(state), objective.dim, cfg)
ga.generation(restored, objective.evaluate)
sizes.append((ga._ask._cache_size(), ga._tell._cache_size()))
print("DEVICES", len(jax.devices()), "SPLIT", population_sharding(16) is not None, "SIZES", sizes)
"""


def test_two_host_devices_split_the_population_and_compile_once(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-c", TWO_DEVICES],
        check=False,
        env={**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=2"},
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert proc.returncode == 0, proc.stderr
    assert "DEVICES 2 SPLIT True SIZES [(1, 1), (1, 1), (1, 1), (1, 1)]" in proc.stdout


def test_devices_count_sets_host_devices_before_jax_starts(tmp_path):
    config = tmp_path / "c.yaml"
    config.write_text(
        yaml.safe_dump(
            {
                "problem": "sphere",
                "ga": {"population": 8, "generations": 1},
                "refine": {"method": "none"},
                "devices": {"count": 2},
            }
        )
    )
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "walkopt.search",
            str(config),
            "--quiet",
            "--out",
            str(tmp_path / "r"),
        ],
        check=False,
        env={**env, "WALKOPT_CACHE_DIR": str(tmp_path / "jax-cache")},
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert (summary["devices"], summary["processes"]) == (2, 1)


DELAYED_COLLECTIVE = """
import os, sys, time
from walkopt.search import set_device_flags
set_device_flags(2)
print("FLAGS", os.environ["XLA_FLAGS"])
import jax, jax.numpy as jnp, numpy as np
from jax.sharding import Mesh, PartitionSpec as P

def late(i):
    time.sleep(float(sys.argv[1]) if int(i) == 1 else 0.0)
    return np.float32(i)

def f(x):
    i = jax.lax.axis_index("d")
    y = jax.pure_callback(late, jax.ShapeDtypeStruct((), jnp.float32), i)
    return jax.lax.all_to_all(x + y, "d", 0, 0, tiled=True)

mesh = Mesh(np.array(jax.devices()), ("d",))
g = jax.jit(jax.shard_map(f, mesh=mesh, in_specs=P("d"), out_specs=P("d")))
print("OUT", np.asarray(g(jnp.arange(4.0))).tolist())
"""


def delayed_collective(delay_s: float, xla_flags: str | None) -> subprocess.CompletedProcess:
    """Run an all-to-all over 2 host devices, one of them `delay_s` late, under `xla_flags`."""
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    if xla_flags is not None:
        env["XLA_FLAGS"] = xla_flags
    return subprocess.run(
        [sys.executable, "-c", DELAYED_COLLECTIVE, str(delay_s)],
        check=False, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip


def test_host_device_flags_keep_collectives_waiting_and_the_users_device_count():
    proc = delayed_collective(0.0, None)
    assert proc.returncode == 0, proc.stderr
    assert "--xla_force_host_platform_device_count=2" in proc.stdout
    assert "--xla_cpu_collective_call_terminate_timeout_seconds=600" in proc.stdout
    assert "OUT [0.0, 3.0, 1.0, 4.0]" in proc.stdout  # rows 2, 3 get device 1's +1
    proc = delayed_collective(0.0, "--xla_force_host_platform_device_count=1")  # the user's
    assert proc.returncode == 0, proc.stderr
    assert "count=2" not in proc.stdout and "OUT [0.0, 1.0, 2.0, 3.0]" in proc.stdout


@pytest.mark.slow
def test_a_device_a_minute_late_to_a_collective_does_not_abort_the_search():
    # XLA's own limits (warned at 20 s, aborted 40 s later) kill this process; the flags do not
    proc = delayed_collective(70.0, "--xla_force_host_platform_device_count=2")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "OUT [0.0, 3.0, 1.0, 4.0]" in proc.stdout
