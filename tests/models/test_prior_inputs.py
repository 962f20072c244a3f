"""The prior's inputs: perception's grasps in the hand's convention, relative to the cloud."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tdrl_suite.models import prior_inputs
from tdrl_suite.perception.pipeline import Percept


def test_hand_affordances_turn_perception_frames_into_the_library_convention():
    rng = np.random.default_rng(0)
    yaws = rng.uniform(-np.pi, np.pi, 20)
    # From above (approach (0, 0, -1)): perception's roll is pi; the hand is palm down.
    perceived = np.stack([rng.uniform(-0.1, 0.1, 20), rng.uniform(0, 0.2, 20), np.full(20, 0.04),
                          np.full(20, np.pi), np.zeros(20), yaws], axis=1)
    hand = prior_inputs.hand_affordances(perceived)
    np.testing.assert_allclose(hand[:, :3], perceived[:, :3], atol=1e-6)
    np.testing.assert_allclose(hand[:, 3:5], 0.0, atol=1e-5)
    assert np.all(np.abs(hand[:, 5]) <= np.pi / 2 + 1e-5)  # The smaller of the two turns.
    # The hand's finger axis (y) lies along the closing axis (x), the palm normal (z) is up.
    tilted = np.concatenate([perceived[:, :3], rng.uniform(-0.8, 0.8, (20, 3))], axis=1)
    rows = np.concatenate([perceived, tilted])
    for row, out in zip(rows, prior_inputs.hand_affordances(rows)):
        grasp = Rotation.from_euler("xyz", row[3:]).as_matrix()
        palm = Rotation.from_euler("xyz", out[3:]).as_matrix()
        assert abs(abs(palm[:, 1] @ grasp[:, 0]) - 1.0) < 1e-4
        np.testing.assert_allclose(palm[:, 2], -grasp[:, 2], atol=1e-4)


def _percept(points, affordances):
    return Percept(points=points, normals=points, mask=None, affordances=affordances,
                   scores=np.ones(len(affordances)), cameras=("perception",), masks=(),
                   camera=None, table_plane=np.array([0, 0, 1.0, 0]))


def test_prior_affordances_are_relative_to_the_cloud_centroid_and_fill_the_tokens():
    rng = np.random.default_rng(1)
    points = rng.normal([0.1, 0.2, 0.04], 0.02, (200, 3))
    perceived = np.array([[0.11, 0.21, 0.05, np.pi, 0.0, 0.3], [0.09, 0.2, 0.05, np.pi, 0.0, -0.2]])
    inputs = prior_inputs.prior_affordances(_percept(points, perceived), 5)
    assert inputs.shape == (5, 6) and inputs.dtype == np.float32
    np.testing.assert_allclose(inputs[:2, :3], perceived[:, :3] - points.mean(axis=0), atol=1e-6)
    np.testing.assert_allclose(inputs[:2, 3:], prior_inputs.hand_affordances(perceived)[:, 3:], atol=1e-6)
    np.testing.assert_array_equal(inputs[2:], inputs[[0, 1, 0]])  # Best first, repeated.
    # Moving the object moves the cloud and the grasps alike: the inputs stay.
    shifted = prior_inputs.prior_affordances(_percept(points + [0.2, -0.1, 0], perceived + [0.2, -0.1, 0, 0, 0, 0]), 5)
    np.testing.assert_allclose(shifted, inputs, atol=1e-6)
    with pytest.raises(ValueError, match="positive integer"):
        prior_inputs.prior_affordances(_percept(points, perceived), 0)
