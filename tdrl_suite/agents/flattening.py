"""Observations of any ``dm_env.Environment`` as one flat float32 vector for an agent."""

from collections.abc import Mapping
from typing import Any

import numpy as np


def flatten_observation(observation: Any) -> np.ndarray:
    """Flattens an observation into one float32 vector.

    The rule: a mapping contributes its values in ascending order of their keys
    (so the result does not depend on insertion order), recursively; an array or
    scalar contributes its elements in C order. dm_control suite and composer
    observations (dicts of arrays) and plain arrays all follow it.
    """
    if isinstance(observation, dict):
        # Fast path for the common flat dict of arrays (once per environment step);
        # anything it cannot handle yields a non-numeric dtype and takes the full rule.
        parts = [np.ravel(observation[key]) for key in sorted(observation)]
        if parts:
            flat = np.concatenate(parts)
            if flat.dtype.kind in "biuf":
                return flat.astype(np.float32, copy=False)
    parts = []
    _collect_leaves(observation, parts, ())
    if not parts:
        return np.zeros((0,), np.float32)
    return np.concatenate(parts).astype(np.float32, copy=False)


def _collect_leaves(value, parts, path):
    if isinstance(value, Mapping):
        for key in sorted(value):
            _collect_leaves(value[key], parts, path + (key,))
        return
    array = np.asarray(value)
    if array.dtype.kind not in "biuf":
        where = "observation" + "".join(f"[{key!r}]" for key in path)
        raise ValueError(
            f"{where} has dtype {array.dtype}; only numeric or boolean arrays can be "
            "flattened into an agent's observation"
        )
    parts.append(array.ravel())


def flat_observation_size(observation_spec: Any) -> int:
    """Length of ``flatten_observation``'s output for observations of this spec."""
    if isinstance(observation_spec, Mapping):
        return sum(flat_observation_size(spec) for spec in observation_spec.values())
    return int(np.prod(observation_spec.shape, dtype=np.int64))
