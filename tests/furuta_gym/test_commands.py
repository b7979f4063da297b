import math

import gymnasium as gym
import numpy as np
import pytest

import furuta_gym  # noqa: F401  (registers the envs)
from furuta_gym.commands import (
    MDCParams,
    OperatorConfig,
    PulsesConfig,
    TelegraphConfig,
    command_config,
    draw_schedule,
    magnet_coefficients,
    magnet_torque,
)
from furuta_gym.params import FurutaParams

P = FurutaParams.table2()


def mag(mdc: MDCParams | None = None) -> np.ndarray:
    return magnet_coefficients(mdc or MDCParams(), P, 1e-3)


def test_full_coil_at_upright_is_the_equivalent_tilt_w0():
    m = mag()
    assert magnet_torque(m, 0.0, 0.0, 1.0) == pytest.approx(P.mgl * 5e-3)
    assert magnet_torque(m, 0.0, 1.0, 0.0) == pytest.approx(-P.mgl * 5e-3)
    assert magnet_torque(m, 0.0, 0.0, 0.0) == 0.0


def test_attraction_grows_as_the_pendulum_nears_the_coil():
    m = mag()
    right = [magnet_torque(m, th2, 0.0, 1.0) for th2 in (-0.02, 0.0, 0.02, 0.05)]
    assert np.all(np.diff(right) > 0)
    # Inverse-square in the gap: gap 0.03 - 0.3 sin(0.05) m.
    gap = 0.03 - 0.3 * math.sin(0.05)
    assert right[-1] == pytest.approx(P.mgl * 5e-3 * (0.03 / gap) ** 2)
    # Mirror symmetry of the two coils.
    assert magnet_torque(m, -0.02, 1.0, 0.0) == pytest.approx(-magnet_torque(m, 0.02, 0.0, 1.0))
    # Contact floor keeps the force finite.
    assert math.isfinite(magnet_torque(m, 0.5, 0.0, 1.0))
    # Current enters squared.
    assert magnet_torque(m, 0.0, 0.0, 0.5) == pytest.approx(0.25 * magnet_torque(m, 0.0, 0.0, 1.0))


def manual_env(**kw):
    env = gym.make(
        "FurutaHold-v0",
        commands="manual",
        init_tilt=0.0,
        encoder_counts=0,
        **kw,
    ).unwrapped
    env.reset(seed=0)
    return env


def test_coil_current_is_a_first_order_lag_with_its_time_constant():
    env = manual_env(mdc={"tau_coil": 0.05})
    env.set_command(1)
    currents, ws = [], []
    for _ in range(20):
        _, _, _, _, info = env.step(np.zeros(1))
        currents.append(env._batch.coil_currents[0].copy())
        ws.append(info["w"])
    currents = np.array(currents)
    t = 0.01 * np.arange(1, 21)
    np.testing.assert_allclose(currents[:, 1], 1 - np.exp(-t / 0.05), rtol=1e-12)
    np.testing.assert_array_equal(currents[:, 0], 0.0)
    # w ∝ current² while the pendulum is still near upright.
    np.testing.assert_allclose(ws[:5], 5e-3 * currents[:5, 1] ** 2, rtol=0.01)
    env.set_command(0)
    for _ in range(10):
        env.step(np.zeros(1))
    assert env._batch.coil_currents[0, 1] == pytest.approx(currents[-1, 1] * math.exp(-0.1 / 0.05))


def test_right_press_pulls_the_pendulum_toward_positive_theta2():
    env = manual_env()
    env.set_command(1)
    for _ in range(20):
        _, _, _, _, info = env.step(np.zeros(1))
    assert info["w"] > 0 and info["pendulum_torque"] > 0
    assert info["state"][2] > 0 and info["state"][0] < 0  # open loop: pulled over, disk pushed back
    assert info["command"] == 1.0


def test_pulses_schedule_is_right_presses_then_left():
    rng = np.random.default_rng(1)
    cfg = PulsesConfig()
    ev = draw_schedule("pulses", cfg, rng)
    presses = ev[ev[:, 1] != 0]
    assert presses[:4, 1].tolist() == [1.0, 1.0, -1.0, -1.0]
    assert presses[0, 0] == pytest.approx(1.0)
    durations = ev[1::2, 0] - ev[0::2, 0]
    assert np.all(np.abs(durations - cfg.press) <= cfg.jitter)
    assert np.all(np.diff(ev[:, 0]) > 0)
    assert ev[-1, 0] >= cfg.horizon - cfg.press - cfg.pause - 2 * cfg.jitter


def test_telegraph_is_random_but_seeded():
    cfg = TelegraphConfig()
    a = draw_schedule("telegraph", cfg, np.random.default_rng(3))
    b = draw_schedule("telegraph", cfg, np.random.default_rng(3))
    c = draw_schedule("telegraph", cfg, np.random.default_rng(4))
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)
    presses = a[0::2, 1]
    assert set(presses.tolist()) == {-1.0, 1.0}
    assert np.all(a[1::2, 1] == 0.0)
    durations = a[1::2, 0] - a[0::2, 0]
    assert np.all((durations >= 0.5) & (durations <= 2.5))


def test_operator_targets_are_piecewise_constant_within_the_excursion():
    cfg = OperatorConfig()
    ev = draw_schedule("operator", cfg, np.random.default_rng(0))
    assert ev[0].tolist() == [0.0, 0.0]
    jumps = np.abs(np.diff(ev[:, 1]))
    assert np.all((jumps >= cfg.step[0] - 1e-12) & (jumps <= cfg.step[1] + 1e-12))
    assert np.all(np.abs(ev[:, 1]) <= cfg.max_excursion + 1e-12)
    holds = np.diff(ev[1:, 0])
    assert np.all((holds >= cfg.hold[0]) & (holds <= cfg.hold[1]))


def test_operator_presses_toward_the_target_after_the_reaction_delay():
    env = gym.make("FurutaNav-v0", init_tilt=0.0).unwrapped
    env.reset(seed=0)
    batch = env._batch
    first_change = batch.sched[0, 1]  # (time, target)
    commands, times = [], []
    for _ in range(int((first_change[0] + 0.5) * 100)):
        _, _, _, _, info = env.step(np.zeros(1))
        commands.append(info["command"])
        times.append(info["time"])
    commands, times = np.array(commands), np.array(times)
    pressed = times[commands != 0]
    assert pressed.size > 0
    # Nothing before the target moves; the first press comes one reaction delay later.
    assert pressed[0] == pytest.approx(first_change[0] + 0.2, abs=0.011)
    assert np.sign(commands[commands != 0][0]) == np.sign(first_change[1])


def test_operator_releases_inside_the_deadband():
    env = gym.make("FurutaNav-v0", init_tilt=0.0).unwrapped
    env.reset(seed=0, options={"state": [0.0, 0.0, 0.0, 0.0]})
    # The disk sits at the first target (0) until the first change: no press.
    for _ in range(50):
        _, _, _, _, info = env.step(np.zeros(1))
        assert info["command"] == 0.0
        assert info["target"] == 0.0


@pytest.mark.parametrize(
    ("source", "options", "error"),
    [
        ("joystick", None, ValueError),
        ("pulses", {"speed": 1.0}, ValueError),
        ("pulses", {"press": -1.0}, ValueError),
        ("pulses", {"pattern": (1.0, 2.0)}, ValueError),
        ("telegraph", {"mean_pause": 0.0}, ValueError),
        ("operator", {"deadband": math.nan}, ValueError),
        ("operator", {"hold": (3.0, 1.0)}, ValueError),
        ("none", {"press": 1.0}, ValueError),
        ("pulses", 3.0, TypeError),
    ],
)
def test_bad_command_options(source, options, error):
    with pytest.raises(error):
        command_config(source, options)


def test_unknown_source_lists_the_valid_ones():
    with pytest.raises(ValueError, match=r"pulses.*telegraph.*operator"):
        command_config("joystick")


@pytest.mark.parametrize(
    "kwargs", [{"w0": -1.0}, {"tau_coil": 0.0}, {"gap": 0.01, "min_gap": 0.02}, {"arm": math.inf}]
)
def test_bad_mdc_params(kwargs):
    with pytest.raises(ValueError):
        MDCParams(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"commands": "telegraph", "command_options": {"horizon": 1e15}},
         "TelegraphConfig.horizon must be at most 3600 s, got 1e+15"),
        ({"commands": "pulses", "command_options": {"horizon": 3600.5}},
         "PulsesConfig.horizon must be at most 3600 s"),
        ({"commands": "operator", "command_options": {"horizon": 1e6}},
         "OperatorConfig.horizon must be at most 3600 s"),
        ({"commands": "telegraph", "command_options": {"mean_pause": 1e-9}},
         "TelegraphConfig.mean_pause must be at least one control step (0.01 s), got 1e-09"),
        ({"commands": "telegraph", "command_options": {"press": [1e-9, 1.0]}},
         "TelegraphConfig.press[0] must be at least one control step (0.01 s)"),
        ({"commands": "pulses", "command_options": {"press": 0.005, "jitter": 0.0}},
         "PulsesConfig.press - jitter (the shortest press) must be at least one control step"),
        ({"commands": "pulses", "command_options": {"press": 0.05, "pause": 0.0, "jitter": 0.025}},
         "the shortest period) must be at least one control step"),
        ({"commands": "operator", "command_options": {"hold": [1e-4, 1.0]}},
         "OperatorConfig.hold[0] must be at least one control step"),
        ({"commands": "operator", "command_options": {"reaction_delay": 1e9}},
         "OperatorConfig.reaction_delay must be at most 2 s"),
        # At 10 kHz one step is 0.1 ms: the step bound holds, the count limit does not.
        ({"commands": "telegraph", "control_hz": 1e4, "sim_dt": 1e-4,
          "command_options": {"mean_pause": 1e-3, "press": [1e-3, 2e-3], "horizon": 3600.0}},
         "schedule of 7200002 rows, more than 1000000"),
        ({"sim_dt": 1e-9}, "10000000 RK4 substeps a control step; at most 1000"),
    ],
)  # fmt: skip
def test_unbounded_options_are_refused_through_gym_make_naming_the_bound(kwargs, message):
    with pytest.raises(ValueError) as exc:
        gym.make("FurutaNav-v0", **kwargs)
    assert message in str(exc.value)


def test_options_at_the_bounds_are_accepted_and_draw_a_bounded_schedule():
    from furuta_gym.commands import MAX_SCHEDULE_ROWS, check_bounds

    cfg = TelegraphConfig(mean_pause=0.01, press=(0.01, 0.01), horizon=3600.0)
    check_bounds("telegraph", cfg, 0.01)  # at the bounds: accepted
    events = draw_schedule("telegraph", cfg, np.random.default_rng(0))
    assert 2 * 3600 / 0.02 * 0.9 < len(events) <= MAX_SCHEDULE_ROWS  # ~360 000 rows
    env = gym.make("FurutaNav-v0", commands="pulses", command_options={"horizon": 3600.0})
    env.reset(seed=0)
    assert env.unwrapped.config.substeps == 10
    env.close()
