"""The leaderboard's ranking rule (scoring protocol v2).

Conditions. Scenarios that play the same episodes (equal
:meth:`experiments.scenarios.Scenario.key`: ``operator`` and the nominal
level of every robustness family) are one *condition*, counted once.

Criteria, in order (lower is better; the criteria of
:func:`furuta_gym.metrics.protocol_score`, each condition weighing the same):

1. ``fall_rate``: the mean over conditions of the fraction of episodes that fell;
2. ``not_held_rate``: the mean over conditions of the fraction not held
   (a fall, or |θ2| ≥ 1° after the 1 s settling time);
3. ``rms_tracking``: the mean over the conditions with an operator target of
   the mean RMS tracking error of the surviving episodes (deg; a condition
   where the policy has no survivor counts as infinite, so a fall never
   helps);
4. ``steady_rms_theta2``: the mean over conditions of the steady-state RMS
   pendulum angle (deg; a fall counts θ2_lim for its missing horizon).

Order and ties. Policies are sorted by the criteria's values,
lexicographically. Each criterion also gets its run-level bootstrap
distribution (:mod:`experiments.stats`: training seeds, then shared episode
indices, per condition; the same resampled indices for every policy, so the
resamples are paired). The probability that a policy is better than the
next one down is the fraction of resamples in which its criteria tuple is
lexicographically smaller. When that probability is under 95 %, the two are
**tied**, and the lower one shares the upper one's rank. The fall and held
rates' intervals are the union of the Wilson interval (over all the
episodes of the conditions) and the bootstrap interval. The report's "best
agent" is the first learned policy in this order.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from experiments.evaluate import EpisodeSet, PolicySpec
from experiments.scenarios import Scenario
from experiments.stats import (
    BOOTSTRAP_RESAMPLES,
    BOOTSTRAP_SEED,
    CI_LEVEL,
    as_matrix,
    bootstrap_means,
    wilson_interval,
)
from furuta_gym.metrics import PROTOCOL_SCORE

__all__ = ["CRITERIA", "P_DECIDED", "RANKING_RULE", "distinct_conditions", "rank_policies"]

#: the ranking criteria, in order (the names of furuta_gym.metrics.PROTOCOL_SCORE)
CRITERIA = PROTOCOL_SCORE
#: probability of being better under which two neighbours are tied
P_DECIDED = 0.95
RANKING_RULE = (
    "Rank: fewer falls first, then more episodes held (no fall, |θ2| < 1° after 1 s), then a "
    "smaller RMS tracking error of the surviving episodes, then a smaller steady-state RMS θ2; "
    "each distinct condition (set of episodes) counts once, and a policy shares the rank of the "
    "one above it (a tie) unless the run-level bootstrap gives that one at least a 95 % "
    "probability of being better."
)
_RATES = ("fall_rate", "not_held_rate")


def distinct_conditions(scenarios: Sequence[Scenario]) -> list[Scenario]:
    """The first scenario of each distinct :meth:`Scenario.key`, in order."""
    seen: dict[str, Scenario] = {}
    for s in scenarios:
        seen.setdefault(s.key(), s)
    return list(seen.values())


def _by_policy(sets: Sequence[EpisodeSet], specs: Sequence[PolicySpec]) -> dict:
    out: dict[tuple[str, str], list[EpisodeSet]] = {}
    for s in sets:
        out.setdefault((s.policy, s.scenario), []).append(s)
    for spec in specs:
        for key, group in out.items():
            if key[0] == spec.label:
                group.sort(key=lambda g: list(spec.sources).index(g.source))
    return out


def _criteria(
    groups: dict[str, list[EpisodeSet]],
    conditions: Sequence[Scenario],
    tracked: set[str],
    resamples: int,
    seed: int,
) -> tuple[dict[str, float], dict[str, np.ndarray], int]:
    """Point values and (B,) bootstrap distributions of the criteria for one policy."""
    point: dict[str, list[float]] = {c: [] for c in CRITERIA}
    dist: dict[str, list[np.ndarray]] = {c: [] for c in CRITERIA}
    episodes = 0
    for cond in conditions:
        group = groups.get(cond.name)
        if not group:
            continue
        fell = as_matrix([g.metrics["fell"] for g in group])
        held = as_matrix([g.metrics["held"] for g in group])
        episodes += fell.size
        point["fall_rate"].append(float(np.mean(fell)))
        dist["fall_rate"].append(bootstrap_means(fell, resamples=resamples, seed=seed))
        point["not_held_rate"].append(float(np.mean(1.0 - held)))
        dist["not_held_rate"].append(bootstrap_means(1.0 - held, resamples=resamples, seed=seed))
        steady = as_matrix([g.metrics["steady_rms_theta2"] for g in group])
        if np.isfinite(steady).any():
            point["steady_rms_theta2"].append(float(np.nanmean(steady)))
            d = bootstrap_means(steady, resamples=resamples, seed=seed)
            dist["steady_rms_theta2"].append(np.where(np.isfinite(d), d, math.inf))
        if cond.name in tracked:
            track = as_matrix([g.metrics["rms_tracking"] for g in group])
            point["rms_tracking"].append(
                float(np.nanmean(track)) if np.isfinite(track).any() else math.inf
            )
            d = bootstrap_means(track, resamples=resamples, seed=seed)
            dist["rms_tracking"].append(np.where(np.isfinite(d), d, math.inf))
    values = {c: float(np.mean(v)) if v else 0.0 for c, v in point.items()}
    dists = {
        c: np.mean(np.vstack(v), axis=0) if v else np.zeros(resamples) for c, v in dist.items()
    }
    return values, dists, episodes


def _interval(dist: np.ndarray, level: float) -> tuple[float | None, float | None]:
    finite = dist[np.isfinite(dist)]
    if finite.size < dist.size / 2:  # mostly infinite: no useful interval
        return None, None
    alpha = (1 - level) / 2
    low, high = np.quantile(finite, [alpha, 1 - alpha])
    return float(low), float(high)


def _p_better(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> float:
    """Fraction of paired resamples where ``a``'s criteria tuple is lexicographically smaller."""
    n = a[CRITERIA[0]].size
    decided = np.zeros(n, dtype=bool)
    better = np.zeros(n, dtype=bool)
    for c in CRITERIA:
        x, y = a[c], b[c]
        with np.errstate(invalid="ignore"):
            differ = ~decided & ~((x == y) | (np.abs(x - y) <= 1e-12))
        better |= differ & (x < y)
        decided |= differ
    return float(np.mean(better))


def rank_policies(
    sets: Sequence[EpisodeSet],
    specs: Sequence[PolicySpec],
    scenarios: Sequence[Scenario],
    *,
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
    level: float = CI_LEVEL,
) -> list[dict[str, Any]]:
    """The policies in leaderboard order (see the module docstring).

    Returns
    -------
    list of dict
        One per evaluated policy: ``rank`` (shared by tied policies),
        ``position`` (1, 2, ...), ``policy``, ``kind``, ``seeds`` (agents),
        ``conditions`` (how many distinct conditions), ``episodes``,
        ``criteria`` ({name: {"value", "ci_low", "ci_high"}}),
        ``fall_rate`` and ``held_rate`` (values), ``p_better_than_next``
        (None for the last) and ``tied_with_above``.
    """
    conditions = distinct_conditions(scenarios)
    by_key = _by_policy(sets, specs)
    tracked = {
        c.name
        for c in conditions
        if any(
            np.isfinite(g.metrics["rms_tracking"]).any()
            for (p, s), group in by_key.items()
            if s == c.name
            for g in group
        )
    }
    entries = []
    for spec in specs:
        groups = {s: g for (p, s), g in by_key.items() if p == spec.label}
        if not groups:
            continue
        values, dists, episodes = _criteria(groups, conditions, tracked, resamples, seed)
        criteria = {}
        for c in CRITERIA:
            low, high = _interval(dists[c], level)
            if c in _RATES and episodes:
                w_low, w_high = wilson_interval(values[c] * episodes, episodes, level)
                low = w_low if low is None else min(low, w_low)
                high = w_high if high is None else max(high, w_high)
            criteria[c] = {"value": values[c], "ci_low": low, "ci_high": high}
        entries.append(
            {
                "policy": spec.label,
                "kind": spec.kind,
                "seeds": len(spec.sources) if spec.kind != "baseline" else None,
                "conditions": sum(c.name in groups for c in conditions),
                "episodes": episodes,
                "criteria": criteria,
                "fall_rate": values["fall_rate"],
                "held_rate": 1.0 - values["not_held_rate"],
                "_dists": dists,
                "_key": tuple(
                    values[c] if math.isfinite(values[c]) else math.inf for c in CRITERIA
                ),
            }
        )
    entries.sort(key=lambda e: e["_key"])
    for i, e in enumerate(entries):
        nxt = entries[i + 1] if i + 1 < len(entries) else None
        e["p_better_than_next"] = _p_better(e["_dists"], nxt["_dists"]) if nxt else None
    for i, e in enumerate(entries):
        e["position"] = i + 1
        above = entries[i - 1] if i else None
        e["tied_with_above"] = bool(above and above["p_better_than_next"] < P_DECIDED)
        e["rank"] = above["rank"] if e["tied_with_above"] else i + 1
    for e in entries:
        del e["_dists"], e["_key"]
    return entries
