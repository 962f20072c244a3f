"""Camera geometry against the renderer, and the point-cloud steps on known data."""

import numpy as np
import pytest
from scipy import ndimage

from tdrl_suite import perception, tasks
from tdrl_suite.perception import camera as camera_lib, pointcloud

import perception_truth


@pytest.fixture(scope="module")
def env():
    env = tasks.load("relocate_apple", seed=3)
    env.reset()
    return env


@pytest.mark.parametrize("name", tasks.ALL_TASKS)
def test_back_projection_of_a_geom_centre(name):
    env = tasks.load(name, seed=5)
    env.reset()
    physics, geom = env.physics, env.task.prop.geoms[0]
    camera = camera_lib.make_camera(physics, perception.PERCEPTION_CAMERA)
    centre = physics.bind(geom).xpos
    pixel, centre_depth = camera.project(centre[None])
    depth = np.full((camera.height, camera.width), centre_depth[0])
    u, v = np.round(pixel[0]).astype(int)
    # Round trip: the pixel nearest the centre, at the centre's depth, is the centre
    # up to half a pixel (~2.5 mm at this distance).
    assert np.linalg.norm(camera.back_project(depth)[v, u] - centre) < 0.005
    # Against the renderer: that pixel's rendered depth lands on the object's surface.
    surface = camera.back_project(camera_lib.render_depth(physics, camera))[v, u]
    assert abs(perception_truth.signed_distance(physics, [geom], surface[None])[0]) < 0.005


@pytest.mark.parametrize("size", [(128, 128), (96, 160)])
@pytest.mark.parametrize("camera_name", tasks.CAMERA_NAMES)
def test_rendered_table_back_projects_onto_the_plane_within_a_millimetre(env, camera_name, size):
    camera = camera_lib.make_camera(env.physics, camera_name, size)
    depth = camera_lib.render_depth(env.physics, camera)
    table = perception_truth.object_mask(env.physics, [env.task.arena.table_top], camera_name, depth.shape)
    # Away from silhouettes: a boundary pixel's depth and label may come from either side.
    inner = ndimage.binary_erosion(table, iterations=2)
    points = camera.back_project(depth)[inner]
    # Each pixel's ray through the camera centre meets the table top (z = 0) at ray_depth.
    rays = camera.back_project(np.ones(depth.shape))[inner] - camera.position
    ray_depth = -camera.position[2] / rays[:, 2]
    errors = np.abs(depth[inner] - ray_depth) * np.linalg.norm(rays, axis=1)
    workspace = (np.abs(points[:, 0]) < 0.3) & (points[:, 1] > -0.25) & (points[:, 1] < 0.4)
    assert workspace.sum() > 0.05 * depth.size
    assert errors[workspace].max() < 1e-3, f"max {errors[workspace].max() * 1000:.2f} mm"
    assert np.abs(points[workspace, 2]).max() < 1e-3


def test_intrinsics_from_fovy_and_size(env):
    camera = camera_lib.make_camera(env.physics, "side", size=(60, 80))
    fovy = np.deg2rad(env.physics.named.model.cam_fovy["side"])
    assert camera.focal == pytest.approx(30 / np.tan(fovy / 2))
    assert camera.principal_point == (39.5, 29.5)
    # fovy is vertical: on a wide image a geom centre still projects onto the geom.
    geom = env.task.prop.geoms[0]
    pixel, _ = camera.project(env.physics.bind(geom).xpos[None])
    u, v = np.round(pixel[0]).astype(int)
    assert perception_truth.object_mask(env.physics, [geom], "side", (60, 80))[v, u]


def test_unknown_camera_lists_the_valid_ones(env):
    with pytest.raises(ValueError, match="unknown camera 'nope'; valid cameras: perception, side"):
        perception.perceive(env.physics, camera="nope")


@pytest.mark.parametrize("kwargs, message", [
    (dict(num_affordances=0), "num_affordances must be a positive integer"),
    (dict(seed="zero"), "seed must be an int"),
    (dict(camera=()), "non-empty sequence"),
    (dict(size=(0, 10)), "image size must be two positive integers"),
])
def test_bad_arguments(env, kwargs, message):
    with pytest.raises(ValueError, match=message):
        perception.perceive(env.physics, **kwargs)


def test_fused_cameras(env):
    physics, geoms = env.physics, env.task.prop.geoms
    single = perception.perceive(physics)
    fused = perception.perceive(physics, camera=("perception", "side"))
    assert fused.cameras == ("perception", "side") and np.array_equal(fused.mask, single.mask)
    for name, mask in zip(fused.cameras, fused.masks):
        truth = perception_truth.object_mask(physics, geoms, name, mask.shape)
        assert (mask & truth).sum() / (mask | truth).sum() >= 0.8, name
    # The side camera sees a part the perception camera does not.
    assert len(fused.points) > 1.2 * len(single.points)
    distance = perception_truth.signed_distance(physics, geoms, fused.points)
    assert np.percentile(np.abs(distance), 95) < 0.01
    assert np.allclose(np.linalg.norm(fused.normals, axis=1), 1)


def test_fusion_skips_a_blind_camera_and_errors_name_every_camera(env):
    physics = env.physics
    env.task.prop.set_pose(physics, position=(0.0, 0.0, -0.3), quaternion=[1, 0, 0, 0])
    physics.forward()
    with pytest.raises(perception.PerceptionError, match=r"'perception' saw 0, 'overhead' saw 0"):
        perception.perceive(physics, camera=("perception", "overhead"))
    env.reset()


def test_a_segmenter_plugs_in(env):
    physics, geoms = env.physics, env.task.prop.geoms
    truth = perception_truth.object_mask(physics, geoms, perception.PERCEPTION_CAMERA, (128, 128))
    percept = perception.perceive(physics, segmenter=lambda points, valid, rng: truth)
    assert np.array_equal(percept.mask, truth)


def test_fit_plane_recovers_a_tilted_plane_among_outliers():
    rng = np.random.default_rng(0)
    normal = np.array([0.1, -0.2, 1.0]) / np.linalg.norm([0.1, -0.2, 1.0])
    tangent = np.linalg.svd(normal[None])[2][1:]
    plane = rng.uniform(-0.5, 0.5, (2000, 2)) @ tangent + 0.3 * normal
    outliers = rng.uniform(-0.5, 0.5, (600, 3))
    fitted_normal, offset = pointcloud.fit_plane(np.vstack([plane, outliers]), np.random.default_rng(1))
    assert fitted_normal @ normal > 0.9999 and offset == pytest.approx(-0.3, abs=1e-3)
    with pytest.raises(ValueError, match="at least 3 points"):
        pointcloud.fit_plane(np.zeros((2, 3)), rng)


def test_cluster_splits_blobs_farther_apart_than_the_radius():
    blob = np.random.default_rng(0).normal(0, 0.003, (50, 3))
    labels = pointcloud.cluster(np.vstack([blob, blob + [0.05, 0, 0]]), radius=0.015)
    assert len(set(labels[:50])) == 1 and len(set(labels[50:])) == 1 and labels[0] != labels[50]


def test_voxel_down_sample_averages_per_cube():
    points = np.array([[0.001, 0.001, 0.001], [0.003, 0.003, 0.003], [0.012, 0, 0]])
    assert np.allclose(pointcloud.voxel_down_sample(points, 0.01), [[0.002] * 3, [0.012, 0, 0]])
    with pytest.raises(ValueError, match="voxel size must be positive"):
        pointcloud.voxel_down_sample(points, 0.0)


def test_normals_face_the_viewpoint():
    grid = np.stack(np.meshgrid(np.linspace(0, 0.1, 10), np.linspace(0, 0.1, 10)), -1).reshape(-1, 2)
    points = np.c_[grid, np.zeros(len(grid))]
    for viewpoint, expected in (((0, 0, 1.0), 1), ((0, 0, -1.0), -1)):
        normals = pointcloud.estimate_normals(points, np.broadcast_to(viewpoint, points.shape))
        assert np.allclose(normals, [0, 0, expected], atol=1e-6)
