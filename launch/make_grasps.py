"""Regenerates the shipped grasp library: `python -m launch.make_grasps`.

For each object: synthesize holding grasps in simulation, keep 10 diverse ones
(8 train / 2 test), and write all six libraries to one npz (default: the packaged
`tdrl_suite/data/grasp_library.npz`).
"""

import time

from absl import app, flags, logging

from tdrl_suite.expert import grasps
from tdrl_suite.tasks.props import OBJECT_NAMES

_OUTPUT = flags.DEFINE_string("output", None, "npz to write; default: the packaged library")
_ATTEMPTS = flags.DEFINE_integer("attempts", 400, "most grasp attempts per object")
_ENOUGH = flags.DEFINE_integer("enough", 30, "holding grasps to collect per object before choosing")
_SEED = flags.DEFINE_integer("seed", 0, "seed of every random choice")
_OBJECTS = flags.DEFINE_list("objects", list(OBJECT_NAMES), "objects to include")


def main(argv):
    del argv
    start = time.time()
    libraries = {}
    for name in _OBJECTS.value:
        begin = time.time()
        holding = grasps.synthesize(name, _ATTEMPTS.value, _SEED.value, _ENOUGH.value)
        chosen = grasps.select_diverse(holding, grasps.GRASPS_PER_OBJECT, _SEED.value)
        libraries[name] = grasps.build_library(name, chosen, _SEED.value)
        logging.info("%s: %d grasps hold, kept %d (%.1f s)", name, len(holding), len(chosen),
                     time.time() - begin)
    output = _OUTPUT.value or str(grasps.default_library_path())
    grasps.save_libraries(libraries, output)
    logging.info("wrote %s in %.1f s", output, time.time() - start)


if __name__ == "__main__":
    app.run(main)
