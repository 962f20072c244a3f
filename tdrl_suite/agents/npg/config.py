"""NPG configuration and named recipes; defaults follow mjrl's NPG and hand_dapg's relocate setting."""

import dataclasses

VALUE_TARGETS = ("monte_carlo", "lambda_return")
WEIGHT_INITS = ("lecun_normal", "orthogonal")  # See networks._kernel_init.


def check_weight_init(name: str):
    """Refuses a weight initialisation other than ``WEIGHT_INITS``, naming them."""
    if name not in WEIGHT_INITS:
        raise ValueError(f"weight_init must be one of {', '.join(WEIGHT_INITS)}, got {name!r}")


@dataclasses.dataclass(frozen=True)
class NPGConfig:
    """Configuration of the NPG agent. Only the builder reads it.

    Attributes:
      num_trajectories: episodes per iteration (mjrl: 200).
      max_episode_steps: horizon that batches are padded to; longer episodes fail.
      policy_hidden_sizes: hidden layers of the Gaussian policy MLP (three layers in all).
      value_hidden_sizes: hidden layers of the value MLP.
      init_log_std: initial state-independent log standard deviation.
      min_log_std: floor the log standard deviation is clamped to after each update.
      last_layer_scale: scale of the policy's output-layer initialisation.
      weight_init: the networks' weight initialisation, 'lecun_normal' (Flax's default) or
        'orthogonal' (sb3-contrib's TRPO and CleanRL's: gain sqrt(2) in the hidden layers,
        last_layer_scale at the policy's output, 1 at the value's).
      discount: GAE discount gamma.
      gae_lambda: GAE lambda.
      normalized_step_size: delta in theta += sqrt(delta / g'F^-1 g) F^-1 g.
      fvp_damping: added to the Fisher-vector product (F + damping I) v.
      cg_iterations: conjugate-gradient iterations.
      cg_residual_tolerance: CG stops early below this squared residual.
      max_kl_factor: an update whose KL exceeds max_kl_factor * delta is rejected.
      kl_per_action_dimension: delta, fvp_damping and the rejection limit count the KL per
        action dimension, its mean over the action's dimensions (sb3-contrib's TRPO measures
        it so), instead of its sum over them: the step's total KL, and the damping, then
        grow with the action size (multiplied by it).
      line_search_steps: 0 takes or rejects the whole step (mjrl's NPG); n > 0 tries up to n
        step sizes, shrinking by line_search_shrink, and takes the first whose KL is within
        max_kl_factor * delta and whose sampled surrogate improves (TRPO's line search).
      line_search_shrink: factor of each line-search shrink, in (0, 1).
      value_learning_rate: Adam learning rate of the value fit.
      value_batch_size: minibatch size of the value fit.
      value_epochs: passes over the batch in the value fit.
      observation_clip: value-function inputs are clipped to +-observation_clip (inf:
        unclipped, as sb3-contrib's TRPO reads them).
      value_time_features: the value function also reads t, t^2, t^3 (t = step / horizon),
        as mjrl's does (False: the observation alone, as sb3-contrib's TRPO's).
      value_targets: what the value function is fitted to: 'monte_carlo', the discounted
        rewards-to-go within each episode (mjrl), or 'lambda_return', GAE's advantages plus
        the values they were computed from (TRPO's and PPO's; bootstrapped, so less noisy).
      scale_value_targets: before each value fit, the value MLP's output layer is
        re-expressed in units of the batch's return RMS, predictions unchanged (False:
        raw returns, as mjrl).
      normalize_observations: before each update, the policy's input standardisation is set
        to the running mean and std of every on-policy observation so far (its first layer
        re-expressed so that the policy's outputs do not change), and the value function
        reads observations standardised alike (Brax's normalize_observations); with
        behaviour cloning it replaces the demonstrations' standardisation at the first
        update (False: fixed policy inputs, raw value inputs).
      num_demonstrations: scripted demonstration episodes recorded for DAPG (0: none;
        hand_dapg: 25).
      demonstration_noise: DART: standard deviation of the Gaussian noise on the actions
        executed while recording the demonstrations, in the normalised [-1, 1] action
        space; the recorded labels stay the expert's clean actions (0: plain demonstrations).
      observe_expert_plan: the policy also observes the scripted expert's grasp plan for the
        episode (`agents.conditioning.ExpertPlanConditioner`), so that its demonstrations
        can be cloned across the expert's grasp switches (Relocate tasks only).
      demo_weight_initial: DAPG's lambda0, weight of the demo term at iteration 0
        (used only when the learner is given demonstrations).
      demo_weight_decay: DAPG's lambda1, the demo weight's decay per iteration.
      bc_epochs: behaviour-cloning epochs before RL when given demonstrations (0: none).
      bc_batch_size: behaviour-cloning minibatch size.
      bc_learning_rate: behaviour-cloning Adam learning rate.
      bc_standardize_inputs: cloning first sets the policy's fixed input standardisation
        to the demonstration observations' mean and std (False: raw inputs, as mjrl).
      bc_input_std_floor: lower bound of that std, in the observation's own units.
      bc_cosine_decay: the cloning learning rate decays to 0 by a cosine over the
        epochs (False: constant, as hand_dapg).
    """

    num_trajectories: int = 200
    max_episode_steps: int = 1000
    policy_hidden_sizes: tuple[int, ...] = (64, 64)
    value_hidden_sizes: tuple[int, ...] = (64, 64)
    init_log_std: float = 0.0
    min_log_std: float = -3.0
    last_layer_scale: float = 0.01
    weight_init: str = "lecun_normal"
    discount: float = 0.995
    gae_lambda: float = 0.97
    normalized_step_size: float = 0.05
    fvp_damping: float = 1e-4
    cg_iterations: int = 10
    cg_residual_tolerance: float = 1e-10
    max_kl_factor: float = 5.0
    kl_per_action_dimension: bool = False
    line_search_steps: int = 0
    line_search_shrink: float = 0.8
    value_learning_rate: float = 1e-3
    value_batch_size: int = 64
    value_epochs: int = 2
    observation_clip: float = 10.0
    value_time_features: bool = True
    scale_value_targets: bool = True
    value_targets: str = "monte_carlo"
    normalize_observations: bool = False
    num_demonstrations: int = 0
    demonstration_noise: float = 0.0
    observe_expert_plan: bool = False
    demo_weight_initial: float = 0.1
    demo_weight_decay: float = 0.95
    bc_epochs: int = 5
    bc_batch_size: int = 32
    bc_learning_rate: float = 1e-3
    bc_standardize_inputs: bool = True
    bc_input_std_floor: float = 1e-2
    bc_cosine_decay: bool = False

    def __post_init__(self):
        positive = (
            "num_trajectories", "max_episode_steps", "normalized_step_size",
            "cg_iterations", "max_kl_factor", "value_learning_rate",
            "value_batch_size", "value_epochs", "observation_clip", "bc_batch_size",
            "bc_learning_rate", "bc_input_std_floor",
        )
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"NPGConfig.{name} must be positive, got {getattr(self, name)}")
        for name in ("discount", "gae_lambda"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"NPGConfig.{name} must lie in [0, 1], got {getattr(self, name)}")
        check_weight_init(self.weight_init)
        if self.value_targets not in VALUE_TARGETS:
            raise ValueError(f"NPGConfig.value_targets must be one of {', '.join(VALUE_TARGETS)}, "
                             f"got {self.value_targets!r}")
        if not 0.0 < self.line_search_shrink < 1.0:
            raise ValueError(
                f"NPGConfig.line_search_shrink must lie in (0, 1), got {self.line_search_shrink}"
            )
        for name in ("line_search_steps", "demo_weight_initial", "bc_epochs", "num_demonstrations", "demonstration_noise"):
            if getattr(self, name) < 0:
                raise ValueError(f"NPGConfig.{name} must be >= 0, got {getattr(self, name)}")
        if not 0.0 <= self.demo_weight_decay <= 1.0:
            raise ValueError(
                f"NPGConfig.demo_weight_decay must lie in [0, 1], got {self.demo_weight_decay}"
            )
        if self.fvp_damping < 0:
            raise ValueError(f"NPGConfig.fvp_damping must be >= 0, got {self.fvp_damping}")


# Named recipes: the learner settings each agent trains with. ``launch.run --agent=A``
# starts from RECIPES[A] (its budget flags then set num_trajectories and
# max_episode_steps), so ``npg.train(..., config=RECIPES[A])`` runs the same learner.
# The measured effect of each recipe's values is recorded in results/README.md.
PAPER_NPG = NPGConfig()  # The paper's baseline: mjrl's NPG on the sparse reward.
PAPER_TDRL = NPGConfig()  # The paper's T-DRL: the same NPG on Eq. 6's pose reward.
# T-DRL with DART demonstrations: 1000 demonstrations with sigma 0.02 (200 k environment
# steps), cloned for 30 epochs with a cosine-decayed rate into a 256-256 policy on inputs
# standardised with a std floor of 0.1, then a policy std below the DART noise with room
# to shrink (cloning keeps the std; a larger one buries the cloned behaviour in noise, so
# NPG's batches hold few successes). The clone's failures are a matter of precision (the
# arm's actuators are force motors, so a small action error is a missed grasp), which
# data, width and the decayed rate buy together; a 256-256 policy overfits 400
# demonstrations. The policy also observes the expert's grasp plan: a clone that has to
# learn where the expert switches grasps misses in a window around each switch.
# The RL phase then takes hand_dapg's step size and demo weight (delta 0.1, lambda0 0.01):
# the demo term's weight relative to the batch, lambda0 * N_demo / N_batch, is 0.1 at the
# quick preset's 96-episode batches, where lambda0 0.1 pinned the policy to its clone.
# results/README.md has the runs behind each value.
DART_DAPG = NPGConfig(num_demonstrations=1000, demonstration_noise=0.02, bc_epochs=30,
                      observe_expert_plan=True, bc_cosine_decay=True, bc_input_std_floor=0.1,
                      policy_hidden_sizes=(256, 256), init_log_std=-4.0, min_log_std=-5.0,
                      normalized_step_size=0.1, demo_weight_initial=0.01)
RECIPES = {"npg": PAPER_NPG, "tdrl": PAPER_TDRL, "tdrl_dapg": DART_DAPG}
# NPG on dm_control suite tasks at budgets of some 1e5 environment steps: TRPO-sized
# batches (two 1000-step episodes, so ~150 updates in 300 k steps where mjrl's 200-episode
# batches would make one), gamma 0.99 and lambda 0.95 for the suite's dense rewards, ten
# passes of the value fit over each small batch, and sb3-contrib TRPO's step: its KL limit
# of 0.01 (delta 0.02) and Fisher damping of 0.1, with the KL counted per action dimension
# as it counts it (its Gaussian KL is the mean over the action's dimensions), so a
# six-dimensional task steps six times as far in total KL as a one-dimensional one; counted
# in total (delta 0.03), the policy std hardly shrank on the six-dimensional tasks and NPG
# learned at about half TRPO's rate. Ten CG iterations, not TRPO's 15: with 15, cheetah-run
# learned less over three seeds. From 2,000 samples the Fisher's small eigenvalues are
# noise, and mjrl's damping of 1e-4 lets them steer the step.
# The value function fits TRPO's lambda-returns: from two episodes, Monte-Carlo returns
# leave the baseline too noisy to follow the policy (cartpole-swingup and cheetah-run learn
# markedly faster on lambda-returns). It reads the raw observation alone and fits raw
# targets, as sb3-contrib TRPO's critic does: fed the same batches, with time features,
# inputs clipped at +-10 and targets rescaled to the returns' RMS it explained less of the
# returns' variance than sb3's on every seed, and without all three it matched; no task
# scored lower without them. The weights start LeCun-normal: sb3-contrib's orthogonal
# initialisation (weight_init) was level on cheetah-run and lower on walker-walk and
# cartpole-swingup.
# Both networks read observations standardised by their running mean and std
# (normalize_observations), where sb3-contrib's TRPO reads them raw: the suite's joint
# velocities are an order of magnitude larger than its positions, and with the running
# standardisation walker-walk and cheetah-run learned faster over 20 seeds each
# (cartpole-swingup level).
# bench/README.md ('Learning') has the runs against sb3-contrib's TRPO behind each value.
DMC_NPG = NPGConfig(normalized_step_size=0.02, fvp_damping=0.1, kl_per_action_dimension=True,
                    discount=0.99, gae_lambda=0.95, value_epochs=10, value_batch_size=128,
                    value_targets="lambda_return", value_time_features=False,
                    observation_clip=float("inf"), scale_value_targets=False,
                    normalize_observations=True)
DMC_RECIPES = {"npg": DMC_NPG}


def recipe(agent: str, dmc: bool = False) -> NPGConfig:
    """The learner config ``agent`` starts from: ``DMC_RECIPES`` on dm_control suite tasks."""
    return DMC_RECIPES[agent] if dmc and agent in DMC_RECIPES else RECIPES[agent]
