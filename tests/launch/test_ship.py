"""launch.ship and launch.evaluate --shipped: a run's policy shipped and evaluated without its workdir."""

import json
import os
import shutil

import pytest

from tdrl_suite.experiments import shipped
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

    from_workdir = launch("evaluate", f"--workdir={workdir}", "--episodes=3", "--seed=1")
    output = str(tmp_path / "shipped_eval")
    from_package = launch("evaluate", f"--shipped={TINY_TASK}", f"--policies_dir={policies}",
                          f"--output_dir={output}", "--episodes=3", "--seed=1")
    assert from_workdir.returncode == 0 and from_package.returncode == 0, from_package.stderr[-3000:]
    workdir_summary = json.loads(from_workdir.stdout.strip().splitlines()[-1])
    shipped_summary = json.loads(from_package.stdout.strip().splitlines()[-1])
    assert shipped_summary == workdir_summary  # Same held-out episodes, same deterministic policy.
    with open(os.path.join(output, "eval.json")) as f:
        assert json.load(f) == shipped_summary


def test_evaluate_names_the_shipped_tasks_for_an_unknown_one_and_refuses_a_damaged_file(tiny_run, tmp_path):
    policies = str(tmp_path / "policies")
    shipped.export_policy(tiny_run[0], policies, trained_at="abc1234")
    result = launch("evaluate", "--shipped=relocate_teapot", f"--policies_dir={policies}")
    assert result.returncode == 2
    assert result.stderr.strip().splitlines()[-1] == (
        f"launch.evaluate: error: no shipped policy for 'relocate_teapot'; shipped: {TINY_TASK}")

    policy_file = os.path.join(policies, TINY_TASK, shipped.POLICY_FILE)
    with open(policy_file, "r+b") as f:
        f.truncate(os.path.getsize(policy_file) // 2)
    result = launch("evaluate", f"--shipped={TINY_TASK}", f"--policies_dir={policies}",
                    f"--output_dir={tmp_path / 'out'}", "--episodes=1")
    assert result.returncode == 2
    assert f"{policy_file} is not a policy of its config's network" in result.stderr
    assert "Traceback" not in result.stderr


@pytest.mark.parametrize("flags, message", [
    ((), "give exactly one of --workdir and --shipped"),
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
