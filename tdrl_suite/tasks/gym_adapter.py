"""Gymnasium adapter: any of our dm_env tasks as a `gymnasium.Env` with flat observations."""

import gymnasium
import numpy as np
from gymnasium import spaces

from tdrl_suite.tasks import arena


def _flat_size(spec) -> int:
    return int(np.prod(spec.shape, dtype=int))


class GymnasiumRelocate(gymnasium.Env):
    """Wraps a composer Relocate environment.

    Observations are the task's enabled non-image observables concatenated in
    sorted-name order (`observation_names` lists them); `info` carries
    `goal_achieved` and, at the end of an episode, `success`.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100}

    def __init__(self, env, render_mode=None, render_size=(240, 320)):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self._env = env
        self.render_mode = render_mode
        self._render_size = render_size
        spec = env.observation_spec()
        self.observation_names = tuple(sorted(k for k, v in spec.items() if len(v.shape) <= 1))
        size = sum(_flat_size(spec[k]) for k in self.observation_names)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float64)
        action_spec = env.action_spec()
        self.action_space = spaces.Box(action_spec.minimum.astype(np.float32),
                                       action_spec.maximum.astype(np.float32), dtype=np.float32)

    @property
    def unwrapped_dm_env(self):
        return self._env

    def _flatten(self, observation):
        return np.concatenate([np.ravel(observation[k]) for k in self.observation_names]).astype(np.float64)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is not None:
            self._env.random_state.seed(seed)
        timestep = self._env.reset()
        return self._flatten(timestep.observation), {"goal_achieved": False}

    def step(self, action):
        timestep = self._env.step(np.asarray(action, dtype=np.float64))
        task, physics = self._env.task, self._env.physics
        info = {"goal_achieved": task.goal_achieved(physics)}
        terminated = timestep.last() and timestep.discount == 0.0
        truncated = timestep.last() and not terminated
        if timestep.last():
            info["success"] = task.episode_success()
        return self._flatten(timestep.observation), float(timestep.reward), terminated, truncated, info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from dm_control.mujoco import wrapper  # noqa: PLC0415
        scene_option = wrapper.core.MjvOption()
        scene_option.sitegroup[arena.TARGET_SITE_GROUP] = 1
        height, width = self._render_size
        return self._env.physics.render(height, width, camera_id=arena.SIDE_CAMERA,
                                        scene_option=scene_option)

    def close(self):
        self._env.close()


def as_gymnasium(env, render_mode=None) -> GymnasiumRelocate:
    """`env` (from `tdrl_suite.tasks.load`) as a Gymnasium environment."""
    return GymnasiumRelocate(env, render_mode=render_mode)
