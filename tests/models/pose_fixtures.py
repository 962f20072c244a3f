"""Synthetic grasp tuples with the real tuples' structure, for tests and benchmarks.

Each object has a set of grasps: an affordance near the object's centre and a finger pose
that is a smooth, object-specific function of that affordance (a random affine map squashed
into the joint limits). Tuples follow issue 4's recipe: five distinct grasps of one object,
the first's pose is the target, the other four's poses are the references. Test tuples take
their target from held-out grasps, references from training grasps.
"""

import numpy as np

from tdrl_suite.tasks.joints import FINGER_JOINT_RANGES


def make_library(seed: int, num_objects: int = 6, grasps_per_object: int = 48,
                 test_grasps_per_object: int = 8):
    """→ affordances (O, G, 6), poses (O, G, 22), is_test (G,) for the grasps."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-0.3, 0.3, (num_objects, 1, 3))
    positions = centres + rng.uniform(-0.05, 0.05, (num_objects, grasps_per_object, 3))
    angles = rng.uniform(-1.0, 1.0, (num_objects, grasps_per_object, 3))
    affordances = np.concatenate([positions, angles], axis=-1)
    features = np.concatenate([(positions - centres) / 0.05, angles], axis=-1)
    weights = rng.normal(0.0, 0.6, (num_objects, 6, 22))
    offsets = rng.normal(0.0, 0.8, (num_objects, 1, 22))
    logits = np.einsum("ogf,ofj->ogj", features, weights) + offsets
    low, high = FINGER_JOINT_RANGES[:, 0], FINGER_JOINT_RANGES[:, 1]
    poses = low + (high - low) / (1.0 + np.exp(-logits))
    is_test = np.arange(grasps_per_object) >= grasps_per_object - test_grasps_per_object
    return affordances, poses, is_test


def make_tuples(library, split: str, num_tuples: int, seed: int):
    """→ (affordances (n, 5, 6), reference_poses (n, 4, 22), target_poses (n, 22))."""
    affordances, poses, is_test = library
    rng = np.random.default_rng(seed)
    train_ids, test_ids = np.flatnonzero(~is_test), np.flatnonzero(is_test)
    objects = rng.integers(0, len(affordances), num_tuples)
    picks = np.stack([rng.choice(train_ids, 5, replace=False) for _ in range(num_tuples)])
    if split == "test":
        picks[:, 0] = rng.choice(test_ids, num_tuples)
    elif split != "train":
        raise ValueError(f"unknown split {split!r}; valid: 'train', 'test'")
    rows = objects[:, None]
    return (affordances[rows, picks].astype(np.float32), poses[rows, picks[:, 1:]].astype(np.float32),
            poses[objects, picks[:, 0]].astype(np.float32))


def load_tuples(split: str):
    """A ``pose_dataset.load_tuples`` stand-in: 16,500 train / 250 test tuples, seeded."""
    library = make_library(seed=0)
    return make_tuples(library, split, 16_500 if split == "train" else 250, seed=1 if split == "train" else 2)
