"""How the scripted expert's success falls with Gaussian noise on groups of its actions.

    python -m bench.expert_noise --task=relocate_camera [--episodes=150] [--noise=0.05]
        [--groups=all,fingers,mount_translation,mount_rotation] [--phases=approach,...]

A clone acts like the expert plus small errors, and the RL phase explores with Gaussian
noise, so an expert whose grasp is lost to small perturbations of some actuators predicts
clones and stochastic policies that fail as often. For each group the expert runs
``--episodes`` episodes with noise of standard deviation ``--noise`` (normalised [-1, 1]
action units, clipped) on that group's actions only, in the expert's ``--phases`` (default:
all), and once without noise. The episodes' seeds are ``bench.expert_noise``'s own stream,
the same for every group, and the noise stream is seeded too.
The last line is one JSON object: ``{"success": {group: rate}, "episodes": N, "noise": s}``
with the clean run as group ``none``.
"""

import json

from absl import app, flags
import numpy as np

from tdrl_suite import tasks
from tdrl_suite.agents import reseed_environment
from tdrl_suite.expert import demos
from tdrl_suite.tasks import joints

_ARM, _WRIST = len(joints.ARM_JOINTS), len(joints.WRIST_JOINTS)
GROUPS = {  # Slices of the 30 actions in `joints.ACTUATED_JOINTS` order.
    "all": slice(0, None),
    "mount_translation": slice(0, 3),  # ARTx, ARTy, ARTz.
    "mount_rotation": slice(3, _ARM),  # ARRx, ARRy, ARRz.
    "wrist": slice(_ARM, _ARM + _WRIST),
    "fingers": slice(_ARM + _WRIST, None),
}
PHASES = ("approach", "descend", "settle", "close", "carry")
SEED_STREAM = 0xE0  # Episode seeds: SeedSequence([seed, SEED_STREAM]).

_TASK = flags.DEFINE_enum("task", "relocate_camera", tasks.ALL_TASKS, "Relocate task.")
_EPISODES = flags.DEFINE_integer("episodes", 150, "Episodes per group.", lower_bound=1)
_NOISE = flags.DEFINE_float("noise", 0.05, "Noise standard deviation (normalised actions).",
                            lower_bound=0.0)
_GROUPS = flags.DEFINE_list("groups", ["all", "fingers", "mount_translation", "mount_rotation"],
                            f"Action groups to perturb, of {sorted(GROUPS)}.")
_PHASES = flags.DEFINE_list("phases", list(PHASES), f"Expert phases with noise, of {PHASES}.")
_SEED = flags.DEFINE_integer("seed", 0, "Seed of the episode and noise streams.")


def success_rate(task_name, seeds, noise, group, phases, noise_seed) -> float:
    """The expert's success over ``seeds`` with noise on ``group`` during ``phases``."""
    env = tasks.load(task_name, seed=0)
    rng = np.random.default_rng(noise_seed)
    successes = []
    for seed in seeds:
        reseed_environment(env, seed)
        timestep = env.reset()
        expert = demos.ScriptedPolicy(env)
        expert.reset(timestep)
        while not timestep.last():
            action = expert(timestep)
            if noise and expert.phase in phases:
                perturbation = np.zeros_like(action)
                perturbation[GROUPS[group]] = noise * rng.standard_normal(action.shape)[GROUPS[group]]
                action = np.clip(action + perturbation, -1.0, 1.0)
            timestep = env.step(action)
        successes.append(bool(env.task.episode_success()))
    return float(np.mean(successes))


def main(argv):
    del argv
    unknown = sorted(set(_GROUPS.value) - set(GROUPS))
    if unknown:
        raise app.UsageError(f"unknown --groups {unknown}; valid: {', '.join(sorted(GROUPS))}")
    unknown = sorted(set(_PHASES.value) - set(PHASES))
    if unknown:
        raise app.UsageError(f"unknown --phases {unknown}; valid: {', '.join(PHASES)}")
    seeds = np.random.SeedSequence([_SEED.value, SEED_STREAM]).generate_state(_EPISODES.value)
    results = {"none": success_rate(_TASK.value, seeds, 0.0, "all", PHASES, _SEED.value)}
    print(f"{_TASK.value}: no noise {results['none']:.2f}", flush=True)
    for group in _GROUPS.value:
        results[group] = success_rate(_TASK.value, seeds, _NOISE.value, group, _PHASES.value,
                                      _SEED.value)
        print(f"{_TASK.value}: noise {_NOISE.value} on {group} during {','.join(_PHASES.value)}: "
              f"{results[group]:.2f}", flush=True)
    print(json.dumps({"success": results, "episodes": _EPISODES.value, "noise": _NOISE.value}))


if __name__ == "__main__":
    app.run(main)
