"""No task diverges under the worst action pattern of the battery (``python -m bench.stability``)."""

import json
import os
import subprocess
import sys

import pytest

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _battery(*args: str) -> tuple[dict, str]:
    """The battery's JSON last line and its report, run as its documented command."""
    result = subprocess.run([sys.executable, "-m", "bench.stability", "--patterns=bang_bang", *args],
                            cwd=REPO_ROOT, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    return json.loads(result.stdout.strip().splitlines()[-1]), result.stdout


@pytest.mark.slow  # About 35 s; the Euler test below keeps the battery itself in the default suite.
def test_bang_bang_actions_never_diverge():
    # Under Euler, 50 bang-bang episodes diverged 1-7 times on four of the six tasks.
    summary, report = _battery("--episodes=50")
    assert summary["episodes_per_pattern"] == 50 and len(summary["divergent_episodes"]) == 6
    assert all(counts == {"bang_bang": 0} for counts in summary["divergent_episodes"].values()), report


def test_the_battery_finds_the_divergences_of_the_euler_integrator():
    summary, report = _battery("--episodes=10", "--tasks=relocate_hammer", "--integrator=euler")
    assert summary["divergent_episodes"]["relocate_hammer"]["bang_bang"] > 0
    assert "runaway from step" in report
