"""The leaderboard's ranking rule (scoring protocol v3).

Conditions. Scenarios that play the same episodes (equal
:meth:`experiments.protocol.scenarios.Scenario.key`: ``operator`` and the nominal
level of every robustness family) are one *condition*, counted once.

Criteria, in order (lower is better; the criteria of
:func:`furuta_gym.metrics.protocol_score`, each condition weighing the same):

1. ``fall_rate``: the mean over conditions of the fraction of episodes that fell;
2. ``not_navigated_rate``: the mean over conditions of the fraction not
   navigated (:mod:`furuta_gym.metrics`: not held, i.e. a fall or |θ2| ≥ 1°
   after the 1 s settling time, or, on a scenario with commands, a disk that
   did not follow them: RMS tracking > 25° with a target, agreement < 0.8 on
   pulses). Without commands navigated is held, so on FurutaHold-v0 this is
   protocol v2's not-held rate. v2 ranked by held here, so a policy upright
   while ignoring the operator counted as a success;
3. ``rms_tracking``: the mean over the conditions with an operator target of
   the mean RMS tracking error of the surviving episodes (deg; a condition
   where the policy has no survivor counts as infinite, so a fall never
   helps);
4. ``steady_rms_theta2``: the mean over conditions of the steady-state RMS
   pendulum angle (deg; a fall counts θ2_lim for its missing horizon).

The swing-up task (FurutaSwingUp-v0's scenarios; ``task="swingup"``) has its
own criteria (:func:`furuta_gym.metrics.swingup_score`), each again a mean
over its conditions:

1. ``not_swung_up_rate``: the fraction of episodes not swung up (upright
   within 1° by 8 s, then held to the end; a fall never is);
2. ``fall_rate``: the fraction that hit the cable limit (or diverged);
3. ``time_to_upright``: the mean time to upright of the episodes swung up
   (s), over the conditions where the policy swung up at least once (the
   others already count in 1; infinite when it never swung up);
4. ``work``: the mean mechanical work of the surviving episodes (J).

Order and ties. Policies are sorted by the criteria's values,
lexicographically. Each criterion also gets its run-level bootstrap
distribution (:mod:`experiments.protocol.stats`: training seeds, then shared episode
indices, per condition; the same resampled indices for every policy, so the
resamples are paired). The probability that a policy is better than the
next one down is the fraction of resamples in which its criteria tuple is
lexicographically smaller. When that probability is under 95 %, the two are
**tied**, and the lower one shares the upper one's rank. The fall and held
rates' intervals are the union of the Wilson interval (over all the
episodes of the conditions) and the bootstrap interval (the swing-up's two
rates likewise). The report's "best agent" is the first learned policy in
this order.

Seeds. For a policy with several sources (an agent's training seeds), an
entry also gives each seed's success rate (the navigated rate, swing-up: the
swung-up rate, as a mean over the same conditions; ``seed_success_rates``, in
source order) and the worst of them (``worst_seed_success_rate``) beside the
pooled value: a recipe is only as good as its worst seed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from experiments.protocol.records import EpisodeSet, PolicySpec
from experiments.protocol.scenarios import Scenario
from experiments.protocol.stats import (
    BOOTSTRAP_RESAMPLES,
    BOOTSTRAP_SEED,
    CI_LEVEL,
    as_matrix,
    bootstrap_means,
    wilson_interval,
)
from furuta_gym.metrics import PROTOCOL_SCORE, SWINGUP_PROTOCOL_SCORE
from furuta_gym.tasks import HOLD, SWINGUP, TASKS, Task

__all__ = [
    "CRITERIA",
    "P_DECIDED",
    "RANKING_RULE",
    "SWINGUP_RANKING_RULE",
    "distinct_conditions",
    "rank_policies",
    "scenarios_by_task",
]

#: the ranking criteria, in order (the names of furuta_gym.metrics.PROTOCOL_SCORE)
CRITERIA = PROTOCOL_SCORE
#: probability of being better under which two neighbours are tied
P_DECIDED = 0.95
RANKING_RULE = (
    "Rank (protocol v3): fewer falls first, then more episodes navigated (held: no fall and "
    "|θ2| < 1° after 1 s; and with commands, the disk following them: RMS tracking ≤ 25° with "
    "a target, agreement ≥ 0.8 on pulses), then a smaller RMS tracking error of the surviving "
    "episodes, then a smaller steady-state RMS θ2; "
    "each distinct condition (set of episodes) counts once, and a policy shares the rank of the "
    "one above it (a tie) unless the run-level bootstrap gives that one at least a 95 % "
    "probability of being better."
)
SWINGUP_RANKING_RULE = (
    "Rank (swing-up): more episodes swung up first (upright within 1° by 8 s and held to the "
    "end), then fewer falls (the cable limit), then a shorter mean time to upright over the "
    "episodes swung up, then less work; each distinct condition counts once, with the same "
    "95 % tie rule."
)


def distinct_conditions(scenarios: Sequence[Scenario]) -> list[Scenario]:
    """The first scenario of each distinct :meth:`Scenario.key`, in order."""
    seen: dict[str, Scenario] = {}
    for s in scenarios:
        seen.setdefault(s.key(), s)
    return list(seen.values())


def scenarios_by_task(scenarios: Sequence[Scenario]) -> dict[Task, list[Scenario]]:
    """``{"hold": [...], "swingup": [...]}``: the holding and navigation scenarios, and the
    swing-up ones (each ranked by its own rule); a task without scenarios is left out."""
    out: dict[Task, list[Scenario]] = {}
    for s in scenarios:
        out.setdefault(SWINGUP if s.task == SWINGUP else HOLD, []).append(s)
    return out


def _by_policy(sets: Sequence[EpisodeSet], specs: Sequence[PolicySpec]) -> dict:
    out: dict[tuple[str, str], list[EpisodeSet]] = {}
    for s in sets:
        out.setdefault((s.policy, s.scenario), []).append(s)
    for spec in specs:
        for key, group in out.items():
            if key[0] == spec.label:
                group.sort(key=lambda g: list(spec.sources).index(g.source))
    return out


def _valid_mean(
    values: np.ndarray, resamples: int, seed: int, empty: float = math.inf
) -> tuple[float, np.ndarray]:
    """Mean over the finite values (``empty`` where none) and its bootstrap (inf: none valid)."""
    point = float(np.nanmean(values)) if np.isfinite(values).any() else empty
    d = bootstrap_means(values, resamples=resamples, seed=seed)
    return point, np.where(np.isfinite(d), d, math.inf)


def _rate(values: np.ndarray, resamples: int, seed: int) -> tuple[float, np.ndarray]:
    return float(np.mean(values)), bootstrap_means(values, resamples=resamples, seed=seed)


def _hold_condition(
    m: dict[str, np.ndarray], tracked: bool, resamples: int, seed: int
) -> dict[str, tuple[float, np.ndarray]]:
    """The holding criteria of one condition (S × n metric matrices ``m``)."""
    out = {
        "fall_rate": _rate(m["fell"], resamples, seed),
        "not_navigated_rate": _rate(1.0 - m["navigated"], resamples, seed),
    }
    if np.isfinite(m["steady_rms_theta2"]).any():
        out["steady_rms_theta2"] = _valid_mean(m["steady_rms_theta2"], resamples, seed)
    if tracked:
        out["rms_tracking"] = _valid_mean(m["rms_tracking"], resamples, seed)
    return out


def _swingup_condition(
    m: dict[str, np.ndarray], tracked: bool, resamples: int, seed: int
) -> dict[str, tuple[float, np.ndarray]]:
    """The swing-up criteria of one condition: the time to upright over the episodes swung up."""
    t_up = np.where(m["swung_up"] > 0, m["time_to_upright"], math.nan)
    out = {
        "not_swung_up_rate": _rate(1.0 - m["swung_up"], resamples, seed),
        "fall_rate": _rate(m["fell"], resamples, seed),
        "work": _valid_mean(m["work"], resamples, seed),
    }
    # A condition where the policy never swung up (the swung-up rate counts it) is left out
    # of the time: otherwise one torque level where no policy can swing up makes the time
    # infinite for every policy and the criterion says nothing.
    if np.isfinite(t_up).any():
        out["time_to_upright"] = _valid_mean(t_up, resamples, seed)
    return out


#: task -> the per-episode metric of success (per seed: ``seed_success_rates``)
SUCCESS_METRIC = {"hold": "navigated", "swingup": "swung_up"}

#: task -> (criteria in order, the per-condition criteria, the criteria that are rates)
_PROTOCOLS = {
    HOLD: (PROTOCOL_SCORE, _hold_condition, ("fall_rate", "not_navigated_rate")),
    SWINGUP: (SWINGUP_PROTOCOL_SCORE, _swingup_condition, ("not_swung_up_rate", "fall_rate")),
}


def _criteria(
    groups: dict[str, list[EpisodeSet]],
    conditions: Sequence[Scenario],
    tracked: set[str],
    resamples: int,
    seed: int,
    task: Task = HOLD,
) -> tuple[dict[str, float], dict[str, np.ndarray], int, np.ndarray]:
    """Point values and (B,) bootstrap distributions of the criteria for one policy, its
    episode count, and each source's success rate (mean over the conditions)."""
    criteria, per_condition, _ = _PROTOCOLS[task]
    point: dict[str, list[float]] = {c: [] for c in criteria}
    dist: dict[str, list[np.ndarray]] = {c: [] for c in criteria}
    per_seed: list[np.ndarray] = []
    success = SUCCESS_METRIC[task]
    episodes = 0
    for cond in conditions:
        group = groups.get(cond.name)
        if not group:
            continue
        m = {name: as_matrix([g.metrics[name] for g in group]) for name in group[0].metrics}
        per_seed.append(np.mean(m[success], axis=1))
        episodes += m["fell"].size
        for c, (value, d) in per_condition(m, cond.name in tracked, resamples, seed).items():
            point[c].append(value)
            dist[c].append(d)
    # A criterion no condition defines: neutral (0: no target to track on FurutaHold-v0),
    # except the time to upright of a policy that never swung up (infinite).
    empty = {"time_to_upright": math.inf}
    values = {c: float(np.mean(v)) if v else empty.get(c, 0.0) for c, v in point.items()}
    dists = {
        c: np.mean(np.vstack(v), axis=0) if v else np.full(resamples, empty.get(c, 0.0))
        for c, v in dist.items()
    }
    # each source's success rate over the conditions (none when the sources differ in number)
    sizes = {v.size for v in per_seed}
    seed_success = np.mean(np.vstack(per_seed), axis=0) if len(sizes) == 1 else np.array([])
    return values, dists, episodes, seed_success


def _held_rate(groups: dict[str, list[EpisodeSet]], conditions: Sequence[Scenario]) -> float:
    """The mean over the conditions of the fraction of episodes held (protocol v2's
    success; shown beside the navigated rate, no longer a criterion)."""
    rates = [
        float(np.mean(as_matrix([g.metrics["held"] for g in groups[c.name]])))
        for c in conditions
        if groups.get(c.name)
    ]
    return float(np.mean(rates)) if rates else 0.0


def _interval(dist: np.ndarray, level: float) -> tuple[float | None, float | None]:
    finite = dist[np.isfinite(dist)]
    if finite.size < dist.size / 2:  # mostly infinite: no useful interval
        return None, None
    alpha = (1 - level) / 2
    low, high = np.quantile(finite, [alpha, 1 - alpha])
    return float(low), float(high)


def _p_better(
    a: dict[str, np.ndarray], b: dict[str, np.ndarray], criteria: Sequence[str] = CRITERIA
) -> float:
    """Fraction of paired resamples where ``a``'s criteria tuple is lexicographically smaller."""
    n = a[criteria[0]].size
    decided = np.zeros(n, dtype=bool)
    better = np.zeros(n, dtype=bool)
    for c in criteria:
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
    task: Task = HOLD,
) -> list[dict[str, Any]]:
    """The policies in leaderboard order (see the module docstring).

    ``task`` ``"swingup"`` ranks by the swing-up criteria
    (:data:`furuta_gym.metrics.SWINGUP_PROTOCOL_SCORE`: not swung up, fell,
    time to upright, work; :data:`SWINGUP_RANKING_RULE`) instead of the
    holding ones; ``"hold"`` and ``"nav"`` share the holding rule.

    Returns
    -------
    list of dict
        One per evaluated policy: ``rank`` (shared by tied policies),
        ``position`` (1, 2, ...), ``policy``, ``kind``, ``seeds`` (agents),
        ``conditions`` (how many distinct conditions), ``episodes``,
        ``criteria`` ({name: {"value", "ci_low", "ci_high"}}),
        ``fall_rate``, ``held_rate`` and ``navigated_rate`` (values;
        swing-up: ``fall_rate`` and ``swung_up_rate``), ``success_rate`` (the
        navigated or swung-up rate), ``seed_success_rates`` (one per source, in
        order) and ``worst_seed_success_rate`` (their minimum; both None for a
        single source), ``p_better_than_next`` (None for the last) and
        ``tied_with_above``.
    """
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; valid: {', '.join(TASKS)}")
    task = SWINGUP if task == SWINGUP else HOLD
    order, _, rates = _PROTOCOLS[task]
    # only the scenarios of the task: the other task's are ranked by their own rule
    conditions = distinct_conditions(scenarios_by_task(scenarios).get(task, []))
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
    entries: list[dict[str, Any]] = []
    for spec in specs:
        names = {c.name for c in conditions}
        groups = {s: g for (p, s), g in by_key.items() if p == spec.label and s in names}
        if not groups:  # not evaluated on these scenarios (e.g. a policy of the other task)
            continue
        values, dists, episodes, seed_success = _criteria(
            groups, conditions, tracked, resamples, seed, task
        )
        several = spec.kind != "baseline" and seed_success.size > 1
        criteria = {}
        for c in order:
            low, high = _interval(dists[c], level)
            if c in rates and episodes:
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
                **(
                    {"swung_up_rate": 1.0 - values["not_swung_up_rate"]}
                    if task == "swingup"
                    else {
                        "held_rate": _held_rate(groups, conditions),
                        "navigated_rate": 1.0 - values["not_navigated_rate"],
                    }
                ),
                "success_rate": 1.0 - values[order[0] if task == "swingup" else order[1]],
                "seed_success_rates": [float(x) for x in seed_success] if several else None,
                "worst_seed_success_rate": float(np.min(seed_success)) if several else None,
                "_dists": dists,
                "_key": tuple(values[c] if math.isfinite(values[c]) else math.inf for c in order),
            }
        )
    entries.sort(key=lambda e: e["_key"])
    for i, e in enumerate(entries):
        nxt = entries[i + 1] if i + 1 < len(entries) else None
        e["p_better_than_next"] = _p_better(e["_dists"], nxt["_dists"], order) if nxt else None
    for i, e in enumerate(entries):
        e["position"] = i + 1
        above = entries[i - 1] if i else None
        e["tied_with_above"] = bool(above and above["p_better_than_next"] < P_DECIDED)
        e["rank"] = above["rank"] if above is not None and e["tied_with_above"] else i + 1
    for e in entries:
        del e["_dists"], e["_key"]
    return entries
