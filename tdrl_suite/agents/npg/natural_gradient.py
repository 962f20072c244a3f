"""The pieces of an NPG update as pure functions, each tested on its own.

GAE and discounted returns over padded episodes; conjugate gradient; the Fisher-vector
product of the mean KL without an explicit matrix (Kakade 2001; Schulman et al. 2015).
"""

from typing import Callable

import jax
import jax.numpy as jnp
from jax.flatten_util import ravel_pytree

from tdrl_suite.agents.npg import networks as networks_lib


def _reverse_discounted_sum(x, factors):
    """y_t = x_t + factors_t * y_{t+1} along the last axis, with y_H = 0."""

    def body(carry, inputs):
        x_t, f_t = inputs
        y_t = x_t + f_t * carry
        return y_t, y_t

    _, y = jax.lax.scan(body, jnp.zeros_like(x[..., 0]), (x.T, factors.T), reverse=True)
    return y.T


def generalized_advantages(rewards, values, mask, terminated, discount, gae_lambda):
    """GAE over padded episodes.

    Args:
      rewards: (N, H); mask: (N, H), 1 where a step exists.
      values: (N, H + 1); ``values[i, lengths[i]]`` is the final observation's value,
        used as the bootstrap unless the episode terminated.
      terminated: (N,) 1 where the episode ended with discount 0.
    """
    next_mask = jnp.concatenate([mask[:, 1:], jnp.zeros_like(mask[:, :1])], axis=1)
    is_last = mask * (1.0 - next_mask)
    continues = 1.0 - is_last * terminated[:, None]
    deltas = (rewards + discount * continues * values[:, 1:] - values[:, :-1]) * mask
    return _reverse_discounted_sum(deltas, discount * gae_lambda * next_mask)


def lambda_returns(advantages, values, mask):
    """GAE's lambda-returns, the advantages plus the values they were computed from (TRPO's
    and PPO's value targets); ``values`` (N, H + 1) as for ``generalized_advantages``."""
    return mask * (advantages + values[:, :-1])


def discounted_returns(rewards, mask, discount):
    """Discounted rewards-to-go within each padded episode (mjrl's value targets)."""
    next_mask = jnp.concatenate([mask[:, 1:], jnp.zeros_like(mask[:, :1])], axis=1)
    return _reverse_discounted_sum(rewards * mask, discount * next_mask)


def conjugate_gradient(matvec: Callable, b, iterations: int, residual_tolerance: float):
    """Solves A x = b for symmetric positive-definite A given as ``matvec``.

    Returns (x, iterations run, squared residual).
    """

    def cond(state):
        i, _, _, _, rr = state
        return (i < iterations) & (rr > residual_tolerance)

    def body(state):
        i, x, r, p, rr = state
        ap = matvec(p)
        step = rr / jnp.vdot(p, ap)
        x = x + step * p
        r = r - step * ap
        rr_new = jnp.vdot(r, r)
        p = r + (rr_new / rr) * p
        return i + 1, x, r, p, rr_new

    init = (0, jnp.zeros_like(b), b, b, jnp.vdot(b, b))
    i, x, _, _, rr = jax.lax.while_loop(cond, body, init)
    return x, i, rr


def make_fisher_vector_product(policy, params, observations, weights, damping: float):
    """v -> (F + damping I) v for F the Hessian of the weighted mean KL at ``params``.

    For Gaussians with KL(old || new) the Hessian at new = old is J^T M J, with J
    the Jacobian of (mean, log_std) and M = diag(1 / sigma^2) for the mean and
    2 for the log standard deviation. Returns (fvp, flat params, unravel).
    """
    flat, unravel = ravel_pytree(params)

    def outputs(flat_params):
        return policy.apply(unravel(flat_params), observations)

    (_, log_std), jvp_fn = jax.linearize(outputs, flat)
    _, vjp_fn = jax.vjp(outputs, flat)
    mean_metric = weights[:, None] * jnp.exp(-2.0 * log_std) / jnp.sum(weights)

    def fvp(v):
        d_mean, d_log_std = jvp_fn(v)
        (fv,) = vjp_fn((mean_metric * d_mean, 2.0 * d_log_std))
        return fv + damping * v

    return fvp, flat, unravel


def mean_kl(policy, old_params, new_params, observations, weights):
    """Weighted mean over states of KL(old || new)."""
    old_mean, old_log_std = policy.apply(old_params, observations)
    new_mean, new_log_std = policy.apply(new_params, observations)
    kl = networks_lib.gaussian_kl(old_mean, old_log_std, new_mean, new_log_std)
    return jnp.sum(weights * kl) / jnp.sum(weights)
