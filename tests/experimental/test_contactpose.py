"""ContactPose loading and retargeting, on ContactPose-layout folders made from ADROIT.

Fixtures: known finger angles -> MuJoCo forward kinematics of the hand (computed here
with named indexing, independently of the module) -> 21 keypoints in ContactPose
order, placed in an object frame with a hand-size scale, plus noise -> written as
`full<p>_<intent>/<object>/annotations.json`.

The angles are drawn uniformly over the poses ADROIT can hold: inside its joint
limits and the ranges of its limited tendons. Drawn inside the joint limits alone,
most poses break the `T_*J1c` tendons that tie each finger's J0 to 1.14 J1 +- 8 deg,
which the simulated hand enforces (commanded J1 = 0, J0 = 1.5 it settles at 0.65,
0.93). The noise is Gaussian, independent per keypoint and axis, on all 21 keypoints
(the wrist too).
"""

import json
import re

import numpy as np
import pytest
from dm_control import mjcf
from scipy.spatial.transform import Rotation

from tdrl_suite.experimental import contactpose
from tdrl_suite.tasks import hand, joints

# ContactPose order: wrist, then thumb, index, middle, ring, little from base to tip.
_POINTS = [("body", "palm")] + [
    point for finger in ("th", "ff", "mf", "rf", "lf")
    for point in (
        [("body", "thbase"), ("body", "thhub"), ("body", "thdistal")] if finger == "th"
        else [("body", f"{finger}knuckle"), ("body", f"{finger}middle"),
              ("body", f"{finger}distal")]
    ) + [("site", f"S_{finger}tip")]
]
_LOW, _HIGH = joints.FINGER_JOINT_RANGES.T
# The "2 mm" keypoint noise, read two ways: 2 mm RMS displacement per keypoint,
# and the harder 2 mm standard deviation per axis (3.5 mm RMS displacement).
_NOISE_RMS_2MM = 0.002 / np.sqrt(3.0)
_NOISE_PER_AXIS_2MM = 0.002
_NUM_POSES = 50


@pytest.fixture(scope="module")
def physics():
    return mjcf.Physics.from_mjcf_model(hand.AdroitHand().mjcf_model)


def _palm_keypoints(physics, finger_pose):
    """(21, 3) ADROIT keypoints in the palm frame, by MuJoCo forward kinematics."""
    physics.data.qpos[:] = 0.0
    physics.named.data.qpos[list(joints.FINGER_JOINTS)] = finger_pose
    physics.forward()
    world = np.array([
        physics.named.data.xpos[name] if kind == "body"
        else physics.named.data.site_xpos[name] for kind, name in _POINTS])
    palm_rotation = physics.named.data.xmat["palm"].reshape(3, 3)
    return (world - physics.named.data.xpos["palm"]) @ palm_rotation


def _tendons_out_of_range(physics, finger_pose, tolerance=0.0):
    """Ids of the limited tendons whose length `finger_pose` puts outside their range."""
    physics.data.qpos[:] = 0.0
    physics.named.data.qpos[list(joints.FINGER_JOINTS)] = finger_pose
    physics.forward()
    length, (lower, upper) = physics.data.ten_length, physics.model.tendon_range.T
    outside = (length < lower - tolerance) | (length > upper + tolerance)
    return np.flatnonzero(physics.model.tendon_limited.astype(bool) & outside)


def _reachable_pose(physics, rng):
    """Finger angles uniform over the poses ADROIT can hold (see the module docstring).

    Rejection sampling: the joints of every tendon out of range are drawn again.
    """
    model = physics.model
    finger_joints = [model.name2id(name, "joint") for name in joints.FINGER_JOINTS]
    pose = rng.uniform(_LOW, _HIGH)
    while (outside := _tendons_out_of_range(physics, pose)).size:
        redraw = [finger_joints.index(model.wrap_objid[wrap]) for tendon in outside
                  for wrap in range(model.tendon_adr[tendon],
                                    model.tendon_adr[tendon] + model.tendon_num[tendon])]
        pose[redraw] = rng.uniform(_LOW[redraw], _HIGH[redraw])
    return pose


def _object_frame_keypoints(physics, finger_pose, seed, noise=_NOISE_PER_AXIS_2MM):
    """Keypoints as a hand 1.1x ADROIT's size would give them in a random object frame."""
    rng = np.random.default_rng(seed)
    rotation = Rotation.random(random_state=seed).as_matrix()
    points = 1.1 * _palm_keypoints(physics, finger_pose) @ rotation.T
    return points + rng.uniform(-0.2, 0.2, 3) + rng.normal(0.0, noise, points.shape)


def _write_grasp(root, participant, intent, object_name, right=None, left=None,
                 moving_pose=None):
    """Writes one ContactPose-layout grasp folder; returns its annotations.json path."""
    def hand_entry(points):
        if points is None:
            return {"valid": False, "moving": False, "joints": None}
        return {"valid": True, "moving": moving_pose is not None,
                "joints": np.asarray(points).tolist()}

    identity = {"translation": [0.0, 0.0, 0.0], "rotation": [1.0, 0.0, 0.0, 0.0]}
    frame = {"hTo": [identity, moving_pose or identity], "oTw": identity,
             "object_pose_optimized": True}
    annotation = {"hands": [hand_entry(left), hand_entry(right)],
                  "frames": [frame], "cameras": {}}
    folder = root / f"full{participant}_{intent}" / object_name
    folder.mkdir(parents=True)
    path = folder / "annotations.json"
    path.write_text(json.dumps(annotation))
    return path


# Measured over these 50 poses: mean 1.70 deg (max 10.4) at 2 mm RMS, 2.55 deg (max
# 13.3) at 2 mm per axis; 2.66 and 2.77 deg per axis on two other sets of 50 seeds.
@pytest.mark.parametrize("noise", [_NOISE_RMS_2MM, _NOISE_PER_AXIS_2MM],
                         ids=["2mm_rms", "2mm_per_axis"])
def test_round_trip_recovers_finger_angles(physics, tmp_path, noise):
    truths = {}
    for seed in range(_NUM_POSES):
        finger_pose = _reachable_pose(physics, np.random.default_rng(100 + seed))
        truths[(seed + 1, f"object{seed}")] = finger_pose
        _write_grasp(tmp_path, seed + 1, "use", f"object{seed}",
                     right=_object_frame_keypoints(physics, finger_pose, seed, noise))
    grasps = list(contactpose.iter_grasps(tmp_path, intent="use", hand="right"))
    assert [(g.participant, g.object_name) for g in grasps] == list(truths)

    errors = []
    for grasp in grasps:
        result = contactpose.retarget(grasp.keypoints)
        assert np.all(result.finger_pose >= _LOW) and np.all(result.finger_pose <= _HIGH)
        assert _tendons_out_of_range(physics, result.finger_pose, tolerance=1e-9).size == 0
        # Measured: the fitted scale's standard deviation is 4.9 x the noise (per axis).
        assert result.scale == pytest.approx(1.1, abs=20.0 * noise)
        assert result.rms_error < 2.0 * noise * np.sqrt(3.0)
        errors.append(np.abs(result.finger_pose - truths[grasp.participant, grasp.object_name]))
    errors = np.degrees(errors)
    print(f"retargeting error over {_NUM_POSES} poses, {noise * 1e3:.2f} mm per axis: "
          f"mean {errors.mean():.2f} deg, max {errors.max():.2f} deg")
    assert errors.mean() < 3.0


def test_retarget_is_exact_without_noise_and_deterministic(physics):
    finger_pose = _reachable_pose(physics, np.random.default_rng(7))
    keypoints = _object_frame_keypoints(physics, finger_pose, seed=7, noise=0.0)
    first, second = contactpose.retarget(keypoints), contactpose.retarget(keypoints)
    np.testing.assert_allclose(first.finger_pose, finger_pose, atol=np.radians(0.1))
    np.testing.assert_array_equal(first.finger_pose, second.finger_pose)
    np.testing.assert_allclose(first.palm_position, keypoints[0], atol=1e-4)


def test_fit_jacobian_matches_finite_differences(physics):
    """The analytic Jacobian (kinematics, palm rotation, coupled coordinates, prior)."""
    rng = np.random.default_rng(3)
    kinematics = contactpose._kinematics()
    keypoints = _object_frame_keypoints(physics, _reachable_pose(physics, rng), seed=3)
    fit = contactpose._Fit(keypoints, kinematics)
    fit.prior_weight = 0.01
    coordinates = kinematics.coordinates
    for rotation_scale in (0.0, 0.5):  # the right Jacobian's small-angle branch, then not
        x = np.concatenate([rng.normal(0.0, rotation_scale, 3), rng.normal(0.0, 0.1, 4),
                            rng.uniform(coordinates.low, coordinates.high)])
        steps = np.eye(x.size) * 1e-7
        numeric = np.stack([fit.residuals(x + step) - fit.residuals(x - step)
                            for step in steps], -1) / 2e-7
        np.testing.assert_allclose(fit.jacobian(x), numeric, atol=1e-8)


def test_left_hand_is_mirrored_onto_adroit(physics, tmp_path):
    finger_pose = _reachable_pose(physics, np.random.default_rng(11))
    right = _object_frame_keypoints(physics, finger_pose, seed=11, noise=0.0)
    mirror = np.diag([-1.0, 1.0, 1.0])  # the object's x = 0 plane
    left = right @ mirror  # the same grasp made with a left hand
    path = _write_grasp(tmp_path, 4, "use", "mug", left=left)
    grasp = contactpose.load_grasp(path, hand="left")
    result = contactpose.retarget(grasp.keypoints, hand=grasp.hand)
    np.testing.assert_allclose(result.finger_pose, finger_pose, atol=np.radians(0.1))
    assert result.rms_error < 1e-5
    # ADROIT sits where the left hand was, its palm normal (palm y axis) the left palm's.
    np.testing.assert_allclose(result.palm_position, left[0], atol=1e-4)
    right_palm = contactpose.retarget(right).palm_rotation
    np.testing.assert_allclose(result.palm_rotation[:, 1], mirror @ right_palm[:, 1], atol=1e-4)
    # Fitted as a right hand, the left hand's keypoints leave centimetre residuals.
    assert contactpose.retarget(grasp.keypoints).rms_error > 0.005
    np.testing.assert_allclose(contactpose.mirror_hand(contactpose.mirror_hand(left)), left)
    with pytest.raises(ValueError, match="unknown hand"):
        contactpose.retarget(left, hand="both")


def test_retarget_clamps_to_joint_limits(physics):
    """A pose past ADROIT's limits (hyperextended index, spread ring, straight middle
    DIP under a bent PIP) maps onto them."""
    index_flexion, ring_spread, middle_pip, middle_dip = (
        joints.FINGER_JOINTS.index(n) for n in ("FFJ2", "RFJ3", "MFJ1", "MFJ0"))
    beyond = 0.5 * (_LOW + _HIGH)
    beyond[index_flexion] = _LOW[index_flexion] - 0.4
    beyond[ring_spread] = _LOW[ring_spread] - 0.3
    beyond[middle_pip], beyond[middle_dip] = 1.2, 0.0
    assert _tendons_out_of_range(physics, beyond).size
    result = contactpose.retarget(_object_frame_keypoints(physics, beyond, 3, noise=0.0))
    assert np.all(result.finger_pose >= _LOW) and np.all(result.finger_pose <= _HIGH)
    assert _tendons_out_of_range(physics, result.finger_pose, tolerance=1e-9).size == 0
    for joint in (index_flexion, ring_spread):
        assert result.finger_pose[joint] < _LOW[joint] + np.radians(1.0)


def test_moving_hand_is_brought_into_the_object_frame(physics, tmp_path):
    object_points = _object_frame_keypoints(physics, 0.5 * (_LOW + _HIGH), 1, noise=0.0)
    rotation = Rotation.from_rotvec([0.3, -0.5, 0.9])
    translation = np.array([0.1, -0.2, 0.05])
    hand_points = rotation.apply(object_points) + translation  # hTo applied
    x, y, z, w = rotation.as_quat()
    pose = {"translation": translation.tolist(), "rotation": [w, x, y, z]}
    path = _write_grasp(tmp_path, 5, "handoff", "mug", right=hand_points, moving_pose=pose)
    grasp = contactpose.load_grasp(path)
    np.testing.assert_allclose(grasp.keypoints, object_points, atol=1e-12)
    assert (grasp.participant, grasp.intent, grasp.object_name) == (5, "handoff", "mug")


def test_iter_grasps_filters_intent_and_hand(physics, tmp_path):
    points = _object_frame_keypoints(physics, 0.5 * (_LOW + _HIGH), 2)
    _write_grasp(tmp_path, 12, "use", "mug", right=points)
    _write_grasp(tmp_path, 3, "use", "mug", left=points)
    _write_grasp(tmp_path, 3, "use", "bowl", right=points, left=points)
    _write_grasp(tmp_path, 3, "handoff", "mug", right=points)
    right = [(g.participant, g.object_name) for g in contactpose.iter_grasps(tmp_path)]
    assert right == [(3, "bowl"), (12, "mug")]
    left = [(g.participant, g.object_name, g.hand)
            for g in contactpose.iter_grasps(tmp_path, hand="left")]
    assert left == [(3, "bowl", "left"), (3, "mug", "left")]
    with pytest.raises(ValueError, match="hands\\[1\\].valid"):
        contactpose.load_grasp(tmp_path / "full3_use" / "mug" / "annotations.json")


def _drop(key):
    def mutate(annotation):
        del annotation[key]
    return mutate


def _set_joints(value):
    def mutate(annotation):
        annotation["hands"][1]["joints"] = value
    return mutate


def _moving_without(key):
    def mutate(annotation):
        annotation["hands"][1]["moving"] = True
        del annotation["frames"][0]["hTo"][1][key]
    return mutate


@pytest.mark.parametrize("mutate, field", [
    (_drop("hands"), "'hands'"),
    (_drop("frames"), None),  # a static hand does not need frames
    (lambda a: a["hands"][1].pop("joints"), "'hands[1].joints': missing"),
    (lambda a: a["hands"][1].pop("valid"), "'hands[1].valid': missing"),
    (_set_joints(np.zeros((20, 3)).tolist()), "'hands[1].joints': shape"),
    (_set_joints([[0.0, 0.0, float("nan")]] * 21), "'hands[1].joints': non-finite"),
    (_set_joints([["a", 0.0, 0.0]] * 21), "'hands[1].joints': not numeric"),
    (_moving_without("rotation"), "'frames[0].hTo[1].rotation': missing"),
])
def test_malformed_file_names_file_and_field(physics, tmp_path, mutate, field):
    path = _write_grasp(tmp_path, 1, "use", "mug",
                        right=_object_frame_keypoints(physics, _LOW, 0))
    annotation = json.loads(path.read_text())
    mutate(annotation)
    path.write_text(json.dumps(annotation))
    if field is None:
        assert contactpose.load_grasp(path).keypoints.shape == (21, 3)
        return
    with pytest.raises(ValueError, match=re.escape(field)) as error:
        contactpose.load_grasp(path)
    assert str(path) in str(error.value)


def test_unreadable_file_and_bad_folder_are_named(tmp_path):
    path = tmp_path / "full1_use" / "mug" / "annotations.json"
    path.parent.mkdir(parents=True)
    path.write_text("{not json")
    with pytest.raises(ValueError, match="cannot read annotations") as error:
        contactpose.load_grasp(path)
    assert str(path) in str(error.value)
    stray = tmp_path / "elsewhere" / "annotations.json"
    stray.parent.mkdir()
    stray.write_text(json.dumps({"hands": [
        {"valid": False}, {"valid": True, "moving": False, "joints": [[0.0] * 3] * 21}]}))
    with pytest.raises(ValueError, match="full<participant>_<intent>"):
        contactpose.load_grasp(stray)
