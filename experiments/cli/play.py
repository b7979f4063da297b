"""Press the coils yourself and watch a controller navigate the disk, live.

Opens a window (pygame, the ``render`` extra that ``make run`` installs) with
the disk and the pendulum between its coils, the traces of θ1, θ2 and the
torque, and the disturbance observer's ŵ1, ŵ3 against the magnets' true w.
The simulation runs in real time at the env's control rate (``--speed``
scales it) and says so when it cannot keep up.

Keys:
  left / right arrow   SW1 / SW2, the coils, while held
  space, shift+space   nudge the pendulum (an impulse toward +θ2, -θ2)
  r                    reset
  1 ... 9              switch between the loaded policies (--policy, in order)
  q, Escape            quit

--record FILE.npz (or .csv) saves the session's inputs and states step by
step; --replay FILE plays them again, re-simulated, and checks that the
states come out the same. --keys scripts key presses at simulated times,
and --headless runs without a window as fast as it can (with --duration or
--replay), e.g. to make a screenshot:

  furuta play --policy hinf --policy lqr
  furuta play --record session.npz
  furuta play --replay session.npz
  furuta play --headless --duration 6 --keys "right@1:3 left@4:5" --screenshot play.png
"""

from __future__ import annotations

import argparse
import math
import os
import sys

from experiments.cli.common import add_env_arguments, parse_env_kwargs

HELP = "press the coils yourself and watch a controller navigate the disk, live"

INSTALL = 'furuta play needs pygame: pip install "furuta-gym[render]" (or pip install pygame)'
MAX_SPEED = 20.0
NO_DISPLAY = (
    "furuta play needs a display (no DISPLAY or WAYLAND_DISPLAY is set); without one, run "
    'it with --headless --duration S, e.g. --headless --duration 10 --keys "right@1:3" '
    "--screenshot frame.png"
)
#: frames per second of the window (at most; the env's render_fps if lower)
WINDOW_FPS = 50.0


def has_display() -> bool:
    """Whether a window can be shown: a display on Linux/BSD, or SDL_VIDEODRIVER chosen.

    Without a display SDL falls back to an off-screen driver and the window would
    be invisible. Setting SDL_VIDEODRIVER (e.g. ``dummy``) says the user knows.
    """
    if os.environ.get("SDL_VIDEODRIVER"):
        return True
    if sys.platform.startswith(("linux", "freebsd", "openbsd", "netbsd")):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``furuta play`` to ``parser``."""
    from experiments.play.window import NUDGE_IMPULSE
    from experiments.run.policies import BASELINES

    add_env_arguments(parser, from_run=True)  # None when not given (--replay needs to know)
    parser.add_argument(
        "--policy",
        action="append",
        metavar="NAME",
        help=f"a baseline ({', '.join(BASELINES)}) or a trained run's directory; give up to 9, "
        "keys 1-9 switch between them (default hinf; swingup on FurutaSwingUp-v0)",
    )
    parser.add_argument("--seed", type=int, default=None, help="seed of the first reset (0)")
    parser.add_argument(
        "--speed", type=float, default=1.0, help="simulated seconds per real second (default 1)"
    )
    parser.add_argument(
        "--nudge",
        type=float,
        default=None,
        metavar="N·m·s",
        help=f"impulse of a nudge on the pendulum (default {NUDGE_IMPULSE})",
    )
    parser.add_argument("--record", metavar="FILE", help="save the session (.npz or .csv)")
    parser.add_argument("--replay", metavar="FILE", help="replay a recorded session")
    parser.add_argument(
        "--keys", metavar="SCRIPT", help='scripted keys, e.g. "right@1:3 space@4 2@5 q@8"'
    )
    parser.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="stop after S simulated seconds (at most 3600; a session ends there anyway)",
    )
    parser.add_argument(
        "--headless",
        action="store_true",
        help="no window, no real-time pacing (with --duration or --replay)",
    )
    parser.add_argument("--screenshot", metavar="FILE.png", help="save the last frame as a PNG")


def _check(args: argparse.Namespace) -> None:
    """Usage errors that argparse cannot see (exit 2)."""
    from experiments.errors import UsageError

    if not (math.isfinite(args.speed) and 0 < args.speed <= MAX_SPEED):
        raise UsageError(f"--speed must be in (0, {MAX_SPEED:g}], got {args.speed}")
    from experiments.play.window import MAX_SESSION_SECONDS

    if args.duration is not None and not (
        math.isfinite(args.duration) and 0 < args.duration <= MAX_SESSION_SECONDS
    ):
        raise UsageError(
            f"--duration must be in (0, {MAX_SESSION_SECONDS:g}] s, got {args.duration:g}"
        )
    if args.nudge is not None and not (math.isfinite(args.nudge) and args.nudge >= 0):
        raise UsageError(f"--nudge must be >= 0 N·m·s, got {args.nudge}")
    if args.record and not args.record.lower().endswith((".npz", ".csv")):
        raise UsageError(f"--record must name a .npz or .csv file, got {args.record!r}")
    if args.screenshot and not args.screenshot.lower().endswith(".png"):
        raise UsageError(f"--screenshot must name a .png file, got {args.screenshot!r}")
    if args.headless and args.duration is None and args.replay is None:
        raise UsageError("--headless needs --duration or --replay (nothing would end it)")
    if args.replay:
        given = [
            flag
            for flag, value in (
                ("--policy", args.policy),
                ("--env", args.env),
                ("--env-kwargs", args.env_kwargs),
                ("--seed", args.seed),
                ("--nudge", args.nudge),
                ("--record", args.record),
                ("--keys", args.keys),
            )
            if value
        ]
        if given:
            raise UsageError(f"--replay takes the session from its file; drop {', '.join(given)}")


def run(args: argparse.Namespace) -> int:
    """Run ``furuta play`` with the parsed ``args``; return the exit status."""
    from experiments.cli.common import check_out_file

    check_out_file(args.record, "--record")  # a FIFO, device or symlink: refused, before the work

    from experiments.errors import UsageError
    from experiments.play.window import (
        NUDGE_IMPULSE,
        Controls,
        InputSource,
        KeyScript,
        PlaySession,
        RecordError,
        Recording,
        ReplayInput,
    )
    from experiments.run.policies import default_env

    _check(args)
    script = None
    if args.keys:
        try:
            script = KeyScript(args.keys)
        except ValueError as exc:
            raise UsageError(f"--keys: {exc}") from None
    if args.replay:
        try:
            rec = Recording.load(args.replay)
            if not len(rec):
                raise RecordError(f"{args.replay}: the record holds no steps: nothing to replay")
            session = PlaySession.for_recording(rec, args.replay)
        except RecordError as exc:
            raise UsageError(str(exc)) from None
        source: InputSource = ReplayInput(rec, args.replay)
    else:
        if args.env is None:
            args.env, why = default_env(args.policy or [])
            if why:
                print(f"furuta play: env {args.env}: {why} (--env to choose another)")
        try:
            session = PlaySession(
                args.env,
                parse_env_kwargs(args.env_kwargs),
                args.policy or ["swingup" if args.env == "FurutaSwingUp-v0" else "hinf"],
                seed=0 if args.seed is None else args.seed,
                nudge_impulse=NUDGE_IMPULSE if args.nudge is None else args.nudge,
            )
        except ValueError as exc:
            raise UsageError(str(exc)) from None
        source = Controls()

    needs_pygame = not args.headless or args.screenshot
    if needs_pygame:
        try:
            import pygame  # noqa: F401
        except ImportError:
            print(INSTALL, file=sys.stderr)
            return 1
    if not args.headless and not has_display():
        print(NO_DISPLAY, file=sys.stderr)
        return 1

    if not args.replay:
        names = ", ".join(f"{k + 1} {n}" for k, n in enumerate(session.policy_names))
        print(f"furuta play: {session.meta['env_id']}, policies {names}")
    try:
        stats = _play(args, session, source, script)
    finally:  # also after Ctrl-C or SIGTERM (furuta's main turns it into an interrupt)
        if args.record:
            from furuta_gym.runinfo import deferred_interrupts

            with deferred_interrupts():
                path = session.recording().save(args.record)
            print(f"recorded {session.steps} steps ({session.episodes} episodes) to {path}")
    print(
        f"{session.steps} steps, {session.time:.2f} s simulated"
        + (f", {stats.lagging_frames} frames behind real time" if stats.lagging_frames else "")
    )
    if isinstance(source, ReplayInput):
        if source.mismatch is not None:
            print(
                f"furuta play: the replay differs from the recording from step {source.mismatch} "
                f"(largest state difference {source.max_error:.3g})",
                file=sys.stderr,
            )
            return 1
        if source.k == len(source.rec):
            print(f"replayed {source.k} steps: identical to the recording")
    return 0


def _play(args: argparse.Namespace, session, source, script):
    """Set up the window (or not), run the loop, save the screenshot."""
    from experiments.play.window import Clock, FixedClock, run_loop, to_pygame, translate

    fps = min(WINDOW_FPS, float(session.env.metadata.get("render_fps", WINDOW_FPS)))
    max_steps = None if args.duration is None else round(args.duration / session.dt)
    renderer = None
    if args.headless:
        if args.screenshot:
            from furuta_gym.render import FurutaRenderer

            renderer = FurutaRenderer("rgb_array", fps=fps)
        clock: Clock = FixedClock()

        def events(t: float):
            return script.due(t) if script is not None else ()

    else:
        import pygame

        from furuta_gym.render import FurutaRenderer

        renderer = FurutaRenderer("human", fps=fps, pace=False, caption="furuta play")
        renderer.open()
        clock = pygame.time.Clock()

        def events(t: float):
            if script is not None:  # scripted keys go through the real event queue
                for event in script.due(t):
                    pygame.event.post(to_pygame(event, pygame))
            return [k for e in pygame.event.get() if (k := translate(e, pygame)) is not None]

    try:
        stats = run_loop(
            session,
            source,
            clock=clock,
            events=events,
            renderer=renderer,
            fps=fps,
            speed=args.speed,
            max_steps=max_steps,
            draw_every_frame=not args.headless,
        )
        if args.screenshot and renderer is not None:
            print(f"wrote {renderer.save_png(args.screenshot)}")
    finally:
        if renderer is not None:
            renderer.close()
    return stats
