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
    for (affordances, references, targets), n in ((train, 16_500), (test, 360)):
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


def test_tuples_carry_the_target_scene_s_perceived_affordances_and_splits_use_disjoint_grasps(libraries):
    for split in pose_dataset.SPLITS:
        affordances, references, targets = pose_dataset.make_tuples(libraries, split)
        grasp_ids = pose_dataset.target_grasps(libraries, split)
        assert len(grasp_ids) == len(targets)
        used = {}
        for row, (name, index) in enumerate(grasp_ids):
            library = libraries[name]
            assert library.split[index] == split
            used.setdefault(name, set()).add(index)
            np.testing.assert_array_equal(affordances[row], library.perceived_affordances[index])
            np.testing.assert_array_equal(targets[row], np.float32(library.finger_poses[index]))
            train_poses = _rows(library.finger_poses[library.split == "train"])
            assert _rows(references[row]) <= train_poses
        for name, rows in pose_dataset._rows(libraries, split, pose_dataset.DEFAULT_SEED).items():
            assert all(len(set(row)) == 5 for row in rows.tolist())  # Target and references distinct.
            assert len({tuple(row) for row in rows.tolist()}) == len(rows)
        if split == "test":  # Every held-out grasp is a target.
            for name, ids in used.items():
                assert ids == set(np.flatnonzero(libraries[name].split == "test"))


def test_unknown_split_raises():
    with pytest.raises(ValueError, match="valid splits: train, test"):
        pose_dataset.load_tuples("validation")
