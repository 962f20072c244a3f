"""A pinhole depth camera read from a MuJoCo physics: intrinsics, pose and depth images.

MuJoCo cameras look along their local -z with +y up; `fovy` is the vertical field of
view in degrees and pixels are square. Depth images from `physics.render(depth=True)`
hold the distance along the optical axis in metres (dm_control linearises the
z-buffer), so back-projection needs only the intrinsics and the camera's pose.
"""

import dataclasses
import weakref

import numpy as np
from dm_control.mujoco import engine

DEFAULT_IMAGE_SIZE = (128, 128)  # (height, width); render time: bench/README.md, 'Perception'.


@dataclasses.dataclass(frozen=True)
class Camera:
    """One camera's parameters at one image size.

    Attributes:
      name: the camera's name in the model.
      height, width: image size in pixels.
      focal: focal length in pixels, (height / 2) / tan(fovy / 2).
      position: the camera's origin in the world frame, shape (3,).
      rotation: world-from-camera rotation (columns: camera x, y, z in the world), 3x3.
      far: depths at or beyond this (metres) are background (the far clipping plane).
    """

    name: str
    height: int
    width: int
    focal: float
    position: np.ndarray
    rotation: np.ndarray
    far: float

    @property
    def principal_point(self):
        """(cx, cy) in pixel coordinates; pixel (u, v) has its centre at (u, v)."""
        return (self.width - 1) / 2.0, (self.height - 1) / 2.0

    def pixels_to_camera(self, depth: np.ndarray) -> np.ndarray:
        """Back-projects a depth image (H x W) into camera-frame points, H x W x 3."""
        cx, cy = self.principal_point
        u = np.arange(self.width) - cx
        v = np.arange(self.height) - cy
        x = u[None, :] * depth / self.focal
        y = -v[:, None] * depth / self.focal  # image rows grow downwards, camera y up
        return np.stack([x, y, -depth], axis=-1)

    def camera_to_world(self, points: np.ndarray) -> np.ndarray:
        """Maps camera-frame points (... x 3) into the world frame."""
        return points @ self.rotation.T + self.position

    def back_project(self, depth: np.ndarray) -> np.ndarray:
        """World-frame points (H x W x 3) seen at each pixel of a depth image."""
        return self.camera_to_world(self.pixels_to_camera(depth))

    def project(self, points: np.ndarray):
        """Pixel coordinates (u, v) and depth of world points (N x 3): (N x 2, N)."""
        local = (np.asarray(points, float) - self.position) @ self.rotation
        depth = -local[:, 2]
        cx, cy = self.principal_point
        u = cx + self.focal * local[:, 0] / depth
        v = cy - self.focal * local[:, 1] / depth
        return np.stack([u, v], axis=1), depth


def camera_names(physics) -> tuple:
    """Names of all cameras in the model, in model order."""
    model = physics.model
    return tuple(model.id2name(index, "camera") for index in range(model.ncam))


def camera_id(physics, name: str) -> int:
    """The model id of camera `name`; ValueError lists the valid names."""
    names = camera_names(physics)
    if name not in names:
        raise ValueError(f"unknown camera {name!r}; valid cameras: {', '.join(names)}")
    return names.index(name)


def make_camera(physics, name: str, size=DEFAULT_IMAGE_SIZE) -> Camera:
    """The parameters of camera `name` in the current state of `physics`."""
    height, width = (int(s) for s in size)
    if height < 1 or width < 1:
        raise ValueError(f"image size must be two positive integers (height, width), got {size!r}")
    index = camera_id(physics, name)
    fovy = np.deg2rad(physics.model.cam_fovy[index])
    model = physics.model
    return Camera(
        name=name, height=height, width=width,
        focal=(height / 2.0) / np.tan(fovy / 2.0),
        position=physics.data.cam_xpos[index].copy(),
        rotation=physics.data.cam_xmat[index].reshape(3, 3).copy(),
        far=float(model.vis.map.zfar * model.stat.extent))


# dm_control renderers per physics (keyed by its MjData, which lives as long as it does):
# `physics.render` builds a new scene on every call, a large part of a depth render's time
# (bench/README.md, 'Perception').
_RENDERERS = weakref.WeakKeyDictionary()


def render_depth(physics, camera: Camera) -> np.ndarray:
    """A depth image (H x W, metres along the optical axis) from `camera`."""
    renderers = _RENDERERS.setdefault(physics.data, {})
    key = (camera.name, camera.height, camera.width)
    if key not in renderers:
        # A weak proxy, so the cached renderer does not keep the physics alive.
        proxy = physics if isinstance(physics, weakref.ProxyTypes) else weakref.proxy(physics)
        renderers[key] = engine.Camera(proxy, camera.height, camera.width,
                                       camera_id=camera_id(physics, camera.name))
    return renderers[key].render(depth=True)
