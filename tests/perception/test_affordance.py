"""The angle convention of affordances, the proposer on known shapes, and draw()."""

import numpy as np
import pytest

from tdrl_suite import perception, tasks
from tdrl_suite.perception import affordance, drawing


def _rx(a):
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])


def _ry(a):
    return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])


def _rz(a):
    return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])


def test_angle_convention_is_extrinsic_xyz():
    roll, pitch, yaw = 0.3, -0.7, 2.1
    expected = _rz(yaw) @ _ry(pitch) @ _rx(roll)
    pose = np.array([0.1, 0.2, 0.3, roll, pitch, yaw])
    assert np.allclose(affordance.matrix_from_affordance(pose), expected)
    assert np.allclose(affordance.euler_from_matrix(expected), [roll, pitch, yaw])


def test_top_down_grasp_frame_columns():
    # A top-down grasp closing along world y: x = (0, 1, 0), z = (0, 0, -1), y = z cross x.
    frame = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1.0]]).T
    roll, pitch, yaw = affordance.euler_from_matrix(frame)
    assert np.allclose(_rz(yaw) @ _ry(pitch) @ _rx(roll), frame)
    assert np.allclose(np.cross(frame[:, 2], frame[:, 0]), frame[:, 1])


def _capsule_cloud(direction, radius=0.015, length=0.2):
    """The upper half of a capsule lying on z = 0 along `direction` (sampled surface)."""
    rng = np.random.default_rng(0)
    t = rng.uniform(-length / 2, length / 2, 3000)
    angle = rng.uniform(0, np.pi, 3000)
    direction = np.asarray(direction, float) / np.linalg.norm(direction)
    side = np.cross([0, 0, 1.0], direction)
    normals = np.cos(angle)[:, None] * side + np.sin(angle)[:, None] * [0, 0, 1.0]
    points = t[:, None] * direction + radius * normals + [0, 0, radius]
    return points, normals


@pytest.mark.parametrize("yaw", [0.0, 0.5, 2.0])
def test_a_rod_is_grasped_across_from_above(yaw):
    direction = np.array([np.cos(yaw), np.sin(yaw), 0])
    points, normals = _capsule_cloud(direction)
    poses, scores = affordance.GeometricAffordances()(points, normals, np.array([0, 0, 1.0]), 3)
    frame = affordance.matrix_from_affordance(poses[0])
    assert abs(frame[:, 0] @ direction) < 0.05 and frame[:, 2] @ [0, 0, -1] > 0.99
    # Centred on the rod's axis (it lies along `direction` at height = radius).
    assert np.linalg.norm(np.cross(poses[0, :3] - [0, 0, 0.015], direction)) < 0.01
    assert len(poses) == 3 and np.all(np.diff(scores) <= 0) and scores[0] <= 1


def test_nothing_fits_a_too_wide_object():
    grid = np.stack(np.meshgrid(*[np.linspace(-0.15, 0.15, 20)] * 2), -1).reshape(-1, 2)
    points = np.c_[grid, np.full(len(grid), 0.2)]
    poses, scores = affordance.GeometricAffordances()(points, np.tile([0, 0, 1.0], (len(points), 1)),
                                                     np.array([0, 0, 1.0]), 5)
    assert poses.shape == (0, 6) and scores.shape == (0,)


def test_draw_tints_the_mask_and_draws_the_best_frame():
    env = tasks.load("relocate_banana", seed=0)
    env.reset()
    percept = perception.perceive(env.physics)
    rgb = env.physics.render(256, 256, camera_id=perception.PERCEPTION_CAMERA)
    picture = perception.draw(percept, rgb)
    assert picture.shape == rgb.shape and picture.dtype == np.uint8
    mask = percept.mask.repeat(2, axis=0).repeat(2, axis=1)
    assert np.abs(picture[mask].astype(int) - rgb[mask]).mean() > 20
    # Outside the mask only the axes change pixels: a few short lines.
    changed_outside = (~mask & np.any(picture != rgb, axis=-1)).sum()
    assert 0 < changed_outside < 0.02 * mask.size
    pixel, _ = percept.camera.project(percept.affordances[:1, :3])
    u, v = np.round((pixel[0] + 0.5) * 2 - 0.5).astype(int)
    assert tuple(picture[v, u]) in drawing.AXIS_COLOURS
    with pytest.raises(ValueError, match="rgb must be an h x w x 3 image"):
        perception.draw(percept, rgb[..., 0])
