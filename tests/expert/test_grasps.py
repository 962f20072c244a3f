"""Grasp library: shipped grasps hold when replayed, carry their scene's prior inputs, files
round-trip, synthesis is seeded."""

import numpy as np
import pytest

from tdrl_suite import tasks
from tdrl_suite.expert import grasps, placement
from tdrl_suite.tasks import joints


@pytest.mark.parametrize("object_name", tasks.OBJECT_NAMES)
def test_shipped_library_has_its_grasps_split_80_20(object_name):
    library = grasps.load_library(object_name)
    n = grasps.GRASPS_PER_OBJECT
    assert library.joint_names == joints.FINGER_JOINTS
    assert library.finger_poses.shape == (n, 22) and library.finger_commands.shape == (n, 22)
    assert library.affordances.shape == (n, 6) and library.placements.shape == (n, 8)
    assert library.perceived_affordances.shape == (n, grasps.NUM_PERCEIVED, 6)
    assert sorted(library.split) == ["test"] * (n // 5) + ["train"] * (n - n // 5)
    low, high = joints.FINGER_JOINT_RANGES.T
    assert np.all(library.finger_poses >= low - 0.05) and np.all(library.finger_poses <= high + 0.05)
    # One scene per grasp, spread over the task's reset range.
    assert len(np.unique(library.scene_seeds)) == n
    assert np.ptp(library.object_poses[:, 0]) > 0.15 and np.ptp(library.object_poses[:, 1]) > 0.2


@pytest.mark.parametrize("object_name", ["banana", "light_bulb"])
def test_a_grasp_s_prior_inputs_are_what_the_conditioner_perceives_in_its_scene(object_name):
    from tdrl_suite import perception
    from tdrl_suite.models import prior_inputs

    library = grasps.load_library(object_name)
    env = tasks.load(f"relocate_{object_name}", seed=0)
    for index in (0, 17):
        seed = int(library.scene_seeds[index])
        env.random_state.seed(seed)
        env.reset()
        position = env.physics.bind(env.task.prop.body).xpos
        np.testing.assert_allclose(position, library.object_poses[index, :3], atol=1e-9)
        percept = perception.perceive(env.physics, num_affordances=grasps.NUM_PERCEIVED,
                                      seed=np.random.default_rng([seed, 1]))
        np.testing.assert_allclose(library.perceived_affordances[index],
                                   prior_inputs.prior_affordances(percept, grasps.NUM_PERCEIVED), atol=1e-6)


@pytest.mark.parametrize("object_name", tasks.OBJECT_NAMES)
def test_shipped_grasps_hold_through_the_shake_test(object_name):
    library = grasps.load_library(object_name)
    env = tasks.load(f"relocate_{object_name}", seed=0)
    # Ten spread over the library: all of them take minutes per object.
    sample = np.linspace(0, len(library.split) - 1, 10).astype(int)
    holds = np.array([grasps.replay_grasp(env, library.grasp(i)) for i in sample])
    assert holds.all(), f"grasps {np.flatnonzero(~holds)} of {object_name} drop the object"
    # The fingers do the holding: left in the pre-shape, the object falls.
    open_holds = np.array([grasps.replay_grasp(env, dict(library.grasp(i), finger_commands=placement.PRESHAPE))
                           for i in sample])
    assert not open_holds.any(), f"grasps {np.flatnonzero(open_holds)} hold with an open hand"


def test_library_round_trips(tmp_path):
    libraries = {name: grasps.load_library(name) for name in ("apple", "hammer")}
    path = tmp_path / "library.npz"
    grasps.save_libraries(libraries, path)
    assert [p.name for p in tmp_path.iterdir()] == ["library.npz"]  # No temp file left.
    for name, library in libraries.items():
        loaded = grasps.load_library(name, path)
        for field in ("finger_poses", "finger_commands", "placements", "affordances",
                      "object_affordances", "object_poses", "perceived_affordances", "scene_seeds",
                      "split"):
            np.testing.assert_array_equal(getattr(loaded, field), getattr(library, field))
    with pytest.raises(ValueError, match="no grasps of 'bottle'"):
        grasps.load_library("bottle", path)


def test_bad_inputs_raise_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="valid objects: apple"):
        grasps.load_library("teapot")
    path = tmp_path / "old.npz"
    np.savez(path, schema_version=np.array(1))
    with pytest.raises(ValueError, match="schema 1, this code reads 2"):
        grasps.load_library("apple", path)


def test_synthesis_is_deterministic_and_keeps_holding_grasps():
    first = grasps.synthesize("apple", num_attempts=3, seed=5)
    second = grasps.synthesize("apple", num_attempts=3, seed=5)
    assert len(first) >= 1 and len(first) == len(second)
    for a, b in zip(first, second):
        np.testing.assert_array_equal(a["finger_pose"], b["finger_pose"])
    env = tasks.load("relocate_apple", seed=1)
    assert all(grasps.replay_grasp(env, g) for g in first)
