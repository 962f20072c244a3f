"""Relocate: grasp an object on the table and carry it to a target in the air.

Episode layout as DAPG's relocate: control every 0.01 s (5 physics steps of
0.002 s), 200 steps by default; object x ~ U(-0.15, 0.15), y ~ U(-0.15, 0.30) on
the table with a random yaw; target x, y ~ U(-0.2, 0.2), z ~ U(0.15, 0.35).
"""

import numpy as np
from dm_control import composer
from dm_control.composer.observation import observable
from dm_env import specs

from tdrl_suite.tasks import joints, rewards

CONTROL_TIMESTEP = 0.01
PHYSICS_TIMESTEP = 0.002
DEFAULT_HORIZON = 200
OBJECT_X_RANGE, OBJECT_Y_RANGE = (-0.15, 0.15), (-0.15, 0.30)
TARGET_X_RANGE, TARGET_Y_RANGE, TARGET_Z_RANGE = (-0.2, 0.2), (-0.2, 0.2), (0.15, 0.35)
GOAL_RADIUS = 0.1
SUCCESS_STEPS = 25  # An episode succeeds with goal_achieved on more steps than this.
# How far above its height after the first step the object must rise to count as lifted in
# `episode_progress`: clear of the table, short of the lowest target (TARGET_Z_RANGE). A rise,
# not DAPG's absolute height (`rewards.LIFT_HEIGHT`), because the objects' centres of mass rest
# at different heights: the same absolute height is a different rise for each.
LIFTED_RISE = 0.05
CAMERA_KINDS = ("rgb", "depth", "segmentation")


def episode_success(goal_achieved_per_step) -> bool:
    """DAPG's evaluate_success: goal achieved on more than 25 steps of the episode."""
    return int(np.sum(goal_achieved_per_step)) > SUCCESS_STEPS


class Relocate(composer.Task):
    """Relocate `prop` to a random target with the ADROIT `hand`."""

    def __init__(self, hand, prop, arena, reward="dense", horizon=DEFAULT_HORIZON,
                 pose_reward_config=rewards.PoseRewardConfig(), cameras=(),
                 camera_size=(128, 128)):
        if reward not in rewards.REWARD_KINDS:
            raise ValueError(f"unknown reward {reward!r}; valid rewards: {', '.join(rewards.REWARD_KINDS)}")
        if int(horizon) != horizon or horizon < 1:
            raise ValueError(f"horizon must be a positive integer, got {horizon!r}")
        self._hand, self._prop, self._arena = hand, prop, arena
        self._reward_kind = reward
        self._horizon = int(horizon)
        self._pose_config = pose_reward_config
        self._switch_step = pose_reward_config.resolved_switch_step(self._horizon)
        arena.attach(hand)
        arena.add_free_entity(prop).freejoint.name = "free_joint"
        self.set_timesteps(control_timestep=CONTROL_TIMESTEP, physics_timestep=PHYSICS_TIMESTEP)

        self._action_spec = specs.BoundedArray(
            shape=(len(joints.ACTUATED_JOINTS),), dtype=np.float64,
            minimum=np.full(len(joints.ACTUATED_JOINTS), -1.0),
            maximum=np.full(len(joints.ACTUATED_JOINTS), 1.0),
            name="\t".join(joints.ACTUATED_JOINTS))

        self._target_pose = None
        self._step_count = 0
        # Per step of the episode, read up to `step_count` only (so never cleared on reset).
        self._object_height = np.zeros(self._horizon)
        self._target_distance = np.zeros(self._horizon)
        self._task_observables = self._build_task_observables(cameras, camera_size)

    # ---------------------------------------------------------------- observables
    def _build_task_observables(self, cameras, camera_size):
        """The task's observables; `cameras` (names, or True for all) enables those
        cameras' RGB, depth and segmentation observables, `<camera>_<kind>`."""
        camera_names = tuple(self._arena.cameras)
        cameras = camera_names if cameras is True else tuple(cameras)
        unknown = sorted(set(cameras) - set(camera_names))
        if unknown:
            raise ValueError(f"unknown cameras {unknown}; valid cameras: {', '.join(camera_names)}")
        height, width = camera_size
        # These run every control step: they index the MuJoCo arrays that
        # `after_compile` caches (dm_control's attribute wrappers cost microseconds a
        # read: bench/README.md, 'Figures formerly in code comments').
        site = lambda name: self._site_xpos[getattr(self, name)]  # noqa: E731
        observables = {
            "hand_joint_positions": lambda _: self._qpos[self._hand_qpos],
            "hand_joint_velocities": lambda _: self._qvel[self._hand_dofs],
            "palm_position": lambda _: site("_palm_site").copy(),
            "object_position": lambda _: site("_object_site").copy(),
            "object_orientation": lambda _: self._xquat[self._object_body].copy(),
            "target_position": lambda _: site("_target_site").copy(),
            "palm_to_object": lambda _: site("_object_site") - site("_palm_site"),
            "palm_to_target": lambda _: site("_target_site") - site("_palm_site"),
            "object_to_target": lambda _: site("_target_site") - site("_object_site"),
            # The episode has a fixed horizon and the pose reward switches at a fixed step,
            # so without the elapsed time the task is not Markov; the scripted expert's
            # phases are timed too, and a clone that cannot see time stalls in them.
            "time_fraction": lambda _: np.array([self._step_count / self._horizon]),
        }
        observables = {name: observable.Generic(fn) for name, fn in observables.items()}
        for observable_ in observables.values():
            observable_.enabled = True
        for camera_name, camera in self._arena.cameras.items():
            for kind in CAMERA_KINDS:
                camera_observable = observable.MJCFCamera(
                    camera, height=height, width=width, depth=kind == "depth",
                    segmentation=kind == "segmentation")
                camera_observable.enabled = camera_name in cameras
                observables[f"{camera_name}_{kind}"] = camera_observable
        return observables

    @property
    def task_observables(self):
        return self._task_observables

    def after_compile(self, physics, random_state):
        """Caches model indices and data arrays for observables and rewards.

        Called again after any recompilation, so the cached views never outlive
        the physics they belong to.
        """
        del random_state
        self._qpos, self._qvel, self._ctrl = physics.data.qpos, physics.data.qvel, physics.data.ctrl
        self._site_xpos, self._xquat = physics.data.site_xpos, physics.data.xquat
        bound = physics.bind(self._hand.joints)
        self._hand_qpos, self._hand_dofs = bound.qposadr.copy(), bound.dofadr.copy()
        self._finger_qpos = physics.bind(self._hand.finger_joints).qposadr.copy()
        self._palm_site = physics.bind(self._hand.grasp_site).element_id
        self._object_site = physics.bind(self._prop.center_of_mass_site).element_id
        self._target_site = physics.bind(self._arena.target_site).element_id
        self._object_body = physics.bind(self._prop.body).element_id
        # Compiled ranges: some actuators take theirs from a default class.
        ranges = physics.bind(self._hand.actuators).ctrlrange.copy()
        self._ctrl_mid = ranges.mean(axis=1)
        self._ctrl_half_range = (ranges[:, 1] - ranges[:, 0]) / 2

    # ------------------------------------------------------------------ accessors
    @property
    def root_entity(self):
        return self._arena

    @property
    def hand(self):
        return self._hand

    @property
    def prop(self):
        return self._prop

    @property
    def arena(self):
        return self._arena

    @property
    def object_name(self) -> str:
        return self._prop.spec.name

    @property
    def horizon(self) -> int:
        return self._horizon

    @property
    def reward_kind(self) -> str:
        return self._reward_kind

    @property
    def switch_step(self) -> int:
        return self._switch_step

    @property
    def step_count(self) -> int:
        """Control steps taken in the current episode."""
        return self._step_count

    def palm_position(self, physics):
        return physics.data.site_xpos[self._palm_site].copy()

    def object_position(self, physics):
        return physics.data.site_xpos[self._object_site].copy()

    def target_position(self, physics):
        return physics.data.site_xpos[self._target_site].copy()

    def finger_positions(self, physics):
        return physics.data.qpos[self._finger_qpos].copy()

    # ------------------------------------------------------------------- episode
    def initialize_episode(self, physics, random_state):
        # The hand starts at its initial pose: every joint at zero, at rest.
        physics.data.qpos[self._hand_qpos] = 0.0
        physics.data.qvel[self._hand_dofs] = 0.0
        xy = [random_state.uniform(*OBJECT_X_RANGE), random_state.uniform(*OBJECT_Y_RANGE)]
        yaw = random_state.uniform(-np.pi, np.pi)
        self._prop.set_pose(physics, position=[*xy, self._prop.spec.rest_height],
                            quaternion=self._prop.spec.resting_quaternion(yaw))
        self._prop.set_velocity(physics, velocity=np.zeros(3), angular_velocity=np.zeros(3))
        target = [random_state.uniform(*TARGET_X_RANGE), random_state.uniform(*TARGET_Y_RANGE),
                  random_state.uniform(*TARGET_Z_RANGE)]
        physics.bind(self._arena.target_site).pos = target
        self._target_pose = None
        self._step_count = 0

    def set_target_pose(self, pose):
        """Sets this episode's target finger pose (22 angles, `joints.FINGER_JOINTS`)."""
        pose = np.asarray(pose, dtype=float)
        if pose.shape != (len(joints.FINGER_JOINTS),) or not np.all(np.isfinite(pose)):
            raise ValueError(f"target pose must be 22 finite finger-joint angles in "
                             f"{joints.FINGER_JOINTS} order, got shape {pose.shape}")
        self._target_pose = pose

    @property
    def target_pose(self):
        return self._target_pose

    def action_to_control(self, action):
        """Maps actions in [-1, 1] to each actuator's ctrl range (DAPG's mapping)."""
        return self._ctrl_mid + action * self._ctrl_half_range

    def control_to_action(self, control):
        """Inverse of `action_to_control` (raw ctrl values to actions in [-1, 1])."""
        return (np.asarray(control) - self._ctrl_mid) / self._ctrl_half_range

    def action_spec(self, physics):
        del physics
        return self._action_spec

    def before_step(self, physics, action, random_state):
        del random_state
        action = np.asarray(action, dtype=float)
        if action.shape != self._action_spec.shape:
            raise ValueError(f"action must have shape {self._action_spec.shape} "
                             f"(one value per actuator), got {action.shape}")
        if not np.isfinite(action).all():
            raise ValueError(f"action has non-finite values at indices {np.flatnonzero(~np.isfinite(action))}")
        del physics  # Writes the cached ctrl array of the compiled physics.
        self._ctrl[:] = self.action_to_control(np.clip(action, -1.0, 1.0))

    def after_step(self, physics, random_state):
        del random_state
        if self._step_count < self._horizon:
            step = self._step_count
            self._target_distance[step] = self._object_to_target_distance()
            self._object_height[step] = self._site_xpos[self._object_site, 2]
        self._step_count += 1

    def goal_achieved(self, physics) -> bool:
        """Per-step success: the object's centre of mass within 10 cm of the target."""
        del physics  # Reads the cached arrays of the compiled physics.
        return bool(self._object_to_target_distance() < GOAL_RADIUS)

    def _object_to_target_distance(self) -> float:
        return float(np.linalg.norm(self._site_xpos[self._object_site]
                                    - self._site_xpos[self._target_site]))

    def episode_success(self) -> bool:
        """Whether the episode so far counts as a success (DAPG's criterion)."""
        return episode_success(self.goal_achieved_steps)

    def episode_progress(self) -> dict:
        """How near the episode so far came to success, for policies that never succeed:
        ``max_lift`` (m, the object's highest rise above its height after the first step),
        ``lifted`` (it rose more than ``LIFTED_RISE``) and ``min_target_distance`` (m, the
        object's closest approach to the target)."""
        steps = min(self._step_count, self._horizon)
        if steps == 0:
            raise RuntimeError("episode_progress needs at least one step of the episode")
        heights = self._object_height[:steps]
        max_lift = float(heights.max() - heights[0])
        return {"max_lift": max_lift, "lifted": max_lift > LIFTED_RISE,
                "min_target_distance": float(self._target_distance[:steps].min())}

    @property
    def goal_achieved_steps(self) -> np.ndarray:
        return self._target_distance[:min(self._step_count, self._horizon)] < GOAL_RADIUS

    def should_terminate_episode(self, physics):
        del physics
        return self._step_count >= self._horizon

    def get_discount(self, physics):
        del physics
        return 1.0

    def get_reward(self, physics):
        del physics  # Reads the cached arrays of the compiled physics.
        palm, obj, target = (self._site_xpos[self._palm_site], self._site_xpos[self._object_site],
                             self._site_xpos[self._target_site])
        if self._reward_kind == "dense":
            return rewards.dense_reward(palm, obj, target)
        if self._reward_kind == "sparse":
            return rewards.sparse_reward(obj, target)
        if self._target_pose is None:
            raise RuntimeError("reward='pose' needs a target finger pose: call "
                               "env.task.set_target_pose(pose) after each reset")
        return rewards.pose_reward(self._step_count, self._switch_step,
                                   self._qpos[self._finger_qpos], self._target_pose, palm, obj,
                                   target, self._pose_config)
