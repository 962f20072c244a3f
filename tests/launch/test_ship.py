"""launch.ship and launch.evaluate --shipped: a run's policy shipped and evaluated without its workdir."""

import json
import os
import shutil

import pytest

from tdrl_suite.experiments import run_experiment, shipped
from tests.launch.conftest import TINY_TASK, launch


def test_a_shipped_policy_evaluates_as_its_workdir_does(tiny_run, tmp_path):
    workdir = str(tmp_path / "run")
    shutil.copytree(tiny_run[0], workdir)
    policies = str(tmp_path / "policies")
    result = launch("ship", f"--workdir={workdir}", f"--policies_dir={policies}", "--trained_at=abc1234")
    assert result.returncode == 0, result.stderr[-3000:]
    assert shipped.shipped_tasks(policies) == [TINY_TASK]
    with open(os.path.join(policies, TINY_TASK, shipped.PROVENANCE_FILE)) as f:
        provenance = json.load(f)
    assert provenance["iteration"] == 2 and provenance["trained_at_commit"] == "abc1234"
    # NPG has no pose conditioner, so no grasp library or prior travels with its policy.
    assert not os.path.exists(os.path.join(policies, TINY_TASK, "pose_prior.msgpack"))

    from_workdir = run_experiment.evaluate_workdir(workdir, episodes=3, seed=1)
    output = str(tmp_path / "shipped_eval")
    from_package = launch("evaluate", f"--shipped={TINY_TASK}", f"--policies_dir={policies}",
                          f"--output_dir={output}", "--episodes=3", "--seed=1")
    assert from_package.returncode == 0, from_package.stderr[-3000:]
    shipped_summary = json.loads(from_package.stdout.strip().splitlines()[-1])
    assert shipped_summary == from_workdir  # Same held-out episodes, same deterministic policy.
    with open(os.path.join(output, "eval.json")) as f:
        assert json.load(f) == shipped_summary


def test_an_unknown_task_names_the_shipped_ones_and_a_damaged_file_is_refused(tiny_run, tmp_path):
    policies = str(tmp_path / "policies")
    shipped.export_policy(tiny_run[0], policies, trained_at="abc1234")
    result = launch("evaluate", "--shipped=relocate_teapot", f"--policies_dir={policies}")
    assert result.returncode == 2
    assert result.stderr.strip().splitlines()[-1] == (
        f"launch.evaluate: error: no shipped policy for 'relocate_teapot'; shipped: {TINY_TASK}")

    policy_file = os.path.join(policies, TINY_TASK, shipped.POLICY_FILE)
    with open(policy_file, "r+b") as f:
        f.truncate(os.path.getsize(policy_file) // 2)
    with pytest.raises(shipped.ShippedPolicyError, match="is not a policy of its config's network"):
        shipped.evaluate_shipped(TINY_TASK, str(tmp_path / "out"), episodes=1, policies_dir=policies)


@pytest.mark.parametrize("flags, message", [
    (("--workdir=runs/x", f"--shipped={TINY_TASK}"), "give exactly one of --workdir and --shipped"),
    (("--workdir=runs/x", "--output_dir=out"), "--output_dir goes with --shipped"),
])
def test_evaluate_rejects_conflicting_sources(flags, message):
    result = launch("evaluate", *flags)
    assert result.returncode == 2
    assert message in result.stderr.strip().splitlines()[-1]


@pytest.mark.parametrize("task", shipped.shipped_tasks())
def test_every_shipped_policy_relocates_its_object(task, tmp_path):
    """The package's own policies: 5 held-out episodes each (the shipped runs scored >= 0.9 on 100)."""
    summary = shipped.evaluate_shipped(task, str(tmp_path), episodes=5)
    assert summary["success_rate"] >= 0.8, summary
    seed, frames = shipped.film_success(task, frames=3, max_episodes=5)
    assert len(frames) == 3 and frames[0].shape == frames[-1].shape
    assert not (frames[0] == frames[-1]).all()  # The object moved between reset and the end.


def test_filmstrip_refuses_a_policy_that_relocates_nothing(tiny_run, tmp_path):
    policies = str(tmp_path / "policies")
    shipped.export_policy(tiny_run[0], policies, trained_at="abc1234")
    result = launch("filmstrip", f"--policies_dir={policies}", "--max_episodes=2",
                    f"--output={tmp_path / 'strip.png'}")
    assert result.returncode == 2
    assert result.stderr.strip().splitlines()[-1] == (
        f"launch.filmstrip: error: the shipped {TINY_TASK} policy relocated none of its "
        "first 2 held-out episodes")
    assert not os.path.exists(tmp_path / "strip.png")
