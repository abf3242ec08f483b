"""How state-independent is the initial critic's action gradient? The "push" of an untrained critic on the actor.

For states from a random-action rollout of a task, the critic's mean return (SDPG: the mean of its samples, D4PG:
of its categorical distribution) is differentiated with respect to the action at a = 0 (where the initial policies
act). For each action component, ``agreement`` is the share of states whose gradient has the majority sign (0.5:
no common direction; 1.0: every state pushes that component the same way). Reported per setting and seed: the mean
agreement over components, and the share of components with agreement >= 0.8.

  .venv/bin/python benchmarks/critic_init_push.py --task=walker_walk --seeds=0,1,2 --out=benchmarks/results/critic_init_push.json
"""
import json

import jax
import jax.numpy as jnp
import numpy as np
from absl import app, flags

import agents
from sdpg_control import envs, specs
from sdpg_control.experiments import override_config
from sdpg_control.experiments.sweep import atomic_write

FLAGS = flags.FLAGS
flags.DEFINE_string("task", "walker_walk", "Task whose states are used.")
flags.DEFINE_list("seeds", ["0", "1", "2"], "Network initialisation seeds.")
flags.DEFINE_integer("num_states", 1000, "States from a random-action rollout.")
flags.DEFINE_string("out", None, "JSON output path (also printed).")

SETTINGS = {
    "sdpg paper (authors' init: action/noise weights std 1/sqrt(own fan-in))": ("sdpg", "paper", ""),
    "sdpg control recipe (action at layer 1, twin generators)": ("sdpg", "control", ""),
    "sdpg control recipe before the twin (action at layer 2, one generator)": ("sdpg", "control",
                                                                             "action_layer=2,num_critics=1"),
    "sdpg control recipe before the twin, authors' init": ("sdpg", "control",
                                                           "noise_mode=add,action_layer=2,num_critics=1"),
    "d4pg paper": ("d4pg", "paper", ""),
    "d4pg control recipe": ("d4pg", "control", ""),
}


def rollout_states(task, num_states):
  env = envs.make_environment(task, seed=123)
  rng = np.random.default_rng(0)
  spec = specs.make_environment_spec(env)
  states, timestep = [], env.reset()
  while len(states) < num_states:
    if timestep.last():
      timestep = env.reset()
    states.append(timestep.observation)
    timestep = env.step(rng.uniform(-1, 1, spec.act_dim).astype(np.float32))
  return spec, np.stack(states)


def mean_return_fn(agent, builder, spec):
  networks = builder.networks(spec)
  if agent == "sdpg":
    q = jax.random.normal(jax.random.PRNGKey(7), (1, 51, networks.noise_dim))
    return lambda params, o, a: jnp.mean(networks.critic_apply(params, o[None], a[None], q))
  return lambda params, o, a: jnp.sum(jax.nn.softmax(networks.critic_apply(params, o, a)) * networks.atoms)


def agreement(grads):
  """grads [S, A] -> per component the share of states with the majority sign [A]."""
  positive = np.mean(grads > 0, axis=0)
  return np.maximum(positive, 1.0 - positive)


def main(argv):
  del argv
  spec, states = rollout_states(FLAGS.task, FLAGS.num_states)
  results = {}
  for name, (agent, preset, overrides) in SETTINGS.items():
    config = override_config(agents.PRESETS[agent][preset], overrides)
    builder = agents.make_builder(agent, config)
    fn = mean_return_fn(agent, builder, spec)
    grad = jax.jit(jax.vmap(jax.grad(fn, argnums=2), in_axes=(None, 0, None)))
    per_seed = []
    for seed in FLAGS.seeds:
      params = builder.networks(spec).critic_init(jax.random.PRNGKey(int(seed)))
      g = np.asarray(grad(params, jnp.asarray(states), jnp.zeros(spec.act_dim)))
      agree = agreement(g)
      per_seed.append({"seed": int(seed), "mean_agreement": float(agree.mean()),
                       "share_components_ge_0.8": float(np.mean(agree >= 0.8)),
                       "agreement_per_component": [round(float(x), 3) for x in agree]})
    results[name] = per_seed
    print(f"{name}: mean agreement " + ", ".join(f"{r['mean_agreement']:.2f}" for r in per_seed)
          + "; components >= 0.8: " + ", ".join(f"{r['share_components_ge_0.8']:.2f}" for r in per_seed))
  out = {"task": FLAGS.task, "num_states": FLAGS.num_states, "results": results}
  if FLAGS.out:
    atomic_write(FLAGS.out, json.dumps(out, indent=2))


if __name__ == "__main__":
  app.run(main)
