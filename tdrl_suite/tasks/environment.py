"""A lean composer environment: one `mj_step` call per control step when possible.

composer.Environment updates observations after every physics substep and calls
substep hooks around each one. When no observable needs substep samples (buffer 1,
no delay, update every step, no aggregator) and no entity or task defines substep
hooks, the final observation is the same when the substeps run as one
`physics.step(n)` and each enabled observable's callable is read once at the end —
the fast path here, which skips the buffers that only such features need. Anything
else takes composer's path. Measured by `bench/env_throughput.py`.

This reads composer's private hook and updater state (pinned: dm-control < 1.1).
"""

from absl import logging
import dm_env
from dm_control import composer
import mujoco
import numpy as np


class LeanEnvironment(composer.Environment):
    """composer.Environment with a single-call physics step on the fast path."""

    def __init__(self, task, **kwargs):
        kwargs.setdefault("recompile_mjcf_every_episode", False)
        kwargs.setdefault("raise_exception_on_physics_error", False)
        super().__init__(task, **kwargs)
        self._fast_path = self._fast_path_applies()

    def _fast_path_applies(self) -> bool:
        physics = self._physics
        if not physics.legacy_step or physics.model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4:
            return False
        hooks = self._hooks
        if any(getattr(hooks, f"_{name}").entity_hooks or getattr(hooks, f"_{name}").extra_hooks
               for name in ("before_substep", "after_substep")):
            return False
        if (type(self._task).before_substep is not composer.Task.before_substep
                or type(self._task).after_substep is not composer.Task.after_substep):
            return False
        observables = self._observation_updater._observables  # pylint: disable=protected-access
        if not isinstance(observables, dict):
            return False
        return not any(item.enabled and (item.buffer_size not in (None, 1)
                                         or item.delay not in (None, 0)
                                         or item.update_interval not in (None, 1)
                                         or item.aggregator is not None)
                       for item in observables.values())

    def reset(self):
        # Observables may have been enabled or re-configured since the last episode.
        self._fast_path = self._fast_path_applies()
        timestep = super().reset()
        # The updater binds each enabled observable to the physics at reset.
        self._enabled_observables = tuple(
            self._observation_updater._enabled_structure.items())  # pylint: disable=protected-access
        self._mj_model, self._mj_data = self._physics.model.ptr, self._physics.data.ptr
        self._warning_counts = self._physics.data.warning.number
        return timestep

    def _step_physics(self) -> str | None:
        """`Physics.step(n)` without its wrappers (their cost: bench/README.md,
        'Environment throughput'): the same MuJoCo calls (dm_control's legacy step:
        kinematics stay in sync with the state) and the same divergence check.
        Returns the new warnings' names, if any."""
        before = self._warning_counts.copy()
        mujoco.mj_step2(self._mj_model, self._mj_data)
        if self._n_sub_steps > 1:
            mujoco.mj_step(self._mj_model, self._mj_data, self._n_sub_steps - 1)
        mujoco.mj_step1(self._mj_model, self._mj_data)
        new = self._warning_counts > before
        if new.any():
            return ", ".join(np.compress(new, list(mujoco.mjtWarning.__members__)))
        return None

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
        warnings = self._step_physics()
        divergent = warnings is not None
        if divergent:
            logging.warning("Physics diverged (MuJoCo warnings: %s); ending the episode.", warnings)
        self._hooks.after_step(self._physics_proxy, self._random_state)
        if divergent:
            reward, discount, terminating = 0.0, 0.0, True
        else:
            reward = self._task.get_reward(self._physics_proxy)
            discount = self._task.get_discount(self._physics_proxy)
            terminating = (self._task.should_terminate_episode(self._physics_proxy)
                           or self._physics.time() >= self._time_limit)
        observation = {name: enabled.observation_callable()
                       for name, enabled in self._enabled_observables}
        if terminating:
            self._reset_next_step = True
            return dm_env.TimeStep(dm_env.StepType.LAST, reward, discount, observation)
        return dm_env.TimeStep(dm_env.StepType.MID, reward, discount, observation)
