import pathlib
import re

README = pathlib.Path(__file__).resolve().parents[1] / "risk" / "README.md"


def test_reuse_recipe_runs_and_cvar_is_more_cautious(capsys):
  blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.DOTALL)
  recipe = blocks[-1]
  exec(compile(recipe, str(README), "exec"), {})
  lines = dict(line.split(" action ") for line in capsys.readouterr().out.strip().splitlines())
  neutral, cvar = float(lines["neutral"]), float(lines["cvar0.1"])
  assert neutral > 0.9          # the mean is increasing in a: the action saturates
  assert 0.0 < cvar < 0.5       # CVaR_0.1 trades mean for tail: interior optimum
