"""SDPG hyperparameters; defaults (the Control Suite recipe) and their sources are listed in agents/sdpg/README.md."""
import dataclasses
from typing import ClassVar, Optional

from sdpg_control.networks import NETWORK_KINDS
from sdpg_control.validation import (REPLAY_RELATIONS, Choice, Float, Int, Optional as Maybe, Relation, Sizes,
                                     Validated, setting)

NOISE_LAYERS = (1, 2)
ACTION_LAYERS = (1, 2)
NUM_CRITICS = (1, 2)
NOISE_MODES = ("add", "concat")
NORMALIZATIONS = ("none", "layernorm")
ACTOR_GENERATORS = ("all", "first")
QUANTILE_LEVELS = ("rank", "noise")
ACTOR_LEVELS = ("samples", "distorted")


@dataclasses.dataclass(frozen=True)
class SDPGConfig(Validated):
  """Every hyperparameter of the SDPG agent. Its defaults are the Control Suite recipe; ``PRESETS["paper"]`` is the
  paper's (and the authors' code's) settings."""
  policy_hidden_sizes: tuple[int, ...] = setting((256, 256), Sizes())
  """Hidden layer sizes of the policy network."""
  critic_hidden_sizes: tuple[int, int] = setting((256, 256), Sizes(2, 2))
  """The generator critic's two hidden layers: first (o) or (o, a) (``action_layer``), then (h1, [a,] noise)."""
  network: str = setting("layernorm_mlp", Choice(NETWORK_KINDS))
  """Policy torso kind: "mlp" (ReLU, the paper) or "layernorm_mlp" (Acme's)."""
  num_samples: int = setting(51, Int(low=1, high=10_001))
  """n, the return samples generated per (o, a) for the loss and the actor (paper, Section 4)."""
  noise_dim: int = setting(1, Int(low=1, high=1024))
  """Dimension of each noise sample q ~ N(0, I) (authors' code: one scalar per sample)."""
  noise_layer: int = setting(2, Choice(NOISE_LAYERS))
  """Critic layer the noise enters: 2 (authors' code, with the action) or 1 (with the observation)."""
  action_layer: int = setting(1, Choice(ACTION_LAYERS))
  """Critic layer the action enters: 2 (authors' code: the observation alone at layer 1) or 1 (concatenated with
  the observation, as D4PG's, TD3's and SAC's critics), so Q is two non-linear layers deep in the action."""
  num_critics: int = setting(2, Choice(NUM_CRITICS))
  """K, the generators trained side by side. 2 is clipped double Q for a sample critic: each generator is trained on
  the Bellman samples of the elementwise minimum of the two target generators' sorted samples (TD3's and SAC's
  pessimistic target, quantile by quantile), and the actor and evaluation use the pooled 2n samples (their mixture).
  It doubles the critic's cost."""
  actor_generators: str = setting("all", Choice(ACTOR_GENERATORS))
  """Which generators' samples the actor's risk measure reads when K > 1: "all" (the pooled K n samples, their
  mixture) or "first" (generator 0's n samples, as TD3's actor reads its first critic only: the other generators are
  not evaluated in the actor step, which saves their forward and backward passes there). Evaluation and the critic's
  target are unchanged. Identical for K = 1."""
  target_drop: int = setting(0, Int(low=0, high=10_000))
  """d, TQC's truncation (Kuznetsov et al. 2020) instead of the minimum: the K generators' n target samples each are
  pooled, and the K d largest of the K n are dropped; every generator regresses on the K (n - d) left. 0: the
  clipped minimum above (K = 2) or all n samples (K = 1). TQC drops 2 of 25 atoms per critic (8%); 4 of 51 is the
  same share."""
  noise_mode: str = setting("concat", Choice(NOISE_MODES))
  """"add": its own linear map added to the layer's pre-activation, each map initialised with its own fan-in
  (authors' code); "concat": the same function class, initialised as one linear map of the concatenated inputs (so
  the action and noise weights are as small as the observation features' and the initial action gradient depends
  on the state)."""
  noise_features: int = setting(0, Int(low=0, high=1024))
  """0 (the paper): the noise q enters the critic as it is. K > 0: each scalar noise sample enters as K cosine
  features ``cos(pi k Phi(q))``, k = 1..K, of its quantile level ``Phi(q)`` (the normal CDF), through a [K, H] map:
  IQN's quantile embedding (Dabney et al. 2018, K = 64), which lets the generator bend at a small quantile level
  (a rare penalty) where a linear map of q makes it nearly affine in q. Needs ``noise_dim = 1``."""
  value_scale: float = setting(1.0, Float(low=0.0, low_open=True))
  """s: the generator's output layer is read in units of s (z = s * (w3 . h + b3)), a fixed value normalisation,
  not a change of the loss; 1 is the paper. Adam moves each weight by about its learning rate per update whatever
  the gradient's size, so s scales how far an update can move a sample in return units. Measured on the one-state
  chain's fixed target (docs/risk_tradeoff.md): s = 10 did not make the rare tail ten times faster (with
  noise_mode=add about as much as a 3.3 times larger learning rate; with concat nothing); with add, s = 100 put a
  tail under the samples within 1k updates (CVaR-0.1 -1.1 to 1.5 against the law's -9.10) and s = 1000 overshot it
  (-5.9 to -30.6, the mean between -1.6 and 9.4 against 2.66), where ten times the learning rate did nothing: the
  samples' spread at the start, not the step, is what s changes there; on the bootstrapped chain s = 100 ended at
  CVaR-0.1 -11.67 against the truth's -31.15 (add alone 15.03). The wide start reaches the tail, and the paper's
  rank levels pull the samples back out of it (``quantile_levels``): with noise levels add reaches the truth with
  s = 1 (-32.55) and with s = 100 (-28.25). Not measured in the learning benchmark."""
  quantile_levels: str = setting("rank", Choice(QUANTILE_LEVELS))
  """The level tau each generated sample is regressed at in the quantile Huber loss. "rank" (the paper, Equation
  12): the i-th smallest of the n samples gets tau_hat_i = (2i - 1) / (2n). "noise": each sample gets the level of
  its own noise, tau = Phi(q) (the normal CDF; IQN's sampled levels, Dabney et al. 2018). With random noise a
  sample's rank is random given its q (E[tau_hat | Phi(q) = u] = 1 / (2n) + (1 - 1/n) u), so under "rank" the loss
  is minimised by G(q) = F^-1(1 / (2n) + (1 - 1/n) Phi(q)), not the return law's quantile function F^-1(Phi(q)): the
  generated law loses the mass below level 1/(2n) at each end and is pulled towards the middle (a penalty of
  probability p keeps about p - 1/(2n) of it), where "noise" has F^-1(Phi(q)) as its minimiser. Needs
  ``noise_dim = 1``; the loss no longer counts ranks."""
  actor_levels: str = setting("samples", Choice(ACTOR_LEVELS))
  """How the actor reads its risk measure rho. "samples" (the paper): rho of the n samples at standard-normal noise,
  weighted by rank (CVaR-0.1 of 51 samples rests on about 5). "distorted": with ``quantile_levels = "noise"`` the
  generator is the return law's quantile function of Phi(q), so the actor draws its noise at IQN's distorted
  levels, q' = Phi^-1(beta(Phi(q))) with beta = g^-1 of the measure (CVaR-alpha: alpha Phi(q)), and rho is the mean
  of the n samples there: all n lie where the measure weighs (for CVaR-0.1, 51 samples in the lowest tenth).
  Needs a distorted expectation (neutral, cvar, var, wang, pow, cpw); the actor's ``q_mean`` in learner.csv is
  then rho's estimate too (no sample is drawn at the undistorted levels)."""
  normalization: str = setting("layernorm", Choice(NORMALIZATIONS))
  """"none" (authors' code) or "layernorm" after the critic's per-transition hidden layer (and the policy's layers
  with network="mlp"); the per-sample layer stays un-normalised, on the fast chunked head."""
  policy_learning_rate: float = setting(3e-4, Float(low=0.0, high=1.0, low_open=True))
  """Adam learning rate alpha of the actor."""
  critic_learning_rate: float = setting(3e-4, Float(low=0.0, high=1.0, low_open=True))
  """Adam learning rate beta of the critic."""
  batch_size: int = setting(256, Int(low=1, high=65_536))
  """M, transitions per update (paper)."""
  sigma: float = setting(0.2, Float(low=0.0))
  """Exploration constant delta: std of Gaussian noise on canonical actions."""
  target_policy_noise: float = setting(0.0, Float(low=0.0))
  """Std of the Gaussian noise added to the target policy's canonical action in the critic's target, which is then
  clipped to [-1, 1] (TD3's target policy smoothing: the target averages the critic over nearby actions, so the actor
  cannot exploit a narrow peak of the critic's error); 0 disables."""
  target_noise_clip: float = setting(0.5, Float(low=0.0))
  """The smoothing noise is clipped to [-c, c] before it is added (TD3: 0.5)."""
  discount: float = setting(0.99, Float(low=0.0, high=1.0))
  """Per-step (per agent step) discount gamma (authors' code)."""
  n_step: int = setting(3, Int(low=1, high=1000))
  """Steps of the n-step return."""
  target_update_tau: float = setting(0.005, Float(low=0.0, high=1.0, low_open=True))
  """Soft target update rate per learner step."""
  policy_delay: int = setting(1, Int(low=1, high=1000))
  """d: the actor step and the target updates run at every d-th update, the critic at every update (TD3's policy
  delay, 2 in TD3 and SBX); 1 updates all three every time. d > 1 also slows the targets d-fold per frame."""
  dqda_clipping: Optional[float] = setting(1.0, Maybe(Float(low=0.0, low_open=True)))
  """None (the paper): the actor differentiates rho(G(q | o, pi(o))) end to end. A number: each transition's action
  gradient d rho / d a is clipped to that L2 norm first (as Acme's D4PG, rlax.dpg_loss)."""
  pre_tanh_bound: float = setting(3.0, Float(low=0.0, low_open=True))
  """|u| of the policy's pre-tanh output beyond which the saturation penalty acts (tanh(3) = 0.995)."""
  pre_tanh_penalty: float = setting(1.0, Float(low=0.0))
  """Weight of sum_a relu(|u| - pre_tanh_bound)^2 in the actor loss (sdpg_control.saturation); 0 disables."""
  huber_threshold: float = setting(1.0, Float(low=0.0, low_open=True))
  """zeta of the quantile Huber loss (paper)."""
  max_replay_size: int = setting(1_000_000, Int(low=1, high=20_000_000))
  """Replay capacity R (paper; 2e5 for its Pendulum and LunarLander)."""
  min_replay_size: int = setting(1000, Int(low=1))
  """Transitions stored before learning starts (ours, as Acme's D4PG)."""

  RELATIONS: ClassVar[tuple] = REPLAY_RELATIONS + (
      Relation(("target_drop", "num_samples"), lambda c: c.target_drop < c.num_samples,
               "num_samples > target_drop (each generator keeps at least one target sample)"),
      Relation(("noise_features", "noise_dim"), lambda c: c.noise_features == 0 or c.noise_dim == 1,
               "noise_dim = 1 when noise_features > 0 (the cosine features embed one scalar quantile level)"),
      Relation(("quantile_levels", "noise_dim"), lambda c: c.quantile_levels == "rank" or c.noise_dim == 1,
               "noise_dim = 1 when quantile_levels = 'noise' (a sample's level is the CDF of its scalar noise)"),
      Relation(("actor_levels", "quantile_levels"),
               lambda c: c.actor_levels == "samples" or c.quantile_levels == "noise",
               "quantile_levels = 'noise' when actor_levels = 'distorted' (only then is G(q) the quantile function "
               "of Phi(q))"),)


PRESETS = {
    "control": SDPGConfig(),
    # The paper (Section 4) and the authors' code: 400-300 ReLU, Adam 1e-4, exploration 0.3, n-step 5, tau 0.001,
    # no normalisation, the authors' critic (the action at layer 2, one generator) and its initialisation, no
    # gradient clipping, no saturation penalty.
    "paper": SDPGConfig(policy_hidden_sizes=(400, 300), critic_hidden_sizes=(400, 300), network="mlp",
                        action_layer=2, num_critics=1, noise_mode="add", normalization="none", policy_learning_rate=1e-4,
                        critic_learning_rate=1e-4, sigma=0.3, n_step=5, target_update_tau=0.001, dqda_clipping=None,
                        pre_tanh_penalty=0.0),
}
