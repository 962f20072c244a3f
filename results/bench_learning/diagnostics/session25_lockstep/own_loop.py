"""Experiment: the lockstep's NPG learner in this repository's own collection loop.

``lockstep.py --drive=ours --init=ours`` trains this repository's closest copy of TRPO
(``lockstep.CLOSEST_COPY``, value inputs without time features) from its own initial
weights, collecting through sb3's policy object and evaluating with sb3's ``predict``.
This runs the same learner from the same seed through session 16's ``npg_rollout.py``
loop instead (``NPGActor``'s NumPy forward pass, ``TrajectoryAdder``, 2,048-step rollouts
across episode ends), and evaluates the final policy on the same ten episodes that
``bench/trpo_reference.py`` gives TRPO of that seed. Same seed, same initial weights, same
environment and noise streams: what is left to differ is floating-point detail.

    PYTHONPATH=. .venv-bench/bin/python results/bench_learning/diagnostics/session25_lockstep/own_loop.py SEED OUT
"""

import json
import os
import runpy
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "../../../../bench"))
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

seed, out = int(sys.argv[1]), sys.argv[2]
import trpo_reference as ref  # noqa: E402  (SuiteEnv, the evaluation seed stream)
from tdrl_suite.agents.npg import acting, learning  # noqa: E402
from tdrl_suite.agents.npg import networks as networks_lib  # noqa: E402

networks_lib.value_features = lambda observations, horizon, clip: jnp.clip(observations, -clip, clip)
networks_lib.value_feature_size = lambda observation_size: observation_size

updates = []  # Each update's KL, to set beside the lockstep's "ours_kl".
_step = learning.NPGLearner.step


def _recording_step(self, batch):
    metrics = _step(self, batch)
    updates.append({"kl": metrics["kl"], "value_explained_variance": metrics["value_explained_variance"]})
    return metrics


learning.NPGLearner.step = _recording_step
sys.argv = ["npg_rollout.py", "cheetah-run", str(seed), "2048", out, "observation_clip=1000000.0",
            "scale_value_targets=False", "cg_iterations=15", "line_search_steps=10", "max_kl_factor=0.5"]
scope = runpy.run_path(os.path.join(HERE, "../session16_rollout_layout/npg_rollout.py"), run_name="__main__")

params = scope["learner"].get_variables(["policy"])[0]
params = {"params": {k: np.asarray(v) if not isinstance(v, dict) else {a: np.asarray(b) for a, b in v.items()}
                     for k, v in params["params"].items()}}
evaluation_seed = int(np.random.SeedSequence([seed, ref.EVALUATION_STREAM]).generate_state(1)[0])
env = ref.SuiteEnv("cheetah", "run", evaluation_seed)
returns = []
for _ in range(10):
    observation, _ = env.reset()
    total, done = 0.0, False
    while not done:
        mean, _ = acting.policy_forward(params, observation.astype(np.float32))
        observation, reward, terminated, truncated, _ = env.step(np.clip(mean, -1.0, 1.0))
        total, done = total + reward, terminated or truncated
    returns.append(total)
result = json.load(open(out))
result["final_return_trpo_episodes"] = float(np.mean(returns))
result["updates"] = updates
with open(out, "w") as f:
    json.dump(result, f)
print(json.dumps({"final_return_own_episodes": result["final_return"],
                  "final_return_trpo_episodes": result["final_return_trpo_episodes"]}))
