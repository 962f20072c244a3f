"""ArmIK.solve as at commit 11b6ce4 (np.r_, damping built per iteration) against the current one,
on 200 random hammer targets: times and bitwise equality of the joint targets.

Run from the repository root (needs git): PYTHONPATH=. python results/ik_speedup/ik_bench.py
"""
import subprocess
import time
import types

import numpy as np

from tdrl_suite import tasks
from tdrl_suite.expert import placement

OLD_COMMIT = "11b6ce4"
old_source = subprocess.run(["git", "show", f"{OLD_COMMIT}:tdrl_suite/expert/placement.py"],
                            check=True, capture_output=True, text=True).stdout
old_placement = types.ModuleType("placement_at_" + OLD_COMMIT)
exec(compile(old_source, old_placement.__name__, "exec"), old_placement.__dict__)

env = tasks.load("relocate_hammer", seed=0)
env.reset()
new_ik = placement.ArmIK(env.physics, env.task.hand)
old_ik = old_placement.ArmIK(env.physics, env.task.hand)
rng = np.random.default_rng(0)
targets = [(new_ik.initial_site_position + rng.uniform(-0.15, 0.15, 3), rng.uniform(-1, 0.8))
           for _ in range(200)]
for _ in range(3):
    t0 = time.perf_counter()
    old = [old_ik.solve(p, y) for p, y in targets]
    t1 = time.perf_counter()
    new = [new_ik.solve(p, y) for p, y in targets]
    t2 = time.perf_counter()
    equal = all(np.array_equal(a, b) for a, b in zip(old, new))
    print(f"old {t1 - t0:.3f}s new {t2 - t1:.3f}s ratio new/old {(t2 - t1) / (t1 - t0):.3f} "
          f"bitwise equal {equal}")
