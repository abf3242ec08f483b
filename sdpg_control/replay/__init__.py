"""Replay: the ring buffer, the n-step adder and the rate limiter."""
from sdpg_control.replay.adder import NStepAdder
from sdpg_control.replay.buffer import ReplayBuffer
from sdpg_control.replay.rate_limiter import RateLimiter

__all__ = ["NStepAdder", "ReplayBuffer", "RateLimiter"]
