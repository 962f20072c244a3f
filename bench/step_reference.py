"""One policy step of this NPG against sb3-contrib TRPO's, on the same batch from the same weights.

    .venv-bench/bin/python -m bench.step_reference [--tasks=walker-walk,cheetah-run] [--seeds=0,1]

``bench.learning`` compares whole trainings, whose returns vary widely between seeds; this
isolates the update. For each task and seed it builds NPG's 64-64 policy, copies its weights
into sb3-contrib's TRPO policy, samples one batch of 2,048 steps with the policy, and hands
both learners the same observations, actions and advantages (γ 0.99 rewards-to-go, whitened). NPG
steps with ``npg.DMC_NPG`` set to TRPO's rule (15 CG steps, a 10-try line search, the KL
limit 0.01 per action dimension); TRPO runs its own ``train()`` with its defaults. Two
policies: NPG's initialisation (output layer scaled by 0.01, near-constant actions) and the
same with an unscaled output layer (so the hidden layers' Fisher is not negligible). Prints
per case the two steps' norms, their cosine and the KL each measured, and as its last line
one JSON object ``{"cosine": {case: c}, "norm_ratio": {case: r}}`` (NPG / TRPO).

Runs in the bench environment (``bench/README.md``), which sees this package through
``--system-site-packages``.
"""

import dataclasses
import json
import os

os.environ["MUJOCO_GL"] = "disable"  # Nothing renders; see trpo_reference.py.
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import optax  # noqa: E402
import torch  # noqa: E402
from absl import app, flags  # noqa: E402
from jax.flatten_util import ravel_pytree  # noqa: E402
from sb3_contrib import TRPO  # noqa: E402
from stable_baselines3.common.logger import configure  # noqa: E402

from bench.trpo_reference import NET_ARCH, SuiteEnv  # noqa: E402
from tdrl_suite.agents.npg import builder, config, learning  # noqa: E402
from tdrl_suite.agents.npg import networks as networks_lib  # noqa: E402

_TASKS = flags.DEFINE_list("tasks", ["walker-walk", "cheetah-run"], "dm_control suite tasks.")
_SEEDS = flags.DEFINE_list("seeds", ["0", "1"], "Seeds of the weights and the batch.")
BATCH_STEPS = 2048  # One TRPO rollout.
TRPO_STEP = dict(cg_iterations=15, line_search_steps=10, max_kl_factor=0.5)


def sample_batch(env, policy, params, rng):
    """(observations, actions, rewards-to-go) of BATCH_STEPS stochastic steps."""
    observations, actions, rewards, ends = [], [], [], []
    observation, _ = env.reset()
    for _ in range(BATCH_STEPS):
        mean, log_std = policy.apply(params, jnp.asarray(observation[None], jnp.float32))
        action = np.asarray(mean[0]) + np.exp(np.asarray(log_std)) * rng.standard_normal(mean.shape[-1])
        observations.append(observation)
        actions.append(action)
        observation, reward, terminated, truncated, _ = env.step(np.clip(action, -1.0, 1.0))
        rewards.append(reward)
        ends.append(terminated or truncated)
        if ends[-1]:
            observation, _ = env.reset()
    returns, running = np.zeros(BATCH_STEPS), 0.0
    for t in reversed(range(BATCH_STEPS)):
        running = rewards[t] + 0.99 * running * (not ends[t])
        returns[t] = running
    return (np.asarray(observations, np.float32), np.asarray(actions, np.float32),
            returns.astype(np.float32))


def copy_into_sb3(params, sb3_policy):
    """NPG's policy weights into sb3's ActorCriticPolicy (torch Linear stores W transposed)."""
    layers = [m for m in sb3_policy.mlp_extractor.policy_net if isinstance(m, torch.nn.Linear)]
    p = params["params"]
    with torch.no_grad():
        for i, layer in enumerate(layers):
            layer.weight.copy_(torch.tensor(np.asarray(p[f"hidden_{i}"]["kernel"]).T))
            layer.bias.copy_(torch.tensor(np.asarray(p[f"hidden_{i}"]["bias"])))
        sb3_policy.action_net.weight.copy_(torch.tensor(np.asarray(p["mean"]["kernel"]).T))
        sb3_policy.action_net.bias.copy_(torch.tensor(np.asarray(p["mean"]["bias"])))
        sb3_policy.log_std.copy_(torch.tensor(np.asarray(p["log_std"])))
    return layers


def sb3_as_npg(params, layers, sb3_policy):
    """sb3's policy weights back in NPG's flat layout."""
    p = dict(params["params"])
    for i, layer in enumerate(layers):
        p[f"hidden_{i}"] = {"kernel": layer.weight.detach().numpy().T, "bias": layer.bias.detach().numpy()}
    p["mean"] = {"kernel": sb3_policy.action_net.weight.detach().numpy().T,
                 "bias": sb3_policy.action_net.bias.detach().numpy()}
    p["log_std"] = sb3_policy.log_std.detach().numpy()
    return np.asarray(ravel_pytree(jax.tree.map(jnp.asarray, {"params": p}))[0])


def compare(task: str, seed: int, last_layer_scale: float) -> dict:
    domain, name = task.split("-", 1)
    env = SuiteEnv(domain, name, seed)
    observation_size, action_size = env.observation_space.shape[0], env.action_space.shape[0]
    npg_config = dataclasses.replace(config.DMC_NPG, **TRPO_STEP)
    update_config = builder.update_config(npg_config, action_size)
    networks = networks_lib.make_networks(observation_size, action_size,
                                          last_layer_scale=last_layer_scale)
    params, _ = networks_lib.init_params(networks, jax.random.PRNGKey(seed))
    observations, actions, returns = sample_batch(env, networks.policy, params,
                                                  np.random.default_rng(seed))
    # sb3 whitens the advantages it is given (with the unbiased std); NPG takes them whitened.
    whitened = (returns - returns.mean()) / (returns.std(ddof=1) + 1e-8)

    policy_step = jax.jit(learning.make_policy_step(networks.policy, update_config))
    no_demos = (jnp.zeros((0, observation_size)), jnp.zeros((0, action_size)))
    max_kl = npg_config.max_kl_factor * update_config.normalized_step_size
    new_params, metrics = policy_step(params, observations, actions, whitened,
                                      jnp.ones(BATCH_STEPS), no_demos, 0.0, max_kl)
    flat_before = np.asarray(ravel_pytree(params)[0])
    npg_step = np.asarray(ravel_pytree(new_params)[0]) - flat_before

    model = TRPO("MlpPolicy", env, seed=seed, device="cpu", n_steps=BATCH_STEPS,
                 policy_kwargs=dict(net_arch=NET_ARCH))
    model.set_logger(configure(None, []))
    layers = copy_into_sb3(params, model.policy)
    if not np.allclose(sb3_as_npg(params, layers, model.policy), flat_before, atol=1e-6):
        raise RuntimeError("the weights did not copy into sb3's policy")
    buffer = model.rollout_buffer
    buffer.reset()
    with torch.no_grad():
        log_prob = model.policy.get_distribution(torch.tensor(observations)).log_prob(
            torch.tensor(actions)).numpy()
    buffer.observations[:] = observations[:, None]
    buffer.actions[:] = actions[:, None]
    buffer.log_probs[:] = log_prob[:, None]
    buffer.advantages[:] = returns[:, None]
    buffer.returns[:] = returns[:, None]
    buffer.full, buffer.pos = True, BATCH_STEPS
    model.train()
    sb3_step = sb3_as_npg(params, layers, model.policy) - flat_before
    norm_npg, norm_sb3 = np.linalg.norm(npg_step), np.linalg.norm(sb3_step)
    return {"cosine": float(npg_step @ sb3_step / max(norm_npg * norm_sb3, 1e-30)),
            "norm_ratio": float(norm_npg / max(norm_sb3, 1e-30)),
            "npg_kl_per_dimension": float(metrics["kl"]) / action_size,
            "trpo_kl_per_dimension": float(model.logger.name_to_value["train/kl_divergence_loss"]),
            "norms": (float(norm_npg), float(norm_sb3))}


def main(argv):
    del argv
    torch.set_num_threads(1)
    summary = {"cosine": {}, "norm_ratio": {}}
    for task in _TASKS.value:
        for seed in map(int, _SEEDS.value):
            for label, scale in (("init", 0.01), ("unscaled_output", 1.0)):
                case = f"{task}/{seed}/{label}"
                result = compare(task, seed, scale)
                print(f"{case}: |step| NPG {result['norms'][0]:.5f}, TRPO {result['norms'][1]:.5f}; "
                      f"cosine {result['cosine']:.6f}; KL per dimension NPG "
                      f"{result['npg_kl_per_dimension']:.5f}, TRPO {result['trpo_kl_per_dimension']:.5f}",
                      flush=True)
                summary["cosine"][case] = round(result["cosine"], 6)
                summary["norm_ratio"][case] = round(result["norm_ratio"], 6)
    print(json.dumps(summary))


if __name__ == "__main__":
    app.run(main)
