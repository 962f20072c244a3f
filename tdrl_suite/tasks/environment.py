"""A lean composer environment: one `mj_step` call per control step when possible.

composer.Environment updates observations after every physics substep and calls
substep hooks around each one. When no observable needs substep samples (buffer 1,
no delay, update every step) and no entity or task defines substep hooks, the final
observation is the same when the substeps run as one `physics.step(n)` and
observations update once — the fast path here. Anything else takes composer's path.
"""

from absl import logging
import dm_env
from dm_control import composer
from dm_control.rl import control


class LeanEnvironment(composer.Environment):
    """composer.Environment with a single-call physics step on the fast path."""

    def __init__(self, task, **kwargs):
        kwargs.setdefault("recompile_mjcf_every_episode", False)
        kwargs.setdefault("raise_exception_on_physics_error", False)
        super().__init__(task, **kwargs)
        self._fast_path = self._fast_path_applies()

    def _fast_path_applies(self) -> bool:
        hooks = self._hooks
        if any(getattr(hooks, f"_{name}").entity_hooks or getattr(hooks, f"_{name}").extra_hooks
               for name in ("before_substep", "after_substep")):
            return False
        if (type(self._task).before_substep is not composer.Task.before_substep
                or type(self._task).after_substep is not composer.Task.after_substep):
            return False
        observables = self._observation_updater._observables  # pylint: disable=protected-access
        groups = observables if isinstance(observables, (list, tuple)) else [observables]
        for group in groups:
            for item in group.values():
                if item.enabled and (item.buffer_size not in (None, 1)
                                     or item.delay not in (None, 0)
                                     or item.update_interval not in (None, 1)
                                     or item.aggregator is not None):
                    return False
        return True

    def reset(self):
        # Observables may have been enabled or re-configured since the last episode.
        self._fast_path = self._fast_path_applies()
        return super().reset()

    def add_extra_hook(self, hook_name, hook_callable):
        super().add_extra_hook(hook_name, hook_callable)
        self._fast_path = self._fast_path_applies()

    def step(self, action):
        if not self._fast_path:
            return super().step(action)
        if self._reset_next_step:
            self._reset_next_step = False
            return self.reset()
        self._hooks.before_step(self._physics_proxy, action, self._random_state)
        self._observation_updater.prepare_for_next_control_step()
        try:
            self._physics.step(self._n_sub_steps)
            divergent = False
        except control.PhysicsError as error:
            logging.warning("Physics diverged, ending the episode: %s", error)
            divergent = True
        self._hooks.after_step(self._physics_proxy, self._random_state)
        self._observation_updater.update()
        if divergent:
            reward, discount, terminating = 0.0, 0.0, True
        else:
            reward = self._task.get_reward(self._physics_proxy)
            discount = self._task.get_discount(self._physics_proxy)
            terminating = (self._task.should_terminate_episode(self._physics_proxy)
                           or self._physics.time() >= self._time_limit)
        observation = self._observation_updater.get_observation()
        if terminating:
            self._reset_next_step = True
            return dm_env.TimeStep(dm_env.StepType.LAST, reward, discount, observation)
        return dm_env.TimeStep(dm_env.StepType.MID, reward, discount, observation)
