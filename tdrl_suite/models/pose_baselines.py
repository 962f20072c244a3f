"""Simple pose estimators that the pose transformer is measured against (issue 5).

- ``mean_reference_pose``: the mean of the N−1 reference poses (what the object's grasps
  look like on average, ignoring the affordance).
- ``NearestNeighbour``: the training target whose first affordance is closest (in
  standardised units of the transformer's affordance features) to the query's first
  affordance.
- ``PoseMLP``: a multi-layer perceptron over the flattened inputs, with the transformer's
  input scaling and joint-limit squashing, trained by the same ``train_pose.train``.
"""

import dataclasses

import flax.linen as nn
import jax.numpy as jnp
import numpy as np

from tdrl_suite.models.pose_transformer import (
    NUM_FINGER_JOINTS, affordance_features, check_yaw_encoding, scaled_inputs, squash_to_limits)


def mean_reference_pose(affordances: np.ndarray, reference_poses: np.ndarray) -> np.ndarray:
    """(B, M, 6), (B, N−1, 22) → (B, 22): the mean reference pose."""
    del affordances  # The baseline ignores where the hand grasps.
    return np.asarray(reference_poses).mean(axis=-2)


class NearestNeighbour:
    """Retrieves the training target pose whose first affordance is nearest to the query's."""

    def __init__(self, affordances: np.ndarray, target_poses: np.ndarray, yaw_encoding: str):
        self._yaw_encoding = yaw_encoding
        keys = affordance_features(np.asarray(affordances)[:, 0, :], yaw_encoding)
        self._mean, self._std = keys.mean(0), np.maximum(keys.std(0), 1e-6)
        self._keys = (keys - self._mean) / self._std
        self._targets = np.asarray(target_poses)

    def __call__(self, affordances: np.ndarray, reference_poses: np.ndarray) -> np.ndarray:
        del reference_poses  # Retrieval is by affordance only.
        queries = affordance_features(np.asarray(affordances)[:, 0, :], self._yaw_encoding)
        queries = (queries - self._mean) / self._std
        distances = ((queries[:, None, :] - self._keys[None, :, :]) ** 2).sum(-1)
        return self._targets[distances.argmin(axis=1)]


@dataclasses.dataclass(frozen=True)
class PoseMLPConfig:
    """Sizes of the MLP baseline.

    Attributes:
      hidden_dims: widths of the hidden layers (ReLU); the default gives 43.8k parameters,
        about the default pose transformer's 43.2k.
      yaw_encoding: as the transformer's (``PoseTransformerConfig.yaw_encoding``).
    """

    hidden_dims: tuple[int, ...] = (150, 150)
    yaw_encoding: str = "periodic"

    def __post_init__(self):
        check_yaw_encoding(self.yaw_encoding)


class PoseMLP(nn.Module):
    """(B, M, 6), (B, N−1, 22) → (B, 22) through an MLP on the concatenated inputs."""

    config: PoseMLPConfig

    @nn.compact
    def __call__(self, affordances, reference_poses):
        affordances, poses = scaled_inputs(self, affordances, reference_poses)
        hidden = jnp.concatenate([affordances.reshape(affordances.shape[0], -1),
                                  poses.reshape(poses.shape[0], -1)], axis=-1)
        for width in self.config.hidden_dims:
            hidden = nn.relu(nn.Dense(width)(hidden))
        return squash_to_limits(nn.Dense(NUM_FINGER_JOINTS)(hidden))
