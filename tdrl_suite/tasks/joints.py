"""The ADROIT joint order used by every array of joints in tdrl_suite.

Defined once here and imported everywhere else (perception, models, agents).
Ranges are the joint limits of the compiled hand model (radians, metres); a test
checks them against MuJoCo so they cannot drift.
"""

import numpy as np

# The 6-DoF mount: slides along the forearm body's x / y / z axes, then rotations.
# In the world frame ARTx is sideways (x), ARTy vertical (z), ARTz forward (y).
ARM_JOINTS = ("ARTx", "ARTy", "ARTz", "ARRx", "ARRy", "ARRz")
WRIST_JOINTS = ("WRJ1", "WRJ0")
# 22 finger joints: the paper's 21 ContactPose-style joints plus the little
# finger's metacarpal LFJ4. Within a finger, J3/J4 is the base, J0 the tip.
FINGER_JOINTS = (
    "FFJ3", "FFJ2", "FFJ1", "FFJ0",
    "MFJ3", "MFJ2", "MFJ1", "MFJ0",
    "RFJ3", "RFJ2", "RFJ1", "RFJ0",
    "LFJ4", "LFJ3", "LFJ2", "LFJ1", "LFJ0",
    "THJ4", "THJ3", "THJ2", "THJ1", "THJ0",
)
# All 30 actuated joints, in actuator order.
ACTUATED_JOINTS = ARM_JOINTS + WRIST_JOINTS + FINGER_JOINTS

# Vertical mount slide widened from DAPG's [0, 0.2] so the palm reaches the table.
ARTY_RANGE = (-0.2, 0.2)

_RANGES = {
    "ARTx": (-0.25, 0.25), "ARTy": ARTY_RANGE, "ARTz": (-0.3, 0.5),
    "ARRx": (-0.75, 0.75), "ARRy": (-0.75, 0.75), "ARRz": (-0.75, 0.75),
    "WRJ1": (-0.524, 0.175), "WRJ0": (-0.785, 0.611),
    "FFJ3": (-0.436, 0.436), "FFJ2": (0.0, 1.571), "FFJ1": (0.0, 1.571), "FFJ0": (0.0, 1.571),
    "MFJ3": (-0.436, 0.436), "MFJ2": (0.0, 1.571), "MFJ1": (0.0, 1.571), "MFJ0": (0.0, 1.571),
    "RFJ3": (-0.436, 0.436), "RFJ2": (0.0, 1.571), "RFJ1": (0.0, 1.571), "RFJ0": (0.0, 1.571),
    "LFJ4": (0.0, 0.698), "LFJ3": (-0.436, 0.436), "LFJ2": (0.0, 1.571), "LFJ1": (0.0, 1.571),
    "LFJ0": (0.0, 1.571),
    "THJ4": (-1.047, 1.047), "THJ3": (0.0, 1.309), "THJ2": (-0.262, 0.262),
    "THJ1": (-0.524, 0.524), "THJ0": (-1.571, 0.0),
}

# (30, 2) and (22, 2) arrays of [low, high] in the orders above.
ACTUATED_JOINT_RANGES = np.array([_RANGES[name] for name in ACTUATED_JOINTS])
FINGER_JOINT_RANGES = np.array([_RANGES[name] for name in FINGER_JOINTS])
