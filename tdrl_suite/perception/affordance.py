"""Grasp affordances from an object's partial point cloud, by geometry.

A stand-in for GraspNet that uses only the cloud: for each approach direction (from
above, and tilted 45 degrees from eight sides) and each closing axis perpendicular to
it (see `grasp_frames`), slabs of the cloud as wide as the fingers are cut across the object; a slab whose
extent along the closing axis fits the hand's aperture gives one candidate, its
contacts the two extreme points (an antipodal pair when their normals oppose along
the closing axis). Candidates are scored, near-duplicates suppressed, the best kept.

Angle convention. An affordance is (x, y, z, roll, pitch, yaw), all in the world
frame: (x, y, z) is the grasp centre, the point the hand closes around, and the
hand's orientation is R = Rz(yaw) @ Ry(pitch) @ Rx(roll), rotations about the fixed
world axes applied in the order x (roll), then y (pitch), then z (yaw) (scipy's
`Rotation.from_euler("xyz", [roll, pitch, yaw])`). The columns of R are the grasp
frame's axes in the world: x the closing axis (the line between the two contacts),
y across the fingers (z cross x), z the approach direction (the way the palm moves
towards the object; from above it is (0, 0, -1)).
"""

import dataclasses
from typing import Protocol

import numpy as np
from scipy.spatial.transform import Rotation

# ADROIT's thumb-to-fingers opening with the hand spread, a little conservatively.
HAND_APERTURE = 0.10


@dataclasses.dataclass(frozen=True)
class AffordanceConfig:
    """Candidate grid and scoring of the geometric grasp proposer.

    Attributes:
      aperture: widest object slab the hand can close around, metres.
      finger_half_width: half the width of the slab the fingers enclose, metres.
      slab_spacing: distance between slab centres along the finger axis, metres.
      slab_reach: slabs are centred at most this far from the centroid, metres (the
        hand holds an object near its middle).
      closing_angles: closing axes tried per approach direction (over 180 degrees).
      side_azimuths: tilted approach directions, evenly spread around the vertical.
      side_tilt: angle of the tilted approaches from the vertical, radians.
      min_slab_points: slabs with fewer points give no candidate.
      elongation: objects whose principal extent is this many times their second are
        elongated, and grasped across their long axis.
      weights: score weights of (antipodal, fit, approach, centred, across).
      nms_distance, nms_angle: kept affordances differ from each better one by at least
        this distance (metres) or this angle between closing axes (radians).
    """

    aperture: float = HAND_APERTURE
    finger_half_width: float = 0.015
    slab_spacing: float = 0.02
    slab_reach: float = 0.06
    closing_angles: int = 12
    side_azimuths: int = 8
    side_tilt: float = np.pi / 4
    min_slab_points: int = 4
    elongation: float = 1.6
    weights: tuple = (0.25, 0.15, 0.15, 0.15, 0.3)
    nms_distance: float = 0.02
    nms_angle: float = np.deg2rad(20)


class AffordanceModel(Protocol):
    """Anything that proposes grasps from a cloud (a learned model can plug in here).

    `points`, `normals`: N x 3, world frame; `up`: the support plane's unit normal.
    Returns (affordances M x 6 in this module's convention, best first; scores (M,)).
    """

    def __call__(self, points: np.ndarray, normals: np.ndarray, up: np.ndarray,
                 num_affordances: int) -> tuple: ...


def euler_from_matrix(rotation: np.ndarray) -> np.ndarray:
    """(roll, pitch, yaw) of rotation matrices (... x 3 x 3): R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return Rotation.from_matrix(rotation).as_euler("xyz")


def matrix_from_affordance(affordance: np.ndarray) -> np.ndarray:
    """The grasp frame's rotation matrices (... x 3 x 3) of affordances (... x 6)."""
    return Rotation.from_euler("xyz", np.asarray(affordance)[..., 3:]).as_matrix()


def principal_axes(points: np.ndarray):
    """Centroid, principal axes (columns, largest variance first) and std devs of `points`."""
    centroid = points.mean(axis=0)
    variance, axes = np.linalg.eigh(np.cov((points - centroid).T))
    order = np.argsort(variance)[::-1]
    return centroid, axes[:, order], np.sqrt(np.maximum(variance[order], 0.0))


def _orthonormal_pairs(directions):
    """Unit vectors (A x 3 each) completing unit `directions` (A x 3) to right-handed frames."""
    helper = np.where(np.abs(directions[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
    first = np.cross(helper, directions)
    first /= np.linalg.norm(first, axis=1, keepdims=True)
    return first, np.cross(directions, first)


def grasp_frames(up, config, long_axis=None):
    """Candidate grasp frames (F x 3 x 3, columns: closing, fingers, approach).

    Approaches: top-down, then `side_azimuths` tilted `side_tilt` from it; closing axes:
    `closing_angles` over 180 degrees around each, plus (for an elongated object) the
    one perpendicular to the long axis, so that grasp is not limited by the grid.
    """
    east, north = _orthonormal_pairs(up[None])
    azimuths = np.arange(config.side_azimuths) * 2 * np.pi / config.side_azimuths
    horizontal = np.cos(azimuths)[:, None] * east + np.sin(azimuths)[:, None] * north
    approaches = np.vstack([-up, np.cos(config.side_tilt) * -up + np.sin(config.side_tilt) * horizontal])
    first, second = _orthonormal_pairs(approaches)
    angles = np.arange(config.closing_angles) * np.pi / config.closing_angles
    closing = (np.cos(angles)[None, :, None] * first[:, None]
               + np.sin(angles)[None, :, None] * second[:, None])          # A x C x 3
    if long_axis is not None:
        across = np.cross(approaches, long_axis)
        norm = np.linalg.norm(across, axis=1, keepdims=True)
        across = np.where(norm > 0.1, across / np.maximum(norm, 1e-12), first)
        closing = np.concatenate([closing, across[:, None]], axis=1)
    approaches = np.broadcast_to(approaches[:, None], closing.shape)
    frames = np.stack([closing, np.cross(approaches, closing), approaches], axis=-1)
    return frames.reshape(-1, 3, 3)


@dataclasses.dataclass(frozen=True)
class GeometricAffordances:
    """Slab-and-antipodal grasp proposals scored by geometry (see the module doc)."""

    config: AffordanceConfig = AffordanceConfig()

    def __call__(self, points, normals, up, num_affordances):
        config = self.config
        centroid, axes, spread = principal_axes(points)
        long_axis = axes[:, 0]
        elongated = bool(spread[0] > config.elongation * spread[1])
        frames = grasp_frames(up, config, long_axis if elongated else None)
        local = (points - centroid) @ frames                       # F x N x 3: (a, b, d)
        local_normals = normals @ frames

        # Slabs across the finger axis b; contacts are the extreme points along a.
        offsets = np.arange(-config.slab_reach, config.slab_reach + 1e-9, config.slab_spacing)
        inside = (np.abs(local[:, None, :, 1] - offsets[None, :, None])
                  < config.finger_half_width)                      # F x S x N
        count = inside.sum(axis=2)
        along = local[:, None, :, 0]
        low_index = np.where(inside, along, np.inf).argmin(axis=2)
        high_index = np.where(inside, along, -np.inf).argmax(axis=2)
        frame_index = np.arange(len(frames))[:, None]
        low, high = local[frame_index, low_index, 0], local[frame_index, high_index, 0]
        width = high - low
        valid = (count >= config.min_slab_points) & (width < config.aperture)
        if not valid.any():
            return np.zeros((0, 6)), np.zeros(0)

        # Antipodal: each contact's normal points outwards along the closing axis.
        antipodal = 0.5 * (np.clip(-local_normals[frame_index, low_index, 0], 0, 1)
                           + np.clip(local_normals[frame_index, high_index, 0], 0, 1))
        fit = 1.0 - width / config.aperture
        approach_score = np.clip(frames[:, :, 2] @ -up, 0, 1)[:, None]
        centred = np.exp(-(offsets / (2 * config.slab_spacing)) ** 2)[None, :]
        if elongated:
            # Across the long axis: closing and approach axes both perpendicular to it.
            across = 1.0 - 0.5 * (np.abs(frames[:, :, 0] @ long_axis)
                                  + np.abs(frames[:, :, 2] @ long_axis))
        else:
            across = np.ones(len(frames))
        weights = config.weights
        score = (weights[0] * antipodal + weights[1] * fit + weights[2] * approach_score
                 + weights[3] * centred + weights[4] * across[:, None])
        score = np.where(valid, score, -np.inf)

        # Grasp centres: the middle of the slab's extent along each axis of the frame.
        depth = local[:, None, :, 2]
        deepest = np.where(inside, depth, -np.inf).max(axis=2)
        shallowest = np.where(inside, depth, np.inf).min(axis=2)
        middle = (np.where(valid, deepest, 0.0) + np.where(valid, shallowest, 0.0)) / 2
        centre_local = np.stack([(low + high) / 2, np.broadcast_to(offsets, low.shape), middle], axis=-1)
        centres = centroid + np.einsum("fkj,fsj->fsk", frames, centre_local)

        kept = []
        for flat in np.argsort(-score, axis=None, kind="stable"):
            if len(kept) == num_affordances or not np.isfinite(score.flat[flat]):
                break
            f, s = np.unravel_index(flat, score.shape)
            if all(np.linalg.norm(centres[f, s] - centres[g, t]) >= config.nms_distance
                   or np.arccos(min(1.0, abs(frames[f, :, 0] @ frames[g, :, 0]))) >= config.nms_angle
                   for g, t in kept):
                kept.append((f, s))
        f, s = np.array(kept).T
        affordances = np.concatenate([centres[f, s], euler_from_matrix(frames[f])], axis=1)
        return affordances, score[f, s]
