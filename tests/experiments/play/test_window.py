"""furuta play: keys, real-time loop, record and replay, the window, bad input."""

import json
import math
import sys
import time
import zipfile

import numpy as np
import pytest

from experiments.cli import main
from experiments.play.window import (
    Controls,
    FixedClock,
    KeyEvent,
    KeyScript,
    PlaySession,
    RecordError,
    Recording,
    ReplayInput,
    run_loop,
)


def play(session, keys="", steps=300, **kwargs):
    """Run ``session`` headless from the keyboard with scripted ``keys``."""
    script = KeyScript(keys)
    return run_loop(
        session, Controls(), clock=FixedClock(), events=script.due, max_steps=steps, **kwargs
    )


def replay(rec):
    session = PlaySession.for_recording(rec)
    source = ReplayInput(rec)
    stats = run_loop(session, source, clock=FixedClock())
    return session, source, stats


# A session with every kind of input: both switches, nudges both ways, policy switches,
# a reset, and a fall (the zero policy) followed by the automatic new episode.
EVERYTHING = (
    "right@0.1:0.5 space@0.6 2@0.8 left@1:1.3 shift+space@1.4 r@1.6 3@1.8 1@3.6 right@3.7:3.9"
)


@pytest.fixture(scope="module")
def busy_session():
    session = PlaySession(policies=["hinf", "lqr", "zero"], seed=3)
    stats = play(session, EVERYTHING, steps=400)
    assert stats.ended == "steps" and session.steps == 400
    return session


# ------------------------------------------------------------------------- keys -> plant
def test_scripted_arrows_press_the_switches_and_the_disk_turns_that_way():
    session = PlaySession(policies=["hinf"])
    play(session, "right@0.2:2.2 left@3:5", steps=500)
    rec = session.recording()
    t, cmd, theta1 = rec["time"], rec["command"], rec["state"][:, 0]
    # The switch follows the keys, step by step (a step's command is in force during it).
    pressed = np.select([(t > 0.2) & (t <= 2.2), (t > 3) & (t <= 5)], [1, -1], 0)
    np.testing.assert_array_equal(cmd, pressed)
    at = {s: theta1[round(s * 100) - 1] for s in (0.2, 2.2, 3.0, 5.0)}
    assert math.degrees(at[2.2] - at[0.2]) > 15  # right press (SW2): clockwise, +θ1
    assert math.degrees(at[5.0] - at[3.0]) < -10  # left press (SW1): back
    assert np.abs(rec["state"][:, 2]).max() < math.radians(1.0)  # balanced all along
    # The coils: the right one carried current during the right press, and w pulled right.
    assert rec["w"][(t > 0.5) & (t <= 2.2)].min() > 0 and rec["w"][(t > 3.3) & (t <= 5)].max() < 0


def test_the_observer_estimates_the_magnets_w():
    session = PlaySession(policies=["hinf"])
    play(session, "right@0.2:2.5", steps=250)
    rec = session.recording()
    late = (rec["time"] > 1.5) & (rec["time"] <= 2.5)
    w, w1, w3 = rec["w"][late], rec["w_hat"][late, 0], rec["w_hat"][late, 1]
    assert w.mean() > 1e-3
    for est in (w1, w3):  # fig. 12: both estimates follow w
        assert abs(est.mean() - w.mean()) < 0.35 * w.mean()


def test_keys_nudge_reset_and_switch_policies(busy_session):
    rec = busy_session.recording()
    steps = {round(t * 100) for t in (0.6, 1.4)}
    nudged = np.flatnonzero(rec["nudge"])
    assert set(nudged) == steps  # the first step of the frame after the key
    torque = busy_session.nudge_torque
    assert rec["nudge"][nudged].tolist() == [torque, -torque]
    assert np.isclose(torque * busy_session.dt, 0.002)
    policy = rec["policy"]
    assert policy[0] == 0 and policy[85] == 1 and policy[185] == 2 and policy[-1] == 0
    resets = np.flatnonzero(rec["reset"])
    assert resets[0] == 0 and 160 in resets  # r at 1.6 s
    fell = np.flatnonzero(rec["terminated"])
    assert len(fell) >= 1 and (fell > 180).all() and (fell < 370).all()  # zero drops it
    assert rec["reset"][fell + 1].all()  # and each fall starts a new episode at once
    assert busy_session.episodes == len(resets) == 2 + len(fell)


def test_switching_policy_restarts_its_memory_from_the_current_observation():
    from baselines.controllers import HInfObserverController

    session = PlaySession(policies=["hinf", "lqr"])
    play(session, "right@0:0.5 2@0.3", steps=60)  # hinf until 0.3 s, then lqr
    obs = session.obs.copy()
    obs[4] = 0  # the switches are off now
    fresh = HInfObserverController.for_env(session.env).predict(obs)[0][0]
    play(session, "1@0.6", steps=61)  # back to hinf: it must not resume its old compensator
    rec = session.recording()
    assert rec["policy"][59] == 1 and rec["policy"][60] == 0
    assert rec["action"][60] == fresh


def test_controls_tap_both_arrows_focus_and_quit():
    session = PlaySession(policies=["hinf"])
    keys = Controls()
    keys.handle(KeyEvent("left"), session)
    keys.handle(KeyEvent("left", False), session)
    assert keys.command == -1  # a tap within a frame still presses for that frame
    keys.end_frame()
    assert keys.command == 0
    keys.handle(KeyEvent("right"), session)
    keys.handle(KeyEvent("left"), session)
    assert keys.command == -1  # the latest held arrow wins
    keys.handle(KeyEvent("left", False), session)
    assert keys.command == 1  # and releasing it leaves the other
    keys.handle(KeyEvent("focus", False), session)
    assert keys.command == 0  # a window that loses the keyboard releases the keys
    keys.handle(KeyEvent("9"), session)
    assert session.active == 0 and "no policy 9" in session.message[1]
    assert not keys.quit
    keys.handle(KeyEvent("q"), session)
    assert keys.quit
    assert play(PlaySession(), "q@0.5", steps=1000).ended == "quit"


@pytest.mark.parametrize("spec", ["jump@1", "left", "left@x", "right@2:1", "space@-1"])
def test_bad_key_scripts_are_refused(spec):
    with pytest.raises(ValueError):
        KeyScript(spec)


# ----------------------------------------------------------------------------- pacing
class StepClock:
    """A clock whose every tick reports ``ms`` of real time."""

    def __init__(self, ms):
        self.ms = ms

    def tick(self, framerate=0):
        return self.ms


def test_steps_follow_the_real_time_that_passed():
    for ms, speed in ((7, 1.0), (20, 1.0), (7, 2.0), (33, 0.5)):
        session = PlaySession(policies=["zero"], env_kwargs={"init_tilt": 0.0})
        frames = 100
        count = {"n": 0}

        def events(t, count=count, frames=frames):
            count["n"] += 1
            return [KeyEvent("q")] if count["n"] > frames else []

        stats = run_loop(session, Controls(), clock=StepClock(ms), speed=speed, events=events)
        # The first frame counts one frame period (1/50 s), then ms per frame.
        expected = (20 + (frames - 1) * ms) * speed / 10
        assert abs(stats.steps - expected) <= 1, (ms, speed, stats.steps)
        assert stats.lagging_frames == 0


class LinesRenderer:
    """Keeps the text lines of each frame instead of drawing them."""

    def __init__(self):
        self.frames, self.samples = [], 0

    def record_batch(self, batch, i, w_hat):
        self.samples += 1

    def render(self, lines):
        self.frames.append([text for text, _ in lines])


def test_it_says_when_it_cannot_keep_up():
    said, screen = [], LinesRenderer()
    session = PlaySession(policies=["hinf"])
    slow = StepClock(250)  # every frame takes 0.25 s: more than the 0.1 s a frame may catch up
    stats = run_loop(
        session, Controls(), clock=slow, max_steps=200, notify=said.append, renderer=screen
    )
    assert stats.lagging_frames > 0 and stats.slowest < 0.5
    assert len(said) == 1 and "cannot keep up with real time (×0.44 of ×1)" in said[0]
    assert "--speed" in said[0]
    assert "cannot keep up: ×0.40" in screen.frames[-2]  # 0.1 s simulated a 0.25 s frame
    assert "real time ×1" in screen.frames[0]  # the first frame was on time
    # Every step is recorded for the traces: 2 steps in the first frame, then 10 a frame.
    assert screen.samples == 201 and len(screen.frames) == 21
    assert session.steps == 200  # still running, at 10 steps (0.1 s) a frame
    said.clear()
    play(PlaySession(policies=["hinf"]), steps=200, notify=said.append)
    assert said == []


# ----------------------------------------------------------------------- record/replay
@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_replay_reproduces_the_recorded_states_exactly(busy_session, tmp_path, suffix):
    path = busy_session.recording().save(tmp_path / f"s{suffix}")
    rec = Recording.load(path)
    original = busy_session.recording()
    for name in original.arrays:
        np.testing.assert_array_equal(rec[name], original[name], err_msg=name)
    session, source, stats = replay(rec)
    assert stats.ended == "replay" and source.mismatch is None and source.k == 400
    again = session.recording()
    for name in original.arrays:
        np.testing.assert_array_equal(again[name], original[name], err_msg=name)
    assert rec.meta["policies"] == ["hinf", "lqr", "zero"] and rec.meta["seed"] == 3


def test_replay_notices_a_record_that_the_plant_does_not_reproduce(busy_session, tmp_path):
    rec = busy_session.recording()
    rec.arrays["state"][123, 0] += 1e-9
    path = rec.save(tmp_path / "tampered.npz")
    _, source, _ = replay(Recording.load(path))
    assert source.mismatch == 123
    assert main(["play", "--replay", str(path), "--headless"]) == 1


def test_cli_records_and_replays_headless(tmp_path, capsys):
    path = tmp_path / "s.csv"
    argv = ["play", "--headless", "--duration", "1", "--policy", "lqr"]
    assert main([*argv, "--keys", "right@0.1:0.9", "--record", str(path)]) == 0
    out = capsys.readouterr().out
    assert "recorded 100 steps (1 episodes)" in out
    rec = Recording.load(path)
    assert rec.meta["env_kwargs"] == {"commands": "manual"} and rec.meta["env_id"] == "FurutaNav-v0"
    assert rec["command"].max() == 1 and rec["state"][-1, 0] > 0
    assert main(["play", "--replay", str(path), "--headless"]) == 0
    assert "replayed 100 steps: identical to the recording" in capsys.readouterr().out


# ------------------------------------------------------------------------------ window
def test_the_window_runs_in_real_time_from_posted_pygame_events(tmp_path, capsys):
    """The live path: a (dummy) window, keys through pygame's event queue, pygame's Clock."""
    path = tmp_path / "live.npz"
    start = time.perf_counter()
    argv = ["play", "--keys", "right@0.1:0.7 space@0.75", "--duration", "1", "--speed", "4"]
    assert main([*argv, "--record", str(path)]) == 0
    wall = time.perf_counter() - start
    assert wall >= 0.2  # paced: 1 simulated second at 4x real time takes 0.25 s
    rec = Recording.load(path)
    t, pressed = rec["time"], np.flatnonzero(rec["command"])
    assert len(rec) == 100 and set(rec["command"][pressed]) == {1}
    # One press, at frame granularity (8 steps a frame at 4x, more if a frame was late,
    # as on a loaded machine: the bounds only ask that it lies within the key's hold).
    assert np.array_equal(pressed, np.arange(pressed[0], pressed[-1] + 1))
    assert 0.1 < t[pressed[0]] < 0.7 <= t[pressed[-1]] <= 1.0
    assert rec["state"][pressed[-1], 0] > rec["state"][pressed[0], 0]  # turned the pressed way
    nudged = np.flatnonzero(rec["nudge"])
    assert len(nudged) == 1 and t[nudged[0]] > 0.75


def test_session_screenshot_shows_the_coil_and_the_pendulum_where_the_state_says(tmp_path):
    import pygame

    from furuta_gym.render import COIL_OFF, COIL_ON, PENDULUM, Geometry

    png, npz = tmp_path / "frame.png", tmp_path / "s.npz"
    argv = ["play", "--headless", "--duration", "1.6", "--keys", "right@0.2:1.6 space@1.5"]
    assert main([*argv, "--screenshot", str(png), "--record", str(npz)]) == 0
    frame = np.transpose(pygame.surfarray.array3d(pygame.image.load(str(png))), (1, 0, 2))
    assert frame.shape == (400, 640, 3)
    theta1, _, theta2, _ = Recording.load(npz)["state"][-1]
    g = Geometry()

    def at(xy):
        return frame[round(xy[1]), round(xy[0])].astype(int)

    assert np.abs(at(g.coil_center(1)) - COIL_ON).max() < 30  # right coil lit
    assert np.abs(at(g.coil_center(-1)) - COIL_OFF).max() < 5  # left one off
    assert math.degrees(theta1) > 10
    assert tuple(at(g.arm_tip(theta1))) == PENDULUM  # the pendulum's foot at θ1...
    assert tuple(at(g.arm_tip(0.0))) != PENDULUM  # ...not where it started
    assert 0.3 < abs(math.degrees(theta2)) < 5
    assert tuple(at((g.gauge_x(theta2), g.gauge_y))) == PENDULUM  # the magnified θ2
    assert tuple(at((g.gauge_x(-theta2), g.gauge_y))) != PENDULUM
    px, py = g.pivot
    x, y = g.pendulum_tip(theta2)
    assert tuple(at((px + 0.6 * (x - px), py + 0.6 * (y - py)))) == PENDULUM  # the rod


# --------------------------------------------------------------------------- bad input
def test_without_pygame_a_one_line_message_says_how_to_install_it(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "pygame", None)  # import pygame -> ImportError
    assert main(["play", "--duration", "1"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and 'pip install "furuta-gym[render]"' in err
    assert "Traceback" not in err


@pytest.mark.parametrize(
    "argv",
    [
        ["play", "--policy", "nonexistent"],
        ["play", "--policy", "hinf"] + ["--policy", "lqr"] * 9,
        ["play", "--speed", "0"],
        ["play", "--speed", "nan"],
        ["play", "--duration", "-1"],
        ["play", "--headless", "--duration", "1e12"],
        ["play", "--headless", "--duration", "3600.5"],
        ["play", "--nudge", "-1"],
        ["play", "--headless"],
        ["play", "--record", "session.txt"],
        ["play", "--screenshot", "frame.jpg"],
        ["play", "--keys", "jump@1"],
        ["play", "--env", "CartPole-v1"],
        ["play", "--env-kwargs", "commands=pulses"],
        ["play", "--env-kwargs", "render_mode=human"],
        ["play", "--env-kwargs", "speed=2"],
        ["play", "--replay", "x.npz", "--policy", "lqr"],
        ["play", "--replay", "does-not-exist.npz"],
    ],
)
def test_bad_arguments_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "error" in err and "Traceback" not in err


def _npz(path, busy_session, **changes):
    rec = busy_session.recording()
    arrays = {"meta": np.array(rec._meta_json()), **rec.arrays}
    arrays.update(changes)
    arrays = {k: v for k, v in arrays.items() if v is not None}
    np.savez(path, **arrays)


def _meta(busy_session, **changes):
    meta = json.loads(busy_session.recording()._meta_json())
    meta.update(changes)
    return np.array(json.dumps(meta))


@pytest.mark.parametrize(
    ("make", "reason"),
    [
        (lambda p, s: p.write_bytes(b""), "not a furuta play record"),
        (lambda p, s: p.write_bytes(b"\x00garbage" * 50), "not a furuta play record"),
        (lambda p, s: p.write_bytes(s.recording().save(p).read_bytes()[:300]), "damaged"),
        (lambda p, s: _npz(p, s, state=None), "missing state"),
        (lambda p, s: _npz(p, s, meta=np.array("{nope")), "not valid JSON"),
        (lambda p, s: _npz(p, s, meta=_meta(s, version=99)), "version 99"),
        (lambda p, s: _npz(p, s, meta=_meta(s, seed="x")), "seed"),
        (lambda p, s: _npz(p, s, meta=_meta(s, env_kwargs="os.system('x')")), "env_kwargs"),
        (
            lambda p, s: _npz(p, s, meta=_meta(s, policies=["bogus", "lqr", "zero"])),
            "cannot set up",
        ),
        (lambda p, s: _npz(p, s, policy=np.full(400, 7, np.int8)), "policy indices"),
        (lambda p, s: _npz(p, s, command=np.full(400, 2, np.int8)), "command"),
        (lambda p, s: _npz(p, s, time=np.zeros(3)), "shape"),
        (lambda p, s: _npz(p, s, w=np.full(400, np.nan)), "non-finite"),
        (lambda p, s: _npz(p, s, reset=np.zeros(400, bool)), "first step"),
        (lambda p, s: _npz(p, s, action=np.array(["a"] * 400)), "not numeric"),
    ],
)
def test_a_corrupt_npz_record_is_a_clear_error(make, reason, busy_session, tmp_path, capsys):
    path = tmp_path / "bad.npz"
    make(path, busy_session)
    with pytest.raises(SystemExit) as exc:
        main(["play", "--replay", str(path), "--headless"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert reason in err and str(path) in err and "Traceback" not in err


@pytest.mark.parametrize(
    ("edit", "reason"),
    [
        (lambda lines: [lines[0], "a,b,c", *lines[2:]], "line 2: expected the header"),
        (lambda lines: [*lines[:5], lines[5] + ",1", *lines[6:]], "line 6: 16 fields"),
        (lambda lines: [*lines[:5], lines[5].replace(",", ",x", 1), *lines[6:]], "line 6: a field"),
        (lambda lines: [lines[0][:40], *lines[1:]], "not valid JSON"),
    ],
)
def test_a_corrupt_csv_record_is_a_clear_error(edit, reason, busy_session, tmp_path):
    path = tmp_path / "bad.csv"
    lines = busy_session.recording().to_csv().splitlines()
    path.write_text("\n".join(edit(lines)) + "\n")
    with pytest.raises(RecordError, match=reason):
        Recording.load(path)


def test_a_record_is_written_atomically(busy_session, tmp_path, monkeypatch):
    path = tmp_path / "s.npz"
    busy_session.recording().save(path)
    before = path.read_bytes()

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez_compressed", boom)
    with pytest.raises(OSError):
        busy_session.recording().save(path)
    assert path.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["s.npz"]
    assert zipfile.is_zipfile(path)


def test_without_a_display_a_one_line_message_points_to_headless(monkeypatch, capsys):
    for name in ("SDL_VIDEODRIVER", "DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    assert main(["play", "--duration", "1"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "needs a display" in err and "--headless" in err


def test_sigterm_during_play_still_saves_the_recording(tmp_path, capsys, monkeypatch):
    import os
    import signal

    from experiments.play.window import PlaySession

    step = PlaySession.step
    calls = {"n": 0}

    def step_then_sigterm(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 50:
            os.kill(os.getpid(), signal.SIGTERM)
        return step(self, *args, **kwargs)

    monkeypatch.setattr(PlaySession, "step", step_then_sigterm)
    path = tmp_path / "cut.npz"
    argv = ["play", "--headless", "--duration", "20", "--policy", "lqr", "--record", str(path)]
    assert main(argv) == 143
    assert "recorded" in capsys.readouterr().out
    assert len(Recording.load(path)) == 49  # the steps completed before the signal


# ------------------------------------------------------------------ swing-up (issue 16)
def test_play_swingup_headless_defaults_to_the_swingup_policy(tmp_path, capsys):
    path = tmp_path / "s.npz"
    argv = ["play", "--headless", "--env", "FurutaSwingUp-v0", "--duration", "4"]
    assert main([*argv, "--record", str(path)]) == 0
    assert "policies 1 swingup" in capsys.readouterr().out
    state = Recording.load(path)["state"]
    assert abs(math.cos(state[0, 2]) + 1) < 0.01  # it started hanging ...
    assert math.cos(state[-1, 2]) > math.cos(math.radians(2))  # ... and is up after 4 s


def test_a_session_ends_at_its_limit_and_duration_cannot_ask_for_more(monkeypatch, capsys):
    import experiments.play.window

    monkeypatch.setattr(experiments.play.window, "MAX_SESSION_SECONDS", 0.5)
    said = []
    session = PlaySession(policies=["hinf"])
    stats = run_loop(session, Controls(), clock=FixedClock(), notify=said.append)
    assert stats.ended == "limit" and session.steps == 50 and len(session.rows) == 50
    assert said == ["furuta play: the session reached its limit of 0.5 s (simulated); stopping"]
    monkeypatch.undo()
    with pytest.raises(SystemExit) as exc:
        main(["play", "--headless", "--duration", "1e12"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--duration must be in (0, 3600] s, got 1e+12" in err
    assert len(err.strip().splitlines()) == 1
