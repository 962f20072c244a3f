"""bench.expert_noise: noise on the mount's rotations costs the camera's expert its grasp."""

import subprocess
import sys

import numpy as np

from bench import expert_noise


def test_noise_on_the_mount_rotations_loses_the_camera_that_clean_actions_relocate():
    seeds = np.random.SeedSequence([0, expert_noise.SEED_STREAM]).generate_state(6)
    clean = expert_noise.success_rate("relocate_camera", seeds, 0.0, "all", expert_noise.PHASES, 0)
    shaken = expert_noise.success_rate("relocate_camera", seeds, 0.3, "mount_rotation",
                                       expert_noise.PHASES, 0)
    assert clean >= 4 / 6 and shaken <= clean - 0.5, (clean, shaken)


def test_an_unknown_action_group_is_refused_with_the_valid_ones():
    result = subprocess.run([sys.executable, "-m", "bench.expert_noise", "--groups=elbow"],
                            capture_output=True, text=True)
    assert result.returncode != 0
    assert "unknown --groups ['elbow']; valid: all, fingers, mount_rotation" in result.stderr
