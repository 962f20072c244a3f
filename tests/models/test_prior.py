"""PosePrior and its checkpoint: round trip, shapes, and every way a file can be bad."""

import hashlib

import flax.serialization
import numpy as np
import pytest

import pose_fixtures
from tdrl_suite.models import PosePrior, prior, train_pose
from tdrl_suite.models.pose_transformer import PoseTransformer, PoseTransformerConfig
from tdrl_suite.tasks.joints import FINGER_JOINTS

SMALL = PoseTransformerConfig(num_heads=4, ff_dim=32)


@pytest.fixture(scope="module")
def tuples():
    library = pose_fixtures.make_library(seed=0, num_objects=2, grasps_per_object=24)
    return pose_fixtures.make_tuples(library, "train", 256, seed=1)


@pytest.fixture(scope="module")
def checkpoint(tuples, tmp_path_factory):
    result = train_pose.train(PoseTransformer(SMALL), tuples, tuples,
                              train_pose.TrainConfig(batch_size=64, learning_rate=3e-3, max_steps=8))
    path = tmp_path_factory.mktemp("prior") / "pose.msgpack"
    prior.save_checkpoint(path, SMALL, result.variables, {"steps": result.steps})
    return path, result.variables


def test_save_load_gives_identical_predictions(tuples, checkpoint):
    path, variables = checkpoint
    loaded = PosePrior.load(path)
    assert loaded.config == SMALL and loaded.metadata == {"steps": 8}
    assert loaded.joint_names == FINGER_JOINTS
    expected = np.asarray(PosePrior(SMALL, variables)(tuples[0][:16], tuples[1][:16]))
    np.testing.assert_array_equal(loaded(tuples[0][:16], tuples[1][:16]), expected)
    single = loaded(tuples[0][3], tuples[1][3])
    assert single.shape == (22,)
    np.testing.assert_allclose(single, expected[3], atol=1e-6)
    assert [p.name for p in path.parent.iterdir()] == [path.name]  # No temporary file left.


def test_overwriting_replaces_the_whole_file(checkpoint, tmp_path):
    target = tmp_path / "pose.msgpack"
    target.write_bytes(b"old contents")
    prior.save_checkpoint(target, SMALL, checkpoint[1], {"version": 2})
    assert PosePrior.load(target).metadata == {"version": 2}
    assert [p.name for p in tmp_path.iterdir()] == ["pose.msgpack"]


@pytest.mark.parametrize("affordance_shape, pose_shape", [
    ((4, 6), (4, 22)),
    ((5, 7), (4, 22)),
    ((5, 6), (3, 22)),
    ((5, 6), (2, 4, 22)),
    ((2, 5, 6), (3, 4, 22)),
    ((2, 5, 6), (2, 4, 21)),
    ((1, 2, 5, 6), (1, 2, 4, 22)),
])
def test_wrong_shapes_raise_naming_the_expected_shapes(checkpoint, affordance_shape, pose_shape):
    loaded = PosePrior.load(checkpoint[0])
    with pytest.raises(ValueError, match=r"expected affordances \(5, 6\) with reference poses \(4, 22\)"):
        loaded(np.zeros(affordance_shape), np.zeros(pose_shape))


def test_non_finite_inputs_raise(checkpoint):
    affordances = np.zeros((5, 6))
    affordances[2, 1] = np.nan
    with pytest.raises(ValueError, match="finite"):
        PosePrior.load(checkpoint[0])(affordances, np.zeros((4, 22)))


def test_missing_checkpoint_names_the_command(tmp_path):
    with pytest.raises(FileNotFoundError, match="python -m launch.train_pose"):
        PosePrior.load(tmp_path / "absent.msgpack")


def _payload(path):
    return flax.serialization.msgpack_restore(path.read_bytes())


def _corruptions(path):
    """(name, bytes) of files that must not load."""
    good = path.read_bytes()
    yield "random bytes", bytes(np.random.default_rng(0).integers(0, 256, 4096, dtype=np.uint8))
    yield "truncated", good[:len(good) // 2]
    yield "empty", b""
    yield "not a dict", flax.serialization.msgpack_serialize([1, 2, 3])
    payload = _payload(path)
    yield "schema", flax.serialization.msgpack_serialize(dict(payload, schema_version=99))
    yield "joint order", flax.serialization.msgpack_serialize(
        dict(payload, joint_names=list(reversed(FINGER_JOINTS))))
    yield "config", flax.serialization.msgpack_serialize(
        dict(payload, config=dict(payload["config"], num_heads=8)))
    yield "unknown config field", flax.serialization.msgpack_serialize(
        dict(payload, config=dict(payload["config"], depth=3)))
    yield "unknown yaw encoding", flax.serialization.msgpack_serialize(
        dict(payload, config=dict(payload["config"], yaw_encoding="circular")))
    # Schema 2 predates the yaw encoding: its config cannot name one, and its stats are 6 wide.
    yield "schema 2 naming a yaw encoding", flax.serialization.msgpack_serialize(
        dict(payload, schema_version=2))
    params = dict(payload["variables"]["params"])
    del params["readout"]
    yield "missing array", flax.serialization.msgpack_serialize(
        dict(payload, variables=dict(payload["variables"], params=params)))
    yield "missing field", flax.serialization.msgpack_serialize(
        {k: v for k, v in payload.items() if k != "metadata"})


def test_a_schema_2_checkpoint_loads_with_the_yaw_read_linearly(tuples, tmp_path):
    """Policies shipped before the yaw encoding carry schema-2 priors trained on the raw yaw."""
    linear = PoseTransformerConfig(num_heads=4, ff_dim=32, yaw_encoding="linear")
    result = train_pose.train(PoseTransformer(linear), tuples, tuples,
                              train_pose.TrainConfig(batch_size=64, learning_rate=3e-3, max_steps=4))
    path = tmp_path / "schema2.msgpack"
    prior.save_checkpoint(path, linear, result.variables, {"steps": 4})
    payload = _payload(path)
    config = {k: v for k, v in payload["config"].items() if k != "yaw_encoding"}
    path.write_bytes(flax.serialization.msgpack_serialize(dict(payload, schema_version=2, config=config)))
    loaded = PosePrior.load(path)
    assert loaded.config == linear
    expected = PosePrior(linear, result.variables)(tuples[0][:4], tuples[1][:4])
    np.testing.assert_array_equal(loaded(tuples[0][:4], tuples[1][:4]), expected)


def test_corrupt_checkpoints_raise_a_clear_error(checkpoint, tmp_path):
    for name, data in _corruptions(checkpoint[0]):
        bad = tmp_path / f"{name.replace(' ', '_')}.msgpack"
        bad.write_bytes(data)
        with pytest.raises(prior.CheckpointError, match=str(bad)):
            PosePrior.load(bad)


def _shipped_tuples(split):
    """The tuples built from the shipped grasp library."""
    from tdrl_suite.models import pose_dataset

    return pose_dataset.load_tuples(split)


def test_shipped_checkpoint_was_trained_on_the_current_tuples():
    tuples = _shipped_tuples("train")
    shipped = PosePrior.load()
    digest = hashlib.sha256(b"".join(np.asarray(a).tobytes() for a in tuples)).hexdigest()
    assert shipped.metadata["tuples_sha256"] == digest, (
        f"the shipped checkpoint predates the grasp library; retrain: {prior.REGENERATE_COMMAND}")
    # Trained to the end: the validation criterion, or the whole step budget.
    assert shipped.metadata["converged"] or (
        shipped.metadata["steps"] == shipped.metadata["train_config"]["max_steps"])


@pytest.mark.xfail(strict=True, reason=(
    "measured (library and checkpoint of 13 Dec 03:04): on the 250 held-out-grasp tuples the "
    "shipped model has 2/22 joints under 5% of range, worst 16.7% (THJ2), mean 10.1%, level "
    "with the mean reference pose (worst 16.7%, mean 8.5%): the held-out grasps' poses are not "
    "predictable from their affordances (leave-one-out over 40 grasps per object, a linear map "
    "of the hand-frame affordance still errs 11-20% on the worst joint). See issue 5."))
def test_shipped_checkpoint_meets_the_criterion_on_the_test_tuples():
    affordances, reference_poses, targets = _shipped_tuples("test")
    _, range_error = train_pose.joint_errors(PosePrior.load()(affordances, reference_poses), targets)
    assert np.all(range_error < 0.05), dict(zip(FINGER_JOINTS, np.round(100 * range_error, 2)))
