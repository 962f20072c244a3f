"""Relocate rewards as pure functions of positions and joint angles.

`dense` is DAPG's relocate reward with the correct sign on the palm-object term
(Gymnasium-Robotics 1.4.2 ships it positive, its PR #220); `sparse` is the paper's
NPG baseline r_o:t; `pose` is the paper's Eq. 6.
"""

import dataclasses

import numpy as np

REWARD_KINDS = ("dense", "sparse", "pose")
LIFT_HEIGHT = 0.04  # Object z above which DAPG counts it as lifted.
NEAR_TARGET, AT_TARGET = 0.1, 0.05  # Proximity-bonus radii (m).


def _distance(a, b) -> float:
    return float(np.linalg.norm(a - b))


def lift_and_proximity_bonus(object_position, target_position) -> float:
    """DAPG's bonuses: +10 within 10 cm of the target, +20 more within 5 cm."""
    distance = _distance(object_position, target_position)
    return 10.0 * (distance < NEAR_TARGET) + 20.0 * (distance < AT_TARGET)


def dense_reward(palm_position, object_position, target_position) -> float:
    """DAPG relocate: approach, then (once lifted) carry the object to the target."""
    reward = -0.1 * _distance(palm_position, object_position)
    if object_position[2] > LIFT_HEIGHT:
        reward += 1.0
        reward -= 0.5 * _distance(palm_position, target_position)
        reward -= 0.5 * _distance(object_position, target_position)
    return float(reward + lift_and_proximity_bonus(object_position, target_position))


def sparse_reward(object_position, target_position) -> float:
    """The paper's baseline reward r_o:t = -|object - target|."""
    return -_distance(object_position, target_position)


def joint_reward(finger_positions, target_pose) -> float:
    """r_joints = -mean((q_fingers - q_target)^2) over the 22 finger joints."""
    return -float(np.mean(np.square(finger_positions - target_pose)))


@dataclasses.dataclass(frozen=True)
class PoseRewardConfig:
    """Weights of the paper's Eq. 6.

    Attributes:
      joint_weight: lambda_1, on r_joints during the first `switch_step` steps.
      reach_weight: lambda_2, on r_h:o = -|palm - object| afterwards.
      relocate_weight: lambda_3, on r_o:t = -|object - target| afterwards.
      switch_step: step at which shaping toward the pose stops; None means 15% of
        the horizon (the paper's 150 of 1000).
      bonuses: add DAPG's lift and proximity bonuses after the switch. On by
        default: the distance terms alone never reward lifting, and the bonuses make
        relocation discoverable within a CPU-sized sample budget.
    """

    joint_weight: float = 1.0
    reach_weight: float = 0.5
    relocate_weight: float = 1.0
    switch_step: int | None = None
    bonuses: bool = True

    def resolved_switch_step(self, horizon: int) -> int:
        if self.switch_step is None:
            return int(round(0.15 * horizon))
        if not 0 <= self.switch_step <= horizon:
            raise ValueError(f"switch_step must lie in [0, horizon={horizon}], got {self.switch_step}")
        return self.switch_step


def pose_reward(step, switch_step, finger_positions, target_pose, palm_position,
                object_position, target_position, config: PoseRewardConfig) -> float:
    """Eq. 6: lambda_1 r_joints before `switch_step` (1-based step count), then
    lambda_2 r_h:o + lambda_3 r_o:t (+ DAPG's bonuses if `config.bonuses`)."""
    if step <= switch_step:
        return config.joint_weight * joint_reward(finger_positions, target_pose)
    reward = (-config.reach_weight * _distance(palm_position, object_position)
              - config.relocate_weight * _distance(object_position, target_position))
    if config.bonuses:
        if object_position[2] > LIFT_HEIGHT:
            reward += 1.0
        reward += lift_and_proximity_bonus(object_position, target_position)
    return float(reward)
