"""What the pose prior takes as affordances: one conversion for grasp synthesis and run time.

Perception proposes grasps in its own frame convention, in the world frame
(`tdrl_suite.perception.affordance`). The prior is given them (`prior_affordances`)

- with the orientation turned into the hand's (`hand_affordances`: the grasp library's
  convention, a grasp from above is (x, y, z, 0, 0, yaw) with |yaw| <= pi / 2), and
- with the position taken relative to the centroid of the perceived cloud, so that
  what the prior sees does not depend on where the object lies on the table (the
  object's reset range spans 45 cm; the grasps it is trained on spread over all of it).

The grasp library stores these for every grasp's scene (`grasps.synthesize` perceives
the scene exactly as the T-DRL conditioner does), so training and run-time inputs come
from one function and one distribution.
"""

import numpy as np
from scipy.spatial.transform import Rotation

# Perception's grasp frame has x along the closing axis, y across the fingers and z along
# the approach (down, for a grasp from above); the grasp library's hand frame has x across
# the fingers (thumb to little finger), y along the fingers (the power grasp closes the
# fingers onto the thumb along it) and z out of the back of the palm (up, palm down).
# Columns: the hand's axes in perception's frame.
_HAND_IN_PERCEPTION_FRAME = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def hand_affordances(perceived: np.ndarray) -> np.ndarray:
    """(M, 6) perception affordances -> the grasp library's convention, world frame.

    Same position; the orientation becomes the hand's (see `expert.grasps`). A closing axis
    has no sign, so the hand may also turn by pi about its palm normal; the turn with the
    smaller |yaw| is kept, as the library's hand yaws lie within the arm's reach around 0.
    """
    perceived = np.asarray(perceived, np.float64)
    hand = Rotation.from_euler("xyz", perceived[:, 3:]).as_matrix() @ _HAND_IN_PERCEPTION_FRAME
    angles = Rotation.from_matrix(hand).as_euler("xyz")
    turned = Rotation.from_matrix(hand @ np.diag([-1.0, -1.0, 1.0])).as_euler("xyz")
    angles = np.where(np.abs(turned[:, 2:]) < np.abs(angles[:, 2:]), turned, angles)
    return np.concatenate([perceived[:, :3], angles], axis=1).astype(np.float32)


def prior_affordances(percept, num_affordances: int) -> np.ndarray:
    """(num_affordances, 6) float32: a `perception.Percept`'s grasps as the prior takes them.

    Hand-convention orientations, positions relative to the perceived cloud's centroid,
    best first; fewer grasps than `num_affordances` are repeated, best first, to fill the
    tokens.
    """
    if int(num_affordances) != num_affordances or num_affordances < 1:
        raise ValueError(f"num_affordances must be a positive integer, got {num_affordances!r}")
    if len(percept.affordances) == 0:
        raise ValueError("the percept has no affordances")
    rows = np.arange(int(num_affordances)) % len(percept.affordances)
    affordances = hand_affordances(percept.affordances)[rows]
    affordances[:, :3] -= np.asarray(percept.points, np.float64).mean(axis=0).astype(np.float32)
    return affordances
