"""Robustness scores and breaking points of the robustness families (protocol v3).

A policy **passes a level** of a family when at least :data:`LEVEL_PASSED`
(90 %) of that level's episodes are a success (:func:`success_metric`): on a
FurutaNav-v0 scenario *navigated* (held, and the disk followed the commands:
RMS tracking ≤ 25° to the operator's target, agreement ≥ 0.8 on pulses), on a
holding-only scenario *held* (no fall, |θ2| < 1° after the 1 s settling time;
:mod:`furuta_gym.metrics`). Protocol v2 counted held everywhere, so a policy
upright while its disk ran 75-190° away from the operator's target passed.
The swing-up families keep their own rule (the swung-up rate per level,
:mod:`experiments.report.writer`). Per policy and family:

``score``
    the fraction of the family's evaluated levels passed;
``passed_range``
    the levels passed contiguously around the nominal one, (low, high) in the
    family's unit: the policy breaks just beyond each end (None when it does
    not pass the nominal level).

``overall`` is the mean of the family scores (each family weighs the same,
whatever its number of levels). :func:`experiments.report.plots.plot_breaking_points`
draws the success rate of every level, per family and policy.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["LEVEL_PASSED", "robustness_scores", "success_metric"]

#: fraction of a level's episodes that must be a success for the level to pass
LEVEL_PASSED = 0.9


def success_metric(scenario: Any) -> str:
    """The per-episode success of a holding or navigation scenario: ``"navigated"`` on
    FurutaNav-v0, ``"held"`` on a holding-only env (where the two are equal anyway)."""
    return "navigated" if scenario.env_id == "FurutaNav-v0" else "held"


def _rate(cells: Mapping, policy: str, scenario: Any) -> float:
    r = cells.get((policy, scenario.name, success_metric(scenario)))
    if r is None or r["mean"] is None:
        return math.nan
    return float(r["mean"])


def robustness_scores(
    rows: Sequence[Mapping[str, Any]], families: Sequence[Any], policies: Sequence[str]
) -> dict[str, dict[str, Any]]:
    """Per policy: ``{"families": {name: {...}}, "overall": float}`` (see the module docstring).

    Parameters
    ----------
    rows : summary rows of :func:`experiments.protocol.aggregate.summarize_sets`
    families : sequence of :class:`experiments.protocol.scenarios.Family`
    policies : labels, in order

    Returns
    -------
    dict
        Per policy, ``{"families": {name: entry}, "overall": score}``.
        Each family entry holds ``levels`` (evaluated level values), ``metric``
        (the success metric of its levels), ``success_rate`` (per level),
        ``passed`` (per level, bool), ``score``, ``passed_range`` and ``nominal``
        (the nominal level's value, or None if it was not evaluated).
    """
    cells = {(r["policy"], r["scenario"], r["metric"]): r for r in rows}
    out: dict[str, dict[str, Any]] = {}
    for p in policies:
        per_family: dict[str, Any] = {}
        for f in families:
            levels = [s for s in f.levels if (p, s.name, success_metric(s)) in cells]
            if not levels:
                continue
            rates = [_rate(cells, p, s) for s in levels]
            passed = [math.isfinite(x) and x >= LEVEL_PASSED for x in rates]
            nominal = next((i for i, s in enumerate(levels) if _is_nominal(s)), None)
            passed_range = None
            if nominal is not None and passed[nominal]:
                lo = hi = nominal
                while lo > 0 and passed[lo - 1]:
                    lo -= 1
                while hi < len(levels) - 1 and passed[hi + 1]:
                    hi += 1
                passed_range = (float(levels[lo].level), float(levels[hi].level))
            per_family[f.name] = {
                "levels": [float(s.level) for s in levels],
                "metric": success_metric(levels[0]),
                "success_rate": rates,
                "passed": passed,
                "score": sum(passed) / len(passed),
                "passed_range": passed_range,
                "nominal": None if nominal is None else float(levels[nominal].level),
            }
        if per_family:
            out[p] = {
                "families": per_family,
                "overall": sum(v["score"] for v in per_family.values()) / len(per_family),
            }
    return out


def _is_nominal(scenario: Any) -> bool:
    """Whether a family level is the unperturbed operator scenario."""
    from experiments.protocol.scenarios import OPERATOR

    return scenario.key() == OPERATOR.key()
