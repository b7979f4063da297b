import math

import gymnasium as gym
import numpy as np
import pytest

import furuta_gym  # noqa: F401
from furuta_gym.metrics import (
    HELD_DEG,
    METRICS,
    NAV_AGREEMENT,
    NAV_BOUND,
    RANGES,
    SURVIVOR_METRICS,
    EpisodeTrace,
    TraceRecorder,
    episode_metrics,
    protocol_score,
)

LIMIT_DEG = math.degrees(0.35)


def trace(theta2_deg, theta1=None, rate1=None, command=None, target=None, torque=None, **kw):
    T = len(theta2_deg)
    state = np.zeros((T, 4))
    state[:, 2] = np.radians(theta2_deg)
    state[:, 0] = 0.0 if theta1 is None else theta1
    state[:, 1] = 0.0 if rate1 is None else rate1
    return EpisodeTrace(
        dt=kw.pop("dt", 0.1),
        state=state,
        command=np.zeros(T) if command is None else command,
        target=np.full(T, np.nan) if target is None else target,
        torque=np.zeros(T) if torque is None else torque,
        w=np.zeros(T),
        terminated=kw.pop("terminated", False),
        torque_limit=kw.pop("torque_limit", 0.2),
        horizon=kw.pop("horizon", 0),
        command0=kw.pop("command0", 0.0),
    )


def test_upright_metrics_by_hand():
    # Survived all 4 steps of its horizon: over its own steps.
    m = episode_metrics(trace([0.5, -2.0, 0.0, 1.5], horizon=4))
    assert m["fell"] == 0.0
    assert m["rms_theta2"] == pytest.approx(math.sqrt((0.25 + 4 + 0 + 2.25) / 4))
    assert m["max_theta2"] == pytest.approx(2.0)
    assert m["uptime"] == pytest.approx(2 / 4)


def test_a_fall_counts_its_missing_horizon_at_the_limit():
    m = episode_metrics(trace([0.5, -2.0, 0.0, 21.0], horizon=8, terminated=True))
    assert m["fell"] == 1.0 and m["held"] == 0.0
    assert m["rms_theta2"] == pytest.approx(
        math.sqrt((0.25 + 4 + 0 + 21.0**2 + 4 * LIMIT_DEG**2) / 8)
    )
    assert m["max_theta2"] == pytest.approx(21.0)
    assert m["uptime"] == pytest.approx(2 / 8)  # two steps under 1°, out of the nominal 8
    # Survivor-only metrics are undefined after a fall.
    assert all(math.isnan(m[name]) for name in SURVIVOR_METRICS)


def test_steady_state_metrics_and_held_after_the_settling_time():
    # dt = 0.1 s: the settling time of 1 s is the first 10 steps.
    transient = [5.0] * 10
    m = episode_metrics(trace([*transient, 0.5, -0.8, 0.2], horizon=13))
    assert m["held"] == 1.0  # the initial 5° is the transient, not a failure to hold
    assert m["steady_max_theta2"] == pytest.approx(0.8)
    assert m["steady_rms_theta2"] == pytest.approx(math.sqrt((0.25 + 0.64 + 0.04) / 3))
    # Not falling is not holding: a limit cycle at 2.6° survives but is not held.
    cycle = episode_metrics(trace([*transient, 2.6, -2.6, 2.6], horizon=13))
    assert cycle["fell"] == 0.0 and cycle["held"] == 0.0
    assert episode_metrics(trace(transient + [HELD_DEG] * 3, horizon=13))["held"] == 0.0
    # A fall before the settling time leaves only padded steps.
    fell = episode_metrics(trace([1.0, 30.0], horizon=13, terminated=True))
    assert fell["steady_max_theta2"] == pytest.approx(LIMIT_DEG)
    assert fell["steady_rms_theta2"] == pytest.approx(LIMIT_DEG)
    # No step after the settling time at all: undefined, and not held.
    short = episode_metrics(trace([0.0] * 5))
    assert math.isnan(short["steady_rms_theta2"]) and short["held"] == 0.0


def test_a_fall_never_improves_a_metric():
    # The same episode prefix, once continued upright and once ending in a fall at the
    # same step, whatever comes after: the fallen one is never better on any metric.
    rng = np.random.default_rng(3)
    for _ in range(50):
        T, H = int(rng.integers(2, 30)), 40
        prefix = rng.uniform(-3, 3, T)
        fallen = trace(
            np.concatenate([prefix[:-1], [25.0]]),
            theta1=rng.normal(0, 0.01, T),
            target=np.zeros(T),
            horizon=H,
            terminated=True,
        )
        cont = rng.uniform(-19.0, 19.0, H - T)  # any continuation that stays up
        survivor = trace(
            np.concatenate([prefix, cont]),
            theta1=rng.normal(0, 1.0, H),
            target=np.zeros(H),
            horizon=H,
        )
        mf, ms = episode_metrics(fallen), episode_metrics(survivor)
        for name in ("rms_theta2", "max_theta2", "steady_rms_theta2", "steady_max_theta2"):
            assert mf[name] >= ms[name], name
        assert mf["uptime"] <= ms["uptime"] and mf["held"] <= ms["held"]
        assert mf["navigated"] == 0.0 and mf["navigated"] <= ms["navigated"]
        assert mf["fell"] > ms["fell"]
        for name in ("rms_tracking", "agreement", "rms_torque"):
            assert math.isnan(mf[name])  # no value, so no better value


def test_ranges_hold_on_real_metrics():
    m = episode_metrics(trace([0.1, 0.2, -0.3], rate1=[0.1, -0.1, 0.2], command=[1, 1, 0]))
    for name, value in m.items():
        low, high = RANGES[name]
        assert math.isnan(value) or low <= value <= high, name


def test_protocol_score_orders_falls_then_held_then_tracking():
    up = {"fell": 0.0, "held": 1.0, "navigated": 1.0, "rms_tracking": 20.0}
    up["steady_rms_theta2"] = 0.2
    cycle = {"fell": 0.0, "held": 0.0, "navigated": 0.0, "rms_tracking": 5.0}
    cycle["steady_rms_theta2"] = 2.0
    fall = {"fell": 1.0, "held": 0.0, "navigated": 0.0, "rms_tracking": math.nan}
    fall["steady_rms_theta2"] = 20.0
    # protocol v3: upright but the disk ran away (held, not navigated) is not a success
    away = {**up, "navigated": 0.0, "rms_tracking": 70.0}
    assert protocol_score([up, up]) == (0.0, 0.0, 20.0, 0.2)
    assert protocol_score([up, up]) < protocol_score([up, cycle]) < protocol_score([up, fall])
    assert protocol_score([up, up]) < protocol_score([up, away]) < protocol_score([up, fall])
    assert protocol_score([fall]) == (1.0, 1.0, math.inf, 20.0)
    assert protocol_score([fall, fall]) > protocol_score([cycle])  # however well it tracks
    # Without a target (FurutaHold-v0) the tracking criterion is neutral.
    hold = {**up, "rms_tracking": math.nan}
    assert protocol_score([hold])[2] == 0.0
    with pytest.raises(ValueError, match="at least one"):
        protocol_score([])
    with pytest.raises(ValueError, match="navigated"):
        protocol_score([{"fell": 0.0}])


def test_navigated_by_hand():
    # dt = 0.1 s, 13 steps: held (|θ2| < 1° after the 1 s transient) in every case below.
    up = [5.0] * 10 + [0.2, -0.3, 0.1]
    T = len(up)
    # A target: navigated iff RMS tracking ≤ NAV_BOUND.
    near = episode_metrics(trace(up, theta1=np.radians(NAV_BOUND - 1), target=np.zeros(T)))
    far = episode_metrics(trace(up, theta1=np.radians(NAV_BOUND + 1), target=np.zeros(T)))
    assert near["held"] == far["held"] == 1.0
    assert near["navigated"] == 1.0 and far["navigated"] == 0.0
    # Commands without a target (pulses): navigated iff agreement ≥ NAV_AGREEMENT.
    command = np.ones(T)
    good = np.ones(T)
    bad = np.where(np.arange(T) < 4, -1.0, 1.0)  # 4 of the 13 acting steps the wrong way
    m_good = episode_metrics(trace(up, rate1=good, command=command, command0=1.0))
    m_bad = episode_metrics(trace(up, rate1=bad, command=command, command0=1.0))
    assert m_good["agreement"] == 1.0 and m_good["navigated"] == 1.0
    assert m_bad["agreement"] == pytest.approx(9 / 13) and 9 / 13 < NAV_AGREEMENT
    assert m_bad["held"] == 1.0 and m_bad["navigated"] == 0.0
    # No commands: navigated is held.
    assert episode_metrics(trace(up))["navigated"] == 1.0
    cycle = episode_metrics(trace([5.0] * 10 + [2.6, -2.6, 2.6], target=np.zeros(T)))
    assert cycle["held"] == 0.0 and cycle["navigated"] == 0.0  # tracks perfectly, not held


def test_navigated_never_exceeds_held():
    rng = np.random.default_rng(11)
    for _ in range(100):
        T = int(rng.integers(1, 25))
        target = rng.choice([np.nan, 0.0], size=1)[0] + np.zeros(T)
        m = episode_metrics(
            trace(
                rng.uniform(-1.2, 1.2, T),
                theta1=rng.normal(0, 0.5, T),
                rate1=rng.normal(0, 1.0, T),
                command=rng.choice([-1.0, 0.0, 1.0], T),
                target=target,
                horizon=int(rng.integers(0, 30)),
                terminated=bool(rng.random() < 0.3),
            )
        )
        assert m["navigated"] <= m["held"]


def _operator_episode(bias: float, steps: int = 600) -> dict[str, float]:
    """LQR on the operator task, its normalized action offset by ``bias`` (a constant
    disk torque of bias·torque_limit)."""
    from baselines.controllers import LQRController

    env = gym.make("FurutaNav-v0", commands="operator", max_episode_steps=steps)
    ctl = LQRController.for_env(env)
    rec = TraceRecorder.for_env(env)
    obs, info = env.reset(seed=3)
    rec.begin(info)
    while True:
        action = np.clip(ctl.predict(obs)[0] + bias, -1.0, 1.0)
        obs, _, terminated, truncated, info = env.step(action)
        rec.record(info)
        if terminated or truncated:
            break
    trace = rec.trace(terminated)
    return {**episode_metrics(trace), "final_theta1": math.degrees(trace.state[-1, 0])}


def test_a_disk_that_runs_away_is_held_but_not_navigated():
    # A biased disk torque (0.06 N·m): LQR has no disk-angle feedback, so the disk turns
    # away from the operator's target while the pendulum stays upright.
    away = _operator_episode(0.3)
    plain = _operator_episode(0.0)
    assert away["fell"] == 0.0 and away["held"] == 1.0
    assert away["rms_tracking"] > 2 * NAV_BOUND and away["navigated"] == 0.0
    assert abs(away["final_theta1"]) > 90.0  # it ran away
    assert plain["held"] == 1.0 and plain["rms_tracking"] < away["rms_tracking"] / 2


def test_swingup_score_orders_swung_up_then_falls_then_time_then_work():
    from furuta_gym.metrics import protocol_criteria, swingup_score

    up = {"swung_up": 1.0, "fell": 0.0, "time_to_upright": 3.0, "work": 2.0}
    slow = {**up, "time_to_upright": 5.0, "work": 0.5}
    stuck = {"swung_up": 0.0, "fell": 0.0, "time_to_upright": math.nan, "work": 0.1}
    cable = {"swung_up": 0.0, "fell": 1.0, "time_to_upright": math.nan, "work": math.nan}
    assert swingup_score([up, slow]) == (0.0, 0.0, 4.0, 1.25)
    assert swingup_score([up]) < swingup_score([slow]) < swingup_score([up, stuck])
    assert swingup_score([up, stuck]) < swingup_score([up, cable])  # the cable is worse
    # A fall never helps: none swung up scores inf time, every episode fallen inf work.
    assert swingup_score([cable]) == (1.0, 1.0, math.inf, math.inf)
    assert swingup_score([cable]) > swingup_score([stuck])
    # Upright at the end but after the deadline: not swung up, and its time does not count.
    late = {**up, "swung_up": 0.0, "time_to_upright": 9.0}
    assert swingup_score([up, late])[:3] == (0.5, 0.0, 3.0)
    assert protocol_score([up, slow], task="swingup") == swingup_score([up, slow])
    assert protocol_criteria("swingup") == (
        "not_swung_up_rate",
        "fall_rate",
        "time_to_upright",
        "work",
    )
    assert protocol_criteria("nav") == protocol_criteria("hold")
    with pytest.raises(ValueError, match="unknown task"):
        protocol_score([up], task="cartpole")
    with pytest.raises(ValueError, match="swung_up"):
        swingup_score([{"fell": 0.0}])


def test_tracking_metrics_by_hand():
    th1 = np.radians([0.0, 10.0, 20.0, 20.0])
    target = np.radians([30.0, 30.0, 30.0, np.nan])
    m = episode_metrics(trace([0, 0, 0, 0], theta1=th1, target=target))
    assert m["rms_tracking"] == pytest.approx(math.sqrt((900 + 400 + 100) / 3))
    assert math.isnan(episode_metrics(trace([0, 0]))["rms_tracking"])


def test_agreement_and_response_delay_by_hand():
    # Press +1 for 4 steps (disk responds at the 3rd), release, press -1 for 2 (never responds).
    # info["command"] after step k is the command of step k + 1: the recorded column is the
    # acting one shifted by a step, the first acting command being the one at reset.
    acting = np.array([1, 1, 1, 1, 0, -1, -1, 0], dtype=float)
    recorded = np.concatenate([acting[1:], [0.0]])
    rate = np.array([-0.1, 0.01, 0.2, 0.3, 0.3, 0.2, 0.1, 0.0])
    m = episode_metrics(trace(np.zeros(8), rate1=rate, command=recorded, dt=0.1, command0=1.0))
    # Pressed steps: 6; sign agrees at steps 1 (no: -0.1), 2 (yes: 0.01>0), 3, 4 (yes), 6, 7 (no).
    assert m["agreement"] == pytest.approx(3 / 6)
    # First press: responds (c·rate > 0.05) at its 3rd step -> 0.2 s; second: never -> 0.2 s.
    assert m["response_delay"] == pytest.approx((0.2 + 0.2) / 2)
    none = episode_metrics(trace(np.zeros(3)))
    assert math.isnan(none["agreement"]) and math.isnan(none["response_delay"])
    # Compared with the recorded (next-step) column instead, the first step would be lost.
    off = episode_metrics(trace(np.zeros(8), rate1=rate, command=recorded, dt=0.1))
    assert off["agreement"] != m["agreement"]


def test_effort_metrics_by_hand():
    u = np.array([0.1, -0.2, 0.2, 0.0])
    m = episode_metrics(trace(np.zeros(4), torque=u, torque_limit=0.2))
    assert m["rms_torque"] == pytest.approx(math.sqrt((0.01 + 0.04 + 0.04) / 4))
    assert m["saturation"] == pytest.approx(2 / 4)
    assert m["smoothness"] == pytest.approx(np.std([-0.3, 0.4, -0.2]))
    assert episode_metrics(trace([0.0], torque=[0.1]))["smoothness"] == 0.0


def test_every_metric_is_documented_and_returned():
    m = episode_metrics(trace([0.1, 0.2]))
    assert list(m) == list(METRICS)


def test_recorder_collects_an_env_episode():
    env = gym.make("FurutaNav-v0", max_episode_steps=50)
    rec = TraceRecorder.for_env(env)
    assert rec.horizon == 50 and rec.dt == 0.01 and rec.torque_limit == 0.2
    assert rec.theta2_limit == 0.35
    _, info = env.reset(seed=0)
    rec.begin(info)
    for _ in range(50):
        _, _, terminated, truncated, info = env.step(np.array([0.05], dtype=np.float32))
        rec.record(info)
        if terminated or truncated:
            break
    tr = rec.trace(terminated)
    assert len(tr) == len(rec) and tr.torque[0] == pytest.approx(0.01)
    np.testing.assert_allclose(tr.time[-1], 0.01 * len(tr))
    m = episode_metrics(tr)
    assert m["rms_torque"] == pytest.approx(0.01)
    with pytest.raises(ValueError, match="no steps"):
        TraceRecorder(dt=0.01, torque_limit=0.2).trace(False)


def test_bad_traces():
    with pytest.raises(ValueError, match="command"):
        EpisodeTrace(
            0.01, np.zeros((3, 4)), np.zeros(2), np.zeros(3), np.zeros(3), np.zeros(3), False, 0.2
        )
    with pytest.raises(ValueError, match="dt"):
        trace([0.0], dt=0.0)


def test_the_command_after_a_step_acts_during_the_next_one():
    # The off-by-one that protocol v1 had: info["command"] after step k is already the
    # command of step k + 1. The coils' current starts with the acting command, so w is
    # still 0 after the step whose info first shows the press, and nonzero one step later.
    env = gym.make("FurutaNav-v0", commands="pulses", init_tilt=0.0)
    _, info = env.reset(seed=0)
    rec = TraceRecorder.for_env(env)
    rec.begin(info)
    for _ in range(600):
        _, _, terminated, _, info = env.step(np.zeros(1, dtype=np.float32))
        rec.record(info)
        if terminated:  # zero torque: the press that is looked for topples it
            break
    tr = rec.trace(terminated)
    k = int(np.flatnonzero(tr.command != 0)[0])  # first step whose info shows a press
    assert tr.w[k] == 0.0 and tr.w[k + 1] != 0.0
    assert tr.acting_command[k] == 0.0 and tr.acting_command[k + 1] == tr.command[k]


# ------------------------------------------------------------------ swing-up (issue 16)
def test_swingup_metrics_by_hand():
    from furuta_gym.metrics import swingup_metrics

    # dt = 1 s: hanging, swinging over, then upright (at θ2 = -360° + 0.5°: wrapped, 0.5°)
    # from the 4th step (t = 4 s) to the end.
    th2 = [180.0, 90.0, -200.0, -359.5, -360.2, -359.9]
    m = swingup_metrics(trace(th2, theta1=np.radians([0, 30, -50, 10, 0, 0]), dt=1.0, horizon=6))
    assert m["time_to_upright"] == pytest.approx(4.0)
    assert m["swung_up"] == 1.0
    assert m["max_theta1"] == pytest.approx(50.0)
    assert swingup_metrics(trace(th2, dt=1.0, horizon=6), deadline=3.9)["swung_up"] == 0.0
    # Up once, then out of the 1° band again: the time counts from the last entry.
    m = swingup_metrics(trace([180.0, 0.5, 1.5, 0.2, 0.1], dt=0.5, horizon=5))
    assert m["time_to_upright"] == pytest.approx(2.0) and m["swung_up"] == 1.0
    # Not upright at the end, ended early (cable), or cut short: no swing-up.
    for t in (
        trace([180.0, 0.5, 5.0], dt=0.5, horizon=3),
        trace([180.0, 0.5, 0.2], dt=0.5, horizon=3, terminated=True),
        trace([180.0, 0.5, 0.2], dt=0.5, horizon=10),
    ):
        m = swingup_metrics(t)
        assert m["swung_up"] == 0.0 and math.isnan(m["time_to_upright"])


def test_work_and_wrapped_theta2_by_hand():
    from furuta_gym.metrics import swingup_metrics

    t = trace([0.0, 0.0, 0.0], rate1=np.array([1.0, -2.0, 0.0]), torque=np.array([0.1, 0.1, -0.2]))
    assert swingup_metrics(t)["work"] == pytest.approx((0.1 + 0.2 + 0.0) * 0.1)
    # The upright metrics read the wrapped angle: 359.5° is 0.5° from upright.
    m = episode_metrics(trace([359.5, -360.5]))
    assert m["max_theta2"] == pytest.approx(0.5) and m["uptime"] == 1.0
