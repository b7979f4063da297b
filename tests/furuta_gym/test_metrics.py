import math

import gymnasium as gym
import numpy as np
import pytest

import furuta_gym  # noqa: F401
from furuta_gym.metrics import METRICS, EpisodeTrace, TraceRecorder, episode_metrics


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
    )


def test_upright_metrics_by_hand():
    m = episode_metrics(trace([0.5, -2.0, 0.0, 1.5], horizon=8, terminated=True))
    assert m["fell"] == 1.0
    assert m["rms_theta2"] == pytest.approx(math.sqrt((0.25 + 4 + 0 + 2.25) / 4))
    assert m["max_theta2"] == pytest.approx(2.0)
    assert m["uptime"] == pytest.approx(2 / 8)  # two steps under 1°, out of the nominal 8


def test_tracking_metrics_by_hand():
    th1 = np.radians([0.0, 10.0, 20.0, 20.0])
    target = np.radians([30.0, 30.0, 30.0, np.nan])
    m = episode_metrics(trace([0, 0, 0, 0], theta1=th1, target=target))
    assert m["rms_tracking"] == pytest.approx(math.sqrt((900 + 400 + 100) / 3))
    assert math.isnan(episode_metrics(trace([0, 0]))["rms_tracking"])


def test_agreement_and_response_delay_by_hand():
    # Press +1 for 4 steps (disk responds at the 3rd), release, press -1 for 2 (never responds).
    command = np.array([1, 1, 1, 1, 0, -1, -1, 0], dtype=float)
    rate = np.array([-0.1, 0.01, 0.2, 0.3, 0.3, 0.2, 0.1, 0.0])
    m = episode_metrics(trace(np.zeros(8), rate1=rate, command=command, dt=0.1))
    # Pressed steps: 6; sign agrees at steps 1 (no: -0.1), 2 (yes: 0.01>0), 3, 4 (yes), 6, 7 (no).
    assert m["agreement"] == pytest.approx(3 / 6)
    # First press: responds (c·rate > 0.05) at its 3rd step -> 0.2 s; second: never -> 0.2 s.
    assert m["response_delay"] == pytest.approx((0.2 + 0.2) / 2)
    none = episode_metrics(trace(np.zeros(3)))
    assert math.isnan(none["agreement"]) and math.isnan(none["response_delay"])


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
    env.reset(seed=0)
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
