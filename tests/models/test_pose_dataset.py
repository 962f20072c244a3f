"""Transformer tuples: shapes, counts, determinism, and disjoint train/test targets."""

import numpy as np
import pytest

from tdrl_suite import tasks
from tdrl_suite.expert import grasps
from tdrl_suite.models import pose_dataset


@pytest.fixture(scope="module")
def libraries():
    return {name: grasps.load_library(name) for name in tasks.OBJECT_NAMES}


def _rows(array):
    return {tuple(row) for row in np.asarray(array, np.float32).round(5)}


def test_shapes_and_counts():
    train, test = pose_dataset.load_tuples("train"), pose_dataset.load_tuples("test")
    for (affordances, references, targets), n in ((train, 16_500), (test, 250)):
        assert affordances.shape == (n, 5, 6) and references.shape == (n, 4, 22)
        assert targets.shape == (n, 22)
        assert affordances.dtype == references.dtype == targets.dtype == np.float32
    flat = np.concatenate([train[0].reshape(16_500, -1), train[1].reshape(16_500, -1)], axis=1)
    assert len(np.unique(flat, axis=0)) == 16_500


def test_deterministic_from_the_seed(libraries):
    first = pose_dataset.make_tuples(libraries, "train", seed=4)
    again = pose_dataset.make_tuples(libraries, "train", seed=4)
    other = pose_dataset.make_tuples(libraries, "train", seed=5)
    for a, b in zip(first, again):
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(first[2], other[2])


def test_targets_match_the_first_affordance_and_splits_use_disjoint_grasps(libraries):
    pose_of_affordance = {}
    train_poses, test_poses = set(), set()
    for library in libraries.values():
        for affordance, pose, split in zip(library.affordances, library.finger_poses, library.split):
            pose_of_affordance[tuple(np.float32(affordance).round(5))] = tuple(np.float32(pose).round(5))
            (train_poses if split == "train" else test_poses).add(tuple(np.float32(pose).round(5)))
    assert not train_poses & test_poses
    for split, target_set in (("train", train_poses), ("test", test_poses)):
        affordances, references, targets = pose_dataset.make_tuples(libraries, split)
        assert _rows(targets) <= target_set
        assert _rows(references.reshape(-1, 22)) <= train_poses
        for row in range(0, len(targets), 97):
            keys = [tuple(a) for a in affordances[row].round(5)]
            assert pose_of_affordance[keys[0]] == tuple(targets[row].round(5))
            assert [pose_of_affordance[k] for k in keys[1:]] == [tuple(r) for r in references[row].round(5)]
            assert len(set(keys)) == 5


def test_unknown_split_raises():
    with pytest.raises(ValueError, match="valid splits: train, test"):
        pose_dataset.load_tuples("validation")
