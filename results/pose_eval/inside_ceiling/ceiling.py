"""The inside fraction that a run-time distribution equal to the library's would give.

    MUJOCO_GL=egl PYTHONPATH=. python results/pose_eval/inside_ceiling/ceiling.py [objects...]

`bench.perception --distribution` counts the run-time affordances inside the 1-99 % box of
the library's training tuples, in all seven prior features at once. Even when both come
from one distribution, part of it lies outside: each feature's box leaves out 2 % of its
own training tuples, and the features' tails do not all fall on the same affordances.
This measures that ceiling per object: perceive `SCENES` scenes of the task's own resets
exactly as the T-DRL conditioner does (`perception.perceive`, `prior_inputs`), then, over
`SPLITS` random splits, build the box from `--library_scenes` scenes (default 80, as many
as the training grasps of a 100-grasp library; the 300-grasp library has 240) and count
`RUN_TIME` other scenes (bench.perception's 200 episodes) inside it.

`--placement_margin=M` widens the object's reset range by M metres on every side for the
library's scenes only (run-time scenes stay in the task's range): whether training on
placements wider than the resets raises the fraction.

Scenes are not filtered by whether a grasp holds there (the library keeps only those): the
library of session 35 kept 300 grasps in 300-370 attempts per object, so that filter
removes at most a fifth of the scenes (the camera's).
"""

import argparse

import numpy as np

from bench import perception as bench_perception
from tdrl_suite import perception, tasks
from tdrl_suite.expert.grasps import NUM_PERCEIVED
from tdrl_suite.models import prior_inputs
from tdrl_suite.tasks import relocate

SCENES, SPLITS, LIBRARY, RUN_TIME = 1000, 200, 80, 200


def perceive_scenes(object_name, count, seed, margin=0.0):
    """(count, NUM_PERCEIVED, 7): the prior's features of the affordances perceived in `count` resets."""
    env = tasks.load(f"relocate_{object_name}", seed=seed)
    rng = np.random.default_rng(seed)
    (x_low, x_high), (y_low, y_high) = relocate.OBJECT_X_RANGE, relocate.OBJECT_Y_RANGE
    scenes = []
    while len(scenes) < count:
        env.reset()
        if margin:
            prop = env.task.prop
            xy = [rng.uniform(x_low - margin, x_high + margin), rng.uniform(y_low - margin, y_high + margin)]
            prop.set_pose(env.physics, position=[*xy, prop.spec.rest_height],
                          quaternion=prop.spec.resting_quaternion(rng.uniform(-np.pi, np.pi)))
            env.physics.forward()
        try:
            percept = perception.perceive(env.physics, num_affordances=NUM_PERCEIVED, seed=rng)
        except perception.PerceptionError:
            continue
        affordances = prior_inputs.prior_affordances(percept, NUM_PERCEIVED)
        scenes.append(bench_perception.prior_features(affordances, "periodic"))
    return np.stack(scenes)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("objects", nargs="*", default=list(tasks.OBJECT_NAMES))
    parser.add_argument("--placement_margin", type=float, default=0.0)
    parser.add_argument("--library_scenes", type=int, default=LIBRARY, help="scenes the box is built from")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    print(f"{'object':12s} {'mean':>6s} {'std':>6s} {'p5':>6s} {'p95':>6s} {'P(>=0.95)':>9s}"
          f"   (inside fraction over {SPLITS} splits: {args.library_scenes} library scenes, {RUN_TIME} run-time"
          f" scenes; library placement margin {args.placement_margin} m)")
    for name in args.objects:
        run_time = perceive_scenes(name, SCENES, args.seed)
        library = (perceive_scenes(name, SCENES, args.seed + 1000, args.placement_margin)
                   if args.placement_margin else run_time)
        rng = np.random.default_rng([args.seed, 1])
        fractions = []
        for _ in range(SPLITS):
            order = rng.permutation(SCENES)
            run_rows = order[:RUN_TIME]
            library_rows = order[RUN_TIME:RUN_TIME + args.library_scenes]
            features = library.shape[-1]
            box = bench_perception.percentile_box(library[library_rows].reshape(-1, features), "periodic")
            fractions.append(bench_perception.inside_fractions(run_time[run_rows].reshape(-1, features), box)[-1])
        fractions = np.array(fractions)
        print(f"{name:12s} {fractions.mean():6.3f} {fractions.std():6.3f} {np.percentile(fractions, 5):6.3f}"
              f" {np.percentile(fractions, 95):6.3f} {(fractions >= 0.95).mean():9.2f}", flush=True)


if __name__ == "__main__":
    main()
