"""Search hyperparameters with Optuna; write the best as a file `furuta train` reads.

Each trial samples hyperparameters (rl_zoo3's search spaces, agents.tune.SAMPLERS),
lays them over the entry of agents/hyperparams/<algo>.yml (or --hyperparams), trains
--timesteps steps with the trial seed --seed, and is scored --evaluations times on the
validation episodes; Optuna's median pruner stops trials that fall behind. The
validation episodes are the env's main scenarios (hold; or pulses and operator;
on FurutaSwingUp-v0 the swingup scenario) with their own seeds (500000 onwards;
swing-up: 700000), disjoint from the training seeds, from training's periodic
evaluation and from every `furuta evaluate` scenario of the task: that is checked
before any trial.

The score (maximized) is the scoring protocol's (furuta_gym.metrics.protocol_score: falls
first, then episodes not navigated (protocol v3; on FurutaHold-v0 not held), then tracking
and steady θ2) as one number: -((n + 1)·falls + not_navigated + cost) over the n validation
episodes, where the cost in
[0, 1] is the mean per-episode cost: for a survivor the mean of x/(x + x_ref) over steady RMS θ2
(x_ref 0.1°), RMS tracking (18°, with a target) and RMS torque (0.004 N·m), about the
H∞ baseline's values (a cost near 0.5 is its level); for a fall 0.5 + 0.5·RMS θ2/θ2_lim
(the steps after the fall counted at θ2_lim), so among policies that fall as often the
one that falls later scores better. On FurutaSwingUp-v0 the swing-up protocol's
(furuta_gym.metrics.swingup_score): -((n + 1)·not_swung_up + falls + cost), the cost
half the mean of x/(x + x_ref) over the time to upright (2.8 s) and the work (1.9 J),
about the swingup baseline's, for an episode swung up, else 0.5 + 0.5·(1 - uptime).

The study lives in an Optuna storage: a journal file (default
runs/tune/<study>.journal) or an RDB URL (e.g. sqlite:///tune.db). A killed tune
continues with --resume; more workers join with the same command and --resume (on
any machine that sees the storage), or start together: --jobs N (N local processes;
--n-jobs is the same) or --ray ADDRESS (one worker per CPU of the Ray cluster, or
--n-jobs of them, each a Ray task; the storage must be an RDB URL or a journal on a
file system every node sees). The study stops at --trials finished trials between
all workers; no trial runs twice. The best hyperparameters go to --out
(default runs/tune/<study>.yml), ready for `furuta train --hyperparams`.

Examples:
  furuta tune --algo ppo --trials 20 --timesteps 30000
  furuta tune --algo ppo --resume                    # after Ctrl-C or a kill
  furuta tune --algo sac --env FurutaNav-v0 --storage sqlite:///sac.db --n-jobs 2
  furuta tune --algo ppo --trials 100 --storage /shared/ppo.journal --ray auto
  furuta train --algo ppo --hyperparams runs/tune/ppo-FurutaHold-v0.yml
"""

from __future__ import annotations

import argparse

from agents.bases import RESIDUALS
from agents.hyperparams import ALGOS
from experiments.cli.common import add_env_arguments, integer_at_least, parse_env_kwargs

HELP = "search hyperparameters with Optuna (pruning, resumable shared storage)"

#: validation episodes per main scenario (hold; pulses, operator)
DEFAULT_EPISODES = {"hold": 10, "pulses": 4, "operator": 6, "swingup": 10}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``furuta tune`` to ``parser``."""
    parser.add_argument("--algo", choices=tuple(ALGOS), required=True, help="algorithm to tune")
    add_env_arguments(parser, default_env="FurutaHold-v0")
    parser.add_argument(
        "--trials",
        type=integer_at_least(1),
        default=20,
        metavar="N",
        help="finished (complete or pruned) trials the study stops at, all workers "
        "together (default 20)",
    )
    parser.add_argument(
        "--timesteps",
        type=integer_at_least(1),
        metavar="T",
        help="training steps per trial (default: a fifth of the file's n_timesteps)",
    )
    parser.add_argument(
        "--evaluations",
        type=integer_at_least(1),
        default=4,
        metavar="K",
        help="validation scores per trial, evenly over its budget; the pruner acts on "
        "them (default 4)",
    )
    parser.add_argument(
        "--validation-episodes",
        type=integer_at_least(1),
        metavar="E",
        help="episodes per validation scenario (default: hold 10; pulses 4, operator 6)",
    )
    parser.add_argument(
        "--storage",
        metavar="URL",
        help="a journal file path, or an RDB URL such as sqlite:///tune.db "
        "(default runs/tune/<study>.journal)",
    )
    parser.add_argument(
        "--study-name", metavar="S", help="study name in the storage (default <algo>-<env>)"
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue the study (it must exist, with the same options); also how another "
        "worker joins",
    )
    parser.add_argument(
        "--seed",
        type=integer_at_least(0),
        default=0,
        help="training seed of every trial, and the sampler's seed (default 0)",
    )
    parser.add_argument(
        "--residual",
        choices=tuple(RESIDUALS),  # agents.bases: the list furuta train offers
        help="tune a residual on this base controller (as furuta train --residual): every "
        "trial trains and is validated as the base plus the network",
    )
    parser.add_argument(
        "--out",
        metavar="FILE.yml",
        help="where the best hyperparameters go, in zoo format (default runs/tune/<study>.yml)",
    )
    parser.add_argument(
        "--n-jobs",
        type=integer_at_least(1),
        default=1,
        metavar="K",
        help="workers sharing the study (default 1, or with --ray one per cluster CPU; "
        "each trains on one core); without --ray the same as --jobs K",
    )
    parser.add_argument(
        "--hyperparams",
        metavar="FILE",
        help="the base file whose entry the samples replace parts of "
        "(default agents/hyperparams/<algo>.yml)",
    )
    parser.add_argument(
        "--sampler",
        choices=("tpe", "random"),
        default="tpe",
        help="Optuna's TPE (after --startup-trials random ones) or random search (default tpe)",
    )
    parser.add_argument(
        "--pruner",
        choices=("median", "none"),
        default="median",
        help="stop trials below the median of earlier ones at the same step (default median)",
    )
    parser.add_argument(
        "--startup-trials",
        type=integer_at_least(0),
        default=5,
        metavar="N",
        help="trials before TPE models and the pruner prunes (default 5)",
    )
    parser.add_argument("--no-progress-bar", action="store_true", help="hide the progress bar")
    from experiments.run.executors import add_executor_arguments

    add_executor_arguments(parser)


def validation_sets(env_id: str, episodes: int | None = None) -> list:
    """The validation episodes of ``env_id``: its main scenarios with validation seeds.

    The options are the scenarios' own (:mod:`experiments.protocol.scenarios`); scenario k of the
    env gets seeds ``VALIDATION_SEED + 10000·k`` onwards. FurutaSwingUp-v0's is the
    ``swingup`` scenario, from ``VALIDATION_SEED + 200000`` (the swing-up scenarios use
    500 000 and 600 000 onwards).
    """
    from agents.tune import VALIDATION_SEED, ValidationSet
    from experiments.protocol.scenarios import MAIN, SWINGUP

    if env_id == SWINGUP.env_id:
        n = episodes or DEFAULT_EPISODES["swingup"]
        return [
            ValidationSet(
                "swingup-validation", env_id, dict(SWINGUP.options), n, VALIDATION_SEED + 200_000
            )
        ]
    out = []
    for k, s in enumerate(x for x in MAIN if x.env_id == env_id):
        out.append(
            ValidationSet(
                name=f"{s.name}-validation",
                env_id=s.env_id,
                options=dict(s.options),
                episodes=episodes or DEFAULT_EPISODES.get(s.name, 5),
                seed=VALIDATION_SEED + 10_000 * k,
            )
        )
    return out


def evaluation_seeds(env_id: str | None = None) -> list[range]:
    """The seeds of every evaluation scenario of ``env_id``'s task (what validation must not
    use): the swing-up scenarios for FurutaSwingUp-v0, the holding and navigation ones
    otherwise (an episode is its env and its seed: the same seed on the other task's env is
    another episode)."""
    from experiments.protocol.scenarios import SCENARIOS, SWINGUP_SCENARIOS

    chosen = SWINGUP_SCENARIOS if env_id == "FurutaSwingUp-v0" else SCENARIOS
    return [range(s.seed, s.seed + s.episodes) for s in chosen.values()]


def _config(args: argparse.Namespace):
    from pathlib import Path

    from agents.tune import TuneConfig

    return TuneConfig(
        algo=args.algo,
        env_id=args.env,
        validation=validation_sets(args.env, args.validation_episodes),
        n_trials=args.trials,
        timesteps=args.timesteps,
        n_evaluations=args.evaluations,
        storage=args.storage,
        study_name=args.study_name,
        resume=args.resume,
        seed=args.seed,
        n_jobs=args.n_jobs,
        out=Path(args.out) if args.out else None,
        hyperparams=Path(args.hyperparams) if args.hyperparams else None,
        env_kwargs=parse_env_kwargs(args.env_kwargs),
        residual=args.residual,
        sampler=args.sampler,
        pruner=args.pruner,
        n_startup_trials=args.startup_trials,
        forbidden_seeds=evaluation_seeds(args.env),
        progress_bar=not args.no_progress_bar,
    )


def _tune_on_executor(args: argparse.Namespace, config):
    """The study's workers as jobs of the --jobs / --ray executor."""
    import dataclasses
    from pathlib import Path

    from agents import ConfigError
    from agents.tune import tune
    from experiments.errors import UsageError
    from experiments.run.executors import Job, SequentialExecutor, executor_from_args

    # Workers elsewhere (another process, another node) must find the same files.
    storage = config.storage_text
    if "://" not in storage:
        storage = str(Path(storage).resolve())
    config = dataclasses.replace(
        config,
        storage=storage,
        hyperparams=config.hyperparams.resolve() if config.hyperparams else None,
        out=config.out_path.resolve(),
    )
    with executor_from_args(args) as executor:
        if isinstance(executor, SequentialExecutor):  # --jobs 1
            try:
                return tune(config)
            except ConfigError as exc:
                raise UsageError(str(exc)) from None
        workers = args.n_jobs if args.ray is not None and args.n_jobs > 1 else executor.workers
        config = dataclasses.replace(config, n_jobs=max(1, min(workers, args.trials)))

        def spread(fn, arguments):
            jobs = [Job(f"tune worker {i}", fn, a) for i, a in enumerate(arguments)]
            return executor.run(jobs, desc="tune workers", progress=False)

        try:
            return tune(config, spread)
        except ConfigError as exc:
            raise UsageError(str(exc)) from None


def run(args: argparse.Namespace) -> int:
    """Run ``furuta tune`` with the parsed ``args``; return the exit status."""
    from agents import ConfigError
    from agents.tune import tune
    from experiments.errors import UsageError

    if args.storage is not None and not args.storage.strip():
        raise UsageError("--storage must be a journal file path or an RDB URL, got ''")
    if args.out and not args.out.endswith((".yml", ".yaml")):
        raise UsageError(f"--out must be a .yml file, got {args.out!r}")
    if args.jobs is not None and args.n_jobs > 1 and args.ray is None:
        raise UsageError("give --jobs or --n-jobs, not both")
    config = _config(args)
    if args.ray is None and args.jobs is None:
        args.jobs = args.n_jobs if args.n_jobs > 1 else None
    if args.ray is None and args.jobs is None:
        try:
            result = tune(config)
        except ConfigError as exc:
            raise UsageError(str(exc)) from None
    else:
        result = _tune_on_executor(args, config)
    print(
        f"study {result.study_name} ({result.storage}): {result.finished} trials finished "
        f"({result.pruned} pruned), {result.failed} failed, in {result.wall_time_s:.0f} s"
    )
    if result.best_number is None:
        print("no trial completed: nothing written")
        return 1
    v = result.best_values
    from agents.tune import not_success_text

    not_held = not_success_text(v)
    print(
        f"best: trial {result.best_number}, score {result.best_score:.4f} "
        f"(falls {v['falls']:.0f}, {not_held}, cost {v['cost']:.4f}, "
        f"trained in {v['wall_time_s']:.0f} s)"
    )
    print(f"wrote {result.out}")
    residual = f" --residual {args.residual}" if args.residual else ""
    print(
        f"train it with: furuta train --algo {args.algo} --env {args.env}{residual} --hyperparams",
        result.out,
    )
    return 0
