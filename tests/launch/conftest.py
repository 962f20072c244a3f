"""Fixtures for the launch tests: real subprocesses of the launch commands on tiny budgets."""

import os
import subprocess
import sys

import pytest

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

# The budget of the shared tiny run; launch.sweep with these overrides rebuilds exactly its flags.
TINY_OVERRIDES = {"num_iterations": 2, "num_episodes": 4, "horizon": 20, "eval_every": 1,
                  "eval_episodes": 2, "video_every": 2, "checkpoint_every": 1}
TINY_TASK = "relocate_camera"
FINAL_EVAL_EPISODES = 3


def launch(module: str, *args: str, timeout: float = 240) -> subprocess.CompletedProcess:
    """Runs ``python -m launch.<module> args`` from the repository root; returns its result."""
    return subprocess.run([sys.executable, "-m", f"launch.{module}", *args], cwd=REPO_ROOT,
                          capture_output=True, text=True, timeout=timeout)


def tiny_run_args(seed: int = 0) -> list[str]:
    """Flags in the order launch.sweep writes them for the tiny budget."""
    return [f"--task={TINY_TASK}", "--agent=npg", f"--seed={seed}", "--preset=quick",
            *(f"--{k}={v}" for k, v in sorted(TINY_OVERRIDES.items()))]


@pytest.fixture(scope="session")
def sweep_dir(tmp_path_factory):
    return str(tmp_path_factory.mktemp("sweep"))


@pytest.fixture(scope="session")
def tiny_run(sweep_dir):
    """A finished 2-iteration Relocate run (workdir named as launch.sweep names it) and its output."""
    workdir = os.path.join(sweep_dir, f"{TINY_TASK}_npg_0")
    result = launch("run", *tiny_run_args(), f"--workdir={workdir}")
    assert result.returncode == 0, result.stderr[-3000:]
    return workdir, result
