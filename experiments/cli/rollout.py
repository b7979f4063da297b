"""Run one episode with a policy and print what happened.

Prints the state once a second (true angles in degrees, the command, the
operator's target, the torque and the magnets' equivalent tilt w), then the
episode's metrics (furuta_gym.metrics). ``--plot FILE`` also draws the
time series.

Example: furuta rollout --policy hinf --env FurutaNav-v0 --env-kwargs commands=pulses
"""

from __future__ import annotations

import argparse
import math

from experiments.cli.common import (
    add_env_arguments,
    make_env,
    non_negative_int,
    parse_env_kwargs,
)

HELP = "run one episode with a policy and print what happened"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``furuta rollout`` to ``parser``."""
    from experiments.run.policies import BASELINES

    add_env_arguments(parser, from_run=True)
    parser.add_argument(
        "--policy",
        default="hinf",
        help=f"a baseline ({', '.join(BASELINES)}) or a trained run's directory (default hinf)",
    )
    parser.add_argument(
        "--seed", type=non_negative_int, default=0, help="episode seed, >= 0 (default 0)"
    )
    parser.add_argument(
        "--steps", type=int, default=None, help="steps to run (default: the env's time limit)"
    )
    parser.add_argument("--plot", metavar="FILE.png", help="also save the time series as a PNG")


def run(args: argparse.Namespace) -> int:
    """Run ``furuta rollout`` with the parsed ``args``; return the exit status."""
    from experiments.cli.common import check_out_file

    check_out_file(args.plot, "--plot")  # a FIFO, device or symlink: refused, before the work

    import numpy as np

    from experiments.errors import UsageError
    from experiments.run.policies import default_env, make_policy
    from furuta_gym.metrics import METRICS, TraceRecorder, episode_metrics

    if args.steps is not None and args.steps < 1:
        raise UsageError(f"--steps must be positive, got {args.steps}")
    if args.env is None:
        args.env, why = default_env([args.policy])
        if why:
            print(f"env {args.env}: {why} (--env to choose another)")
    env = make_env(args.env, parse_env_kwargs(args.env_kwargs))
    try:
        policy = make_policy(args.policy, env)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    steps = args.steps or env.spec.max_episode_steps
    recorder = TraceRecorder.for_env(env, horizon=steps)
    obs, info = env.reset(seed=args.seed)
    recorder.begin(info)
    policy.reset()
    per_second = round(env.unwrapped.config.control_hz)
    commands = env.unwrapped.config.commands
    print(f"{args.env} with {commands!r} commands, policy {args.policy}, seed {args.seed}")
    print(
        f"{'t s':>6} {'θ1 °':>8} {'θ2 °':>7} {'cmd':>4} {'target °':>9} {'T1 N·m':>8} {'w mrad':>7}"
    )
    terminated = False
    for k in range(steps):
        action, _ = policy.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        recorder.record(info)
        if k % per_second == per_second - 1 or terminated:
            th1, _, th2, _ = np.degrees(info["state"])
            target = "-" if info["target"] is None else f"{math.degrees(info['target']):9.1f}"
            print(
                f"{info['time']:6.2f} {th1:8.2f} {th2:7.3f} {info['command']:+4.0f} {target:>9} "
                f"{info['torque']:8.4f} {1e3 * info['w']:7.2f}"
            )
        if terminated or truncated:
            break
    trace = recorder.trace(terminated)
    metrics = episode_metrics(trace)
    print("fell" if terminated else f"held for {len(trace) / per_second:.1f} s")
    for name, value in metrics.items():
        unit, text = METRICS[name]
        print(f"  {name:15s} {value:10.4g} {unit:4s} {text}")
    if args.plot:
        from experiments.report.plots import plot_trace

        path = plot_trace({args.policy: trace}, args.plot, title=f"{args.env}, seed {args.seed}")
        print(f"wrote {path}")
    return 0
