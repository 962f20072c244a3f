from tdrl_suite.models.prior import PosePrior
from tdrl_suite.models import demos, grasps, pose_dataset
from tdrl_suite.models import contactpose
