"""Experiment: this repository's NPG learner and sb3-contrib's TRPO learner, in lockstep.

Session 24's reverse hybrid (``../session24_reverse_hybrid/``) trains sb3's TRPO on this
repository's collection; this script runs that same training and, on every rollout it
collects, also updates the "closest copy" (``DMC_NPG`` with TRPO's step rule and sb3's
critic settings, value inputs without time features) from sb3's policy of that moment:
- both learners start from sb3's initial policy and value weights (``--init=ours``: from
  this repository's networks' initialisation instead);
- before each update the NPG learner's policy is set to sb3's current policy, so each
  policy step is compared from the same point on the same batch;
- the NPG learner's value function (and its Adam state) evolves on its own from the same
  initial weights, fitted on the same batches (``--sync_value`` instead copies sb3's value
  weights in before every update, which leaves only GAE and the step to compare);
- ``--learner=dmc_npg`` gives this NPG ``DMC_NPG``'s settings instead (as ``launch.run``
  trains it on dm_control tasks), with its own value function's initial weights;
  ``--override`` and ``--notime_features`` change single settings of it;
- ``--drive=ours`` swaps the roles: the NPG learner's updated policy is copied into sb3's
  after each update, so it collects the next rollout and is the one evaluated (on TRPO's
  evaluation episodes), with sb3's initial weights; sb3's learner shadows it.

Per update it records how far the two learners' advantages, values and policy steps
agree. sb3's training is undisturbed (the NPG side draws no torch or NumPy global random
numbers), so with ``--drive=sb3`` the evaluation curve is the reverse hybrid's for the
same seed.

    PYTHONPATH=. .venv-bench/bin/python \
        results/bench_learning/diagnostics/session25_lockstep/lockstep.py \
        --task=cheetah-run --seed=0 --out=/tmp/lockstep/cheetah-run_0.json
"""

import dataclasses
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "../../../../bench"))
sys.path.insert(0, os.path.join(HERE, "../session24_reverse_hybrid"))
import trpo_reference as ref  # noqa: E402  (sets MUJOCO_GL before dm_control loads)
import reverse_hybrid  # noqa: E402

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from absl import app, flags  # noqa: E402
from jax.flatten_util import ravel_pytree  # noqa: E402

from tdrl_suite.agents import flattening, types  # noqa: E402
from tdrl_suite.agents.npg import builder as builder_lib  # noqa: E402
from tdrl_suite.agents.npg import config as config_lib  # noqa: E402
from tdrl_suite.agents.npg import natural_gradient  # noqa: E402
from tdrl_suite.agents.npg import networks as networks_lib  # noqa: E402

_SYNC_VALUE = flags.DEFINE_bool("sync_value", False, "Copy sb3's value weights in before every update.")
_DRIVE = flags.DEFINE_enum(
    "drive", "sb3", ["sb3", "ours"],
    "Whose updated policy collects the next rollout and is evaluated: sb3's TRPO (the reverse "
    "hybrid's training, NPG shadowing it) or this repository's NPG (sb3 shadowing it).")

_INIT = flags.DEFINE_enum(
    "init", "sb3", ["sb3", "ours"],
    "Whose initial weights both learners start from: sb3's (torch's orthogonal initialisation "
    "with sb3's gains) or this repository's networks' (LeCun normal, output layer scaled by 0.01).")

HORIZON = reverse_hybrid.HORIZON
ROWS = 4  # 2,048 steps of 1,000-step episodes touch at most 4 episodes.


# sb3's critic reads the observation alone: the closest copy drops the time features.
def _value_features_without_time(observations, horizon, clip):
    del horizon
    return jnp.clip(observations, -clip, clip)


def _drop_time_features():
    """Before any learner is built: this NPG's value inputs become the observation alone."""
    networks_lib.value_features = _value_features_without_time
    networks_lib.value_feature_size = lambda observation_size: observation_size


CLOSEST_COPY = dataclasses.replace(
    config_lib.DMC_NPG, max_episode_steps=HORIZON, cg_iterations=15, line_search_steps=10,
    max_kl_factor=0.5, observation_clip=1e6, scale_value_targets=False)
# launch.run's dm_control learner as it stands (time features in the value inputs, clipped at
# +-10, targets rescaled to the returns' RMS, 10 CG steps, no line search).
LEARNERS = {"closest_copy": CLOSEST_COPY,
            "dmc_npg": dataclasses.replace(config_lib.DMC_NPG, max_episode_steps=HORIZON)}
_OVERRIDES = flags.DEFINE_list(
    "override", [], "NPGConfig fields over the learner's settings, as name=value (e.g. "
    "observation_clip=1e6,scale_value_targets=False).")
_TIME_FEATURES = flags.DEFINE_bool(
    "time_features", None, "Value inputs with time features (default: the learner's; the "
    "closest copy has none, DMC_NPG has them).")
_LEARNER = flags.DEFINE_enum(
    "learner", "closest_copy", list(LEARNERS),
    "This NPG's settings: the closest copy of TRPO, or DMC_NPG as launch.run trains it (its "
    "value function then keeps its own initial weights: its inputs include time features).")


def _learner_config():
    """The learner's settings with ``--override`` applied (booleans as True / False)."""
    config = LEARNERS[_LEARNER.value]
    changes = {}
    for item in _OVERRIDES.value:
        name, _, text = item.partition("=")
        default = getattr(config, name)
        changes[name] = text == "True" if isinstance(default, bool) else type(default)(text)
    return dataclasses.replace(config, **changes)


def _linears(sequential):
    return [m for m in sequential if isinstance(m, torch.nn.Linear)]


def _dense(layer):
    return {"kernel": jnp.asarray(layer.weight.detach().numpy().T),
            "bias": jnp.asarray(layer.bias.detach().numpy())}


def _from_sb3(params, layers, names):
    """``params`` with the named Dense layers replaced by torch Linear layers' weights."""
    p = dict(params["params"])
    for layer, name in zip(layers, names, strict=True):
        p[name] = _dense(layer)
    return {"params": p}


def policy_from_sb3(sb3_policy, params):
    """sb3's actor weights in this repository's policy parameters (input standardisation kept)."""
    hidden = _linears(sb3_policy.mlp_extractor.policy_net)
    params = _from_sb3(params, hidden + [sb3_policy.action_net], _hidden_names(hidden) + ["mean"])
    params["params"]["log_std"] = jnp.asarray(sb3_policy.log_std.detach().numpy())
    return params


def _into_sb3(params, layers, names):
    """Dense parameters into torch Linear layers (which store W transposed)."""
    p = params["params"]
    with torch.no_grad():
        for layer, name in zip(layers, names, strict=True):
            layer.weight.copy_(torch.tensor(np.asarray(p[name]["kernel"]).T))
            layer.bias.copy_(torch.tensor(np.asarray(p[name]["bias"])))


def _hidden_names(layers):
    return [f"hidden_{i}" for i in range(len(layers))]


def policy_into_sb3(params, sb3_policy):
    hidden = _linears(sb3_policy.mlp_extractor.policy_net)
    _into_sb3(params, hidden + [sb3_policy.action_net], _hidden_names(hidden) + ["mean"])
    with torch.no_grad():
        sb3_policy.log_std.copy_(torch.tensor(np.asarray(params["params"]["log_std"])))


def value_into_sb3(params, sb3_policy):
    hidden = _linears(sb3_policy.mlp_extractor.value_net)
    _into_sb3(params, hidden + [sb3_policy.value_net], _hidden_names(hidden) + ["value"])


def value_from_sb3(sb3_policy, params):
    hidden = _linears(sb3_policy.mlp_extractor.value_net)
    return _from_sb3(params, hidden + [sb3_policy.value_net], _hidden_names(hidden) + ["value"])


def actor_vector(params):
    """The actor's trainable weights as one vector (input standardisation left out)."""
    p = params["params"]
    return ravel_pytree({k: p[k] for k in p if k not in ("input_mean", "input_std")})[0]


def cosine(a, b):
    a, b = np.ravel(a).astype(np.float64), np.ravel(b).astype(np.float64)
    return float(a @ b / max(np.linalg.norm(a) * np.linalg.norm(b), 1e-30))


class Recorder:
    """The suite environment, recording each step's raw reward and episode end."""

    def __init__(self, env):
        self._env, self.steps = env, []

    def reset(self):
        return self._env.reset()

    def step(self, action):
        timestep = self._env.step(action)
        self.steps.append(timestep)
        return timestep

    def __getattr__(self, name):
        return getattr(self._env, name)


class LockstepTRPO(reverse_hybrid.OurCollectionTRPO):
    """The reverse hybrid, with the closest copy updated beside each ``train()``."""

    def setup_lockstep(self, task, seed, log):
        self.setup_our_collection(task, seed)
        self._our_env = Recorder(self._our_env)
        self._log = log
        self._config = _learner_config()
        shared_value = _LEARNER.value == "closest_copy"  # Same value inputs as sb3's critic.
        time_features = _TIME_FEATURES.value if _TIME_FEATURES.value is not None else not shared_value
        if shared_value and time_features:
            raise app.UsageError("the closest copy's value function is sb3's: no time features")
        if _SYNC_VALUE.value and not shared_value:
            raise app.UsageError("--sync_value needs --learner=closest_copy (the same value inputs)")
        if not time_features:
            _drop_time_features()
        builder = builder_lib.NPGBuilder(self._config)
        self._networks = builder.make_networks(*builder_lib.policy_sizes(self._our_env))
        self._learner = builder.make_learner(self._networks, seed)
        state = self._learner.state
        if _INIT.value == "ours":
            policy_into_sb3(state.policy_params, self.policy)
            if shared_value:
                value_into_sb3(state.value_params, self.policy)
        state = state._replace(policy_params=policy_from_sb3(self.policy, state.policy_params))
        if shared_value:
            state = state._replace(value_params=value_from_sb3(self.policy, state.value_params))
        self._learner._state = state
        self._t_in_episode = 0

    def collect_rollouts(self, env, callback, rollout_buffer, n_rollout_steps):
        self._rollout_start_t = self._t_in_episode
        self._our_env.steps = []
        result = super().collect_rollouts(env, callback, rollout_buffer, n_rollout_steps)
        self._final_observation = flattening.flatten_observation(self._our_timestep.observation)
        return result

    def _batch(self):
        """The rollout as this repository's padded batch: segments at their in-episode columns."""
        buffer = self.rollout_buffer
        observations = buffer.observations[:, 0].astype(np.float32)
        actions = buffer.actions[:, 0].astype(np.float32)
        size, action_size = observations.shape[1], actions.shape[1]
        obs = np.zeros((ROWS, HORIZON + 1, size), np.float32)
        act = np.zeros((ROWS, HORIZON, action_size), np.float32)
        rew = np.zeros((ROWS, HORIZON), np.float32)
        mask = np.zeros((ROWS, HORIZON), np.float32)
        terminated = np.zeros(ROWS, np.float32)
        lengths = np.zeros(ROWS, np.int32)
        order = []  # (row, column) of each buffer position
        row, column = 0, self._rollout_start_t
        for i, timestep in enumerate(self._our_env.steps):
            obs[row, column], act[row, column] = observations[i], actions[i]
            rew[row, column], mask[row, column] = timestep.reward, 1.0
            order.append((row, column))
            column += 1
            lengths[row] += 1
            if timestep.last():
                obs[row, column] = flattening.flatten_observation(timestep.observation)
                terminated[row] = float(timestep.discount == 0)
                row, column = row + 1, 0
        if column > 0:
            obs[row, column] = self._final_observation
        self._t_in_episode = column
        batch = types.Batch(obs, act, rew, mask, lengths, terminated, self._learner.version)
        return batch, tuple(np.array(order).T)

    def train(self):
        batch, order = self._batch()
        learner, state = self._learner, self._learner.state
        if _SYNC_VALUE.value:
            state = state._replace(value_params=value_from_sb3(self.policy, state.value_params))
        policy_before = policy_from_sb3(self.policy, state.policy_params)
        learner._state = state._replace(policy_params=policy_before)
        # This learner's advantages, as its update computes them (no normalisation of inputs).
        values = self._networks.value.apply(
            state.value_params, networks_lib.value_features(
                jnp.asarray(batch.observations), HORIZON, self._config.observation_clip))
        advantages = np.asarray(natural_gradient.generalized_advantages(
            batch.rewards, values, batch.mask, batch.terminated, self._config.discount,
            self._config.gae_lambda))[order]
        ours_values = np.asarray(values)[order]
        sb3_advantages = self.rollout_buffer.advantages[:, 0]
        sb3_values = self.rollout_buffer.values[:, 0]
        sb3_returns = self.rollout_buffer.returns[:, 0]
        metrics = learner.step(batch)
        ours_step = np.asarray(actor_vector(learner.state.policy_params) - actor_vector(policy_before))
        super().train()
        sb3_step = np.asarray(actor_vector(policy_from_sb3(self.policy, policy_before))
                              - actor_vector(policy_before))
        spread = float(np.std(sb3_returns))
        self._log.append({
            "update": len(self._log),
            "advantage_cosine": cosine(advantages - advantages.mean(), sb3_advantages - sb3_advantages.mean()),
            "value_rms_gap_over_return_std": float(np.sqrt(np.mean((ours_values - sb3_values) ** 2)) / spread),
            "ours_explained_variance": float(1 - np.var(sb3_returns - ours_values) / np.var(sb3_returns)),
            "sb3_explained_variance": float(1 - np.var(sb3_returns - sb3_values) / np.var(sb3_returns)),
            "step_cosine": cosine(ours_step, sb3_step),
            "step_norm_ratio": float(np.linalg.norm(ours_step) / max(np.linalg.norm(sb3_step), 1e-30)),
            "ours_kl": metrics["kl"],
            "sb3_kl": float(self.logger.name_to_value["train/kl_divergence_loss"]),
        })
        if _DRIVE.value == "ours":
            policy_into_sb3(learner.state.policy_params, self.policy)


def main(argv):
    del argv
    log = []
    ref.train(LockstepTRPO,
              prepare=lambda model: model.setup_lockstep(ref._TASK.value, ref._SEED.value, log),
              extra={"collection": "tdrl_suite (reverse hybrid)", "lockstep": log,
                     "sync_value": _SYNC_VALUE.value, "drive": _DRIVE.value, "init": _INIT.value,
                     "learner": _LEARNER.value,
                     "override": _OVERRIDES.value, "time_features": _TIME_FEATURES.value})


if __name__ == "__main__":
    flags.mark_flags_as_required(["task", "out"])
    app.run(main)
