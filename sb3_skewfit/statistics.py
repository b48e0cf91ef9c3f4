"""Statistics over seeds: what a table of RL results states beside each mean.

Every figure over seeds is reported as the mean, the sample standard deviation (``ddof = 1``) and
a 95% Student-t confidence interval of the mean, with n; two arms (methods) are compared by the
difference of their means, its Welch-Satterthwaite 95% interval and Welch's unequal-variance
t-test (two-sided). With n = 1 the spread and the interval are undefined (NaN), never 0. A share
of n draws (how many goals show an open door) gets the Wilson score interval, which stays inside
[0, 1] and is not empty at a share of 0 or 1.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["compare_arms", "format_comparison", "format_summary", "proportion_interval", "seed_summary"]


def _t() -> Any:
    """Student's t distribution (scipy, imported on first use: a sweep's report needs it, its runner not)."""
    from scipy import stats

    return stats.t


def _values(values: Sequence[float], name: str) -> np.ndarray:
    array = np.asarray(values, dtype=np.float64).reshape(-1)
    if array.size == 0:
        raise ValueError(f"{name}: no values to summarise")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name}: values must be finite, got {array.tolist()}")
    return array


def seed_summary(values: Sequence[float], confidence: float = 0.95) -> dict[str, Any]:
    """Mean, sample std and the t confidence interval of the mean of per-seed values.

    :param values: one value per seed
    :param confidence: the interval's coverage
    :return: ``{"n", "mean", "std" (ddof = 1), "ci_low", "ci_high", "confidence", "values"}``
    """
    x = _values(values, "seed_summary")
    n, mean = int(x.size), float(x.mean())
    if n < 2:
        std = low = high = math.nan
    else:
        std = float(x.std(ddof=1))
        half = float(_t().ppf(0.5 + confidence / 2, n - 1)) * std / math.sqrt(n)
        low, high = mean - half, mean + half
    return {"n": n, "mean": mean, "std": std, "ci_low": low, "ci_high": high, "confidence": confidence, "values": x.tolist()}


def compare_arms(a: Sequence[float], b: Sequence[float], confidence: float = 0.95) -> dict[str, Any]:
    """Arm ``a`` against arm ``b``: the difference of means, its Welch 95% interval and Welch's t-test.

    :param a: per-seed values of the first arm
    :param b: per-seed values of the second arm
    :param confidence: the interval's coverage
    :return: ``{"n_a", "n_b", "difference" (mean a - mean b), "ci_low", "ci_high", "t", "df", "p_value"}``;
        interval, t and p are NaN when an arm has fewer than 2 values
    """
    x, y = _values(a, "compare_arms (a)"), _values(b, "compare_arms (b)")
    diff = float(x.mean() - y.mean())
    out: dict[str, Any] = {"n_a": int(x.size), "n_b": int(y.size), "difference": diff, "confidence": confidence}
    if x.size < 2 or y.size < 2:
        return {**out, "ci_low": math.nan, "ci_high": math.nan, "t": math.nan, "df": math.nan, "p_value": math.nan}
    va, vb = x.var(ddof=1) / x.size, y.var(ddof=1) / y.size
    se = math.sqrt(va + vb)
    if se == 0.0:  # both arms constant: the difference is exact
        p = 1.0 if diff == 0 else 0.0
        return {
            **out,
            "ci_low": diff,
            "ci_high": diff,
            "t": math.copysign(math.inf, diff) if diff else 0.0,
            "df": math.nan,
            "p_value": p,
        }
    df = (va + vb) ** 2 / (va**2 / (x.size - 1) + vb**2 / (y.size - 1))
    t = diff / se
    half = float(_t().ppf(0.5 + confidence / 2, df)) * se
    p = float(2 * _t().sf(abs(t), df))
    return {**out, "ci_low": diff - half, "ci_high": diff + half, "t": float(t), "df": float(df), "p_value": p}


def proportion_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval of a share ``successes / n`` of independent draws.

    :param successes: how many of the draws have the property
    :param n: the number of draws (at least 1)
    :param confidence: the interval's coverage
    :return: ``(low, high)``, inside [0, 1]
    """
    if n < 1 or not 0 <= successes <= n:
        raise ValueError(f"proportion_interval: need 0 <= successes <= n and n >= 1, got {successes} of {n}")
    from scipy import stats

    z = float(stats.norm.ppf(0.5 + confidence / 2))
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def format_summary(summary: dict[str, Any], digits: int = 3) -> str:
    """``mean ± std [low, high] (n = N)``: sample std, the 95% interval of the mean."""
    f = f"{{:.{digits}f}}"
    if summary["n"] < 2:
        return f"{f.format(summary['mean'])} (n = 1)"
    return (
        f"{f.format(summary['mean'])} ± {f.format(summary['std'])} "
        f"[{f.format(summary['ci_low'])}, {f.format(summary['ci_high'])}] (n = {summary['n']})"
    )


def format_comparison(comparison: dict[str, Any], digits: int = 3) -> str:
    """``difference [low, high], Welch p = P (n = A vs B)``."""
    f = f"{{:.{digits}f}}"
    text = f"{f.format(comparison['difference'])}"
    if not math.isnan(comparison["ci_low"]):
        text += (
            f" [{f.format(comparison['ci_low'])}, {f.format(comparison['ci_high'])}], Welch p = {comparison['p_value']:.3g}"
        )
    return text + f" (n = {comparison['n_a']} vs {comparison['n_b']})"
