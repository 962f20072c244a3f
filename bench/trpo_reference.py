"""The reference learner of ``bench.learning``: sb3-contrib's TRPO on a dm_control suite task.

    .venv-bench/bin/python bench/trpo_reference.py --task=cartpole-swingup --seed=0 \
        --env_steps=300000 --eval_every=30000 --eval_episodes=10 --out=trpo.json

Runs in its own environment (``bench/README.md`` has the install command); neither the
package nor the tests import it. TRPO keeps sb3-contrib's defaults but for a 64-64 tanh
policy and value net, NPG's default size. It trains on ``suite.load(domain, task,
task_kwargs={"random": seed})`` with the suite's own time limit, evaluates the
deterministic policy on ``--eval_episodes`` fixed episodes of a separately seeded copy at
the first rollout boundary past every ``--eval_every`` steps and at the end, and writes
``{"curve": [[env_steps, mean_return], ...], "final_return", "env_steps", "train_stats", ...}``;
``train_stats`` holds each update's sb3 training statistics (KL, line-search success, policy
std, explained variance), to set beside NPG's ``metrics.csv``.
"""

import functools
import json
import os
import time

# Nothing here renders, so no OpenGL at all, even when the caller (bench.learning, through
# tdrl_suite) exported MUJOCO_GL=egl: Mesa's EGL loads its own LLVM, and torch's triton,
# loaded after it, segfaulted.
os.environ["MUJOCO_GL"] = "disable"

import gymnasium  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from absl import app, flags  # noqa: E402
from dm_control import suite  # noqa: E402
from sb3_contrib import TRPO  # noqa: E402
from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402

_TASK = flags.DEFINE_string("task", None, "dm_control suite task as <domain>-<task>.")
_SEED = flags.DEFINE_integer("seed", 0, "Seeds TRPO and the training environment.")
_ENV_STEPS = flags.DEFINE_integer(
    "env_steps", 300_000, "Budget in environment steps; TRPO runs the whole rollouts that fit.")
_EVAL_EVERY = flags.DEFINE_integer("eval_every", 30_000, "Evaluate every this many environment steps.")
_EVAL_EPISODES = flags.DEFINE_integer("eval_episodes", 10, "Episodes per evaluation.")
_TRPO_KWARGS = flags.DEFINE_string(
    "trpo_kwargs", "{}", "JSON object of TRPO constructor arguments over sb3-contrib's defaults.")
_OUT = flags.DEFINE_string("out", None, "Where to write the JSON curve.")

NET_ARCH = dict(pi=[64, 64], vf=[64, 64])
EVALUATION_STREAM = 1  # Evaluation episodes come from SeedSequence([seed, 1]), training from seed.


class SuiteEnv(gymnasium.Env):
    """A dm_control suite task with its observations concatenated and its action spec's bounds."""

    def __init__(self, domain: str, task: str, seed: int):
        self._env = suite.load(domain, task, task_kwargs={"random": seed})
        size = sum(int(np.prod(spec.shape)) for spec in self._env.observation_spec().values())
        self.observation_space = gymnasium.spaces.Box(-np.inf, np.inf, (size,), np.float64)
        action_spec = self._env.action_spec()
        self.action_space = gymnasium.spaces.Box(
            action_spec.minimum.astype(np.float32), action_spec.maximum.astype(np.float32))

    @staticmethod
    def _flatten(observation) -> np.ndarray:
        return np.concatenate([np.ravel(value) for value in observation.values()]).astype(np.float64)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is not None:
            self._env.task.random.seed(seed)
        return self._flatten(self._env.reset().observation), {}

    def step(self, action):
        timestep = self._env.step(action)
        terminated = timestep.last() and timestep.discount == 0.0
        truncated = timestep.last() and not terminated
        return self._flatten(timestep.observation), float(timestep.reward), terminated, truncated, {}


def evaluate(model, domain: str, task: str, seed: int, episodes: int) -> float:
    """Mean return of the deterministic policy over the same ``episodes`` episodes every call."""
    evaluation_seed = int(np.random.SeedSequence([seed, EVALUATION_STREAM]).generate_state(1)[0])
    env = SuiteEnv(domain, task, evaluation_seed)
    returns = []
    for _ in range(episodes):
        observation, _ = env.reset()
        total, done = 0.0, False
        while not done:
            action, _ = model.predict(observation, deterministic=True)
            observation, reward, terminated, truncated, _ = env.step(action)
            total, done = total + reward, terminated or truncated
        returns.append(total)
    return float(np.mean(returns))


class PeriodicEvaluation(BaseCallback):
    """Evaluates before the first rollout that starts at or past each ``every`` steps."""

    def __init__(self, every: int, evaluate_fn):
        super().__init__()
        self._every, self._evaluate, self._next = every, evaluate_fn, every
        self.curve = []

    def _on_rollout_start(self):
        if self.num_timesteps >= self._next:
            self.curve.append([self.num_timesteps, self._evaluate(self.model)])
            self._next = (self.num_timesteps // self._every + 1) * self._every

    def _on_step(self) -> bool:
        return True


class TrainStats(BaseCallback):
    """Keeps what each ``TRPO.train`` logged, read at the next rollout's start (before the dump)."""

    KEYS = ("kl_divergence_loss", "is_line_search_success", "std", "explained_variance", "value_loss")

    def __init__(self):
        super().__init__()
        self.stats = {key: [] for key in self.KEYS}

    def _on_rollout_start(self):
        logged = self.model.logger.name_to_value
        if "train/kl_divergence_loss" in logged:
            for key in self.KEYS:
                self.stats[key].append(float(logged[f"train/{key}"]))

    def _on_step(self) -> bool:
        return True


def settings() -> dict:
    """The flags that decide the result, as ``bench.learning`` checks a finished run against them."""
    return {"env_steps": _ENV_STEPS.value, "eval_every": _EVAL_EVERY.value,
            "eval_episodes": _EVAL_EPISODES.value, "trpo_kwargs": json.loads(_TRPO_KWARGS.value)}


def train(model_class=TRPO, prepare=None, extra=None) -> dict:
    """Trains ``model_class`` (TRPO or a subclass) as the flags say and writes the JSON result.

    ``prepare(model)`` runs before training; ``extra`` is merged into the result.
    """
    domain, task = _TASK.value.split("-", 1)
    torch.set_num_threads(1)  # 64-64 nets; bench.learning runs two trainings on a 2-core machine.
    kwargs = dict(policy_kwargs=dict(net_arch=NET_ARCH), **json.loads(_TRPO_KWARGS.value))
    model = model_class("MlpPolicy", SuiteEnv(domain, task, _SEED.value), seed=_SEED.value,
                        device="cpu", **kwargs)
    if prepare is not None:
        prepare(model)
    budget = _ENV_STEPS.value // model.n_steps * model.n_steps  # learn() would finish a started rollout.
    if budget < model.n_steps:
        raise app.UsageError(f"--env_steps={_ENV_STEPS.value} is less than one rollout ({model.n_steps})")
    run_evaluation = functools.partial(
        evaluate, domain=domain, task=task, seed=_SEED.value, episodes=_EVAL_EPISODES.value)
    callback = PeriodicEvaluation(_EVAL_EVERY.value, run_evaluation)
    train_stats = TrainStats()
    start = time.perf_counter()
    model.learn(total_timesteps=budget, callback=[callback, train_stats])
    if not callback.curve or callback.curve[-1][0] != model.num_timesteps:
        callback.curve.append([model.num_timesteps, run_evaluation(model)])
    result = {"task": _TASK.value, "seed": _SEED.value, "settings": settings(),
              "env_steps": model.num_timesteps, "curve": callback.curve,
              "final_return": callback.curve[-1][1], "trpo_kwargs": kwargs,
              "train_stats": train_stats.stats, "wall_seconds": time.perf_counter() - start,
              **(extra or {})}
    with open(_OUT.value + ".tmp", "w") as f:
        json.dump(result, f, indent=2)
    os.replace(_OUT.value + ".tmp", _OUT.value)
    print(json.dumps({"final_return": result["final_return"], "env_steps": result["env_steps"]}))
    return result


def main(argv):
    del argv
    train()


if __name__ == "__main__":
    # Required here, not at definition: bench/step_reference.py imports SuiteEnv.
    flags.mark_flags_as_required(["task", "out"])
    app.run(main)
