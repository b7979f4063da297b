"""lqg-track on the validation episodes its design study chooses on (issue 23)."""

from __future__ import annotations

from agents.evaluation import evaluate
from baselines.lqg_track import LQGTrackController
from experiments.cli.tune import evaluation_seeds, validation_sets


def test_lqg_track_holds_short_validation_operator_episodes() -> None:
    op = {v.name: v for v in validation_sets("FurutaNav-v0", 2)}["operator-validation"]
    seeds = set(range(op.seed, op.seed + op.episodes))
    assert not any(seeds & set(r) for r in evaluation_seeds("FurutaNav-v0"))
    episodes = evaluate(
        LQGTrackController(), op.env_id, op.options, n_episodes=op.episodes, seed=op.seed
    )
    assert not any(e["fell"] for e in episodes)
    assert all(e["held"] for e in episodes)
    assert all(e["rms_tracking"] < 30.0 for e in episodes)
