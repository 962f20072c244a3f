"""Success, bad input, divergence, MJCF hygiene, cameras and the joint-order constants."""

import logging

import numpy as np
import pytest

from tdrl_suite import tasks
from tdrl_suite.tasks import hand, joints, relocate


def _hold_action(env, arm_targets=np.zeros(6)):
    control = np.zeros(30)
    control[:6] = hand.arm_hold_control(env.physics, env.task.hand, arm_targets)
    return env.task.control_to_action(control)


def _teleport_object(env, position):
    env.task.prop.set_pose(env.physics, position=position, quaternion=[1, 0, 0, 0])
    env.task.prop.set_velocity(env.physics, velocity=np.zeros(3), angular_velocity=np.zeros(3))


@pytest.mark.parametrize("name", tasks.ALL_TASKS)
def test_success_when_object_is_held_within_10_cm_of_the_target(name):
    env = tasks.load(name, seed=4, horizon=40)
    env.reset()
    physics = env.physics
    centre_of_mass = physics.bind(env.task.prop.body).ipos.copy()  # In the object's frame.
    # 30 steps held 9 cm from the target, then 10 steps at 11 cm (goal radius: 10 cm).
    offsets = [0.09] * 30 + [0.11] * 10
    for offset in offsets:
        # Pin the object (upright, its centre of mass at the offset) every step.
        target = physics.named.data.site_xpos["target"].copy()
        _teleport_object(env, target + [offset, 0.0, 0.0] - centre_of_mass)
        physics.forward()
        env.step(_hold_action(env))
    np.testing.assert_array_equal(env.task.goal_achieved_steps, [o < 0.1 for o in offsets])
    assert env.task.episode_success()  # 30 steps at the goal: more than 25.


@pytest.mark.parametrize("name", tasks.ALL_TASKS)
def test_no_success_when_object_stays_on_table(name):
    env = tasks.load(name, seed=4, horizon=40)
    timestep = env.reset()
    while not timestep.last():
        timestep = env.step(_hold_action(env))
    assert not env.task.episode_success()
    assert env.task.goal_achieved_steps.sum() == 0
    progress = env.task.episode_progress()
    assert not progress["lifted"] and abs(progress["max_lift"]) < 0.01
    assert progress["min_target_distance"] > relocate.GOAL_RADIUS


def test_progress_records_the_lift_and_the_closest_approach():
    env = tasks.load("relocate_apple", seed=4, horizon=40)
    env.reset()
    for _ in range(3):
        env.step(_hold_action(env))
    start = env.task.object_position(env.physics)
    centre_of_mass = env.physics.bind(env.task.prop.body).ipos.copy()
    assert not env.task.episode_progress()["lifted"]
    # Raised 12 cm for one step, then placed 3 cm from the target for one step.
    _teleport_object(env, start + [0.0, 0.0, 0.12] - centre_of_mass)
    env.physics.forward()
    env.step(_hold_action(env))
    progress = env.task.episode_progress()
    assert progress["lifted"] and progress["max_lift"] == pytest.approx(0.12, abs=0.005)
    target = env.physics.named.data.site_xpos["target"].copy()
    assert progress["min_target_distance"] > 0.05  # This seed's target is 6.8 cm from there.
    _teleport_object(env, target + [0.03, 0.0, 0.0] - centre_of_mass)
    env.physics.forward()
    env.step(_hold_action(env))
    assert env.task.episode_progress()["min_target_distance"] == pytest.approx(0.03, abs=0.005)


def test_success_needs_more_than_25_steps():
    assert not tasks.episode_success(np.r_[np.ones(25), np.zeros(10)])
    assert tasks.episode_success(np.ones(26))


@pytest.mark.parametrize("action, message", [
    (np.zeros(29), "shape"), (np.zeros((30, 1)), "shape"),
    (np.r_[np.zeros(29), np.nan], "non-finite"), (np.r_[np.inf, np.zeros(29)], "non-finite")])
def test_bad_actions_raise_clear_errors(action, message):
    env = tasks.load("relocate_apple", seed=0)
    env.reset()
    with pytest.raises(ValueError, match=message):
        env.step(action)


def test_actions_map_to_ctrl_ranges():
    env = tasks.load("relocate_apple", seed=0)
    env.reset()
    ranges = env.physics.model.actuator_ctrlrange
    env.step(np.ones(30))
    np.testing.assert_allclose(env.physics.data.ctrl, ranges[:, 1])
    env.step(-np.ones(30))
    np.testing.assert_allclose(env.physics.data.ctrl, ranges[:, 0])


def test_divergence_ends_episode_with_warning(caplog):
    env = tasks.load("relocate_apple", seed=0)
    env.reset()
    env.step(np.zeros(30))
    env.physics.data.qvel[:] = 1e30  # An exploding state.
    with caplog.at_level(logging.WARNING):
        timestep = env.step(np.zeros(30))
    assert timestep.last() and timestep.discount == 0.0
    assert any("diverge" in record.getMessage().lower() for record in caplog.records)
    timestep = env.step(np.zeros(30))  # Next call resets cleanly.
    assert timestep.first()
    assert all(np.all(np.isfinite(v)) for v in timestep.observation.values())


@pytest.mark.parametrize("name", tasks.ALL_TASKS)
def test_every_mjcf_element_has_a_name(name):
    env = tasks.load(name)
    root = env.task.root_entity.mjcf_model
    kinds = ("body", "joint", "geom", "site", "camera", "light", "actuator", "tendon",
             "material", "mesh", "texture")
    # Attachment frames and attached models' worldbodies are named by composer
    # (their specs have no name attribute).
    elements = [(kind, element) for kind in kinds for element in root.find_all(kind)
                if "name" in element.spec.attributes and element.tag != "attachment_frame"]
    unnamed = [(kind, element) for kind, element in elements if not element.name]
    assert len(elements) > 100 and not unnamed, unnamed[:5]


@pytest.mark.parametrize("name", tasks.ALL_TASKS)
def test_camera_observables_render_the_object(name):
    env = tasks.load(name, seed=5, cameras=(tasks.PERCEPTION_CAMERA,), camera_size=(96, 96))
    observation = env.reset().observation
    rgb = observation["perception_rgb"]
    depth = observation["perception_depth"]
    segmentation = observation["perception_segmentation"]
    assert rgb.shape == (96, 96, 3) and rgb.dtype == np.uint8 and rgb.std() > 5
    assert depth.shape == (96, 96, 1) and np.all(depth > 0) and np.all(np.isfinite(depth))
    object_ids = {env.physics.bind(g).element_id for g in env.task.prop.geoms}
    object_pixels = np.isin(segmentation[..., 0], list(object_ids)) & (segmentation[..., 1] == 5)
    assert object_pixels.sum() > 20
    assert "side_rgb" not in observation  # Only the requested cameras are enabled.


def test_unknown_camera_is_a_clear_error():
    with pytest.raises(ValueError, match="perception"):
        tasks.load("relocate_apple", cameras=("front_door",))


def test_joint_order_constants_match_the_model():
    env = tasks.load("relocate_apple")
    physics = env.physics
    assert [j.name for j in env.task.hand.joints] == list(joints.ACTUATED_JOINTS)
    assert [j.name for j in env.task.hand.finger_joints] == list(joints.FINGER_JOINTS)
    np.testing.assert_allclose(physics.bind(env.task.hand.joints).range,
                               joints.ACTUATED_JOINT_RANGES, atol=1e-9)
    np.testing.assert_allclose(joints.FINGER_JOINT_RANGES, joints.ACTUATED_JOINT_RANGES[8:])
    assert [physics.model.id2name(physics.model.actuator_trnid[i, 0], "joint").split("/")[-1]
            for i in range(physics.model.nu)] == list(joints.ACTUATED_JOINTS)


def test_mount_reaches_the_table_and_arm_hold_holds():
    env = tasks.load("relocate_apple", seed=0)
    env.reset()
    arm = env.physics.bind(env.task.hand.joints[:6])
    for _ in range(150):
        env.step(_hold_action(env, [0, -0.15, 0, 0, 0, 0]))
    assert arm.qpos[1] == pytest.approx(-0.15, abs=0.005)
    assert env.task.palm_position(env.physics)[2] < 0.05
