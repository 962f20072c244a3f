"""The hold test of `launch.eval_pose`: real grasps replayed in MuJoCo."""

import numpy as np
import pytest

from tdrl_suite.expert.placement import PRESHAPE
from tdrl_suite.models import pose_dataset, pose_evaluation


@pytest.fixture(scope="module")
def libraries():
    return {name: library for name, library in pose_dataset.load_libraries().items()
            if name in ("apple", "bottle")}


def test_the_open_hand_holds_nothing_and_a_grasp_s_own_pose_holds(libraries):
    """The library keeps only grasps that the fingers make (the pre-shaped hand drops the
    object), so a method that predicts the open hand must score 0, while the held-out
    grasps' own finger angles hold."""
    targets = [(name, int(i)) for name, library in libraries.items()
               for i in np.flatnonzero(library.split == "test")[:8]]
    truth = np.array([libraries[name].finger_poses[i] for name, i in targets])
    rates = pose_evaluation.hold_rates(
        {"open hand": np.tile(PRESHAPE, (len(targets), 1)), "copy of the truth": truth},
        targets, libraries)
    assert list(rates) == [pose_evaluation.GROUND_TRUTH, "open hand", "copy of the truth"]
    assert rates["open hand"] == {"apple": 0.0, "bottle": 0.0}
    assert rates["copy of the truth"] == rates[pose_evaluation.GROUND_TRUTH]
    assert min(rates[pose_evaluation.GROUND_TRUTH].values()) >= 0.5
    print(pose_evaluation.hold_table(rates))


def test_hold_rates_need_one_pose_per_target(libraries):
    with pytest.raises(ValueError, match="one pose per test tuple"):
        pose_evaluation.hold_rates({"short": np.zeros((1, 22))}, [("apple", 0), ("apple", 1)],
                                   libraries)


def test_target_grasps_name_each_test_tuple_s_target(libraries):
    targets = pose_dataset.target_grasps(libraries, "test")
    poses = pose_dataset.make_tuples(libraries, "test")[2]
    assert len(targets) == len(poses)
    for (name, index), pose in zip(targets, poses):
        assert libraries[name].split[index] == "test"
        np.testing.assert_allclose(libraries[name].finger_poses[index], pose, rtol=1e-6)


def test_a_squeeze_past_the_pose_is_applied_to_every_method_alike(libraries):
    """The bottle's own contact angles, commanded as they are, drop some of its held-out
    grasps; a fifth of the synergy's span past them holds more of them, and the open hand
    pushed that far still holds nothing."""
    targets = [("bottle", int(i)) for i in np.flatnonzero(libraries["bottle"].split == "test")[:8]]
    open_hand = {"open hand": np.tile(PRESHAPE, (len(targets), 1))}
    plain = pose_evaluation.hold_rates(open_hand, targets, libraries)
    squeezed = pose_evaluation.hold_rates(open_hand, targets, libraries, squeeze=0.2)
    assert plain[pose_evaluation.GROUND_TRUTH]["bottle"] < squeezed[pose_evaluation.GROUND_TRUTH]["bottle"]
    assert squeezed["open hand"]["bottle"] == 0.0
    with pytest.raises(ValueError, match="squeeze must be >= 0"):
        pose_evaluation.hold_rates(open_hand, targets, libraries, squeeze=-0.1)
