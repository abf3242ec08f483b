"""The agents of the toolkit, by name: what ``--agent`` accepts."""
from agents.d4pg import D4PGBuilder, D4PGConfig
from agents.sdpg import SDPGBuilder, SDPGConfig
from agents.d4pg import config as d4pg_config
from agents.sdpg import config as sdpg_config

AGENTS = {"sdpg": (SDPGBuilder, SDPGConfig), "d4pg": (D4PGBuilder, D4PGConfig)}


def make_builder(name: str, config=None):
  """The builder of agent ``name`` with ``config`` (the agent's default config when None)."""
  if name not in AGENTS:
    raise ValueError(f"unknown agent {name!r}; allowed: {', '.join(AGENTS)}")
  builder_cls, config_cls = AGENTS[name]
  return builder_cls(config if config is not None else config_cls())


PRESETS = {"sdpg": sdpg_config.PRESETS, "d4pg": d4pg_config.PRESETS}
"""Named agent configs: ``"control"`` (the Control Suite recipe, each config's defaults) and ``"paper"``."""
