import pathlib
import re

README = pathlib.Path(__file__).resolve().parents[1] / "risk" / "README.md"


def _block(marker):
  blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.DOTALL)
  return next(b for b in blocks if marker in b)


def test_reuse_recipe_runs_and_cvar_is_more_cautious(capsys):
  recipe = _block("for spec in")
  exec(compile(recipe, str(README), "exec"), {})
  lines = dict(line.split(" action ") for line in capsys.readouterr().out.strip().splitlines())
  neutral, cvar = float(lines["neutral"]), float(lines["cvar0.1"])
  assert neutral > 0.9          # the mean is increasing in a: the action saturates
  assert 0.0 < cvar < 0.5       # CVaR_0.1 trades mean for tail: interior optimum


def test_conditioning_recipe_gives_one_actor_that_is_cautious_only_at_low_levels(capsys):
  exec(compile(_block("levels = risk.parse"), str(README), "exec"), {})
  lines = dict(line.split(" action ") for line in capsys.readouterr().out.strip().splitlines())
  cautious, neutral = float(lines["cvar0.1"]), float(lines["cvar1.0"])
  assert neutral > 0.9 and 0.0 < cautious < 0.5, (cautious, neutral)
