"""The experiments modules on their own: checkpoints, metrics files, video, evaluation seeds, Table 1."""

import csv
import json
import os

import imageio.v3 as iio
import jax
import numpy as np
import pytest

from tdrl_suite.experiments import checkpointing, environments, evaluation, metrics, reporting, video
from tdrl_suite.agents import npg


@pytest.fixture(scope="module")
def learner():
    builder = npg.NPGBuilder(npg.NPGConfig(num_trajectories=2, max_episode_steps=5,
                                           policy_hidden_sizes=(4,), value_hidden_sizes=(4,)))
    return builder.make_learner(builder.make_networks(3, 2), seed=0)


def test_checkpoints_are_whole_or_absent_and_the_newest_are_kept(tmp_path, learner):
    directory = str(tmp_path / "checkpoints")
    manager = checkpointing.CheckpointManager(directory, keep=2)
    for iteration in (1, 2, 3):
        manager.save(iteration, learner, {"total_steps": 10 * iteration})
    assert manager.iterations() == [2, 3]
    # What a kill -9 during a save leaves: a temporary directory and no rename.
    os.makedirs(os.path.join(directory, ".tmp-abc"))
    os.makedirs(os.path.join(directory, "ckpt_00000009"))  # No state.json: incomplete.
    manager = checkpointing.CheckpointManager(directory, keep=2)
    assert not os.path.exists(os.path.join(directory, ".tmp-abc"))
    assert manager.iterations() == [2, 3]


def test_restore_checks_the_checkpoint_matches_the_learner(tmp_path, learner):
    manager = checkpointing.CheckpointManager(str(tmp_path))
    manager.save(5, learner, {})  # The learner is at version 0, not 5.
    with pytest.raises(ValueError, match="inconsistent: learner version 0, iteration 5"):
        manager.restore_latest(learner)


def _damage(path, how):
    """Breaks a learner file as a full disk, a crash or a foreign file would."""
    if how == "truncated":
        with open(path, "rb") as f:
            payload = f.read()
        with open(path, "wb") as f:
            f.write(payload[: len(payload) // 2])
    elif how == "zero_byte":
        open(path, "wb").close()
    else:  # Another network's checkpoint: a valid file of the wrong shapes.
        builder = npg.NPGBuilder(npg.NPGConfig(num_trajectories=2, max_episode_steps=5,
                                               policy_hidden_sizes=(5,), value_hidden_sizes=(4,)))
        builder.make_learner(builder.make_networks(3, 2), seed=0).save(path)


@pytest.mark.parametrize("how", ["truncated", "zero_byte", "wrong_schema"])
def test_restore_skips_a_damaged_newest_checkpoint_with_a_warning(tmp_path, learner, how, caplog):
    manager = checkpointing.CheckpointManager(str(tmp_path))
    manager.save(0, learner, {"total_steps": 7})
    saved_policy = learner.get_variables(["policy"])[0]
    manager.save(0, learner, {"total_steps": 7})
    os.rename(manager.path(0), manager.path(3))  # A newer checkpoint, then damaged.
    with open(os.path.join(manager.path(3), checkpointing.STATE_FILE), "w") as f:
        f.write('{"iteration": 3}')
    manager.save(0, learner, {"total_steps": 7})
    bad = os.path.join(manager.path(3), checkpointing.LEARNER_FILE)
    _damage(bad, how)
    state = manager.restore_latest(learner)
    assert state["iteration"] == 0 and state["total_steps"] == 7
    assert f"skipping checkpoint {bad}" in caplog.text
    restored = learner.get_variables(["policy"])[0]
    assert all(np.array_equal(a, b) for a, b in zip(
        jax.tree.leaves(restored), jax.tree.leaves(saved_policy)))


def test_restore_names_every_damaged_file_when_none_validates(tmp_path, learner):
    manager = checkpointing.CheckpointManager(str(tmp_path))
    manager.save(0, learner, {})
    _damage(os.path.join(manager.path(0), checkpointing.LEARNER_FILE), "zero_byte")
    with pytest.raises(checkpointing.CheckpointError, match="ckpt_00000000/learner.msgpack"):
        manager.restore_latest(learner)
    assert checkpointing.CheckpointManager(str(tmp_path / "empty")).restore_latest(learner) is None


def test_a_config_of_an_older_layout_is_refused_by_name(tmp_path):
    from tdrl_suite.experiments import config as config_lib

    run = config_lib.ExperimentConfig(task="relocate_apple", agent="tdrl", seed=0, num_iterations=1,
                               num_episodes=2, horizon=20, reward="pose")
    config_lib.save_config(str(tmp_path), run)
    assert config_lib.load_config(str(tmp_path))[0] == run
    path = tmp_path / config_lib.CONFIG_FILE
    payload = json.loads(path.read_text())
    payload["run"]["bc_epochs"] = 30  # Where the learner settings lived before.
    path.write_text(json.dumps(payload))
    with pytest.raises(config_lib.UsageError, match=r"unknown run fields \['bc_epochs'\]"):
        config_lib.load_config(str(tmp_path))


def test_metrics_writer_drops_rows_after_the_resumed_iteration(tmp_path):
    writer = metrics.MetricsWriter(str(tmp_path))
    for iteration in range(1, 6):
        writer.write({"iteration": iteration, "kl": 0.01 * iteration, "policy_accepted": True})
    writer.close()
    writer = metrics.MetricsWriter(str(tmp_path), resume_iteration=3)
    writer.write({"iteration": 4, "kl": 0.5})
    writer.close()
    rows = metrics.read_metrics(str(tmp_path / metrics.METRICS_FILE))
    assert [row["iteration"] for row in rows] == [1, 2, 3, 4]
    assert [row["kl"] for row in rows] == [0.01, 0.02, 0.03, 0.5]
    assert rows[0]["policy_accepted"] == 1 and rows[3]["policy_accepted"] is None


def test_resuming_a_metrics_file_of_fewer_columns_rewrites_it_with_every_column(tmp_path):
    path = tmp_path / metrics.METRICS_FILE  # As written before lifted_rate existed.
    path.write_text("iteration,total_steps,success_rate,kl\n1,10,0,0.01\n2,20,0.5,0.02\n")
    writer = metrics.MetricsWriter(str(tmp_path), resume_iteration=2)
    writer.write({"iteration": 3, "total_steps": 30, "lifted_rate": 0.25, "kl": 0.03})
    writer.close()
    rows = metrics.read_metrics(str(path))
    assert list(rows[0]) == list(metrics.COLUMNS)
    assert [(r["iteration"], r["success_rate"], r["lifted_rate"]) for r in rows] == [
        (1, 0, None), (2, 0.5, None), (3, None, 0.25)]


def test_log_line_shows_progress_success_return_kl_times_speed_and_eta():
    line = metrics.format_log_line(
        {"iteration": 7, "success_rate": 0.125, "eval_success_rate": 0.25,
         "episode_return_mean": -12.5, "kl": 0.0251,
         "sampling_seconds": 3.0, "update_seconds": 0.5, "steps_per_second": 1234.0},
        num_iterations=150, eta_seconds=3725)
    assert line.startswith("iter   7/150 success  12.5% eval  25.0% return    -12.50 kl 0.0251")
    assert "sample   3.00s learn  0.50s    1234 steps/s eta 1:02:05" in line


def test_mp4_round_trips_its_frames(tmp_path):
    frames = [np.full((48, 64, 3), 20 * i, np.uint8) for i in range(7)]
    path = str(tmp_path / "clip.mp4")
    video.write_mp4(path, frames, fps=25)
    decoded = iio.imread(path)
    assert decoded.shape == (7, 48, 64, 3)
    np.testing.assert_allclose(decoded.mean(axis=(1, 2, 3)), [20 * i for i in range(7)], atol=3)
    assert os.listdir(tmp_path) == ["clip.mp4"]  # No temporary file left behind.


def test_evaluation_seeds_are_seeded_distinct_and_avoid_training_seeds():
    training = evaluation.training_seeds(seed=0, num_iterations=50, num_episodes=20)
    assert len(training) == 1000
    seeds = evaluation.evaluation_seeds(0, 100, training)
    assert seeds == evaluation.evaluation_seeds(0, 100, training)
    assert len(set(seeds)) == 100 and not set(seeds) & training
    assert set(seeds).isdisjoint(evaluation.evaluation_seeds(0, 100, training, stream=1))
    # Seeds that a run trained on are skipped even when the stream would draw them.
    avoided = evaluation.evaluation_seeds(0, 100, set(seeds[:10]))
    assert avoided[:90] == seeds[10:] and not set(avoided) & set(seeds[:10])


def test_evaluation_scores_an_expert_1_and_a_still_hand_0():
    from tdrl_suite.expert import demos

    factory = environments.make_environment_factory("relocate_apple", "dense", 200)
    seeds = evaluation.evaluation_seeds(0, 4, exclude=set())
    expert = evaluation.PolicyEvaluator(factory, actor_factory=npg.ScriptedActorFactory(demos.ScriptedPolicy))
    results, _ = expert({}, seeds)
    assert [r.success for r in results] == [True] * 4 and all(r.length == 200 for r in results)
    summary = evaluation.summarize(results)
    assert summary["success_rate"] == 1.0 and summary["lifted_rate"] == 1.0
    assert summary["mean_min_target_distance"] < 0.1  # The expert holds it at the target.
    builder = npg.NPGBuilder(npg.NPGConfig(num_trajectories=2, max_episode_steps=200))
    still = builder.make_learner(builder.make_networks(83, 30), seed=0)  # Near-zero actions.
    results, _ = evaluation.PolicyEvaluator(factory)(still.get_variables(["policy"])[0], seeds)
    summary = evaluation.summarize(results)
    assert summary["success_rate"] == 0.0 and summary["lifted_rate"] == 0.0
    assert summary["mean_max_lift"] < 0.01 and summary["mean_min_target_distance"] > 0.1


def _run(task, agent, seed, success, training_success=(0.0, 0.0, 0.0), clone=None):
    """A run as ``reporting.collect_runs`` gives it: 1000 demonstration steps, 100 per iteration."""
    iterations = len(training_success)
    return {"name": f"{task}_{agent}_{seed}", "task": task, "agent": agent, "seed": seed,
            "success_rate": success, "eval_episodes": 100, "mean_return": 0.0,
            "demonstration_steps": 1000, "clone_success": clone,
            "steps": 1000 + 100 * np.arange(1, iterations + 1.0),
            "training_success": np.asarray(training_success, float),
            "wall_seconds": 60.0 * np.arange(1, iterations + 1.0)}


def test_table1_is_mean_and_sample_std_over_seeds_then_over_objects_with_a_run_on_each():
    run = _run

    runs = [run("relocate_mug_like", "npg", 0, 0.2), run("relocate_mug_like", "npg", 1, 0.4),
            run("relocate_apple", "npg", 0, 0.9), run("relocate_apple", "tdrl", 0, 1.0)]
    agents, rows = reporting.table1(runs)
    assert agents == ["tdrl", "npg"]
    by_object = {row["object"]: row for row in rows}
    assert by_object["mug_like"]["npg"] == pytest.approx((30.0, np.sqrt(200.0), 2))
    assert by_object["mug_like"]["tdrl"] is None
    assert by_object[reporting.MEAN_ROW]["npg"] == pytest.approx((60.0, np.std([30, 90], ddof=1), 2))
    assert by_object[reporting.MEAN_ROW]["tdrl"] is None  # No run on mug_like: no mean.


def test_report_writes_markdown_csv_and_figure(tmp_path):
    runs = [_run("relocate_apple", agent, seed, 0.5, np.linspace(0, 1, 30), clone=0.4)
            for agent in ("npg", "tdrl") for seed in range(2)]
    md_path, csv_path = reporting.write_table1(*reporting.table1(runs), str(tmp_path), runs)
    with open(md_path) as f:
        table = f.read()
    assert "| object | tdrl | npg | paper T-DRL | paper NPG |" in table
    assert "| apple | 50.0 ± 0.0 (2) | 50.0 ± 0.0 (2) | 94.7 | 91.6 |" in table
    assert "| mean over objects | 50.0 ± 0.0 (1) | 50.0 ± 0.0 (1) | 90.1 | 65.3 |" in table
    assert "Budget: 4,000 environment steps per run, demonstrations included; 100 evaluation" in table
    with open(csv_path) as f:
        assert len(list(csv.DictReader(f))) == 4
    reporting.plot_success_curves(runs, str(tmp_path / "figure.png"))
    assert iio.imread(str(tmp_path / "figure.png")).shape[2] in (3, 4)


def test_the_budget_line_names_the_agents_of_each_span_where_they_differ(tmp_path):
    runs = [_run("relocate_apple", "tdrl_dapg", 0, 1.0, (0.5, 0.9)),
            _run("relocate_apple", "tdrl_dapg_dense", 0, 1.0, (0.5, 0.9, 1.0)),
            _run("relocate_apple", "tdrl", 0, 0.0, (0.0, 0.0, 0.0)),
            _run("relocate_apple", "npg", 0, 0.0, (0.0, 0.0, 0.0, 0.0))]
    md_path, _ = reporting.write_table1(*reporting.table1(runs), str(tmp_path), runs)
    with open(md_path) as f:
        assert ("Budget: 1,200 (tdrl_dapg); 1,300 (tdrl_dapg_dense, tdrl); 1,400 (npg) environment steps "
                "per run") in f.read()


def test_an_agent_has_one_colour_in_every_panel():
    runs = [_run("relocate_apple", "tdrl_dapg", 0, 1.0), _run("relocate_apple", "npg", 0, 0.0),
            _run("relocate_camera", "tdrl_dapg_dense", 0, 1.0)]
    # One colour per agent for the whole figure, in config.VARIANTS' order: npg, on the apple
    # only, and the dense ablation, on the camera only, do not share one.
    assert reporting.agent_colours(runs) == {"tdrl_dapg": "C0", "tdrl_dapg_dense": "C1", "npg": "C2"}


def test_time_to_90_is_the_first_iteration_at_90_percent_with_the_demonstrations_counted(tmp_path):
    runs = [_run("relocate_apple", "tdrl_dapg", 0, 1.0, (0.5, 0.92, 0.85, 0.95)),
            _run("relocate_camera", "tdrl_dapg", 0, 0.8, (0.5, 0.89, 0.8))]
    table = reporting.time_to_90(runs)
    assert [(row["object"], row["steps"], row["wall_seconds"], row["total_steps"]) for row in table] == [
        ("apple", 1200, 120.0, 1400), ("camera", None, None, 1300)]
    with open(reporting.write_time_to_90(table, str(tmp_path))) as f:
        text = f.read()
    assert "| apple | tdrl_dapg | 0 | relocate_apple_tdrl_dapg_0 | 1,200 | 2.0 min | 1,400 |" in text
    assert "| camera | tdrl_dapg | 0 | relocate_camera_tdrl_dapg_0 | not reached |  | 1,300 |" in text


def test_pose_inset_draws_current_angles_as_bars_and_targets_as_ticks():
    from tdrl_suite.tasks import joints

    low, high = joints.FINGER_JOINT_RANGES[:, 0], joints.FINGER_JOINT_RANGES[:, 1]
    frame = np.full((100, 200, 3), 90, np.uint8)
    middle = (low + high) / 2
    drawn = video.draw_pose_inset(frame, target_pose=high, finger_positions=middle)
    width = video.INSET_BAR_WIDTH * len(low)
    top, left = video.INSET_MARGIN, 200 - width - video.INSET_MARGIN
    panel = drawn[top:top + video.INSET_HEIGHT, left:left + width]
    np.testing.assert_array_equal(panel[0, 0], (255, 255, 255))  # Target at the top of its range.
    np.testing.assert_array_equal(panel[-1, 0], (60, 200, 90))  # Current angle: a half-height bar.
    np.testing.assert_array_equal(panel[video.INSET_HEIGHT // 4, 0], (30, 30, 30))  # Above it: backdrop.
    assert (drawn[:top] == 90).all() and (frame == 90).all()  # Outside untouched; input not modified.
