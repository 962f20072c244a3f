"""Placing the ADROIT hand at a grasp: finger poses, top grasps, arm IK and control.

Used by grasp synthesis (`grasps`) and by the scripted demos (`demos`):
- `PRESHAPE` / `POWER_GRASP` are the open and closed hand of the power synergy;
  `finger_pose` builds a pose from joint names.
- `TOP_GRASPS` are each object's grasps from above, in the object's frame;
  `grasp_site_offset` and `choose_top_grasp` turn one into a world position and hand yaw.
- `ArmIK` solves the 8 mount and wrist joints that put the grasp site at a position
  with the palm facing down and a given yaw, on a private `MjData` (no effect on the
  episode).
- `arm_control` turns mount joint targets into the affine mount actuators' ctrl as a
  stiff PD law with gravity compensation: the actuators' own stiffness (200 N/m) is too
  soft to track a reach in time (the palm lags and overshoots: results/README.md,
  'Hand placement');
  `wrist_control` holds the wrist against gravity.
"""

from typing import NamedTuple

import mujoco
import numpy as np

from tdrl_suite.tasks import joints

NUM_PLACEMENT_JOINTS = len(joints.ARM_JOINTS) + len(joints.WRIST_JOINTS)
# Mount PD gains on top of gravity compensation (N/m or N m/rad, N s/m). On
# relocate_apple a softer kp lags and fails, a stiffer one goes unstable (ctrl is held
# for 5 substeps), and these track (results/README.md, 'Hand placement').
ARM_KP, ARM_KD = 800.0, 10.0
# Hand yaw the wrist (WRJ1) plus the mount's yaw (ARRy) reach over the workspace.
YAW_RANGE = (-1.25, 0.9)
_ROTATION_WEIGHT = 0.3  # metres per radian in the IK error: position comes first.
# Damped least squares: the damping keeps (J J' + damping) invertible near singularities.
_IK_DAMPING = 1e-3 * np.eye(6)
_FINGER_INDEX = {name: index for index, name in enumerate(joints.FINGER_JOINTS)}


def finger_pose(**angles) -> np.ndarray:
    """A (22,) finger pose from `JOINT=angle` keywords; unnamed joints are 0."""
    unknown = sorted(set(angles) - set(_FINGER_INDEX))
    if unknown:
        raise ValueError(f"unknown finger joints {unknown}; valid: {', '.join(joints.FINGER_JOINTS)}")
    pose = np.zeros(len(joints.FINGER_JOINTS))
    for name, angle in angles.items():
        pose[_FINGER_INDEX[name]] = angle
    return pose


# Open hand with the thumb rotated under the palm, ready to oppose the fingers.
PRESHAPE = finger_pose(THJ4=0.6, THJ3=0.3, THJ0=-0.2)
# Power grasp: the four fingers curl (MCP, PIP, DIP) and the thumb opposes them.
POWER_GRASP = finger_pose(
    **{f"{finger}J{j}": angle for finger in ("FF", "MF", "RF", "LF")
       for j, angle in ((2, 1.4), (1, 1.5), (0, 1.2))},
    THJ4=0.9, THJ3=1.3, THJ2=0.2, THJ1=0.4, THJ0=-0.6)


def yaw_matrix(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def feasible_yaw(axis_angle: float) -> float:
    """The hand yaw closest to `axis_angle` modulo pi that the arm reaches.

    A hand grasping across an elongated object may turn either way (pi symmetry).
    """
    candidates = axis_angle + np.pi * np.arange(-2, 3)
    clipped = np.clip(candidates, *YAW_RANGE)
    return float(clipped[np.argmin(np.abs(candidates - clipped))])


class ArmIK:
    """Damped least-squares IK of the grasp site over the 6 mount + 2 wrist joints."""

    def __init__(self, physics, hand):
        self._model = physics.model.ptr
        self._data = mujoco.MjData(self._model)
        bound = physics.bind(hand.joints[:NUM_PLACEMENT_JOINTS])
        self._qpos_adr, self._dof_adr = bound.qposadr.copy(), bound.dofadr.copy()
        self._range = bound.range.copy()
        self._site = physics.bind(hand.grasp_site).element_id
        mujoco.mj_kinematics(self._model, self._data)
        self.initial_site_position = self._data.site_xpos[self._site].copy()
        self._initial_rotation = self._data.site_xmat[self._site].reshape(3, 3).copy()

    def solve(self, position, yaw=0.0, initial=None, iterations=50):
        """Joint targets (8,) placing the grasp site at `position`, palm down, at `yaw`.

        Joint limits are respected; an unreachable pose returns the closest one found.
        """
        data = self._data
        q = np.zeros(NUM_PLACEMENT_JOINTS) if initial is None else np.array(initial, float)
        target_rotation = yaw_matrix(yaw) @ self._initial_rotation
        jac_pos, jac_rot = np.zeros((3, self._model.nv)), np.zeros((3, self._model.nv))
        quat, rot_error = np.zeros(4), np.zeros(3)
        for _ in range(iterations):
            data.qpos[self._qpos_adr] = q
            mujoco.mj_kinematics(self._model, data)
            mujoco.mj_comPos(self._model, data)
            pos_error = position - data.site_xpos[self._site]
            mujoco.mju_mat2Quat(quat, (target_rotation @ data.site_xmat[self._site].reshape(3, 3).T).ravel())
            mujoco.mju_quat2Vel(rot_error, quat, 1.0)
            # np.concatenate, not np.r_: the same array at a fraction of the call's cost, in
            # a loop that runs hundreds of times per episode.
            error = np.concatenate((pos_error, _ROTATION_WEIGHT * rot_error))
            if np.linalg.norm(error) < 1e-5:
                break
            mujoco.mj_jacSite(self._model, data, jac_pos, jac_rot, self._site)
            jac = np.concatenate(
                (jac_pos[:, self._dof_adr], _ROTATION_WEIGHT * jac_rot[:, self._dof_adr]))
            step = jac.T @ np.linalg.solve(jac @ jac.T + _IK_DAMPING, error)
            q = np.clip(q + step, self._range[:, 0], self._range[:, 1])
        return q

    def position_error(self, q, position) -> float:
        """Distance (m) of the grasp site at joint angles `q` (8,) from `position`."""
        self._data.qpos[self._qpos_adr] = q
        mujoco.mj_kinematics(self._model, self._data)
        return float(np.linalg.norm(self._data.site_xpos[self._site] - position))


def arm_control(physics, hand, arm_targets, arm_velocities=None):
    """Mount ctrl (6,) tracking `arm_targets` with PD + gravity compensation.

    The mount actuators are affine (force = 500 u - 200 q): u is chosen so the force
    equals kp (q* - q) + kd (q'* - q') + d q'* + qfrc_bias, where d is the joints'
    damping (20): the velocity feed-forward removes the lag a moving target has
    under damping (measured without it: results/README.md, 'Hand placement').
    """
    arm = physics.bind(hand.joints[:len(joints.ARM_JOINTS)])
    actuators = physics.bind(hand.actuators[:len(joints.ARM_JOINTS)])
    gain, bias_gain = actuators.gainprm[:, 0], -actuators.biasprm[:, 1]
    velocities = np.zeros(len(arm.qpos)) if arm_velocities is None else np.asarray(arm_velocities)
    damping = physics.model.dof_damping[arm.dofadr]
    force = (ARM_KP * (np.asarray(arm_targets) - arm.qpos) + ARM_KD * (velocities - arm.qvel)
             + damping * velocities + physics.data.qfrc_bias[arm.dofadr])
    return (force + bias_gain * arm.qpos) / gain


def wrist_control(physics, hand, wrist_targets):
    """Wrist ctrl (2,) that holds `wrist_targets` against gravity.

    The wrist servos are soft (kp 10): uncompensated, WRJ0 sags with the palm facing
    down, centimetres at the grasp site (results/README.md, 'Hand placement'), so the
    command leads by bias / kp.
    """
    wrist = hand.joints[len(joints.ARM_JOINTS):NUM_PLACEMENT_JOINTS]
    kp = physics.bind(hand.actuators[len(joints.ARM_JOINTS):NUM_PLACEMENT_JOINTS]).gainprm[:, 0]
    return np.asarray(wrist_targets) + physics.data.qfrc_bias[physics.bind(wrist).dofadr] / kp


class TopGrasp(NamedTuple):
    """A top grasp in the object's frame.

    Attributes:
      yaw_offset: hand yaw minus the long axis' yaw (0: the fingers wrap across the
        long axis; pi/2: across the short side; None: any yaw, as for a sphere, so
        the hand keeps yaw 0). The hand may also turn by pi.
      along: grasp-site offset from the centre of mass along the long axis (m).
      height: grasp-site height above the centre of mass (m).
      forward: grasp-site offset along the hand's finger direction (m).
      lateral: grasp-site offset along the hand's thumb-to-little-finger axis (m).
    """

    yaw_offset: float
    along: float
    height: float
    forward: float
    lateral: float = 0.0


# Top grasps per object. Chosen from two measurements: holding in the lift-and-shake
# test with the hand placed directly (power synergy, hand yaws -0.4 / 0 / 0.4, object
# turned by 0 and pi), then the scripted demo's success over 12 episodes for a few
# values of each offset. Grasp sites higher than these fail: the curling fingers push
# the object out of the hand before the thumb arrives.
TOP_GRASPS = {
    "apple": (TopGrasp(None, 0.0, -0.005, 0.0),),
    "banana": (TopGrasp(0.0, 0.0, 0.0, -0.03), TopGrasp(np.pi / 2, 0.0, -0.005, 0.015, 0.015)),
    "light_bulb": (TopGrasp(0.0, 0.0, -0.01, -0.015, -0.015),),
    "camera": (TopGrasp(0.0, 0.0, 0.0, 0.0),),
    # The 2.4 cm handle lies flat on the table: few placements hold it (the scripted demo
    # with it: results/README.md, 'Scripted expert'; the demos use `demos.DEMO_GRASPS`).
    "hammer": (TopGrasp(0.0, 0.0, 0.0, 0.0, -0.03),),
    # The bottle's site sits 2 cm below its axis: 1 cm below, the grasp across the axis
    # (hand yaw = bottle yaw) slipped out in the lift and shake, so the grasp library
    # lacked those yaws; 2 cm below, it holds there, and the expert succeeds as often
    # (results/pose_eval/bottle_coverage/README.md).
    "bottle": (TopGrasp(0.0, 0.0, -0.02, 0.0, -0.03),),
}


def grasp_site_offset(grasp: TopGrasp, axis_yaw: float, hand_yaw: float) -> np.ndarray:
    """World offset of the grasp site from the centre of mass for `grasp`."""
    return (yaw_matrix(axis_yaw) @ np.array([grasp.along, 0.0, 0.0])
            + yaw_matrix(hand_yaw) @ np.array([grasp.lateral, grasp.forward, grasp.height]))


def choose_top_grasp(object_name: str, axis_yaw: float):
    """(grasp, hand yaw) of the object's top grasps that the arm reaches best.

    The hand yaw is the grasp's yaw relative to the long axis plus a multiple of pi,
    clipped to `YAW_RANGE`; the grasp with the smallest clipping wins.
    """
    best = None
    for grasp in TOP_GRASPS[object_name]:
        if grasp.yaw_offset is None:
            return grasp, 0.0
        yaw = feasible_yaw(axis_yaw + grasp.yaw_offset)
        misalignment = abs(np.angle(np.exp(2j * (yaw - axis_yaw - grasp.yaw_offset)))) / 2
        if best is None or misalignment < best[2]:
            best = (grasp, yaw, misalignment)
    return best[0], best[1]
