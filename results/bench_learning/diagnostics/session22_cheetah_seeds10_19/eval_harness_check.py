"""Scores NPG's final cheetah-run policies on bench/trpo_reference.py's evaluation episodes.

    PYTHONPATH=<repository root> python eval_harness_check.py /tmp/bench_ch20/npg 10 11 ... 19

Reads each `<npg_dir>/cheetah-run_<seed>` training's newest checkpoint (not kept in the
repository) and runs its deterministic policy on the 10 episodes that TRPO's evaluation
of the same seed uses (its environment seeded from SeedSequence([seed, 1])), beside the
return that launch.run's own evaluation recorded; a bias of either evaluation would show.
"""
import csv
import os
import sys

os.environ.setdefault("MUJOCO_GL", "disable")  # Nothing renders.

import jax
import numpy as np
from dm_control import suite

from tdrl_suite.agents.npg.acting import policy_forward
from tdrl_suite.experiments import run_experiment

TRPO_EVALUATION_STREAM = 1  # bench/trpo_reference.py's EVALUATION_STREAM.


def trpo_episodes_return(params, seed: int, episodes: int = 10) -> float:
    evaluation_seed = int(np.random.SeedSequence([seed, TRPO_EVALUATION_STREAM]).generate_state(1)[0])
    env = suite.load("cheetah", "run", task_kwargs={"random": evaluation_seed})
    returns = []
    for _ in range(episodes):
        timestep, total = env.reset(), 0.0
        while not timestep.last():
            observation = np.concatenate([np.ravel(v) for v in timestep.observation.values()])
            mean, _ = policy_forward(params, observation.astype(np.float32))
            timestep = env.step(np.clip(mean, -1.0, 1.0))
            total += timestep.reward
        returns.append(total)
    return float(np.mean(returns))


def main(npg_dir: str, seeds: list[int]):
    ours, theirs = [], []
    for seed in seeds:
        workdir = os.path.join(npg_dir, f"cheetah-run_{seed}")
        _, _, _, learner = run_experiment.latest_learner(workdir)
        params = jax.tree_util.tree_map(np.asarray, learner.get_variables(["policy"])[0])
        rows = [r for r in csv.DictReader(open(os.path.join(workdir, "metrics.csv"))) if r["eval_return_mean"]]
        ours.append(float(rows[-1]["eval_return_mean"]))
        theirs.append(trpo_episodes_return(params, seed))
        print(f"seed {seed}: launch.run's evaluation {ours[-1]:.1f}, TRPO's episodes {theirs[-1]:.1f}", flush=True)
    print(f"mean: launch.run's evaluation {np.mean(ours):.1f}, TRPO's episodes {np.mean(theirs):.1f}")


if __name__ == "__main__":
    main(sys.argv[1], [int(s) for s in sys.argv[2:]])
