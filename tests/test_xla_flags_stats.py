"""benchmarks/xla_flags_stats.py (behind xla_flags_update.py): the options' syntax, their environment, what XLA
compiled, and the ratios, by hand."""
import pytest

import benchmark_modules

stats = benchmark_modules.load("xla_flags_stats.py", "xla_flags_stats")

HLO = '''HloModule jit_update
  %ynn_fusion.1 = f32[64,256]{1,0} fusion(%a, %w), kind=kCustom, calls=%f1, metadata={op_name="jit(update)/linear/dot_general" stack_frame_id=367}, backend_config={"fusion_config":{"kind":"__ynn_fusion"}}
  %ynn_fusion.2 = f32[64,256]{1,0} fusion(%b, %w), kind=kCustom, calls=%f2, metadata={op_name="x" stack_frame_id=3}, backend_config={"fusion_config":{"kind":"__ynn_fusion"}}
  %xnn_fusion.3 = f32[64,51]{1,0} fusion(%c, %v), kind=kCustom, calls=%f3, backend_config={"fusion_config":{"kind":"__xnn_fusion"}}
'''


def test_options_syntax():
  assert stats.parse_options("a=; b=--x=1 --y=2 ;") == {"a": "", "b": "--x=1 --y=2"}
  with pytest.raises(ValueError, match="name=flags"):
    stats.parse_options("a=;b")
  with pytest.raises(ValueError, match="repeated"):
    stats.parse_options("a=;a=--x=1")


def test_option_env_appends_to_the_inherited_flags():
  assert stats.option_env("--x=1", {"XLA_FLAGS": "--y=2"})["XLA_FLAGS"] == "--y=2 --x=1"
  assert stats.option_env("", {"XLA_FLAGS": "--y=2"})["XLA_FLAGS"] == "--y=2"
  env = stats.option_env("--x=1", {})
  assert env["XLA_FLAGS"] == "--x=1" and env["JAX_PLATFORMS"] == "cpu"


def test_compiled_update_counts_fusions_and_ignores_metadata(tmp_path):
  dump = tmp_path / "a"
  dump.mkdir()
  (dump / "module_0008.jit_update.cpu_after_optimizations.txt").write_text(HLO)
  (dump / "module_0002.jit_stage.cpu_after_optimizations.txt").write_text("other")
  a = stats.compiled_update(str(dump))
  assert a["library_fusions"] == {"__ynn_fusion": 2, "__xnn_fusion": 1}
  other = tmp_path / "b"   # the same program with other source locations: the same digest
  other.mkdir()
  (other / "module_0009.jit_update.cpu_after_optimizations.txt").write_text(
      HLO.replace("stack_frame_id=367", "stack_frame_id=1"))
  assert stats.compiled_update(str(other))["program_digest"] == a["program_digest"]
  changed = tmp_path / "c"  # a different shape: another program
  changed.mkdir()
  (changed / "module_0009.jit_update.cpu_after_optimizations.txt").write_text(HLO.replace("f32[64,51]", "f32[64,52]"))
  assert stats.compiled_update(str(changed))["program_digest"] != a["program_digest"]
  with pytest.raises(FileNotFoundError, match="jit_update"):
    stats.compiled_update(str(tmp_path))


def test_ratios_are_per_round():
  # Rounds: base 10, 12, 11 ms; option 9, 12, 13.2 -> ratios 0.9, 1.0, 1.2: median 1.0, range 0.9-1.2; median ms 12.
  rows = stats.summarise({"d4pg": {"base": [10.0, 12.0, 11.0], "opt": [9.0, 12.0, 13.2]}}, "base")
  base, opt = rows
  assert base["ratio_median"] == 1.0 and base["ms_median"] == 11.0
  assert opt["ms_median"] == 12.0
  assert opt["ratio_median"] == pytest.approx(1.0) and opt["ratio_min"] == pytest.approx(0.9)
  assert opt["ratio_max"] == pytest.approx(1.2)
  text = stats.table(rows, {"base": "", "opt": "--x=1"}, "base")
  assert "| d4pg | opt | `--x=1` | none | same | 12.00 | 1.000x (0.900-1.200) |" in text
