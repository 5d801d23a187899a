"""Small statistics for campaign tables: Wilson and exact (Clopper-Pearson) intervals of
rates, bootstrap intervals of medians, paired tests on trials that share their fields
(McNemar for rates, Wilcoxon signed-rank for values), and the low-n rule."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

Z95 = 1.959963984540054


@dataclass(frozen=True)
class Rate:
    """``k`` of ``n`` trials, with its Wilson score interval."""

    k: int
    n: int
    low: float
    high: float

    @property
    def value(self) -> float:
        """``k / n`` (NaN for ``n = 0``)."""
        return self.k / self.n if self.n else math.nan

    def pct(self, ci: bool = True) -> str:
        """``97.5% [95.1, 98.8]``, or ``-`` with no trials."""
        if not self.n:
            return "-"
        head = f"{100 * self.value:.1f}%"
        return f"{head} [{100 * self.low:.1f}, {100 * self.high:.1f}]" if ci else head


def _check_count(k: int, n: int) -> None:
    if not 0 <= k <= n:
        raise ValueError(f"k = {k} is not between 0 and n = {n}")


def wilson(k: int, n: int, z: float = Z95) -> Rate:
    """The Wilson score interval of a binomial proportion ``k/n`` (95% by default).

    ``(p + z²/2n ± z √(p(1-p)/n + z²/4n²)) / (1 + z²/n)`` with ``p = k/n``: unlike the
    normal approximation it stays inside ``[0, 1]`` and is not empty at ``k = 0`` or
    ``k = n``, which is where safety rates live.
    """
    if n <= 0:
        return Rate(k, n, math.nan, math.nan)
    _check_count(k, n)
    p = k / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / denom
    # clamp rounding: the interval lies in [0, 1] and holds p
    return Rate(k, n, min(p, max(0.0, centre - half)), max(p, min(1.0, centre + half)))


#: below this many trials (or pairs) a report gives no verdict: "too few trials"
MIN_TRIALS = 20


def too_few(n: int, minimum: int = MIN_TRIALS) -> str | None:
    """``"too few trials (n = 3 < 20)"`` when ``n`` is under ``minimum``, else ``None``."""
    return f"too few trials (n = {n} < {minimum})" if n < minimum else None


def clopper_pearson(k: int, n: int, confidence: float = 0.95) -> Rate:
    """The exact (Clopper-Pearson) interval of ``k/n``: the ``α/2`` and ``1 - α/2``
    quantiles of ``Beta(k, n - k + 1)`` and ``Beta(k + 1, n - k)``."""
    from scipy.stats import beta

    if n <= 0:
        return Rate(k, n, math.nan, math.nan)
    _check_count(k, n)
    alpha = 1.0 - confidence
    low = 0.0 if k == 0 else float(beta.ppf(alpha / 2, k, n - k + 1))
    high = 1.0 if k == n else float(beta.ppf(1 - alpha / 2, k + 1, n - k))
    return Rate(k, n, low, high)


def bootstrap_median(
    x: Sequence[float] | np.ndarray,
    confidence: float = 0.95,
    resamples: int = 4000,
    seed: int = 0,
) -> tuple[float, float, float]:
    """``(median, low, high)``: the sample median and its percentile-bootstrap interval
    (``resamples`` resamples with replacement, seeded: a report is reproducible). NaN for an
    empty sample."""
    data = np.asarray(x, dtype=float)
    data = data[np.isfinite(data)]
    if data.size == 0:
        return math.nan, math.nan, math.nan
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, data.size, size=(resamples, data.size))
    medians = np.median(data[idx], axis=1)
    alpha = 1.0 - confidence
    low, high = np.quantile(medians, [alpha / 2, 1 - alpha / 2])
    return float(np.median(data)), float(low), float(high)


@dataclass(frozen=True)
class PairedTest:
    """A paired test's result: ``n`` pairs, the statistic and the two-sided p-value."""

    name: str
    n: int
    statistic: float
    p_value: float

    def text(self) -> str:
        """``McNemar exact, 40 pairs, p = 0.031``."""
        return f"{self.name}, {self.n} pairs, p = {self.p_value:.3g}"


def _paired(test: str, what: str, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(x, y)`` when they pair (one shape), else a ``ValueError`` naming ``test``."""
    if x.shape != y.shape:
        raise ValueError(f"{test}: {x.shape} and {y.shape} {what} do not pair")
    return x, y


def mcnemar(a: Sequence[bool] | np.ndarray, b: Sequence[bool] | np.ndarray) -> PairedTest:
    """McNemar's exact test of paired binary outcomes (e.g. collided under setting A and B
    on the same field): with ``n01`` pairs where only ``b`` holds and ``n10`` where only
    ``a`` does, the two-sided binomial p-value of ``min(n01, n10)`` among ``n01 + n10``
    draws with ``p = 1/2``. The statistic is ``n10 - n01``."""
    x, y = _paired("mcnemar", "outcomes", np.asarray(a, dtype=bool), np.asarray(b, dtype=bool))
    n10 = int(np.sum(x & ~y))
    n01 = int(np.sum(~x & y))
    m = n10 + n01
    if m == 0:
        return PairedTest("McNemar exact", int(x.size), 0.0, 1.0)
    low = min(n10, n01)
    tail = sum(math.comb(m, i) for i in range(low + 1)) / 2.0**m
    return PairedTest("McNemar exact", int(x.size), float(n10 - n01), min(1.0, 2.0 * tail))


def _signed_rank_exact_sf(t: float, n: int) -> float:
    """``P(T+ >= t)`` of the signed-rank statistic of ``n`` untied, non-zero differences
    (the counts of subsets of ``{1..n}`` by their sum)."""
    top = n * (n + 1) // 2
    counts = np.zeros(top + 1)
    counts[0] = 1.0
    for r in range(1, n + 1):
        counts[r:] = counts[r:] + counts[: top + 1 - r].copy()
    start = math.ceil(t - 1e-9)
    return float(counts[max(start, 0) :].sum() / 2.0**n)


def wilcoxon_signed_rank(
    a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray
) -> PairedTest:
    """The Wilcoxon signed-rank test of paired values ``a - b`` (two-sided): zero
    differences dropped, ties given their average rank, ``T+`` the sum of the ranks of the
    positive differences (the statistic). Exact distribution for up to 50 pairs without
    ties; otherwise the normal approximation with the tie correction,
    ``σ² = n(n+1)(2n+1)/24 - Σ(t³ - t)/48``."""
    from scipy.stats import norm
    from scipy.stats import rankdata

    x, y = _paired("wilcoxon", "values", np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    d = x - y
    d = d[np.isfinite(d) & (d != 0.0)]
    n = int(d.size)
    if n == 0:
        return PairedTest("Wilcoxon signed-rank", 0, 0.0, 1.0)
    ranks = rankdata(np.abs(d))
    t_plus = float(ranks[d > 0].sum())
    _, tie_counts = np.unique(np.abs(d), return_counts=True)
    tied = bool(np.any(tie_counts > 1))
    if n <= 50 and not tied:
        top = n * (n + 1) / 2
        upper = _signed_rank_exact_sf(max(t_plus, top - t_plus), n)
        return PairedTest("Wilcoxon signed-rank", n, t_plus, min(1.0, 2.0 * upper))
    mean = n * (n + 1) / 4.0
    var = n * (n + 1) * (2 * n + 1) / 24.0 - float(np.sum(tie_counts**3 - tie_counts)) / 48.0
    z = (t_plus - mean) / math.sqrt(var) if var > 0 else 0.0
    return PairedTest("Wilcoxon signed-rank", n, t_plus, float(2.0 * norm.sf(abs(z))))
