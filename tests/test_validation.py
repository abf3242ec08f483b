"""Every field of every config declares what it accepts; an out-of-range value of each is refused by name."""
import dataclasses

import pytest

import agents
from sdpg_control import validation
from sdpg_control.experiments import ExperimentConfig, override_config
from sdpg_control.experiments import config as experiment_config
from sdpg_control.validation import Check, Choice, ConfigError, Float, Int, Optional, Sizes

CONFIGS = [agents.AGENTS["sdpg"][1], agents.AGENTS["d4pg"][1], ExperimentConfig]
BASE = {ExperimentConfig: ExperimentConfig(task="cartpole_balance")}


def _default(cls):
  return BASE.get(cls) or cls()


def bad_values(rule):
  """Values that ``rule`` must refuse, derived from the rule itself."""
  if isinstance(rule, Optional):
    return bad_values(rule.rule)
  if isinstance(rule, Int):
    out = [1.5, True, "3"]
    if rule.low is not None:
      out.append(rule.low - 1)
    if rule.high is not None:
      out.append(rule.high + 1)
    return out
  if isinstance(rule, Float):
    out = [float("nan"), float("inf"), "x"]
    if rule.low is not None:
      out.append(rule.low if rule.low_open else rule.low - 1.0)
    if rule.high is not None:
      out.append(rule.high if rule.high_open else rule.high + 1.0)
    return out
  if isinstance(rule, Choice):
    return ["no-such-choice"]
  if isinstance(rule, Sizes):
    out = [(0,), (16, -1), [16, 16], (), (rule.max_size + 1,)]
    if rule.max_len is not None:
      out.append((8,) * (rule.max_len + 1))
    return out
  if isinstance(rule, Check):
    return ["no-such-thing"]
  raise AssertionError(f"no bad values for {rule!r}: add them here")


FIELD_CASES = [(cls, f.name) for cls in CONFIGS for f in dataclasses.fields(cls)]


@pytest.mark.parametrize("cls, name", FIELD_CASES, ids=[f"{c.__name__}.{n}" for c, n in FIELD_CASES])
def test_every_field_refuses_each_bad_value_by_name(cls, name):
  rule = validation.rule_of(cls, name)
  values = bad_values(rule)
  assert values
  for value in values:
    with pytest.raises(ConfigError) as info:
      dataclasses.replace(_default(cls), **{name: value})
    message = str(info.value)
    assert f"{cls.__name__}.{name} = {value!r} is not allowed; allowed: " in message, message
    assert "\n" not in message


@pytest.mark.parametrize("agent", sorted(agents.PRESETS))
def test_defaults_and_presets_pass(agent):
  config_cls = agents.AGENTS[agent][1]
  assert agents.PRESETS[agent]["control"] == config_cls()
  for preset in agents.PRESETS[agent].values():
    validation.validate(preset)
  for name, preset in experiment_config.PRESETS.items():
    dataclasses.replace(BASE[ExperimentConfig], **preset)


def test_relations_name_both_fields():
  config_cls = agents.AGENTS["sdpg"][1]
  with pytest.raises(ConfigError, match=r"batch_size = 512, min_replay_size = 100 is not allowed; allowed: "
                                        r"min_replay_size >= batch_size"):
    config_cls(batch_size=512, min_replay_size=100)
  with pytest.raises(ConfigError, match="max_replay_size >= min_replay_size"):
    config_cls(min_replay_size=5000, max_replay_size=2000)
  with pytest.raises(ConfigError, match="vmin < vmax"):
    agents.AGENTS["d4pg"][1](vmin=10.0, vmax=-10.0)


def test_command_line_overrides_are_checked_by_the_same_rules():
  config = agents.AGENTS["d4pg"][1]()
  with pytest.raises(ValueError, match=r"D4PGConfig.sigma = -1.0 is not allowed; allowed: a finite number >= 0"):
    override_config(config, "sigma=-1")
  with pytest.raises(ValueError, match=r"D4PGConfig.batch_size = -5 is not allowed; allowed: an int >= 1"):
    override_config(config, "batch_size=-5,min_replay_size=100")


def test_a_field_without_a_rule_is_refused():
  @dataclasses.dataclass(frozen=True)
  class Sloppy(validation.Validated):
    ok: int = validation.setting(1, Int(low=0))
    forgot: int = 3

  with pytest.raises(TypeError, match="Sloppy.forgot declares no rule"):
    Sloppy()
