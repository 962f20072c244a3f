from tdrl_suite.models.prior import PosePrior
