"""SDPG (Singh, Lee & Chen): a generator critic of return samples, quantile Huber loss, risk-aware actor."""
from agents.sdpg.builder import SDPGBuilder, generate_return_samples
from agents.sdpg.config import SDPGConfig

__all__ = ["SDPGBuilder", "SDPGConfig", "generate_return_samples"]
