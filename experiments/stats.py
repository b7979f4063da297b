"""Statistics of episode metrics: mean with a 95 % bootstrap interval, CVaR, ratios.

Every metric of :data:`furuta_gym.metrics.METRICS` is summarized over the
episodes of one policy in one scenario. For a learned policy, the episodes
of its training seeds (at least 3 in ``furuta compare``) are pooled: each
training seed's model plays the same episode seeds.

Definitions (x_j the finite values of one metric over the pooled episodes,
n of them; NaN values, e.g. ``agreement`` in an episode without presses, are
left out and counted in ``n - n_valid``):

``mean``
    (1/n) Σ_j x_j.
``ci_low``, ``ci_high`` : 95 % percentile bootstrap interval of the mean
    B = 2000 resamples from ``numpy.random.default_rng(0)``; each resample
    draws, within every training seed s separately, n_s episodes with
    replacement from that seed's n_s episodes (a stratified bootstrap, so
    the seeds keep their weight), and takes the pooled mean. The interval is
    the 2.5 % and 97.5 % quantiles (linear interpolation) of the B means. With
    one value, or all values equal, it collapses to the mean.
``cvar10`` : conditional value at risk of the worst 10 %
    The mean of the k = ceil(0.1 n) worst values, where "worst" is the largest
    value for metrics where higher is worse (fell, rms_theta2, max_theta2,
    rms_tracking, response_delay, rms_torque, saturation, smoothness) and the
    smallest for metrics where lower is worse (uptime, agreement); see
    :data:`LOWER_IS_WORSE`.
``seed_means``
    For learned policies, the mean of each training seed's episodes, and
    ``seed_ci_low``/``seed_ci_high``: a Student-t 95 % interval
    ``m ± t_{0.975, S-1} s / sqrt(S)`` over the S seed means (S ≥ 2), the
    between-seed variability that the pooled interval does not show.
``ratio`` (:func:`ratio`)
    mean(policy) / mean(hinf) in the same scenario, for the same metric;
    None when the baseline's mean is 0 or not finite (e.g. ``fell`` when the
    baseline never falls).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from furuta_gym.metrics import METRICS

__all__ = [
    "BOOTSTRAP_RESAMPLES",
    "BOOTSTRAP_SEED",
    "CI_LEVEL",
    "CVAR_FRACTION",
    "LOWER_IS_WORSE",
    "bootstrap_ci",
    "cvar",
    "ratio",
    "summarize",
    "worse_direction",
]

#: metrics for which a smaller value is worse; for every other metric, larger is worse
LOWER_IS_WORSE = frozenset({"uptime", "agreement", "swung_up"})
BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 0
CI_LEVEL = 0.95
CVAR_FRACTION = 0.10


def worse_direction(metric: str) -> str:
    """``"higher"`` or ``"lower"``: which way metric ``metric`` gets worse."""
    if metric not in METRICS:
        raise ValueError(f"unknown metric {metric!r}; valid: {', '.join(METRICS)}")
    return "lower" if metric in LOWER_IS_WORSE else "higher"


def _finite_groups(groups: Sequence[Any]) -> list[np.ndarray]:
    out = []
    for g in groups:
        a = np.asarray(g, dtype=np.float64).ravel()
        out.append(a[np.isfinite(a)])
    return out


def bootstrap_ci(
    groups: Sequence[Any],
    *,
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
    level: float = CI_LEVEL,
) -> tuple[float, float]:
    """Stratified percentile bootstrap interval of the pooled mean.

    Parameters
    ----------
    groups : sequence of array_like
        The values of each stratum (training seed); NaNs are dropped.
    resamples : int
        Number of bootstrap resamples B.
    seed : int
        Seed of the resampling generator.
    level : float
        Coverage, e.g. 0.95.

    Returns
    -------
    (low, high) : tuple of float
        NaN, NaN when there is no finite value.
    """
    if not (0.0 < level < 1.0):
        raise ValueError(f"level must be in (0, 1), got {level!r}")
    if resamples < 1:
        raise ValueError(f"resamples must be positive, got {resamples!r}")
    parts = [g for g in _finite_groups(groups) if g.size]
    n = sum(g.size for g in parts)
    if n == 0:
        return math.nan, math.nan
    pooled = np.concatenate(parts)
    if np.all(pooled == pooled[0]):
        return float(pooled[0]), float(pooled[0])
    rng = np.random.default_rng(seed)
    totals = np.zeros(resamples)
    for g in parts:
        idx = rng.integers(0, g.size, size=(resamples, g.size))
        totals += g[idx].sum(axis=1)
    means = totals / n
    alpha = (1.0 - level) / 2.0
    low, high = np.quantile(means, [alpha, 1.0 - alpha])
    return float(low), float(high)


def cvar(values: Any, metric: str, fraction: float = CVAR_FRACTION) -> float:
    """Mean of the worst ``ceil(fraction·n)`` finite values (see the module docstring)."""
    if not (0.0 < fraction <= 1.0):
        raise ValueError(f"fraction must be in (0, 1], got {fraction!r}")
    direction = worse_direction(metric)
    a = np.asarray(values, dtype=np.float64).ravel()
    a = a[np.isfinite(a)]
    if a.size == 0:
        return math.nan
    k = math.ceil(fraction * a.size)
    ordered = np.sort(a)
    worst = ordered[-k:] if direction == "higher" else ordered[:k]
    return float(np.mean(worst))


def _t_interval(means: np.ndarray, level: float = CI_LEVEL) -> tuple[float, float]:
    from scipy import stats

    if means.size < 2:
        return math.nan, math.nan
    m = float(np.mean(means))
    half = float(stats.t.ppf(0.5 + level / 2, means.size - 1) * np.std(means, ddof=1))
    half /= math.sqrt(means.size)
    return m - half, m + half


def summarize(groups: Sequence[Any], metric: str) -> dict[str, Any]:
    """Summary of one metric over the episodes of one policy in one scenario.

    Parameters
    ----------
    groups : sequence of array_like
        One array of per-episode values per training seed (a single array for
        a classical controller).
    metric : str
        A name of :data:`furuta_gym.metrics.METRICS`.

    Returns
    -------
    dict
        ``n``, ``n_valid``, ``mean``, ``ci_low``, ``ci_high``, ``cvar10``,
        ``worse`` ("higher"/"lower"), and with more than one group
        ``seed_means``, ``seed_ci_low``, ``seed_ci_high``.
    """
    direction = worse_direction(metric)
    raw = [np.asarray(g, dtype=np.float64).ravel() for g in groups]
    if not raw:
        raise ValueError("summarize needs at least one group of values")
    finite = _finite_groups(raw)
    pooled = np.concatenate(finite) if finite else np.zeros(0)
    low, high = bootstrap_ci(finite)
    out: dict[str, Any] = {
        "n": int(sum(g.size for g in raw)),
        "n_valid": int(pooled.size),
        "mean": float(np.mean(pooled)) if pooled.size else math.nan,
        "ci_low": low,
        "ci_high": high,
        "cvar10": cvar(pooled, metric),
        "worse": direction,
    }
    if len(raw) > 1:
        seed_means = np.array([float(np.mean(g)) if g.size else math.nan for g in finite])
        out["seed_means"] = seed_means.tolist()
        lo, hi = _t_interval(seed_means[np.isfinite(seed_means)])
        out["seed_ci_low"], out["seed_ci_high"] = lo, hi
    return out


def ratio(value: float, baseline: float) -> float | None:
    """``value / baseline``, or None when the baseline is 0 or either is not finite."""
    if not (math.isfinite(value) and math.isfinite(baseline)) or baseline == 0.0:
        return None
    return value / baseline
