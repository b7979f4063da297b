"""Statistics of episode metrics (scoring protocol v2): run-level intervals, paired tests.

Every metric of :data:`furuta_gym.metrics.METRICS` is summarized over the
episodes of one policy in one scenario. A learned policy is a *run* per
training seed (at least 3 in ``furuta compare``); every run plays the same
episode seeds, so its values form an S × n matrix V[s, e] (seed s, episode
e), and a classical controller is the case S = 1. NaN entries (a survivor-only
metric after a fall, ``agreement`` without presses) are left out of every
mean and counted: ``n_valid`` of ``n`` = S·n.

Run-level bootstrap (as rliable does)
    Each of B = 2000 resamples draws S seeds with replacement, then n episode
    indices with replacement, the *same* indices for every drawn seed (the
    episodes are shared by the seeds), and takes the mean of the valid values
    of the resampled matrix. The interval is the 2.5 % and 97.5 % quantiles
    of the B means. The seed draw carries the seed-to-seed variation that a
    bootstrap within seeds leaves out. The draws come from
    ``numpy.random.default_rng([0, S])`` (seeds) and ``default_rng([0, n])``
    (episodes): every row resampled with the same (S, n) uses the same
    indices (common random numbers), so the resamples of two policies on the
    same scenario are paired.
Rates (``fell``, ``held``)
    The interval is the Wilson score interval of the pooled count k of n
    (never zero-width: 0/50 gives [0, 0.071]); for a learned policy, the
    union of that interval and the run-level bootstrap interval.
``cvar10``
    The mean of the ceil(0.1 n_valid) worst values ("worst": the largest,
    or the smallest for :data:`LOWER_IS_WORSE`).
``seed_means``, ``seed_ci_low``, ``seed_ci_high``
    Per-seed means and a Student-t 95 % interval over them (S ≥ 2), clipped
    to the metric's range (:data:`furuta_gym.metrics.RANGES`).
Paired comparisons (:func:`paired`) against a baseline B (``hinf``, ``lqr``)
    Over the episode pairs where both values are valid (both survived, for a
    survivor-only metric): the mean difference d = policy − baseline with its
    run-level bootstrap interval (the same resampled seeds and episodes for
    both), the ratio mean(policy) / mean(baseline) over those pairs with its
    interval from the same resamples (undefined when the baseline's mean is
    0, or without a valid pair, i.e. unless both have survivors), and
    win / tie / loss counts over the pairs pooled over seeds (win: the policy
    is better by more than 1e-9 in the metric's better direction; tie
    otherwise if not worse) with the two-sided sign test's p-value (a
    binomial test of the wins among the non-tied pairs). ``better`` says
    which direction of d and of the ratio is better: ``"lower"`` (d < 0,
    ratio < 1) or ``"higher"``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from typing import Any

import numpy as np

from furuta_gym.metrics import METRICS, RANGES

__all__ = [
    "BOOTSTRAP_RESAMPLES",
    "BOOTSTRAP_SEED",
    "CI_LEVEL",
    "CVAR_FRACTION",
    "LOWER_IS_WORSE",
    "RATE_METRICS",
    "TIE_TOLERANCE",
    "as_matrix",
    "bootstrap_ci",
    "bootstrap_means",
    "cvar",
    "paired",
    "ratio",
    "summarize",
    "wilson_interval",
    "worse_direction",
]

#: metrics for which a smaller value is worse; for every other metric, larger is worse
LOWER_IS_WORSE = frozenset({"held", "navigated", "uptime", "agreement", "swung_up"})
#: metrics that are 0/1 per episode: their intervals are binomial
RATE_METRICS = frozenset({"fell", "held", "navigated", "swung_up"})
BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 0
CI_LEVEL = 0.95
CVAR_FRACTION = 0.10
#: paired differences within this are ties
TIE_TOLERANCE = 1e-9


def worse_direction(metric: str) -> str:
    """``"higher"`` or ``"lower"``: which way metric ``metric`` gets worse."""
    if metric not in METRICS:
        raise ValueError(f"unknown metric {metric!r}; valid: {', '.join(METRICS)}")
    return "lower" if metric in LOWER_IS_WORSE else "higher"


def better_direction(metric: str) -> str:
    """``"lower"`` or ``"higher"``: which way metric ``metric`` gets better."""
    return "higher" if worse_direction(metric) == "lower" else "lower"


def as_matrix(groups: Sequence[Any] | np.ndarray) -> np.ndarray:
    """The S × n matrix of per-seed values (one row per training seed, same episodes).

    Raises ValueError on no group or groups of different lengths (the run-level
    bootstrap needs the episodes shared by every seed).
    """
    rows = [np.asarray(g, dtype=np.float64).ravel() for g in groups]
    if not rows:
        raise ValueError("need at least one group of values")
    if len({r.size for r in rows}) != 1:
        raise ValueError(
            f"every training seed must play the same episodes, got lengths {[r.size for r in rows]}"
        )
    return np.vstack(rows)


@lru_cache(maxsize=64)
def _seed_counts(S: int, resamples: int, seed: int) -> np.ndarray:
    """(B, S) how often each seed is drawn in each resample (sums to S)."""
    rng = np.random.default_rng([seed, S])
    return rng.multinomial(S, np.full(S, 1.0 / S), size=resamples).astype(np.float64)


@lru_cache(maxsize=256)
def _episode_counts(n: int, resamples: int, seed: int) -> np.ndarray:
    """(B, n) how often each episode index is drawn in each resample (sums to n)."""
    rng = np.random.default_rng([seed, n])
    return rng.multinomial(n, np.full(n, 1.0 / n), size=resamples).astype(np.float64)


def _resampled_sums(values: np.ndarray, resamples: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Per resample, (sum of the valid values, number of valid values) of the S × n matrix."""
    S, n = values.shape
    valid = np.isfinite(values)
    v0 = np.where(valid, values, 0.0)
    C = _seed_counts(S, resamples, seed)
    W = _episode_counts(n, resamples, seed)
    sums = np.einsum("bs,bs->b", C, W @ v0.T)
    counts = np.einsum("bs,bs->b", C, W @ valid.T.astype(np.float64))
    return sums, counts


def bootstrap_means(
    groups: Sequence[Any] | np.ndarray,
    *,
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
) -> np.ndarray:
    """The B run-level bootstrap means (NaN where a resample has no valid value)."""
    if resamples < 1:
        raise ValueError(f"resamples must be positive, got {resamples!r}")
    sums, counts = _resampled_sums(as_matrix(groups), resamples, seed)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(counts > 0, sums / np.maximum(counts, 1.0), math.nan)


def _quantiles(dist: np.ndarray, level: float) -> tuple[float, float]:
    dist = dist[np.isfinite(dist)]
    if dist.size == 0:
        return math.nan, math.nan
    alpha = (1.0 - level) / 2.0
    low, high = np.quantile(dist, [alpha, 1.0 - alpha])
    return float(low), float(high)


def bootstrap_ci(
    groups: Sequence[Any] | np.ndarray,
    *,
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
    level: float = CI_LEVEL,
) -> tuple[float, float]:
    """Run-level percentile bootstrap interval of the mean (see the module docstring).

    Parameters
    ----------
    groups : sequence of array_like
        One array per training seed, all over the same episodes; NaNs are left out.
    resamples : int
        Number of bootstrap resamples B.
    seed : int
        Seed of the resampling generators.
    level : float
        Coverage, e.g. 0.95.

    Returns
    -------
    (low, high) : tuple of float
        NaN, NaN when there is no finite value; the mean twice when every
        valid value is equal.
    """
    if not (0.0 < level < 1.0):
        raise ValueError(f"level must be in (0, 1), got {level!r}")
    values = as_matrix(groups)
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return math.nan, math.nan
    if np.all(finite == finite[0]):
        return float(finite[0]), float(finite[0])
    return _quantiles(bootstrap_means(groups, resamples=resamples, seed=seed), level)


# scipy's distribution calls cost about a millisecond each, and a full comparison makes
# tens of thousands of them with few distinct arguments: the same values, cached.
@lru_cache(maxsize=64)
def _normal_quantile(q: float) -> float:
    from scipy import stats

    return float(stats.norm.ppf(q))


@lru_cache(maxsize=1024)
def _t_quantile(q: float, df: int) -> float:
    from scipy import stats

    return float(stats.t.ppf(q, df))


@lru_cache(maxsize=65536)
def _sign_test(wins: int, decided: int) -> float:
    """Two-sided sign test: the binomial test of ``wins`` of ``decided`` at p = 1/2."""
    from scipy import stats

    return float(stats.binomtest(wins, decided, 0.5).pvalue) if decided else 1.0


def wilson_interval(k: float, n: int, level: float = CI_LEVEL) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k/n (NaN, NaN for n = 0); ``k`` may be
    a rate times n (a float)."""
    if n <= 0:
        return math.nan, math.nan
    if not 0 <= k <= n:
        raise ValueError(f"need 0 <= k <= n, got k={k}, n={n}")
    z = _normal_quantile(0.5 + level / 2)
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    low = 0.0 if k == 0 else max(0.0, centre - half)
    high = 1.0 if k == n else min(1.0, centre + half)
    return low, high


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


def _t_interval(means: np.ndarray, metric: str, level: float = CI_LEVEL) -> tuple[float, float]:
    if means.size < 2:
        return math.nan, math.nan
    m = float(np.mean(means))
    half = float(_t_quantile(0.5 + level / 2, int(means.size - 1)) * np.std(means, ddof=1))
    half /= math.sqrt(means.size)
    low, high = RANGES[metric]
    return max(low, m - half), min(high, m + half)


def summarize(groups: Sequence[Any], metric: str) -> dict[str, Any]:
    """Summary of one metric over the episodes of one policy in one scenario.

    Parameters
    ----------
    groups : sequence of array_like
        One array of per-episode values per training seed, over the same
        episodes (a single array for a classical controller).
    metric : str
        A name of :data:`furuta_gym.metrics.METRICS`.

    Returns
    -------
    dict
        ``n``, ``n_valid``, ``mean``, ``ci_low``, ``ci_high``, ``ci_method``
        (``"bootstrap"``, ``"wilson"`` or ``"wilson+bootstrap"``), ``cvar10``,
        ``worse`` ("higher"/"lower"), and with more than one group
        ``seed_means``, ``seed_ci_low``, ``seed_ci_high``.
    """
    direction = worse_direction(metric)
    values = as_matrix(groups)
    valid = np.isfinite(values)
    pooled = values[valid]
    low, high = bootstrap_ci(values)
    method = "bootstrap"
    if metric in RATE_METRICS and pooled.size:
        k = int(np.count_nonzero(pooled > 0.5))
        w_low, w_high = wilson_interval(k, int(pooled.size))
        if values.shape[0] > 1:
            low, high, method = min(low, w_low), max(high, w_high), "wilson+bootstrap"
        else:
            low, high, method = w_low, w_high, "wilson"
    out: dict[str, Any] = {
        "n": int(values.size),
        "n_valid": int(pooled.size),
        "mean": float(np.mean(pooled)) if pooled.size else math.nan,
        "ci_low": low,
        "ci_high": high,
        "ci_method": method,
        "cvar10": cvar(pooled, metric),
        "worse": direction,
    }
    if values.shape[0] > 1:
        seed_means = np.array(
            [
                float(np.mean(r[np.isfinite(r)])) if np.isfinite(r).any() else math.nan
                for r in values
            ]
        )
        out["seed_means"] = seed_means.tolist()
        lo, hi = _t_interval(seed_means[np.isfinite(seed_means)], metric)
        out["seed_ci_low"], out["seed_ci_high"] = lo, hi
    return out


def paired(
    groups: Sequence[Any],
    baseline: Sequence[Any],
    metric: str,
    *,
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
    level: float = CI_LEVEL,
) -> dict[str, Any]:
    """Paired comparison of a policy with a baseline on the same episodes.

    Parameters
    ----------
    groups : sequence of array_like
        The policy's values, one array per training seed (S × n).
    baseline : sequence of array_like
        The baseline's values over the same n episodes (one array, or one per
        seed of a learned baseline, averaged per episode).
    metric : str

    Returns
    -------
    dict
        ``n_pairs`` (valid pairs, pooled over seeds), ``diff``, ``diff_low``,
        ``diff_high`` (policy − baseline), ``ratio``, ``ratio_low``,
        ``ratio_high`` (None when undefined), ``wins``, ``ties``, ``losses``,
        ``p_value`` (sign test) and ``better`` (see the module docstring).
    """
    P = as_matrix(groups)
    Bm = as_matrix(baseline)
    if Bm.shape[1] != P.shape[1]:
        raise ValueError(
            f"policy and baseline must play the same episodes: {P.shape[1]} against {Bm.shape[1]}"
        )
    with np.errstate(invalid="ignore"):
        b = np.nanmean(Bm, axis=0) if Bm.shape[0] > 1 else Bm[0]
    both = np.isfinite(P) & np.isfinite(b)[None, :]
    better = better_direction(metric)
    out: dict[str, Any] = {
        "n_pairs": int(np.count_nonzero(both)),
        "diff": None,
        "diff_low": None,
        "diff_high": None,
        "ratio": None,
        "ratio_low": None,
        "ratio_high": None,
        "wins": 0,
        "ties": 0,
        "losses": 0,
        "p_value": None,
        "better": better,
    }
    if not both.any():
        return out
    D = np.where(both, P - b[None, :], math.nan)
    d = D[both]
    sign = -1.0 if better == "lower" else 1.0  # sign·d > 0: the policy is better
    wins = int(np.count_nonzero(sign * d > TIE_TOLERANCE))
    losses = int(np.count_nonzero(sign * d < -TIE_TOLERANCE))
    out.update(wins=wins, losses=losses, ties=int(d.size) - wins - losses)
    out["p_value"] = _sign_test(wins, wins + losses)
    out["diff"] = float(np.mean(d))
    sums, counts = _resampled_sums(D, resamples, seed)
    with np.errstate(invalid="ignore", divide="ignore"):
        diffs = np.where(counts > 0, sums / np.maximum(counts, 1.0), math.nan)
    if np.all(np.abs(d - d[0]) <= TIE_TOLERANCE):
        out["diff_low"] = out["diff_high"] = out["diff"]
    else:
        out["diff_low"], out["diff_high"] = _quantiles(diffs, level)
    base_pairs = np.where(both, np.broadcast_to(b, P.shape), math.nan)
    base_mean = float(np.mean(base_pairs[both]))
    if base_mean != 0.0 and math.isfinite(base_mean):
        out["ratio"] = float(np.mean(P[both])) / base_mean
        num, _ = _resampled_sums(np.where(both, P, math.nan), resamples, seed)
        den, _ = _resampled_sums(base_pairs, resamples, seed)
        with np.errstate(invalid="ignore", divide="ignore"):
            ratios = np.where(den != 0, num / np.where(den != 0, den, 1.0), math.nan)
        out["ratio_low"], out["ratio_high"] = _quantiles(ratios, level)
    return out


def ratio(value: float, baseline: float) -> float | None:
    """``value / baseline``, or None when the baseline is 0 or either is not finite."""
    if not (math.isfinite(value) and math.isfinite(baseline)) or baseline == 0.0:
        return None
    return value / baseline
