"""Regenerates the shipped grasp library: `python -m launch.make_grasps`.

For each object: synthesize holding grasps in scenes of the task's own resets, keep the
first `grasps.GRASPS_PER_OBJECT` (split by grasp into train and test), and write all six
libraries to one npz (default: the packaged `tdrl_suite/data/grasp_library.npz`).
"""

import time

from absl import app, flags, logging

from tdrl_suite.expert import grasps
from tdrl_suite.tasks.props import OBJECT_NAMES

_OUTPUT = flags.DEFINE_string("output", None, "npz to write; default: the packaged library")
_ATTEMPTS = flags.DEFINE_integer("attempts", 600, "most grasp attempts (scenes) per object")
_SEED = flags.DEFINE_integer("seed", 0, "seed of every random choice")
_OBJECTS = flags.DEFINE_list("objects", list(OBJECT_NAMES), "objects to include")


def main(argv):
    del argv
    start = time.time()
    libraries = {}
    for name in _OBJECTS.value:
        begin = time.time()
        holding = grasps.synthesize(name, _ATTEMPTS.value, _SEED.value, grasps.GRASPS_PER_OBJECT)
        if len(holding) < grasps.GRASPS_PER_OBJECT:
            raise app.UsageError(f"{name}: only {len(holding)} of {grasps.GRASPS_PER_OBJECT} grasps "
                                 f"held in {_ATTEMPTS.value} attempts; raise --attempts")
        libraries[name] = grasps.build_library(name, holding, _SEED.value)
        logging.info("%s: %d grasps (%.1f s)", name, len(holding), time.time() - begin)
    output = _OUTPUT.value or str(grasps.default_library_path())
    grasps.save_libraries(libraries, output)
    logging.info("wrote %s in %.1f s", output, time.time() - start)


if __name__ == "__main__":
    app.run(main)
