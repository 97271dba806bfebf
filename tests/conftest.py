"""Each test process (each pytest-xdist worker) has one jax persistent compilation cache in a
fresh folder.

Many tests build the same walking model afresh (each command-line call, each objective), and the
same program would be compiled again each time; with the cache it is compiled once per process.
The folder is new for every process and removed after it, so no test sees a program compiled by
another checkout, and the user's own cache (`walkopt.search.cache_dir`) is left alone.
"""

import os
import shutil
import tempfile

import jax

_CACHE = tempfile.mkdtemp(prefix="walkopt-test-jax-cache-")
os.environ["WALKOPT_CACHE_DIR"] = _CACHE  # where `walkopt.search` runs keep theirs
jax.config.update("jax_compilation_cache_dir", _CACHE)


def pytest_unconfigure(config) -> None:
    shutil.rmtree(_CACHE, ignore_errors=True)
