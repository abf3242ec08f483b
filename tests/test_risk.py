import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax.scipy.stats import norm

import risk
from risk import distortions

Z = jnp.array([4.0, 1.0, 3.0, 2.0])  # sorted: 1, 2, 3, 4; mean 2.5


@pytest.mark.parametrize("spec, expected", [
    ("neutral", 2.5),
    # CVaR_0.3 on N = 4: g(1/4) = 0.25/0.3 = 5/6, g(2/4) = 1 -> weights 5/6, 1/6 -> 5/6 * 1 + 1/6 * 2 = 7/6.
    ("cvar0.3", 7 / 6),
    ("cvar0.25", 1.0),          # exactly the lowest sample
    ("cvar0.5", 1.5),           # (1 + 2) / 2
    ("cvar1", 2.5),             # alpha = 1 is the mean
    ("var0.3", 2.0),            # z_(ceil(0.3 * 4)) = z_(2)
    ("var0.25", 1.0),           # z_(ceil(1)) = z_(1): 0.25 * 4 == 1 stays on the step's right side
    ("var0.9", 4.0),            # z_(ceil(3.6)) = z_(4)
    # Pow(-2): g(u) = 1 - (1 - u)^3: g = .578125, .875, .984375, 1 -> w = .578125, .296875, .109375, .015625
    # value = .578125 + 2 * .296875 + 3 * .109375 + 4 * .015625 = .578125 + .59375 + .328125 + .0625 = 1.5625
    ("pow-2", 1.5625),
    # Pow(1): g(u) = u^2: g = 1/16, 4/16, 9/16, 1 -> w = 1, 3, 5, 7 (/16) -> (1 + 6 + 15 + 28) / 16 = 3.125
    ("pow1", 3.125),
    # Wang(-0.75): g(u) = Phi(Phi^-1(u) + 0.75); Phi^-1(.25, .5, .75) = -.67449, 0, .67449
    # g = Phi(.07551) = .53010, Phi(.75) = .77337, Phi(1.42449) = .92285 -> w = .53010, .24327, .14948, .07715
    # value = .53010 + .48654 + .44844 + .30860 = 1.77368
    ("wang-0.75", 1.77368),
    # meanstd: var = (2.25 + .25 + .25 + 2.25) / 4 = 1.25, std = 1.11803 -> 2.5 - .5 * 1.11803 = 1.94098
    ("meanstd0.5", 1.94098),
    ("meanvar0.1", 2.375),      # 2.5 - .1 * 1.25
    # semidev: downside deviations -1.5, -0.5 -> (2.25 + .25) / 4 = .625, sqrt = .79057 -> 2.5 - .79057 = 1.70943
    ("semidev1", 1.70943),
    # entropic(.5): exp(-.5 z) = .60653, .36788, .22313, .13534; mean = 1.33288 / 4 = .33322
    # -(1/.5) * log(.33322) = -2 * -1.09895 = 2.19791
    ("entropic0.5", 2.19791),
])
def test_hand_computed_values_in_all_three_entry_points(spec, expected):
  m = risk.parse(spec)
  np.testing.assert_allclose(m.from_samples(Z), expected, rtol=1e-4)
  np.testing.assert_allclose(m.from_quantiles(jnp.sort(Z)), expected, rtol=1e-4)
  np.testing.assert_allclose(m.from_categorical(jnp.full(4, 0.25), jnp.sort(Z)), expected, rtol=1e-4)
  np.testing.assert_allclose(jax.jit(m.from_samples)(Z), expected, rtol=1e-4)


def test_cvar_on_unequal_categorical():
  # probs .1, .2, .3, .4 on atoms 0, 10, 20, 30; CVaR_0.25: .1 at 0 plus .15 at 10 -> (0 + 1.5) / .25 = 6.
  m = risk.parse("cvar0.25")
  np.testing.assert_allclose(m.from_categorical(jnp.array([.1, .2, .3, .4]), jnp.array([0., 10., 20., 30.])), 6.0,
                             rtol=1e-5)
  # VaR_0.25: the first atom where C >= .25 is 10 (C = .1, .3, ...).
  np.testing.assert_allclose(risk.parse("var0.25").from_categorical(jnp.array([.1, .2, .3, .4]),
                                                                    jnp.array([0., 10., 20., 30.])), 10.0)


def test_cpw_inverts_the_weighting_function():
  # beta(.5) for eta = .71: .5^.71 = .61132, (.61132 + .61132)^(1/.71) = 1.22264^1.40845 = 1.32728,
  # beta = .61132 / 1.32728 = .46058; so g = beta^-1 maps .46058 back to .5.
  np.testing.assert_allclose(distortions.cpw_weighting(0.5, 0.71), 0.46058, rtol=1e-4)
  np.testing.assert_allclose(distortions.cpw(jnp.array(0.46058), 0.71), 0.5, rtol=1e-4)
  u = jnp.linspace(0.01, 0.99, 50)
  np.testing.assert_allclose(distortions.cpw_weighting(distortions.cpw(u, 0.71), 0.71), u, atol=1e-5)
  assert float(risk.parse("cpw1").from_samples(Z)) == pytest.approx(2.5, rel=1e-5)
  grad = jax.grad(lambda x: distortions.cpw(x, 0.71))(0.3)  # 1 / beta'(g(.3)), finite and positive
  assert np.isfinite(grad) and grad > 0


def _catastrophe():
  """5% of the mass at -50, the rest spread over [9, 11]: mean = .05 * -50 + .95 * 10 = 7."""
  return jnp.concatenate([jnp.full(10, -50.0), jnp.linspace(9.0, 11.0, 190)])


RISK_AVERSE = ["cvar0.01", "cvar0.1", "cvar0.5", "cvar0.9", "var0.01", "var0.05", "wang-0.1", "wang-0.75", "pow-0.5",
               "pow-2", "meanstd0.1", "meanstd1", "meanvar0.01", "semidev0.5", "entropic0.1", "entropic1"]
NEUTRAL = ["neutral", "cvar1", "wang0", "pow0", "cpw1", "meanstd0", "meanvar0", "semidev0"]


@pytest.mark.parametrize("spec", RISK_AVERSE)
def test_catastrophe_lowers_every_risk_averse_measure(spec):
  z = _catastrophe()
  m = risk.parse(spec)
  assert m.is_risk_averse
  atoms, probs = jnp.sort(z), jnp.full(200, 1 / 200)
  for value in (m.from_samples(z), m.from_quantiles(jnp.sort(z)), m.from_categorical(probs, atoms)):
    assert float(value) < 7.0 - 1e-3, (spec, float(value))


@pytest.mark.parametrize("spec", NEUTRAL)
def test_neutral_settings_equal_the_mean(spec):
  z = _catastrophe()
  m = risk.parse(spec)
  assert m.is_neutral and not m.is_risk_averse
  np.testing.assert_allclose(m.from_samples(z), 7.0, rtol=1e-5)
  # The neutral settings take the mean's shortcut; their distortions (where they have one) agree with it.
  if m._g is not None:
    np.testing.assert_allclose(risk.measures.distorted_from_samples(z, m._g), 7.0, rtol=1e-5)
    atoms, probs = jnp.sort(z), jnp.full(200, 1 / 200)
    np.testing.assert_allclose(risk.measures.distorted_from_categorical(probs, atoms, m._g), 7.0, rtol=1e-5)


def test_var_above_its_level_does_not_see_the_tail():
  # A documented property of VaR (why CVaR is the default): VaR_0.25 ignores the 5% catastrophe.
  assert float(risk.parse("var0.25").from_samples(_catastrophe())) > 7.0


# N(1, 2^2) three ways: 200k samples, 2000 quantiles at tau_hat, 4001 atoms on [-15, 17].
MU, SIGMA = 1.0, 2.0


def _three_ways():
  samples = MU + SIGMA * jax.random.normal(jax.random.PRNGKey(0), (200_000,))
  n = 2000
  tau_hat = (2 * jnp.arange(1, n + 1) - 1) / (2 * n)
  quantiles = MU + SIGMA * norm.ppf(tau_hat)
  atoms = jnp.linspace(-15.0, 17.0, 4001)
  edges = jnp.concatenate([jnp.array([-jnp.inf]), (atoms[1:] + atoms[:-1]) / 2, jnp.array([jnp.inf])])
  probs = jnp.diff(norm.cdf(edges, MU, SIGMA))
  return samples, quantiles, probs, atoms


@pytest.mark.parametrize("spec", ["neutral", "cvar0.1", "cvar0.5", "var0.2", "wang-0.75", "pow-2", "cpw0.71",
                                  "meanstd1", "meanvar0.5", "semidev1", "entropic0.5"])
def test_three_entry_points_agree(spec):
  samples, quantiles, probs, atoms = _three_ways()
  m = risk.parse(spec)
  a, b, c = float(m.from_samples(samples)), float(m.from_quantiles(quantiles)), float(m.from_categorical(probs, atoms))
  tol = 0.05  # Monte-Carlo error of 200k samples and the discretisations, in return units (sigma = 2)
  assert abs(a - b) < tol and abs(b - c) < tol and abs(a - c) < tol, (a, b, c)


def test_closed_forms_of_the_normal():
  _, quantiles, probs, atoms = _three_ways()
  # CVaR_alpha of N(mu, s^2) = mu - s * phi(Phi^-1(alpha)) / alpha = 1 - 2 * .17550 / .1 = -2.5100
  np.testing.assert_allclose(risk.parse("cvar0.1").from_categorical(probs, atoms), -2.5100, atol=0.01)
  # Entropic of N(mu, s^2) = mu - beta s^2 / 2 = 1 - .5 * 4 / 2 = 0
  np.testing.assert_allclose(risk.parse("entropic0.5").from_categorical(probs, atoms), 0.0, atol=0.01)
  # Wang(eta) of N(mu, s^2) shifts the quantiles by eta * s: 1 + (-.75) * 2 = -0.5
  np.testing.assert_allclose(risk.parse("wang-0.75").from_quantiles(quantiles), -0.5, atol=0.01)


def test_monotonicity():
  z = jax.random.gamma(jax.random.PRNGKey(1), 2.0, (500,))
  cvars = [float(risk.parse(f"cvar{a}").from_samples(z)) for a in (0.05, 0.1, 0.25, 0.5, 0.75, 1.0)]
  assert all(x < y for x, y in zip(cvars, cvars[1:]))
  for name in ("wang", "pow"):
    values = [float(risk.parse(f"{name}{e}").from_samples(z)) for e in (1.0, 0.5, 0.0, -0.5, -1.0, -2.0)]
    assert all(x > y for x, y in zip(values, values[1:])), (name, values)


@pytest.mark.parametrize("spec", ["cvar0.1", "var0.3", "wang-0.5", "pow-1", "cpw0.71", "neutral"])
def test_translation_and_scale_equivariance_of_distortions(spec):
  z = jax.random.normal(jax.random.PRNGKey(2), (3, 64))
  m = risk.parse(spec)
  np.testing.assert_allclose(m.from_samples(2.5 * z - 3.0), 2.5 * m.from_samples(z) - 3.0, rtol=1e-4, atol=1e-4)


@pytest.mark.parametrize("spec", ["neutral", "cvar0.1", "var0.3", "wang-0.75", "pow-2", "cpw0.71", "meanstd1",
                                  "meanvar0.5", "semidev1", "entropic0.5"])
def test_gradients_are_finite_with_the_right_sign(spec):
  m = risk.parse(spec)
  z = jax.random.normal(jax.random.PRNGKey(3), (51,))
  g = jax.grad(m.from_samples)(z)
  assert np.all(np.isfinite(g))
  if spec != "meanvar0.5" and spec != "meanstd1" and spec != "semidev1":
    assert np.all(g >= -1e-6)  # distorted expectations and entropic risk are monotone in each sample
  assert float(jnp.sum(g)) == pytest.approx(1.0, abs=1e-4)  # translation: d/dc f(z + c) = 1
  # Categorical: gradient through the probabilities, finite even with zero-probability atoms.
  atoms = jnp.linspace(-2.0, 2.0, 5)
  probs = jnp.array([0.05, 0.15, 0.5, 0.3, 0.0])
  gp = jax.grad(lambda p: m.from_categorical(p, atoms))(probs)
  assert np.all(np.isfinite(gp))
  if spec not in ("var0.3",):  # VaR is a step in the probabilities: zero gradient there, by design
    shift = jnp.array([-0.05, 0.0, 0.0, 0.05, 0.0])  # moving the lowest mass up raises every measure here
    assert float(jnp.dot(gp, shift)) > 0, spec


def test_jit_static_argument_and_vmap():
  m = risk.parse("cvar0.1")
  assert hash(m) == hash(risk.parse("cvar0.1")) and m == risk.RiskMeasure("cvar", 0.1)
  f = jax.jit(lambda measure, z: measure.from_samples(z), static_argnums=0)
  z = jax.random.normal(jax.random.PRNGKey(4), (8, 20))
  np.testing.assert_allclose(f(m, z), jax.vmap(m.from_samples)(z), rtol=1e-6)
  np.testing.assert_allclose(f(m, z), m.from_samples(z), rtol=1e-6)
  assert m.from_samples(z).shape == (8,)


@pytest.mark.parametrize("spec", ["neutral", "cvar0.1", "var0.5", "wang-0.75", "pow1e-2", "cpw0.71", "meanstd2",
                                  "meanvar0.001", "semidev0.5", "entropic3", "cvar1e-1", "wang+0.5"])
def test_parse_str_round_trip(spec):
  m = risk.parse(spec)
  assert risk.parse(str(m)) == m
  assert risk.parse(spec) == risk.parse(f"  {spec} ")


@pytest.mark.parametrize("spec, fragment", [
    ("cvarr0.1", "unknown measure 'cvarr'"),
    ("quantile0.5", "unknown measure"),
    ("cvar", "missing number"),
    ("cvar0.1.2", "malformed number '0.1.2'"),
    ("cvar0.1x", "malformed number"),
    ("cvar1.5", "alpha = 1.5 is out of range; allowed: 0 < alpha <= 1"),
    ("cvar0", "out of range"),
    ("var1", "out of range"),
    ("cpw0.1", "0.28 <= eta <= 1"),
    ("entropic0", "beta > 0"),
    ("meanstd-1", "lambda >= 0"),
    ("neutral0.5", "takes no number"),
    ("0.1", "expected a measure name"),
    ("", "expected a measure name"),
])
def test_bad_specs_name_the_spec_the_problem_and_what_is_allowed(spec, fragment):
  with pytest.raises(ValueError) as info:
    risk.parse(spec)
  message = str(info.value)
  assert fragment in message and repr(spec) in message


def test_direct_construction_is_validated():
  with pytest.raises(ValueError, match="out of range"):
    risk.RiskMeasure("cvar", 2.0)
  with pytest.raises(ValueError, match="unknown measure"):
    risk.RiskMeasure("mean")


def test_episode_risk_report():
  returns = np.array([10.0, 0.0, 5.0, 7.0, 3.0, 9.0, 1.0, 8.0, 2.0, 6.0] * 2)  # 20 episodes, 0..10 twice (no 4)
  report = risk.episode_risk_report(returns, seed=0, num_bootstrap=500)
  s = report["stats"]
  assert report["num_episodes"] == 20
  assert s["mean"]["value"] == pytest.approx(5.1)      # 51 / 10
  assert s["min"]["value"] == 0.0 and s["median"]["value"] == pytest.approx(5.5)
  assert s["cvar_0.05"]["value"] == pytest.approx(0.0)   # lowest 5% of 20 = one episode: 0
  assert s["cvar_0.1"]["value"] == pytest.approx(0.0)    # lowest 2 episodes: 0, 0
  # lowest 25% = 5 episodes: 0, 0, 1, 1, 2 -> 0.8
  assert s["cvar_0.25"]["value"] == pytest.approx(0.8)
  for stat in s.values():
    assert stat["ci_low"] <= stat["value"] + 1e-9 and stat["value"] <= stat["ci_high"] + 1e-9
  assert risk.episode_risk_report(returns, seed=0, num_bootstrap=500) == report  # seeded
  assert "cvar_0.1" in risk.format_report(report)


def test_risk_range_parses_scores_each_row_at_its_level_and_refuses_bad_ranges():
  r = risk.parse("cvar:0.05..1")
  assert isinstance(r, risk.RiskRange) and risk.parse(str(r)) == r and (r.low, r.high) == (0.05, 1.0)
  z = jnp.array([[4.0, 1.0, 3.0, 2.0], [4.0, 1.0, 3.0, 2.0]])
  # row 0 at alpha 0.25: the lowest quarter of {1, 2, 3, 4} is 1; row 1 at alpha 1: the mean 2.5
  np.testing.assert_allclose(r.from_samples(z, jnp.array([0.25, 1.0])), [1.0, 2.5], rtol=1e-6)
  # categorical: probs (.5, .5) on atoms (0, 10): CVaR-0.5 = 0, CVaR-1 = 5, the same as the fixed measures
  probs = jnp.array([[0.5, 0.5], [0.5, 0.5]])
  np.testing.assert_allclose(r.from_categorical(probs, jnp.array([0.0, 10.0]), jnp.array([0.5, 1.0])), [0.0, 5.0],
                             atol=1e-5)
  w = risk.parse("wang:-1..0")
  np.testing.assert_allclose(w.from_samples(z[:1], jnp.array([-0.75])), risk.parse("wang-0.75").from_samples(z[0]),
                             rtol=1e-5)
  p = risk.parse("pow:-2..0")
  np.testing.assert_allclose(p.from_samples(z[:1], jnp.array([-2.0])), risk.parse("pow-2").from_samples(z[0]),
                             rtol=1e-5)
  assert r.measure(0.1) == risk.parse("cvar0.1")
  with pytest.raises(ValueError, match="outside the trained range cvar:0.05..1.0"):
    r.measure(0.01)
  for bad, message in (("cvar:1..0.05", "must go from low to high"), ("cvar:0..1", "alpha = 0.0 is out of range"),
                       ("neutral:0..1", "takes no level"), ("cvar:0.1..", "malformed high end"),
                       ("meanstd:0..1", "ranges are supported for cvar, wang, pow"),
                       ("cvar:0.1-0.5", "a range is written")):
    with pytest.raises(ValueError, match=message):
      risk.parse(bad)


def test_sort_samples_places_each_sample_at_its_rank_as_a_sort_does():
  # z = [3, 1, 2, 1]: ranks (ties by position) 3, 0, 2, 1, so the sorted order is [1, 1, 2, 3]; with output weights
  # w = [1, 10, 100, 1000] the gradient of sum(w * sorted) reaches each sample with its rank's weight:
  # z_0 = 3 (rank 3) -> 1000, z_1 = 1 (rank 0) -> 1, z_2 = 2 (rank 2) -> 100, z_3 = 1 (rank 1) -> 10.
  z = jnp.array([3.0, 1.0, 2.0, 1.0])
  np.testing.assert_array_equal(risk.measures.sort_samples(z), [1.0, 1.0, 2.0, 3.0])
  w = jnp.array([1.0, 10.0, 100.0, 1000.0])
  np.testing.assert_array_equal(jax.grad(lambda z: jnp.sum(w * risk.measures.sort_samples(z)))(z),
                                [1000.0, 1.0, 100.0, 10.0])
  # Bit for bit the values of jnp.sort, ties included (values rounded to a coarse grid), batched, under jit.
  x = np.round(np.random.default_rng(0).normal(size=(2, 64, 51)) * 4.0) / 4.0
  np.testing.assert_array_equal(jax.jit(risk.measures.sort_samples)(x), np.sort(x, axis=-1))
  y = np.random.default_rng(1).normal(size=(3, 200)).astype(np.float32)   # beyond the counting limit: a real sort
  np.testing.assert_array_equal(risk.measures.sort_samples(y), np.sort(y, axis=-1))
  assert np.isnan(risk.measures.sort_samples(jnp.array([[1.0, jnp.nan, 0.0], [1.0, 2.0, 0.0]]))[0]).all()
  np.testing.assert_array_equal(risk.measures.sort_samples(jnp.array([[1.0, 2.0, 0.0]])), [[0.0, 1.0, 2.0]])


@pytest.mark.parametrize("spec, tau, expected", [
    ("neutral", 0.5, 0.5),
    ("cvar0.1", 0.5, 0.05),                       # alpha tau
    ("var0.3", 0.9, 0.3),                         # every level at alpha
    ("wang-0.75", 0.5, 0.226627),                 # Phi(Phi^-1(.5) - .75) = Phi(-.75) = .226627
    ("pow-2", 0.5, 0.206299),                     # 1 - (1 - .5)^(1/3) = 1 - .793701 = .206299
    ("pow1", 0.25, 0.5),                          # .25^(1/2)
    ("cpw0.71", 0.5, 0.5 ** 0.71 / (2 * 0.5 ** 0.71) ** (1 / 0.71)),  # beta(.5) = .5^eta / (2 .5^eta)^(1/eta)
])
def test_sampled_levels_by_hand(spec, tau, expected):
  assert float(risk.parse(spec).sampled_levels(jnp.float32(tau))) == pytest.approx(expected, rel=1e-5)


@pytest.mark.parametrize("spec", ["cvar0.1", "cvar0.7", "wang-0.75", "wang0.5", "pow-2", "pow1.5", "cpw0.71"])
def test_sampled_levels_invert_the_distortion(spec):
  # beta = g^-1: g(beta(tau)) = tau on the interior of the levels that beta reaches.
  measure = risk.parse(spec)
  tau = jnp.linspace(0.01, 0.99, 99)
  np.testing.assert_allclose(measure._g(measure.sampled_levels(tau)), tau, atol=2e-5)


@pytest.mark.parametrize("spec, expected", [
    # CVaR-0.1 of N(0, 1): -phi(Phi^-1(.1)) / .1 = -phi(-1.28155) / .1 = -.175498 / .1 = -1.75498
    ("cvar0.1", -1.75498),
    # Wang(eta) of N(0, 1) is its mean shifted by eta: the quantile function Phi^-1(Phi(x + eta)) = x + eta.
    ("wang-0.75", -0.75),
])
def test_the_quantile_function_at_sampled_levels_averages_to_the_measure(spec, expected):
  tau = (jnp.arange(200000) + 0.5) / 200000
  levels = risk.parse(spec).sampled_levels(tau)
  assert float(jnp.mean(norm.ppf(levels))) == pytest.approx(expected, abs=2e-3)


def test_sampled_levels_per_example_and_where_there_are_none():
  tau = jnp.array([[0.5, 1.0], [0.5, 1.0]])
  np.testing.assert_allclose(risk.parse("cvar:0.05..1").sampled_levels(tau, jnp.array([0.1, 0.5])),
                             [[0.05, 0.1], [0.25, 0.5]], rtol=1e-6)
  assert risk.parse("cvar0.1").has_sampled_levels and not risk.parse("meanstd0.5").has_sampled_levels
  with pytest.raises(ValueError, match="meanstd0.5 is not a distorted expectation"):
    risk.parse("meanstd0.5").sampled_levels(tau)
