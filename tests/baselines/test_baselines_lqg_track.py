"""lqg-track (issue 23): lqg plus a planned 2-DOF command reference, and its certificate."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import furuta_gym  # noqa: F401  (registers the envs)
from baselines.loop import build_loop, certify_loop, command_response
from baselines.lqg import LQGController
from baselines.lqg_track import (
    MAGNET_TILT,
    TRACK_ACCEL_TIME,
    TRACK_SPEED,
    LQGTrackController,
    reference_state,
    speed_kernel,
)
from experiments.run.policies import make_policy
from furuta_gym.config import FurutaConfig
from furuta_gym.linear import published_model, reduced_model
from furuta_gym.params import FurutaParams

DT = 0.01


@pytest.mark.parametrize("model", [published_model(), reduced_model(FurutaParams())])
@pytest.mark.parametrize("speed", [0.25, -0.7])
def test_reference_state_is_a_steady_state_of_10(model, speed) -> None:
    A, _, B2 = model
    theta2, u = reference_state(speed, model)
    x = np.array([speed, theta2, 0.0])
    rates = A @ x + B2[:, 0] * u  # [θ̈1, θ̇2, θ̈2]
    assert np.max(np.abs(rates)) < 1e-12
    # the torque balances the disk's viscous friction c1 = -A[0,0]/B2[0]
    assert u == pytest.approx(-A[0, 0] / B2[0, 0] * speed, rel=1e-4)
    assert abs(theta2) < 1e-5 * abs(speed)


def test_reference_state_rejects_a_bad_speed() -> None:
    with pytest.raises(ValueError, match="finite"):
        reference_state(float("nan"))


def test_speed_kernel_is_a_smoothed_box_of_sum_one() -> None:
    h = speed_kernel(80, 10)
    assert h.sum() == pytest.approx(1.0, abs=1e-12) and h.size == 80 + 2 * 9
    assert np.all(h >= 0.0) and h.max() == pytest.approx(1 / 80)
    assert np.allclose(h, h[::-1])  # symmetric: its centroid is its middle
    lead = speed_kernel(80, 10, lead=0.5)
    assert lead.sum() == pytest.approx(1.0, abs=1e-12)
    assert lead.max() == pytest.approx(1.5 / 80) and lead.min() == pytest.approx(-0.5 / 80)
    # the lead plans less lag: its centroid (steps) comes earlier
    assert (np.arange(lead.size) * lead).sum() < 0.5 * (np.arange(h.size) * h).sum()


def _commands(seed: int, n: int = 40, hold: int = 30) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.repeat(rng.choice([-1.0, 0.0, 1.0], size=n), hold)


@pytest.mark.parametrize(
    "kwargs",
    [{}, {"magnets": 0.0}, {"lead": 0.5, "speed": 0.4}, {"accel_time": 0.3, "jerk_time": 0.05}],
)
def test_the_plan_satisfies_the_discrete_model(kwargs) -> None:
    # x_ref,k+1 = Φ x_ref,k + Γ u_ff,k + Γw w_k along any command history (ZOH of (10),
    # magnets as a torque): the planned lean, its rate and the torque are consistent.
    track = LQGTrackController(**kwargs)
    plan = track.reference(_commands(1))
    x, u, w = plan["x_ref"], plan["u_ff"], plan["w"]
    p = track.plan
    pred = x[:-1] @ p["Phi"].T + np.outer(u[:-1], p["Gam"][:, 0]) + np.outer(w[:-1], p["Gw"][:, 0])
    assert np.max(np.abs(x[1:] - pred)) < 1e-10 * max(1.0, np.abs(x).max())
    assert np.abs(x).max() > 0.1  # the plan moved


@pytest.mark.parametrize("magnets", [0.0, 0.5, 1.0])
def test_the_plan_cruises_at_the_speed_with_the_lean_the_magnets_need(magnets) -> None:
    speed = 0.3
    track = LQGTrackController(speed=speed, magnets=magnets)
    plan = track.reference(np.ones(400))
    v, theta2, rate2 = plan["x_ref"][-1]
    assert v == pytest.approx(speed, rel=1e-9)  # DC gain
    assert plan["w"][-1] == pytest.approx(magnets * MAGNET_TILT, rel=1e-9)
    # at cruise the pendulum leans off the planned pull: θ2 + w = 0 up to the friction term
    theta2_free, u_free = reference_state(speed)
    assert theta2 == pytest.approx(theta2_free - magnets * MAGNET_TILT, abs=1e-9)
    assert abs(rate2) < 1e-9
    # the torque balances the disk's friction alone (θ2 + w is what the pendulum feels)
    assert plan["u_ff"][-1] == pytest.approx(u_free, rel=1e-6)
    # released, the plan comes back to rest
    back = track.reference(np.r_[np.ones(300), np.zeros(300)])
    assert np.abs(back["x_ref"][-1]).max() < 1e-9 and abs(back["u_ff"][-1]) < 1e-12


def test_the_planned_lean_is_the_acceleration_over_the_gravity_gain() -> None:
    # (10) without the pendulum's rates: θ̈1 = κ (θ2 + w) with κ = A01 − B2[0] A21 / B2[2]
    # (50.4 rad/s² per rad). Mid-acceleration of a press from rest the plan holds
    # θ2 + w = (v / accel_time) / κ.
    A, _, B2 = published_model()
    kappa = A[0, 1] - B2[0, 0] * A[2, 1] / B2[2, 0]
    assert 50.0 < kappa < 51.0
    track = LQGTrackController(speed=0.3, accel_time=1.0)
    plan = track.reference(np.ones(200))
    k = 3 + 10 + 50  # the plan's lag, the first smoothing box, half the acceleration
    lean = plan["x_ref"][k, 1] + plan["w"][k]
    assert lean == pytest.approx(0.3 / 1.0 / kappa, rel=0.02)
    # the shipped design plans under 0.6° of lean on a press and a release
    ship = LQGTrackController().reference(np.r_[np.ones(300), np.zeros(300)])
    assert np.degrees(np.abs(ship["x_ref"][:, 1]).max()) < 0.6


def test_zero_command_is_lqg_bit_for_bit() -> None:
    rng = np.random.default_rng(3)
    obs = np.zeros((60, 3, 5))
    obs[..., :4] = 1e-3 * rng.standard_normal((60, 3, 4))
    track, lqg = LQGTrackController(), LQGController()
    for o in obs:
        np.testing.assert_array_equal(track.predict(o)[0], lqg.predict(o)[0])
    np.testing.assert_array_equal(track.xi, lqg.xi)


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
    for bad, match in (
        ({"speed": 0.0}, "speed"),
        ({"lead": -0.5}, "lead"),
        ({"accel_time": 0.0}, "accel_time"),
        ({"magnets": float("nan")}, "magnets"),
    ):
        with pytest.raises(ValueError, match=match):
            LQGTrackController(**bad)


def test_command_path_is_what_the_policy_runs() -> None:
    # The linear path certify closes (command_path) gives the torque predict gives.
    track = LQGTrackController(lead=0.5)
    path = track.command_path()
    ctrl = path.controller
    nc = track.realization.order
    rng = np.random.default_rng(5)
    obs = np.zeros((120, 5))
    obs[:, :4] = 1e-3 * rng.standard_normal((120, 4))
    obs[:, 4] = np.repeat([0.0, 1.0, 0.0, -1.0, 1.0, -1.0], 20)
    xi = np.zeros(ctrl.order)
    xi[:nc] = track._rest @ obs[0, :4]  # the generator starts at rest
    for o in obs:
        u = ctrl.Cc @ xi + ctrl.Dc @ o[:4] + path.Dcmd[:, 0] * o[4]
        xi = ctrl.Ac @ xi + ctrl.Bc @ o[:4] + path.Bcmd[:, 0] * o[4]
        assert track.predict(o)[0][0] == pytest.approx(float(u[0]) / 0.2, rel=1e-6, abs=1e-7)


def test_track_design_choice_rule() -> None:
    from baselines.lqg_track import TRACK_JERK_TIME, TRACK_LEAD, TRACK_MAGNETS
    from experiments.studies.track_design import GRID, LEAN_CAP, TORQUE_CAP, choose

    chosen = (TRACK_SPEED, TRACK_ACCEL_TIME, TRACK_JERK_TIME, TRACK_LEAD, TRACK_MAGNETS)
    assert chosen in GRID

    def row(speed, falls, navigated, tracking, torque, lean=0.5, mc_falls=0.0, pulses=0.001):
        return {
            "speed": speed,
            "op": {"falls": falls, "navigated": navigated, "rms_tracking": tracking,
                   "rms_torque": torque, "max_lean": lean},
            "mc": {"falls": mc_falls, "navigated": 0.5},
            "pulses": {"rms_torque": pulses},
        }  # fmt: skip

    ref = {"op": {"rms_torque": 0.004}, "pulses": {"rms_torque": 0.001}}
    rows = [
        row(0.3, 1.0, 0.0, 10.0, 0.004),  # falls
        row(0.4, 0.0, 1.0, 11.0, 0.008),  # torque hog (operator)
        row(0.35, 0.0, 1.0, 11.5, 0.004, pulses=0.002),  # torque hog (pulses)
        row(0.33, 0.0, 1.0, 12.0, 0.004, lean=0.9),  # leans too close to 1°
        row(0.32, 0.0, 1.0, 12.5, 0.004, mc_falls=1.0),  # falls under model error
        row(0.2, 0.0, 0.5, 14.0, 0.006),
        row(0.1, 0.0, 1.0, 16.0, 0.005),
        row(0.15, 0.0, 1.0, 15.0, 0.005),
    ]
    assert TORQUE_CAP * ref["op"]["rms_torque"] < 0.008
    assert TORQUE_CAP * ref["pulses"]["rms_torque"] < 0.002 and LEAN_CAP < 0.9
    # the falls, the torque hogs and the lean are out; navigated beats tracking
    assert choose(ref, rows)["speed"] == 0.15
    assert choose(ref, rows[:7])["speed"] == 0.1
    assert choose(ref, rows[:6])["speed"] == 0.2
    with pytest.raises(ValueError, match="torque cap"):
        choose(ref, rows[1:3])
    with pytest.raises(ValueError, match="lean"):
        choose(ref, rows[3:4])


def _cruise(command: float, seconds: float = 5.0) -> tuple[float, float]:
    """(mean θ̇1 over the last second rad/s, largest |θ2| after 1 s rad) under a held command."""
    env = gym.make("FurutaNav-v0", commands="manual")
    policy = make_policy("lqg-track", env)
    obs, _ = env.reset(seed=510_000)
    env.unwrapped.set_command(command)
    steps = int(seconds / env.unwrapped.config.dt)
    theta1, peak = [], 0.0
    for k in range(steps):
        action, _ = policy.predict(obs)
        obs, _, terminated, _, info = env.step(action)
        assert not terminated
        theta1.append(info["state"][0])
        if k >= 100:
            peak = max(peak, abs(info["state"][2]))
    env.close()
    return theta1[-1] - theta1[-101], peak


def test_command_response_matches_the_plant_and_lqg_s_loop() -> None:
    config = FurutaConfig()
    track = LQGTrackController()
    cr = command_response(config, track.command_path())
    assert cr.step[-1] == pytest.approx(cr.dc_gain, rel=1e-3)
    # the nonlinear env's cruise under a held command: the linear certificate's DC gain
    plus, peak = _cruise(1.0)
    minus, _ = _cruise(-1.0)
    assert plus == pytest.approx(cr.dc_gain, rel=0.1)
    assert minus == pytest.approx(-cr.dc_gain, rel=0.1)
    assert peak < np.radians(1.0)
    # planned for the whole pull, the loop cruises at v on the model it was planned on; the
    # shipped plan leaves (1 − μ) of the pull to the loop, which adds its drift to v
    full = LQGTrackController(magnets=1.0).command_path()
    published = command_response(config, full, model=published_model())
    assert published.dc_gain == pytest.approx(TRACK_SPEED, rel=0.01)
    assert (cr.dc_gain > 1.1 * TRACK_SPEED) == (track.magnets < 1.0)
    # a faster plan scales the command loop
    fast = command_response(config, LQGTrackController(speed=2 * TRACK_SPEED).command_path())
    assert fast.dc_gain > cr.dc_gain
    # the feedback loop is lqg's
    a = certify_loop(config, track.discrete_realization())
    b = certify_loop(config, LQGController().discrete_realization())
    assert a.spectral_radius == pytest.approx(b.spectral_radius, rel=1e-12)
    assert a.delay_margin_steps == b.delay_margin_steps
    assert build_loop(config, track.command_path().controller).shift is not None
