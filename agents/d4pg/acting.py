"""D4PG policies: behaviour (Gaussian exploration, sigma on the canonical action) and evaluation (deterministic)."""
from agents.d4pg.config import D4PGConfig
from agents.d4pg.networks import D4PGNetworks
from sdpg_control import policies


def make_behaviour_policy(networks: D4PGNetworks, config: D4PGConfig):
  return policies.behaviour_policy(networks.policy_apply, config.sigma)


def make_evaluation_policy(networks: D4PGNetworks):
  return policies.evaluation_policy(networks.policy_apply)
