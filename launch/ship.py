"""Ships a run's policy inside the package, so that ``launch.evaluate --shipped`` can show it.

    python -m launch.ship --workdir=runs/camera_diag_2m_s1 --trained_at=12d6ea7

Writes ``tdrl_suite/data/policies/<task>/`` (``tdrl_suite.experiments.shipped``): the run's
config, its newest checkpoint's policy parameters and their provenance, replacing that
task's shipped policy. Prints the directory.
"""

import sys

from absl import app, flags

from launch import console
from tdrl_suite.experiments import checkpointing, config as config_lib, shipped

_WORKDIR = flags.DEFINE_string("workdir", None, "A run directory written by launch.run.", required=True)
_TRAINED_AT = flags.DEFINE_string(
    "trained_at", None, "The commit that trained the run (default: this checkout's).")
_POSE_DATA_DIR = flags.DEFINE_string(
    "pose_data_dir", None, "The grasp library and pose prior the run was trained with "
    "(grasp_library.npz, pose_prior.msgpack; default: the package's).")
_POLICIES_DIR = flags.DEFINE_string(
    "policies_dir", shipped.POLICIES_DIR, "Where shipped policies live (default: the package's).")


def main(argv):
    console.quiet_unless_verbose()
    if len(argv) > 1:
        sys.exit(f"launch.ship: error: unexpected arguments {argv[1:]}")
    try:
        print(shipped.export_policy(_WORKDIR.value, _POLICIES_DIR.value, _TRAINED_AT.value,
                                    _POSE_DATA_DIR.value))
    except (config_lib.UsageError, FileNotFoundError, checkpointing.CheckpointError) as error:
        print(f"launch.ship: error: {error}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    app.run(main)
