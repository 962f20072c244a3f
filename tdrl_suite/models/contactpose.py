"""Reading ContactPose grasps and retargeting their 21 hand joints to ADROIT.

Layout assumed (from the public `facebookresearch/ContactPose` code,
`utilities/dataset.py` class `ContactPose` and `utilities/misc.py`; the data itself
cannot be downloaded here, so none of this was checked against a real file):
- One folder per grasp: `<root>/full<participant>_<intent>/<object>/annotations.json`,
  participant 1-50, intent `use` or `handoff`.
- `annotations.json` holds `hands`: a list of two entries, index 0 the left hand and
  1 the right, each `{"valid": bool, "moving": bool, "joints": 21 x [x, y, z]}`.
  Joints are in metres in the hand-root frame; for a hand that is not `moving` (the
  usual static grasp) that frame is the object frame. For a `moving` hand, frame `i`
  of `frames` holds `hTo[hand]` = `{"translation": [3], "rotation": [w, x, y, z]}`,
  the object pose in the hand frame, and the joints in the object frame are
  `inv(hTo) @ joints` (what `ContactPose.hand_joints(i)` returns). Keys the loader
  does not need (`cameras`, `oTw`, contact maps, MANO fits) are ignored.
- Joint order is OpenPose's: 0 wrist, then thumb, index, middle, ring, little, four
  each from the base out (thumb: CMC, MCP, IP, tip; fingers: MCP, PIP, DIP, tip).

Retargeting (`retarget`): ContactPose joint k is matched to the ADROIT point in
`ADROIT_KEYPOINTS` (the wrist to the palm body origin, on the last wrist axis WRJ0;
each finger joint to the origin of the body that joint rotates; tips to the `S_*tip`
sites). The residuals are wrist-to-joint vectors, as in dex-retargeting's vector
retargeting: `human_k - human_wrist - (d + s R (adroit_k(q) - adroit_wrist))`. The
offset d lets the wrist keypoint be as noisy as the others (with d = 0 its noise
enters every vector: measured 3.4 vs 3.2 degrees mean error at 2 mm noise per axis);
k = 0 gives the residual -d. The palm rotation R, a hand-size scale s, d and the 22
finger angles q (inside the joint limits) are fitted together by
`scipy.optimize.least_squares`, starting from a closed-form similarity fit (Umeyama
1991) of the five points fixed in the palm. Forward kinematics runs on a private
`MjData` of the hand model with the mount and wrist joints at zero; only the palm
frame is used, so the mount pose does not matter. ADROIT is a right hand: left hands
must be mirrored before retargeting.

Measured on keypoints made by ADROIT's own kinematics (10 seeded poses uniform in the
limits, hand 1.1x ADROIT): exact without noise; mean 2.3 deg (max 14.5) with 2 mm RMS
noise per keypoint; 3.9 deg (max 24) with 2 mm per axis, mostly in the distal joints
(26 mm segments); 5.1 deg (max 45) with no noise but bone lengths off by up to 15%,
so human hands, whose proportions differ from ADROIT's, retarget less exactly.
"""

import functools
import json
import pathlib
import re
from collections.abc import Iterator
from typing import NamedTuple

import mujoco
import numpy as np
from dm_control import mjcf
from scipy import optimize
from scipy.spatial.transform import Rotation

from tdrl_suite.tasks import hand as hand_module
from tdrl_suite.tasks import joints

NUM_KEYPOINTS = 21
HANDS = ("left", "right")  # index into `hands` in annotations.json
INTENTS = ("use", "handoff")
_SESSION_PATTERN = re.compile(r"full(\d+)_(use|handoff)")

# ADROIT point (kind, name) for each ContactPose joint, in ContactPose order.
ADROIT_KEYPOINTS = (
    ("body", "palm"),
    ("body", "thbase"), ("body", "thhub"), ("body", "thdistal"), ("site", "S_thtip"),
    ("body", "ffknuckle"), ("body", "ffmiddle"), ("body", "ffdistal"), ("site", "S_fftip"),
    ("body", "mfknuckle"), ("body", "mfmiddle"), ("body", "mfdistal"), ("site", "S_mftip"),
    ("body", "rfknuckle"), ("body", "rfmiddle"), ("body", "rfdistal"), ("site", "S_rftip"),
    ("body", "lfknuckle"), ("body", "lfmiddle"), ("body", "lfdistal"), ("site", "S_lftip"),
)
# Joints whose ADROIT point does not move with the fingers: wrist, thumb CMC and the
# index, middle and ring MCPs (the little MCP moves with the metacarpal LFJ4).
PALM_FIXED_KEYPOINTS = (0, 1, 5, 9, 13)


class Grasp(NamedTuple):
    """One hand of one ContactPose grasp, joints in the object frame (metres)."""
    keypoints: np.ndarray  # (21, 3), ContactPose (OpenPose) order
    participant: int
    intent: str
    object_name: str
    hand: str
    path: pathlib.Path


class Retargeted(NamedTuple):
    """ADROIT finger angles fitted to a grasp, and where the palm has to be."""
    finger_pose: np.ndarray  # (22,), `joints.FINGER_JOINTS` order, radians
    palm_rotation: np.ndarray  # (3, 3), palm frame in the keypoints' frame
    palm_position: np.ndarray  # (3,), palm body origin in the keypoints' frame
    scale: float  # human hand size / ADROIT hand size
    rms_error: float  # metres, over the 21 keypoint residuals after the fit


# ----------------------------------------------------------------------------
# Loading.


def _field_error(path, field, problem):
    return ValueError(f"{path}: field {field!r}: {problem}")


def _field_name(keys):
    """`("frames", 0, "hTo")` -> `"frames[0].hTo"`."""
    name = ""
    for key in keys:
        name += f"[{key}]" if isinstance(key, int) else (f".{key}" if name else key)
    return name


def _lookup(path, annotation, *keys):
    """`annotation[k0][k1]...`, or a ValueError naming the file and the missing field."""
    value = annotation
    for depth, key in enumerate(keys):
        try:
            value = value[key]
        except (KeyError, IndexError, TypeError):
            raise _field_error(path, _field_name(keys[:depth + 1]), "missing") from None
    return value


def _finite_array(path, annotation, keys, shape):
    """The field at `keys` as a finite float array of `shape`, or a ValueError."""
    field, value = _field_name(keys), _lookup(path, annotation, *keys)
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise _field_error(path, field, f"not numeric ({error})") from None
    if array.shape != shape:
        raise _field_error(path, field, f"shape {array.shape}, expected {shape}")
    if not np.all(np.isfinite(array)):
        raise _field_error(path, field, "non-finite values")
    return array


def _session_ids(path):
    """(participant, intent, object name) from `.../full<p>_<intent>/<object>/`."""
    match = _SESSION_PATTERN.fullmatch(path.parent.parent.name)
    if match is None:
        raise ValueError(
            f"{path}: not inside a 'full<participant>_<intent>/<object>/' folder")
    return int(match.group(1)), match.group(2), path.parent.name


def _read_hand(path, hand, frame):
    """The grasp of `hand` in `path`, or None when that hand is marked invalid."""
    if hand not in HANDS:
        raise ValueError(f"unknown hand {hand!r}, expected one of {HANDS}")
    participant, intent, object_name = _session_ids(path)
    try:
        annotation = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise ValueError(f"{path}: cannot read annotations ({error})") from None
    index = HANDS.index(hand)
    if not _lookup(path, annotation, "hands", index, "valid"):
        return None
    keypoints = _finite_array(path, annotation, ("hands", index, "joints"), (NUM_KEYPOINTS, 3))
    if _lookup(path, annotation, "hands", index, "moving"):
        pose = ("frames", frame, "hTo", index)
        translation = _finite_array(path, annotation, pose + ("translation",), (3,))
        w, x, y, z = _finite_array(path, annotation, pose + ("rotation",), (4,))
        if np.isclose(w * w + x * x + y * y + z * z, 0.0):
            raise _field_error(path, _field_name(pose + ("rotation",)), "zero quaternion")
        rotation = Rotation.from_quat([x, y, z, w]).as_matrix()
        keypoints = (keypoints - translation) @ rotation  # inv(hTo) applied
    return Grasp(keypoints, participant, intent, object_name, hand, path)


def load_grasp(path, hand="right", frame=0):
    """One hand's 21 joints from an `annotations.json` (ValueError if malformed or absent).

    `frame` only matters for a moving hand (see the module docstring).
    """
    path = pathlib.Path(path)
    grasp = _read_hand(path, hand, frame)
    if grasp is None:
        raise _field_error(path, f"hands[{HANDS.index(hand)}].valid",
                           f"the {hand} hand is not present in this grasp")
    return grasp


def iter_grasps(root, intent="use", hand="right", frame=0) -> Iterator[Grasp]:
    """Every grasp of `hand` with `intent` under `root`, by participant then object.

    Grasps without that hand are skipped; a malformed file raises ValueError.
    """
    if intent not in INTENTS:
        raise ValueError(f"unknown intent {intent!r}, expected one of {INTENTS}")
    sessions = []
    for session in pathlib.Path(root).glob(f"full*_{intent}"):
        match = _SESSION_PATTERN.fullmatch(session.name)
        if match is not None and session.is_dir():
            sessions.append((int(match.group(1)), session))
    for _, session in sorted(sessions):
        for path in sorted(session.glob("*/annotations.json")):
            grasp = _read_hand(path, hand, frame)
            if grasp is not None:
                yield grasp


# ----------------------------------------------------------------------------
# Retargeting.


class _AdroitKinematics:
    """Forward kinematics of the 21 ADROIT keypoints, in the palm frame."""

    def __init__(self):
        physics = mjcf.Physics.from_mjcf_model(hand_module.AdroitHand().mjcf_model)
        self._model = physics.model.ptr
        self._data = mujoco.MjData(self._model)
        self._finger_qpos = np.array([
            self._model.joint(name).qposadr[0] for name in joints.FINGER_JOINTS])
        self._palm = self._model.body("palm").id
        self._bodies, self._sites, self._slots = [], [], []
        for slot, (kind, name) in enumerate(ADROIT_KEYPOINTS):
            if kind == "body":
                self._bodies.append((slot, self._model.body(name).id))
            else:
                self._sites.append((slot, self._model.site(name).id))
        self._body_slots, self._body_ids = map(np.array, zip(*self._bodies))
        self._site_slots, self._site_ids = map(np.array, zip(*self._sites))

    def keypoints(self, finger_pose):
        """(21, 3) ADROIT keypoints in the palm frame for finger angles (22,)."""
        self._data.qpos[:] = 0.0
        self._data.qpos[self._finger_qpos] = finger_pose
        mujoco.mj_kinematics(self._model, self._data)
        world = np.empty((NUM_KEYPOINTS, 3))
        world[self._body_slots] = self._data.xpos[self._body_ids]
        world[self._site_slots] = self._data.site_xpos[self._site_ids]
        palm_rotation = self._data.xmat[self._palm].reshape(3, 3)
        return (world - self._data.xpos[self._palm]) @ palm_rotation


@functools.lru_cache(maxsize=1)
def _kinematics():
    return _AdroitKinematics()


def adroit_keypoints(finger_pose):
    """ADROIT's 21 ContactPose-order keypoints (palm frame, metres) for a finger pose."""
    finger_pose = np.asarray(finger_pose, dtype=float)
    if finger_pose.shape != (len(joints.FINGER_JOINTS),):
        raise ValueError(f"finger_pose has shape {finger_pose.shape}, expected (22,)")
    return _kinematics().keypoints(finger_pose)


def _similarity_fit(source, target):
    """s, R minimising |target - mean - s R (source - mean)| (Umeyama 1991)."""
    source = source - source.mean(axis=0)
    target = target - target.mean(axis=0)
    u, singular, vt = np.linalg.svd(target.T @ source)
    sign = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))])
    rotation = u @ sign @ vt
    scale = np.trace(np.diag(singular) @ sign) / np.sum(source ** 2)
    return scale, rotation


def retarget(keypoints, max_nfev=200) -> Retargeted:
    """ADROIT finger angles whose wrist-to-joint vectors best match `keypoints` (21, 3).

    Deterministic: a fixed start (the joint ranges' midpoints and the palm's
    similarity fit) and a deterministic solver.
    """
    keypoints = np.asarray(keypoints, dtype=float)
    if keypoints.shape != (NUM_KEYPOINTS, 3) or not np.all(np.isfinite(keypoints)):
        raise ValueError(f"keypoints must be finite with shape (21, 3), got {keypoints.shape}")
    kinematics = _kinematics()
    human_vectors = keypoints - keypoints[0]
    low, high = joints.FINGER_JOINT_RANGES.T
    start_pose = 0.5 * (low + high)
    fixed = list(PALM_FIXED_KEYPOINTS)
    start_scale, start_rotation = _similarity_fit(
        kinematics.keypoints(start_pose)[fixed], keypoints[fixed])
    num_placement = 7  # rotation vector, log scale, wrist offset

    def placement(x):
        rotation = start_rotation @ Rotation.from_rotvec(x[:3]).as_matrix()
        return rotation, start_scale * np.exp(x[3]), x[4:7]

    def residuals(x):
        rotation, scale, wrist_offset = placement(x)
        # ADROIT keypoint 0 is the palm origin, so palm-frame points are the vectors.
        adroit_vectors = scale * kinematics.keypoints(x[num_placement:]) @ rotation.T
        return (human_vectors - wrist_offset - adroit_vectors).ravel()

    x0 = np.concatenate([np.zeros(num_placement), start_pose])
    bounds = (np.concatenate([np.full(num_placement, -np.inf), low]),
              np.concatenate([np.full(num_placement, np.inf), high]))
    solution = optimize.least_squares(residuals, x0, bounds=bounds, max_nfev=max_nfev)
    rotation, scale, wrist_offset = placement(solution.x)
    errors = np.linalg.norm(solution.fun.reshape(-1, 3), axis=1)
    return Retargeted(
        finger_pose=np.clip(solution.x[num_placement:], low, high),
        palm_rotation=rotation,
        palm_position=keypoints[0] + wrist_offset,
        scale=float(scale),
        rms_error=float(np.sqrt(np.mean(errors ** 2))),
    )
