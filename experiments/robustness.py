"""Robustness scores and breaking points of the robustness families (protocol v2).

A policy **holds a level** of a family when at least :data:`LEVEL_HELD`
(90 %) of that level's episodes are *held* (no fall, |θ2| < 1° after the
1 s settling time; :mod:`furuta_gym.metrics`). Per policy and family:

``score``
    the fraction of the family's evaluated levels held;
``held_range``
    the levels held contiguously around the nominal one, (low, high) in the
    family's unit: the policy breaks just beyond each end (None when it does
    not hold the nominal level).

``overall`` is the mean of the family scores (each family weighs the same,
whatever its number of levels). :func:`experiments.plots.plot_breaking_points`
draws the held rate of every level, per family and policy.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["LEVEL_HELD", "robustness_scores"]

#: fraction of a level's episodes that must be held for the level to count as held
LEVEL_HELD = 0.9


def _held_rate(cells: Mapping, policy: str, scenario: str) -> float:
    r = cells.get((policy, scenario, "held"))
    if r is None or r["mean"] is None:
        return math.nan
    return float(r["mean"])


def robustness_scores(
    rows: Sequence[Mapping[str, Any]], families: Sequence[Any], policies: Sequence[str]
) -> dict[str, dict[str, Any]]:
    """Per policy: ``{"families": {name: {...}}, "overall": float}`` (see the module docstring).

    Parameters
    ----------
    rows : summary rows of :func:`experiments.aggregate.summarize_sets`
    families : sequence of :class:`experiments.scenarios.Family`
    policies : labels, in order

    Each family entry holds ``levels`` (evaluated level values), ``held_rate``
    (per level), ``held`` (per level, bool), ``score``, ``held_range`` and
    ``nominal`` (the nominal level's value, or None if it was not evaluated).
    """
    cells = {(r["policy"], r["scenario"], r["metric"]): r for r in rows}
    out: dict[str, dict[str, Any]] = {}
    for p in policies:
        per_family: dict[str, Any] = {}
        for f in families:
            levels = [s for s in f.levels if (p, s.name, "held") in cells]
            if not levels:
                continue
            rates = [_held_rate(cells, p, s.name) for s in levels]
            held = [math.isfinite(x) and x >= LEVEL_HELD for x in rates]
            nominal = next((i for i, s in enumerate(levels) if _is_nominal(s)), None)
            held_range = None
            if nominal is not None and held[nominal]:
                lo = hi = nominal
                while lo > 0 and held[lo - 1]:
                    lo -= 1
                while hi < len(levels) - 1 and held[hi + 1]:
                    hi += 1
                held_range = (float(levels[lo].level), float(levels[hi].level))
            per_family[f.name] = {
                "levels": [float(s.level) for s in levels],
                "held_rate": rates,
                "held": held,
                "score": sum(held) / len(held),
                "held_range": held_range,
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
    from experiments.scenarios import OPERATOR

    return scenario.key() == OPERATOR.key()
