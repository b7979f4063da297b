"""The choice of ``swingup``'s settings on validation episodes (issue 23).

Every candidate of :data:`CANDIDATES` (settings of :class:`baselines.swingup.SwingUpController`)
plays the validation twins of issue 23's swing-up targets (:func:`validation_scenarios`):
``swingup-montecarlo``, ``swingup_delay@20ms``, ``swingup_R_h@-25%`` and ``@+25%``,
``swingup_torque@0.15Nm`` and ``@0.3Nm`` and the nominal ``swingup``, each with its own
options and seeds from ``900 000 + 10 000·k`` on instead of the scenario's, checked disjoint
from every swing-up evaluation scenario's seeds
(:func:`experiments.cli.tune.evaluation_seeds`). The chosen one is the best by its worst
target: the highest lowest swung-up rate, then the fewest cable falls in all, then the
shortest mean time to upright. Each episode's failure is also classified
(:func:`failure`): never near the top, near but never caught, caught and lost, upright
only after the deadline, or the cable.

The candidates are the shipped settings with each catch (``lqg-catch``, ``lqg``, and
``hinf-pole``, the first design's), the runners-up of a random search around them on the
same validation episodes, and with ``--catch-grid`` the Kalman weights of the ``lqg`` catch
(:func:`catch_grid`), where ``lqg-catch`` came from. The shipped settings come from a second
random search (19 points around "before the second search", on the Monte Carlo twin with
500 episodes), its best confirmed on 500 fresh Monte Carlo draws (seeds 980 000 onwards):
94 % against 90 %.

Run: ``python -m experiments.studies.swingup_design [--episodes 100] [--catch-grid]`` (about
20 s per candidate on one core with 100 episodes; the Monte Carlo set gets twice as many).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from typing import Any

import numpy as np

__all__ = [
    "CANDIDATES",
    "TARGETS",
    "VALIDATION_SEED",
    "catch_grid",
    "choose",
    "failure",
    "main",
    "score",
    "validation_scenarios",
]

#: First validation seed; target k gets ``VALIDATION_SEED + 10 000·k`` onwards.
VALIDATION_SEED = 900_000
#: Issue 23's swing-up targets (and the nominal scenario), in that order.
TARGETS = (
    "swingup-montecarlo",
    "swingup_delay@20ms",
    "swingup_R_h@-25%",
    "swingup_R_h@+25%",
    "swingup",
    "swingup_torque@0.15Nm",
    "swingup_torque@0.3Nm",
)
#: Candidate settings (name -> SwingUpController keyword arguments); the first is shipped.
CANDIDATES: dict[str, dict[str, Any]] = {
    "shipped (lqg-catch)": {},
    "lqg catch": {"catch": "lqg"},
    "hinf-pole catch": {"catch": "hinf-pole"},
    "before the second search": {
        "energy_target": 0.013,
        "k_energy": 1.68,
        "k_p": 0.0229,
        "k_d": 0.0121,
        "hold_cos": -0.3,
        "catch_angle": 0.51,
        "release_angle": 0.98,
    },
    "narrow catch": {
        "energy_target": 0.0084,
        "k_energy": 1.48,
        "k_p": 0.0167,
        "k_d": 0.0064,
        "hold_cos": -0.45,
        "catch_angle": 0.2765,
        "release_angle": 1.2147,
    },
    "pump capped at 0.18 N·m": {
        "energy_target": 0.0088,
        "k_energy": 1.7131,
        "k_p": 0.0312,
        "k_d": 0.0082,
        "hold_cos": -0.371,
        "catch_angle": 0.411,
        "release_angle": 0.8055,
        "pump_limit": 0.18,
    },
    "stronger gain": {
        "energy_target": 0.0125,
        "k_energy": 2.2038,
        "k_p": 0.0201,
        "k_d": 0.0114,
        "hold_cos": -0.18,
        "catch_angle": 0.5146,
        "release_angle": 0.79,
    },
}


def catch_grid() -> dict[str, dict[str, Any]]:
    """The Kalman weights of the ``lqg`` catch tried (``--catch-grid``): design delay 1 or 2
    steps, torque noise 10, 20 or 40 mN·m and process noise 1, 2 or 4 mrad of w per step
    (``lqg``'s own: 2 steps, 2 mN·m, 2 mrad); the shipped ``lqg-catch`` is 1, 10, 4."""
    from baselines.controllers import StateSpaceController
    from baselines.lqg import lqg_design

    out = {}
    for delay in (1, 2):
        for torque_std in (1e-2, 2e-2, 4e-2):
            for w_std in (1e-3, 2e-3, 4e-3):
                design = lqg_design(0.01, delay=delay, torque_std=torque_std, w_std=w_std)
                name = f"lqg d={delay} torque {torque_std * 1e3:g} mN·m w {w_std * 1e3:g} mrad"
                out[name] = {"catch": StateSpaceController(design)}
    return out


def validation_scenarios(episodes: int = 100) -> list:
    """The targets' scenarios with validation seeds (the Monte Carlo one with 2×episodes).

    Raises ValueError if any validation seed is an evaluation scenario's.
    """
    from experiments.cli.tune import evaluation_seeds
    from experiments.protocol.scenarios import SWINGUP_SCENARIOS

    out = []
    for k, name in enumerate(TARGETS):
        n = 2 * episodes if name == "swingup-montecarlo" else episodes
        s = dataclasses.replace(
            SWINGUP_SCENARIOS[name], seed=VALIDATION_SEED + 10_000 * k, episodes=n
        )
        for seeds in evaluation_seeds(s.env_id):
            if set(s.episode_seeds()) & set(seeds):
                raise ValueError(f"validation seeds of {name} meet evaluation seeds {seeds}")
        out.append(s)
    return out


def failure(trace: Any, metrics: dict[str, float], catch_angle: float) -> str:
    """What became of one episode: ``"up"``, ``"cable"`` (the episode ended), ``"never near"``
    (|θ2| never below ``catch_angle``), ``"not caught"`` (never within 1°), ``"lost"``
    (within 1° once, not at the end) or ``"late"`` (upright for good after the deadline)."""
    th2 = np.abs(np.angle(np.exp(1j * trace.state[:, 2])))
    if metrics["swung_up"] > 0:
        return "up"
    if trace.terminated:
        return "cable"
    if not (th2 < catch_angle).any():
        return "never near"
    if not (th2 < math.radians(1.0)).any():
        return "not caught"
    return "late" if th2[-1] < math.radians(1.0) else "lost"


def score(settings: dict[str, Any], scenarios: list) -> dict[str, dict[str, Any]]:
    """Per scenario: swung-up rate, cable falls, mean time to upright, failure counts."""
    from baselines.swingup import SwingUpController
    from experiments.run.rollout import run_episodes

    out = {}
    for s in scenarios:
        res = run_episodes(
            lambda env: SwingUpController.for_env(env, **settings), s, keep=range(s.episodes)
        )
        m = res.metrics
        angle = SwingUpController(**settings).catch_angle
        kinds: dict[str, int] = {}
        for i in range(s.episodes):
            kind = failure(res.traces[i], {k: v[i] for k, v in m.items()}, angle)
            kinds[kind] = kinds.get(kind, 0) + 1
        up = m["swung_up"] > 0
        out[s.name] = {
            "swung_up": float(np.mean(up)),
            "falls": int(np.sum(m["fell"])),
            "time_to_upright": float(np.mean(m["time_to_upright"][up])) if up.any() else math.inf,
            "failures": {k: v for k, v in kinds.items() if k != "up"},
        }
    return out


def choose(rows: dict[str, dict[str, dict[str, Any]]]) -> str:
    """The candidate best by its worst swung-up rate, then total falls, then mean time."""

    def key(name: str) -> tuple[float, int, float]:
        r = rows[name].values()
        return (
            -min(x["swung_up"] for x in r),
            sum(x["falls"] for x in r),
            float(np.mean([x["time_to_upright"] for x in r])),
        )

    return min(rows, key=key)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=100, help="validation episodes")
    parser.add_argument(
        "--catch-grid", action="store_true", help="also the catch's Kalman weights (18 more)"
    )
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be >= 1")
    scenarios = validation_scenarios(args.episodes)
    candidates = dict(CANDIDATES)
    if args.catch_grid:
        candidates.update(catch_grid())
    rows = {}
    for name, settings in candidates.items():
        rows[name] = score(settings, scenarios)
        print(name)
        for s, r in rows[name].items():
            print(
                f"  {s:24s} up {r['swung_up']:.2f}  cable {r['falls']:3d}  "
                f"t_up {r['time_to_upright']:.2f} s  {r['failures']}"
            )
    print(f"chosen: {choose(rows)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
