"""Scripted demonstrations of every Relocate task.

`ScriptedPolicy(env)` approaches the object from above, pre-shapes the hand, closes
the fingers, lifts, carries the object to the target and holds it there. It is
*privileged*: it reads the object's ground-truth pose and the target from the
physics (no perception), so it proves the tasks are solvable and produces state-action
trajectories for demo-augmented training and behaviour cloning. It grasps with the
object's top grasp from `placement.TOP_GRASPS` (the hand yaw the arm reaches best; the
hammer's and the camera's grasps are overridden below) and
the power synergy `placement.POWER_GRASP`; the mount is driven by `placement.arm_control`
through `placement.ArmIK`.

    env = tdrl_suite.tasks.load("relocate_banana", seed=0)
    policy = ScriptedPolicy(env)
    timestep = env.reset(); policy.reset(timestep)
    while not timestep.last():
        timestep = env.step(policy(timestep))

Recorded in the policy's observation format by `agents.npg.record_demonstrations`
(the one episode loop and demonstrations format).
"""

from typing import NamedTuple

import numpy as np

from tdrl_suite import tasks
from tdrl_suite.expert import placement

# Phase lengths in control steps (0.01 s each): approach a point above the grasp,
# descend, settle, close the fingers, carry to the target, then hold until the episode
# ends (> 25 steps at the target succeed). Approach and settle wait (at most
# MAX_WAIT steps) until the palm is within ARRIVED of its goal: arriving diagonally,
# the fingertips land on the object and push it (measured on the bottle).
APPROACH_STEPS, DESCEND_STEPS, SETTLE_STEPS, CLOSE_STEPS, CARRY_STEPS = 35, 20, 5, 25, 50
MAX_WAIT, ARRIVED = 15, 0.01
HOVER_HEIGHT = 0.12  # Height above the grasp point at the end of the approach (m).
REACHED = 0.005  # IK position error (m) below which a grasp point counts as reachable.
# The expert's overrides of `placement.TOP_GRASPS` (grasp synthesis takes the expert's
# plan, so the grasp library has them too):
# candidates in order of preference, each yaw offset taken as it is (not modulo pi: the
# object's two ends differ); the first the arm reaches at exactly that hand yaw wins.
# Hammer: the handle diagonal across the palm, at whichever of the four diagonals the
# arm reaches (they are 90 degrees apart and `placement.YAW_RANGE` spans 2.15 rad; the
# arm was not seen to reach two of them exactly, so their order does not matter).
# The former single grasp across the handle, head on the hand's -x side, had its yaw
# clipped by up to 90 degrees in most episodes and slipped out; taking the other side
# when clipped did worse. Success by hand yaw - handle yaw favoured the diagonals
# (+-45 and +-135 degrees). Most failures left are objects at the far edge (y > 0.3),
# where no diagonal is reachable. Offsets, each chosen from a scan of its values: 3 cm
# from the centre of mass towards the head, 3.5 cm back along the fingers, 0.75 cm to
# the thumb side. A tighter wrap (finger J0-J2 closed to 1.6 rad, the ctrl limit) did
# not help. The success of each choice: results/README.md, 'Scripted expert'.
# Camera: the same four diagonals of its long axis (the 11 cm side), at its centre. The
# library's grasp across the long axis, lens towards the fingertips, failed most where the
# arm reached it exactly; the episodes where the arm clipped its yaw by 0.3-1.3 rad never
# failed. The diagonal holds with the common 25-step close: the 35 steps the former grasp
# took left a deterministic clone, ~10 steps slower than the expert, too little time at
# the target (results/README.md, 'Scripted expert' and session 10).
_DIAGONALS = (45, 135, -45, -135)
_HAMMER = placement.TopGrasp(0.0, 0.03, 0.0, -0.035, -0.0075)
DEMO_GRASPS = {name: tuple(grasp._replace(yaw_offset=np.radians(offset)) for offset in _DIAGONALS)
               for name, grasp in (("hammer", _HAMMER), ("camera", placement.TOP_GRASPS["camera"][0]))}


def _smooth(fraction: float) -> float:
    """Minimum-jerk interpolation weight for `fraction` of a segment (clipped to [0, 1])."""
    s = float(np.clip(fraction, 0.0, 1.0))
    return s ** 3 * (10 - 15 * s + 6 * s ** 2)


def object_long_axis_angle(physics, prop) -> float:
    """World yaw of the prop's long axis (its local x for round props)."""
    axis = prop.spec.long_axis or (1.0, 0.0, 0.0)
    world_axis = physics.bind(prop.body).xmat.reshape(3, 3) @ np.asarray(axis, float)
    return float(np.arctan2(world_axis[1], world_axis[0]))


class GraspPlan(NamedTuple):
    """The scripted expert's grasp for one episode: which grasp, hand yaw, grasp-site point."""

    grasp: placement.TopGrasp
    yaw: float
    grasp_point: np.ndarray


def plan_grasp(physics, task, ik: placement.ArmIK) -> GraspPlan:
    """The grasp `ScriptedPolicy` takes in this episode, from the object's pose at reset."""
    axis_yaw = object_long_axis_angle(physics, task.prop)
    name = task.object_name
    top_grasp, best_yaw = placement.choose_top_grasp(name, axis_yaw)
    if name in DEMO_GRASPS:
        top_grasp, best_yaw = _choose_demo_grasp(physics, task, ik, DEMO_GRASPS[name], axis_yaw)
    # Near the workspace's edge the arm cannot also turn the hand that far: give up
    # yaw (alignment) before position.
    for yaw in np.linspace(best_yaw, 0.0, 9):
        grasp_point = (task.object_position(physics)
                       + placement.grasp_site_offset(top_grasp, axis_yaw, yaw))
        if ik.position_error(ik.solve(grasp_point, yaw), grasp_point) < REACHED:
            break
    return GraspPlan(top_grasp, float(yaw), grasp_point)


def _choose_demo_grasp(physics, task, ik, candidates, axis_yaw):
    """(grasp, hand yaw): the first of `candidates` (`DEMO_GRASPS`) that the arm
    reaches at exactly its yaw offset, else the one it reaches nearest to it."""
    best = None
    for grasp in candidates:
        exact = float(np.angle(np.exp(1j * (axis_yaw + grasp.yaw_offset))))
        clipped = float(np.clip(exact, *placement.YAW_RANGE))
        yaw = 0.0
        for candidate_yaw in np.linspace(clipped, 0.0, 9):
            grasp_point = (task.object_position(physics)
                           + placement.grasp_site_offset(grasp, axis_yaw, candidate_yaw))
            if ik.position_error(ik.solve(grasp_point, candidate_yaw), grasp_point) < REACHED:
                yaw = float(candidate_yaw)
                break
        error = abs(np.angle(np.exp(1j * (yaw - exact))))
        if error < 1e-9:
            return grasp, yaw
        if best is None or error < best[2]:
            best = (grasp, yaw, error)
    return best[0], best[1]


class ScriptedPolicy:
    """Privileged pick-and-place controller for a `tdrl_suite.tasks` Relocate env."""

    def __init__(self, env, closed_pose=placement.POWER_GRASP):
        self._env = env
        self._task = env.task
        self._closed_pose = np.asarray(closed_pose, float)
        physics = env.physics
        self._ik = placement.ArmIK(physics, self._task.hand)
        ranges = physics.bind(self._task.hand.actuators).ctrlrange.copy()
        self._ctrl_mid, self._ctrl_half_range = ranges.mean(axis=1), (ranges[:, 1] - ranges[:, 0]) / 2
        self._step = None

    def reset(self, timestep):
        """Plans this episode's grasp from the object's pose after `env.reset()`."""
        del timestep
        physics = self._env.physics
        self.plan = plan_grasp(physics, self._task, self._ik)
        self._yaw, self._grasp_point = self.plan.yaw, self.plan.grasp_point
        self._start = self._task.palm_position(physics)
        self._target = self._task.target_position(physics)
        self._carry_offset = None
        self._current_yaw = 0.0
        self._joint_targets = np.zeros(placement.NUM_PLACEMENT_JOINTS)
        self._step, self._phase, self._phase_start = 0, "approach", 0

    @property
    def phase(self) -> str:
        """The current phase: approach, descend, settle, close or carry."""
        return self._phase

    def _enter(self, phase):
        self._phase, self._phase_start = phase, self._step + 1

    def _palm_and_fingers(self, physics):
        """Desired grasp-site position and finger pose at the current step."""
        phase, t = self._phase, self._step - self._phase_start + 1
        hover = self._grasp_point + np.array([0.0, 0.0, HOVER_HEIGHT])
        palm = self._task.palm_position(physics)
        if phase == "approach":
            s = _smooth(t / APPROACH_STEPS)
            self._current_yaw = s * self._yaw
            if t >= APPROACH_STEPS and (np.linalg.norm(palm - hover) < ARRIVED
                                        or t >= APPROACH_STEPS + MAX_WAIT):
                self._enter("descend")
            return self._start + s * (hover - self._start), placement.PRESHAPE
        if phase == "descend":
            if t >= DESCEND_STEPS:
                self._enter("settle")
            return hover + _smooth(t / DESCEND_STEPS) * (self._grasp_point - hover), placement.PRESHAPE
        if phase == "settle":
            if t >= SETTLE_STEPS and (np.linalg.norm(palm - self._grasp_point) < ARRIVED
                                      or t >= SETTLE_STEPS + MAX_WAIT):
                self._enter("close")
            return self._grasp_point, placement.PRESHAPE
        if phase == "close":
            if t >= CLOSE_STEPS:
                self._enter("carry")
            s = min(1.0, t / (CLOSE_STEPS - 5))
            return self._grasp_point, placement.PRESHAPE + s * (self._closed_pose - placement.PRESHAPE)
        if self._carry_offset is None:
            # Carry the object (not the palm) to the target: keep the offset it has now.
            self._carry_offset = palm - self._task.object_position(physics)
        s = _smooth(t / CARRY_STEPS)
        # The hand turns back to yaw 0 on the way, where the arm reaches furthest; the
        # held object's offset from the palm turns with it.
        self._current_yaw = (1 - s) * self._yaw
        goal = self._target + placement.yaw_matrix(self._current_yaw - self._yaw) @ self._carry_offset
        return self._grasp_point + s * (goal - self._grasp_point), self._closed_pose

    def __call__(self, timestep) -> np.ndarray:
        """The action (30,) in [-1, 1] for the current step."""
        del timestep
        if self._step is None:
            raise RuntimeError("call policy.reset(timestep) after env.reset() first")
        physics = self._env.physics
        palm, fingers = self._palm_and_fingers(physics)
        previous = self._joint_targets
        self._joint_targets = self._ik.solve(palm, self._current_yaw, previous)
        velocities = (self._joint_targets[:6] - previous[:6]) / tasks.relocate.CONTROL_TIMESTEP
        ctrl = np.concatenate([placement.arm_control(physics, self._task.hand, self._joint_targets[:6],
                                                  velocities),
                               self._joint_targets[6:], fingers])
        self._step += 1
        return np.clip((ctrl - self._ctrl_mid) / self._ctrl_half_range, -1.0, 1.0)
