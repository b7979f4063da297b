"""The swing-up study's validation episodes, failure classes and choice rule (issue 23)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from experiments.cli.tune import evaluation_seeds
from experiments.protocol.scenarios import SWINGUP_SCENARIOS
from experiments.studies.swingup_design import (
    CANDIDATES,
    TARGETS,
    choose,
    failure,
    score,
    validation_scenarios,
)
from furuta_gym.metrics import EpisodeTrace


def test_validation_twins_keep_the_targets_options_and_leave_their_seeds():
    scenarios = validation_scenarios(3)
    assert [s.name for s in scenarios] == list(TARGETS)
    used = set().union(*(set(r) for r in evaluation_seeds("FurutaSwingUp-v0")))
    for s in scenarios:
        assert s.options == SWINGUP_SCENARIOS[s.name].options
        assert s.sensor_levels == SWINGUP_SCENARIOS[s.name].sensor_levels
        assert s.episodes == (6 if s.name == "swingup-montecarlo" else 3)
        assert not set(s.episode_seeds()) & used
    seeds = [set(s.episode_seeds()) for s in scenarios]
    assert sum(len(x) for x in seeds) == len(set().union(*seeds))


def _trace(theta2: list[float], terminated: bool = False) -> EpisodeTrace:
    n = len(theta2)
    state = np.zeros((n, 4))
    state[:, 2] = theta2
    zeros = np.zeros(n)
    return EpisodeTrace(0.01, state, zeros, zeros, zeros, zeros, terminated, 0.2, horizon=n)


@pytest.mark.parametrize(
    ("theta2", "up", "terminated", "kind"),
    [
        ([3.0, 0.0], 1.0, False, "up"),
        ([3.0, 1.0], 0.0, True, "cable"),
        ([3.0, 1.0], 0.0, False, "never near"),
        ([3.0, 0.3, 1.0], 0.0, False, "not caught"),
        ([3.0, 0.0, 1.0], 0.0, False, "lost"),
        ([3.0, 0.0, 0.0], 0.0, False, "late"),
        ([2 * math.pi - 0.001, 2 * math.pi + 0.001], 0.0, False, "late"),  # over the top
    ],
)
def test_failure_classes(theta2, up, terminated, kind):
    assert failure(_trace(theta2, terminated), {"swung_up": up}, 0.5) == kind


def test_choice_by_the_worst_target_then_falls():
    def row(ups, falls):
        return {
            f"s{i}": {"swung_up": u, "falls": f, "time_to_upright": 2.0}
            for i, (u, f) in enumerate(zip(ups, falls, strict=True))
        }

    rows = {
        "a": row([1.0, 0.85], [0, 0]),
        "b": row([0.9, 0.9], [3, 0]),
        "c": row([0.95, 0.9], [1, 0]),
    }
    assert choose(rows) == "c"


def test_scores_the_shipped_settings_on_a_few_validation_episodes():
    (nominal,) = [s for s in validation_scenarios(2) if s.name == "swingup"]
    result = score(CANDIDATES["shipped (lqg-catch)"], [nominal])["swingup"]
    assert result["swung_up"] == 1.0 and result["falls"] == 0 and result["failures"] == {}
    assert 1.5 < result["time_to_upright"] < 3.5
