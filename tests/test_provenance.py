"""The code history in a run's config.json: which commits trained it, kept across a resume."""
import json
import os
import re
import shutil
import subprocess

import pytest

import agents
from agents.d4pg import D4PGConfig
from sdpg_control.experiments import Experiment, ExperimentConfig, provenance

A = {"commit": "a" * 40, "dirty": False}
B = {"commit": "b" * 40, "dirty": True}


def test_extend_history_appends_only_a_new_version():
  first = provenance.extend_history(None, A, 0)
  assert first == [{**A, "from_frames": 0}]
  assert provenance.extend_history(first, A, 20000) == first           # resumed on the same code: nothing new
  second = provenance.extend_history(first, B, 20000)
  assert second == [{**A, "from_frames": 0}, {**B, "from_frames": 20000}]
  assert first == [{**A, "from_frames": 0}]                             # the input list is not changed
  # The same commit with local changes is another version; an unknown one is recorded so the gap shows.
  assert provenance.extend_history(first, {**A, "dirty": True}, 5)[-1] == {**A, "dirty": True, "from_frames": 5}
  assert provenance.extend_history(first, None, 7)[-1] == {"commit": None, "dirty": None, "from_frames": 7}
  assert provenance.extend_history([], None, 0) == [{"commit": None, "dirty": None, "from_frames": 0}]


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git")
def test_code_version_reads_the_checkout(tmp_path):
  assert provenance.code_version(str(tmp_path)) is None                 # not a checkout
  git = lambda *a: subprocess.run(["git", "-C", str(tmp_path), "-c", "user.name=t", "-c", "user.email=t@t", *a],
                                  check=True, capture_output=True, text=True).stdout.strip()
  git("init", "-q")
  assert provenance.code_version(str(tmp_path)) is None                 # a checkout without a commit
  (tmp_path / "f.py").write_text("x = 1\n")
  git("add", "f.py")
  git("commit", "-qm", "one")
  head = git("rev-parse", "HEAD")
  assert provenance.code_version(str(tmp_path)) == {"commit": head, "dirty": False}
  (tmp_path / "untracked.txt").write_text("results\n")                  # untracked files (runs/) do not count
  assert provenance.code_version(str(tmp_path)) == {"commit": head, "dirty": False}
  (tmp_path / "f.py").write_text("x = 2\n")
  assert provenance.code_version(str(tmp_path)) == {"commit": head, "dirty": True}


def test_write_config_keeps_the_history_across_restarts(tmp_path, monkeypatch):
  config = ExperimentConfig(task="cartpole_balance", seed=0, num_steps=100, eval_every=100, eval_episodes=1,
                            min_replay_size=40, checkpoint_every=100, time_limit=1.0)
  agent_config = D4PGConfig(batch_size=16, num_atoms=11, critic_hidden_sizes=(16, 16), policy_hidden_sizes=(16,))
  experiment = Experiment(config, agents.make_builder("d4pg", agent_config), str(tmp_path), progress=False)
  path = os.path.join(tmp_path, "config.json")
  monkeypatch.setattr(provenance, "code_version", lambda root=None: A)
  experiment.write_config()
  saved = json.load(open(path))
  assert saved["code"] == [{**A, "from_frames": 0}] and saved["agent"] == "d4pg"  # beside the description
  experiment.counter.increment(train_steps=200)                         # as a resumed run at 200 frames
  monkeypatch.setattr(provenance, "code_version", lambda root=None: B)
  experiment.write_config()
  experiment.write_config()                                             # the same code again: no new entry
  assert json.load(open(path))["code"] == [{**A, "from_frames": 0}, {**B, "from_frames": 200}]
  with open(path, "w") as f:                                            # a folder from before the field
    json.dump({k: v for k, v in saved.items() if k != "code"}, f)
  experiment.write_config()
  assert json.load(open(path))["code"] == [{**B, "from_frames": 200}]


def test_this_checkout_is_recorded():
  """The package's own checkout (CI runs the suite in a git clone): a 40-hex commit, or None outside git."""
  version = provenance.code_version()
  if shutil.which("git") is None or not os.path.isdir(os.path.join(provenance.ROOT, ".git")):
    pytest.skip("not a git checkout")
  assert re.fullmatch("[0-9a-f]{40}", version["commit"]) and isinstance(version["dirty"], bool)
