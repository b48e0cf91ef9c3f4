import math

import numpy as np
import pytest

from sb3_skewfit.skew import (
    SIRSampler,
    check_alpha,
    count_unusable,
    effective_sample_size,
    skew_iterate,
    skew_log_weights,
    skew_weights,
    total_variation,
    weight_entropy,
)


def sir_probabilities(sir):
    """The categorical distribution a SIRSampler draws from (uniform without weights)."""
    if sir.cdf is None:
        return np.full(sir.items.size, 1.0 / sir.items.size)
    return np.diff(sir.cdf, prepend=0.0)


def test_skew_weights_exact_small_case():
    # q = (0.5, 0.25, 0.25), alpha = -1: w proportional to (2, 4, 4) -> (0.2, 0.4, 0.4)
    w = skew_weights(np.log([0.5, 0.25, 0.25]), alpha=-1.0)
    np.testing.assert_allclose(w, [0.2, 0.4, 0.4], rtol=1e-12)
    # alpha = -0.5: w proportional to q^-0.5 = (sqrt 2, 2, 2)
    w = skew_weights(np.log([0.5, 0.25, 0.25]), alpha=-0.5)
    expected = np.array([math.sqrt(2), 2, 2]) / (math.sqrt(2) + 4)
    np.testing.assert_allclose(w, expected, rtol=1e-12)


def test_alpha_zero_is_uniform():
    w = skew_weights(np.array([-1000.0, 3.0, 1e5, -7.0]), alpha=0.0)
    np.testing.assert_allclose(w, 0.25)


@pytest.mark.parametrize("span", [1.0, 1e3, 1e6, 1e12])
@pytest.mark.parametrize("alpha", [-0.25, -1.0, -2.5, -10.0])
def test_weights_finite_and_normalised_for_any_range(span, alpha):
    rng = np.random.default_rng(0)
    log_q = rng.uniform(-span, span, size=1000)
    w = skew_weights(log_q, alpha)
    assert np.all(np.isfinite(w))
    assert w.sum() == pytest.approx(1.0, abs=1e-12)
    assert w.max() > 0
    # The rarest state gets the largest weight under alpha < 0.
    assert np.argmax(w) == np.argmin(log_q)
    lw = skew_log_weights(log_q, alpha)
    assert np.logaddexp.reduce(lw) == pytest.approx(0.0, abs=1e-9)


def test_non_finite_log_density_is_handled():
    w = skew_weights(np.array([-np.inf, 0.0, -1.0, np.nan]), alpha=-1.0)
    assert np.all(np.isfinite(w)) and w.sum() == pytest.approx(1.0)


def test_nan_and_inf_log_densities_are_never_favourites():
    log_q = np.array([0.0, -1.0, -2.0, np.nan, np.inf, -np.inf])
    w = skew_weights(log_q, alpha=-1.0)
    finite_w = skew_weights(np.array([0.0, -1.0, -2.0]), alpha=-1.0)
    # NaN (no estimate) and +inf (infinite density: q^alpha -> 0) get no weight at all.
    assert w[3] == 0.0 and w[4] == 0.0
    # -inf (zero density) is the strongest pull, bounded at the smallest finite log density's weight.
    assert w[5] == pytest.approx(w[2]) and w[5] == w.max()
    np.testing.assert_allclose(w[:3] / w[:3].sum(), finite_w)
    assert w.sum() == pytest.approx(1.0) and np.all(np.isfinite(w))
    assert count_unusable(log_q) == 2
    # Nothing usable: uniform rather than a favourite.
    np.testing.assert_allclose(skew_weights(np.array([np.nan, np.inf]), -1.0), [0.5, 0.5])
    np.testing.assert_allclose(skew_weights(np.array([-np.inf, -np.inf, np.nan]), -1.0), [0.5, 0.5, 0.0])


def test_total_variation():
    assert total_variation([1, 0], [0, 1]) == pytest.approx(1.0)
    assert total_variation([1, 1, 2], [2, 2, 4]) == pytest.approx(0.0)
    assert total_variation([0.5, 0.5], [0.75, 0.25]) == pytest.approx(0.25)
    with pytest.raises(ValueError, match="one size"):
        total_variation([1, 0], [1, 0, 0])
    with pytest.raises(ValueError, match="non-negative"):
        total_variation([1, np.nan], [1, 0])


@pytest.mark.parametrize("bad", [0.5, float("nan"), float("-inf"), float("inf"), "a", None])
def test_bad_alpha(bad):
    with pytest.raises(ValueError, match="alpha"):
        check_alpha(bad)
    with pytest.raises(ValueError, match="alpha"):
        skew_weights(np.zeros(3), bad)


def test_ess_and_entropy():
    assert effective_sample_size(np.ones(10)) == pytest.approx(10.0)
    assert effective_sample_size(np.array([1.0, 0.0, 0.0])) == pytest.approx(1.0)
    # w = (0.5, 0.25, 0.25): 1 / (0.25 + 0.0625 + 0.0625)
    assert effective_sample_size(np.array([2.0, 1.0, 1.0])) == pytest.approx(1 / 0.375)
    assert weight_entropy(np.ones(8)) == pytest.approx(math.log(8))
    assert weight_entropy(np.ones(8), normalise=True) == pytest.approx(1.0)
    assert weight_entropy(np.array([0.0, 1.0])) == pytest.approx(0.0)
    assert weight_entropy(np.array([2.0, 1.0, 1.0])) == pytest.approx(-(0.5 * math.log(0.5) + 0.5 * math.log(0.25)))


def test_sir_frequencies_match_weights():
    items = np.arange(100, 105)
    w = np.array([0.1, 0.0, 0.4, 0.2, 0.3])
    sir = SIRSampler(items, w)
    draws = sir.sample(200_000, np.random.default_rng(1))
    freq = np.array([(draws == i).mean() for i in items])
    np.testing.assert_allclose(freq, w, atol=0.005)
    assert (draws == 101).sum() == 0  # zero weight: never drawn
    np.testing.assert_allclose(sir_probabilities(sir), w)


def test_sir_reproducible_and_uniform_fallback():
    items = np.arange(50)
    sir = SIRSampler(items, np.random.default_rng(0).random(50))
    a = sir.sample(64, np.random.default_rng(7))
    b = sir.sample(64, np.random.default_rng(7))
    np.testing.assert_array_equal(a, b)
    uni = SIRSampler(items)
    assert uni.uniform
    draws = uni.sample(50_000, np.random.default_rng(0))
    counts = np.bincount(draws, minlength=50) / 50_000
    np.testing.assert_allclose(counts, 1 / 50, atol=0.005)


def test_sir_bad_weights():
    with pytest.raises(ValueError, match="shape"):
        SIRSampler(np.arange(3), np.ones(4))
    with pytest.raises(ValueError, match="non-negative"):
        SIRSampler(np.arange(3), np.array([1.0, -1.0, 1.0]))
    with pytest.raises(ValueError, match="at least one"):
        SIRSampler(np.arange(0))


@pytest.mark.parametrize("alpha", [0.0, 0.3, 0.9])
def test_lemma_a3_entropy_increases_to_uniform(alpha):
    """Lemma A.3: p_{t+1} proportional to p_t^alpha, alpha in [0, 1), raises H monotonically to log|S|."""
    rng = np.random.default_rng(3)
    p = rng.dirichlet(np.full(30, 0.3))
    entropies = [weight_entropy(p)]
    for _ in range(200):
        p = skew_iterate(p, alpha)
        entropies.append(weight_entropy(p))
    diffs = np.diff(entropies)
    assert np.all(diffs >= -1e-12)
    assert entropies[-1] == pytest.approx(math.log(30), abs=1e-6)
    if alpha > 0:
        assert entropies[1] < math.log(30) - 1e-3  # it is a gradual process, not one step
