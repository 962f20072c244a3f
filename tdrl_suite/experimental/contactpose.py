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
enters every vector, and the fit errs more: results/README.md, 'ContactPose
retargeting'); k = 0 gives the residual -d. The palm rotation R, a hand-size scale s, d and
the 22 finger angles q are fitted together by `scipy.optimize.least_squares` with an
analytic Jacobian, starting from a closed-form similarity fit (Umeyama 1991) of the
five points fixed in the palm. q stays among the poses ADROIT can hold: inside the
joint limits and the coupling tendons `T_*J1c`, which keep each finger's J0 within
1.14 J1 +- 8 deg (`_CoupledCoordinates`). The fit's residuals estimate the keypoint
noise, and a second fit adds a Gaussian prior weighted by that estimate: it matters
where the keypoints say little (the 26 mm distal links; the thumb near THJ3 = 0,
where THJ4 turns it about its own axis) and is nil on exact keypoints. Forward
kinematics runs on a private `MjData` of the hand model with the mount and wrist
joints at zero; only the palm frame is used, so the mount pose does not matter.
ADROIT is a right hand: left hands (`hands[0]`) are mirrored across their own
sagittal plane first (`mirror_hand`). Human DIPs flex about 2/3 as much as their
PIPs, so bent human fingers land on the lower edge of ADROIT's coupling band.

How exactly this retargets is measured on keypoints made by ADROIT's own kinematics
(the tests' seeded poses, with keypoint noise, and with bone lengths off): the coupling
and the prior lower the error, the thumb and the J0s err most, and mismatched bone
lengths cost more than the noise, so human hands, whose proportions differ from
ADROIT's, retarget less exactly. Tried and dropped: six starts (the misses are noise,
not local minima, so the extra starts bought almost nothing for their time) and a
soft_l1 loss. The figures: results/README.md, 'ContactPose retargeting'; the time per
grasp (the analytic Jacobian is faster than finite differences): bench/README.md,
'Figures formerly in code comments'.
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


class _CoupledCoordinates:
    """Finger angles from coordinates z in a box, so that the fit needs only bounds.

    z is the finger pose except that each coupled J0 is replaced by u in [0, 1], its
    place in the interval that its limits and the coupling tendon leave it given J1;
    J1's upper limit is lowered to where that interval closes (1.50 instead of 1.571).
    """

    def __init__(self, couplings, ranges):
        self.low, self.high = joints.FINGER_JOINT_RANGES.T.copy()
        proximal, distal = [], []
        for row in couplings:
            first, second = np.flatnonzero(row)  # J1 comes before J0 in FINGER_JOINTS
            proximal.append(first)
            distal.append(second)
        self._proximal, self._distal = np.array(proximal), np.array(distal)
        rows = np.arange(len(couplings))
        # J0's tendon interval given J1 is offsets + slope J1.
        self._slope = -couplings[rows, self._proximal] / couplings[rows, self._distal]
        self._offsets = np.sort(ranges / couplings[rows, self._distal][:, None], axis=1)
        self._distal_range = joints.FINGER_JOINT_RANGES[self._distal].copy()
        closes = (self._distal_range[:, [1, 0]] - self._offsets) / self._slope[:, None]
        self.low[self._proximal] = np.maximum(self.low[self._proximal], closes.min(axis=1))
        self.high[self._proximal] = np.minimum(self.high[self._proximal], closes.max(axis=1))
        self.low[self._distal], self.high[self._distal] = 0.0, 1.0

    def pose(self, z):
        """Finger angles (22,) for coordinates z, and their (22, 22) derivative."""
        pose, derivative = z.copy(), np.eye(len(z))
        tendon = self._offsets + (self._slope * z[self._proximal])[:, None]
        low = np.maximum(tendon[:, 0], self._distal_range[:, 0])
        high = np.minimum(tendon[:, 1], self._distal_range[:, 1])
        fraction = z[self._distal]
        pose[self._distal] = low + fraction * (high - low)
        d_low = np.where(tendon[:, 0] > self._distal_range[:, 0], self._slope, 0.0)
        d_high = np.where(tendon[:, 1] < self._distal_range[:, 1], self._slope, 0.0)
        derivative[self._distal, self._proximal] = d_low + fraction * (d_high - d_low)
        derivative[self._distal, self._distal] = high - low
        return pose, derivative


class _AdroitKinematics:
    """Forward kinematics of the 21 ADROIT keypoints in the palm frame, and its Jacobian."""

    def __init__(self):
        physics = mjcf.Physics.from_mjcf_model(hand_module.AdroitHand().mjcf_model)
        self._model = model = physics.model.ptr
        self._data = mujoco.MjData(model)
        self._joints = np.array([model.joint(name).id for name in joints.FINGER_JOINTS])
        self._finger_qpos = model.jnt_qposadr[self._joints]
        self._palm = model.body("palm").id
        bodies, self._bodies, self._sites = [], [], []
        for slot, (kind, name) in enumerate(ADROIT_KEYPOINTS):
            if kind == "body":
                self._bodies.append((slot, model.body(name).id))
                bodies.append(model.body(name).id)
            else:
                self._sites.append((slot, model.site(name).id))
                bodies.append(model.site_bodyid[model.site(name).id])
        self._body_slots, self._body_ids = map(np.array, zip(*self._bodies))
        self._site_slots, self._site_ids = map(np.array, zip(*self._sites))
        # moves[k, j]: keypoint k is on a body below finger joint j (all joints are hinges).
        self._moves = np.zeros((NUM_KEYPOINTS, len(self._joints)), bool)
        for k, body in enumerate(bodies):
            while body > 0:
                self._moves[k] |= model.jnt_bodyid[self._joints] == body
                body = model.body_parentid[body]
        self.coordinates = _CoupledCoordinates(*self._couplings(model))

    def _couplings(self, model):
        """(c, 22) coefficients and (c, 2) ranges of the limited tendons that bind.

        A tendon binds when the joint limits alone would let it leave its range: in
        ADROIT only the four `T_*J1c`, which hold each finger's J0 to 1.14 J1 +- 8 deg
        (the simulated hand enforces them).
        """
        index = {joint: i for i, joint in enumerate(self._joints)}
        rows, ranges = [], []
        for tendon in range(model.ntendon):
            row = np.zeros(len(self._joints))
            first = model.tendon_adr[tendon]
            for wrap in range(first, first + model.tendon_num[tendon]):
                if (model.wrap_type[wrap] == mujoco.mjtWrap.mjWRAP_JOINT
                        and model.wrap_objid[wrap] in index):
                    row[index[model.wrap_objid[wrap]]] = model.wrap_prm[wrap]
            low, high = row * joints.FINGER_JOINT_RANGES.T
            reach = np.minimum(low, high).sum(), np.maximum(low, high).sum()
            lower, upper = model.tendon_range[tendon]
            if model.tendon_limited[tendon] and (lower > reach[0] or upper < reach[1]):
                rows.append(row)
                ranges.append((lower, upper))
        return np.array(rows), np.array(ranges)

    def keypoints(self, finger_pose, jacobian=False):
        """(21, 3) ADROIT keypoints in the palm frame for finger angles (22,).

        With `jacobian`, also their (21, 3, 22) derivative, axis x (point - anchor).
        """
        self._data.qpos[:] = 0.0
        self._data.qpos[self._finger_qpos] = finger_pose
        mujoco.mj_kinematics(self._model, self._data)
        world = np.empty((NUM_KEYPOINTS, 3))
        world[self._body_slots] = self._data.xpos[self._body_ids]
        world[self._site_slots] = self._data.site_xpos[self._site_ids]
        palm_rotation = self._data.xmat[self._palm].reshape(3, 3)
        origin = self._data.xpos[self._palm]
        points = (world - origin) @ palm_rotation
        if not jacobian:
            return points
        axes = self._data.xaxis[self._joints] @ palm_rotation
        anchors = (self._data.xanchor[self._joints] - origin) @ palm_rotation
        derivative = np.cross(axes, points[:, None] - anchors) * self._moves[..., None]
        return points, derivative.transpose(0, 2, 1)


@functools.lru_cache(maxsize=1)
def _kinematics():
    return _AdroitKinematics()


def adroit_keypoints(finger_pose):
    """ADROIT's 21 ContactPose-order keypoints (palm frame, metres) for a finger pose."""
    finger_pose = np.asarray(finger_pose, dtype=float)
    if finger_pose.shape != (len(joints.FINGER_JOINTS),):
        raise ValueError(f"finger_pose has shape {finger_pose.shape}, expected (22,)")
    return _kinematics().keypoints(finger_pose)


def mirror_hand(keypoints):
    """A hand's 21 keypoints reflected across its own sagittal plane (left <-> right).

    The plane goes through the wrist, along wrist -> middle MCP and across the
    index MCP -> ring MCP direction (both fixed in ADROIT's palm; the little MCP moves
    with LFJ4), so the mirrored hand stays where the original was, palm facing the
    same way.
    """
    keypoints = np.asarray(keypoints, dtype=float)
    wrist = keypoints[0]
    forward = keypoints[9] - wrist
    forward /= np.linalg.norm(forward)
    lateral = keypoints[5] - keypoints[13]
    lateral -= (lateral @ forward) * forward
    lateral /= np.linalg.norm(lateral)
    return keypoints - 2.0 * np.outer((keypoints - wrist) @ lateral, lateral)


def _similarity_fit(source, target):
    """s, R minimising |target - mean - s R (source - mean)| (Umeyama 1991)."""
    source = source - source.mean(axis=0)
    target = target - target.mean(axis=0)
    u, singular, vt = np.linalg.svd(target.T @ source)
    sign = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))])
    rotation = u @ sign @ vt
    scale = np.trace(np.diag(singular) @ sign) / np.sum(source ** 2)
    return scale, rotation


def _right_jacobian(rotvec):
    """J with Exp(w + d) = Exp(w) Exp(J d) to first order (right Jacobian of SO(3))."""
    angle = np.linalg.norm(rotvec)
    hat = np.cross(np.eye(3), rotvec)  # hat @ v = rotvec x v
    if angle < 1e-6:
        return np.eye(3) - 0.5 * hat
    return (np.eye(3) - (1.0 - np.cos(angle)) / angle ** 2 * hat
            + (angle - np.sin(angle)) / angle ** 3 * hat @ hat)


class _Fit:
    """Residuals and Jacobian of the retargeting least squares.

    x = (rotation vector w, log scale, wrist offset d, finger coordinates z): the palm
    rotation is R0 Exp(w) and the scale s0 e^x3 around the similarity fit (R0, s0); z
    gives the finger angles (`_CoupledCoordinates`). With `prior_weight`, z also pulls
    towards the middle of its box, prior_weight per box width.
    """
    num_placement = 7

    def __init__(self, keypoints, kinematics):
        self._kinematics, self._coordinates = kinematics, kinematics.coordinates
        self._human_vectors = keypoints - keypoints[0]
        low, high = self._coordinates.low, self._coordinates.high
        self._middle, self._width = 0.5 * (low + high), high - low
        fixed = list(PALM_FIXED_KEYPOINTS)
        start_pose, _ = self._coordinates.pose(self._middle)
        self._start_scale, self._start_rotation = _similarity_fit(
            kinematics.keypoints(start_pose)[fixed], keypoints[fixed])
        self.x0 = np.concatenate([np.zeros(self.num_placement), self._middle])
        self.bounds = (np.concatenate([np.full(self.num_placement, -np.inf), low]),
                       np.concatenate([np.full(self.num_placement, np.inf), high]))
        self.prior_weight = 0.0

    def placement(self, x):
        """Palm rotation, hand scale and wrist offset of x."""
        rotation = self._start_rotation @ Rotation.from_rotvec(x[:3]).as_matrix()
        return rotation, self._start_scale * np.exp(x[3]), x[4:7]

    def pose(self, x):
        return self._coordinates.pose(x[self.num_placement:])[0]

    def residuals(self, x):
        """21 x 3 keypoint residuals, then 22 prior residuals."""
        rotation, scale, wrist_offset = self.placement(x)
        # ADROIT keypoint 0 is the palm origin, so palm-frame points are the vectors.
        adroit_vectors = scale * self._kinematics.keypoints(self.pose(x)) @ rotation.T
        prior = self.prior_weight * (x[self.num_placement:] - self._middle) / self._width
        return np.concatenate([(self._human_vectors - wrist_offset - adroit_vectors).ravel(),
                               prior])

    def jacobian(self, x):
        rotation, scale, _ = self.placement(x)
        pose, d_pose = self._coordinates.pose(x[self.num_placement:])
        points, d_points = self._kinematics.keypoints(pose, jacobian=True)
        rows = np.zeros((NUM_KEYPOINTS, 3, x.size))
        # d(R0 Exp(w) p)/dw_i = -R (p x J_r(w)[:, i]), and the residual has -s R p.
        d_rotation = scale * np.cross(points[:, None], _right_jacobian(x[:3]).T) @ rotation.T
        rows[:, :, :3] = d_rotation.transpose(0, 2, 1)
        rows[:, :, 3] = -scale * points @ rotation.T
        rows[:, :, 4:7] = -np.eye(3)
        rows[:, :, self.num_placement:] = -scale * rotation @ d_points @ d_pose
        prior = np.zeros((len(self._width), x.size))
        prior[:, self.num_placement:] = np.diag(self.prior_weight / self._width)
        return np.vstack([rows.reshape(-1, x.size), prior])

    def solve(self, x0, max_nfev):
        return optimize.least_squares(self.residuals, x0, jac=self.jacobian,
                                      bounds=self.bounds, max_nfev=max_nfev)


def retarget(keypoints, hand="right", max_nfev=200) -> Retargeted:
    """ADROIT finger angles whose wrist-to-joint vectors best match `keypoints` (21, 3).

    A left hand is mirrored first (`mirror_hand`); the palm pose returned is then the
    right-handed ADROIT's, at the left hand's place. Deterministic: a fixed start
    (the middle of the coordinate box and the palm's similarity fit) and a
    deterministic solver.
    """
    keypoints = np.asarray(keypoints, dtype=float)
    if keypoints.shape != (NUM_KEYPOINTS, 3) or not np.all(np.isfinite(keypoints)):
        raise ValueError(f"keypoints must be finite with shape (21, 3), got {keypoints.shape}")
    if hand not in HANDS:
        raise ValueError(f"unknown hand {hand!r}, expected one of {HANDS}")
    if hand == "left":
        keypoints = mirror_hand(keypoints)
    fit = _Fit(keypoints, _kinematics())
    # The plain fit's residuals estimate the keypoint noise sigma; the fit is then
    # redone with a Gaussian prior on each coordinate, with the variance of a uniform
    # over its box (width^2 / 12): at noise sigma it weighs sigma sqrt(12) per width.
    # It steadies the short distal links and the thumb near its THJ3 = 0 singularity,
    # and vanishes on exact keypoints.
    num_residuals = 3 * NUM_KEYPOINTS
    first = fit.solve(fit.x0, max_nfev)
    sigma = np.sqrt(np.sum(first.fun[:num_residuals] ** 2) / (num_residuals - fit.x0.size))
    fit.prior_weight = sigma * np.sqrt(12.0)
    solution = fit.solve(first.x, max_nfev)
    rotation, scale, wrist_offset = fit.placement(solution.x)
    low, high = joints.FINGER_JOINT_RANGES.T
    errors = np.linalg.norm(solution.fun[:num_residuals].reshape(-1, 3), axis=1)
    return Retargeted(
        finger_pose=np.clip(fit.pose(solution.x), low, high),
        palm_rotation=rotation,
        palm_position=keypoints[0] + wrist_offset,
        scale=float(scale),
        rms_error=float(np.sqrt(np.mean(errors ** 2))),
    )
