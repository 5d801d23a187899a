"""Small statistics for campaign tables: Wilson score intervals and rate formatting."""

from __future__ import annotations

import math
from dataclasses import dataclass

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


def wilson(k: int, n: int, z: float = Z95) -> Rate:
    """The Wilson score interval of a binomial proportion ``k/n`` (95% by default).

    ``(p + z²/2n ± z √(p(1-p)/n + z²/4n²)) / (1 + z²/n)`` with ``p = k/n``: unlike the
    normal approximation it stays inside ``[0, 1]`` and is not empty at ``k = 0`` or
    ``k = n``, which is where safety rates live.
    """
    if n <= 0:
        return Rate(k, n, math.nan, math.nan)
    if not 0 <= k <= n:
        raise ValueError(f"k = {k} is not between 0 and n = {n}")
    p = k / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / denom
    # clamp rounding: the interval lies in [0, 1] and holds p
    return Rate(k, n, min(p, max(0.0, centre - half)), max(p, min(1.0, centre + half)))
