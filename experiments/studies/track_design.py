"""The choice of ``lqg-track``'s reference (issue 23) on validation episodes.

Every grid point (v rad/s, acceleration time s, jerk time s, lead β, the share of the
magnets' nominal pull planned for) of
:class:`baselines.lqg_track.LQGTrackController` plays two validation sets, both checked
disjoint from every evaluation scenario's seeds (:func:`experiments.cli.tune.evaluation_seeds`):

* the operator scenario's validation episodes of ``furuta tune``
  (:func:`experiments.cli.tune.validation_sets`, seeds from 510 000 on);
* Monte Carlo plant draws: the ``montecarlo`` scenario's parameter and magnet ranges with the
  nominal sensors (:data:`MC_SEED` = 530 000 on), for robustness of the lean to the model.

``hinf`` plays them too, and the pulse train's validation episodes of ``furuta tune`` (seeds
from 500 000 on), for the torque only. Among the points whose mean RMS torque on the operator
and on the pulse episodes is within :data:`TORQUE_CAP` × ``hinf``'s on the same episodes (the
issue's budget is 2× in every scenario; the cap keeps a margin),
and whose largest steady |θ2| over the operator episodes is at most :data:`LEAN_CAP` (a
quarter of a degree under the held bound of 1°, for the evaluation's other episodes), the
chosen one is the best by the protocol's order (:data:`furuta_gym.metrics.PROTOCOL_SCORE`,
v3): fewest falls (both sets), then most operator episodes navigated (held, |θ2| < 1° after
1 s, and tracking ≤ 25°), then the lowest operator RMS tracking. The Monte Carlo set's
navigated rate is reported beside it. A faster or lead-shaped reference tracks better but
tilts the pendulum past 1° (in the nominal episodes, and more under model error): the
protocol, not the tracking alone, decides.

Run: ``python -m experiments.studies.track_design [--episodes 50]`` (67 points, about 5
minutes on a shared core). Measured with 50 episodes per set (``hinf``: 17.53° on the
operator set): chosen v = 0.16 rad/s, 1.4 s, 0.1 s, no lead, μ = 0 (0.927× ``hinf``, worst
lean 0.60°); the table is on the baselines page (docs/site/baselines.md) and in
:mod:`baselines.lqg_track`.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

__all__ = ["GRID", "LEAN_CAP", "MC_SEED", "TORQUE_CAP", "choose", "main", "score_grid"]

#: Largest mean RMS torque allowed, as a multiple of hinf's on the operator episodes.
TORQUE_CAP = 1.8
#: Largest steady |θ2| (degrees, after the 1 s settling time) allowed over the operator
#: validation episodes: the held bound (1°) less a margin for episodes not seen.
LEAN_CAP = 0.75
#: First seed of the Monte Carlo validation draws (evaluation's montecarlo uses 400 000 on).
MC_SEED = 530_000
#: (speed rad/s, accel_time s, jerk_time s, lead β, magnets): the plain profile at every
#: speed, acceleration time and share of the magnets planned for, and a few leads.
GRID: tuple[tuple[float, float, float, float, float], ...] = (
    *(
        (v, a, 0.1, 0.0, m)
        for m in (0.0, 0.5, 1.0)
        for v in (0.06, 0.08, 0.1, 0.12, 0.16, 0.2, 0.25)
        for a in (0.6, 1.0, 1.4)
    ),
    *((v, 1.0, 0.1, b, 0.0) for v in (0.08, 0.12) for b in (0.25, 0.5)),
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
        "max_lean": float(max(e["steady_max_theta2"] for e in episodes)),
    }


def score_grid(
    grid: tuple[tuple[float, float, float, float, float], ...] = GRID, episodes: int = 50
) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """(hinf's summaries, one row per grid point): ``op`` and ``mc`` summaries each."""
    from agents.evaluation import evaluate
    from baselines.controllers import HInfObserverController
    from baselines.lqg_track import LQGTrackController
    from experiments.cli.tune import evaluation_seeds, validation_sets
    from experiments.protocol.scenarios import MONTECARLO

    sets = {v.name.split("-")[0]: v for v in validation_sets("FurutaNav-v0", episodes)}
    op, pulses = sets["operator"], sets["pulses"]
    mc_seeds = range(MC_SEED, MC_SEED + episodes)
    for seeds in evaluation_seeds(op.env_id):
        for mine in (op.seeds, mc_seeds, pulses.seeds):
            if set(mine) & set(seeds):
                raise ValueError(f"validation seeds {mine} meet evaluation seeds {seeds}")
    if set(op.seeds) & set(mc_seeds):
        raise ValueError("the two validation sets share seeds")

    def play(policy: Any) -> dict[str, dict[str, float]]:
        return {
            "op": _summary(
                evaluate(policy, op.env_id, op.options, n_episodes=op.episodes, seed=op.seed)
            ),
            "mc": _summary(
                evaluate(
                    policy,
                    MONTECARLO.env_id,
                    dict(MONTECARLO.options),
                    n_episodes=episodes,
                    seed=MC_SEED,
                )
            ),
            "pulses": _summary(
                evaluate(
                    policy,
                    pulses.env_id,
                    pulses.options,
                    n_episodes=pulses.episodes,
                    seed=pulses.seed,
                )
            ),
        }

    ref = play(HInfObserverController())
    rows = []
    for v, a, j, b, m in grid:
        s = play(LQGTrackController(speed=v, accel_time=a, jerk_time=j, lead=b, magnets=m))
        rows.append({"speed": v, "accel_time": a, "jerk_time": j, "lead": b, "magnets": m, **s})
    return ref, rows


def _key(r: dict[str, Any]) -> tuple[float, float, float]:
    return r["op"]["falls"] + r["mc"]["falls"], -r["op"]["navigated"], r["op"]["rms_tracking"]


def choose(ref: dict[str, Any], rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The row best by the protocol's order (falls over both sets, then the operator
    navigated rate, then the operator RMS tracking) among those whose RMS torque on the
    operator and on the pulse episodes is ≤ :data:`TORQUE_CAP` × hinf's there and whose
    largest operator steady lean is ≤ :data:`LEAN_CAP`."""
    ok = [
        r
        for r in rows
        if all(r[k]["rms_torque"] <= TORQUE_CAP * ref[k]["rms_torque"] for k in ("op", "pulses"))
    ]
    if not ok:
        raise ValueError("no grid point meets the torque cap")
    ok = [r for r in ok if r["op"]["max_lean"] <= LEAN_CAP]
    if not ok:
        raise ValueError(f"no grid point keeps the lean under {LEAN_CAP}°")
    return min(ok, key=_key)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=50, help="validation episodes per set")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be >= 1")
    ref, rows = score_grid(episodes=args.episodes)
    for name in ("op", "mc"):
        h = ref[name]
        print(
            f"hinf {name}: tracking {h['rms_tracking']:.2f}°, torque {h['rms_torque']:.5f} N·m, "
            f"navigated {h['navigated']:.2f}"
        )
    print(
        "speed  accel  jerk  lead  magnets | op: falls navigated tracking ×hinf torque×hinf lean° "
        "| mc: falls navigated lean° | pulses: torque×hinf"
    )
    for r in rows:
        o, m = r["op"], r["mc"]
        print(
            f"{r['speed']:5.2f}  {r['accel_time']:5.2f}  {r['jerk_time']:4.2f}  {r['lead']:4.2f}  "
            f"{r['magnets']:7.1f} "
            f"| {o['falls']:3.0f} {o['navigated']:6.2f} {o['rms_tracking']:8.2f} "
            f"{o['rms_tracking'] / ref['op']['rms_tracking']:5.3f} "
            f"{o['rms_torque'] / ref['op']['rms_torque']:6.2f} {o['max_lean']:5.2f} "
            f"| {m['falls']:3.0f} {m['navigated']:6.2f} {m['max_lean']:5.2f} "
            f"| {r['pulses']['rms_torque'] / ref['pulses']['rms_torque']:5.2f}"
        )
    best = choose(ref, rows)
    print(
        f"chosen: speed {best['speed']}, accel_time {best['accel_time']}, "
        f"jerk_time {best['jerk_time']}, lead {best['lead']}, magnets {best['magnets']}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
