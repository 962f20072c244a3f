"""Where a tdrl_dapg actor's episode time goes: physics, the episode-start conditioners
(perception, pose prior, the expert plan's arm IK) and the rest (policy, observations,
reward, recording), and within MuJoCo's step, its own timers.

One worker process as the backends run it, the recipe's initial policy (no cloning, so
the absolute rate is not a trained policy's), episodes of seeds 1000, 1001, ...; the
split comes from timers wrapped around `LeanEnvironment._step_physics` and the
conditioner's `__call__`. Usage, from the repository root:

    MUJOCO_GL=egl PYTHONPATH=. python results/actor_profile/actor_split.py [TASK ...] [--episodes N]
"""

import argparse
import time

import mujoco

from tdrl_suite.agents import conditioning, npg, variable_utils, workers
from tdrl_suite.experiments import agent_setup, environments
from tdrl_suite.experiments import config as config_lib
from tdrl_suite.experiments.run_experiment import build_learner
from tdrl_suite.tasks import environment as environment_lib

TIMERS = ("mjTIMER_POS_COLLISION", "mjTIMER_CONSTRAINT", "mjTIMER_POS_PROJECT")
TOTALS = {"physics": 0.0, "conditioner": 0.0}  # Seconds, reset per task.


def timed(cls, name, key):
    """Wraps ``cls.name`` so that its calls add their wall time to ``TOTALS[key]``."""
    method = getattr(cls, name)

    def wrapper(*args, **kwargs):
        start = time.perf_counter()
        try:
            return method(*args, **kwargs)
        finally:
            TOTALS[key] += time.perf_counter() - start

    setattr(cls, name, wrapper)


def split(task: str, episodes: int) -> str:
    config = config_lib.make_config(task=task, agent="tdrl_dapg", seed=0, preset="quick",
                                    reward=None, budget={}, npg_settings={})
    setup = agent_setup.make_agent(config)
    factory = environments.make_environment_factory(config.task, config.reward, config.horizon)
    learner = build_learner(config, setup, factory, None, behaviour_clone=False)
    spec = npg.NPGBuilder(setup.npg_config).make_worker_spec(factory, setup.conditioner_factory, seed=0)
    source = variable_utils.StaticVariableSource(
        {"version": 0, "policy": learner.get_variables(["policy"])[0]})
    worker = workers.EpisodeWorker(spec, source)
    worker.run_episode(123)  # Warm-up: the first render builds GL state.
    TOTALS.update(physics=0.0, conditioner=0.0)
    start = time.perf_counter()
    for episode in range(episodes):
        worker.run_episode(1000 + episode)
    elapsed = time.perf_counter() - start
    steps = episodes * config.horizon
    physics, conditioner = TOTALS["physics"], TOTALS["conditioner"]
    rest = elapsed - physics - conditioner
    mujoco_totals = dict.fromkeys(TIMERS + ("mjTIMER_STEP",), 0.0)
    data = worker.environment.physics.data.ptr
    mujoco.set_mjcb_time(lambda: time.perf_counter() * 1e6)  # Enables MuJoCo's timers (µs).
    try:
        for episode in range(episodes):
            worker.run_episode(1000 + episode)
            for name in mujoco_totals:  # MuJoCo resets its timers at every reset.
                mujoco_totals[name] += data.timer[getattr(mujoco.mjtTimer, name)].duration
    finally:
        mujoco.set_mjcb_time(None)
    step = mujoco_totals.pop("mjTIMER_STEP")
    inside = ", ".join(f"{name[len('mjTIMER_'):].lower()} {100 * value / step:.0f} %"
                       for name, value in mujoco_totals.items())
    return (f"{task}: {steps / elapsed:.0f} steps/s in one process; of the time, physics "
            f"{100 * physics / elapsed:.0f} %, conditioners "
            f"{100 * conditioner / elapsed:.0f} % ({1e3 * conditioner / episodes:.0f} ms "
            f"an episode), the rest {100 * rest / elapsed:.0f} %; of MuJoCo's step: {inside}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("tasks", nargs="*", default=["relocate_apple", "relocate_hammer"])
    parser.add_argument("--episodes", type=int, default=20)
    args = parser.parse_args()
    timed(environment_lib.LeanEnvironment, "_step_physics", "physics")
    timed(conditioning.ConcatenatedConditioner, "__call__", "conditioner")
    for task in args.tasks:
        print(split(task, args.episodes), flush=True)


if __name__ == "__main__":
    main()
