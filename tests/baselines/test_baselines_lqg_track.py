"""lqg-track (issue 23): lqg plus the command's disk-velocity feedforward, and its certificate."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import furuta_gym  # noqa: F401  (registers the envs)
from agents.evaluation import evaluate
from baselines.loop import build_loop, certify_loop, command_response
from baselines.lqg import LQGController
from baselines.lqg_track import (
    TRACK_BOOST,
    TRACK_BOOST_TAU,
    TRACK_SPEED,
    LQGTrackController,
    reference_state,
)
from experiments.cli import main
from experiments.cli.tune import evaluation_seeds, validation_sets
from experiments.run.policies import list_policies, make_policy
from furuta_gym.config import FurutaConfig
from furuta_gym.linear import published_model, reduced_model
from furuta_gym.params import FurutaParams


@pytest.mark.parametrize("model", [published_model(), reduced_model(FurutaParams())])
@pytest.mark.parametrize("speed", [0.25, -0.7])
def test_reference_state_is_a_steady_state_of_10(model, speed) -> None:
    A, _, B2 = model
    theta2, u = reference_state(speed, model)
    x = np.array([speed, theta2, 0.0])
    rates = A @ x + B2[:, 0] * u  # [θ̈1, θ̇2, θ̈2]
    assert np.max(np.abs(rates)) < 1e-12
    # the torque balances the disk's viscous friction c1 = -A[0,0]/B2[0] (exactly on the
    # linearization; to the published matrices' 5 digits on them)
    assert u == pytest.approx(-A[0, 0] / B2[0, 0] * speed, rel=1e-4)
    assert abs(theta2) < 1e-5 * abs(speed)


def test_reference_state_rejects_a_bad_speed() -> None:
    with pytest.raises(ValueError, match="finite"):
        reference_state(float("nan"))


def _disk_speed(command: float, name: str = "lqg-track", seconds: float = 4.0):
    """(mean θ̇1 over the last second rad/s, largest |θ2| rad) under a held command."""
    env = gym.make("FurutaNav-v0", commands="manual")
    policy = make_policy(name, env)
    obs, _ = env.reset(seed=510_000)
    env.unwrapped.set_command(command)
    steps = int(seconds / env.unwrapped.config.dt)
    theta1, peak = [], 0.0
    for _ in range(steps):
        action, _ = policy.predict(obs)
        obs, _, terminated, _, info = env.step(action)
        assert not terminated
        theta1.append(info["state"][0])
        peak = max(peak, abs(info["state"][2]))
    env.close()
    last = int(1.0 / 0.01)
    return (theta1[-1] - theta1[-last - 1]) / 1.0, peak


def test_a_command_turns_the_disk_the_right_way() -> None:
    # c = +1 (right coil) turns the disk clockwise, +θ1. The magnets alone (lqg) already
    # drift it that way; the reference adds about v on top.
    plus, peak = _disk_speed(1.0)
    minus, _ = _disk_speed(-1.0)
    magnets_plus, _ = _disk_speed(1.0, "lqg")
    magnets_minus, _ = _disk_speed(-1.0, "lqg")
    assert magnets_plus > 0.0 > magnets_minus
    assert 0.8 * TRACK_SPEED < plus - magnets_plus < 1.2 * TRACK_SPEED
    assert 0.8 * TRACK_SPEED < magnets_minus - minus < 1.2 * TRACK_SPEED
    assert peak < np.radians(3.0)


def test_predict_and_reset_contract() -> None:
    rng = np.random.default_rng(3)
    obs = np.zeros((30, 3, 5))
    obs[..., :4] = 1e-3 * rng.standard_normal((30, 3, 4))
    obs[:, :, 4] = rng.choice([-1.0, 0.0, 1.0], size=(30, 3))
    track = LQGTrackController()
    one, state = track.predict(obs[0, 0])
    assert one.shape == (1,) and one.dtype == np.float32 and state is None
    track.reset()
    first = np.stack([track.predict(o)[0] for o in obs])
    assert first.shape == (30, 3, 1)
    track.reset()
    again = np.stack([track.predict(o)[0] for o in obs])
    np.testing.assert_array_equal(first, again)  # reset forgets everything
    # episode_start restarts a row only: row 1 restarted at step 10 plays its first steps again
    track.reset()
    starts = np.zeros(3, dtype=bool)
    for k in range(10):
        track.predict(obs[k])
    starts[1] = True
    restarted = track.predict(obs[0], episode_start=starts)[0]
    assert restarted[1] == first[0, 1]
    # with the command at 0 throughout, it is lqg exactly (the feedforward vanishes)
    obs[:, :, 4] = 0.0
    track.reset()
    lqg = LQGController()
    for o in obs:
        np.testing.assert_allclose(track.predict(o)[0], lqg.predict(o)[0], rtol=0, atol=1e-7)
    with pytest.raises(ValueError, match="speed"):
        LQGTrackController(speed=0.0)
    with pytest.raises(ValueError, match="boost"):
        LQGTrackController(boost=-1.5)


def test_command_path_is_what_the_policy_runs() -> None:
    # The linear path certify closes (command_path) gives the torque predict gives.
    track = LQGTrackController(boost=0.5, boost_tau=0.2)
    path = track.command_path()
    ctrl = path.controller
    rng = np.random.default_rng(5)
    obs = np.zeros((60, 5))
    obs[:, :4] = 1e-3 * rng.standard_normal((60, 4))
    obs[:, 4] = np.repeat([0.0, 1.0, 0.0, -1.0], 15)
    xi = np.zeros(ctrl.order)
    xi[:-1] = track._rest @ obs[0, :4]
    for o in obs:
        u = ctrl.Cc @ xi + ctrl.Dc @ o[:4] + path.Dcmd[:, 0] * o[4]
        xi = ctrl.Ac @ xi + ctrl.Bc @ o[:4] + path.Bcmd[:, 0] * o[4]
        assert track.predict(o)[0][0] == pytest.approx(float(u[0]) / 0.2, rel=1e-6, abs=1e-7)
    # the lead kicks by β·v on a press and brakes by β·v on a release
    ref = track.reference(np.repeat([0.0, 1.0, 0.0], 50))
    assert ref[50] == pytest.approx(track.speed * (1 + 0.5 * np.exp(-0.01 / 0.2)))
    assert ref[99] == pytest.approx(track.speed, rel=0.1)
    assert ref[100] < -0.4 * track.speed
    # β = -1 is a first-order lag of τ_b
    lag = LQGTrackController(boost=-1.0, boost_tau=0.2).reference(np.ones(21))
    a = np.exp(-0.01 / 0.2)
    assert lag[0] == pytest.approx(track.speed * (1 - a))
    assert lag[20] == pytest.approx(track.speed * (1 - a**21))


def test_track_design_choice_rule() -> None:
    from experiments.studies.track_design import GRID, TORQUE_CAP, choose

    assert (TRACK_SPEED, TRACK_BOOST, TRACK_BOOST_TAU) in GRID  # the chosen point
    ref = {"rms_tracking": 17.0, "rms_torque": 0.004, "navigated": 1.0, "falls": 0.0}
    rows = [
        {"speed": 0.3, "falls": 1.0, "rms_tracking": 10.0, "rms_torque": 0.004, "navigated": 0.0},
        {"speed": 0.4, "falls": 0.0, "rms_tracking": 11.0, "rms_torque": 0.008, "navigated": 1.0},
        {"speed": 0.2, "falls": 0.0, "rms_tracking": 14.0, "rms_torque": 0.006, "navigated": 0.5},
        {"speed": 0.1, "falls": 0.0, "rms_tracking": 16.0, "rms_torque": 0.005, "navigated": 1.0},
        {"speed": 0.15, "falls": 0.0, "rms_tracking": 15.0, "rms_torque": 0.005, "navigated": 1.0},
    ]
    assert TORQUE_CAP * ref["rms_torque"] < 0.008
    # the fall and the torque hog are out; navigated beats tracking; then tracking decides
    assert choose(ref, rows)["speed"] == 0.15
    assert choose(ref, rows[:4])["speed"] == 0.1
    assert choose(ref, rows[:3])["speed"] == 0.2
    with pytest.raises(ValueError, match="torque cap"):
        choose(ref, rows[1:2])


def test_command_response_dc_gain_and_step() -> None:
    config = FurutaConfig()
    track = LQGTrackController()
    cr = command_response(config, track.command_path())
    # the model is the published one, the plant the env's nominal: within 1 % of v
    assert cr.dc_gain == pytest.approx(TRACK_SPEED, rel=0.01)
    assert cr.step[-1] == pytest.approx(cr.dc_gain, rel=1e-3)
    # the shipped reference is the plain step (TRACK_BOOST = 0): the lqg loop's own response,
    # no overshoot to speak of
    assert TRACK_BOOST == 0.0
    plain = cr
    assert 0.2 < plain.rise_time_s < 1.0 and plain.overshoot < 0.02
    # the pendulum leans the way the disk is to go (non-minimum phase: the disk backs off first)
    assert plain.step[0] < 0.0
    # a lead (β = 1, τ_b = 0.1 s) keeps the DC gain, rises faster, at the price of overshoot and
    # a larger lean
    lead = command_response(config, LQGTrackController(boost=1.0, boost_tau=0.1).command_path())
    assert lead.dc_gain == pytest.approx(plain.dc_gain, rel=1e-9)
    assert lead.rise_time_s < plain.rise_time_s and lead.overshoot > plain.overshoot
    assert lead.peak_theta2 > plain.peak_theta2
    # a faster reference scales the loop linearly
    fast = command_response(config, LQGTrackController(speed=2 * TRACK_SPEED).command_path())
    assert fast.dc_gain == pytest.approx(2 * cr.dc_gain, rel=1e-9)
    # the feedback loop is lqg's
    a = certify_loop(config, track.discrete_realization())
    b = certify_loop(config, LQGController().discrete_realization())
    assert a.spectral_radius == pytest.approx(b.spectral_radius, rel=1e-12)
    assert a.delay_margin_steps == b.delay_margin_steps
    assert build_loop(config, track.command_path().controller).shift is not None


def test_certify_reports_the_command_loop(capsys) -> None:
    assert main(["certify", "--policy", "lqg-track", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["stable"] and out["delay_margin_steps"] >= 5
    assert out["command_response"]["dc_gain"] == pytest.approx(TRACK_SPEED, rel=0.01)
    assert main(["certify", "--policy", "lqg-track"]) == 0
    assert "command → θ̇1" in capsys.readouterr().out
    assert main(["certify", "--policy", "lqg", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["command_response"] is None
    assert "lqg-track" in list_policies()


def test_a_short_operator_episode_does_not_fall() -> None:
    op = {v.name: v for v in validation_sets("FurutaNav-v0", 2)}["operator-validation"]
    seeds = set(range(op.seed, op.seed + op.episodes))
    assert not any(seeds & set(r) for r in evaluation_seeds("FurutaNav-v0"))
    episodes = evaluate(
        LQGTrackController(), op.env_id, op.options, n_episodes=op.episodes, seed=op.seed
    )
    assert not any(e["fell"] for e in episodes)
    assert all(e["rms_tracking"] < 30.0 for e in episodes)
