"""Training: learning happens, the stopping rules hold, runs are deterministic; baselines."""

import jax
import numpy as np
import pytest

import pose_fixtures
from tdrl_suite.models import pose_baselines, train_pose
from tdrl_suite.models.pose_transformer import PoseTransformer, PoseTransformerConfig
from tdrl_suite.tasks.joints import FINGER_JOINT_RANGES

SMALL = PoseTransformerConfig(num_heads=4, ff_dim=32)
# A 10x larger step than the paper's, so that a few hundred steps show learning; one
# learning rate for every test here, so the train step compiles once.
LEARNING_RATE = 3e-3


@pytest.fixture(scope="module")
def tuples():
    library = pose_fixtures.make_library(seed=0, num_objects=2, grasps_per_object=24)
    return (pose_fixtures.make_tuples(library, "train", 256, seed=1),
            pose_fixtures.make_tuples(library, "test", 64, seed=2))


def _mse(model, variables, tuples):
    predicted = train_pose.predict(jax.jit(model.apply), variables, tuples[0], tuples[1])
    return float(np.mean((predicted - tuples[2]) ** 2))


def test_a_few_hundred_steps_reduce_the_loss_by_a_large_factor(tuples):
    train_tuples, val_tuples = tuples
    model = PoseTransformer(SMALL)
    config = train_pose.TrainConfig(batch_size=64, learning_rate=LEARNING_RATE, max_steps=300,
                                    criterion=0.0, affordance_noise=(0.0,) * 6, seed=3)
    result = train_pose.train(model, train_tuples, val_tuples, config)
    assert result.steps == 300 and not result.converged
    assert len(result.history) == result.epochs == 300 // (256 // 64)
    # The first epoch's mean loss (4 steps in) against the final model's loss on all tuples.
    before, after = result.history[0]["train_loss"], _mse(model, result.variables, train_tuples)
    assert after < before / 10, (before, after)


def test_training_is_deterministic_from_the_seed(tuples):
    train_tuples, val_tuples = tuples
    model = PoseTransformer(SMALL)
    runs = [train_pose.train(model, train_tuples, val_tuples,
                             train_pose.TrainConfig(batch_size=64, learning_rate=LEARNING_RATE,
                                                    max_steps=20, seed=seed))
            for seed in (5, 5, 6)]
    leaves = [jax.tree_util.tree_leaves(run.variables) for run in runs]
    for a, b in zip(leaves[0], leaves[1]):
        np.testing.assert_array_equal(a, b)
    assert any(not np.array_equal(a, c) for a, c in zip(leaves[0], leaves[2]))


def test_stops_at_the_criterion_or_the_step_budget(tuples):
    train_tuples, val_tuples = tuples
    model = PoseTransformer(SMALL)
    met = train_pose.train(model, train_tuples, val_tuples,
                           train_pose.TrainConfig(batch_size=64, learning_rate=LEARNING_RATE,
                                                  criterion=1.0))
    assert met.converged and met.epochs == 1 and met.steps == 256 // 64
    budget = train_pose.train(model, train_tuples, val_tuples,
                              train_pose.TrainConfig(batch_size=64, learning_rate=LEARNING_RATE,
                                                     max_steps=11, criterion=0.0))
    assert not budget.converged and budget.steps == 11 and budget.epochs == 3


def test_joint_errors_by_hand():
    targets = np.zeros((2, 22))
    predicted = np.zeros((2, 22))
    predicted[:, 1] = [0.1, 0.3]  # FFJ2, range 1.571: MSE (0.01 + 0.09) / 2 = 0.05.
    mse, range_error = train_pose.joint_errors(predicted, targets)
    np.testing.assert_allclose(mse[1], 0.05)
    np.testing.assert_allclose(range_error[1], np.sqrt(0.05) / 1.571)
    assert np.count_nonzero(mse) == 1


@pytest.mark.parametrize("shapes", [
    ((8, 5, 6), (8, 4, 22), (8, 21)),
    ((8, 5, 7), (8, 4, 22), (8, 22)),
    ((8, 5, 6), (7, 4, 22), (8, 22)),
    ((0, 5, 6), (0, 4, 22), (0, 22)),
])
def test_bad_tuples_raise(shapes):
    with pytest.raises(ValueError, match="expected tuples"):
        train_pose.check_tuples(tuple(np.zeros(s) for s in shapes))


def test_split_validation_is_a_seeded_partition(tuples):
    train_tuples = tuples[0]
    fit, val = train_pose.split_validation(train_tuples, 0.25, seed=0)
    assert len(fit[0]) == 192 and len(val[0]) == 64
    rows = {row.tobytes() for row in np.concatenate([fit[2], val[2]])}
    assert rows == {row.tobytes() for row in train_tuples[2]}
    np.testing.assert_array_equal(train_pose.split_validation(train_tuples, 0.25, seed=0)[1][0], val[0])


def test_tuple_source_spec():
    assert train_pose.load_tuple_source("pose_fixtures:load_tuples") is pose_fixtures.load_tuples
    with pytest.raises(ValueError, match="package.module:function"):
        train_pose.load_tuple_source("pose_fixtures.load_tuples")


def test_baselines_by_hand(tuples):
    affordances, references, targets = tuples[0]
    np.testing.assert_allclose(pose_baselines.mean_reference_pose(affordances, references),
                               references.mean(axis=1))
    # Retrieval of a training query returns that query's own target.
    for yaw_encoding in ("linear", "periodic"):
        retrieved = pose_baselines.NearestNeighbour(affordances, targets, yaw_encoding)(
            affordances[:10], references[:10])
        np.testing.assert_array_equal(retrieved, targets[:10])


def test_mlp_baseline_trains_within_limits(tuples):
    train_tuples, val_tuples = tuples
    mlp = pose_baselines.PoseMLP(pose_baselines.PoseMLPConfig(hidden_dims=(32,)))
    result = train_pose.train(mlp, train_tuples, val_tuples,
                              train_pose.TrainConfig(batch_size=64, learning_rate=LEARNING_RATE,
                                                     max_steps=200, criterion=0.0))
    predicted = train_pose.predict(jax.jit(mlp.apply), result.variables, val_tuples[0], val_tuples[1])
    assert result.history[-1]["train_loss"] < result.history[0]["train_loss"] / 2
    assert np.all(predicted >= FINGER_JOINT_RANGES[:, 0])
    assert np.all(predicted <= FINGER_JOINT_RANGES[:, 1])
