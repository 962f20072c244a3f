"""Divergence battery: every Relocate task under the actions that RL and the expert emit.

    python -m bench.stability [--episodes=1000] [--workers=2] [--integrator=euler]

Per task, ``--episodes`` episodes of each action pattern:
  uniform    actions ~ U(-1, 1) every step;
  bang_bang  every action +-1 at random every step;
  hold_20    a uniform action held for 20 steps;
  squeeze    the scripted expert, every finger actuator at the top of its range
             (flexion limits) from its close phase on: the fingers close as hard as
             they can onto the object they grasp, then carry it.
An episode diverges when MuJoCo raises a warning (the environment then ends it). For
each pattern the script prints the count, the earliest step at which one happened, and
for that episode the step at which the object's speed ran away (past ``RUNAWAY``) with
the state just before it (replayed from the saved states): the fastest joint and the
deepest contacts.
The last line is one JSON object:
``{"divergent_episodes": {task: {pattern: count}}, "episodes_per_pattern": N}``.
``--integrator`` overrides the tasks' own integrator (to measure another one).
``--spin`` instead measures the mechanism: each object alone in zero gravity, given an
angular velocity and left for 4 s, under each integrator (the largest speed reached).
"""

import json
import multiprocessing
import sys
import time

from absl import app, flags, logging
import mujoco
import numpy as np

from tdrl_suite import tasks

PATTERNS = ("uniform", "bang_bang", "hold_20", "squeeze")
INTEGRATORS = {"euler": mujoco.mjtIntegrator.mjINT_EULER,
               "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
               "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}
HOLD_STEPS = 20
CHUNK = 50  # Episodes per job; each job loads its own environment.
RUNAWAY = (5.0, 50.0)  # Object speeds (m/s, rad/s) that no grasp or push produces.

_EPISODES = flags.DEFINE_integer("episodes", 1000, "Episodes per task and pattern.")
_WORKERS = flags.DEFINE_integer("workers", multiprocessing.cpu_count(), "Worker processes.")
_TASKS = flags.DEFINE_list("tasks", list(tasks.ALL_TASKS), "Tasks to test.")
_PATTERNS = flags.DEFINE_list("patterns", list(PATTERNS), "Action patterns to test.")
_INTEGRATOR = flags.DEFINE_enum(
    "integrator", None, list(INTEGRATORS), "Override the tasks' integrator (default: theirs).")
_SEED = flags.DEFINE_integer("seed", 0, "Seeds every environment and action stream.")
_SPIN = flags.DEFINE_boolean("spin", False, "Measure free spinning objects instead (see above).")
SPIN_SPEEDS = (20.0, 50.0, 100.0, 200.0)  # rad/s
SPIN_STEPS = 2000  # Physics steps: 4 s.


def spin_report(task_name: str) -> str:
    """The highest angular speed a free object reaches from each of ``SPIN_SPEEDS``, per integrator."""
    env = tasks.load(task_name, seed=0)
    env.reset()
    model = env.physics.model.ptr
    free = int(env.physics.bind(env.task.prop.joint).dofadr)
    position = int(env.physics.bind(env.task.prop.joint).qposadr)
    axis = np.random.default_rng(0).normal(size=3)
    model.opt.gravity[:] = 0.0
    lines = []
    for integrator, value in INTEGRATORS.items():
        model.opt.integrator = value
        reached = []
        for speed in SPIN_SPEEDS:
            data = mujoco.MjData(model)
            data.qpos[position:position + 3] = (0.0, 0.0, 5.0)  # Far from every other geom.
            data.qvel[free + 3:free + 6] = speed * axis / np.linalg.norm(axis)
            peak = speed
            for _ in range(SPIN_STEPS):
                mujoco.mj_step(model, data)
                if any(data.warning[i].number for i in range(len(data.warning))):
                    peak = np.inf
                    break
                peak = max(peak, np.linalg.norm(data.qvel[free + 3:free + 6]))
            reached.append(f"{speed:.0f} -> {peak:.0f}")
        lines.append(f"  {integrator:12s} " + ", ".join(reached))
    return task_name + " (rad/s, start -> highest; inf: diverged)\n" + "\n".join(lines)


class _Squeeze:
    """The scripted expert with the fingers driven to their limits once it closes them."""

    def __init__(self, env):
        from tdrl_suite.expert import demos  # The expert is needed by this pattern only.

        self._expert = demos.ScriptedPolicy(env)
        self._fingers = slice(len(tasks.joints.ARM_JOINTS) + len(tasks.joints.WRIST_JOINTS), None)

    def reset(self, timestep):
        self._expert.reset(timestep)

    def __call__(self, timestep):
        action = self._expert(timestep)
        if self._expert.phase in ("close", "carry"):
            action[self._fingers] = 1.0
        return action


def _describe(env, states, step) -> str:
    """Where the episode that diverged at control step ``step`` went wrong.

    ``states[t]`` is the integration state before step t. The report gives the
    object's speeds at the divergence, the first step at which they ran away (past
    ``RUNAWAY``) and the contacts and fastest joint in the state just before it.
    """
    model = env.physics.model.ptr
    free = int(env.physics.bind(env.task.prop.joint).dofadr)
    qvel = 1 + model.nq  # mjSTATE_INTEGRATION: time, qpos, qvel, ...
    linear = np.linalg.norm(states[:step + 1, qvel + free:qvel + free + 3], axis=1)
    angular = np.linalg.norm(states[:step + 1, qvel + free + 3:qvel + free + 6], axis=1)
    runaway = np.flatnonzero((linear > RUNAWAY[0]) | (angular > RUNAWAY[1]))
    text = f"object |v| {linear[-1]:.3g} m/s, |w| {angular[-1]:.3g} rad/s before the last step"
    if not runaway.size:
        return text + "; no runaway before it"
    onset = int(runaway[0])
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, states[max(onset - 1, 0)], mujoco.mjtState.mjSTATE_INTEGRATION)
    mujoco.mj_forward(model, data)
    geom = lambda i: mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i)  # noqa: E731
    contacts = sorted(data.contact[:data.ncon], key=lambda c: c.dist)[:3]
    fastest = int(np.abs(data.qvel).argmax())
    joint = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, int(model.dof_jntid[fastest]))
    return (text + f"; runaway from step {onset} (|v| {linear[onset]:.2f}, |w| {angular[onset]:.1f}); "
            f"before it: fastest dof of {joint} {data.qvel[fastest]:.3g}, {data.ncon} contacts, "
            "deepest " + (", ".join(f"{geom(c.geom1)}|{geom(c.geom2)} {c.dist * 1000:.1f} mm"
                                    for c in contacts) or "none"))


def run_chunk(job):
    """(task, pattern, first episode, count, seed, integrator) -> (task, pattern, [divergences])."""
    task_name, pattern, first, count, seed, integrator = job
    logging.set_verbosity(logging.ERROR)  # The environment logs every divergence.
    stream = np.random.SeedSequence([seed, tasks.ALL_TASKS.index(task_name), PATTERNS.index(pattern), first])
    env_seed, action_seed = stream.generate_state(2)
    env = tasks.load(task_name, seed=int(env_seed))
    rng = np.random.default_rng(action_seed)
    shape = env.action_spec().shape
    squeeze = _Squeeze(env) if pattern == "squeeze" else None
    states = np.empty((env.task.horizon, mujoco.mj_stateSize(
        env.physics.model.ptr, mujoco.mjtState.mjSTATE_INTEGRATION)))
    divergences = []
    for episode in range(first, first + count):
        timestep = env.reset()
        physics = env.physics
        if integrator is not None:
            physics.model.opt.integrator = INTEGRATORS[integrator]
        if squeeze is not None:
            squeeze.reset(timestep)
        held = None
        while not timestep.last():
            step = env.task.step_count
            if pattern == "uniform":
                action = rng.uniform(-1.0, 1.0, shape)
            elif pattern == "bang_bang":
                action = rng.choice([-1.0, 1.0], shape)
            elif pattern == "hold_20":
                if step % HOLD_STEPS == 0:
                    held = rng.uniform(-1.0, 1.0, shape)
                action = held
            else:
                action = squeeze(timestep)
            mujoco.mj_getState(physics.model.ptr, physics.data.ptr, states[step],
                               mujoco.mjtState.mjSTATE_INTEGRATION)
            timestep = env.step(action)
        if env.task.step_count < env.task.horizon:
            step = env.task.step_count - 1
            divergences.append((episode, step, _describe(env, states, step)))
    return task_name, pattern, divergences


def main(argv):
    del argv
    if _SPIN.value:
        logging.set_verbosity(logging.ERROR)
        for task_name in _TASKS.value:
            print(spin_report(task_name), flush=True)
        return
    unknown = sorted(set(_PATTERNS.value) - set(PATTERNS))
    if unknown:
        raise app.UsageError(f"unknown patterns {unknown}; valid patterns: {', '.join(PATTERNS)}")
    jobs = [(task, pattern, first, min(CHUNK, _EPISODES.value - first), _SEED.value, _INTEGRATOR.value)
            for task in _TASKS.value for pattern in _PATTERNS.value
            for first in range(0, _EPISODES.value, CHUNK)]
    found = {task: {pattern: [] for pattern in _PATTERNS.value} for task in _TASKS.value}
    start = time.perf_counter()
    with multiprocessing.get_context("spawn").Pool(_WORKERS.value) as pool:
        for done, (task, pattern, divergences) in enumerate(pool.imap_unordered(run_chunk, jobs), 1):
            found[task][pattern].extend(divergences)
            print(f"[{time.perf_counter() - start:6.0f} s] {done}/{len(jobs)} chunks; {task} {pattern}: "
                  f"{len(divergences)} divergent", file=sys.stderr, flush=True)
    for task, patterns in found.items():
        print(task)
        for pattern, divergences in patterns.items():
            line = f"  {pattern:10s} {len(divergences):4d} / {_EPISODES.value} divergent"
            if divergences:
                episode, step, state = min(divergences, key=lambda d: (d[1], d[0]))
                line += f"; first at step {step} (episode {episode}): {state}"
            print(line, flush=True)
    episodes = len(_TASKS.value) * len(_PATTERNS.value) * _EPISODES.value
    print(f"{episodes} episodes in {time.perf_counter() - start:.0f} s on {_WORKERS.value} workers")
    print(json.dumps({"divergent_episodes": {task: {pattern: len(d) for pattern, d in patterns.items()}
                                             for task, patterns in found.items()},
                      "episodes_per_pattern": _EPISODES.value}))


if __name__ == "__main__":
    app.run(main)
