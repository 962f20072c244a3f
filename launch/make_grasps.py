"""Regenerates the shipped grasp library: `python -m launch.make_grasps`.

For each object: synthesize holding grasps in scenes of the task's own resets, keep the
first `grasps.GRASPS_PER_OBJECT` (split by grasp into train and test), and write all six
libraries to one npz (default: the packaged `tdrl_suite/data/grasp_library.npz`). Objects
are synthesized in `--processes` worker processes; each object's grasps depend only on
`--seed`, so the file is the same whatever the number of processes.
"""

import concurrent.futures
import multiprocessing
import time

from absl import app, flags, logging

from tdrl_suite.expert import grasps
from tdrl_suite.tasks.props import OBJECT_NAMES

_OUTPUT = flags.DEFINE_string("output", None, "npz to write; default: the packaged library")
_ATTEMPTS = flags.DEFINE_integer("attempts", 600, "most grasp attempts (scenes) per object")
_SEED = flags.DEFINE_integer("seed", 0, "seed of every random choice")
_OBJECTS = flags.DEFINE_list("objects", list(OBJECT_NAMES), "objects to include")
_PROCESSES = flags.DEFINE_integer("processes", 2, "worker processes, one object at a time each",
                                  lower_bound=1)


class TooFewGraspsError(RuntimeError):
    """Fewer grasps held than the library keeps; raised in a worker, shown as a usage error."""


def _library(name: str, attempts: int, seed: int):
    """(library, seconds) of one object; raises `TooFewGraspsError` if too few grasps held."""
    begin = time.time()
    holding = grasps.synthesize(name, attempts, seed, grasps.GRASPS_PER_OBJECT)
    if len(holding) < grasps.GRASPS_PER_OBJECT:
        raise TooFewGraspsError(f"{name}: only {len(holding)} of {grasps.GRASPS_PER_OBJECT} grasps "
                           f"held in {attempts} attempts; raise --attempts")
    return grasps.build_library(name, holding, seed), time.time() - begin


def main(argv):
    del argv
    start = time.time()
    # Spawned, not forked: the parent may already hold EGL and JAX state.
    with concurrent.futures.ProcessPoolExecutor(
            _PROCESSES.value, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {name: pool.submit(_library, name, _ATTEMPTS.value, _SEED.value)
                   for name in _OBJECTS.value}
        libraries = {}
        for name, future in futures.items():
            try:
                libraries[name], seconds = future.result()
            except TooFewGraspsError as error:
                raise app.UsageError(str(error)) from error
            logging.info("%s: %d grasps (%.1f s)", name, len(libraries[name].split), seconds)
    output = _OUTPUT.value or str(grasps.default_library_path())
    grasps.save_libraries(libraries, output)
    logging.info("wrote %s in %.1f s", output, time.time() - start)


if __name__ == "__main__":
    app.run(main)
