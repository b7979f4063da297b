"""The choice of ``lqg-track``'s reference shaping on validation episodes (issue 23).

Every grid point (v rad/s, β, τ_b s) of :class:`baselines.lqg_track.LQGTrackController` plays
the operator scenario's validation episodes of ``furuta tune``
(:func:`experiments.cli.tune.validation_sets`: the operator scenario's options, seeds from
510 000 on), checked disjoint from every evaluation scenario's seeds
(:func:`experiments.cli.tune.evaluation_seeds`). ``hinf`` plays them too. Among the points
whose mean RMS torque is within :data:`TORQUE_CAP` × ``hinf``'s (the issue's budget is 2×;
the cap keeps a margin for other episodes), the chosen one is the best by the protocol's own
order (:data:`furuta_gym.metrics.PROTOCOL_SCORE`, v3): fewest falls, then most episodes
navigated (held, |θ2| < 1° after 1 s, and tracking ≤ 25°), then the lowest RMS tracking. A
faster reference tracks better but tilts the pendulum past 1° and so is never held: the
protocol, not the tracking alone, decides.

Run: ``python -m experiments.studies.track_design [--episodes 50]`` (about 2 minutes on one core).
"""

from __future__ import annotations

import argparse
import itertools
import math
from typing import Any

import numpy as np

__all__ = ["GRID", "TORQUE_CAP", "choose", "main", "score_grid"]

#: Largest mean RMS torque allowed, as a multiple of hinf's on the same episodes.
TORQUE_CAP = 1.8
#: (speed rad/s, boost β, boost_tau s); β = 0 once per speed (τ_b then has no effect); β < 0
#: blends the step with a lag (β = −1: a first-order lag).
GRID: tuple[tuple[float, float, float], ...] = tuple(
    (v, b, t if b else 0.0)
    for v in (0.12, 0.15, 0.18, 0.2, 0.25)
    for b, t in itertools.chain([(0.0, 0.0)], itertools.product((-0.5, 0.3, 0.6, 1.0), (0.1, 0.2)))
)


def _summary(episodes: list[dict[str, float]]) -> dict[str, float]:
    kept = [e for e in episodes if not e["fell"]]
    mean = lambda k: float(np.mean([e[k] for e in kept])) if kept else math.nan  # noqa: E731
    return {
        "falls": float(sum(bool(e["fell"]) for e in episodes)),
        "rms_tracking": mean("rms_tracking"),
        "rms_torque": mean("rms_torque"),
        "held": float(np.mean([e["held"] for e in episodes])),
        "navigated": float(np.mean([e["navigated"] for e in episodes])),
    }


def score_grid(
    grid: tuple[tuple[float, float, float], ...] = GRID, episodes: int = 50
) -> tuple[dict[str, float], list[dict[str, Any]]]:
    """(hinf's summary, one summary per grid point) on the operator validation episodes."""
    from agents.evaluation import evaluate
    from baselines.controllers import HInfObserverController
    from baselines.lqg_track import LQGTrackController
    from experiments.cli.tune import evaluation_seeds, validation_sets

    (op,) = [v for v in validation_sets("FurutaNav-v0", episodes) if v.name.startswith("operator")]
    for seeds in evaluation_seeds(op.env_id):
        if set(op.seeds) & set(seeds):
            raise ValueError(f"validation seeds {op.seeds} meet evaluation seeds {seeds}")

    def play(policy: Any) -> dict[str, float]:
        return _summary(
            evaluate(policy, op.env_id, op.options, n_episodes=op.episodes, seed=op.seed)
        )

    ref = play(HInfObserverController())
    rows = []
    for v, b, t in grid:
        s = play(LQGTrackController(speed=v, boost=b, boost_tau=t))
        rows.append({"speed": v, "boost": b, "boost_tau": t, **s})
    return ref, rows


def choose(ref: dict[str, float], rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The row best by the protocol's order (falls, then navigated rate, then RMS tracking)
    among those with a mean RMS torque ≤ :data:`TORQUE_CAP` × hinf's."""
    ok = [r for r in rows if r["rms_torque"] <= TORQUE_CAP * ref["rms_torque"]]
    if not ok:
        raise ValueError("no grid point meets the torque cap")
    return min(ok, key=lambda r: (r["falls"], -r["navigated"], r["rms_tracking"]))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=50, help="validation episodes")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be >= 1")
    ref, rows = score_grid(episodes=args.episodes)
    print(
        f"hinf: tracking {ref['rms_tracking']:.2f}°, torque {ref['rms_torque']:.5f} N·m, "
        f"held {ref['held']:.2f}, navigated {ref['navigated']:.2f}"
    )
    print("speed  boost  tau   falls  held  navigated  tracking  ×hinf  torque ×hinf")
    for r in rows:
        print(
            f"{r['speed']:5.2f}  {r['boost']:5.1f}  {r['boost_tau']:4.1f}  {r['falls']:5.0f}  "
            f"{r['held']:4.2f}  {r['navigated']:9.2f}  "
            f"{r['rms_tracking']:8.2f}  {r['rms_tracking'] / ref['rms_tracking']:5.3f}  "
            f"{r['rms_torque'] / ref['rms_torque']:5.2f}"
        )
    best = choose(ref, rows)
    print(f"chosen: speed {best['speed']}, boost {best['boost']}, boost_tau {best['boost_tau']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
