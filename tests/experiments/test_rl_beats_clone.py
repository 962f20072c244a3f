"""The default recipe's RL phase improves on its behaviour clone (slow: 17 min on 2 busy cores).

A short run of the main command's recipe (``tdrl_dapg``) on the apple, with 50 demonstrations
instead of 1000 so that the clone leaves room to improve (with 1000, seed 1 clones to
0.98 / 0.96). Its metrics' row 0 is the clone's evaluation and its last row the trained
policy's, on the same 50 held-out episodes. The floors come from the calibration runs `cal_apple_d50_s<seed>`
(results/README.md, 'A slow test of the RL phase'): the gain shows over the three seeds
together, not on every seed's success rate (one loses 0.04 of it), so the test averages them.
"""

import os

import numpy as np
import pytest

from tdrl_suite.experiments import config as config_lib, metrics, run_experiment

SEEDS = (0, 1, 2)
BUDGET = {"num_iterations": 15, "num_episodes": 48, "eval_every": 5, "eval_episodes": 50,
          "video_every": 0, "checkpoint_every": 15}


@pytest.mark.slow
def test_rl_phase_beats_its_clone_on_relocate_apple(tmp_path):
    clone, trained, clone_return, trained_return = [], [], [], []
    for seed in SEEDS:
        run_config = config_lib.make_config(
            "relocate_apple", None, seed, "quick", None, BUDGET, {"num_demonstrations": 50},
            backend="multiprocess", num_actors=2)
        workdir = str(tmp_path / f"seed_{seed}")
        run_experiment.run(run_config, workdir, log=lambda line: None)
        rows = metrics.read_metrics(os.path.join(workdir, metrics.METRICS_FILE))
        assert rows[0]["iteration"] == 0 and rows[-1]["iteration"] == BUDGET["num_iterations"]
        clone.append(rows[0]["eval_success_rate"])
        trained.append(rows[-1]["eval_success_rate"])
        clone_return.append(rows[0]["eval_return_mean"])
        trained_return.append(rows[-1]["eval_return_mean"])
    report = dict(clone=clone, trained=trained, clone_return=clone_return,
                  trained_return=trained_return)
    # The return is the objective RL climbs, so it is the first thing a broken update loses;
    # the success floor sits below the calibration runs' mean with room for their noise.
    assert np.mean(trained_return) > np.mean(clone_return), report
    assert np.mean(trained) >= np.mean(clone), report
    assert np.mean(trained) >= 0.7, report
