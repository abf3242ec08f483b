"""Can each agent's critic learn a rare penalty's tail, with the actor out of the picture?

  python benchmarks/tail_chain.py --agents=d4pg,sdpg --holds=0.15 --updates=20000 \
      --out=benchmarks/results/tail_chain.json

A mass held still at x on ``point_mass_cliff_steep`` earns ``clip((x + 0.25) / 0.53, 0, 1)`` per frame and slips
(-30 instead) with probability ``0.01 ((x - 0.10) / 0.18)^2`` per frame; the slip neither moves nor ends anything.
That is a one-state chain (``tail_chain_stats.Chain``), whose discounted return distribution is known by
Monte-Carlo. Each agent's learner, at the recipe (batch 256, its n-step, discount and target rate), is trained on
n-step transitions of the chain only: one fixed observation, uniformly random actions (which change nothing), no
environment and no actor in the loop (the actor's updates change only its own parameters, and the critic's target
here does not depend on the action). Every ``--every`` updates the critic's distribution at that observation is read
at ``--actions`` random actions and pooled: its mean and CVaR-0.1 against the truth's. A critic whose CVaR-0.1
stays above the truth's once its mean has converged cannot represent or propagate the tail, whatever the actor does.
With ``--bootstrap=false`` every discount is 0: the critic regresses on the n-step reward alone, a fixed target whose
law is exact (``tail_chain_stats.n_step_reward_law``), which separates fitting a tail from propagating it.
"""
import os
import sys
import time

from absl import app, flags
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from tail_chain_stats import (Chain, chain_at, cvar, law_cvar, n_step_batch, n_step_reward_law, parse_chain,  # noqa: E402
                              true_returns)

FLAGS = flags.FLAGS
flags.DEFINE_list("agents", ["d4pg", "sdpg"], "Agents (recipe presets).")
flags.DEFINE_list("holds", ["0.15"], "Hold positions x on the steep cliff.")
flags.DEFINE_list("chains", [], "Other one-state chains, reward:p:penalty per frame (e.g. 0.415:0.0017:-80, a runner "
                  "holding 4.15 m/s on cheetah_run_graded); given, they replace --holds.")
flags.DEFINE_string("sdpg_config", "", "SDPG config overrides on the recipe (launch/run.py --config form).")
flags.DEFINE_string("d4pg_config", "", "D4PG config overrides on the recipe.")
flags.DEFINE_bool("bootstrap", True, "False: every transition's discount is 0, so the critic regresses on the n-step "
                  "reward alone, a fixed target whose law is known exactly (the generator's fit without bootstrapping).")
flags.DEFINE_integer("updates", 20000, "Critic updates per agent and hold.")
flags.DEFINE_integer("every", 2000, "Updates between readings.")
flags.DEFINE_integer("actions", 64, "Random actions the critic is read at (pooled).")
flags.DEFINE_integer("episodes", 100000, "Monte-Carlo episodes of the truth.")
flags.DEFINE_integer("seed", 0, "Seed.")
flags.DEFINE_integer("action_repeat", None, "Frames per agent step (default: the recipe's, 1; the results made "
                     "before 2026-12-22 used 2).", lower_bound=1)
flags.DEFINE_string("out", "", "JSON output (a .md table beside it).")

ALPHA = 0.1


def overrides_of(agent: str) -> str:
  """``--sdpg_config`` or ``--d4pg_config``: the overrides given for ``agent``."""
  return FLAGS.sdpg_config if agent == "sdpg" else FLAGS.d4pg_config


def agent_config(agent: str):
  """The recipe's config of ``agent`` with its overrides applied."""
  import agents
  from sdpg_control.experiments.config import override_config
  return override_config(agents.PRESETS[agent]["control"], overrides_of(agent))


def run(agent: str, chain: Chain, hold: float, rng) -> list:
  import jax
  import agents
  import risk
  from sdpg_control import evaluation, types
  from sdpg_control.testing.agents import fake_spec

  config = agent_config(agent)
  spec = fake_spec(obs_dim=4, act_dim=2)                          # the point mass's observation and action sizes
  x = hold if isinstance(hold, float) else 0.0                      # a --chains chain: any one observation
  o_star = np.array([x, 0.0, 0.0, 0.0], np.float32)               # position, velocity: held still at x
  batch = config.batch_size

  def sample():
    r, d = n_step_batch(chain, rng, batch, config.n_step)
    d = d if FLAGS.bootstrap else np.zeros_like(d)
    o = np.repeat(o_star[None], batch, axis=0)
    a = rng.uniform(-1, 1, size=(batch, 2)).astype(np.float32)
    return jax.device_put(types.Transition(observation=o, action=a, reward=r, discount=d, next_observation=o))

  builder = agents.make_builder(agent, config)
  learner = builder.make_learner(spec, risk.parse("neutral"), seed=0, sample=sample)
  measure = risk.parse(f"cvar{ALPHA}")
  o_read = np.repeat(o_star[None], FLAGS.actions, axis=0)
  a_read = rng.uniform(-1, 1, size=(FLAGS.actions, 2)).astype(np.float32)
  readings, start = [], time.perf_counter()
  for k in range(1, FLAGS.updates + 1):
    learner.step()
    if k % FLAGS.every == 0:
      dist = builder.return_distribution(spec, learner.state.critic_params, o_read, a_read, seed=k)
      values, weights = evaluation.pooled_prediction(dist)
      mean = float(np.asarray(values, np.float64) @ np.asarray(weights, np.float64))
      readings.append({"updates": k, "mean": mean, "cvar_0.1": float(evaluation.pooled_view(dist, measure)),
                       "seconds": time.perf_counter() - start})
      print(f"{agent} p={chain.p:.5f} {k}: mean {readings[-1]['mean']:.2f} CVaR-0.1 {readings[-1]['cvar_0.1']:.2f}",
            flush=True)
  return readings


def markdown(results: list) -> str:
  lines = ["| agent | hold x or chain | slip p per frame | truth: mean / CVaR-0.1 | critic at the end: mean / CVaR-0.1 | "
           "CVaR-0.1 error | readings (updates: CVaR-0.1) |", "|---|---|---|---|---|---|---|"]
  for r in results:
    last = r["readings"][-1]
    trail = ", ".join(f"{x['updates'] // 1000}k: {x['cvar_0.1']:.1f}" for x in r["readings"])
    agent = r["agent"] + ("" if r.get("bootstrap", True) else ", no bootstrap: the n-step reward's law")
    lines.append(f"| {agent} | {r['hold']} | {r['p']:.5f} | {r['true_mean']:.2f} / {r['true_cvar_0.1']:.2f} | "
                 f"{last['mean']:.2f} / {last['cvar_0.1']:.2f} | {last['cvar_0.1'] - r['true_cvar_0.1']:+.2f} | "
                 f"{trail} |")
  return "\n".join(lines) + "\n"


def main(argv):
  del argv
  import agents
  from sdpg_control.experiments.config import PRESETS
  frames = FLAGS.action_repeat or PRESETS["control"]["action_repeat"]
  results = []
  truths = {}  # one Monte-Carlo truth per chain, shared by the agents that share its discount
  points = FLAGS.chains or [float(x) for x in FLAGS.holds]
  for hold in points:
    for agent in FLAGS.agents:
      config = agent_config(agent)
      gamma = config.discount
      chain = parse_chain(hold, frames, gamma) if FLAGS.chains else chain_at(hold, frames=frames, gamma=gamma)
      if FLAGS.bootstrap:
        if chain not in truths:
          truths[chain] = true_returns(chain, np.random.default_rng(FLAGS.seed + 1), FLAGS.episodes, horizon=1500)
        truth = {"true_mean": float(truths[chain].mean()), "true_mean_formula": chain.mean(),
                 "true_cvar_0.1": cvar(truths[chain], ALPHA)}
      else:  # the target is the n-step reward itself: its exact law
        values, probs = n_step_reward_law(chain, config.n_step)
        truth = {"true_mean": float(values @ probs), "true_cvar_0.1": law_cvar(values, probs, ALPHA)}
      readings = run(agent, chain, hold, np.random.default_rng(FLAGS.seed))
      overrides = overrides_of(agent)
      results.append({"agent": agent + (f" ({overrides})" if overrides else ""), "hold": hold, "action_repeat": frames,
                      "p": chain.p, "reward": chain.reward, "bootstrap": FLAGS.bootstrap, **truth,
                      "readings": readings})
  text = markdown(results)
  print(text)
  if FLAGS.out:
    from sdpg_control.experiments import sweep
    sweep.write_result(FLAGS.out, {"command": "python " + " ".join(sys.argv),
                                   "date": time.strftime("%Y-%m-%d"), "results": results}, text)


if __name__ == "__main__":
  app.run(main)
