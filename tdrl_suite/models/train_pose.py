"""Minibatch MSE training of the pose transformer (or a baseline) on grasp tuples.

Adam with the paper's settings (lr 3e-4, β1 0.9, β2 0.98), one jitted train step, a
validation check after every epoch, and the paper's stopping criterion: every joint's
validation error under 5% of that joint's range, or the step budget. We measure a joint's
error as its RMSE, so the criterion is RMSE_j < 0.05 · (high_j − low_j) for all 22 joints.
Deterministic from ``TrainConfig.seed`` (initialisation, minibatch order, noise).

Training affordances get Gaussian noise (``TrainConfig.affordance_noise``): a library of
some tens of training grasps per object is small, the noiseless model fits each grasp's
exact affordances, and it errs more on held-out grasps than the model trained with the noise
(bench/README.md, 'Pose transformer'). With the noise the validation criterion is out of
reach, so training spends the 4,000-step budget.

Tuples are ``(affordances (n, M, 6), reference_poses (n, N−1, 22), target_poses (n, 22))`` as
returned by ``pose_dataset.load_tuples``; the caller passes them in, so any source plugs in.
"""

import dataclasses
import functools
import importlib
import time
from typing import Callable, NamedTuple, Optional

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
import optax
from flax.training import train_state

from tdrl_suite.models.pose_transformer import AFFORDANCE_DIM, NUM_FINGER_JOINTS, affordance_stats
from tdrl_suite.tasks.joints import FINGER_JOINT_RANGES

Tuples = tuple[np.ndarray, np.ndarray, np.ndarray]
JOINT_SPANS = FINGER_JOINT_RANGES[:, 1] - FINGER_JOINT_RANGES[:, 0]


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """How to train a pose model.

    Attributes:
      batch_size: tuples per minibatch (the last partial minibatch of an epoch is dropped).
      learning_rate: Adam step size (paper: 3e-4).
      b1: Adam β1 (paper: 0.9).
      b2: Adam β2 (paper: 0.98).
      max_steps: step budget; training stops here if the criterion is not met first.
      criterion: stop once every joint's validation RMSE is below this fraction of its range.
      affordance_noise: std of Gaussian noise added to every training affordance, per
        dimension (m, m, m, rad, rad, rad): the library has few grasps per object, and noise
        keeps the model from memorising each grasp's exact affordance.
      seed: seeds parameter initialisation and minibatch order.
    """

    batch_size: int = 256
    learning_rate: float = 3e-4
    b1: float = 0.9
    b2: float = 0.98
    max_steps: int = 4_000
    criterion: float = 0.05
    affordance_noise: tuple = (0.015, 0.015, 0.015, 0.1, 0.1, 0.15)
    seed: int = 0


class TrainResult(NamedTuple):
    """What ``train`` returns: final variables and how training went."""

    variables: dict
    steps: int
    epochs: int
    converged: bool
    val_mse: np.ndarray
    val_range_error: np.ndarray
    seconds: float
    history: list


def load_tuple_source(spec: str) -> Callable[[str], Tuples]:
    """``'package.module:function'`` → that function (split name → tuples)."""
    module_name, _, function_name = spec.partition(":")
    if not module_name or not function_name:
        raise ValueError(f"tuple source {spec!r} must look like 'package.module:function'")
    return getattr(importlib.import_module(module_name), function_name)


def check_tuples(tuples: Tuples) -> Tuples:
    """Returns the tuples as float32 arrays; ValueError unless their shapes agree."""
    affordances, reference_poses, targets = (np.asarray(a, np.float32) for a in tuples)
    n = affordances.shape[0] if affordances.ndim else 0
    if (affordances.ndim != 3 or affordances.shape[2] != AFFORDANCE_DIM or reference_poses.ndim != 3
            or reference_poses.shape[0] != n or reference_poses.shape[2] != NUM_FINGER_JOINTS
            or targets.shape != (n, NUM_FINGER_JOINTS) or n == 0):
        raise ValueError(
            f"expected tuples (n, M, {AFFORDANCE_DIM}), (n, N-1, {NUM_FINGER_JOINTS}), "
            f"(n, {NUM_FINGER_JOINTS}) with n > 0; got {affordances.shape}, "
            f"{reference_poses.shape}, {targets.shape}")
    return affordances, reference_poses, targets


def split_validation(tuples: Tuples, fraction: float, seed: int) -> tuple[Tuples, Tuples]:
    """Splits off a random ``fraction`` of the tuples for validation, seeded."""
    n = len(tuples[0])
    order = np.random.default_rng(seed).permutation(n)
    num_val = max(1, int(round(fraction * n)))
    return tuple(a[order[num_val:]] for a in tuples), tuple(a[order[:num_val]] for a in tuples)


def joint_errors(predicted: np.ndarray, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-joint MSE (rad²) and RMSE as a fraction of the joint's range, both (22,)."""
    mse = np.mean((np.asarray(predicted, np.float64) - np.asarray(targets, np.float64)) ** 2, 0)
    return mse, np.sqrt(mse) / JOINT_SPANS


def predict(apply_fn: Callable, variables, affordances, reference_poses, batch_size=4096):
    """Predictions for many tuples, in fixed-size chunks to bound memory."""
    chunks = [apply_fn(variables, affordances[i:i + batch_size], reference_poses[i:i + batch_size])
              for i in range(0, len(affordances), batch_size)]
    return np.concatenate([np.asarray(c) for c in chunks])


@functools.lru_cache(maxsize=8)
def _compiled(model: nn.Module, learning_rate: float, b1: float, b2: float):
    """(optimiser, jitted init, train step and apply), cached so repeated runs compile once."""
    optimiser = optax.adam(learning_rate, b1=b1, b2=b2)

    @jax.jit
    def train_step(state, stats, batch):
        def loss_fn(params):
            predicted = model.apply({"params": params, "stats": stats}, batch[0], batch[1])
            return jnp.mean((predicted - batch[2]) ** 2)

        loss, grads = jax.value_and_grad(loss_fn)(state.params)
        return state.apply_gradients(grads=grads), loss

    return optimiser, jax.jit(model.init), train_step, jax.jit(model.apply)


def train(model: nn.Module, train_tuples: Tuples, val_tuples: Tuples, config: TrainConfig,
          progress_fn: Optional[Callable[[dict], None]] = None) -> TrainResult:
    """Trains ``model`` (a module of (affordances, reference_poses) → pose) on the tuples.

    ``progress_fn`` receives one dict per epoch (epoch, step, train_loss, val_max_range_error).
    """
    affordances, reference_poses, targets = check_tuples(train_tuples)
    val_affordances, val_reference_poses, val_targets = check_tuples(val_tuples)
    batch_size = min(config.batch_size, len(targets))
    start = time.perf_counter()

    optimiser, init_fn, train_step, apply_fn = _compiled(
        model, config.learning_rate, config.b1, config.b2)
    variables = init_fn(jax.random.PRNGKey(config.seed), affordances[:1], reference_poses[:1])
    stats = affordance_stats(affordances, model.config.yaw_encoding)
    # The cached apply_fn keeps the state's static fields equal across runs (no recompiles).
    state = train_state.TrainState.create(apply_fn=apply_fn, params=variables["params"],
                                          tx=optimiser)
    rng = np.random.default_rng(config.seed)
    noise = np.asarray(config.affordance_noise, np.float32)
    history, epoch, converged = [], 0, False
    while state.step < config.max_steps and not converged:
        order = rng.permutation(len(targets))
        losses = []
        for i in range(0, len(order) - batch_size + 1, batch_size):
            if state.step >= config.max_steps:
                break
            index = order[i:i + batch_size]
            batch_affordances = affordances[index]
            noisy = batch_affordances + (rng.standard_normal(batch_affordances.shape)
                                         * noise).astype(np.float32)
            state, loss = train_step(state, stats, (noisy, reference_poses[index], targets[index]))
            losses.append(loss)
        epoch += 1
        current = {"params": state.params, "stats": stats}
        val_mse, val_range_error = joint_errors(
            predict(apply_fn, current, val_affordances, val_reference_poses), val_targets)
        converged = bool(np.all(val_range_error < config.criterion))
        history.append({"epoch": epoch, "step": int(state.step),
                        "train_loss": float(np.mean(jax.device_get(losses))),
                        "val_max_range_error": float(val_range_error.max())})
        if progress_fn is not None:
            progress_fn(history[-1])
    return TrainResult(
        variables={"params": state.params, "stats": stats}, steps=int(state.step), epochs=epoch,
        converged=converged, val_mse=val_mse, val_range_error=val_range_error,
        seconds=time.perf_counter() - start, history=history)
