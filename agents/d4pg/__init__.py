"""D4PG (Barth-Maron et al., 2018): categorical distributional critic, deterministic policy, risk-aware actor."""
from agents.d4pg.builder import D4PGBuilder
from agents.d4pg.config import D4PGConfig

__all__ = ["D4PGBuilder", "D4PGConfig"]
