"""Shared haiku building blocks (the only haiku outside ``agents/*/networks.py``)."""
from sdpg_control.networks.mlp import LayerNormMLP, MLP, make_torso, NETWORK_KINDS

__all__ = ["LayerNormMLP", "MLP", "make_torso", "NETWORK_KINDS"]
