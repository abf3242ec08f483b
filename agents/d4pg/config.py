"""D4PG hyperparameters; defaults and their sources are listed in agents/d4pg/README.md."""
import dataclasses
from typing import Optional


@dataclasses.dataclass(frozen=True)
class D4PGConfig:
  """Every hyperparameter of the D4PG agent."""
  policy_hidden_sizes: tuple[int, ...] = (400, 300)
  """Hidden layer sizes of the policy network (SDPG paper, shared by both agents)."""
  critic_hidden_sizes: tuple[int, ...] = (400, 300)
  """Hidden layer sizes of the critic network on (o, a) (SDPG paper)."""
  network: str = "mlp"
  """Torso kind: "mlp" (ReLU, the paper) or "layernorm_mlp" (Acme's control-suite networks)."""
  num_atoms: int = 51
  """Atoms of the categorical return distribution (D4PG paper, Acme)."""
  vmin: float = -150.0
  """Lowest atom of the support (Acme's control-suite value)."""
  vmax: float = 150.0
  """Highest atom of the support (Acme's control-suite value)."""
  policy_learning_rate: float = 1e-4
  """Adam learning rate of the policy (Acme, SDPG paper)."""
  critic_learning_rate: float = 1e-4
  """Adam learning rate of the critic (Acme, SDPG paper)."""
  batch_size: int = 256
  """Transitions per update (Acme, SDPG paper)."""
  sigma: float = 0.3
  """Std of the Gaussian exploration noise on canonical actions (Acme, SDPG paper)."""
  discount: float = 0.99
  """Per-step discount gamma (Acme, SDPG paper)."""
  n_step: int = 5
  """Steps of the n-step return (Acme)."""
  target_update_period: int = 100
  """Hard copy of online to target parameters every this many updates (Acme); ignored when target_update_tau is set."""
  target_update_tau: Optional[float] = None
  """If set, soft (Polyak) target updates with this rate every update instead of periodic copies."""
  dqda_clipping: Optional[float] = 1.0
  """Clip dQ/da to L2 norm c in the DPG loss (rlax.dpg_loss; Acme clipping=True is c = 1); None disables."""
  max_replay_size: int = 1_000_000
  """Replay capacity (Acme, SDPG paper)."""
  min_replay_size: int = 1000
  """Transitions stored before learning starts (Acme)."""
  clipped_support_warning: float = 0.05
  """Warn when the mean fraction of target mass clipped at the support's ends stays above this."""

  def __post_init__(self):
    if self.vmin >= self.vmax:
      raise ValueError(f"vmin ({self.vmin}) must be below vmax ({self.vmax})")
    if self.num_atoms < 2:
      raise ValueError(f"num_atoms must be >= 2, got {self.num_atoms}")
