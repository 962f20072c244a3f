"""Experiment: DMC_NPG with sb3's rollout layout (fixed-length rollouts across episode ends).

Each update gets ROLLOUT environment steps; an episode cut by a rollout's end continues in
the next rollout under the new policy, and the cut bootstraps from the value of the state
it stops at. Segments sit in the padded batch at their true in-episode columns, so the
value's time features and GAE's masks stay right.
usage (repository root on PYTHONPATH, package code of commit 6a32e0a):
    python npg_rollout.py TASK SEED ROLLOUT OUT [NPGConfig overrides as name=value]
ROLLOUT 2000 gives DMC_NPG's own layout (two whole 1000-step episodes per update).
"""
import dataclasses, json, sys, time
import numpy as np
from tdrl_suite.agents import StaticVariableSource, VariableClient, types, episode_seeds, reseed_environment
from tdrl_suite.agents.npg import acting, builder as builder_lib, config as config_lib
from tdrl_suite.experiments import environments, evaluation, run_experiment

task, seed, rollout, out = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
overrides = {}  # none were used in session 16
for item in sys.argv[5:]:
    k, v = item.split("=")
    default = getattr(config_lib.DMC_NPG, k)
    overrides[k] = v == "True" if isinstance(default, bool) else type(default)(v)
H = 1000
config = dataclasses.replace(config_lib.DMC_NPG, max_episode_steps=H, **overrides)
BUDGET, EVAL_EVERY = 300_000, 30_000
factory = environments.make_environment_factory("dmc:" + task, None, H)
env = factory(seed)
b = builder_lib.NPGBuilder(config)
learner = b.make_learner(b.make_networks(*builder_lib.policy_sizes(env)), seed)
source = StaticVariableSource()
adder = types.TrajectoryAdder()
actor = acting.NPGActor(VariableClient(source), env.action_spec(), adder=adder)
evaluator = evaluation.PolicyEvaluator(factory)
iters = BUDGET // 2000  # the episodic runs' iteration count, for the same eval seed set
eval_seeds = evaluation.evaluation_seeds(
    seed, 10, evaluation.training_seeds(seed, iters, 2), stream=run_experiment.TRAINING_EVALUATION_STREAM)
rows = max(2, -(-rollout // H) + 1)
episode = 0
timestep, t_in_episode = None, 0


def new_episode():
    global timestep, t_in_episode, episode
    s = int(episode_seeds(seed, episode, 1)[0]); episode += 1
    assert reseed_environment(env, s)
    actor.reseed(s)
    timestep = env.reset(); t_in_episode = 0
    actor.observe_first(timestep)


curve, steps, next_eval, t0 = [], 0, EVAL_EVERY, time.time()
new_episode()
while steps + rollout <= BUDGET:
    source.set({"policy": learner.get_variables(["policy"])[0], "version": learner.version})
    actor.update()
    segments = []  # (start column, trajectory)
    start = t_in_episode
    for _ in range(rollout):
        action = actor.select_action(timestep.observation)
        timestep = env.step(action)
        actor.observe(action, timestep)
        t_in_episode += 1
        if timestep.last():
            segments.append((start, adder.pop(learner.version, 0)))
            new_episode(); start = 0
    if t_in_episode > start:
        segments.append((start, adder.pop(learner.version, 0)))
        adder.add_first(actor._policy_observation(timestep.observation))
    steps += rollout
    D = segments[0][1].observations.shape[1]; A = segments[0][1].actions.shape[1]
    assert len(segments) <= rows
    obs = np.zeros((rows, H + 1, D), np.float32); act = np.zeros((rows, H, A), np.float32)
    rew = np.zeros((rows, H), np.float32); mask = np.zeros((rows, H), np.float32)
    term = np.zeros(rows, np.float32)
    for i, (a, t) in enumerate(segments):
        n = t.length
        obs[i, a:a + n + 1] = t.observations; act[i, a:a + n] = t.actions
        rew[i, a:a + n] = t.rewards; mask[i, a:a + n] = 1.0; term[i] = t.terminated
    batch = types.Batch(obs, act, rew, mask, np.array([t.length for _, t in segments] + [0] * (rows - len(segments)), np.int32), term, learner.version)
    m = learner.step(batch)
    if steps >= next_eval or steps + rollout > BUDGET:
        results, _ = evaluator(learner.get_variables(["policy"])[0], eval_seeds)
        curve.append((steps, float(np.mean([r.episode_return for r in results]))))
        print(steps, round(curve[-1][1]), "kl %.4f" % m["kl"], "ev %.3f" % m["value_explained_variance"], "%.0fs" % (time.time() - t0), flush=True)
        next_eval += EVAL_EVERY
json.dump({"task": task, "seed": seed, "rollout": rollout, "overrides": overrides, "curve": curve,
           "final_return": curve[-1][1], "env_steps": steps}, open(out, "w"))
