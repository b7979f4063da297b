"""End to end: design the H∞ gain, train (or reuse) PPO and SAC, evaluate, write report/.

This module parses the arguments; experiments.pipeline runs the graph.

1. Design: LMI (13) of Theorem 1 on the published model (K, γ printed and
   recorded), and the paper's K certified (‖T_zω‖∞ ≤ 4.9139).
2. Agents: for every --algos and training seed, the run
   RUNS_DIR/<algo>-<train env>-seed<k> is reused when its metadata.json
   matches the requested set-up (algorithm, env id and options, seed, budget,
   the current hyperparameter entry, no residual) and is complete; resumed
   when it matches but was interrupted; trained otherwise. A full run whose
   directory holds a different set-up is not overwritten without --retrain
   (exit 2); --quick runs live in their own directory (runs/quick) and are
   replaced freely.
3. Evaluation: the baselines and the agents (episodes pooled over training
   seeds) on every scenario (experiments.protocol.scenarios), every policy on the same
   episodes.
4. Report: OUT/report.md with the leaderboard, the result files, the figures
   and one GIF per policy (experiments.report.writer).

--pretrained: no training; the shipped pretrained agents (agents.pretrained,
every training seed of each) are the agents.

--residual hinf / lqr / lqg / lqg-track: also train a residual agent of each algorithm on top
of that controller (agents.residual); it enters the comparison as an agent
of its own, labelled <algo>-residual-<base>.

--quick (make run): the shipped agents against the baselines, 8 episodes per
scenario on the scenario subset "quick" (and swingup, for the shipped swing-up
agent), plus one short training run to show that training works: PPO learning a
residual on lqg on FurutaNav-v0, the task the quick scenarios score, with the
recipe agents/hyperparams/ppo_residual_lqg_quick.yml (98,304 steps, 1 seed,
labelled ppo-residual-lqg-quick; its base lqg is on the board beside it); videos
of hinf and the best agents only; its jobs on every core unless --jobs or --ray
says otherwise; about 1.5 minutes on 2 quiet cores; writes report/quick/ (so it never
replaces a full report). Every budget, seed count, episode count, recipe and
scenario list can be set by flags: --quick alone is --quick --algos ppo
--residual lqg --residual-only --train-env FurutaNav-v0 --hyperparams
ppo=agents/hyperparams/ppo_residual_lqg_quick.yml.

--hyperparams [ALGO=]FILE: the recipe file (rl-baselines3-zoo format) an algorithm
trains with instead of agents/hyperparams/<algo>.yml, its budget included unless
--timesteps says otherwise. --residual-only: train the residual agents of --residual
only, not the plain ones.

Tasks: each policy plays the scenarios of its task (experiments.run.rollout.plays):
the swing-up policies (the swingup baseline, agents trained on FurutaSwingUp-v0)
the swing-up scenarios, ranked on a swing-up leaderboard of their own (swung up,
then falls, time to upright, work); the others the holding and navigation ones.
The swing-up scenarios (swingup-all) and the swingup baseline join when a swing-up
agent is compared (--train-env FurutaSwingUp-v0, a shipped one, or --policy).

--jobs N, --ray ADDRESS: the training runs (algorithm × recipe × seed) and
the evaluation shards (policy source × scenario) are jobs run by N local
processes or on Ray (local: an embedded one; auto or HOST:PORT: a cluster);
the runs and the numbers are the same as one after the other. A rerun
after a kill reuses every run that finished.

Examples:
  furuta compare --quick
  furuta compare --pretrained --jobs 2             # the shipped agents, every scenario (~9 min)
  furuta compare                                   # train PPO and SAC (3 seeds), then the same
  furuta compare --algos ppo --residual lqr        # PPO and PPO-residual-LQR from scratch
  furuta compare --algos ppo --train-env FurutaSwingUp-v0 --residual swingup  # the swing-up
  furuta compare --algos sac --seeds 5 --timesteps sac=200000 --episodes 100
  furuta compare --algos --scenario main           # baselines only
  furuta compare --jobs 2                          # the same, on two local processes
"""

from __future__ import annotations

import argparse
from pathlib import Path

from agents.bases import RESIDUALS, SWINGUP_RESIDUALS

HELP = "design, train or reuse PPO and SAC, evaluate everything, write report/"

#: --quick's budgets of the algorithms without a recipe of their own (QUICK_HYPERPARAMS)
QUICK_TIMESTEPS = {"ppo": 60_000, "sac": 2000, "td3": 2000, "ddpg": 2000, "a2c": 4096}
QUICK_EPISODES = 8
#: what --quick trains, to show that training works: PPO learning a residual on lqg on
#: FurutaNav-v0 (the task the quick scenarios score), with a recipe of its own
QUICK_ALGOS = ["ppo"]
QUICK_RESIDUALS = ["lqg"]
QUICK_TRAIN_ENV = "FurutaNav-v0"
QUICK_SEEDS = 1
#: the recipe files --quick trains with, budget included (in agents/hyperparams/)
QUICK_HYPERPARAMS = {"ppo": "ppo_residual_lqg_quick.yml"}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``furuta compare`` to ``parser``."""
    from experiments.run.policies import BASELINES

    parser.add_argument(
        "--quick",
        action="store_true",
        help="the shipped agents, a scenario subset and one short training run "
        "(under 2 minutes on 2 cores)",
    )
    parser.add_argument(
        "--pretrained",
        action="store_true",
        help="use the shipped pretrained agents (every seed) instead of training "
        "(furuta evaluate --list-policies lists them)",
    )
    parser.add_argument(
        "--residual",
        nargs="*",
        default=None,
        choices=tuple(RESIDUALS),  # agents.bases, the list furuta train offers
        metavar="BASE",
        help="also train a residual agent of each algorithm on this controller (hinf, lqr, "
        "lqg, lqg-track; swingup or swingup-v1 with --train-env FurutaSwingUp-v0); "
        "each enters the comparison as <algo>-residual-<base> (quick: lqg)",
    )
    parser.add_argument(
        "--residual-only",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="train only the residual agents of --residual, not the plain ones "
        "(default off; quick: on)",
    )
    parser.add_argument(
        "--hyperparams",
        nargs="*",
        default=None,
        metavar="[ALGO=]FILE",
        help="recipe file (rl-baselines3-zoo format) of every algorithm or of one, its budget "
        "included unless --timesteps says otherwise (default agents/hyperparams/<algo>.yml; "
        f"quick: ppo=agents/hyperparams/{QUICK_HYPERPARAMS['ppo']})",
    )
    parser.add_argument(
        "--out", default=None, help="report directory (default report/, quick: report/quick/)"
    )
    parser.add_argument(
        "--algos",
        nargs="*",
        default=None,
        metavar="ALGO",
        help="algorithms to train or reuse (default ppo sac; quick: ppo; with --pretrained: "
        "none; none: baselines only)",
    )
    parser.add_argument(
        "--seeds",
        type=int,
        default=None,
        help="training seeds per algorithm (default 3, quick: 1)",
    )
    parser.add_argument("--first-seed", type=int, default=0, help="first training seed (default 0)")
    parser.add_argument(
        "--timesteps",
        nargs="*",
        default=[],
        metavar="[ALGO=]N",
        help="training budget per seed, for all algorithms or per algorithm "
        "(default: the hyperparameter file's; quick: the quick recipe's for ppo, "
        "sac 2000)",
    )
    parser.add_argument(
        "--train-env",
        default=None,
        help="env the agents train on (default FurutaNav-v0, the operator task)",
    )
    parser.add_argument(
        "--train-env-kwargs",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="options of the training env (JSON values; default none)",
    )
    parser.add_argument(
        "--train-eval-freq",
        type=int,
        default=None,
        metavar="N",
        help="env steps between the agents' periodic evaluations during training (0: none; "
        "default: the trainer's, a tenth of the budget; quick: 0)",
    )
    parser.add_argument(
        "--runs-dir",
        default=None,
        help="where runs are found and put (default runs/, quick: runs/quick/)",
    )
    parser.add_argument(
        "--retrain", action="store_true", help="train again even when a matching run exists"
    )
    parser.add_argument(
        "--baselines",
        nargs="*",
        default=None,
        metavar="NAME",
        help=f"baselines to include (default {' '.join(b for b in BASELINES if b != 'swingup')}, "
        "and swingup when swing-up scenarios are evaluated; hinf is always included when "
        "holding scenarios are; each plays the scenarios of its task)",
    )
    parser.add_argument(
        "--policy",
        action="append",
        default=[],
        metavar="[LABEL=]DIR[,DIR...]",
        help="more trained runs to include, as in furuta evaluate",
    )
    parser.add_argument(
        "--scenario",
        action="append",
        metavar="NAME",
        help="scenarios (as in furuta evaluate; default all, and swingup-all when a swing-up "
        "agent is compared; quick: quick, and swingup when a swing-up agent ships)",
    )
    parser.add_argument(
        "--episodes", type=int, default=None, help="episodes per scenario (default: each's own)"
    )
    parser.add_argument(
        "--no-gif", action="store_true", help="skip the episode GIFs and MP4 videos"
    )
    parser.add_argument(
        "--roa-grid",
        type=int,
        default=None,
        metavar="N",
        help="the linear certificate of every policy (furuta certify) and its sampled region "
        "of attraction on an N×N grid, in the report (default 11, --quick 5; 0 skips both)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")
    from experiments.run.executors import add_executor_arguments

    add_executor_arguments(parser)


def quick_recipe(algo: str) -> str:
    """The path of --quick's recipe file of ``algo`` (:data:`QUICK_HYPERPARAMS`)."""
    from agents.hyperparams import DEFAULT_DIR

    return str(DEFAULT_DIR / QUICK_HYPERPARAMS[algo])


def _portable(path: str) -> str:
    from agents.config import portable_path

    return str(portable_path(path))


def _timesteps(
    items: list[str], algos: list[str], quick: bool, recipes: dict[str, str] | None = None
) -> dict[str, int | None]:
    """The budget per algorithm: ``--timesteps`` items over the defaults (None: the recipe
    file's; --quick: the file's for an algorithm with a recipe in ``recipes``, else
    :data:`QUICK_TIMESTEPS`)."""
    from experiments.errors import UsageError

    out: dict[str, int | None] = {
        a: (QUICK_TIMESTEPS.get(a, 2000) if quick and a not in (recipes or {}) else None)
        for a in algos
    }
    for item in items:
        algo, sep, raw = item.rpartition("=")
        try:
            n = int(raw)
        except ValueError:
            raise UsageError(f"--timesteps expects N or ALGO=N, got {item!r}") from None
        if n < 1:
            raise UsageError(f"--timesteps must be positive, got {item!r}")
        if sep:
            if algo not in algos:
                raise UsageError(f"--timesteps {item!r}: {algo!r} is not in --algos")
            out[algo] = n
        else:
            out = dict.fromkeys(algos, n)
    return out


def _hyperparams(items: list[str], algos: list[str], env_id: str) -> dict[str, str]:
    """The recipe file per algorithm from ``--hyperparams [ALGO=]FILE`` items (FILE alone: every
    algorithm), each checked to hold a valid entry for ``env_id`` (UsageError otherwise)."""
    from agents.hyperparams import resolve
    from experiments.errors import UsageError

    out: dict[str, str] = {}
    for item in items:
        algo, sep, path = item.partition("=")
        if not sep:
            algo, path = "", item
        if not path:
            raise UsageError(f"--hyperparams expects FILE or ALGO=FILE, got {item!r}")
        if algo and algo not in algos:
            raise UsageError(f"--hyperparams {item!r}: {algo!r} is not in --algos")
        for a in [algo] if algo else algos:
            out[a] = path
    for algo, path in out.items():
        try:
            resolve(algo, env_id, path)
        except ValueError as exc:
            raise UsageError(f"--hyperparams {algo}={path}: {exc}") from None
    return out


def _command(args: argparse.Namespace) -> str:
    from experiments.cli.common import furuta_command_line

    return furuta_command_line() or f"furuta compare (from Python: {args.argv_text})"


def run(args: argparse.Namespace) -> int:
    """Run ``furuta compare`` with the parsed ``args``; return the exit status."""
    from experiments.cli.common import parse_env_kwargs
    from experiments.cli.evaluate import parse_policies
    from experiments.errors import UsageError
    from experiments.protocol.scenarios import check_episode_count, resolve_scenarios
    from experiments.run.policies import BASELINES

    args.argv_text = " ".join(
        f"--{k.replace('_', '-')}={v}" for k, v in vars(args).items() if not k.startswith("_")
    )
    import furuta_gym

    quick = args.quick
    if args.algos is None:
        args.algos = [] if args.pretrained else (QUICK_ALGOS if quick else ["ppo", "sac"])
    if args.seeds is None:
        args.seeds = QUICK_SEEDS if quick else 3
    if args.train_env is None:
        args.train_env = QUICK_TRAIN_ENV if quick else "FurutaNav-v0"
    if args.residual is None:  # --quick's residual fits the holding envs only
        holding = furuta_gym.ENV_IDS.get(args.train_env, ("swingup",))[0] != "swingup"
        args.residual = list(QUICK_RESIDUALS) if quick and holding else []
    if args.residual_only is None:
        args.residual_only = quick and bool(args.residual)
    if args.residual_only and not args.residual:
        raise UsageError("--residual-only needs --residual BASE")
    if args.seeds < 1:
        raise UsageError(f"--seeds must be at least 1, got {args.seeds}")
    if args.first_seed < 0:
        raise UsageError(f"--first-seed must be >= 0, got {args.first_seed}")
    from experiments.certify.roa import MAX_ROA_GRID

    if args.roa_grid is not None and (
        args.roa_grid < 0 or args.roa_grid == 1 or args.roa_grid > MAX_ROA_GRID
    ):
        raise UsageError(f"--roa-grid must be 0 or from 2 to {MAX_ROA_GRID}, got {args.roa_grid}")
    if args.episodes is not None and args.episodes < 1:
        raise UsageError(f"--episodes must be at least 1, got {args.episodes}")
    if args.train_eval_freq is not None and args.train_eval_freq < 0:
        raise UsageError(f"--train-eval-freq must be >= 0, got {args.train_eval_freq}")
    if args.train_env not in furuta_gym.ENV_IDS:
        raise UsageError(
            f"unknown --train-env {args.train_env!r}; valid: {', '.join(furuta_gym.ENV_IDS)}"
        )
    from agents import ALGOS

    algos = list(dict.fromkeys(a for a in args.algos if a != "none"))
    for a in algos:
        if a not in ALGOS:
            raise UsageError(f"unknown algorithm {a!r}; valid: {', '.join(ALGOS)}")
    for b in args.baselines or []:
        if b not in BASELINES:
            raise UsageError(f"unknown baseline {b!r}; valid: {', '.join(BASELINES)}")
    swing_env = furuta_gym.ENV_IDS[args.train_env][0] == "swingup"
    for base in args.residual:
        if (base in SWINGUP_RESIDUALS) != swing_env:
            raise UsageError(
                f"--residual {base} does not fit --train-env {args.train_env}: "
                f"{' and '.join(SWINGUP_RESIDUALS)} are the bases of FurutaSwingUp-v0, the "
                "others of the holding envs"
            )
    if args.hyperparams is None:
        default_recipes = QUICK_HYPERPARAMS if quick and args.train_env == QUICK_TRAIN_ENV else {}
        args.hyperparams = [f"{a}={quick_recipe(a)}" for a in algos if a in default_recipes]
    recipes = _hyperparams(args.hyperparams, algos, args.train_env)
    timesteps = _timesteps(args.timesteps, algos, quick, recipes)
    env_kwargs = parse_env_kwargs(args.train_env_kwargs)
    try:
        furuta_gym.FurutaConfig.from_options(
            task=furuta_gym.ENV_IDS[args.train_env][0], **env_kwargs
        )
    except (TypeError, ValueError) as exc:
        raise UsageError(f"--train-env-kwargs: {exc}") from None
    extra = parse_policies(args.policy)
    from experiments.run.rollout import PolicySpec, policy_task

    shipped_specs = None
    if args.pretrained or quick:
        from agents.pretrained import shipped

        shipped_specs = [
            PolicySpec(name, "agent", tuple(str(p) for p in paths))
            for name, paths in shipped().items()
        ]
    # The scenarios follow the policies: the swing-up ones join when a swing-up agent is
    # compared (trained on FurutaSwingUp-v0, shipped, or given with --policy).
    swings = (bool(algos) and furuta_gym.ENV_IDS[args.train_env][0] == "swingup") or any(
        policy_task(s) == "swingup" for s in [*(shipped_specs or []), *extra]
    )
    default = ["quick"] if quick else ["all"]
    if swings:
        default.append("swingup" if quick else "swingup-all")
    episodes = args.episodes if args.episodes is not None else (QUICK_EPISODES if quick else None)
    try:
        scenarios = resolve_scenarios(args.scenario or default)
        check_episode_count(scenarios, episodes)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if args.baselines is None:
        args.baselines = [b for b in BASELINES if b != "swingup"]
        if any(s.task == "swingup" for s in scenarios):
            args.baselines.append("swingup")
    out = Path(args.out or ("report/quick" if quick else "report"))
    from experiments.cli.common import check_out_dir

    check_out_dir(out)  # before the work, not after it
    runs_dir = Path(args.runs_dir or ("runs/quick" if quick else "runs"))
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    from experiments.pipeline import CompareConfig, run_compare
    from experiments.run.executors import executor_from_args

    baselines = ["hinf", *[b for b in args.baselines if b != "hinf"]]
    record = {
        "quick": quick,
        "pretrained": [s.describe() for s in shipped_specs or []],
        "residual": args.residual,
        "residual_only": args.residual_only,
        "algos": algos,
        "hyperparams": {a: _portable(p) for a, p in recipes.items()},
        "seeds": seeds,
        "timesteps": timesteps,
        "train_env": args.train_env,
        "train_env_kwargs": env_kwargs,
        "train_eval_freq": args.train_eval_freq,
        "runs_dir": str(runs_dir),
        "baselines": baselines,
        "extra_policies": args.policy,
        "scenarios": [s.name for s in scenarios],
        "episodes": episodes,
        "gifs": not args.no_gif,
    }
    config = CompareConfig(
        out=out,
        runs_dir=runs_dir,
        quick=quick,
        algos=algos,
        seeds=seeds,
        timesteps=timesteps,
        train_env=args.train_env,
        scenarios=scenarios,
        shipped=shipped_specs,
        residuals=list(args.residual),
        plain=not args.residual_only,
        hyperparams=recipes,
        train_env_kwargs=env_kwargs,
        train_eval_freq=args.train_eval_freq
        if args.train_eval_freq is not None
        else (0 if quick else None),
        retrain=args.retrain,
        baselines=baselines,
        extra=extra,
        episodes=episodes,
        gifs=not args.no_gif,
        video_policies="key" if quick else "all",
        roa_grid=args.roa_grid if args.roa_grid is not None else (5 if quick else 11),
        progress=not args.no_progress,
        command=_command(args),
        record=record,
    )
    if quick and args.jobs is None and args.ray is None:
        args.jobs = 0  # --quick uses every core (the numbers are the same on any executor)
    with executor_from_args(args) as executor:
        run_compare(config, executor, say=print)
    return 0
