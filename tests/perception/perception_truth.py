"""Ground truth for the perception tests: exact distances to the object's geoms."""

import mujoco
import numpy as np


def signed_distance(physics, geoms, points) -> np.ndarray:
    """Signed distance (N,) from world points (N x 3) to the union of MJCF `geoms`
    (negative inside), from their compiled types, sizes and poses."""
    points = np.atleast_2d(np.asarray(points, float))
    distances = []
    for geom in geoms:
        bound = physics.bind(geom)
        kind = int(physics.model.geom_type[bound.element_id])
        size = bound.size
        local = (points - bound.xpos) @ bound.xmat.reshape(3, 3)
        if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
            distance = np.linalg.norm(local, axis=1) - size[0]
        elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            axial = np.clip(local[:, 2], -size[1], size[1])
            distance = np.linalg.norm(local - np.outer(axial, [0, 0, 1]), axis=1) - size[0]
        elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
            excess = np.stack([np.linalg.norm(local[:, :2], axis=1) - size[0],
                               np.abs(local[:, 2]) - size[1]], axis=1)
            distance = (np.minimum(excess.max(axis=1), 0)
                        + np.linalg.norm(np.maximum(excess, 0), axis=1))
        elif kind == mujoco.mjtGeom.mjGEOM_BOX:
            excess = np.abs(local) - size
            distance = (np.minimum(excess.max(axis=1), 0)
                        + np.linalg.norm(np.maximum(excess, 0), axis=1))
        else:
            raise ValueError(f"no distance formula for geom type {kind}")
        distances.append(distance)
    return np.min(distances, axis=0)


def object_mask(physics, geoms, camera, size) -> np.ndarray:
    """The renderer's segmentation of `geoms` in `camera` (ground truth, tests only)."""
    segmentation = physics.render(*size, camera_id=camera, segmentation=True)
    ids = [physics.bind(geom).element_id for geom in geoms]
    return np.isin(segmentation[..., 0], ids) & (segmentation[..., 1] == mujoco.mjtObj.mjOBJ_GEOM)
