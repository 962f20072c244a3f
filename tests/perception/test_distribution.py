"""`bench.perception --distribution`: run-time affordances against the prior's training box."""

import numpy as np
import pytest

from bench import perception as bench_perception
from tdrl_suite.models import pose_dataset
from tdrl_suite.models.pose_transformer import affordance_features
from tdrl_suite.tasks.props import OBJECT_NAMES


def test_inside_fractions_count_each_dimension_and_all_six():
    box = np.array([[0.0] * 6, [1.0] * 6])
    affordances = np.array([[0.5] * 6, [0.5, 2.0, 0.5, 0.5, 0.5, 0.5], [-1.0] * 6])
    np.testing.assert_allclose(bench_perception.inside_fractions(affordances, box),
                               [2 / 3, 1 / 3, 2 / 3, 2 / 3, 2 / 3, 2 / 3, 1 / 3])


def test_training_box_holds_the_training_grasps_and_run_time_affordances_are_the_conditioner_s():
    libraries = pose_dataset.load_libraries()
    apple = libraries["apple"]
    train = apple.perceived_affordances[apple.split == "train"].reshape(-1, 6).astype(np.float64)
    for yaw_encoding in ("linear", "periodic"):
        box = bench_perception.training_box("apple", yaw_encoding, libraries)
        features = affordance_features(train, yaw_encoding)
        assert box.shape == (2, features.shape[1])
        assert bench_perception.inside_fractions(features, box)[-1] >= 0.9  # 1-99 % in each.
    perceived = bench_perception.run_time_affordances("relocate_apple", episodes=2)
    assert perceived.shape == (10, 6) and np.isfinite(perceived).all()
    # The conditioner's convention: a grasp from above has |yaw| <= pi / 2.
    assert np.all(np.abs(perceived[:, 5]) <= np.pi / 2 + 1e-6)


def test_distribution_reports_the_held_out_grasps_beside_run_time():
    libraries = pose_dataset.load_libraries()
    apple = libraries["apple"]
    held_out = bench_perception.held_out_affordances(apple)
    np.testing.assert_array_equal(held_out, apple.perceived_affordances[apple.split == "test"].reshape(-1, 6))
    assert len(held_out) and not any((held_out == row).all(axis=1).any()
                                     for row in apple.perceived_affordances[apple.split == "train"].reshape(-1, 6))
    report = bench_perception.distribution(["relocate_apple"], episodes=2)
    # The box is drawn in the features the shipped prior reads.
    assert report["yaw_encoding"] == bench_perception.shipped_yaw_encoding()
    box = bench_perception.training_box("apple", report["yaw_encoding"], libraries)
    features = affordance_features(held_out.astype(np.float64), report["yaw_encoding"])
    assert report["held_out_inside_fraction"]["apple"] == bench_perception.inside_fractions(features, box)[-1]
    assert 0.0 <= report["inside_fraction"]["apple"] <= 1.0


@pytest.mark.parametrize("object_name", OBJECT_NAMES)
def test_run_time_affordances_lie_in_the_training_box(object_name):
    """Issue 13 item 3 on 20 episode starts per object: the library's grasps cover the scenes
    perception meets at run time (the bottle's old library, whose grasps avoided its yaws
    near 0 and pi, read 0.68 here; the shipped ones 0.96-1.00)."""
    libraries = pose_dataset.load_libraries()
    yaw_encoding = bench_perception.shipped_yaw_encoding()
    box = bench_perception.training_box(object_name, yaw_encoding, libraries)
    perceived = bench_perception.run_time_affordances(f"relocate_{object_name}", episodes=20)
    features = bench_perception.prior_features(perceived, yaw_encoding)
    assert bench_perception.inside_fractions(features, box)[-1] >= 0.9
