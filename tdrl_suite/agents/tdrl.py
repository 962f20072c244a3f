"""The T-DRL actor's episode conditioner: first frame -> affordances -> pose prior -> target pose.

At ``observe_first`` the actor (``npg.NPGActor`` with this conditioner) perceives the
object in the first frame, queries the pose prior once with the M affordances and
N - 1 reference poses drawn, seeded, from the object's training grasps, sets the
episode's target pose on the task (reward 'pose', the paper's Eq. 6), and appends
the pose to every observation of the episode. This is the only place where task,
perception and prior meet at run time; the conversion from perception's grasps to the
prior's inputs is `models.prior_inputs.prior_affordances`, which grasp synthesis also uses.
"""

import dataclasses
import os

import numpy as np
from absl import logging

from tdrl_suite.agents import interfaces
from tdrl_suite.tasks.joints import FINGER_JOINTS


class PoseConditioner(interfaces.EpisodeConditioner):
    """Predicts and sets one natural finger pose per episode.

    If perception fails (object out of view), the episode gets the mean of the
    reference poses instead, and the trajectory's ``perceived`` extra says so.
    """

    feature_size = len(FINGER_JOINTS)

    def __init__(self, environment, prior, training_poses: np.ndarray, camera=None):
        from tdrl_suite import perception  # Renders with EGL: imported only for T-DRL.
        from tdrl_suite.models import prior_inputs  # Loads JAX, which the prior needs anyway.

        self._perception = perception
        self._prior_inputs = prior_inputs
        self._environment = environment
        self._prior = prior
        self._camera = perception.PERCEPTION_CAMERA if camera is None else camera
        self._num_affordances = prior.config.num_affordances
        self._num_references = prior.config.num_reference_poses
        self._training_poses = np.asarray(training_poses, np.float32)
        if self._training_poses.ndim != 2 or self._training_poses.shape[1] != self.feature_size:
            raise ValueError(
                f"training poses must be (K, {self.feature_size}), got {self._training_poses.shape}"
            )
        if len(self._training_poses) < self._num_references:
            raise ValueError(
                f"{len(self._training_poses)} training grasps, fewer than the "
                f"{self._num_references} reference poses the prior takes"
            )

    def __call__(self, timestep, rng):
        del timestep  # The frame is rendered from the physics after the reset.
        picks = rng.choice(len(self._training_poses), self._num_references, replace=False)
        references = self._training_poses[picks]
        try:
            percept = self._perception.perceive(
                self._environment.physics,
                camera=self._camera,
                num_affordances=self._num_affordances,
                seed=rng,
            )
        except self._perception.PerceptionError as error:
            logging.warning("perception failed, using the mean reference pose: %s", error)
            affordances = np.full((self._num_affordances, 6), np.nan, np.float32)
            pose = references.mean(axis=0)
            perceived = False
        else:
            affordances = self._prior_inputs.prior_affordances(percept, self._num_affordances)
            pose = np.asarray(self._prior(affordances, references), np.float32)
            perceived = True
        self._environment.task.set_target_pose(pose)
        logging.debug("episode target pose %s", np.array2string(pose, precision=3))
        extras = {
            "target_pose": pose,
            "affordances": affordances,
            "reference_poses": references,
            "perceived": np.array(perceived),
        }
        return pose, extras


class MeanPoseConditioner(interfaces.EpisodeConditioner):
    """Sets the mean of the object's training poses in every episode: no perception, no
    prior. The ablation that isolates what the transformer adds over a fixed pose."""

    feature_size = len(FINGER_JOINTS)

    def __init__(self, environment, training_poses: np.ndarray):
        self._environment = environment
        training_poses = np.asarray(training_poses, np.float32)
        if training_poses.ndim != 2 or training_poses.shape[1] != self.feature_size:
            raise ValueError(f"training poses must be (K, {self.feature_size}), got {training_poses.shape}")
        self._pose = training_poses.mean(axis=0)

    def __call__(self, timestep, rng):
        del timestep, rng
        self._environment.task.set_target_pose(self._pose)
        return self._pose.copy(), {"target_pose": self._pose.copy()}


# A directory of pose data holds these files, as `tdrl_suite/data/` does: a shipped policy
# keeps the grasp library and prior its conditioner was trained with beside it.
POSE_DATA_FILES = {"library_path": "grasp_library.npz", "prior_path": "pose_prior.msgpack"}


def pose_data_paths(directory: str | None) -> dict:
    """``PoseConditionerFactory`` keywords for the pose data in ``directory`` (None: the package's)."""
    if directory is None:
        return {}
    paths = {key: os.path.join(directory, name) for key, name in POSE_DATA_FILES.items()}
    missing = [path for path in paths.values() if not os.path.isfile(path)]
    if missing:
        raise FileNotFoundError(f"pose data directory {directory!r} lacks {', '.join(missing)}")
    return paths


@dataclasses.dataclass(frozen=True)
class PoseConditionerFactory:
    """Picklable ``environment -> PoseConditioner``; loads the prior and library in the worker.

    Attributes:
      object_name: the prop whose grasp library gives the reference poses.
      prior_path: pose-prior checkpoint; None for the shipped one.
      library_path: grasp-library file; None for the shipped one.
      pose_prior: 'transformer' (``PoseConditioner`` with the prior at ``prior_path``) or
        'mean_pose' (``MeanPoseConditioner``).
    """

    object_name: str
    prior_path: str | None = None
    library_path: str | None = None
    pose_prior: str = "transformer"

    feature_size = len(FINGER_JOINTS)

    def __call__(self, environment) -> PoseConditioner:
        from tdrl_suite.expert import grasps
        from tdrl_suite.models import PosePrior

        library = grasps.load_library(self.object_name, self.library_path)
        training_poses = library.finger_poses[library.split == "train"]
        if self.pose_prior == "mean_pose":
            return MeanPoseConditioner(environment, training_poses)
        if self.pose_prior == "transformer":
            return PoseConditioner(environment, PosePrior.load(self.prior_path), training_poses)
        raise ValueError(f"unknown pose prior {self.pose_prior!r}; valid: transformer, mean_pose")
