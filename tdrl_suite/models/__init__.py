from tdrl_suite.models.prior import PosePrior
from tdrl_suite.models import contactpose, demos, grasps, placement, pose_dataset

__all__ = ["PosePrior", "contactpose", "demos", "grasps", "placement", "pose_dataset"]
