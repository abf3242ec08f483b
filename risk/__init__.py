"""Risk measures of return distributions (higher is better), pure jnp, reusable by any agent.

    import risk
    measure = risk.parse("cvar0.1")
    measure.from_samples(z)                 # z[..., N], any order
    measure.from_quantiles(q)               # q[..., N] at tau_hat_i = (2i - 1) / (2N)
    measure.from_categorical(probs, atoms)  # probs[..., K], atoms[K] ascending
    levels = risk.parse("cvar:0.05..1")     # a RiskRange: one level per example, for a conditioned actor
    levels.from_samples(z, level)           # level[...] broadcast against z[..., N]

Depends on jax (and numpy for the episode report) only. See risk/README.md for the conventions.
"""
from risk import distortions, measures
from risk.report import episode_risk_report, format_report
from risk.spec import RANGE_KINDS, RiskMeasure, RiskRange, allowed_specs, parse

__all__ = ["RANGE_KINDS", "RiskMeasure", "RiskRange", "allowed_specs", "distortions", "episode_risk_report",
           "format_report", "measures", "parse"]
