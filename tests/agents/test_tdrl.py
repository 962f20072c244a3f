"""The T-DRL conditioner on a real Relocate task, real perception and a real (untrained) prior."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from tdrl_suite.agents import environment_loop, flattening, tdrl, variable_utils, workers
from tdrl_suite.agents.npg import NPGActorFactory, NPGConfig, networks as networks_lib, train
from tdrl_suite.expert import grasps
from tdrl_suite.models import PosePrior, prior as prior_lib, prior_inputs
from tdrl_suite.models.pose_transformer import PoseTransformer, PoseTransformerConfig
from tdrl_suite.tasks.joints import FINGER_JOINT_RANGES

ENVIRONMENT = workers.TaskEnvironmentFactory("relocate_apple", reward="pose")


@pytest.fixture(scope="module")
def conditioner_factory(tmp_path_factory):
    """A checkpoint of an initialised pose transformer and a library of random grasps."""
    directory = tmp_path_factory.mktemp("tdrl")
    config = PoseTransformerConfig()
    variables = jax.jit(PoseTransformer(config).init)(
        jax.random.PRNGKey(0), jnp.zeros((1, 5, 6)), jnp.zeros((1, 4, 22))
    )
    prior_path = prior_lib.save_checkpoint(directory / "prior.msgpack", config, variables, {})
    rng = np.random.default_rng(0)
    low, high = FINGER_JOINT_RANGES[:, 0], FINGER_JOINT_RANGES[:, 1]
    grasp_list = [
        dict(finger_pose=rng.uniform(low, high), finger_commands=rng.uniform(low, high),
             placement=np.zeros(8), affordance=np.zeros(6), object_affordance=np.zeros(6),
             object_pose=np.zeros(4), perceived_affordances=np.zeros((5, 6)), scene_seed=0)
        for _ in range(10)
    ]
    library_path = str(directory / "library.npz")
    grasps.save_libraries({"apple": grasps.build_library("apple", grasp_list, seed=0)}, library_path)
    return tdrl.PoseConditionerFactory("apple", str(prior_path), library_path)


def _worker(conditioner_factory):
    size = flattening.flat_observation_size(ENVIRONMENT(0).observation_spec()) + 22
    nets = networks_lib.make_networks(size, 30)
    params, _ = networks_lib.init_params(nets, jax.random.PRNGKey(0))
    source = variable_utils.StaticVariableSource({"policy": params, "version": 0})
    spec = workers.WorkerSpec(ENVIRONMENT, NPGActorFactory(), conditioner_factory)
    return workers.EpisodeWorker(spec, source)


def test_episode_target_pose_comes_from_perception_and_prior(conditioner_factory):
    worker = _worker(conditioner_factory)
    trajectory = worker.run_episode(5)
    extras = trajectory.extras
    assert extras["perceived"]
    pose = extras["target_pose"]
    np.testing.assert_array_equal(worker.environment.task.target_pose, pose)
    np.testing.assert_array_equal(trajectory.observations[:, -22:], np.tile(pose, (201, 1)))
    prior = PosePrior.load(conditioner_factory.prior_path)
    np.testing.assert_allclose(prior(extras["affordances"], extras["reference_poses"]), pose, rtol=1e-5)
    library = grasps.load_library("apple", conditioner_factory.library_path)
    train_poses = library.finger_poses[library.split == "train"].astype(np.float32)
    for reference in extras["reference_poses"]:
        assert np.any(np.all(reference == train_poses, axis=1))
    # The grasps lie on the apple, given relative to its perceived cloud's centroid.
    assert np.all(np.linalg.norm(extras["affordances"][:, :3], axis=1) < 0.06)
    again = worker.run_episode(5)
    np.testing.assert_array_equal(again.extras["target_pose"], pose)
    assert not np.array_equal(worker.run_episode(6).extras["target_pose"], pose)


def test_shipped_prior_is_fed_the_first_frame_and_its_prediction_is_the_target():
    """Recomputes an episode's conditioning by hand from the same seed: the first frame's
    perception, its conversion to the hand frame and the shipped prior (trained, so its
    prediction is not the mean of the references that an untrained residual read-out gives)."""
    from tdrl_suite import perception

    factory = tdrl.PoseConditionerFactory("apple")  # The shipped prior and grasp library.
    worker = _worker(factory)
    extras = worker.run_episode(7).extras
    environment = ENVIRONMENT(0)
    environment_loop.reseed_environment(environment, 7)
    environment.reset()
    rng = np.random.default_rng([7, 1])  # The actor's stream: references first, then perception.
    library = grasps.load_library("apple")
    train_poses = library.finger_poses[library.split == "train"].astype(np.float32)
    references = train_poses[rng.choice(len(train_poses), 4, replace=False)]
    percept = perception.perceive(environment.physics, num_affordances=5, seed=rng)
    affordances = prior_inputs.prior_affordances(percept, 5)
    np.testing.assert_array_equal(extras["reference_poses"], references)
    np.testing.assert_allclose(extras["affordances"], affordances, atol=1e-6)
    expected = PosePrior.load()(affordances, references)
    np.testing.assert_allclose(extras["target_pose"], expected, rtol=1e-5, atol=1e-6)
    assert np.abs(expected - references.mean(axis=0)).max() > 1e-3
    # Perception's grasp centres lie on this apple (radius 3.75 cm) as the physics has it; the
    # prior gets them relative to the perceived cloud's centroid.
    centre = environment.task.object_position(environment.physics)
    centroid = percept.points.mean(axis=0)
    assert np.linalg.norm(centroid - centre) < 0.03
    assert np.all(np.linalg.norm(affordances[:, :3] + centroid - centre, axis=1) < 0.06)


def test_tdrl_iteration_runs_end_to_end(conditioner_factory):
    config = NPGConfig(num_trajectories=2, max_episode_steps=200)
    learner, history = train(
        ENVIRONMENT, config, num_iterations=1, seed=0, conditioner_factory=conditioner_factory
    )
    assert learner.version == 1 and np.isfinite(history[0]["episode_return_mean"])
    # Relocate episodes report success and progress; each iteration logs their means.
    assert history[0]["success_rate"] in (0.0, 0.5, 1.0) and history[0]["lifted_rate"] in (0.0, 0.5, 1.0)
    assert history[0]["mean_max_lift"] >= 0.0
    assert learner.get_variables(["policy"])[0]["params"]["hidden_0"]["kernel"].shape[0] == 83 + 22


def test_the_mean_pose_ablation_sets_the_mean_training_pose_in_every_episode(conditioner_factory):
    factory = dataclasses.replace(conditioner_factory, pose_prior="mean_pose")
    worker = _worker(factory)
    library = grasps.load_library("apple", factory.library_path)
    mean = library.finger_poses[library.split == "train"].astype(np.float32).mean(axis=0)
    for seed in (5, 6):
        trajectory = worker.run_episode(seed)
        np.testing.assert_allclose(trajectory.extras["target_pose"], mean, rtol=1e-6)
        np.testing.assert_array_equal(worker.environment.task.target_pose, trajectory.extras["target_pose"])
        np.testing.assert_array_equal(trajectory.observations[:, -22:],
                                      np.tile(trajectory.extras["target_pose"], (201, 1)))
    with pytest.raises(ValueError, match="unknown pose prior 'median'; valid: transformer, mean_pose"):
        dataclasses.replace(conditioner_factory, pose_prior="median")(ENVIRONMENT(0))


def test_conditioner_rejects_too_few_training_grasps(conditioner_factory):
    environment = ENVIRONMENT(0)
    prior = PosePrior.load(conditioner_factory.prior_path)
    with pytest.raises(ValueError, match="fewer than the 4 reference poses"):
        tdrl.PoseConditioner(environment, prior, np.zeros((3, 22)))


def test_pose_data_paths_name_a_directory_s_library_and_prior_or_fail(tmp_path):
    assert tdrl.pose_data_paths(None) == {}  # The package's own.
    with pytest.raises(FileNotFoundError, match="lacks .*grasp_library.npz.*pose_prior.msgpack"):
        tdrl.pose_data_paths(str(tmp_path))
    for name in tdrl.POSE_DATA_FILES.values():
        (tmp_path / name).write_bytes(b"")
    paths = tdrl.pose_data_paths(str(tmp_path))
    factory = tdrl.PoseConditionerFactory("apple", **paths)
    assert factory.library_path == str(tmp_path / "grasp_library.npz")
    assert factory.prior_path == str(tmp_path / "pose_prior.msgpack")
