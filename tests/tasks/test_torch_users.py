"""A PyTorch RL library on the Gymnasium adapter, whichever is imported first (slow: loads torch).

Needs the `torch` extra (`pip install -e ".[dev,torch]"`); skipped without it.
"""

import subprocess
import sys

import pytest

SCRIPT = """
import sys
if sys.argv[1] == "torch_first":
    import torch
from tdrl_suite import tasks
from stable_baselines3 import PPO
from stable_baselines3.common.env_checker import check_env

env = tasks.as_gymnasium(tasks.load("relocate_apple", horizon=50))
check_env(env)
model = PPO("MlpPolicy", env, n_steps=64, batch_size=32, n_epochs=1, seed=0)
model.learn(128)
print("trained", model.num_timesteps)
"""


@pytest.mark.slow
@pytest.mark.parametrize("order", ["tdrl_suite_first", "torch_first"])
def test_stable_baselines3_ppo_trains_on_a_relocate_task(order):
    pytest.importorskip("stable_baselines3")
    # A subprocess: the failure this guards against is a segfault when triton loads.
    result = subprocess.run([sys.executable, "-c", SCRIPT, order], capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    assert result.stdout.strip().splitlines()[-1] == "trained 128"
