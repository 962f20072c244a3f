"""The T-DRL pose transformer (paper Section 2.2.1, Figure 2) as a Flax module.

Inputs are M grasp affordances (x, y, z, roll, pitch, yaw) of one object and N−1 reference
finger poses from that object's grasp library; the output is the finger pose (22 joints,
``FINGER_JOINTS`` order) for the FIRST affordance.

- Affordance encoder: multi-head self-attention over the affordance tokens, a residual that
  concatenates the original tokens, layer norm, two feed-forward layers.
- Hand-pose encoder: the same block over the reference-pose tokens.
- Decoder: cross-attention with Q from the encoded poses and K, V from the encoded
  affordances, the same concatenating residual / layer norm / feed-forward, a mean over the
  pose tokens and a linear read-out of 22 joint values.

Design choices the paper leaves open:
- No positional encoding. Attention is permutation-equivariant over tokens, and the mean
  over pose tokens makes the output invariant to the order of the reference poses and of
  affordances 2..M. The first affordance is the one the pose is predicted for, so its token
  carries an extra indicator feature (1 for the first, 0 for the others); without it the
  output could not depend on which affordance is the target.
- Residual read-out (``residual``, on by default): the read-out is a correction to the mean
  of the reference poses, in the squashed space, and starts at zero, so an untrained model
  predicts the mean reference pose. That baseline is hard to beat on held-out grasps (the
  figures for a plain read-out trained on the shipped tuples: results/README.md, 'Pose
  transformer'); the model learns what it can explain on top of it.
- Joint limits: the read-out is squashed into each joint's range,
  ``low + (high − low) · sigmoid(z)``, so every output lies within the limits at training
  and inference alike (no clipping).
- Yaw encoding (``yaw_encoding``, periodic by default): a grasp's closing axis has no sign,
  so the hand's yaw is only defined modulo pi (``prior_inputs.hand_affordances`` keeps it
  in [−pi/2, pi/2]); the network reads it as (cos 2 yaw, sin 2 yaw), so yaws just inside
  either end of that range, the same grasp, are one input. ``linear`` reads the yaw as it
  is (checkpoints trained before the option).
- Input scaling: the affordance features are standardised with the training set's mean /
  std (held in the ``stats`` variable collection, saved with the parameters); reference
  poses are mapped to [−1, 1] by the joint ranges.
- Optional boolean masks drop tokens from attention and from the pose mean, for callers with
  fewer valid tokens than M or N−1 (the first affordance must stay valid).
"""

import dataclasses
from typing import Optional

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np

from tdrl_suite.tasks.joints import FINGER_JOINT_RANGES, FINGER_JOINTS

AFFORDANCE_DIM = 6  # (x, y, z, roll, pitch, yaw), what the prior is given.
YAW_ENCODINGS = ("periodic", "linear")
NUM_FINGER_JOINTS = len(FINGER_JOINTS)


def check_yaw_encoding(yaw_encoding: str) -> None:
    if yaw_encoding not in YAW_ENCODINGS:
        raise ValueError(f"yaw_encoding must be one of {YAW_ENCODINGS}, got {yaw_encoding!r}")


def affordance_features(affordances, yaw_encoding: str):
    """(..., 6) affordances -> what the networks read: (..., 7) with the yaw as
    (cos 2 yaw, sin 2 yaw) for ``periodic``, the affordances themselves for ``linear``.

    NumPy in, NumPy out (float64 stays float64); JAX arrays and tracers stay JAX.
    """
    check_yaw_encoding(yaw_encoding)
    if yaw_encoding == "linear":
        return affordances
    xp = jnp if isinstance(affordances, jax.Array) else np
    twice_yaw = 2.0 * affordances[..., 5:]
    return xp.concatenate([affordances[..., :5], xp.cos(twice_yaw), xp.sin(twice_yaw)], axis=-1)


def feature_std_floor(yaw_encoding: str) -> np.ndarray:
    """Per-feature floor of the standardising std: 1 cm, 0.1 rad, 0.1 for cos / sin."""
    check_yaw_encoding(yaw_encoding)
    return np.array([0.01] * 3 + [0.1] * (3 if yaw_encoding == "linear" else 4))


@dataclasses.dataclass(frozen=True)
class PoseTransformerConfig:
    """Sizes of the pose transformer.

    Attributes:
      num_heads: attention heads h; d_model = h · head_dim.
      head_dim: d_k = d_v per head; the paper uses 4.
      ff_dim: width of the first feed-forward layer of each block.
      num_affordances: M, affordance tokens per example (the paper's tuples have 5).
      num_reference_poses: N − 1, reference-pose tokens per example (the paper's 4).
      residual: read out a correction to the mean of the reference poses (in the squashed
        space, starting at zero) instead of the pose itself.
      yaw_encoding: how the affordances' yaw is read (``YAW_ENCODINGS``; see the module
        docstring).
    """

    num_heads: int = 8
    head_dim: int = 4
    ff_dim: int = 128
    num_affordances: int = 5
    num_reference_poses: int = 4
    residual: bool = True
    yaw_encoding: str = "periodic"

    def __post_init__(self):
        check_yaw_encoding(self.yaw_encoding)

    @property
    def d_model(self) -> int:
        return self.num_heads * self.head_dim


def scaled_inputs(module: nn.Module, affordances, reference_poses):
    """Standardised affordance features (``module.config.yaw_encoding``) and [−1, 1]-scaled
    reference poses; declares ``stats``."""
    features = affordance_features(affordances, module.config.yaw_encoding)
    size = (features.shape[-1],)
    mean = module.variable("stats", "affordance_mean", jnp.zeros, size)
    std = module.variable("stats", "affordance_std", jnp.ones, size)
    low, high = _joint_limits()
    return (features - mean.value) / std.value, 2.0 * (reference_poses - low) / (high - low) - 1.0


def squash_to_limits(logits):
    """Maps unbounded read-outs into each finger joint's range."""
    low, high = _joint_limits()
    return low + (high - low) * nn.sigmoid(logits)


def unsquash(poses, margin=1e-3):
    """The read-out that ``squash_to_limits`` maps to ``poses`` (clipped inside the limits)."""
    low, high = _joint_limits()
    fraction = jnp.clip((poses - low) / (high - low), margin, 1.0 - margin)
    return jnp.log(fraction) - jnp.log1p(-fraction)


def _joint_limits():
    return tuple(jnp.asarray(FINGER_JOINT_RANGES[:, i], jnp.float32) for i in (0, 1))


def _key_mask(mask: Optional[jax.Array], num_queries: int) -> Optional[jax.Array]:
    """(B, T_k) token mask → (B, 1, T_q, T_k) attention mask, or None."""
    if mask is None:
        return None
    batch, num_keys = mask.shape
    return jnp.broadcast_to(mask[:, None, None, :], (batch, 1, num_queries, num_keys))


def token_attention(query, key, value, mask=None, **unused):
    """Scaled dot-product attention as broadcast products, for ``MultiHeadDotProductAttention``.

    The same function as ``nn.dot_product_attention`` (a test checks it) without its
    batched matmuls: with 4-wide heads and ≤ 5 tokens, XLA:CPU runs those as thousands of
    tiny dots, and a training step took several times as long (bench/README.md, 'Pose
    transformer').
    Dropout is not used, so its arguments are ignored.
    """
    del unused
    scores = (query[..., :, None, :, :] * key[..., None, :, :, :]).sum(-1)
    scores = jnp.moveaxis(scores / np.sqrt(query.shape[-1]), -1, -3)  # (B, h, T_q, T_k)
    if mask is not None:
        scores = jnp.where(mask, scores, jnp.finfo(scores.dtype).min)
    weights = jnp.moveaxis(jax.nn.softmax(scores, axis=-1), -3, -1)  # (B, T_q, T_k, h)
    return (weights[..., None] * value[..., None, :, :, :]).sum(-3)


class AttentionBlock(nn.Module):
    """Attention, concatenating residual, layer norm, two feed-forward layers (Figure 2).

    With ``context=None`` it is the encoders' self-attention; otherwise Q comes from
    ``tokens`` and K, V from ``context`` (the decoder).
    """

    config: PoseTransformerConfig

    @nn.compact
    def __call__(self, tokens, context=None, context_mask=None):
        context = tokens if context is None else context
        attended = nn.MultiHeadDotProductAttention(
            num_heads=self.config.num_heads,
            qkv_features=self.config.d_model,
            out_features=self.config.d_model,
            attention_fn=token_attention,
        )(tokens, context, mask=_key_mask(context_mask, tokens.shape[-2]))
        hidden = nn.LayerNorm()(jnp.concatenate([attended, tokens], axis=-1))
        hidden = nn.relu(nn.Dense(self.config.ff_dim)(hidden))
        return nn.Dense(self.config.d_model)(hidden)


class PoseTransformer(nn.Module):
    """(B, M, 6) affordances, (B, N−1, 22) reference poses → (B, 22) finger pose."""

    config: PoseTransformerConfig

    @nn.compact
    def __call__(self, affordances, reference_poses, affordance_mask=None, pose_mask=None):
        affordances, pose_tokens = scaled_inputs(self, affordances, reference_poses)
        is_target = jnp.zeros(affordances.shape[:-1] + (1,)).at[..., 0, :].set(1.0)
        affordance_tokens = jnp.concatenate([affordances, is_target], axis=-1)

        encoded_affordances = AttentionBlock(self.config, name="affordance_encoder")(
            affordance_tokens, context_mask=affordance_mask)
        encoded_poses = AttentionBlock(self.config, name="pose_encoder")(
            pose_tokens, context_mask=pose_mask)
        decoded = AttentionBlock(self.config, name="decoder")(
            encoded_poses, encoded_affordances, context_mask=affordance_mask)

        weights = jnp.ones(decoded.shape[:-1]) if pose_mask is None else pose_mask.astype(float)
        pooled = jnp.einsum("bt,btd->bd", weights, decoded) / weights.sum(-1, keepdims=True)
        if not self.config.residual:
            return squash_to_limits(nn.Dense(NUM_FINGER_JOINTS, name="readout")(pooled))
        correction = nn.Dense(NUM_FINGER_JOINTS, kernel_init=nn.initializers.zeros, name="readout")(pooled)
        mean_pose = jnp.einsum("bt,btj->bj", weights, reference_poses) / weights.sum(-1, keepdims=True)
        return squash_to_limits(unsquash(mean_pose) + correction)


def affordance_stats(affordances: np.ndarray, yaw_encoding: str) -> dict:
    """Per-feature mean / std of (n, M, 6) affordances' features, for the ``stats`` collection.

    The std is floored (``feature_std_floor``): a library whose grasps all share a roll
    would otherwise turn any other roll at inference into a huge input.
    """
    flat = affordance_features(
        np.asarray(affordances, np.float64).reshape(-1, AFFORDANCE_DIM), yaw_encoding)
    return {
        "affordance_mean": jnp.asarray(flat.mean(0), jnp.float32),
        "affordance_std": jnp.asarray(
            np.maximum(flat.std(0), feature_std_floor(yaw_encoding)), jnp.float32),
    }
