"""Experiment: sb3-contrib's own TRPO learner on rollouts gathered by this repository's loop.

The reverse of the session-15/21 "closest copy" (TRPO's learner re-built in this code): here
sb3's ``TRPO.train()`` (critic, GAE, advantage normalisation, CG, line search) is untouched
and only ``collect_rollouts`` is replaced.  Each 2,048-step rollout (TRPO's default layout,
running across episode ends, time limits bootstrapped as sb3 does) comes from
``environments.make_environment_factory('dmc:<task>', None, 1000)``'s environment, reseeded
per episode from ``episode_seeds(seed, episode, 1)`` as session 16's ``npg_rollout.py`` does,
with observations flattened by ``flattening.flatten_observation`` (float32, keys sorted) and
the Gaussian noise drawn as ``NPGActor`` draws it (``default_rng([episode seed, 1])``,
float32 standard normals, the unclipped sample recorded, the clipped one executed).
Evaluation and everything else are ``bench/trpo_reference.py``'s, so the result pairs with
TRPO's defaults on the same seed.

    PYTHONPATH=. .venv-bench/bin/python \
        results/bench_learning/diagnostics/session24_reverse_hybrid/reverse_hybrid.py \
        --task=cheetah-run --seed=0 --out=/tmp/hybrid/cheetah-run_0.json
"""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "../../../../bench"))
import trpo_reference as ref  # noqa: E402  (sets MUJOCO_GL before dm_control loads)

import numpy as np  # noqa: E402
import torch  # noqa: E402
from absl import app, flags  # noqa: E402
from sb3_contrib import TRPO  # noqa: E402

from tdrl_suite.agents import episode_seeds, flattening, reseed_environment  # noqa: E402
from tdrl_suite.experiments import environments  # noqa: E402

HORIZON = 1000


class OurCollectionTRPO(TRPO):
    """TRPO whose rollouts come from this repository's environment, seeds and noise."""

    def setup_our_collection(self, task: str, seed: int):
        self._our_env = environments.make_environment_factory("dmc:" + task, None, HORIZON)(seed)
        self._our_seed, self._our_episode = seed, 0
        self._our_new_episode()

    def _our_new_episode(self):
        episode_seed = int(episode_seeds(self._our_seed, self._our_episode, 1)[0])
        self._our_episode += 1
        if not reseed_environment(self._our_env, episode_seed):
            raise RuntimeError("the suite environment could not be reseeded")
        self._our_rng = np.random.default_rng([episode_seed, 1])
        self._our_timestep = self._our_env.reset()
        self._our_episode_start = True

    def _tensor(self, observation):
        return torch.as_tensor(observation[None], dtype=torch.float32)

    def collect_rollouts(self, env, callback, rollout_buffer, n_rollout_steps):
        del env
        self.policy.set_training_mode(False)
        rollout_buffer.reset()
        callback.on_rollout_start()
        low, high = self.action_space.low, self.action_space.high
        for _ in range(n_rollout_steps):
            observation = flattening.flatten_observation(self._our_timestep.observation)
            obs_tensor = self._tensor(observation)
            with torch.no_grad():
                distribution = self.policy.get_distribution(obs_tensor)
                mean = distribution.distribution.mean.numpy()[0]
                std = distribution.distribution.stddev.numpy()[0]
                sample = mean + std * self._our_rng.standard_normal(mean.shape, np.float32)
                log_prob = distribution.log_prob(torch.as_tensor(sample[None]))
                value = self.policy.predict_values(obs_tensor)
            self._our_timestep = self._our_env.step(np.minimum(np.maximum(sample, low), high))
            self.num_timesteps += 1
            callback.update_locals(locals())
            if not callback.on_step():
                return False
            reward = float(self._our_timestep.reward)
            done = self._our_timestep.last()
            if done and self._our_timestep.discount > 0:  # time limit: bootstrap as sb3 does
                terminal = self._tensor(flattening.flatten_observation(self._our_timestep.observation))
                with torch.no_grad():
                    reward += self.gamma * float(self.policy.predict_values(terminal)[0, 0])
            rollout_buffer.add(observation[None], sample[None], np.array([reward]),
                               np.array([self._our_episode_start]), value, log_prob)
            self._our_episode_start = False
            if done:
                self._our_new_episode()
        with torch.no_grad():
            last_values = self.policy.predict_values(
                self._tensor(flattening.flatten_observation(self._our_timestep.observation)))
        rollout_buffer.compute_returns_and_advantage(
            last_values=last_values, dones=np.array([self._our_episode_start]))
        callback.update_locals(locals())
        callback.on_rollout_end()
        return True


def main(argv):
    del argv
    ref.train(OurCollectionTRPO,
              prepare=lambda model: model.setup_our_collection(ref._TASK.value, ref._SEED.value),
              extra={"collection": "tdrl_suite (reverse hybrid)"})


if __name__ == "__main__":
    flags.mark_flags_as_required(["task", "out"])
    app.run(main)
