"""Trained policies shipped inside the package, so a user can watch one without training.

A shipped policy is a directory ``tdrl_suite/data/policies/<task>/`` holding the run's
``config.json`` (the same file as in its workdir), ``policy.msgpack`` (the policy's
parameters, input standardisation included, as ``flax.serialization.to_bytes`` writes
them), ``provenance.json`` (the run, its iteration, the commit that trained it and
its held-out evaluation) and, for the agents with a pose conditioner, the grasp library
and pose prior it was trained with (``tdrl.POSE_DATA_FILES``): the policy observes the
prior's pose, so it acts with the same data when the package's are regenerated.
``launch.ship`` writes one from a workdir; ``launch.evaluate --shipped=<task>`` evaluates it
on the run's own held-out episodes.
"""

import json
import os
import subprocess

import flax.serialization
import jax
import numpy as np

from tdrl_suite import atomic
from tdrl_suite.agents import tdrl
from tdrl_suite.experiments import evaluation, run_experiment
from tdrl_suite.experiments import config as config_lib

DATA_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data")
POLICIES_DIR = os.path.join(DATA_DIR, "policies")
POLICY_FILE = "policy.msgpack"
PROVENANCE_FILE = "provenance.json"


class ShippedPolicyError(ValueError):
    """A shipped policy's file does not hold the network its config builds."""


def shipped_tasks(policies_dir: str = POLICIES_DIR) -> list[str]:
    """Tasks with a complete shipped policy, sorted."""
    if not os.path.isdir(policies_dir):
        return []
    return sorted(name for name in os.listdir(policies_dir)
                  if all(os.path.exists(os.path.join(policies_dir, name, f))
                         for f in (config_lib.CONFIG_FILE, POLICY_FILE, PROVENANCE_FILE)))


def _commit() -> str:
    """The checkout's commit, marked when tracked files differ from it ('unknown' outside git)."""
    here = os.path.dirname(os.path.abspath(__file__))
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=here, check=True,
                                capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                               check=True, capture_output=True, text=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return commit + (" (with uncommitted changes)" if dirty else "")


def export_policy(workdir: str, policies_dir: str = POLICIES_DIR, trained_at: str | None = None,
                  pose_data_dir: str | None = None) -> str:
    """Writes the newest checkpoint's policy of ``workdir`` as its task's shipped policy.

    ``trained_at`` names the commit that trained the run (default: this checkout's, which
    is right only when the run was trained here unchanged); ``pose_data_dir`` holds the
    grasp library and pose prior it was trained with (default: the package's, right under
    the same condition), copied beside the policy. The evaluations found in the workdir
    (``eval*.json``) go into the provenance. Returns the shipped directory.
    """
    run_config, _, _, learner = run_experiment.latest_learner(workdir)
    if run_config.is_dmc:
        raise config_lib.UsageError(f"only Relocate policies are shipped, not {run_config.task!r}")
    (policy,) = learner.get_variables(["policy"])
    target = os.path.join(policies_dir, run_config.task)
    os.makedirs(target, exist_ok=True)
    evaluations = {}
    for name in sorted(os.listdir(workdir)):
        if name.startswith("eval") and name.endswith(".json"):
            with open(os.path.join(workdir, name)) as f:
                evaluations[name] = json.load(f)
    with atomic.atomic_open(os.path.join(target, POLICY_FILE)) as f:
        f.write(flax.serialization.to_bytes(policy))
    config_lib.save_config(target, run_config)
    if run_config.agent != "npg":
        source = pose_data_dir or DATA_DIR
        tdrl.pose_data_paths(source)  # Both files are there, or a clear error.
        for name in tdrl.POSE_DATA_FILES.values():
            with open(os.path.join(source, name), "rb") as f, \
                    atomic.atomic_open(os.path.join(target, name)) as out:
                out.write(f.read())
    config_lib.write_json_atomically(os.path.join(target, PROVENANCE_FILE), {
        "run": os.path.basename(os.path.normpath(workdir)), "run_name": run_config.run_name(),
        "iteration": learner.version, "trained_at_commit": trained_at or _commit(),
        "evaluations": evaluations})
    return target


def _shapes(tree):
    return jax.tree.map(lambda leaf: (leaf.shape, leaf.dtype), tree)


def load_policy(task: str, policies_dir: str = POLICIES_DIR):
    """(run config, agent setup, environment factory, policy parameters, iteration) of ``task``'s shipped policy."""
    available = shipped_tasks(policies_dir)
    if task not in available:
        raise config_lib.UsageError(
            f"no shipped policy for {task!r}; shipped: {', '.join(available) or 'none'}")
    directory = os.path.join(policies_dir, task)
    run_config, _ = config_lib.load_config(directory)
    pose_data = directory if run_config.agent != "npg" else None
    setup, factory, learner = run_experiment.acting_learner(run_config, pose_data)
    (template,) = learner.get_variables(["policy"])
    path = os.path.join(directory, POLICY_FILE)
    with open(path, "rb") as f:
        try:
            policy = flax.serialization.from_bytes(template, f.read())
        except Exception as error:  # msgpack and flax raise several types for a bad file.
            raise ShippedPolicyError(f"{path} is not a policy of its config's network: {error}") from error
    if _shapes(policy) != _shapes(template):
        raise ShippedPolicyError(f"{path} holds a policy of another network than its config.json builds")
    with open(os.path.join(directory, PROVENANCE_FILE)) as f:
        iteration = json.load(f)["iteration"]
    return run_config, setup, factory, policy, iteration


def film_success(task: str, frames: int, max_episodes: int = 10, seed: int = 0,
                 policies_dir: str = POLICIES_DIR) -> tuple[int, list]:
    """(episode seed, ``frames`` evenly spaced frames, first and last included) of the first
    of ``task``'s held-out episodes that its shipped policy relocates; UsageError if none of
    the first ``max_episodes`` succeeds."""
    if frames < 2:
        raise config_lib.UsageError(f"--frames must be at least 2, got {frames}")
    run_config, setup, factory, policy, _ = load_policy(task, policies_dir)
    evaluator = evaluation.PolicyEvaluator(factory, setup.conditioner_factory)
    for episode_seed in run_experiment.held_out_seeds(run_config, max_episodes, seed):
        (result,), clip = evaluator(policy, [episode_seed], video_episodes=1)
        if result.success:
            picks = np.linspace(0, len(clip.frames) - 1, frames).round().astype(int)
            return episode_seed, [clip.frames[i] for i in picks]
    raise config_lib.UsageError(
        f"the shipped {task} policy relocated none of its first {max_episodes} held-out episodes")


def evaluate_shipped(task: str, output_dir: str, episodes: int, seed: int = 0,
                     video_episodes: int = 0, policies_dir: str = POLICIES_DIR) -> dict:
    """Evaluates ``task``'s shipped policy as ``launch.evaluate`` evaluates its run's workdir."""
    run_experiment.check_evaluation_request(episodes, seed, video_episodes)
    run_config, setup, factory, policy, iteration = load_policy(task, policies_dir)
    return run_experiment.evaluate_policy(run_config, setup, factory, policy, iteration,
                                          output_dir, episodes, seed, video_episodes)
