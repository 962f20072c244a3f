"""A strip of frames of a successful held-out episode per shipped policy, as one PNG.

    python -m launch.filmstrip [--tasks=all] [--frames=5] [--output=results/shipped_episodes.png]

Each row is one task's shipped policy (``launch.evaluate --shipped``) on the first of its
held-out episodes that it relocates: ``--frames`` frames of the side camera from reset to
the episode's end, the target marked and the predicted pose's inset drawn as in the
evaluation video. Prints the output path and each row's episode seed.
"""

import sys

from absl import app, flags
from matplotlib.figure import Figure

from launch import console
from tdrl_suite import atomic
from tdrl_suite.experiments import config as config_lib, shipped

_TASKS = flags.DEFINE_list("tasks", ["all"], "Shipped tasks, one row each ('all': every shipped task).")
_FRAMES = flags.DEFINE_integer("frames", 5, "Frames per row, evenly spaced over the episode.")
_MAX_EPISODES = flags.DEFINE_integer(
    "max_episodes", 10, "Held-out episodes tried per task before giving up on a success.")
_OUTPUT = flags.DEFINE_string("output", "results/shipped_episodes.png", "Where to write the PNG.")
_POLICIES_DIR = flags.DEFINE_string("policies_dir", shipped.POLICIES_DIR, "Where the shipped policies are.")


def main(argv):
    console.quiet_unless_verbose()
    if len(argv) > 1:
        sys.exit(f"launch.filmstrip: error: unexpected arguments {argv[1:]}")
    try:
        available = shipped.shipped_tasks(_POLICIES_DIR.value)
        tasks = available if _TASKS.value == ["all"] else _TASKS.value
        if not tasks:
            raise config_lib.UsageError(f"no policy is shipped in {_POLICIES_DIR.value}")
        rows = [(task, *shipped.film_success(task, _FRAMES.value, _MAX_EPISODES.value,
                                              policies_dir=_POLICIES_DIR.value)) for task in tasks]
    except config_lib.UsageError as error:
        print(f"launch.filmstrip: error: {error}", file=sys.stderr)
        sys.exit(2)
    height, width = rows[0][2][0].shape[:2]
    figure = Figure(figsize=(_FRAMES.value * width / 100, len(rows) * (height + 24) / 100))
    axes = figure.subplots(len(rows), _FRAMES.value, squeeze=False)
    figure.subplots_adjust(left=0, right=1, bottom=0, top=1 - 24 / (len(rows) * (height + 24)),
                           wspace=0.02, hspace=24 / height)
    for row, (task, seed, frames) in zip(axes, rows):
        for column, (axis, frame) in enumerate(zip(row, frames)):
            axis.imshow(frame)
            axis.set_axis_off()
            if column == 0:
                axis.set_title(f"{task} (held-out episode {seed})", loc="left", fontsize=9)
    with atomic.atomic_path(_OUTPUT.value, suffix=".png") as temporary:
        figure.savefig(temporary, format="png", dpi=100)
    print(_OUTPUT.value)
    for task, seed, _ in rows:
        print(f"{task}: episode seed {seed}")


if __name__ == "__main__":
    app.run(main)
