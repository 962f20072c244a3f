"""No task diverges under the worst action pattern of the battery (bench/stability.py)."""

import pytest

from bench import stability
from tdrl_suite import tasks

EPISODES = 50  # Per task: bang-bang actions diverged in 1-7 of 50 episodes under Euler.


@pytest.mark.parametrize("name", tasks.ALL_TASKS)
def test_bang_bang_actions_never_diverge(name):
    _, _, divergences = stability.run_chunk((name, "bang_bang", 0, EPISODES, 0, None))
    assert not divergences, divergences[0]


def test_the_battery_finds_the_divergences_of_the_euler_integrator():
    # Episodes 0-9 of the same battery, with the integrator the tasks had before.
    _, _, divergences = stability.run_chunk(("relocate_hammer", "bang_bang", 0, 10, 0, "euler"))
    assert divergences
    episode, step, state = divergences[0]
    assert 0 < step < 200 and "runaway from step" in state
