"""SDPG policies: behaviour (Gaussian exploration, delta on the canonical action) and evaluation (deterministic)."""
from agents.sdpg.config import SDPGConfig
from agents.sdpg.networks import SDPGNetworks
from sdpg_control import policies


def make_behaviour_policy(networks: SDPGNetworks, config: SDPGConfig):
  return policies.behaviour_policy(networks.policy_apply, config.sigma)


def make_evaluation_policy(networks: SDPGNetworks):
  return policies.evaluation_policy(networks.policy_apply)
