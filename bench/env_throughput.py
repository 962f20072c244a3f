"""Control steps/s of each Relocate env against raw `mujoco.mj_step` on its model.

    python -m bench.env_throughput [--steps=2000] [--repeats=3] [--integrator=euler]

For each task: the composer environment (random actions, resets included), raw
`mj_step(model, data, 5)` on the same compiled model with the same actions and a
reset every episode, and their ratio. Gymnasium-Robotics' AdroitHandRelocate-v1 is
measured the same way against its own model. Timing blocks alternate between the
two sides, and the ratio printed is the median of the per-pair ratios, so other load
on the machine hurts both sides alike.
"""

import time

from absl import app, flags
import mujoco
import numpy as np

from tdrl_suite import tasks

_STEPS = flags.DEFINE_integer("steps", 400, "Control steps per timing block.")
_REPEATS = flags.DEFINE_integer("repeats", 10, "Pairs of interleaved blocks.")
_TASKS = flags.DEFINE_list("tasks", list(tasks.ALL_TASKS), "Tasks to measure.")
_INTEGRATOR = flags.DEFINE_enum("integrator", None, ["euler", "implicitfast", "implicit"],
                                "Override the tasks' integrator on both sides (default: theirs).")
INTEGRATORS = {"euler": mujoco.mjtIntegrator.mjINT_EULER,
               "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
               "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT}


def _time_env(env, actions):
    env.reset()
    start = time.perf_counter()
    for action in actions:
        if env.step(action).last():
            env.reset()
    return time.perf_counter() - start


def _time_raw(model, controls, n_substeps, horizon, initial_qpos=None):
    """Raw stepping, reset every `horizon` steps to `initial_qpos` (default qpos0)."""
    data = mujoco.MjData(model)
    start = time.perf_counter()
    for index, control in enumerate(controls):
        if index % horizon == 0:
            mujoco.mj_resetData(model, data)
            if initial_qpos is not None:
                data.qpos[:] = initial_qpos
            mujoco.mj_forward(model, data)
        data.ctrl[:] = control
        mujoco.mj_step(model, data, n_substeps)
    return time.perf_counter() - start


def _time_gymnasium(env, actions):
    env.reset(seed=0)
    start = time.perf_counter()
    for index, action in enumerate(actions):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated or (index + 1) % 200 == 0:
            env.reset()
    return time.perf_counter() - start


def _paired(measured, baseline, repeats):
    """Median times of both sides and the median per-pair ratio baseline/measured."""
    pairs = np.array([(measured(), baseline()) for _ in range(repeats)])
    return np.median(pairs[:, 0]), np.median(pairs[:, 1]), np.median(pairs[:, 1] / pairs[:, 0])


def main(argv):
    del argv
    steps, repeats = _STEPS.value, _REPEATS.value
    rng = np.random.default_rng(0)
    print(f"{'env':28s} {'env steps/s':>12s} {'raw steps/s':>12s} {'ratio':>6s}")
    ratios = []
    for name in _TASKS.value:
        env = tasks.load(name, seed=0)
        env.reset()
        if _INTEGRATOR.value is not None:  # After the first reset, which compiles the model.
            env.physics.model.opt.integrator = INTEGRATORS[_INTEGRATOR.value]
        initial_qpos = env.physics.data.qpos.copy()  # Object on the table, not in it.
        actions = rng.uniform(-1, 1, (steps, 30))
        controls = np.array([env.task.action_to_control(a) for a in actions])
        n_substeps = int(round(env.control_timestep() / env.physics.timestep()))
        env_time, raw_time, ratio = _paired(
            lambda: _time_env(env, actions),
            lambda: _time_raw(env.physics.model.ptr, controls, n_substeps, env.task.horizon,
                              initial_qpos),
            repeats)
        ratios.append(ratio)
        print(f"{name:28s} {steps / env_time:12.0f} {steps / raw_time:12.0f} {ratios[-1]:6.2f}")
    print(f"{'mean ratio over tasks':28s} {'':12s} {'':12s} {np.mean(ratios):6.2f}")

    import gymnasium  # noqa: PLC0415  (imported late: it registers environments)
    import gymnasium_robotics  # noqa: F401,PLC0415
    gym_env = gymnasium.make("AdroitHandRelocate-v1")
    model, frame_skip = gym_env.unwrapped.model, gym_env.unwrapped.frame_skip
    actions = rng.uniform(-1, 1, (steps, 30)).astype(np.float32)
    low, high = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    controls = (low + high) / 2 + actions * (high - low) / 2
    gym_time, raw_time, ratio = _paired(
        lambda: _time_gymnasium(gym_env, actions),
        lambda: _time_raw(model, controls, frame_skip, 200, gym_env.unwrapped.init_qpos),
        repeats)
    print(f"{'AdroitHandRelocate-v1':28s} {steps / gym_time:12.0f} {steps / raw_time:12.0f} "
          f"{ratio:6.2f}")


if __name__ == "__main__":
    app.run(main)
