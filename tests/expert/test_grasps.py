"""Grasp library: shipped grasps hold when replayed, files round-trip, synthesis is seeded."""

import numpy as np
import pytest

from tdrl_suite import tasks
from tdrl_suite.expert import grasps, placement
from tdrl_suite.tasks import joints


@pytest.mark.parametrize("object_name", tasks.OBJECT_NAMES)
def test_shipped_library_has_ten_grasps_split_8_2(object_name):
    library = grasps.load_library(object_name)
    assert library.joint_names == joints.FINGER_JOINTS
    assert library.finger_poses.shape == (10, 22) and library.finger_commands.shape == (10, 22)
    assert library.affordances.shape == (10, 6) and library.placements.shape == (10, 8)
    assert sorted(library.split) == ["test"] * 2 + ["train"] * 8
    low, high = joints.FINGER_JOINT_RANGES.T
    assert np.all(library.finger_poses >= low - 0.05) and np.all(library.finger_poses <= high + 0.05)
    # Ten distinct grasps, not one grasp copied.
    assert len(np.unique(library.finger_poses.round(3), axis=0)) == 10


@pytest.mark.parametrize("object_name", tasks.OBJECT_NAMES)
def test_every_shipped_grasp_holds_through_the_shake_test(object_name):
    library = grasps.load_library(object_name)
    env = tasks.load(f"relocate_{object_name}", seed=0)
    holds = np.array([grasps.replay_grasp(env, library.grasp(i)) for i in range(len(library.split))])
    assert holds.all(), f"grasps {np.flatnonzero(~holds)} of {object_name} drop the object"
    # The fingers do the holding: left in the pre-shape, the object falls.
    open_holds = np.array([grasps.replay_grasp(env, dict(library.grasp(i), finger_commands=placement.PRESHAPE))
                           for i in range(len(library.split))])
    assert not open_holds.any(), f"grasps {np.flatnonzero(open_holds)} hold with an open hand"


def test_library_round_trips(tmp_path):
    libraries = {name: grasps.load_library(name) for name in ("apple", "hammer")}
    path = tmp_path / "library.npz"
    grasps.save_libraries(libraries, path)
    assert [p.name for p in tmp_path.iterdir()] == ["library.npz"]  # No temp file left.
    for name, library in libraries.items():
        loaded = grasps.load_library(name, path)
        for field in ("finger_poses", "finger_commands", "placements", "affordances",
                      "object_affordances", "object_poses", "split"):
            np.testing.assert_array_equal(getattr(loaded, field), getattr(library, field))
    with pytest.raises(ValueError, match="no grasps of 'bottle'"):
        grasps.load_library("bottle", path)


def test_bad_inputs_raise_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="valid objects: apple"):
        grasps.load_library("teapot")
    path = tmp_path / "old.npz"
    np.savez(path, schema_version=np.array(0))
    with pytest.raises(ValueError, match="schema 0"):
        grasps.load_library("apple", path)


def test_synthesis_is_deterministic_and_keeps_holding_grasps():
    first = grasps.synthesize("apple", num_attempts=3, seed=5)
    second = grasps.synthesize("apple", num_attempts=3, seed=5)
    assert len(first) >= 1 and len(first) == len(second)
    for a, b in zip(first, second):
        np.testing.assert_array_equal(a["finger_pose"], b["finger_pose"])
    env = tasks.load("relocate_apple", seed=1)
    assert all(grasps.replay_grasp(env, g) for g in first)


def test_select_diverse_is_seeded_and_picks_distinct_grasps():
    library = grasps.load_library("banana")
    pool = [library.grasp(i) | {"object_affordance": library.object_affordances[i]} for i in range(10)]
    chosen = grasps.select_diverse(pool, 4, seed=3)
    assert [id(g) for g in chosen] == [id(g) for g in grasps.select_diverse(pool, 4, seed=3)]
    assert len({id(g) for g in chosen}) == 4
    with pytest.raises(ValueError, match="need 11"):
        grasps.select_diverse(pool, 11, seed=0)

