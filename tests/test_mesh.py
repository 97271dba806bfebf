"""Programs over two host devices: chained calls through `mesh.synced` never stop at a
collective."""

import subprocess
import sys

PROGRAM = """
import os
os.environ["XLA_FLAGS"] = (
    "--xla_force_host_platform_device_count=2 "
    "--xla_cpu_collective_call_warn_stuck_timeout_seconds=5 "
    "--xla_cpu_collective_call_terminate_timeout_seconds=10"
)
import jax, jax.numpy as jnp
from walkopt.mesh import population_sharding, synced
split = population_sharding(1024)
sort = synced(jax.jit(lambda x: jnp.sort(x)[::-1] * 2.0, out_shardings=split))
x = jax.device_put(jnp.arange(1024.0), split)
for _ in range(200):
    x = sort(x)  # each call's input is the previous call's output: an all-gather every call
assert float(x[0]) == 1023.0 * 2.0**200 or not jnp.isfinite(x[0])
print("done")
"""


def test_chained_programs_over_two_devices_finish():
    """The pattern that stopped for good at the first all-gather on a busy 2-core machine when
    each call was queued behind the previous one (XLA aborts it after 10 s here)."""
    done = subprocess.run(
        [sys.executable, "-c", PROGRAM], capture_output=True, text=True, timeout=120, check=False
    )
    assert done.returncode == 0 and done.stdout.strip() == "done", done.stderr[-2000:]
