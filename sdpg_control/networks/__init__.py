"""Shared haiku building blocks (the only haiku outside ``agents/*/networks.py``)."""
from sdpg_control.networks.linear import Linear, matmul
from sdpg_control.networks.mlp import LayerNormMLP, MLP, make_torso, NETWORK_KINDS

__all__ = ["Linear", "matmul", "LayerNormMLP", "MLP", "make_torso", "NETWORK_KINDS"]
