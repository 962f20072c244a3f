"""launch.run gives the same run whichever backend samples the episodes (slow: starts Ray)."""

import os

import numpy as np
import pytest

from tdrl_suite.experiments import metrics
from tests.launch.conftest import launch

ARGS = ["--task=dmc:cartpole-balance", "--num_iterations=3", "--num_episodes=4", "--horizon=30",
        "--eval_every=0", "--video_every=0"]


@pytest.mark.slow
def test_multiprocess_and_ray_runs_match_the_local_run(tmp_path):
    curves = {}
    for backend in ("local", "multiprocess", "ray"):
        workdir = str(tmp_path / backend)
        actors = "1" if backend == "local" else "2"
        result = launch("run", *ARGS, f"--backend={backend}", f"--num_actors={actors}",
                        f"--workdir={workdir}", timeout=300)
        assert result.returncode == 0, result.stderr[-3000:]
        rows = metrics.read_metrics(os.path.join(workdir, metrics.METRICS_FILE))
        curves[backend] = [(r["episode_return_mean"], r["kl"]) for r in rows]
    np.testing.assert_allclose(curves["multiprocess"], curves["local"], rtol=1e-5)
    np.testing.assert_allclose(curves["ray"], curves["local"], rtol=1e-5)
