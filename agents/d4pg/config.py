"""D4PG hyperparameters; defaults (the Control Suite recipe) and their sources are listed in agents/d4pg/README.md."""
import dataclasses
from typing import ClassVar, Optional

from sdpg_control.networks import NETWORK_KINDS
from sdpg_control.validation import (REPLAY_RELATIONS, Choice, Float, Int, Optional as Maybe, Relation, Sizes,
                                     Validated, setting)


@dataclasses.dataclass(frozen=True)
class D4PGConfig(Validated):
  """Every hyperparameter of the D4PG agent. Its defaults are the Control Suite recipe; ``PRESETS["paper"]`` is the
  SDPG paper's D4PG."""
  policy_hidden_sizes: tuple[int, ...] = setting((256, 256), Sizes())
  """Hidden layer sizes of the policy network."""
  critic_hidden_sizes: tuple[int, ...] = setting((256, 256), Sizes())
  """Hidden layer sizes of the critic network on (o, a)."""
  network: str = setting("layernorm_mlp", Choice(NETWORK_KINDS))
  """Torso kind of both networks: "mlp" (ReLU, the paper) or "layernorm_mlp" (Acme's control-suite networks)."""
  num_critics: int = setting(1, Choice((1, 2)))
  """Categorical critics trained side by side. 2 is clipped double Q for a categorical critic: each learns toward the
  target whose CDF is the pointwise maximum of the two target critics' CDFs (on a shared support, the distribution
  whose quantile function is the pointwise minimum of theirs: TD3's pessimistic target quantile by quantile, as
  SDPG's ``num_critics=2``), and the actor and evaluation use their equal-weight mixture. It doubles the critic's
  cost. 1 (Acme's D4PG) by default until its effect on learning is measured."""
  num_atoms: int = setting(51, Int(low=2, high=10_001))
  """Atoms of the categorical return distribution (D4PG paper, Acme)."""
  vmin: float = setting(-150.0, Float())
  """Lowest atom of the support (Acme's control-suite value)."""
  vmax: float = setting(250.0, Float())
  """Highest atom of the support: Acme's 150 holds returns up to 100 (rewards in [0, 1] per step, discount 0.99);
  at action repeat 2 a step earns up to 2 and returns reach 200, hence 250 (the same margin of 50), kept at the
  recipe's action repeat 1 (its measured runs used 250; the support then holds both repeats)."""
  policy_learning_rate: float = setting(3e-4, Float(low=0.0, high=1.0, low_open=True))
  """Adam learning rate of the policy."""
  critic_learning_rate: float = setting(3e-4, Float(low=0.0, high=1.0, low_open=True))
  """Adam learning rate of the critic."""
  batch_size: int = setting(256, Int(low=1, high=65_536))
  """Transitions per update (Acme, SDPG paper)."""
  sigma: float = setting(0.2, Float(low=0.0))
  """Std of the Gaussian exploration noise on canonical actions."""
  discount: float = setting(0.99, Float(low=0.0, high=1.0))
  """Per-step (per agent step) discount gamma."""
  n_step: int = setting(3, Int(low=1, high=1000))
  """Steps of the n-step return."""
  target_update_period: int = setting(100, Int(low=1))
  """Hard copy of online to target parameters every this many updates (Acme); ignored when target_update_tau is set."""
  target_update_tau: Optional[float] = setting(0.005, Maybe(Float(low=0.0, high=1.0, low_open=True)))
  """If set, soft (Polyak) target updates with this rate every update instead of periodic copies."""
  policy_delay: int = setting(1, Int(low=1, high=1000))
  """d: the actor step (and the Polyak target updates) run at every d-th update, the critic at every update (TD3's
  policy delay, 2 in TD3 and SBX); 1 updates all of them every time. Periodic copies keep their own period."""
  dqda_clipping: Optional[float] = setting(1.0, Maybe(Float(low=0.0, low_open=True)))
  """Clip dQ/da to L2 norm c in the DPG loss (rlax.dpg_loss; Acme clipping=True is c = 1); None disables."""
  pre_tanh_bound: float = setting(3.0, Float(low=0.0, low_open=True))
  """|u| of the policy's pre-tanh output beyond which the saturation penalty acts (tanh(3) = 0.995)."""
  pre_tanh_penalty: float = setting(1.0, Float(low=0.0))
  """Weight of sum_a relu(|u| - pre_tanh_bound)^2 in the actor loss (sdpg_control.saturation); 0 disables."""
  max_replay_size: int = setting(1_000_000, Int(low=1, high=20_000_000))
  """Replay capacity (Acme, SDPG paper)."""
  min_replay_size: int = setting(1000, Int(low=1))
  """Transitions stored before learning starts (Acme)."""
  clipped_support_warning: float = setting(0.05, Float(low=0.0, high=1.0))
  """Warn when the mean fraction of target mass clipped at the support's ends stays above this."""

  RELATIONS: ClassVar[tuple] = (Relation(("vmin", "vmax"), lambda c: c.vmin < c.vmax, "vmin < vmax"),
                                 *REPLAY_RELATIONS)


PRESETS = {
    "control": D4PGConfig(),
    # The SDPG paper's D4PG baseline (400-300 ReLU, Adam 1e-4, exploration 0.3) with Acme's n-step 5 and periodic
    # target copies, and no saturation penalty: the defaults before the recipe.
    "paper": D4PGConfig(policy_hidden_sizes=(400, 300), critic_hidden_sizes=(400, 300), network="mlp",
                        vmax=150.0, policy_learning_rate=1e-4, critic_learning_rate=1e-4, sigma=0.3, n_step=5,
                        target_update_tau=None, pre_tanh_penalty=0.0),
}
