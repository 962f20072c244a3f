"""Evaluation of a deterministic policy on held-out episode seeds.

Training episode seeds are ``episode_seeds(seed, iteration, num_episodes)``;
evaluation seeds come from their own seed stream and any that a training
iteration of the run also uses are dropped, so the two sets are disjoint.
"""

import dataclasses

import numpy as np

from tdrl_suite.agents import (EnvironmentLoop, StaticVariableSource, VariableClient, episode_seeds,
                               episode_progress, episode_success, reseed_environment)
from tdrl_suite.agents.npg import NPGActorFactory
from tdrl_suite.experiments import video

EVALUATION_STREAM = 0xE7A1  # Separates the evaluation seed stream from training's (seed, iteration).


def training_seeds(seed: int, num_iterations: int, num_episodes: int) -> set[int]:
    """Every episode seed a run's training iterations use."""
    seeds = set()
    for iteration in range(num_iterations):
        seeds.update(int(s) for s in episode_seeds(seed, iteration, num_episodes))
    return seeds


def evaluation_seeds(seed: int, count: int, exclude: set[int], stream: int = 0) -> list[int]:
    """``count`` distinct seeds from the evaluation stream ``stream``, none in ``exclude``."""
    if count < 1:
        raise ValueError(f"count must be at least 1, got {count}")
    generator = np.random.SeedSequence([seed, EVALUATION_STREAM, stream])
    chosen, seen = [], set(exclude)
    while len(chosen) < count:
        for value in generator.generate_state(2 * count, np.uint32):
            if int(value) not in seen:
                seen.add(int(value))
                chosen.append(int(value))
        generator = generator.spawn(1)[0]
    return chosen[:count]


@dataclasses.dataclass(frozen=True)
class EpisodeResult:
    seed: int
    episode_return: float
    length: int
    success: bool | None  # None: the task has no success metric.
    # The task's ``episode_progress`` (Relocate's: how near a failed episode came); None
    # for tasks without one.
    max_lift: float | None = None
    lifted: bool | None = None
    min_target_distance: float | None = None


class PolicyEvaluator:
    """Runs a deterministic policy (its mean action) on seeded episodes.

    Holds one environment, conditioner and renderer across calls, so periodic
    evaluations during training do not rebuild them (T-DRL's pose prior loads in seconds).
    """

    def __init__(self, environment_factory, conditioner_factory=None,
                 actor_factory=NPGActorFactory(deterministic=True)):
        """``actor_factory`` as a worker's (e.g. a scripted expert's, to evaluate it the same way)."""
        self._environment = environment_factory(0)
        self._source = StaticVariableSource()
        conditioner = conditioner_factory(self._environment) if conditioner_factory else None
        self._actor = actor_factory(self._environment, VariableClient(self._source), None, conditioner)
        self._renderer = None

    def __call__(self, policy_params: dict, seeds: list[int],
                 video_episodes: int = 0) -> tuple[list[EpisodeResult], video.Clip | None]:
        """Per-episode results and, if ``video_episodes``, a clip of the first ones
        (frames every ``video.FRAME_STRIDE`` steps)."""
        environment = self._environment
        self._source.set({"policy": policy_params, "version": 0})
        self._actor.update()
        if video_episodes and self._renderer is None:
            self._renderer = video.FrameRenderer(environment)
        results, frames = [], []
        for index, seed in enumerate(seeds):
            if not reseed_environment(environment, seed):
                raise ValueError(f"cannot reseed {type(environment).__name__} for evaluation")
            self._actor.reseed(seed)
            observers = [video.FrameRecorder(self._renderer, frames)] if index < video_episodes else []
            episode = EnvironmentLoop(environment, self._actor, observers).run_episode()
            results.append(EpisodeResult(seed, episode["episode_return"], episode["episode_length"],
                                         episode_success(environment),
                                         **episode_progress(environment)))
        clip = video.Clip(frames, video.frames_per_second(environment)) if video_episodes else None
        return results, clip


def summarize(results: list[EpisodeResult]) -> dict:
    """Success rate (None without a success metric), mean return and episode count; with the
    task's progress measures, the fraction of episodes that lifted the object and the means
    of its highest lift and closest approach to the target (m)."""
    successes = [r.success for r in results]
    success_rate = None if None in successes else float(np.mean(successes))
    summary = {
        "success_rate": success_rate,
        "mean_return": float(np.mean([r.episode_return for r in results])),
        "episodes": len(results),
    }
    if all(r.max_lift is not None for r in results):
        summary.update(lifted_rate=float(np.mean([r.lifted for r in results])),
                       mean_max_lift=float(np.mean([r.max_lift for r in results])),
                       mean_min_target_distance=float(np.mean([r.min_target_distance
                                                               for r in results])))
    return summary
