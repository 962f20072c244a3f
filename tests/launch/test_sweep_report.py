"""launch.sweep skips finished runs and runs the rest; launch.report builds Table 1 and Figure 4."""

import pytest
import csv
import os
import re

import imageio.v3 as iio

from tests.launch.conftest import FINAL_EVAL_EPISODES, TINY_OVERRIDES, TINY_TASK, launch


@pytest.mark.slow  # ~36 s: two tiny runs trained, killed, resumed and reported.
def test_sweep_resumes_the_grid_and_report_builds_table1_from_two_runs(sweep_dir, tiny_run):
    workdir, _ = tiny_run
    finished = launch("evaluate", f"--workdir={workdir}", f"--episodes={FINAL_EVAL_EPISODES}")
    assert finished.returncode == 0, finished.stderr[-3000:]

    overrides = [f"--{k}={v}" for k, v in TINY_OVERRIDES.items()]
    sweep = launch("sweep", f"--tasks={TINY_TASK}", "--agents=npg", "--seeds=2", f"--sweep_dir={sweep_dir}",
                   f"--final_eval_episodes={FINAL_EVAL_EPISODES}", *overrides, timeout=400)
    assert sweep.returncode == 0, sweep.stdout + sweep.stderr[-3000:]
    assert "1 of 2 runs finished; running 1" in sweep.stdout
    assert f"{TINY_TASK}_npg_1: done" in sweep.stdout
    assert os.path.exists(os.path.join(sweep_dir, f"{TINY_TASK}_npg_1", "eval.json"))

    again = launch("sweep", f"--tasks={TINY_TASK}", "--agents=npg", "--seeds=2", f"--sweep_dir={sweep_dir}",
                   f"--final_eval_episodes={FINAL_EVAL_EPISODES}", *overrides)
    assert again.returncode == 0 and "2 of 2 runs finished; running 0" in again.stdout

    report = launch("report", f"--sweep_dir={sweep_dir}")
    assert report.returncode == 0, report.stderr[-3000:]
    assert "from 2 runs" in report.stdout
    with open(os.path.join(sweep_dir, "table1.md")) as f:
        table = f.read()
    assert "| object | npg |" in table
    assert re.search(r"\| camera \| 0\.0 ± 0\.0 \(2\) \| 81\.2 \| 32\.4 \|", table)
    assert re.search(r"\| mean over objects \| 0\.0 ± 0\.0 \(1\) \| 90\.1 \| 65\.3 \|", table)
    with open(os.path.join(sweep_dir, "table1.csv")) as f:
        rows = list(csv.DictReader(f))
    assert [(r["object"], r["agent"], r["num"]) for r in rows] == [
        ("camera", "npg", "2"), ("mean over objects", "npg", "1")]
    figure = iio.imread(os.path.join(sweep_dir, "figure4.png"))
    assert figure.ndim == 3 and figure.shape[0] > 100
    with open(os.path.join(sweep_dir, "time_to_90.md")) as f:
        assert f"| camera | npg | 1 | {TINY_TASK}_npg_1 | not reached |" in f.read()


def test_sweep_refuses_unknown_names_before_running_anything(tmp_path):
    for args, message in [(["--tasks=relocate_mug"], "unknown task 'relocate_mug'"),
                          (["--agents=npg,ppo"], "unknown agent 'ppo'"),
                          (["--tasks=dmc:cartpole-balance", "--agents=tdrl_dapg"],
                           "agent 'tdrl_dapg' perceives a Relocate object")]:
        result = launch("sweep", *args, f"--sweep_dir={tmp_path / 'sweep'}")
        assert result.returncode == 2 and message in result.stderr, result.stderr
    assert not os.path.exists(tmp_path / "sweep")


def test_sweep_cells_of_the_ablations_name_their_variant_and_pass_its_flags(tmp_path):
    from launch import sweep

    cells = sweep.make_grid(["relocate_apple"], ["tdrl_dapg", "tdrl_dapg_dense", "tdrl_dapg_mean_pose"], 2,
                            str(tmp_path), "quick", {"num_iterations": 3}, 100)
    assert [os.path.basename(cell.workdir) for cell in cells] == [
        "relocate_apple_tdrl_dapg_0", "relocate_apple_tdrl_dapg_1",
        "relocate_apple_tdrl_dapg_dense_0", "relocate_apple_tdrl_dapg_dense_1",
        "relocate_apple_tdrl_dapg_mean_pose_0", "relocate_apple_tdrl_dapg_mean_pose_1"]
    assert "--reward=dense" in cells[2].run_args and "--agent=tdrl_dapg" in cells[2].run_args
    assert "--pose_prior=mean_pose" in cells[5].run_args and "--seed=1" in cells[5].run_args
    assert all(cell.num_iterations == 3 for cell in cells)
