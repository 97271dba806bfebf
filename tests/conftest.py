"""One jax persistent compilation cache for the whole test run, in a fresh folder.

Many tests build the same walking model afresh (each command-line call, each objective, each
pytest-xdist worker), and the same program would be compiled again each time; with the cache it
is compiled once per run. The first process (the xdist controller, or the only process) makes the
folder and hands it to its workers through the environment; it removes the folder at the end, so
no test sees a program compiled by another checkout, and the user's own cache
(`walkopt.search.cache_dir`) is left alone.
"""

import os
import shutil
import tempfile

import jax

_OWNER = "WALKOPT_TEST_CACHE" not in os.environ
if _OWNER:
    os.environ["WALKOPT_TEST_CACHE"] = tempfile.mkdtemp(prefix="walkopt-test-jax-cache-")
_CACHE = os.environ["WALKOPT_TEST_CACHE"]
os.environ["WALKOPT_CACHE_DIR"] = _CACHE  # where `walkopt.search` runs keep theirs
jax.config.update("jax_compilation_cache_dir", _CACHE)


def pytest_unconfigure(config) -> None:
    if _OWNER:
        shutil.rmtree(_CACHE, ignore_errors=True)
