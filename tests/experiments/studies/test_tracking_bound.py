"""The tracking bound (issue 24): below what a real controller plays, monotone, and refusing.

Every case is the nominal operator scenario's first episode cut to its first 3 s (one jump,
at step 158: two siblings), so each program solves in well under a second.
"""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest

from experiments.studies import tracking_bound as tb
from furuta_gym.metrics import TraceRecorder, episode_metrics

STEPS = 300


@pytest.fixture(scope="module")
def case():
    (episode,), plant = tb.operator_episodes(1, steps=STEPS)
    return episode, plant


def _play_lqg_track(seed, steps, mirror=False):
    """``lqg-track`` on the operator scenario's episode ``seed`` for ``steps`` steps; with
    ``mirror``, the drawn jumps' signs flipped (the sibling of :func:`tb.sign_tree`: the
    start angle is 0, and the schedule's later rows are not read before their time)."""
    from baselines.lqg_track import LQGTrackController
    from experiments.protocol.scenarios import OPERATOR
    from furuta_gym.batch import I_NEV

    env = gym.make(OPERATOR.env_id, **OPERATOR.options)
    controller = LQGTrackController.for_env(env)
    rec = TraceRecorder.for_env(env, horizon=steps)
    obs, info = env.reset(seed=seed)
    batch = env.unwrapped.batch
    if mirror:
        n = int(batch.ist[0, I_NEV])
        assert batch.x[0, 0] == 0.0 and batch.sched[0, 0, 1] == 0.0
        batch.sched[0, 1:n, 1] *= -1.0
    rec.begin(info)
    terminated = False
    for k in range(steps):
        action, _ = controller.predict(obs, episode_start=np.array([k == 0]))
        obs, _, terminated, _, info = env.step(action)
        rec.record(info)
        if terminated:
            break
    env.close()
    return rec.trace(terminated)


def test_the_episode_is_the_one_the_env_plays(case):
    episode, _ = case
    trace = _play_lqg_track(episode.seed, STEPS)
    assert not trace.terminated
    np.testing.assert_array_equal(trace.target, episode.target)
    np.testing.assert_array_equal(episode.x0[[0, 1, 3]], 0.0)
    assert episode.jumps.tolist() == [158] and 0.0 < abs(episode.x0[2]) < 0.05
    assert math.isclose(episode.sizes[0], abs(episode.target[-1] - episode.start))


def test_sign_tree_weights_and_the_excursion_rule(case):
    episode, _ = case
    (plus, minus) = tb.sign_tree(episode)
    assert plus.probability == minus.probability == 0.5
    real = episode.target
    assert {plus.signs, minus.signs} == {(1,), (-1,)}
    assert any(np.array_equal(b.target, real) for b in (plus, minus))
    np.testing.assert_allclose(plus.target + minus.target, 2 * episode.start)
    # a jump that would leave ±max_excursion has only the other sign
    wide = dataclasses.replace(
        episode,
        jumps=np.array([100, 200]),
        sizes=np.array([1.0, 1.0]),
        max_excursion=1.5,
    )
    branches = tb.sign_tree(wide)
    assert sorted(b.signs for b in branches) == [(-1, 1), (1, -1)]
    assert [b.probability for b in branches] == [0.5, 0.5]


def test_the_bound_is_below_lqg_track_played(case):
    """(a) is a bound on the episode itself; (b) and (c) on the mean over its two siblings,
    which lqg-track is played on too."""
    episode, plant = case
    played = episode_metrics(_play_lqg_track(episode.seed, STEPS))
    mirrored = episode_metrics(_play_lqg_track(episode.seed, STEPS, mirror=True))
    assert played["held"] == 1.0 and mirrored["held"] == 1.0  # a fair comparison at 1°
    clair = tb.tracking_bound(episode, "clairvoyant", plant)
    assert 0.0 < clair.rms_tracking < played["rms_tracking"]
    siblings = 0.5 * (played["rms_tracking"] + mirrored["rms_tracking"])
    for structure in ("no-preview", "command"):
        bound = tb.tracking_bound(episode, structure, plant)
        assert bound.probabilities == [0.5, 0.5]
        assert 0.0 < bound.rms_tracking < siblings
        assert bound.steady_max_theta2 <= 1.0 + 1e-6
    # the information structures nest: less information cannot track better
    clair_siblings = tb.tracking_bound(episode, "clairvoyant", plant, tree=True)
    no_preview = tb.tracking_bound(episode, "no-preview", plant)
    command = tb.tracking_bound(episode, "command", plant)
    tol = 1e-4
    assert clair_siblings.rms_tracking <= no_preview.rms_tracking + tol
    assert no_preview.rms_tracking <= command.rms_tracking + tol
    assert command.rms_tracking - clair_siblings.rms_tracking > 0.5  # and not trivially


def test_inputs_depend_on_a_jump_only_once_it_is_known(case):
    """u_m (index m − 1) and w_m may differ between the siblings only for m > k_j + lag."""
    episode, plant = case
    (k,) = episode.jumps.tolist()
    D = plant.reaction
    assert D == 20  # the operator's 0.2 s at 100 Hz, as the kernel counts it
    for structure, lag in (("no-preview", 0), ("command", D)):
        res = tb.tracking_bound(episode, structure, plant)
        (u1, u2), (w1, w2) = res.torque, res.w
        np.testing.assert_array_equal(u1[: k + lag], u2[: k + lag])
        np.testing.assert_array_equal(w1[: k + D], w2[: k + D])
        assert np.max(np.abs(u1[k + lag :] - u2[k + lag :])) > 0.01 * plant.torque_limit
        x1, x2 = res.states
        np.testing.assert_allclose(x1[: k + lag + 1], x2[: k + lag + 1], atol=1e-6)  # residuals
    clair = tb.tracking_bound(episode, "clairvoyant", plant, tree=True)
    assert np.max(np.abs(clair.torque[0][:k] - clair.torque[1][:k])) > 0.01 * plant.torque_limit


def test_tightening_the_lean_bound_cannot_lower_it(case):
    episode, plant = case
    for structure in ("clairvoyant", "command"):
        values = [
            tb.tracking_bound(episode, structure, plant, lean).rms_tracking
            for lean in (2.0, 1.0, 0.75)
        ]
        assert values[0] <= values[1] + 1e-4 <= values[2] + 2e-4
        assert values[2] - values[0] > 0.05  # the lean bound binds
    # and switching the magnets off (w ≡ 0) cannot lower it either
    off = tb.tracking_bound(episode, "clairvoyant", plant, magnets="off")
    free = tb.tracking_bound(episode, "clairvoyant", plant)
    assert off.rms_tracking >= free.rms_tracking - 1e-4
    assert np.all(off.w[0] == 0.0)


def test_magnet_bound_grows_as_the_pendulum_leans(case):
    _, plant = case
    w0 = plant.config.mdc.w0
    assert math.isclose(tb.magnet_bound(plant.config, 0.0), w0)
    at_1 = tb.magnet_bound(plant.config, math.radians(1.0))
    assert at_1 == pytest.approx(w0 * (0.03 / (0.03 - 0.3 * math.sin(math.radians(1.0)))) ** 2)
    assert w0 < at_1 < tb.magnet_bound(plant.config, math.radians(2.0))


def test_a_failed_solve_is_an_error(case):
    episode, plant = case
    weak = dataclasses.replace(plant, torque_limit=1e-6, theta2_limit=0.02)
    start = dataclasses.replace(episode, x0=np.array([0.0, 0.0, 0.015, 0.0]))
    with pytest.raises(tb.SolveError, match="not solved"):
        tb.tracking_bound(start, "clairvoyant", weak, lean_deg=0.1, magnets="off")


def test_linearization_check_is_small_at_one_degree(case):
    episode, plant = case
    res = tb.tracking_bound(episode, "clairvoyant", plant)
    check = tb.linearization_check(res, plant)
    assert check["max_accel1"] > 1.0
    assert check["max_diff1"] < 0.01 * check["max_accel1"]
    assert check["max_diff2"] < 0.01 * check["max_accel2"]


@pytest.mark.parametrize(
    "argv",
    [
        ["--episodes", "0"],
        ["--episodes", "two"],
        ["--lean", "0"],
        ["--lean", "25"],
        ["--lean", "1,abc"],
        ["--lean", "nan"],
        ["--structures", "psychic"],
        ["--magnets", "strong"],
        ["--bogus"],
    ],
)
def test_bad_arguments_exit_2(argv, capsys):
    assert tb.main(argv) == 2
    err = capsys.readouterr().err
    assert "error" in err and "Traceback" not in err


def test_main_prints_the_table_and_writes_json(tmp_path, capsys):
    out = tmp_path / "bound.json"
    assert tb.main(["--episodes", "1", "--structures", "clairvoyant", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "| 1° | clairvoyant |" in text and "Linearization" in text
    from furuta_gym.safeio import load_json

    data = load_json(out.read_text(), out)
    assert data["episodes"] == 1 and data["rows"][0]["structure"] == "clairvoyant"
    assert 0.0 < data["rows"][0]["mean_rms_tracking"] < tb.TARGET_RATIO * tb.HINF_TRACKING
