"""The protocol's record types: what is evaluated and what one evaluation returns.

:class:`PolicySpec` names a policy (a baseline, a trained agent's seeds or custom
objects); :class:`EpisodeSet` holds the per-episode metrics of one policy source in one
scenario. The rollout engine (:mod:`experiments.run.rollout`) produces them and the
scoring (:mod:`experiments.protocol.aggregate`, :mod:`experiments.protocol.ranking`)
reads them, so they live below both.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from furuta_gym.metrics import EpisodeTrace

__all__ = ["EpisodeSet", "PolicySpec"]


@dataclass(frozen=True)
class PolicySpec:
    """A policy to evaluate: a label and one source per training seed.

    Attributes
    ----------
    label : str
        Its name in the results (``hinf``, ``ppo``...).
    kind : {"baseline", "agent", "custom"}
    sources : tuple of str
        The baseline's name, or the run directories (one per training seed),
        or names of the custom policy objects.
    objects : tuple
        A custom policy's objects, one per source (see :meth:`custom`).
    """

    label: str
    kind: str
    sources: tuple[str, ...]
    objects: tuple[Any, ...] = field(default=(), compare=False, repr=False)

    @classmethod
    def custom(cls, label: str, *policies: Any) -> PolicySpec:
        """Your own policy: any object with SB3's ``predict(obs, state, episode_start,
        deterministic) -> (actions, state)`` on a batch of observations (N, 5), and
        optionally ``reset()``. Several objects are several training seeds of one agent
        (their episodes are pooled, with run-level intervals)."""
        if not policies:
            raise ValueError("PolicySpec.custom needs at least one policy object")
        for p in policies:
            if not callable(getattr(p, "predict", None)):
                raise ValueError(f"policy {label!r}: {p!r} has no predict method")
        names = (
            (label,) if len(policies) == 1 else tuple(f"{label}[{i}]" for i in range(len(policies)))
        )
        return cls(label, "custom", names, tuple(policies))

    def describe(self) -> dict[str, Any]:
        """What results.json records of the policy: label, kind, sources (and an agent's runs)."""
        out: dict[str, Any] = {
            "label": self.label,
            "kind": self.kind,
            "sources": list(self.sources),
        }
        if self.kind == "agent":
            out["runs"] = [_run_summary(Path(s)) for s in self.sources]
        return out


def _run_summary(path: Path) -> dict[str, Any]:
    """What results.json records of a trained run: its directory and metadata.json."""
    import json

    meta_path = path / "metadata.json"
    try:
        meta = json.loads(meta_path.read_text())
    except (OSError, ValueError):
        meta = None
    return {"path": str(path), "metadata": meta}


@dataclass
class EpisodeSet:
    """The episodes of one policy source in one scenario.

    Attributes
    ----------
    scenario : str
    policy : str
        The PolicySpec label.
    source : str
        The baseline name or run directory.
    train_seed : int or None
    episode : ndarray (n,) of int
        Episode indices i (seeds ``scenario.seed + i``).
    seed : ndarray (n,) of int
    steps : ndarray (n,) of int
        Steps played.
    metrics : dict of str -> ndarray (n,)
        Every metric of METRICS per episode.
    traces : dict of int -> EpisodeTrace
        The traces of the kept episodes (by episode index).
    estimates : dict of int -> ndarray (T, 3)
        The disturbance observer's (ŵ1, ŵ, ŵ3) of the kept episodes, when asked.
    observations : dict of int -> ndarray (T, 5)
        The observations after each step of the kept episodes.
    """

    scenario: str
    policy: str
    source: str
    train_seed: int | None
    episode: np.ndarray
    seed: np.ndarray
    steps: np.ndarray
    metrics: dict[str, np.ndarray]
    traces: dict[int, EpisodeTrace] = field(default_factory=dict)
    estimates: dict[int, np.ndarray] = field(default_factory=dict)
    observations: dict[int, np.ndarray] = field(default_factory=dict)
