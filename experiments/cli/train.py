"""Train a Stable-Baselines3 agent on a Furuta environment.

The hyperparameters come from agents/hyperparams/<algo>.yml (rl-baselines3-zoo's
format, keyed by env id), or from --hyperparams FILE. Training runs the envs in
the compiled batch, shows a progress bar, logs to TensorBoard (DIR/tb),
evaluates every --eval-freq steps with the project's metrics (DIR/evaluations.json,
the best model in DIR/best) and checkpoints every --checkpoint-freq steps.
Ctrl-C or SIGTERM (timeout, Slurm, docker stop) saves a checkpoint and exits
(status 130 or 143); a checkpoint also comes every --checkpoint-minutes of
wall time. --resume DIR continues from the newest checkpoint. A training whose
weights become non-finite (a diverging loss) stops with one message, keeping
the last good checkpoint (status 1).

The run directory (default runs/<algo>-<env>-seed<seed>) holds policy.json and
policy.pt (the safe format every evaluation reads), model.zip and
vecnormalize.pkl (pickles, read only by --resume) and metadata.json; score it
with `furuta rollout --policy DIR`.

Examples:
  furuta train --algo ppo
  furuta train --algo sac --env FurutaNav-v0 --timesteps 300000 --seed 1
  furuta train --algo ppo --residual hinf --env-kwargs angle_noise_std=1e-3
  furuta train --resume runs/ppo-FurutaHold-v0-seed0
"""

from __future__ import annotations

import argparse
import math

from agents.bases import RESIDUALS
from agents.hyperparams import ALGOS  # rl_zoo3's names: ppo_lstm is RecurrentPPO
from experiments.cli.common import add_env_arguments, integer_at_least, parse_env_kwargs

HELP = "train an SB3 agent (PPO, SAC, TD3, A2C, DDPG, TQC, CrossQ, RecurrentPPO) on a Furuta env"


def _minutes(text: str) -> float:
    """argparse type: a finite number of minutes >= 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of minutes, got {text!r}") from None
    if not math.isfinite(value) or value < 0:
        raise argparse.ArgumentTypeError(f"must be finite and >= 0, got {text}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``furuta train`` to ``parser``."""
    parser.add_argument(
        "--algo",
        choices=tuple(ALGOS),
        help="algorithm (required unless --resume); tqc, crossq and ppo_lstm (RecurrentPPO) "
        "are sb3-contrib's",
    )
    add_env_arguments(parser, default_env="FurutaHold-v0")
    parser.add_argument(
        "--timesteps",
        type=integer_at_least(1),
        metavar="N",
        help="training budget in env steps (default: n_timesteps of the hyperparameter file)",
    )
    parser.add_argument(
        "--seed", type=integer_at_least(0), default=0, help="training seed (default 0)"
    )
    parser.add_argument(
        "--n-envs",
        type=integer_at_least(1),
        metavar="K",
        help="parallel envs (default: from the file)",
    )
    parser.add_argument(
        "--hyperparams",
        metavar="FILE",
        help="hyperparameter file in rl-baselines3-zoo format "
        "(default agents/hyperparams/<algo>.yml)",
    )
    parser.add_argument(
        "--override",
        nargs="*",
        metavar="KEY=VALUE",
        default=[],
        help="hyperparameters replacing the file's, e.g. learning_rate=lin_1e-3 n_epochs=5",
    )
    parser.add_argument(
        "--residual",
        choices=tuple(RESIDUALS),  # agents.bases: no SB3 import for --help
        help="learn a residual added to this controller's action: hinf (the paper's H∞ "
        "observer controller, 16), lqr, lqg or lqg-track (their Kalman filter fed the "
        "torque applied); on FurutaSwingUp-v0, swingup (energy pumping "
        "with its hinf-pole catch) or swingup-v1 (the earlier swing-up, with its LQR catch: the "
        "shipped ppo-residual-swingup's base)",
    )
    parser.add_argument(
        "--out", metavar="DIR", help="run directory (default runs/<algo>-<env>-seed<seed>)"
    )
    parser.add_argument("--resume", metavar="DIR", help="continue an interrupted run")
    parser.add_argument(
        "--overwrite", action="store_true", help="replace a run already in the directory"
    )
    parser.add_argument(
        "--eval-freq",
        type=integer_at_least(0),
        metavar="N",
        help="env steps between evaluations (default: a tenth of the budget; 0: none)",
    )
    parser.add_argument(
        "--eval-episodes",
        type=integer_at_least(1),
        default=5,
        metavar="N",
        help="episodes per evaluation (default 5)",
    )
    parser.add_argument(
        "--checkpoint-freq",
        type=integer_at_least(0),
        metavar="N",
        help="env steps between checkpoints (default: a fifth of the budget; 0: at the end only)",
    )
    parser.add_argument(
        "--checkpoint-minutes",
        type=_minutes,
        default=5.0,
        metavar="M",
        help="also checkpoint every M minutes of wall time, between rollouts (default 5; 0: never)",
    )
    parser.add_argument(
        "--vec-env",
        choices=("native", "dummy"),
        default="native",
        help="the compiled batched VecEnv (default) or SB3's DummyVecEnv of single envs",
    )
    parser.add_argument(
        "--threads",
        type=integer_at_least(1),
        default=1,
        help="torch threads (default 1: fastest for MLPs)",
    )
    parser.add_argument("--no-progress-bar", action="store_true", help="hide the progress bar")
    parser.add_argument(
        "--no-tensorboard", action="store_true", help="do not write TensorBoard logs"
    )
    parser.add_argument("--verbose", action="store_true", help="print SB3's training logs")


def _config(args: argparse.Namespace):
    import dataclasses

    from agents import ConfigError, TrainConfig, saved_config
    from experiments.errors import UsageError

    overrides = parse_env_kwargs(args.override, "--override") if args.override else {}
    if args.resume:
        try:
            saved = saved_config(args.resume)
        except ConfigError as exc:
            raise UsageError(str(exc)) from None
        if args.algo is not None and args.algo != saved.algo:
            raise UsageError(f"--resume {args.resume} trains {saved.algo}, not {args.algo}")
        return dataclasses.replace(
            saved,
            resume=args.resume,
            timesteps=args.timesteps,
            progress_bar=not args.no_progress_bar,
            verbose=int(args.verbose),
            torch_threads=args.threads,
            checkpoint_seconds=60.0 * args.checkpoint_minutes,
        )
    if args.algo is None:
        raise UsageError("--algo is required (or --resume DIR)")
    return TrainConfig(
        algo=args.algo,
        env_id=args.env,
        timesteps=args.timesteps,
        seed=args.seed,
        n_envs=args.n_envs,
        env_kwargs=parse_env_kwargs(args.env_kwargs),
        hyperparams=args.hyperparams,
        overrides=overrides,
        residual=args.residual,
        out=args.out,
        overwrite=args.overwrite,
        progress_bar=not args.no_progress_bar,
        eval_freq=args.eval_freq,
        n_eval_episodes=args.eval_episodes,
        checkpoint_freq=args.checkpoint_freq,
        checkpoint_seconds=60.0 * args.checkpoint_minutes,
        tensorboard=not args.no_tensorboard,
        vec_env=args.vec_env,
        torch_threads=args.threads,
        verbose=int(args.verbose),
    )


def run(args: argparse.Namespace) -> int:
    """Run ``furuta train`` with the parsed ``args``; return the exit status."""
    import sys

    from agents import ConfigError, TrainingDiverged, TrainingInterrupted, load_policy, train
    from experiments.errors import UsageError

    config = _config(args)
    try:
        run_dir = train(config)
    except ConfigError as exc:
        raise UsageError(str(exc)) from None
    except TrainingInterrupted as exc:
        print(
            f"\ninterrupted after {exc.timesteps_done} steps; "
            f"checkpoint saved in {exc.checkpoint}\n"
            f"continue with: furuta train --resume {exc.run_dir}"
        )
        return 143 if exc.terminated else 130
    except TrainingDiverged as exc:
        print(f"furuta train: error: {exc}", file=sys.stderr)
        return 1
    meta = load_policy(run_dir).metadata
    print(
        f"trained {meta['algorithm']} on {meta['env_id']} for {meta['timesteps_done']} steps "
        f"in {meta['wall_time_s']:.0f} s ({meta['steps_per_s']:.0f} steps/s): {run_dir}"
    )
    last = meta.get("evaluation")
    if last:
        print(
            f"last evaluation ({last['episodes']:.0f} episodes): {last['falls']:.0f} falls, "
            f"RMS θ2 {last['rms_theta2']:.3f}°, mean return {last['return']:.1f}"
        )
    print(f"roll it out with: furuta rollout --env {meta['env_id']} --policy {run_dir}")
    return 0
