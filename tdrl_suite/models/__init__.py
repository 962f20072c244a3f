"""The pose transformer: its model, training, baselines, evaluation, tuples and the shipped prior."""

from tdrl_suite.models.prior import PosePrior
from tdrl_suite.models import pose_dataset

__all__ = ["PosePrior", "pose_dataset"]
