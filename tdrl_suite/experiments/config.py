"""The configuration of one training run: presets, validation, JSON in the workdir.

Flags become an ``ExperimentConfig`` in ``launch.run``; everything after that reads the
config, never flags. ``RESULT_FIELDS`` and the learner's ``NPGConfig`` decide whether
an existing workdir holds "the same run": changing any of them in a workdir is refused
unless overwritten, while the rest (budget, cadence, where episodes run) may change on
a resume.
"""

import dataclasses
import json
import os

from tdrl_suite import atomic
from tdrl_suite.agents.npg.config import NPGConfig, recipe

AGENTS = ("tdrl", "npg", "tdrl_dapg")
BACKENDS = ("local", "multiprocess", "ray")
PRESETS = ("quick", "paper")
DMC_PREFIX = "dmc:"

# The reward each agent trains on, as the paper compares them (NPG on r_o:t, T-DRL on Eq. 6).
AGENT_REWARDS = {"npg": "sparse", "tdrl": "pose", "tdrl_dapg": "pose"}
# Where a T-DRL agent's per-episode target pose comes from: the pose transformer on the
# perceived affordances, or the mean of the object's training grasps (the ablation that
# isolates what the transformer adds over a fixed pose; ``agents.tdrl``).
POSE_PRIORS = ("transformer", "mean_pose")
# Named settings of the agents, as the paper's Table 1 and its ablations compare them:
# name -> (agent, the settings that differ from that agent's defaults).
VARIANTS = {
    "tdrl_dapg": ("tdrl_dapg", {}),
    "tdrl_dapg_dense": ("tdrl_dapg", {"reward": "dense"}),
    "tdrl_dapg_mean_pose": ("tdrl_dapg", {"pose_prior": "mean_pose"}),
    "tdrl": ("tdrl", {}),
    "npg": ("npg", {}),
    "npg_dense": ("npg", {"reward": "dense"}),  # The baseline with a shaped reward, no pose.
}

# Preset values for the flags a user leaves unset. A preset gives its budget either in
# environment steps (demonstration recording included; the iterations follow from the
# batch) or in iterations. `quick` is 1.5 M steps, inside the learning issue's 2 M: the
# recipe keeps its 2 M success there and a run fits the wall-clock target
# (results/budget_1p5m/). It runs in iterations of 96 episodes of 200 steps (hand_dapg-sized
# batches; the runs behind it: results/README.md). `paper` is the paper's 5000 iterations
# of 200 episodes of 1000 steps.
PRESET_VALUES = {
    "quick": dict(env_steps=1_500_000, num_iterations=None, num_episodes=96, horizon=200,
                  eval_every=10, eval_episodes=10, video_every=50, checkpoint_every=10),
    "paper": dict(env_steps=None, num_iterations=5000, num_episodes=200, horizon=1000,
                  eval_every=50, eval_episodes=20, video_every=500, checkpoint_every=25),
}
# The quick preset on dm_control suite tasks: the suite's own 1000-step episodes, in
# ``npg.DMC_NPG``'s two-episode batches, for 300 k steps (~150 updates), the deterministic
# policy evaluated every 30 k steps (bench/README.md, 'Learning').
DMC_QUICK_VALUES = dict(env_steps=300_000, num_iterations=None, num_episodes=2, horizon=1000,
                        eval_every=15, eval_episodes=10, video_every=0, checkpoint_every=15)


def preset_values(preset: str, dmc: bool = False) -> dict:
    """The values ``preset`` gives the budget flags left unset (for a dm_control task if ``dmc``)."""
    if preset not in PRESETS:
        raise UsageError(f"unknown preset {preset!r}; valid presets: {', '.join(PRESETS)}")
    return dict(DMC_QUICK_VALUES if dmc and preset == "quick" else PRESET_VALUES[preset])


class UsageError(ValueError):
    """A bad flag value or workdir; ``launch`` commands report it in one line and exit 2."""


def check_agent_for_task(agent: str, task: str):
    """UsageError unless ``agent`` can train on ``task``: only NPG has no Relocate object to perceive."""
    if agent not in AGENTS:
        raise UsageError(f"unknown agent {agent!r}; valid agents: {', '.join(AGENTS)}")
    if agent != "npg" and task.startswith(DMC_PREFIX):
        raise UsageError(f"agent {agent!r} perceives a Relocate object; {task!r} has none "
                         "(use --agent=npg for dm_control tasks)")


RESULT_FIELDS = ("task", "agent", "seed", "num_episodes", "horizon", "reward", "pose_prior")
CONFIG_FILE = "config.json"


@dataclasses.dataclass(frozen=True)
class ExperimentConfig:
    """One training run.

    Attributes:
      task: a name in ``tdrl_suite.tasks.ALL_TASKS`` or ``dmc:<domain>-<task>``.
      agent: one of ``AGENTS``.
      seed: seeds the learner's initialisation and every episode.
      num_iterations: policy updates in all (a resumed run continues up to it).
      num_episodes: episodes per iteration.
      horizon: steps per episode.
      reward: the task's reward kind; None for dm_control suite tasks.
      pose_prior: one of ``POSE_PRIORS``, for the agents with a pose conditioner.
      num_actors: episode workers.
      backend: where episodes run, one of ``BACKENDS``.
      ray_address: a Ray cluster to join (None: a local one).
      eval_every: evaluate the deterministic policy every this many iterations (0: never).
      eval_episodes: episodes per evaluation.
      video_every: write an evaluation video every this many iterations (0: never).
      checkpoint_every: checkpoint every this many iterations (and always at the end).
      preset: the preset that filled unset flags.
      npg: the learner's complete config (None: the agent's recipe, ``npg.recipe``);
        its num_trajectories and max_episode_steps are num_episodes and horizon.
    """

    task: str
    agent: str
    seed: int
    num_iterations: int
    num_episodes: int
    horizon: int
    reward: str | None
    pose_prior: str = "transformer"
    num_actors: int = 1
    backend: str = "local"
    ray_address: str | None = None
    eval_every: int = 10
    eval_episodes: int = 10
    video_every: int = 0
    checkpoint_every: int = 10
    preset: str = "quick"
    npg: NPGConfig | None = None

    def __post_init__(self):
        check_agent_for_task(self.agent, self.task)
        if self.backend not in BACKENDS:
            raise UsageError(f"unknown backend {self.backend!r}; valid backends: {', '.join(BACKENDS)}")
        if self.preset not in PRESETS:
            raise UsageError(f"unknown preset {self.preset!r}; valid presets: {', '.join(PRESETS)}")
        if self.pose_prior not in POSE_PRIORS:
            raise UsageError(f"unknown pose prior {self.pose_prior!r}; valid pose priors: "
                             f"{', '.join(POSE_PRIORS)}")
        if self.agent == "npg" and self.pose_prior != "transformer":
            raise UsageError("agent 'npg' has no pose prior; --pose_prior is for agents tdrl and tdrl_dapg")
        for name in ("num_iterations", "num_episodes", "horizon", "num_actors", "checkpoint_every"):
            if getattr(self, name) < 1:
                raise UsageError(f"--{name} must be at least 1, got {getattr(self, name)}")
        for name in ("seed", "eval_every", "eval_episodes", "video_every"):
            if getattr(self, name) < 0:
                raise UsageError(f"--{name} must not be negative, got {getattr(self, name)}")
        npg = self.npg or recipe(self.agent, self.is_dmc)
        budget = dict(num_trajectories=self.num_episodes, max_episode_steps=self.horizon)
        if self.npg is not None:
            for name, value in budget.items():
                if getattr(npg, name) != value:
                    raise UsageError(f"--config.{name}={getattr(npg, name)} disagrees with the "
                                     f"run's {value} (--num_episodes / --horizon set it)")
        object.__setattr__(self, "npg", dataclasses.replace(npg, **budget))
        if self.agent == "tdrl_dapg" and self.npg.num_demonstrations < 1:
            raise UsageError("--config.num_demonstrations must be at least 1 for agent 'tdrl_dapg', "
                             f"got {self.npg.num_demonstrations}")
        if self.agent != "tdrl_dapg" and self.npg.num_demonstrations:
            raise UsageError(f"agent {self.agent!r} learns without demonstrations; "
                             "use --agent=tdrl_dapg for --config.num_demonstrations")
        if self.backend == "local" and self.num_actors != 1:
            raise UsageError(
                f"--backend=local runs one actor, got --num_actors={self.num_actors}; "
                "use --backend=multiprocess or --backend=ray for more"
            )
        if self.eval_every and not self.eval_episodes:
            raise UsageError("--eval_episodes must be positive when --eval_every is")

    @property
    def is_dmc(self) -> bool:
        return self.task.startswith(DMC_PREFIX)

    def run_fields(self) -> dict:
        """Everything but the learner config, as JSON stores it (``npg`` is written apart)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "npg"}

    def result_fields(self) -> dict:
        return {name: getattr(self, name) for name in RESULT_FIELDS}

    def variant(self) -> str:
        """The name in ``VARIANTS`` of this run's agent and settings, or the agent followed
        by the settings that differ from its defaults (e.g. ``tdrl_sparse``)."""
        settings = {}
        if not self.is_dmc and self.reward != AGENT_REWARDS[self.agent]:
            settings["reward"] = self.reward
        if self.pose_prior != "transformer":
            settings["pose_prior"] = self.pose_prior
        for name, variant in VARIANTS.items():
            if variant == (self.agent, settings):
                return name
        return "_".join([self.agent, *settings.values()])

    def run_name(self) -> str:
        """``<task>_<variant>_<seed>``, safe as a directory name."""
        return f"{self.task.replace(':', '-')}_{self.variant()}_{self.seed}"


def make_config(task: str, agent: str | None, seed: int, preset: str, reward: str | None,
                budget: dict, npg_settings: dict, **run_settings) -> ExperimentConfig:
    """An experiment from settings as ``launch.run``'s flags give them; None means unset.

    Args:
      agent: None: 'npg' for dm_control tasks, 'tdrl_dapg' for Relocate tasks.
      reward: None: the agent's (``AGENT_REWARDS``) on Relocate tasks.
      budget: values of the ``PRESET_VALUES`` fields; a None one takes the preset's.
        ``env_steps`` (demonstrations included) and ``num_iterations`` are two spellings
        of one budget: give at most one; the one given replaces the preset's.
      npg_settings: ``NPGConfig`` fields over the agent's recipe; a list (of a
        comma-separated flag) becomes a tuple of ints. num_trajectories and
        max_episode_steps are one setting with num_episodes and horizon.
      **run_settings: pose_prior, num_actors, backend, ray_address.
    """
    is_dmc = task.startswith(DMC_PREFIX)
    values = preset_values(preset, is_dmc)
    unknown = sorted(set(budget) - set(values))
    if unknown:
        raise UsageError(f"unknown budget settings {unknown}; valid: {', '.join(values)}")
    if budget.get("env_steps") is not None and budget.get("num_iterations") is not None:
        raise UsageError("--env_steps and --num_iterations both set the budget; give one")
    given = {name: value for name, value in budget.items() if value is not None}
    if given.keys() & {"env_steps", "num_iterations"}:  # The given spelling replaces the preset's.
        values.update(env_steps=None, num_iterations=None)
    values.update(given)
    agent = agent or ("npg" if is_dmc else "tdrl_dapg")
    check_agent_for_task(agent, task)  # Before the budget: a Relocate agent's demonstrations.
    if reward is None and not is_dmc:
        reward = AGENT_REWARDS.get(agent)
    overrides = {}
    for name, value in npg_settings.items():
        if isinstance(value, list):
            try:
                value = tuple(int(item) for item in value)
            except ValueError as error:
                raise UsageError(f"--config.{name} takes comma-separated integers, got {value}") from error
        overrides[name] = value
    # The budget flags and their --config spellings are one setting; --config wins over a preset.
    for flag, field in (("num_episodes", "num_trajectories"), ("horizon", "max_episode_steps")):
        if field in overrides:
            if budget.get(flag) not in (None, overrides[field]):
                raise UsageError(f"--{flag}={budget[flag]} and --config.{field}="
                                 f"{overrides[field]} disagree; give one")
            values[flag] = overrides[field]
    env_steps = values.pop("env_steps")
    if env_steps is not None:
        demonstrations = overrides.get("num_demonstrations", recipe(agent, is_dmc).num_demonstrations)
        for name in ("num_episodes", "horizon"):  # Before they divide the budget.
            if values[name] < 1:
                raise UsageError(f"--{name} must be at least 1, got {values[name]}")
        values["num_iterations"] = iterations_within(
            env_steps, values["num_episodes"] * values["horizon"], demonstrations * values["horizon"])
    recipe_run = ExperimentConfig(  # Checks the run's own settings; npg: the agent's recipe.
        task=task, agent=agent, seed=seed, reward=reward, preset=preset, **run_settings, **values)
    try:
        npg = dataclasses.replace(recipe_run.npg, **overrides)
    except ValueError as error:  # NPGConfig's own range checks.
        raise UsageError(str(error)) from error
    return dataclasses.replace(recipe_run, npg=npg)


def iterations_within(env_steps: int, batch_steps: int, demonstration_steps: int) -> int:
    """The most iterations of ``batch_steps`` that fit in ``env_steps`` after the demonstrations."""
    iterations = (env_steps - demonstration_steps) // batch_steps
    if iterations < 1:
        raise UsageError(
            f"--env_steps={env_steps} leaves no iteration: the demonstrations take "
            f"{demonstration_steps} steps and one iteration {batch_steps}")
    return iterations


def default_workdir(config: ExperimentConfig) -> str:
    return os.path.join("runs", config.run_name())


def write_json_atomically(path: str, payload: dict):
    """Writes JSON to a temporary file beside ``path``, then renames it over ``path``."""
    with atomic.atomic_open(path, "w") as f:
        json.dump(payload, f, indent=2, sort_keys=True)
        f.write("\n")


def agent_config_dict(config: ExperimentConfig) -> dict:
    """The learner config as it reads back from JSON (tuples become lists)."""
    return _json_form(config.npg)


def _json_form(npg: NPGConfig) -> dict:
    return json.loads(json.dumps(dataclasses.asdict(npg)))


def save_config(workdir: str, config: ExperimentConfig):
    write_json_atomically(
        os.path.join(workdir, CONFIG_FILE),
        {"run": config.run_fields(), "agent": agent_config_dict(config)},
    )


def load_config(workdir: str) -> tuple[ExperimentConfig, dict]:
    """(run config, agent config dict) of the run in ``workdir``."""
    path = os.path.join(workdir, CONFIG_FILE)
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path} does not exist: {workdir!r} holds no training run")
    with open(path) as f:
        payload = json.load(f)
    known = {f.name for f in dataclasses.fields(ExperimentConfig)} - {"npg"}
    unknown = sorted(set(payload["run"]) - known)
    if unknown:
        raise UsageError(f"{path} was written by another version of launch.run: unknown run fields "
                         f"{unknown} (learner settings now live under 'agent'); rerun it in a new workdir")
    npg = npg_config_from_dict(payload["agent"])
    return ExperimentConfig(**payload["run"], npg=npg), payload["agent"]


def npg_config_from_dict(values: dict) -> NPGConfig:
    """An ``NPGConfig`` from its JSON form; unknown fields are refused by name."""
    fields = {f.name: f for f in dataclasses.fields(NPGConfig)}
    unknown = sorted(set(values) - set(fields))
    if unknown:
        raise UsageError(f"unknown config fields {unknown}; valid fields: {', '.join(fields)}")
    return NPGConfig(**{name: tuple(value) if isinstance(value, list) else value
                        for name, value in values.items()})


def config_differences(saved: tuple[ExperimentConfig, dict],
                       wanted: tuple[ExperimentConfig, dict]) -> list[str]:
    """``name: saved -> wanted`` for each result field or agent setting that differs.

    An agent setting that the saved config lacks (it predates the setting) counts as
    ``NPGConfig``'s default, as ``load_config`` reads it: a new setting's default keeps the
    behaviour from before it existed."""
    (saved_run, saved_agent), (wanted_run, wanted_agent) = saved, wanted
    defaults = _json_form(NPGConfig())
    saved_agent = {**{name: value for name, value in defaults.items() if name not in saved_agent},
                   **saved_agent}
    differences = [
        f"{name}: {value!r} -> {wanted_run.result_fields()[name]!r}"
        for name, value in saved_run.result_fields().items()
        if value != wanted_run.result_fields()[name]
    ]
    for name in sorted(set(saved_agent) | set(wanted_agent)):
        if saved_agent.get(name) != wanted_agent.get(name):
            differences.append(f"agent.{name}: {saved_agent.get(name)!r} -> {wanted_agent.get(name)!r}")
    return differences
