"""The single-process training driver and the builder interface that agents implement."""
from sdpg_control.experiments.builder import AgentBuilder, ReturnDistribution

__all__ = ["AgentBuilder", "ReturnDistribution"]
