"""The report's statistics against scipy's."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats as sp

from quadcbf.experiments.stats import bootstrap_median
from quadcbf.experiments.stats import clopper_pearson
from quadcbf.experiments.stats import mcnemar
from quadcbf.experiments.stats import too_few
from quadcbf.experiments.stats import wilcoxon_signed_rank
from quadcbf.experiments.stats import wilson

CASES = [(0, 5), (1, 12), (3, 20), (97, 100), (200, 200), (37, 64)]


@pytest.mark.parametrize(("k", "n"), CASES)
def test_wilson_matches_scipy(k: int, n: int) -> None:
    ci = sp.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    r = wilson(k, n)
    assert (r.low, r.high) == pytest.approx((ci.low, ci.high), abs=1e-12)


@pytest.mark.parametrize(("k", "n"), CASES)
def test_clopper_pearson_matches_scipy(k: int, n: int) -> None:
    ci = sp.binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
    r = clopper_pearson(k, n)
    assert (r.low, r.high) == pytest.approx((ci.low, ci.high), abs=1e-10)


def test_bootstrap_median_matches_scipy() -> None:
    x = np.random.default_rng(1).lognormal(0.0, 0.5, 150)
    median, low, high = bootstrap_median(x, resamples=20000)
    ref = sp.bootstrap(
        (x,), np.median, confidence_level=0.95, n_resamples=20000, method="percentile",
        random_state=np.random.default_rng(2),
    ).confidence_interval
    assert median == np.median(x)
    width = ref.high - ref.low
    # two Monte Carlo estimates of the same interval: close, not equal
    assert low == pytest.approx(ref.low, abs=0.05 * width)
    assert high == pytest.approx(ref.high, abs=0.05 * width)
    assert low < median < high


@pytest.mark.parametrize("seed", range(4))
def test_mcnemar_matches_exact_binomial(seed: int) -> None:
    rng = np.random.default_rng(seed)
    a = rng.random(60) < 0.3
    b = rng.random(60) < 0.15
    n10, n01 = int(np.sum(a & ~b)), int(np.sum(~a & b))
    expected = sp.binomtest(n10, n10 + n01, 0.5).pvalue
    assert mcnemar(a, b).p_value == pytest.approx(expected, rel=1e-12)
    assert mcnemar(a, b).statistic == n10 - n01


def test_mcnemar_no_discordant_pairs() -> None:
    same = np.array([True, False, True])
    assert mcnemar(same, same).p_value == 1.0


@pytest.mark.parametrize("n", [6, 15, 30])
def test_wilcoxon_exact_matches_scipy(n: int) -> None:
    rng = np.random.default_rng(n)
    a = rng.normal(0.3, 1.0, n)
    b = rng.normal(0.0, 1.0, n)
    ours = wilcoxon_signed_rank(a, b)
    ref = sp.wilcoxon(a, b, method="exact")
    assert ours.p_value == pytest.approx(ref.pvalue, rel=1e-9)
    # scipy's two-sided statistic is min(T+, T-)
    assert min(ours.statistic, n * (n + 1) / 2 - ours.statistic) == pytest.approx(ref.statistic)


@pytest.mark.parametrize("n", [80, 200])
def test_wilcoxon_approx_with_ties_matches_scipy(n: int) -> None:
    rng = np.random.default_rng(n)
    a = np.round(rng.normal(0.2, 1.0, n), 1)  # rounded: ties and zero differences
    b = np.round(rng.normal(0.0, 1.0, n), 1)
    ours = wilcoxon_signed_rank(a, b)
    ref = sp.wilcoxon(a, b, zero_method="wilcox", correction=False, method="approx")
    assert ours.p_value == pytest.approx(ref.pvalue, rel=1e-9)


def test_too_few() -> None:
    assert too_few(5) is not None and "too few trials" in str(too_few(5))
    assert too_few(20) is None


def test_paired_tests_refuse_samples_that_do_not_pair() -> None:
    with pytest.raises(ValueError, match=r"mcnemar: \(3,\) and \(2,\) outcomes do not pair"):
        mcnemar([True, False, True], [True, False])
    with pytest.raises(ValueError, match=r"wilcoxon: \(2,\) and \(3,\) values do not pair"):
        wilcoxon_signed_rank([1.0, 2.0], [1.0, 2.0, 3.0])
