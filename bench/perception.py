"""Latency of `perception.perceive`, render to affordances, and of each of its stages.

    python -m bench.perception [--repeats 20] [--tasks relocate_banana ...]

For each task, `--resets` episode starts; at each, `perceive` runs `--repeats` times
(median kept), then each stage runs alone the same number of times. Prints medians
over all starts, in milliseconds, per task and overall: wall time of the whole call
and of each stage, and the CPU time of the whole call.
"""

import argparse
import time

import numpy as np

from tdrl_suite import perception, tasks
from tdrl_suite.perception import affordance, camera as camera_lib, pipeline, pointcloud

STAGES = ("total", "total_cpu", "render", "segment", "cloud", "affordances")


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


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(tasks.ALL_TASKS), choices=tasks.ALL_TASKS)
    parser.add_argument("--resets", type=int, default=5)
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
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
