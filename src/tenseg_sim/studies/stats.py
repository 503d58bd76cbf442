"""Success rates with confidence intervals.

Documentation: *Sweeps and studies* (``docs/sweeps.md``).
"""

from __future__ import annotations

import math


def wilson(successes: int, trials: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (default 95 %).

    Args:
        successes: Number of successes.
        trials: Number of trials (0 gives the uninformative ``(0, 1)``).
        z: Standard-normal quantile of the confidence level.

    Returns:
        ``(low, high)``, both in ``[0, 1]``.
    """
    if trials == 0:
        return 0.0, 1.0
    p = successes / trials
    centre = p + z * z / (2 * trials)
    spread = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials))
    scale = 1 + z * z / trials
    return max(0.0, (centre - spread) / scale), min(1.0, (centre + spread) / scale)


def rate(successes: int, trials: int) -> str:
    """``"k/n (p %, 95 % CI lo-hi %)"`` for a table."""
    lo, hi = wilson(successes, trials)
    share = 100.0 * successes / trials if trials else float("nan")
    return f"{successes}/{trials} ({share:.1f} %, CI {100 * lo:.1f}-{100 * hi:.1f} %)"
