"""The lean episode archive: float32 metrics, a round trip, the same bytes every time."""

import numpy as np
import pytest

from experiments.protocol.episode_store import (
    EPISODES_FILE,
    episodes_archive,
    float32_metrics,
    read_episodes,
)
from experiments.protocol.records import EpisodeSet
from furuta_gym.metrics import METRICS


def _sets(seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for policy, sources in (("hinf", ["hinf"]), ("agent", ["/x/run-seed0", "/x/run-seed1"])):
        for k, source in enumerate(sources):
            for scenario in ("hold", "m_w@0%"):
                n = 4
                metrics = {m: rng.normal(size=n) * 10 for m in METRICS}
                metrics["rms_tracking"][1] = np.nan  # a fall: undefined
                out.append(
                    EpisodeSet(
                        scenario=scenario,
                        policy=policy,
                        source=source,
                        train_seed=None if policy == "hinf" else k,
                        episode=np.arange(n),
                        seed=100_000 + np.arange(n),
                        steps=np.full(n, 1000),
                        metrics=metrics,
                    )
                )
    return out


def test_float32_metrics_round_once_and_keep_float64_arrays():
    sets = _sets()
    rounded = float32_metrics(sets)
    a, b = sets[0].metrics["rms_theta2"], rounded[0].metrics["rms_theta2"]
    assert b.dtype == np.float64 and not np.array_equal(a, b)
    np.testing.assert_array_equal(b, a.astype(np.float32))
    again = float32_metrics(rounded)
    np.testing.assert_array_equal(again[0].metrics["rms_theta2"], b)  # idempotent


def test_the_archive_round_trips_and_is_the_same_bytes_each_time(tmp_path):
    sets = float32_metrics(_sets())
    data = episodes_archive(sets, list(METRICS), lambda s: s.replace("/x/", "runs/"))
    assert data == episodes_archive(sets, list(METRICS), lambda s: s.replace("/x/", "runs/"))
    path = tmp_path / EPISODES_FILE
    path.write_bytes(data)
    back, metrics = read_episodes(path)
    assert metrics == list(METRICS)
    assert [(s.policy, s.source, s.scenario, s.train_seed) for s in back] == [
        (s.policy, s.source.replace("/x/", "runs/"), s.scenario, s.train_seed) for s in sets
    ]
    for s, r in zip(sets, back, strict=True):
        np.testing.assert_array_equal(r.episode, s.episode)
        np.testing.assert_array_equal(r.seed, s.seed)
        np.testing.assert_array_equal(r.steps, s.steps)
        for m in METRICS:
            np.testing.assert_array_equal(r.metrics[m], s.metrics[m])  # NaN where NaN
    # another evaluation gives other bytes
    assert episodes_archive(float32_metrics(_sets(1)), list(METRICS)) != data


def test_a_file_that_is_not_an_archive_is_refused(tmp_path):
    bad = tmp_path / "episodes.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not an episode archive"):
        read_episodes(bad)
    np.savez(bad, x=np.zeros(2))
    with pytest.raises(ValueError, match="not an episode archive of format"):
        read_episodes(bad)


def test_summary_rows_on_processes_are_the_sequential_ones():
    from experiments.pipeline import summary_rows
    from experiments.protocol.aggregate import summarize_sets
    from experiments.protocol.records import PolicySpec
    from experiments.protocol.scenarios import get_scenario
    from experiments.run.executors import ProcessExecutor

    sets = float32_metrics(_sets())
    specs = [
        PolicySpec("hinf", "baseline", ("hinf",)),
        PolicySpec("agent", "agent", ("/x/run-seed0", "/x/run-seed1")),
    ]
    scenarios = [get_scenario("hold"), get_scenario("m_w@0%")]
    here = summarize_sets(sets, specs, scenarios)
    with ProcessExecutor(2) as executor:
        there = summary_rows(sets, specs, scenarios, executor)
    import json

    assert json.dumps(here, sort_keys=True) == json.dumps(there, sort_keys=True)  # NaN too
    assert any(r["ratio_cvar10"] is not None for r in there)
