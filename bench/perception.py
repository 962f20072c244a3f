"""Latency of `perception.perceive`, render to affordances, and of each of its stages; or
whether the affordances it gives the pose prior lie where the prior was trained.

    python -m bench.perception [--repeats 20] [--tasks relocate_banana ...]
    python -m bench.perception --distribution [--episodes 200]

Latency: for each task, `--resets` episode starts; at each, `perceive` runs `--repeats`
times (median kept), then each stage runs alone the same number of times. Prints medians
over all starts, in milliseconds, per task and overall: wall time of the whole call
and of each stage, and the CPU time of the whole call.

`--distribution`: at the start of `--episodes` seeded episodes per task, the affordances
that the T-DRL conditioner hands the prior (the conditioner itself is run), as the prior's
network reads them (`pose_transformer.affordance_features` under `--yaw_encoding`, by
default the shipped prior's: the yaw as (cos 2 yaw, sin 2 yaw) when periodic), against the
box between the 1st and 99th percentiles, per feature, of the same features of that
object's training tuples (`pose_dataset`). Prints per task the fraction of affordances
inside the box, in each feature and in all of them; beneath it the same for the library's
held-out test grasps (perceived in scenes of the same resets, so drawn from the training
distribution itself: the fraction a run-time distribution equal to it would give); and, as
its last line, `{"inside_fraction": {object: fraction inside in all features},
"held_out_inside_fraction": {object: ...}, "yaw_encoding": ...}`.
"""

import argparse
import json
import time

import numpy as np

from tdrl_suite import perception, tasks
from tdrl_suite.models.pose_transformer import YAW_ENCODINGS, affordance_features
from tdrl_suite.perception import affordance, camera as camera_lib, pipeline, pointcloud

STAGES = ("total", "total_cpu", "render", "segment", "cloud", "affordances")
FEATURES = {"linear": ("x", "y", "z", "roll", "pitch", "yaw"),
            "periodic": ("x", "y", "z", "roll", "pitch", "cos2yaw", "sin2yaw")}


def _median_ms(function, repeats, clock=time.perf_counter):
    times = []
    for _ in range(repeats):
        start = clock()
        result = function()
        times.append(clock() - start)
    return 1e3 * float(np.median(times)), result


def time_stages(physics, repeats):
    """Median milliseconds of `perceive` and of its stages, called one by one."""
    rng = np.random.default_rng(0)
    camera = camera_lib.make_camera(physics, perception.PERCEPTION_CAMERA)
    timings = {"total": _median_ms(lambda: perception.perceive(physics), repeats)[0],
               # CPU seconds of this process (llvmpipe's threads included): what the
               # wall time would be on an idle machine, where other jobs take no turns.
               "total_cpu": _median_ms(lambda: perception.perceive(physics), repeats,
                                       time.process_time)[0]}
    timings["render"], depth = _median_ms(lambda: camera_lib.render_depth(physics, camera), repeats)

    def segment():
        world = camera.back_project(depth)
        valid = depth < 0.99 * camera.far
        return world, valid, pointcloud.GeometricSegmenter()(world, valid, rng)

    timings["segment"], (world, valid, mask) = _median_ms(segment, repeats)

    def cloud():
        points = pointcloud.voxel_down_sample(world[mask], pipeline.VOXEL_SIZE)
        normals = pointcloud.estimate_normals(points, np.broadcast_to(camera.position, points.shape))
        return points, normals, pointcloud.fit_plane(world[valid & ~mask], rng)[0]

    timings["cloud"], (points, normals, up) = _median_ms(cloud, repeats)
    timings["affordances"] = _median_ms(
        lambda: affordance.GeometricAffordances()(points, normals, up, 5), repeats)[0]
    return timings


# The box is widened by this much per feature (m for positions, rad for angles, 0.02 for
# cos / sin of twice the yaw): a feature the training grasps never vary (roll and pitch of
# grasps from above) would otherwise admit only its exact value, which a perceived grasp
# from above meets only up to rounding.
BOX_MARGIN = {"linear": np.array([0.002, 0.002, 0.002, 0.02, 0.02, 0.02]),
              "periodic": np.array([0.002, 0.002, 0.002, 0.02, 0.02, 0.02, 0.02])}


def prior_features(affordances: np.ndarray, yaw_encoding: str) -> np.ndarray:
    """(n, F) float64: (..., 6) affordances as the prior's network reads them."""
    return affordance_features(np.asarray(affordances, np.float64).reshape(-1, 6), yaw_encoding)


def shipped_yaw_encoding() -> str:
    """How the shipped prior reads the yaw (its checkpoint's config)."""
    from tdrl_suite.models import prior

    return prior.load_checkpoint(prior.SHIPPED_CHECKPOINT)[0].yaw_encoding


def percentile_box(features: np.ndarray, yaw_encoding: str) -> np.ndarray:
    """(2, F): the 1st and 99th percentiles of (n, F) features, widened by `BOX_MARGIN`."""
    margin = BOX_MARGIN[yaw_encoding]
    return np.percentile(features, [1, 99], axis=0) + np.stack([-margin, margin])


def training_box(object_name: str, yaw_encoding: str, libraries=None) -> np.ndarray:
    """(2, F): `percentile_box` of the features of the affordances in the object's
    training tuples."""
    from tdrl_suite.models import pose_dataset

    libraries = pose_dataset.load_libraries() if libraries is None else libraries
    affordances = pose_dataset.make_tuples({object_name: libraries[object_name]}, "train")[0]
    return percentile_box(prior_features(affordances, yaw_encoding), yaw_encoding)


def run_time_affordances(task_name: str, episodes: int, seed: int = 0) -> np.ndarray:
    """(episodes * M, 6): what the T-DRL conditioner gives the prior at episode starts.

    Runs the conditioner itself (`tdrl.PoseConditionerFactory`), so the measurement follows
    whatever conversion it applies. Episodes whose object perception cannot find are left
    out (the conditioner then uses the mean reference pose, not the prior).
    """
    from tdrl_suite.agents.tdrl import PoseConditionerFactory

    env = tasks.load(task_name, seed=seed)
    conditioner = PoseConditionerFactory(task_name.removeprefix("relocate_"))(env)
    rows = []
    for episode in range(episodes):
        timestep = env.reset()
        _, extras = conditioner(timestep, np.random.default_rng([seed, episode]))
        if extras["perceived"]:
            rows.append(extras["affordances"])
    return np.concatenate(rows) if rows else np.zeros((0, 6), np.float32)


def held_out_affordances(library) -> np.ndarray:
    """(M, 6): the perceived affordances of a grasp library's held-out test grasps."""
    return library.perceived_affordances[library.split == "test"].reshape(-1, 6)


def inside_fractions(features: np.ndarray, box: np.ndarray) -> np.ndarray:
    """(F + 1,): the fraction of rows within the box in each feature, then in all of them."""
    inside = (features >= box[0]) & (features <= box[1])
    return np.r_[inside.mean(axis=0), inside.all(axis=1).mean()]


def distribution(task_names, episodes: int, yaw_encoding: str | None = None) -> dict:
    """Prints and returns the inside fractions; ``yaw_encoding`` None: the shipped prior's."""
    from tdrl_suite.models import pose_dataset

    yaw_encoding = shipped_yaw_encoding() if yaw_encoding is None else yaw_encoding
    libraries = pose_dataset.load_libraries()
    print(f"{'task':24s}" + "".join(f"{d:>8s}" for d in FEATURES[yaw_encoding]) + f"{'all':>9s}"
          + f"   (fraction inside the training tuples' 1-99 % box; yaw {yaw_encoding})")
    result, held_out = {}, {}
    for name in task_names:
        object_name = name.removeprefix("relocate_")
        box = training_box(object_name, yaw_encoding, libraries)
        fractions = inside_fractions(prior_features(run_time_affordances(name, episodes), yaw_encoding), box)
        reference = inside_fractions(
            prior_features(held_out_affordances(libraries[object_name]), yaw_encoding), box)
        result[object_name], held_out[object_name] = float(fractions[-1]), float(reference[-1])
        for label, row in ((name, fractions), ("  held-out grasps", reference)):
            print(f"{label:24s}" + "".join(f"{f:8.2f}" for f in row[:-1]) + f"{row[-1]:9.2f}")
    return {"inside_fraction": result, "held_out_inside_fraction": held_out,
            "yaw_encoding": yaw_encoding}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(tasks.ALL_TASKS), choices=tasks.ALL_TASKS)
    parser.add_argument("--resets", type=int, default=5)
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--distribution", action="store_true",
                        help="where run-time affordances lie against the prior's training tuples")
    parser.add_argument("--episodes", type=int, default=200, help="episodes per task (--distribution)")
    parser.add_argument("--yaw_encoding", choices=YAW_ENCODINGS, default=None,
                        help="features the box is drawn in (--distribution; default: the shipped prior's)")
    args = parser.parse_args()
    if args.distribution:
        print(json.dumps(distribution(args.tasks, args.episodes, args.yaw_encoding)))
        return
    print(f"{'task':24s}" + "".join(f"{stage:>12s}" for stage in STAGES) + "   (median ms)")
    overall = []
    for name in args.tasks:
        env = tasks.load(name, seed=0)
        rows = []
        for _ in range(args.resets):
            env.reset()
            perception.perceive(env.physics)  # warm-up: the first render builds GL state
            rows.append([time_stages(env.physics, args.repeats)[stage] for stage in STAGES])
        overall.extend(rows)
        print(f"{name:24s}" + "".join(f"{value:12.1f}" for value in np.median(rows, axis=0)))
    print(f"{'all':24s}" + "".join(f"{value:12.1f}" for value in np.median(overall, axis=0)))


if __name__ == "__main__":
    main()
