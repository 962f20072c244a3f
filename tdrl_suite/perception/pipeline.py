"""`perceive`: depth images from named cameras → the object's cloud → grasp affordances."""

import dataclasses

import numpy as np

from tdrl_suite.perception import affordance as affordance_lib
from tdrl_suite.perception import camera as camera_lib
from tdrl_suite.perception import pointcloud

# The arena's default perception camera; perception knows tasks only by camera names.
PERCEPTION_CAMERA = "perception"
VOXEL_SIZE = 0.008
DEFAULT_SEED = 0


class PerceptionError(RuntimeError):
    """The object could not be perceived (out of view, occluded, too few points)."""


@dataclasses.dataclass(frozen=True)
class Percept:
    """What one call to `perceive` saw.

    Attributes:
      points: the object's cloud, P x 3, world frame, metres (voxel down-sampled).
      normals: unit surface normals at `points`, P x 3, facing the cameras.
      mask: H x W bool, the object's pixels in the first camera's image.
      affordances: M x 6 grasps (x, y, z, roll, pitch, yaw), world frame, best first;
        the angle convention is in `tdrl_suite.perception.affordance`.
      scores: (M,) the affordances' scores, higher is better (at most 1).
      cameras: the cameras used, first the one `mask` belongs to.
      masks: one H x W mask per camera, in `cameras` order.
      camera: the first camera's parameters (for drawing in its image).
      table_plane: (nx, ny, nz, d) of the support plane n . p + d = 0, n up.
    """

    points: np.ndarray
    normals: np.ndarray
    mask: np.ndarray
    affordances: np.ndarray
    scores: np.ndarray
    cameras: tuple
    masks: tuple
    camera: camera_lib.Camera
    table_plane: np.ndarray


def _rng(seed):
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is None:
        seed = DEFAULT_SEED
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool):
        raise ValueError(f"seed must be an int, a numpy Generator or None, got {seed!r}")
    return np.random.default_rng(seed)


def perceive(physics, camera=PERCEPTION_CAMERA, num_affordances: int = 5, seed=None,
             size=camera_lib.DEFAULT_IMAGE_SIZE,
             segmenter: pointcloud.Segmenter = pointcloud.GeometricSegmenter(),
             affordance_model: affordance_lib.AffordanceModel = affordance_lib.GeometricAffordances(),
             min_points: int = pointcloud.SegmentationConfig().min_points) -> Percept:
    """Segments the object in depth images and proposes grasps on its cloud.

    `camera` is a camera name or a sequence of names whose clouds are fused; cameras
    that see fewer than `min_points` object pixels are left out. `seed` (int,
    Generator, or None for a fixed default) drives RANSAC, so the same seed gives the
    same Percept. Raises PerceptionError naming each camera and its point count when
    no camera sees enough of the object, or when no grasp fits the hand.
    """
    names = (camera,) if isinstance(camera, str) else tuple(camera)
    if not names:
        raise ValueError("camera must be a camera name or a non-empty sequence of names")
    if int(num_affordances) != num_affordances or num_affordances < 1:
        raise ValueError(f"num_affordances must be a positive integer, got {num_affordances!r}")
    rng = _rng(seed)
    cameras = [camera_lib.make_camera(physics, name, size) for name in names]

    masks, counts, clouds, normals, ups, offsets = [], [], [], [], [], []
    for cam in cameras:
        depth = camera_lib.render_depth(physics, cam)
        world = cam.back_project(depth)
        valid = depth < 0.99 * cam.far
        mask = segmenter(world, valid, rng)
        masks.append(mask)
        counts.append(int(mask.sum()))
        if counts[-1] < min_points:
            continue
        points = pointcloud.voxel_down_sample(world[mask], VOXEL_SIZE)
        clouds.append(points)
        normals.append(pointcloud.estimate_normals(points, np.broadcast_to(cam.position, points.shape)))
        plane = pointcloud.fit_plane(world[valid & ~mask], rng)
        ups.append(plane[0])
        offsets.append(plane[1])
    seen = ", ".join(f"{name!r} saw {count}" for name, count in zip(names, counts))
    if not clouds:
        raise PerceptionError(f"object not found: camera {seen} object points "
                              f"(need at least {min_points})")

    points, normal_sum = np.concatenate(clouds), np.concatenate(normals)
    if len(clouds) > 1:
        fused = pointcloud.voxel_means(points, VOXEL_SIZE, np.hstack([points, normal_sum]))
        points, normal_sum = fused[:, :3], fused[:, 3:]
    point_normals = normal_sum / np.linalg.norm(normal_sum, axis=1, keepdims=True).clip(1e-12)
    up = np.mean(ups, axis=0)
    up /= np.linalg.norm(up)
    affordances, scores = affordance_model(points, point_normals, up, int(num_affordances))
    if len(affordances) == 0:
        raise PerceptionError(f"no grasp fits the hand's aperture on the object seen by camera {seen} "
                              f"points")
    return Percept(points=points, normals=point_normals, mask=masks[0], affordances=affordances,
                   scores=scores, cameras=names, masks=tuple(masks), camera=cameras[0],
                   table_plane=np.r_[up, np.mean(offsets)])
