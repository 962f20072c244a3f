"""DAPG: recorded demonstrations, behaviour cloning, and the decaying demo term."""

import dataclasses

import jax
import numpy as np
import pytest

from tdrl_suite.agents import types, variable_utils, workers
from tdrl_suite.agents.npg import (
    NPGActorFactory, NPGBuilder, NPGConfig, policy_forward, record_demonstrations, train)

from .test_learning import random_batch

FACTORY = workers.SuiteEnvironmentFactory("cartpole", "balance", time_limit=2.0)


class CartpoleExpert:
    """A PD law on pole angle, its rate and cart position (~199.8 of 200 per episode)."""

    def __init__(self, environment):
        del environment

    def reset(self, timestep):
        del timestep

    def __call__(self, timestep):
        position, velocity = timestep.observation["position"], timestep.observation["velocity"]
        return np.array([10 * position[2] + velocity[1] + position[0]])


def _one_episode(observations, actions):
    """Synthetic state-action pairs as one episode without a success metric."""
    return types.Demonstrations(observations, actions, np.array([len(actions)]), np.zeros(0, bool))


def test_recorded_demonstrations_are_in_policy_format_and_round_trip(tmp_path):
    demonstrations, trajectories = record_demonstrations(FACTORY, CartpoleExpert, [0, 1])
    assert demonstrations.observations.shape == (400, 5)
    assert demonstrations.actions.shape == (400, 1)
    np.testing.assert_array_equal(demonstrations.episode_lengths, [200, 200])
    assert demonstrations.success.shape == (0,)  # The suite's cartpole has no success metric.
    assert min(t.rewards.sum() for t in trajectories) > 195
    path = tmp_path / "demonstrations.npz"
    demonstrations.save(path)
    assert [p.name for p in tmp_path.iterdir()] == ["demonstrations.npz"]
    loaded = types.Demonstrations.load(path)
    for name in types.Demonstrations._fields:
        np.testing.assert_array_equal(getattr(loaded, name), getattr(demonstrations, name))


def test_a_file_that_is_not_demonstrations_is_refused(tmp_path):
    path = tmp_path / "other.npz"
    np.savez(path, observations=np.zeros((2, 5)), actions=np.zeros((2, 1)))
    with pytest.raises(ValueError, match=r"missing fields \['episode_lengths', 'schema_version', 'success'\]"):
        types.Demonstrations.load(path)
    demonstrations, _ = record_demonstrations(FACTORY, CartpoleExpert, [0])
    demonstrations._replace(episode_lengths=np.array([150])).save(path)
    with pytest.raises(ValueError, match="sum to 150, but it holds 200 steps"):
        types.Demonstrations.load(path)
    np.savez(path, schema_version=np.array(99), **demonstrations._asdict())
    with pytest.raises(ValueError, match="schema 99, this code reads 1"):
        types.Demonstrations.load(path)


class _RecordingFactory:
    """``FACTORY`` whose environments log the actions they execute."""

    def __init__(self):
        self.executed = []

    def __call__(self, seed):
        environment = FACTORY(seed)
        step = environment.step

        def logged_step(action):
            self.executed.append(np.array(action, np.float32).reshape(-1))
            return step(action)

        environment.step = logged_step
        return environment


def _record(seeds, action_noise):
    factory = _RecordingFactory()
    demonstrations, _ = record_demonstrations(factory, CartpoleExpert, seeds, action_noise=action_noise)
    return demonstrations, np.concatenate(factory.executed)


def _expert_labels(observations):
    # Flattened cartpole observation: position (3) then velocity (2), as CartpoleExpert reads them.
    return 10 * observations[:, 2] + observations[:, 4] + observations[:, 0]


def test_noisy_demonstrations_execute_noise_and_record_clean_expert_actions():
    clean, clean_executed = _record([0, 1], 0.0)
    np.testing.assert_allclose(clean_executed, np.clip(clean.actions[:, 0], -1, 1))
    noisy, executed = _record([0, 1], 0.3)
    labels = noisy.actions[:, 0]
    # Labels are the expert's own action in the state reached, not what was executed.
    np.testing.assert_allclose(labels, _expert_labels(noisy.observations), rtol=1e-4, atol=1e-4)
    unclipped = np.abs(labels) < 0.4  # Where label + noise rarely reaches the spec's bounds.
    residual = executed[unclipped] - labels[unclipped]
    assert unclipped.sum() > 200
    assert 0.25 < residual.std() < 0.35 and abs(residual.mean()) < 0.05, residual.std()
    # The noise drives the expert into other states than the clean run.
    assert not np.allclose(noisy.observations, clean.observations, atol=1e-3)
    again, executed_again = _record([0, 1], 0.3)
    np.testing.assert_array_equal(again.observations, noisy.observations)
    np.testing.assert_array_equal(again.actions, noisy.actions)
    np.testing.assert_array_equal(executed_again, executed)
    other, _ = _record([2, 3], 0.3)
    assert not np.allclose(other.actions, noisy.actions)
    with pytest.raises(ValueError, match="action_noise"):
        _record([0], -0.1)


def test_demonstrations_recorded_on_worker_processes_equal_in_process_ones():
    in_process, _ = record_demonstrations(FACTORY, CartpoleExpert, [0, 1, 2], action_noise=0.3)
    on_workers, _ = record_demonstrations(FACTORY, CartpoleExpert, [0, 1, 2], action_noise=0.3,
                                          backend="multiprocess", num_workers=2)
    for name in types.Demonstrations._fields:
        np.testing.assert_array_equal(getattr(on_workers, name), getattr(in_process, name))


def _deterministic_return(learner, seeds):
    source = variable_utils.StaticVariableSource(
        {"policy": learner.get_variables(["policy"])[0], "version": 0}
    )
    worker = workers.EpisodeWorker(workers.WorkerSpec(FACTORY, NPGActorFactory(True)), source)
    return np.mean([worker.run_episode(seed).rewards.sum() for seed in seeds])


def test_behaviour_cloning_then_dapg_with_decaying_demo_weight():
    demonstrations, _ = record_demonstrations(FACTORY, CartpoleExpert, range(100, 105))
    config = NPGConfig(num_trajectories=10, max_episode_steps=200, bc_epochs=0)
    builder = NPGBuilder(config)
    learner = builder.make_learner(builder.make_networks(5, 1), 0, demonstrations)
    metrics = learner.behaviour_clone(demonstrations, epochs=50, batch_size=32, learning_rate=1e-3)
    assert metrics["bc_loss_after"] < 0.05 * metrics["bc_loss_before"], metrics
    # Measured: random actions 119 +- 16 per episode; the cloned mean policy 199.9.
    assert _deterministic_return(learner, [7, 8, 9]) > 190
    learner, history = train(
        FACTORY, config, num_iterations=2, seed=0, demonstrations=demonstrations
    )
    np.testing.assert_allclose([m["demo_weight"] for m in history], [0.1, 0.095])
    with pytest.raises(ValueError, match="initialises a policy"):
        learner.behaviour_clone(demonstrations, epochs=1, batch_size=32, learning_rate=1e-3)


def test_a_learner_built_to_be_restored_skips_the_clone_that_a_fresh_one_gets():
    observations = np.random.default_rng(0).normal(size=(64, 4)).astype(np.float32)
    demonstrations = _one_episode(observations, np.tanh(observations[:, :2]) * 0.5)
    builder = NPGBuilder(NPGConfig(max_episode_steps=20, bc_epochs=2, bc_batch_size=32))
    networks = builder.make_networks(4, 2)

    def policy(**kwargs):
        learner = builder.make_learner(networks, 0, **kwargs)
        return jax.tree.leaves(learner.get_variables(["policy"])[0])

    untrained = policy()
    for restored, leaf in zip(policy(demonstrations=demonstrations, behaviour_clone=False), untrained):
        np.testing.assert_array_equal(restored, leaf)
    cloned = policy(demonstrations=demonstrations)
    assert any(not np.array_equal(a, b) for a, b in zip(cloned, untrained))


def test_demo_term_pulls_policy_towards_demonstrations():
    rng = np.random.default_rng(0)
    observations = rng.normal(size=(256, 4)).astype(np.float32)
    demonstrations = _one_episode(observations, np.tanh(observations[:, :2]) * 0.5)
    batch = random_batch(None, np.random.default_rng(1))
    likelihoods = []
    for weight in (0.0, 1.0):
        learner = NPGBuilder(
            NPGConfig(max_episode_steps=20, demo_weight_initial=weight, bc_epochs=0)
        )
        learner = learner.make_learner(learner.make_networks(4, 2), 0, demonstrations)
        learner.step(batch)
        mean, _ = policy_forward(
            jax.tree.map(np.asarray, learner.get_variables(["policy"])[0]), observations
        )
        likelihoods.append(-np.mean((mean - demonstrations.actions) ** 2))
    # Measured: -0.143 without the demo term, -0.058 with it.
    assert likelihoods[1] > likelihoods[0] + 0.03, likelihoods


def test_cloning_standardises_inputs_with_a_floor_and_cosine_decay_fits_closer():
    rng = np.random.default_rng(0)
    observations = rng.normal(size=(2048, 4)).astype(np.float32)
    observations[:, 3] = 0.5 + 1e-3 * observations[:, 3]  # A feature the expert barely moves.
    noise = 0.3 * rng.normal(size=(2048, 2)).astype(np.float32)  # Keeps minibatch gradients noisy.
    demonstrations = _one_episode(observations, np.tanh(observations[:, :2]) + noise)
    builder = NPGBuilder(NPGConfig(max_episode_steps=20, bc_epochs=0))
    networks = builder.make_networks(4, 2)
    losses = {}
    for decay in (False, True):
        learner = builder.make_learner(networks, 0)
        losses[decay] = learner.behaviour_clone(
            demonstrations, epochs=20, batch_size=32, learning_rate=1e-2,
            input_std_floor=0.1, cosine_decay=decay)["bc_loss_after"]
    params = learner.get_variables(["policy"])[0]["params"]
    np.testing.assert_allclose(params["input_std"][:3], observations[:, :3].std(axis=0), rtol=1e-4)
    assert params["input_std"][3] == pytest.approx(0.1)
    # The same minibatches: the annealed rate settles below the constant rate's minibatch
    # noise (measured 0.175 against 0.181; the labels' own noise is about 0.18).
    assert losses[True] < losses[False] - 0.003, losses
    with pytest.raises(ValueError, match="std_floor must be positive"):
        learner = builder.make_learner(networks, 0)
        learner.behaviour_clone(demonstrations, epochs=1, batch_size=32, learning_rate=1e-3,
                                input_std_floor=0.0)


def test_demonstrations_must_match_policy_sizes():
    bad = _one_episode(np.zeros((64, 4), np.float32), np.zeros((64, 1), np.float32))
    with pytest.raises(ValueError, match="sizes"):
        train(FACTORY, NPGConfig(num_trajectories=1, max_episode_steps=200), num_iterations=1,
              demonstrations=bad)


def test_cloning_a_few_scripted_demonstrations_beats_the_untrained_policy_on_relocate():
    """20 DART demonstrations of the scripted expert, cloned with the recipe's settings
    (standardised inputs, 30 cosine-decayed epochs; a 64-64 policy), against the same network untrained, on 10 held-out
    episodes of relocate_apple: the clone lifts the apple towards the target."""
    from tdrl_suite.agents.npg import DART_DAPG
    from tdrl_suite.expert import demos

    factory = workers.TaskEnvironmentFactory("relocate_apple")  # 200 steps, dense reward.
    demonstrations, trajectories = record_demonstrations(
        factory, demos.ScriptedPolicy, range(100, 120), action_noise=0.02)
    assert np.mean([t.extras["success"] for t in trajectories]) >= 0.8
    # The recipe's 256-256 policy needs more demonstrations than this test can record.
    config = dataclasses.replace(DART_DAPG, num_trajectories=1, max_episode_steps=200,
                                 policy_hidden_sizes=(64, 64))
    builder = NPGBuilder(config)
    networks = builder.make_networks(demonstrations.observations.shape[1], 30)
    untrained = builder.make_learner(networks, 0)
    cloned = builder.make_learner(networks, 0, demonstrations)
    returns = {}
    for name, learner in (("untrained", untrained), ("cloned", cloned)):
        spec = workers.WorkerSpec(factory, NPGActorFactory(deterministic=True))
        worker = workers.EpisodeWorker(spec, variable_utils.StaticVariableSource(
            {"policy": learner.get_variables(["policy"])[0], "version": 0}))
        returns[name] = np.array([worker.run_episode(seed).rewards.sum() for seed in range(500, 510)])
    # Measured: untrained -7.5 ... -1.8; cloned median 49, eight of ten above the
    # untrained policy's best, three of them (326-565) near success.
    assert np.sum(returns["cloned"] > returns["untrained"].max()) >= 7, returns
    assert np.median(returns["cloned"]) > returns["untrained"].max() + 10, returns

