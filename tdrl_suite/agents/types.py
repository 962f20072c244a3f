"""On-policy data: episodes, padded batches, demonstrations, and the adder that records episodes."""

from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np

from tdrl_suite import atomic

DEMONSTRATIONS_SCHEMA = 1  # Version of the ``Demonstrations`` file format.


class Trajectory(NamedTuple):
    """One episode as the policy saw it.

    Attributes:
      observations: (T + 1, D) policy inputs, including the final observation.
      actions: (T, A) actions as sampled (before clipping to the action spec).
      rewards: (T,) rewards.
      terminated: True if the episode ended with discount 0 (no bootstrap).
      version: parameter version that produced the actions.
      episode_seed: the seed the episode was run from.
      extras: per-episode arrays logged by the actor (e.g. a target pose).
    """

    observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    terminated: bool
    version: int
    episode_seed: int
    extras: dict

    @property
    def length(self) -> int:
        return len(self.rewards)


class Batch(NamedTuple):
    """Trajectories padded to a common horizon H, for a fixed-shape jitted update.

    Attributes:
      observations: (N, H + 1, D); row ``lengths[i]`` is episode i's final observation.
      actions: (N, H, A).
      rewards: (N, H).
      mask: (N, H) 1.0 where a step exists.
      lengths: (N,) episode lengths.
      terminated: (N,) float 1.0 where the episode ended with discount 0.
      version: the one parameter version all trajectories came from.
    """

    observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    mask: np.ndarray
    lengths: np.ndarray
    terminated: np.ndarray
    version: int

    @classmethod
    def from_trajectories(cls, trajectories: Sequence[Trajectory], horizon: int) -> "Batch":
        """Stacks on-policy trajectories; all must share one version and fit the horizon."""
        if not trajectories:
            raise ValueError("cannot build a batch from no trajectories")
        versions = sorted({t.version for t in trajectories})
        if len(versions) != 1:
            raise ValueError(f"on-policy batch mixes parameter versions {versions}")
        longest = max(t.length for t in trajectories)
        if longest > horizon:
            raise ValueError(
                f"an episode has {longest} steps, more than the horizon {horizon}; "
                "raise max_episode_steps in the agent config"
            )
        n = len(trajectories)
        obs_dim = trajectories[0].observations.shape[1]
        act_dim = trajectories[0].actions.shape[1]
        observations = np.zeros((n, horizon + 1, obs_dim), np.float32)
        actions = np.zeros((n, horizon, act_dim), np.float32)
        rewards = np.zeros((n, horizon), np.float32)
        mask = np.zeros((n, horizon), np.float32)
        for i, t in enumerate(trajectories):
            observations[i, : t.length + 1] = t.observations
            actions[i, : t.length] = t.actions
            rewards[i, : t.length] = t.rewards
            mask[i, : t.length] = 1.0
        return cls(
            observations=observations,
            actions=actions,
            rewards=rewards,
            mask=mask,
            lengths=np.array([t.length for t in trajectories], np.int32),
            terminated=np.array([t.terminated for t in trajectories], np.float32),
            version=versions[0],
        )


class Demonstrations(NamedTuple):
    """Expert state-action pairs in the policy's observation format (for DAPG).

    The project's one demonstrations format, in memory and on disk (``save`` / ``load``).

    Attributes:
      observations: (K, D) policy observations.
      actions: (K, A) the expert's actions (DART: its clean labels).
      episode_lengths: (E,) steps of each recorded episode, in order (they sum to K).
      success: (E,) each episode's success by the task's metric; empty for tasks without one.

    File (``save`` / ``load``): one npz with ``schema_version`` and the four arrays,
    written to a temporary file beside ``path`` and renamed over it (atomic).
    """

    observations: np.ndarray
    actions: np.ndarray
    episode_lengths: np.ndarray
    success: np.ndarray

    @classmethod
    def from_trajectories(cls, trajectories: Sequence[Trajectory]) -> "Demonstrations":
        if not trajectories:
            raise ValueError("no demonstration trajectories")
        successes = [t.extras.get("success") for t in trajectories]
        return cls(
            observations=np.concatenate([t.observations[:-1] for t in trajectories]),
            actions=np.concatenate([t.actions for t in trajectories]),
            episode_lengths=np.array([t.length for t in trajectories], np.int64),
            success=(np.zeros(0, bool) if any(s is None for s in successes)
                     else np.array(successes, bool)),
        )

    def save(self, path) -> None:
        with atomic.atomic_open(path) as file:
            np.savez(file, schema_version=np.array(DEMONSTRATIONS_SCHEMA), **self._asdict())

    @classmethod
    def load(cls, path) -> "Demonstrations":
        with np.load(path, allow_pickle=False) as data:
            missing = sorted({"schema_version", *cls._fields} - set(data.files))
            if missing:
                raise ValueError(f"{path} is not a demonstrations file: missing fields {missing}")
            version = int(data["schema_version"])
            if version != DEMONSTRATIONS_SCHEMA:
                raise ValueError(
                    f"{path}: demonstrations schema {version}, this code reads {DEMONSTRATIONS_SCHEMA}")
            demonstrations = cls(*(data[name] for name in cls._fields))
        if int(demonstrations.episode_lengths.sum()) != len(demonstrations.actions):
            raise ValueError(f"{path}: episode lengths sum to {demonstrations.episode_lengths.sum()}, "
                             f"but it holds {len(demonstrations.actions)} steps")
        return demonstrations


class TrajectoryAdder:
    """Records one episode step by step (Acme's adder) and hands it on whole."""

    def __init__(self):
        self._clear()

    def _clear(self):
        self._observations, self._actions, self._rewards = [], [], []
        self._terminated = False
        self._extras = {}

    def add_first(self, observation: np.ndarray, extras: Mapping | None = None):
        self._clear()
        self._observations.append(np.asarray(observation, np.float32))
        self._extras = dict(extras or {})

    def add(self, action: np.ndarray, reward: float, discount: float, next_observation):
        if not self._observations:
            raise ValueError("add() before add_first(): no episode is being recorded")
        self._actions.append(np.asarray(action, np.float32))
        self._rewards.append(np.float32(reward or 0.0))
        self._observations.append(np.asarray(next_observation, np.float32))
        self._terminated = discount is not None and float(discount) == 0.0

    def pop(self, version: int, episode_seed: int) -> Trajectory:
        """The recorded episode, tagged; the adder is then empty."""
        if not self._actions:
            raise ValueError("pop() with no recorded steps")
        trajectory = Trajectory(
            observations=np.stack(self._observations),
            actions=np.stack(self._actions),
            rewards=np.array(self._rewards, np.float32),
            terminated=self._terminated,
            version=int(version),
            episode_seed=int(episode_seed),
            extras=self._extras,
        )
        self._clear()
        return trajectory
