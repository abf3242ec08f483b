"""SDPG hyperparameters; defaults and their sources are listed in agents/sdpg/README.md."""
import dataclasses
from typing import Optional

NOISE_LAYERS = (1, 2)
NOISE_MODES = ("add", "concat")
NORMALIZATIONS = ("none", "layernorm")


@dataclasses.dataclass(frozen=True)
class SDPGConfig:
  """Every hyperparameter of the SDPG agent."""
  policy_hidden_sizes: tuple[int, ...] = (400, 300)
  """Hidden layer sizes of the policy network (paper, Section 4)."""
  critic_hidden_sizes: tuple[int, int] = (400, 300)
  """The generator critic's two hidden layers: observation-only first layer, then (h1, a, noise) (authors' code)."""
  network: str = "mlp"
  """Policy torso kind: "mlp" (ReLU, the paper) or "layernorm_mlp" (Acme's)."""
  num_samples: int = 51
  """n, the return samples generated per (o, a) for the loss and the actor (paper, Section 4)."""
  noise_dim: int = 1
  """Dimension of each noise sample q ~ N(0, I) (authors' code: one scalar per sample)."""
  noise_layer: int = 2
  """Critic layer the noise enters: 2 (authors' code, with the action) or 1 (with the observation)."""
  noise_mode: str = "add"
  """"add": its own linear map added to the layer's pre-activation (authors' code); "concat": one linear map of the
  concatenated inputs (the same function class, initialised with the concatenation's fan-in)."""
  normalization: str = "none"
  """"none" (authors' code) or "layernorm" after each hidden linear layer of the critic and the policy."""
  policy_learning_rate: float = 1e-4
  """Adam learning rate alpha of the actor (paper)."""
  critic_learning_rate: float = 1e-4
  """Adam learning rate beta of the critic (paper)."""
  batch_size: int = 256
  """M, transitions per update (paper)."""
  sigma: float = 0.3
  """Exploration constant delta: std of Gaussian noise on canonical actions (paper)."""
  discount: float = 0.99
  """Per-step discount gamma (authors' code)."""
  n_step: int = 5
  """Steps of the n-step return (authors' code, as D4PG)."""
  target_update_tau: float = 0.001
  """Soft target update rate per learner step (authors' code)."""
  dqda_clipping: Optional[float] = None
  """None (the paper): the actor differentiates rho(G(q | o, pi(o))) end to end. A number: each transition's action
  gradient d rho / d a is clipped to that L2 norm first (as Acme's D4PG, rlax.dpg_loss); an option, not the paper."""
  huber_threshold: float = 1.0
  """zeta of the quantile Huber loss (paper)."""
  max_replay_size: int = 1_000_000
  """Replay capacity R (paper; 2e5 for its Pendulum and LunarLander)."""
  min_replay_size: int = 1000
  """Transitions stored before learning starts (ours, as Acme's D4PG)."""

  def __post_init__(self):
    if self.num_samples < 1:
      raise ValueError(f"num_samples must be >= 1, got {self.num_samples}")
    if self.noise_dim < 1:
      raise ValueError(f"noise_dim must be >= 1, got {self.noise_dim}")
    if self.noise_layer not in NOISE_LAYERS:
      raise ValueError(f"noise_layer must be one of {NOISE_LAYERS}, got {self.noise_layer}")
    if self.noise_mode not in NOISE_MODES:
      raise ValueError(f"noise_mode must be one of {NOISE_MODES}, got {self.noise_mode!r}")
    if self.normalization not in NORMALIZATIONS:
      raise ValueError(f"normalization must be one of {NORMALIZATIONS}, got {self.normalization!r}")
    if len(self.critic_hidden_sizes) != 2:
      raise ValueError(f"critic_hidden_sizes must have two sizes, got {self.critic_hidden_sizes}")
    if self.dqda_clipping is not None and not self.dqda_clipping > 0.0:
      raise ValueError(f"dqda_clipping must be None or > 0, got {self.dqda_clipping}")
    if not 0.0 < self.target_update_tau <= 1.0:
      raise ValueError(f"target_update_tau must be in (0, 1], got {self.target_update_tau}")
