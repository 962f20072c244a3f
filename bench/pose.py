"""Pose transformer: training time of the shipped recipe, and inference latency.

    python -m bench.pose [--tuples tdrl_suite.models.pose_dataset:load_tuples] [--calls 2000]

Trains the default model exactly as ``python -m launch.train_pose`` does (same configs, 5%
validation split, seed 0) and reports wall and process-CPU seconds until it stops (every
joint's validation RMSE < 5% of its range, or the step budget), compilation included. Then times
``PosePrior.__call__`` on one example and on a batch of 64, after warm-up (medians over
``--calls`` calls), and the jitted network alone, without the prior's input checks.
"""

import argparse
import time

import jax
import numpy as np

from tdrl_suite.models import train_pose
from tdrl_suite.models.pose_transformer import PoseTransformer, PoseTransformerConfig
from tdrl_suite.models.prior import PosePrior


def _latency_us(function, calls, warmup=100):
    for _ in range(warmup):
        function()
    times = []
    for _ in range(calls):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return 1e6 * np.median(times), 1e6 * np.percentile(times, 90)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tuples", default="tdrl_suite.models.pose_dataset:load_tuples",
                        help="module:function returning the tuples of a split")
    parser.add_argument("--calls", type=int, default=2000, help="timed inference calls")
    args = parser.parse_args()

    tuples = train_pose.load_tuple_source(args.tuples)("train")
    train_tuples, val_tuples = train_pose.split_validation(tuples, 0.05, seed=0)
    config = PoseTransformerConfig()
    cpu_start = time.process_time()
    result = train_pose.train(PoseTransformer(config), train_tuples, val_tuples, train_pose.TrainConfig())
    cpu_seconds = time.process_time() - cpu_start
    print(f"training: {len(train_tuples[0])} tuples, {result.steps} steps / {result.epochs} epochs, "
          f"{'criterion met' if result.converged else 'step budget spent'} "
          f"(max val RMSE {100 * result.val_range_error.max():.2f}% of range) in "
          f"{result.seconds:.1f} s wall, {cpu_seconds:.1f} s CPU; "
          f"{1e3 * result.seconds / result.steps:.1f} ms/step overall")

    prior = PosePrior(config, result.variables)
    affordances, reference_poses = tuples[0][:64], tuples[1][:64]
    single = _latency_us(lambda: prior(affordances[0], reference_poses[0]), args.calls)
    batch = _latency_us(lambda: prior(affordances, reference_poses), args.calls)
    network = jax.jit(PoseTransformer(config).apply)
    raw = _latency_us(lambda: network(result.variables, affordances[:1], reference_poses[:1])
                      .block_until_ready(), args.calls)
    for name, (median, p90) in (("PosePrior, one example", single), ("PosePrior, batch of 64", batch),
                                ("jitted network, one example", raw)):
        print(f"latency {name}: median {median:.0f} µs, p90 {p90:.0f} µs")


if __name__ == "__main__":
    main()
