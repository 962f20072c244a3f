"""PosePrior latency of the previous (linear-yaw) and the shipped (periodic) checkpoint, alternating.

    python results/pose_eval/yaw_encoding_seeds/latency.py   # latency.txt (session 29)
The previous checkpoint is read from git (commit 63260c0's tdrl_suite/data/pose_prior.msgpack).
"""
import pathlib
import subprocess
import tempfile
import time

import numpy as np

from tdrl_suite.models import PosePrior, prior

previous = pathlib.Path(tempfile.mkdtemp()) / "linear.msgpack"
previous.write_bytes(subprocess.run(["git", "show", "63260c0:tdrl_suite/data/pose_prior.msgpack"],
                                    check=True, capture_output=True).stdout)
priors = {"linear": PosePrior.load(previous), "periodic": PosePrior.load(prior.SHIPPED_CHECKPOINT)}
rng = np.random.default_rng(0)
inputs = {"one": (rng.normal(size=(5, 6)).astype(np.float32), rng.uniform(0, 1, (4, 22)).astype(np.float32)),
          "batch64": (rng.normal(size=(64, 5, 6)).astype(np.float32),
                      rng.uniform(0, 1, (64, 4, 22)).astype(np.float32))}
for repeat in range(3):
    for encoding, loaded in priors.items():
        for name, (affordances, poses) in inputs.items():
            for _ in range(100):
                loaded(affordances, poses)
            times = []
            for _ in range(1000):
                start = time.perf_counter()
                loaded(affordances, poses)
                times.append(time.perf_counter() - start)
            print(repeat, encoding, name, f"median {1e6 * np.median(times):.0f} us")
