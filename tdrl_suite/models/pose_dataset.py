"""Transformer tuples from the grasp library (the paper's M = 5, N - 1 = 4 recipe).

A tuple is five grasps of one object: the first is the *target* grasp, the other
four are *reference* grasps from the same object's training grasps (all five
distinct). Its arrays are

- `affordances (5, 6)`: the world-frame affordances of the five grasps, target first;
- `reference_poses (4, 22)`: the finger poses of grasps 2-5, in the order of
  affordances 2-5 (so affordance k + 1 goes with reference pose k);
- `target_pose (22,)`: the finger pose of the target grasp (matched to affordance 1).

Finger poses are in `joints.FINGER_JOINTS` order (the library's `joint_names`).
Training tuples take every grasp from the 8 training grasps of an object: there are
8 * 7 * 6 * 5 * 4 = 6,720 ordered tuples per object, of which `TRAIN_TUPLES_PER_OBJECT`
(2,750, so 16,500 over six objects) are drawn without replacement. Test tuples take
their target from the 2 held-out grasps and the references from the training grasps
(2 * 1,680 possible per object); 250 over six objects, split as evenly as possible.
Train and test targets are therefore disjoint grasps.
"""

import numpy as np

from tdrl_suite.expert import grasps
from tdrl_suite.tasks.props import OBJECT_NAMES

SPLITS = ("train", "test")
NUM_AFFORDANCES, NUM_REFERENCES = 5, 4
TRAIN_TUPLES_PER_OBJECT = 2750
TEST_TUPLES = 250
DEFAULT_SEED = 0


def _ordered_tuples(targets, references, count, rng):
    """`count` distinct (target, 4 distinct references) index rows, drawn uniformly.

    Enumerates every ordered choice (at most a few thousand per object) and samples
    rows without replacement, so tuples never repeat.
    """
    rows = []
    for target in targets:
        others = np.array([r for r in references if r != target])
        for a in others:
            for b in others:
                for c in others:
                    for d in others:
                        if len({a, b, c, d}) == NUM_REFERENCES:
                            rows.append((target, a, b, c, d))
    rows = np.array(rows)
    if count > len(rows):
        raise ValueError(f"asked for {count} tuples, only {len(rows)} distinct ones exist")
    return rows[np.sort(rng.choice(len(rows), count, replace=False))]


def _rows(libraries: dict, split: str, seed: int):
    """Per object, the (target, 4 references) grasp-index rows of `split`'s tuples."""
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; valid splits: {', '.join(SPLITS)}")
    rng = np.random.default_rng([seed, SPLITS.index(split)])
    per_object = ([TRAIN_TUPLES_PER_OBJECT] * len(libraries) if split == "train"
                  else np.diff(np.linspace(0, TEST_TUPLES, len(libraries) + 1).round()).astype(int))
    rows = {}
    for (name, library), count in zip(libraries.items(), per_object):
        train_ids = np.flatnonzero(library.split == "train")
        target_ids = train_ids if split == "train" else np.flatnonzero(library.split == "test")
        rows[name] = _ordered_tuples(target_ids, train_ids, int(count), rng)
    return rows


def make_tuples(libraries: dict, split: str, seed: int = DEFAULT_SEED):
    """Tuples of `split` from {object: GraspLibrary}; see the module docstring."""
    affordances, references, targets = [], [], []
    for name, rows in _rows(libraries, split, seed).items():
        library = libraries[name]
        affordances.append(library.affordances[rows])
        references.append(library.finger_poses[rows[:, 1:]])
        targets.append(library.finger_poses[rows[:, 0]])
    return (np.concatenate(affordances).astype(np.float32),
            np.concatenate(references).astype(np.float32),
            np.concatenate(targets).astype(np.float32))


def target_grasps(libraries: dict, split: str, seed: int = DEFAULT_SEED) -> list[tuple[str, int]]:
    """(object, library grasp index) of each tuple's target, in `make_tuples`' order."""
    return [(name, int(row[0])) for name, rows in _rows(libraries, split, seed).items() for row in rows]


def load_libraries(path=None) -> dict:
    """{object: GraspLibrary} of the shipped grasp library (or `path`), `OBJECT_NAMES` order."""
    return {name: grasps.load_library(name, path) for name in OBJECT_NAMES}


def load_tuples(split: str, seed: int = DEFAULT_SEED, path=None):
    """(affordances (n, 5, 6), reference_poses (n, 4, 22), target_poses (n, 22)), float32,
    from the shipped grasp library (or `path`), all six objects in `OBJECT_NAMES` order."""
    return make_tuples(load_libraries(path), split, seed)
