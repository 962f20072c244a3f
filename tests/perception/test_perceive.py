"""perceive() on every task against the renderer's ground truth (segmentation, geoms)."""

import numpy as np
import pytest
from scipy import ndimage
from scipy.spatial.transform import Rotation

from tdrl_suite import perception, tasks
from tdrl_suite.perception import affordance, camera as camera_lib

import perception_truth

RESETS = 10
SIZE = camera_lib.DEFAULT_IMAGE_SIZE
ELONGATED = ("relocate_banana", "relocate_hammer", "relocate_bottle", "relocate_light_bulb")


def _long_axis(env):
    """The object's long axis in the world frame, from its spec and body orientation."""
    w, x, y, z = env.physics.bind(env.task.prop.body).xquat
    return Rotation.from_quat([x, y, z, w]).apply(env.task.prop.spec.long_axis)


@pytest.fixture(scope="module", params=tasks.ALL_TASKS)
def episodes(request):
    """(task name, records) over RESETS seeded resets: each record holds the percept
    and the ground truth measured in the same state."""
    env = tasks.load(request.param, seed=0)
    records = []
    for reset in range(RESETS):
        env.reset()
        physics, prop = env.physics, env.task.prop
        percept = perception.perceive(physics, seed=reset)
        truth = perception_truth.object_mask(physics, prop.geoms, perception.PERCEPTION_CAMERA, SIZE)
        records.append(dict(
            percept=percept, truth=truth,
            point_distance=perception_truth.signed_distance(physics, prop.geoms, percept.points),
            grasp_distance=perception_truth.signed_distance(
                physics, prop.geoms, percept.affordances[:, :3]),
            object_position=env.task.object_position(physics),
            long_axis=_long_axis(env) if prop.spec.long_axis is not None else None))
    return request.param, records


def test_mask_matches_renderer_segmentation(episodes):
    name, records = episodes
    ious = [(r["percept"].mask & r["truth"]).sum() / (r["percept"].mask | r["truth"]).sum()
            for r in records]
    assert min(ious) >= 0.8, f"{name}: mask IoU per reset {np.round(ious, 3)}"


def test_cloud_lies_on_the_object(episodes):
    name, records = episodes
    for r in records:
        # Voxel means of surface points sit within a few millimetres of the surface.
        assert np.percentile(np.abs(r["point_distance"]), 95) < 0.01, name
        centroid_error = np.linalg.norm(r["percept"].points.mean(axis=0) - r["object_position"])
        # A partial view: the centroid is biased towards the camera by up to ~a radius.
        assert centroid_error < 0.04, f"{name}: centroid {centroid_error:.3f} m from the object"


def test_best_affordance_is_at_the_object(episodes):
    name, records = episodes
    for r in records:
        percept = r["percept"]
        assert percept.affordances.shape == (5, 6) and percept.scores.shape == (5,)
        assert np.all(np.diff(percept.scores) <= 0), "affordances must come best first"
        # Within 3 cm of the surface: outside by at most 3 cm, or inside the object.
        assert r["grasp_distance"][0] <= 0.03, f"{name}: best grasp {r['grasp_distance'][0]:.3f} m out"


def test_elongated_objects_are_grasped_across(episodes):
    name, records = episodes
    if name not in ELONGATED:
        pytest.skip(f"{name} is not elongated")
    for r in records:
        closing = affordance.matrix_from_affordance(r["percept"].affordances[0])[:, 0]
        off_perpendicular = np.degrees(np.arcsin(min(1.0, abs(closing @ r["long_axis"]))))
        assert off_perpendicular <= 20, f"{name}: closing axis {off_perpendicular:.1f} deg off"


@pytest.mark.parametrize("name", tasks.ALL_TASKS)
def test_hand_above_the_object_is_left_out(name):
    env = tasks.load(name, seed=0)
    env.reset()
    physics, task = env.physics, env.task
    # Mount slides: ARTx moves the palm along x, ARTy along z, ARTz along y.
    offset = task.object_position(physics) - task.palm_position(physics)
    physics.bind(task.hand.joints[:3]).qpos = [offset[0], -0.08, offset[1]]
    physics.forward()
    assert task.palm_position(physics)[2] < 0.08  # fingers a few cm above the object
    percept = perception.perceive(physics)
    truth = perception_truth.object_mask(physics, task.prop.geoms, perception.PERCEPTION_CAMERA, SIZE)
    hand = perception_truth.object_mask(physics, task.hand.mjcf_model.find_all("geom"),
                                        perception.PERCEPTION_CAMERA, SIZE)
    assert hand.sum() > 1000  # the hand is in view, above and partly in front of the object
    assert (percept.mask & truth).sum() / (percept.mask | truth).sum() >= 0.8
    # Only mixed pixels on the hand's silhouette may be counted as the object.
    assert not (percept.mask & ndimage.binary_erosion(hand)).any()


@pytest.mark.parametrize("name", tasks.ALL_TASKS)
@pytest.mark.parametrize("where", [(0.0, 0.0, -0.3), (3.0, 0.0, 0.05)], ids=["under_table", "out_of_view"])
def test_hidden_object_raises(name, where):
    env = tasks.load(name, seed=1)
    env.reset()
    env.task.prop.set_pose(env.physics, position=where, quaternion=[1, 0, 0, 0])
    env.physics.forward()
    with pytest.raises(perception.PerceptionError, match=r"'perception' saw \d+ object points"):
        perception.perceive(env.physics)


def test_same_seed_same_percept():
    env = tasks.load("relocate_hammer", seed=2)
    env.reset()
    first, second = (perception.perceive(env.physics, seed=7) for _ in range(2))
    for field in ("points", "normals", "mask", "affordances", "scores", "table_plane"):
        assert np.array_equal(getattr(first, field), getattr(second, field)), field


@pytest.mark.slow
@pytest.mark.parametrize("name", tasks.ALL_TASKS)
def test_many_resets(name):
    """The default tests' mask and grasp checks over 50 more episode starts."""
    env = tasks.load(name, seed=100)
    for reset in range(50):
        env.reset()
        physics, geoms = env.physics, env.task.prop.geoms
        percept = perception.perceive(physics, seed=reset)
        truth = perception_truth.object_mask(physics, geoms, perception.PERCEPTION_CAMERA, SIZE)
        assert (percept.mask & truth).sum() / (percept.mask | truth).sum() >= 0.8, (name, reset)
        best = percept.affordances[:1]
        assert perception_truth.signed_distance(physics, geoms, best[:, :3])[0] <= 0.03, (name, reset)
        if name in ELONGATED:
            closing = affordance.matrix_from_affordance(best[0])[:, 0]
            assert abs(closing @ _long_axis(env)) <= np.sin(np.deg2rad(20)), (name, reset)
