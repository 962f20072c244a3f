"""The trained pose transformer as a callable prior, and its checkpoint file format.

A checkpoint is one msgpack file (``flax.serialization``) holding
``{schema_version, joint_names, config, variables, metadata}``: the model config as a dict,
the Flax variables (``params`` and the ``stats`` input scaling), and a JSON string of how it
was trained. Files are written to a temporary name and renamed, so a reader never sees a
partial file. Loading checks every field and every array shape before a prior is built.
"""

import dataclasses
import json
from pathlib import Path
from typing import Optional

import flax.serialization
import flax.traverse_util
import jax
import jax.numpy as jnp
import numpy as np

from tdrl_suite import atomic
from tdrl_suite.models.pose_transformer import (
    AFFORDANCE_DIM,
    NUM_FINGER_JOINTS,
    PoseTransformer,
    PoseTransformerConfig,
)
from tdrl_suite.tasks.joints import FINGER_JOINTS

SCHEMA_VERSION = 3  # 2: the config has `residual`; 3: it has `yaw_encoding`.
# Checkpoints of schema 2 (the policies shipped before the option) were trained on the
# yaw as it is.
_SCHEMA_2_YAW_ENCODING = "linear"
SHIPPED_CHECKPOINT = Path(__file__).resolve().parent.parent / "data" / "pose_prior.msgpack"
REGENERATE_COMMAND = "python -m launch.train_pose"


class CheckpointError(Exception):
    """A pose checkpoint exists but cannot be used (corrupt, wrong schema or shapes)."""


def save_checkpoint(path, config: PoseTransformerConfig, variables, metadata: dict) -> Path:
    """Writes ``variables`` of a ``PoseTransformer(config)`` to ``path`` atomically."""
    path = Path(path)
    payload = {
        "schema_version": SCHEMA_VERSION,
        "joint_names": list(FINGER_JOINTS),
        "config": dataclasses.asdict(config),
        "variables": jax.tree_util.tree_map(np.asarray, flax.serialization.to_state_dict(variables)),
        "metadata": json.dumps(metadata, sort_keys=True),
    }
    data = flax.serialization.msgpack_serialize(payload)
    with atomic.atomic_open(path) as file:
        file.write(data)
    return path


def load_checkpoint(path) -> tuple[PoseTransformerConfig, dict, dict]:
    """Reads and validates a checkpoint → (config, variables, metadata)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no pose checkpoint at {path}; train one with `{REGENERATE_COMMAND}`")
    try:
        payload = flax.serialization.msgpack_restore(path.read_bytes())
    except Exception as error:
        raise CheckpointError(f"{path} is not a readable pose checkpoint: {error!r}") from error
    expected_keys = {"schema_version", "joint_names", "config", "variables", "metadata"}
    if not isinstance(payload, dict) or set(payload) != expected_keys:
        found = sorted(payload) if isinstance(payload, dict) else type(payload).__name__
        raise CheckpointError(f"{path}: expected fields {sorted(expected_keys)}, found {found}")
    if payload["schema_version"] not in (2, SCHEMA_VERSION):
        raise CheckpointError(
            f"{path}: schema version {payload['schema_version']}, this code reads 2 and "
            f"{SCHEMA_VERSION}")
    if payload["schema_version"] == 2:
        if "yaw_encoding" in payload["config"]:
            raise CheckpointError(f"{path}: a schema-2 config with a yaw_encoding")
        payload["config"]["yaw_encoding"] = _SCHEMA_2_YAW_ENCODING
    if payload["joint_names"] != list(FINGER_JOINTS):
        raise CheckpointError(f"{path}: joint order differs from tdrl_suite.tasks.joints.FINGER_JOINTS")
    try:
        config = PoseTransformerConfig(**payload["config"])
        metadata = json.loads(payload["metadata"])
    except (TypeError, ValueError) as error:
        raise CheckpointError(f"{path}: bad config or metadata: {error}") from error
    variables = payload["variables"]
    _check_shapes(path, config, variables)
    return config, jax.tree_util.tree_map(jnp.asarray, variables), metadata


def _check_shapes(path: Path, config: PoseTransformerConfig, variables) -> None:
    """Raises CheckpointError unless ``variables`` has exactly the model's arrays."""
    template = jax.eval_shape(
        PoseTransformer(config).init, jax.random.PRNGKey(0),
        jnp.zeros((1, config.num_affordances, AFFORDANCE_DIM)),
        jnp.zeros((1, config.num_reference_poses, NUM_FINGER_JOINTS)))
    expected = {k: v.shape for k, v in flax.traverse_util.flatten_dict(template).items()}
    if not isinstance(variables, dict):
        raise CheckpointError(f"{path}: variables are a {type(variables).__name__}, not a dict")
    found = {k: np.shape(v) for k, v in flax.traverse_util.flatten_dict(variables).items()}
    if found != expected:
        wrong = sorted("/".join(k) for k in set(found) ^ set(expected)) or sorted(
            f"{'/'.join(k)}: {found[k]} != {expected[k]}" for k in expected if found[k] != expected[k])
        raise CheckpointError(f"{path}: variables do not match the model config: {wrong[:5]}")


class PosePrior:
    """A trained pose transformer: ``prior(affordances, reference_poses) -> finger pose``.

    Accepts one example ((M, 6), (N−1, 22)) → (22,) or a batch ((B, M, 6), (B, N−1, 22)) →
    (B, 22); poses are radians in ``joint_names`` order, within the joint limits.
    """

    joint_names = FINGER_JOINTS

    def __init__(self, config: PoseTransformerConfig, variables, metadata: Optional[dict] = None):
        self.config = config
        self.metadata = dict(metadata or {})
        self.variables = variables
        self._predict = jax.jit(PoseTransformer(config).apply)

    @classmethod
    def load(cls, path=None) -> "PosePrior":
        """Loads ``path``, or the checkpoint shipped in ``tdrl_suite/data`` when None."""
        return cls(*load_checkpoint(SHIPPED_CHECKPOINT if path is None else path))

    def __call__(self, affordances, reference_poses) -> np.ndarray:
        affordances = np.asarray(affordances, np.float32)
        reference_poses = np.asarray(reference_poses, np.float32)
        shapes = f"{affordances.shape} and {reference_poses.shape}"
        m, n = self.config.num_affordances, self.config.num_reference_poses
        unbatched = affordances.shape == (m, AFFORDANCE_DIM)
        if unbatched:
            affordances, reference_poses = affordances[None], reference_poses[None]
        batch = affordances.shape[:1]
        if (affordances.ndim != 3 or affordances.shape[1:] != (m, AFFORDANCE_DIM)
                or reference_poses.shape != batch + (n, NUM_FINGER_JOINTS)):
            raise ValueError(
                f"expected affordances ({m}, {AFFORDANCE_DIM}) with reference poses "
                f"({n}, {NUM_FINGER_JOINTS}), or batches (B, {m}, {AFFORDANCE_DIM}) with "
                f"(B, {n}, {NUM_FINGER_JOINTS}); got {shapes}")
        if not (np.isfinite(affordances).all() and np.isfinite(reference_poses).all()):
            raise ValueError("affordances and reference poses must be finite")
        poses = np.asarray(self._predict(self.variables, affordances, reference_poses))
        return poses[0] if unbatched else poses
