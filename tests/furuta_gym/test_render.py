"""The picture of furuta_gym.render: where things are drawn, the traces, the window's pacing."""

import math
import sys

import gymnasium as gym
import numpy as np
import pytest

import furuta_gym  # noqa: F401
from furuta_gym.render import (
    COIL_OFF,
    COIL_ON,
    INK,
    PENDULUM,
    TARGET,
    W_HAT1,
    W_HAT3,
    FurutaRenderer,
    Geometry,
    Sample,
    nice_limits,
    w_panel_title,
)


def px(frame, xy):
    return tuple(int(v) for v in frame[round(xy[1]), round(xy[0])])


def sample(t=0.0, theta1=0.0, theta2=0.0, command=0.0, **kw):
    left, right = float(command < 0), float(command > 0)
    return Sample(t, theta1, theta2, kw.pop("torque", 0.0), 0.2, left, right, command, **kw)


@pytest.mark.parametrize(
    ("theta1", "theta2", "command"), [(0.7, 0.4, 1.0), (-2.0, -0.4, -1.0), (3.0, 0.05, 1.0)]
)
def test_coils_disk_pendulum_and_gauge_are_drawn_where_the_state_says(theta1, theta2, command):
    r = FurutaRenderer("rgb_array")
    r.record(sample(1.0, theta1, theta2, command, target=-1.0))
    frame = r.render()
    g = r.geometry
    on, off = g.coil_center(int(command)), g.coil_center(-int(command))
    assert max(abs(a - b) for a, b in zip(px(frame, on), COIL_ON, strict=True)) < 5
    assert max(abs(a - b) for a, b in zip(px(frame, off), COIL_OFF, strict=True)) < 5
    assert px(frame, g.arm_tip(theta1)) == PENDULUM
    assert px(frame, g.arm_tip(theta1 + math.pi / 2)) != PENDULUM
    x, y = g.pendulum_tip(theta2)
    p0, p1 = g.pivot
    assert px(frame, (p0 + 0.7 * (x - p0), p1 + 0.7 * (y - p1))) == PENDULUM
    x, y = g.pendulum_tip(-theta2)
    assert px(frame, (p0 + 0.7 * (x - p0), p1 + 0.7 * (y - p1))) != PENDULUM
    assert px(frame, (g.gauge_x(theta2), g.gauge_y)) == PENDULUM  # clamped at ±5°
    cx, cy = g.disk_center
    rim = g.disk_radius + 5
    assert px(frame, (cx + rim * math.sin(-1.0), cy - rim * math.cos(-1.0))) == TARGET


def test_draw_keeps_its_signature_and_returns_the_frame():
    r = FurutaRenderer("rgb_array")
    frame = r.draw(np.array([0.0, 0.0, 0.1, 0.0]), 0.0, 1.0, torque_fraction=0.5, time=0.2)
    assert frame.shape == (400, 640, 3) and frame.dtype == np.uint8
    assert np.array_equal(frame, r.frame())
    assert r.png_bytes()[:4] == b"\x89PNG"


def _ink_rows(frame, rect, colour, columns):
    """Mean row of the pixels of ``colour`` in a band of columns of a trace panel."""
    x, y, _, h = rect
    band = frame[y : y + h, x + columns[0] : x + columns[1]]
    rows = np.nonzero((band == colour).all(axis=2))[0]
    return rows.mean() if rows.size else math.nan


def test_traces_scroll_show_the_observer_only_when_given_and_clear_on_reset():
    r = FurutaRenderer("rgb_array", span=5.0)
    g = r.geometry
    for k in range(800):  # 8 s at 100 Hz: θ1 ramps up, w steps up at 6 s
        t = k / 100
        w = 5e-3 if t >= 6 else 0.0
        r.record(sample(t, theta1=t / 4, w=w))
    frame = r.render()
    theta1_panel, w_panel = g.traces[0], g.traces[3]
    early = _ink_rows(frame, theta1_panel, INK, (100, 140))  # right of the title
    late = _ink_rows(frame, theta1_panel, INK, (250, 300))
    assert late < early - 10  # the rising disk angle rises to the right (19 px here)
    assert r._n <= 1024 and (r._hist[: r._n, 0] >= 8 - 5 - 0.02).sum() >= 500
    assert math.isnan(_ink_rows(frame, w_panel, W_HAT1, (0, 314)))  # no ŵ given: none drawn
    r.record(sample(8.0, theta1=2.0, w=5e-3, w_hat1=4e-3, w_hat3=6e-3))
    frame = r.render()
    assert not math.isnan(_ink_rows(frame, w_panel, W_HAT1, (280, 314)))
    assert not math.isnan(_ink_rows(frame, w_panel, W_HAT3, (280, 314)))
    r.record(sample(0.0))  # a reset: time goes back
    assert r._n == 1


@pytest.mark.parametrize(
    ("lo", "hi", "floor", "expected"),
    [(0.0, 0.0, 1.0, (-0.5, 0.5)), (-0.3, 0.7, 0.5, (-0.5, 1.0)), (3.0, 47.0, 10.0, (0, 50))],
)
def test_nice_limits(lo, hi, floor, expected):
    a, b = nice_limits(lo, hi, floor)
    assert a <= lo and b >= hi and b - a >= floor
    assert (a, b) == pytest.approx(expected)


class TickRecorder:
    def __init__(self):
        self.rates = []

    def tick(self, framerate=0):
        self.rates.append(framerate)
        return 0


@pytest.mark.parametrize(("control_hz", "shown", "rate"), [(100.0, 20, 100.0), (20.0, 20, 20.0)])
def test_human_mode_follows_simulated_time(control_hz, shown, rate):
    env = gym.make("FurutaHold-v0", render_mode="human", control_hz=control_hz).unwrapped
    env.reset(seed=0)
    clock = env._renderer._clock = TickRecorder()
    for _ in range(20):
        env.step(np.zeros(1, dtype=np.float32))
    # At most render_fps frames per simulated second, each waited for in real time.
    assert len(clock.rates) == shown
    assert clock.rates == pytest.approx([rate] * shown)
    env.close()


def test_without_pygame_rendering_says_how_to_install_it(monkeypatch):
    from gymnasium.error import DependencyNotInstalled

    monkeypatch.setitem(sys.modules, "pygame", None)
    with pytest.raises(DependencyNotInstalled, match=r'pip install "furuta-gym\[render\]"'):
        FurutaRenderer()
    env = gym.make("FurutaHold-v0", render_mode="rgb_array")
    env.reset(seed=0)
    with pytest.raises(DependencyNotInstalled, match="pygame"):
        env.render()


def test_bad_renderer_arguments():
    with pytest.raises(ValueError, match="mode"):
        FurutaRenderer("ascii")
    with pytest.raises(ValueError, match="positive"):
        FurutaRenderer(fps=0)
    with pytest.raises(RuntimeError, match="record"):
        FurutaRenderer().render()
    assert Geometry().gauge_x(math.radians(50)) == Geometry().pivot[0] + Geometry().gauge_half


def test_the_w_panel_names_the_estimates_only_when_they_are_drawn():
    assert w_panel_title(np.full(3, np.nan), np.full(3, np.nan)) == "w, mrad"
    assert w_panel_title(np.array([np.nan, 1e-3]), np.full(2, np.nan)) == "w  ŵ1  ŵ3, mrad"
    # An env's rgb_array frame has no ŵ, so its title is the short one: the title strip of
    # the w panel differs from that of a frame drawn with the observer's estimates.
    frames = []
    for estimates in ({}, {"w_hat1": 0.0, "w_hat3": 0.0}):
        r = FurutaRenderer("rgb_array")
        r.record(sample(0.0, w=0.0, **estimates))
        frames.append(r.render())
    x, y, w, _ = r.geometry.traces[3]
    strip = (slice(y + 2, y + 18), slice(x + 4, x + w))
    assert not np.array_equal(frames[0][strip], frames[1][strip])


def test_videos_play_in_real_time(tmp_path):
    """RecordVideo writes one frame per step at metadata["render_fps"] = control_hz."""
    pytest.importorskip("moviepy")
    import imageio_ffmpeg

    slow = gym.make("FurutaHold-v0", render_mode="rgb_array", control_hz=50)
    assert slow.metadata["render_fps"] == 50 == slow.unwrapped.metadata["render_fps"]
    control_hz = 100
    env = gym.make("FurutaHold-v0", render_mode="rgb_array")
    assert env.metadata["render_fps"] == control_hz  # per instance, the other env unchanged
    env = gym.wrappers.RecordVideo(env, str(tmp_path / "videos"), disable_logger=True)
    env.reset(seed=0)
    steps = 29
    for _ in range(steps):
        env.step(np.zeros(1, dtype=np.float32))
    env.close()
    (video,) = (tmp_path / "videos").glob("*.mp4")
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(video))
    assert frames == steps + 1  # the reset's frame and one per step
    assert seconds == pytest.approx((steps + 1) / control_hz, abs=0.03)  # simulated time


def test_the_vector_env_renders_at_its_control_rate():
    envs = gym.make_vec("FurutaHold-v0", 2, vectorization_mode="vector_entry_point", control_hz=50)
    assert envs.metadata["render_fps"] == 50


# ------------------------------------------------------------------ swing-up (issue 16)
def test_swingup_env_draws_the_hanging_pendulum_inside_the_side_view():
    env = gym.make("FurutaSwingUp-v0", render_mode="rgb_array").unwrapped
    env.reset(seed=0, options={"state": [0.0, 0.0, math.pi, 0.0]})
    frame = env.render()
    g = env._renderer.geometry
    assert g == Geometry.swingup()
    x, y = g.pendulum_tip(math.pi)
    _, vy, _, vh = g.side_view
    assert vy < g.pendulum_tip(0.0)[1] and y < vy + vh  # upright and hanging both fit
    p0, p1 = g.pivot
    assert px(frame, (p0 + 0.8 * (x - p0), p1 + 0.8 * (y - p1))) == PENDULUM  # rod hangs down
    assert px(frame, (p0, p1 - 0.8 * g.pendulum_length)) != PENDULUM  # nothing upright
    # The hold env keeps the tall picture.
    hold = gym.make("FurutaHold-v0", render_mode="rgb_array").unwrapped
    hold.reset(seed=0)
    hold.render()
    assert hold._renderer.geometry == Geometry()
