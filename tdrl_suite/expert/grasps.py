"""The library of natural grasps per object: synthesis in simulation, file format, loading.

Grasp synthesis (`synthesize`, run by `python -m launch.make_grasps`): per object, each
attempt takes a scene from the task's own reset (the object anywhere in its reset range,
at any yaw), perceives it exactly as the T-DRL conditioner does at an episode's start
and keeps what the pose prior would be given there (`models.prior_inputs`), then takes
the scripted expert's grasp in that scene (`demos.plan_grasp`: the grasp its
demonstrations make, so the prior's target poses and the demonstrations agree; the
hammer's and the camera's are the diagonal grasps), places the pre-shaped hand there
(`placement.ArmIK`), closes along the power synergy until each finger touches, lifts
15 cm and shakes. A grasp is kept if it holds, holds again when replayed, and does not
hold with the hand left open. The first `GRASPS_PER_OBJECT` kept grasps make the
library (scenes are independent draws, so they spread as the task's resets do), split
by grasp into train and test, all from a seed.

Affordance convention: (x, y, z, roll, pitch, yaw), world frame, metres and radians;
(x, y, z) is where the grasp site goes, (roll, pitch, yaw) the extrinsic x-y-z Euler
angles of the grasp frame relative to the hand's initial (palm-down, fingers +y) frame,
so a top grasp is (x, y, z, 0, 0, yaw) with yaw the hand's rotation about world z.
"""

import dataclasses
import importlib.resources

import numpy as np

from tdrl_suite import atomic
from tdrl_suite.expert.placement import (
    POWER_GRASP, PRESHAPE, ArmIK, arm_control, wrist_control, yaw_matrix)
from tdrl_suite.tasks import joints

LIBRARY_SCHEMA_VERSION = 2  # 2: grasps in the task's reset scenes, with the prior's inputs.
LIBRARY_FILE = "grasp_library.npz"
REGENERATE_COMMAND = "python -m launch.make_grasps"
GRASPS_PER_OBJECT, TEST_FRACTION = 300, 0.2  # The test split: a fifth of the grasps.
NUM_PERCEIVED = 5  # Affordances kept per scene: the prior's M (`pose_dataset.NUM_AFFORDANCES`).
# Scene seeds come from SeedSequence([seed, _SCENE_STREAM, attempt]), away from the
# seeds that evaluations and benchmarks reset the tasks with.
_SCENE_STREAM = 7
_FINGER_GROUPS = ("FF", "MF", "RF", "LF", "TH")
_BODY_PREFIXES = {"FF": "ff", "MF": "mf", "RF": "rf", "LF": "lf", "TH": "th"}
_CLOSE_STEPS, _SQUEEZE = 30, 1.0  # Closing budget (steps); extra flexion after contact (rad).
_LIFT, _LIFT_STEPS, _SHAKE_STEPS = 0.15, 30, 60
_SHAKE_AMPLITUDE, _SHAKE_HZ = 0.03, 2.0  # m, Hz: +-3 cm in x and y at 2 Hz after the lift.


def _finger_group_masks():
    """(5, 22) masks: which finger joints belong to FF, MF, RF, LF and the thumb."""
    return np.array([[name.startswith(group) for name in joints.FINGER_JOINTS] for group in _FINGER_GROUPS])


class _Contacts:
    """Which finger groups touch the prop, from the current contact list."""

    def __init__(self, physics, hand, prop):
        model = physics.model
        hand_bodies = {b.full_identifier: physics.bind(b).element_id for b in hand.mjcf_model.find_all("body")}
        self._group_of_body = {}
        for name, body_id in hand_bodies.items():
            short = name.split("/")[-1]
            for index, group in enumerate(_FINGER_GROUPS):
                if short.startswith(_BODY_PREFIXES[group]):
                    self._group_of_body[body_id] = index
        self._prop_geoms = {physics.bind(g).element_id for g in prop.geoms}
        self._geom_body = model.geom_bodyid

    def touching(self, physics) -> np.ndarray:
        touching = np.zeros(len(_FINGER_GROUPS), bool)
        contact = physics.data.contact
        for mine, other in ((contact.geom1, contact.geom2), (contact.geom2, contact.geom1)):
            for geom, other_geom in zip(mine, other):
                group = self._group_of_body.get(int(self._geom_body[geom]))
                if group is not None and int(other_geom) in self._prop_geoms:
                    touching[group] = True
        return touching


def _place(env, object_position, object_yaw, placement):
    """Resets `env`, puts the object at rest at the pose and the hand at `placement`."""
    env.reset()
    physics, task = env.physics, env.task
    task.prop.set_pose(physics, position=object_position,
                       quaternion=task.prop.spec.resting_quaternion(object_yaw))
    task.prop.set_velocity(physics, velocity=np.zeros(3), angular_velocity=np.zeros(3))
    hand = physics.bind(task.hand.joints)
    hand.qpos = np.r_[placement, PRESHAPE]
    hand.qvel = 0.0
    physics.forward()


def _step(env, arm_targets, wrist_targets, finger_targets):
    physics, task = env.physics, env.task
    ctrl = np.r_[arm_control(physics, task.hand, arm_targets),
                 wrist_control(physics, task.hand, wrist_targets), finger_targets]
    ranges = physics.bind(task.hand.actuators).ctrlrange
    mid, half = ranges.mean(axis=1), (ranges[:, 1] - ranges[:, 0]) / 2
    env.step(np.clip((ctrl - mid) / half, -1.0, 1.0))


def _lift_and_shake(env, placement, finger_targets) -> bool:
    """Lifts 15 cm and shakes +-3 cm at 2 Hz; True if the object stays in the hand."""
    physics, task = env.physics, env.task
    rest_height = task.prop.spec.rest_height
    arm = np.array(placement[:6], float)
    vertical, sideways, forward = (joints.ARM_JOINTS.index(n) for n in ("ARTy", "ARTx", "ARTz"))
    for t in range(_LIFT_STEPS + _SHAKE_STEPS):
        targets = arm.copy()
        targets[vertical] += _LIFT * min(1.0, (t + 1) / _LIFT_STEPS)
        if t >= _LIFT_STEPS:
            phase = 2 * np.pi * _SHAKE_HZ * (t - _LIFT_STEPS) * 0.01
            targets[sideways] += _SHAKE_AMPLITUDE * np.sin(phase)
            targets[forward] += _SHAKE_AMPLITUDE * np.sin(2 * phase)
        _step(env, targets, placement[6:], finger_targets)
    obj, palm = task.object_position(physics), task.palm_position(physics)
    return bool(obj[2] > rest_height + 0.8 * _LIFT and np.linalg.norm(obj - palm) < 0.08)


def replay_grasp(env, grasp: dict) -> bool:
    """Replays a library grasp (hand at its placement, fingers ramp to its commands)
    and returns whether the object survives the lift-and-shake test."""
    _place(env, grasp["object_pose"][:3], grasp["object_pose"][3], grasp["placement"])
    for t in range(_CLOSE_STEPS):
        fraction = min(1.0, (t + 1) / (_CLOSE_STEPS - 10))
        _step(env, grasp["placement"][:6], grasp["placement"][6:],
              PRESHAPE + fraction * (grasp["finger_commands"] - PRESHAPE))
    return _lift_and_shake(env, grasp["placement"], grasp["finger_commands"])


def _synergy_close(env, placement, contacts):
    """Closes along the power synergy; each finger stops (and squeezes) on contact.

    The synergy is the same for every grasp (an earlier version scaled it per finger
    and spread the fingers at random): the finger pose then depends on where the hand
    is on the object, not on noise no affordance can explain (the random spread alone
    gave the largest per-joint spread in most objects: results/README.md, 'Grasp
    synthesis').

    Returns (finger angles at the end (22,), finger commands (22,)) or None when fewer
    than two fingers (the thumb counts) touched the object.
    """
    masks = _finger_group_masks()
    direction = POWER_GRASP - PRESHAPE
    amplitude = np.zeros(len(_FINGER_GROUPS))
    stopped = np.zeros(len(_FINGER_GROUPS), bool)
    commands = PRESHAPE
    for _ in range(_CLOSE_STEPS):
        touching = contacts.touching(env.physics)
        newly = touching & ~stopped
        amplitude[newly] = np.minimum(amplitude[newly] + _SQUEEZE, 1.0)
        stopped |= touching
        amplitude[~stopped] = np.minimum(amplitude[~stopped] + 1.0 / (_CLOSE_STEPS - 10), 1.0)
        commands = PRESHAPE + direction * (amplitude @ masks)
        _step(env, placement[:6], placement[6:], commands)
    if stopped.sum() < 2:
        return None
    angles = env.physics.bind(env.task.hand.finger_joints).qpos.copy()
    return angles, np.clip(commands, joints.FINGER_JOINT_RANGES[:, 0], joints.FINGER_JOINT_RANGES[:, 1])


def synthesize(object_name: str, num_attempts: int, seed: int, enough: int | None = None) -> list[dict]:
    """Grasps of `object_name` that hold through the lift-and-shake test, one per scene.

    Stops after `num_attempts` attempts, or once `enough` grasps hold. See the module
    docstring for an attempt; scenes where perception finds no grasp, where the expert's
    grasp point is out of the arm's reach or where the pre-shaped hand overlaps the object
    are skipped.
    """
    from tdrl_suite import perception, tasks  # Deferred: heavy, and only needed here.
    from tdrl_suite.expert import demos
    from tdrl_suite.models import prior_inputs

    _check_object(object_name)
    env = tasks.load(f"relocate_{object_name}", seed=seed)
    env.reset()
    task = env.task
    ik = ArmIK(env.physics, task.hand)
    contacts = _Contacts(env.physics, task.hand, task.prop)
    kept = []
    for attempt in range(num_attempts):
        if enough is not None and len(kept) >= enough:
            break
        scene_seed = int(np.random.SeedSequence([seed, _SCENE_STREAM, attempt]).generate_state(1)[0])
        env.random_state.seed(scene_seed)
        env.reset()
        physics = env.physics
        try:
            percept = perception.perceive(physics, num_affordances=NUM_PERCEIVED,
                                          seed=np.random.default_rng([scene_seed, 1]))
        except perception.PerceptionError:
            continue
        perceived = prior_inputs.prior_affordances(percept, NUM_PERCEIVED)
        object_position = physics.bind(task.prop.body).xpos.copy()
        object_yaw = task.prop.spec.resting_yaw(physics.bind(task.prop.body).xquat)
        com = task.object_position(physics)  # The centre of mass, not the body frame.
        plan = demos.plan_grasp(physics, task, ik)
        placement = ik.solve(plan.grasp_point, plan.yaw)
        if ik.position_error(placement, plan.grasp_point) > demos.REACHED:
            continue
        _place(env, object_position, object_yaw, placement)
        for _ in range(5):
            _step(env, placement[:6], placement[6:], PRESHAPE)
        if np.linalg.norm(task.object_position(env.physics) - com) > 0.01:
            continue  # The pre-shaped hand overlaps the object here.
        closed = _synergy_close(env, placement, contacts)
        if closed is None or not _lift_and_shake(env, placement, closed[1]):
            continue
        offset = plan.grasp_point - com
        grasp = dict(
            finger_pose=closed[0], finger_commands=closed[1], placement=placement,
            affordance=np.r_[plan.grasp_point, 0.0, 0.0, plan.yaw],
            object_pose=np.r_[object_position, object_yaw],
            object_affordance=np.r_[yaw_matrix(-object_yaw) @ offset, 0.0, 0.0, plan.yaw - object_yaw],
            perceived_affordances=perceived, scene_seed=scene_seed)
        # Keep only grasps that also hold when replayed from the library's own fields,
        # and that the fingers make: some placements wedge the object (measured on the
        # bottle: results/README.md, 'Grasp synthesis').
        if replay_grasp(env, grasp) and not replay_grasp(env, dict(grasp, finger_commands=PRESHAPE)):
            kept.append(grasp)
    return kept


# -------------------------------------------------------------------- the library
@dataclasses.dataclass(frozen=True)
class GraspLibrary:
    """The natural grasps of one object (N grasps, joint order `joint_names`).

    Attributes:
      object_name: the prop's name.
      joint_names: the 22 finger joints, `joints.FINGER_JOINTS`.
      finger_poses: (N, 22) finger angles when the hand holds the object (radians).
      finger_commands: (N, 22) finger ctrl that produced and keeps the grasp (the
        position actuators squeeze towards it, so it is flexed a little further).
      placement_joint_names: the 8 mount and wrist joints of `placements`.
      placements: (N, 8) mount + wrist joint angles of the grasp.
      affordances: (N, 6) world-frame affordances (x, y, z, roll, pitch, yaw), see
        the module docstring, at the grasp's object pose.
      object_affordances: (N, 6) the same in the object frame (position relative to
        the object's frame, yaw relative to the object's yaw).
      object_poses: (N, 4) object x, y, z and yaw (it rests on the table; the yaw turns
        its rest orientation about world z, as the task's reset does).
      perceived_affordances: (N, M, 6) what the pose prior is given in the grasp's scene
        (`models.prior_inputs.prior_affordances` of perception's best M grasps there).
      scene_seeds: (N,) the seed of the task reset that made each grasp's scene.
      split: (N,) 'train' or 'test'.
    """

    object_name: str
    joint_names: tuple
    finger_poses: np.ndarray
    finger_commands: np.ndarray
    placement_joint_names: tuple
    placements: np.ndarray
    affordances: np.ndarray
    object_affordances: np.ndarray
    object_poses: np.ndarray
    perceived_affordances: np.ndarray
    scene_seeds: np.ndarray
    split: np.ndarray

    def grasp(self, index: int) -> dict:
        """Grasp `index` as the dict `replay_grasp` takes."""
        return dict(finger_pose=self.finger_poses[index], finger_commands=self.finger_commands[index],
                    placement=self.placements[index], affordance=self.affordances[index],
                    object_pose=self.object_poses[index])


_ARRAY_FIELDS = ("finger_poses", "finger_commands", "placements", "affordances",
                 "object_affordances", "object_poses", "perceived_affordances", "scene_seeds",
                 "split")
_GRASP_KEYS = {"finger_poses": "finger_pose", "finger_commands": "finger_commands",
               "placements": "placement", "affordances": "affordance",
               "object_affordances": "object_affordance", "object_poses": "object_pose",
               "perceived_affordances": "perceived_affordances", "scene_seeds": "scene_seed"}


def build_library(object_name: str, grasps: list[dict], seed: int) -> GraspLibrary:
    """A library from chosen grasps, with a seeded train/test split."""
    split = np.full(len(grasps), "train")
    split[np.random.default_rng(seed).permutation(len(grasps))[:round(TEST_FRACTION * len(grasps))]] = "test"
    arrays = {field: np.array([g[key] for g in grasps]) for field, key in _GRASP_KEYS.items()}
    return GraspLibrary(object_name=object_name, joint_names=joints.FINGER_JOINTS,
                        placement_joint_names=joints.ARM_JOINTS + joints.WRIST_JOINTS,
                        split=split, **arrays)


def save_libraries(libraries: dict, path) -> None:
    """Writes libraries {object: GraspLibrary} as one npz, atomically (temp + rename).

    Keys: `schema_version`, `regenerate_command`, `joint_names`, `placement_joint_names`,
    `object_names`, and `<object>/<field>` for each array field of `GraspLibrary`.
    """
    arrays = dict(schema_version=np.array(LIBRARY_SCHEMA_VERSION),
                  regenerate_command=np.array(REGENERATE_COMMAND),
                  joint_names=np.array(joints.FINGER_JOINTS),
                  placement_joint_names=np.array(joints.ARM_JOINTS + joints.WRIST_JOINTS),
                  object_names=np.array(list(libraries)))
    for name, library in libraries.items():
        for field in _ARRAY_FIELDS:
            arrays[f"{name}/{field}"] = getattr(library, field)
    with atomic.atomic_open(path) as file:
        np.savez_compressed(file, **arrays)


def default_library_path():
    return importlib.resources.files("tdrl_suite") / "data" / LIBRARY_FILE


def load_library(object_name: str, path=None) -> GraspLibrary:
    """The shipped (or `path`'s) grasp library of `object_name`."""
    _check_object(object_name)
    path = default_library_path() if path is None else path
    with np.load(path, allow_pickle=False) as data:
        version = int(data["schema_version"])
        if version != LIBRARY_SCHEMA_VERSION:
            raise ValueError(f"{path}: grasp library schema {version}, this code reads "
                             f"{LIBRARY_SCHEMA_VERSION}; regenerate with `{REGENERATE_COMMAND}`")
        if tuple(data["joint_names"]) != joints.FINGER_JOINTS:
            raise ValueError(f"{path}: joint_names differ from joints.FINGER_JOINTS")
        if object_name not in set(data["object_names"]):
            raise ValueError(f"{path} has no grasps of {object_name!r}; it has {list(data['object_names'])}")
        fields = {field: data[f"{object_name}/{field}"] for field in _ARRAY_FIELDS}
    return GraspLibrary(object_name=object_name, joint_names=joints.FINGER_JOINTS,
                        placement_joint_names=joints.ARM_JOINTS + joints.WRIST_JOINTS, **fields)


def _check_object(object_name):
    from tdrl_suite.tasks.props import OBJECT_NAMES
    if object_name not in OBJECT_NAMES:
        raise ValueError(f"unknown object {object_name!r}; valid objects: {', '.join(OBJECT_NAMES)}")
