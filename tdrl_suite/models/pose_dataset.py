"""Transformer tuples from the grasp library (the paper's M = 5, N - 1 = 4 recipe).

A tuple is what the T-DRL conditioner gives the prior at an episode's start, made from
one *target* grasp of the library: its arrays are

- `affordances (5, 6)`: the prior's inputs perceived in the target grasp's scene
  (`GraspLibrary.perceived_affordances`: perception's best five grasps there, by
  `models.prior_inputs.prior_affordances`, best first), the same function and the same
  scene distribution as at run time;
- `reference_poses (4, 22)`: the finger poses of four other training grasps of the same
  object, all distinct (at run time the conditioner draws four training poses);
- `target_pose (22,)`: the finger pose of the target grasp, the one the expert's grasp
  closes to in that scene.

Finger poses are in `joints.FINGER_JOINTS` order (the library's `joint_names`).
Training tuples take their target and references from an object's training grasps;
`TRAIN_TUPLES_PER_OBJECT` (2,750, so 16,500 over six objects) distinct tuples are drawn
per object. Test tuples take their target from the held-out grasps and the references
from the training grasps; 360 over six objects, one per held-out grasp (the library's 60
per object). Train and test targets are therefore disjoint grasps (and scenes).
"""

import numpy as np

from tdrl_suite.expert import grasps
from tdrl_suite.tasks.props import OBJECT_NAMES

SPLITS = ("train", "test")
NUM_AFFORDANCES, NUM_REFERENCES = 5, 4
TRAIN_TUPLES_PER_OBJECT = 2750
TEST_TUPLES = 360
DEFAULT_SEED = 0


def _draw_rows(targets, references, count, rng):
    """`count` distinct (target, 4 distinct references other than the target) index rows.

    Targets cycle through `targets` in a shuffled order, so each is used about equally;
    references are drawn uniformly. Raises if fewer than `count` distinct rows exist.
    """
    others = len(references) - 1 if np.isin(targets, references).all() else len(references)
    possible = len(targets) * np.prod(np.arange(others - NUM_REFERENCES + 1, others + 1), dtype=float)
    if count > possible or others < NUM_REFERENCES:
        raise ValueError(f"asked for {count} tuples, only {int(possible)} distinct ones exist")
    order = rng.permutation(targets)
    rows, seen = [], set()
    while len(rows) < count:
        target = order[len(rows) % len(order)]
        pool = references[references != target]
        row = (int(target), *(int(i) for i in rng.choice(pool, NUM_REFERENCES, replace=False)))
        if row not in seen:
            seen.add(row)
            rows.append(row)
    return np.array(rows)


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
        rows[name] = _draw_rows(target_ids, train_ids, int(count), rng)
    return rows


def make_tuples(libraries: dict, split: str, seed: int = DEFAULT_SEED):
    """Tuples of `split` from {object: GraspLibrary}; see the module docstring."""
    affordances, references, targets = [], [], []
    for name, rows in _rows(libraries, split, seed).items():
        library = libraries[name]
        affordances.append(library.perceived_affordances[rows[:, 0]])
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
