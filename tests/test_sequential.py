"""The anytime-valid go / no-go bounds (dispersion/sequential.py): coverage under optional
stopping, shown by simulation, and the bounds against closed forms."""

import numpy as np
import pytest
from scipy import stats as sps

from dispersion import sequential
from dispersion.stats import clopper_pearson_upper

P0 = 0.01          # threshold of the simulations: counts large enough to be interesting
CHUNK, LOOKS, STREAMS = 200, 50, 4000


def _streams(p, seed):
    """Cumulative (k, n) after each chunk of STREAMS seeded Bernoulli(p) streams."""
    rng = np.random.default_rng(seed)
    k = np.cumsum(rng.binomial(CHUNK, p, size=(STREAMS, LOOKS)), axis=1)
    n = np.broadcast_to(CHUNK * np.arange(1, LOOKS + 1), k.shape)
    return k, n


def _first_decision(go, nogo):
    """Per stream: "go", "no-go" or None at the first look where either holds."""
    either = go | nogo
    first = np.argmax(either, axis=1)
    rows = np.arange(go.shape[0])
    decided = either[rows, first]
    return np.where(decided, np.where(go[rows, first], "go", "no-go"), None)


def _bounds(k, n):
    """``sequential.confidence_sequence(k, n, 0.05, P0)`` of every stream at every look, each
    (k, n) pair computed once: the bounds are elementwise (a fixed number of bisection steps
    per entry), and the STREAMS x LOOKS counts hold only a few thousand distinct pairs."""
    pairs, inverse = np.unique(np.stack([k.ravel(), n.ravel()]), axis=1, return_inverse=True)
    lower, upper = sequential.confidence_sequence(pairs[0], pairs[1], 0.05, P0)
    inverse = inverse.ravel()
    return lower[inverse].reshape(k.shape), upper[inverse].reshape(k.shape)


def _error_rate(p, seed, wrong):
    k, n = _streams(p, seed)
    lower, upper = _bounds(k, n)
    verdict = _first_decision(upper < P0, lower > P0)
    return float(np.mean(verdict == wrong)), verdict


# Monte Carlo error of a 5 % rate over STREAMS streams: 3 sigma
SLACK = 3.0 * np.sqrt(0.05 * 0.95 / STREAMS)


@pytest.mark.parametrize("p, wrong", [(P0, "go"), (1.5 * P0, "go"), (P0, "no-go"),
                                      (0.6 * P0, "no-go")])
def test_stopping_at_the_first_settled_look_errs_at_most_five_percent(p, wrong):
    """Seeded Bernoulli streams with known p, looked at after every chunk of 200 up to 10,000,
    stopping at the first look that settles the verdict: GO when p is in fact at or above the
    threshold, or NO-GO when it is at or below, happens in at most 5 % of the streams (within
    3 sigma of Monte Carlo error)."""
    rate, verdict = _error_rate(p, seed=int(p * 1e6) + len(wrong), wrong=wrong)
    assert rate <= 0.05 + SLACK, rate
    # and the rule does decide: far from the threshold most streams settle the right way
    if p != P0:
        right = "no-go" if wrong == "go" else "go"
        assert np.mean(verdict == right) > 0.5


def test_a_clopper_pearson_bound_recomputed_after_every_chunk_is_not_valid():
    """The reason for the confidence sequence: the same streams judged by the fixed-N 95 %
    Clopper-Pearson interval at every look cross a threshold equal to the true p in more than
    5 % of the streams (the test above would fail with it)."""
    k, n = _streams(P0, seed=7)
    upper = sps.beta.ppf(0.975, k + 1, n - k)
    lower = np.where(k > 0, sps.beta.ppf(0.025, k, n - k + 1), 0.0)
    verdict = _first_decision(upper < P0, lower > P0)
    assert np.mean(verdict != None) > 0.05 + SLACK  # noqa: E711 - elementwise


def test_the_bounds_at_zero_landings_outside_are_the_closed_form():
    """With k = 0 the set is {p : (1 - p)^n > alpha B(1, b + n) / B(1, b)} = {p : (1 - p)^n >
    alpha b / (b + n)}, so upper = 1 - (alpha b / (b + n))^(1 / n)."""
    a, b = sequential.prior_for(1e-3)
    for n in (10, 1000, 4800, 100000):
        lower, upper = sequential.confidence_sequence(0, n, 0.05, 1e-3)
        assert lower == 0.0
        assert upper == pytest.approx(1.0 - (0.05 * b / (b + n)) ** (1.0 / n), rel=1e-9)


def test_the_sequence_is_wider_than_the_fixed_n_bound_and_contains_the_estimate():
    """The price of stopping when decided: each interval holds k/n and is wider than the
    one-sided fixed-N Clopper-Pearson bound; the log mixture ratio is log(1/alpha) at both
    ends."""
    for k, n in ((0, 5000), (3, 5000), (40, 5000), (7, 200)):
        lower, upper = sequential.confidence_sequence(k, n, 0.05, 1e-3)
        assert lower <= k / n <= upper
        assert upper > clopper_pearson_upper(k, n)
        a, b = sequential.prior_for(1e-3)
        for p in ([upper] + ([lower] if k else [])):
            assert sequential.log_mixture_ratio(k, n, p, a, b) == pytest.approx(np.log(20),
                                                                                abs=1e-6)


def test_decide_over_scenarios_splits_alpha():
    """GO needs every scenario under the threshold at alpha / m; one scenario over it is
    NO-GO; zero outside needs 4,800 rockets for one scenario and 6,100 for three."""
    assert sequential.decide(0, 4700, 1e-3) is None
    assert sequential.decide(0, 4800, 1e-3) == "go"
    assert sequential.decide([0, 0, 0], [6000] * 3, 1e-3) is None
    assert sequential.decide([0, 0, 0], [6100] * 3, 1e-3) == "go"
    assert sequential.decide([0, 30, 0], [6100] * 3, 1e-3) == "no-go"
    assert sequential.decide([0, 3, 0], [6100] * 3, 1e-3) is None
    with pytest.raises(ValueError):
        sequential.confidence_sequence(5, 3)
