"""Imports tdrl_suite first so MUJOCO_GL=egl is set before any dm_control import.

Every JAX program the suite compiles goes through one persistent compilation cache, fresh
for each test session and removed after it: the launch tests start dozens of subprocesses
that each compile the same NPG update, and only the first has to. JAX keys each entry on
the program, its compile options and the library versions, so a hit runs what a fresh
compilation would.
"""

import atexit
import os
import shutil
import tempfile

if "JAX_COMPILATION_CACHE_DIR" not in os.environ:  # Read when jax is imported; children inherit it.
    _cache = tempfile.mkdtemp(prefix="tdrl_suite_tests_jax_cache_")
    atexit.register(shutil.rmtree, _cache, ignore_errors=True)
    os.environ["JAX_COMPILATION_CACHE_DIR"] = _cache
    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0.2")

import tdrl_suite  # noqa: E402, F401
