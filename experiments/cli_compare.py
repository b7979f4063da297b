"""End to end: design the H∞ gain, train (or reuse) PPO and SAC, evaluate, write report/.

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
   seeds) on every scenario (experiments.scenarios), every policy on the same
   episodes.
4. Report: OUT/report.md with the leaderboard, the result files, the figures
   and one GIF per policy (experiments.report).

--pretrained: no training; the shipped pretrained agents (agents.pretrained,
every training seed of each) are the agents.

--residual hinf / lqr: also train a residual agent of each algorithm on top
of that controller (agents.residual); it enters the comparison as an agent
of its own, labelled <algo>-residual-<base>.

--quick (make run): the shipped agents against the baselines, 8 episodes per
scenario on the scenario subset "quick", plus one short training run to show
that training works (PPO on FurutaHold-v0, 30,000 steps, 1 seed, labelled
ppo-quick); under 2 minutes on 2 cores; writes report/quick/ (so it never
replaces a full report). Every budget, seed count, episode count and
scenario list can be set by flags.

Examples:
  furuta compare --quick
  furuta compare --pretrained                      # the shipped agents, every scenario
  furuta compare                                   # the full comparison (about 55 min on 2 cores)
  furuta compare --algos ppo --residual lqr        # PPO and PPO-residual-LQR from scratch
  furuta compare --algos sac --seeds 5 --timesteps sac=200000 --episodes 100
  furuta compare --algos --scenario main           # baselines only
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

HELP = "design, train or reuse PPO and SAC, evaluate everything, write report/"

QUICK_TIMESTEPS = {"ppo": 30_000, "sac": 2000, "td3": 2000, "ddpg": 2000, "a2c": 4096}
QUICK_EPISODES = 8
#: what --quick trains, to show that training works: PPO holds FurutaHold-v0 after ~30k steps
QUICK_ALGOS = ["ppo"]
QUICK_TRAIN_ENV = "FurutaHold-v0"
QUICK_SEEDS = 1


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from experiments.policies import BASELINES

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
        default=[],
        choices=("hinf", "lqr"),
        metavar="BASE",
        help="also train a residual agent of each algorithm on this controller (hinf, lqr); "
        "each enters the comparison as <algo>-residual-<base>",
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
        "(default: the hyperparameter file's; quick: ppo 30000, sac 2000)",
    )
    parser.add_argument(
        "--train-env",
        default=None,
        help="env the agents train on (default FurutaNav-v0, the operator task; "
        "quick: FurutaHold-v0)",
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
        default=[b for b in BASELINES if b != "swingup"],  # swingup: the swing-up task's
        metavar="NAME",
        help=f"baselines to include (default {' '.join(b for b in BASELINES if b != 'swingup')}; "
        "hinf is always included)",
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
        help="scenarios (as in furuta evaluate; default all, quick: quick)",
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


def _timesteps(items: list[str], algos: list[str], quick: bool) -> dict[str, int | None]:
    from experiments.cli import UsageError

    out: dict[str, int | None] = {
        a: (QUICK_TIMESTEPS.get(a, 2000) if quick else None) for a in algos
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


def run_dir_for(
    runs_dir: Path, algo: str, env_id: str, seed: int, residual: str | None = None
) -> Path:
    """``runs_dir/<algo>-<env_id>-seed<seed>[-residual-<base>]``, the scheme of ``furuta train``."""
    from agents.config import run_dir_name

    return run_dir_name(algo, env_id, seed, residual, runs_dir=runs_dir)


def check_run(
    path: Path,
    *,
    algo: str,
    env_id: str,
    env_kwargs: dict[str, Any],
    seed: int,
    timesteps: int | None,
    residual: str | None = None,
) -> tuple[str, str]:
    """What to do with a run directory: ``("reuse" | "resume" | "train" | "mismatch", why)``.

    ``reuse``: complete and its metadata matches; ``resume``: it matches but
    stopped early (interrupted, running); ``train``: no run there;
    ``mismatch``: a run of another set-up (``why`` names the difference).
    """
    from agents.hyperparams import default_file, read_entry
    from agents.rundir import RunError, read_metadata

    if not (path / "metadata.json").exists():
        return "train", "no run yet"
    try:
        meta = read_metadata(path)
    except RunError as exc:
        return "mismatch", str(exc)
    try:
        entry, _ = read_entry(default_file(algo), env_id)
    except ValueError as exc:
        return "mismatch", str(exc)
    budget = timesteps if timesteps is not None else entry.get("n_timesteps")
    wanted = {
        "algorithm": algo,
        "env_id": env_id,
        # The run records the file's env_kwargs (e.g. SAC's training reward weights) merged
        # with the command line's.
        "env_kwargs": {**entry.get("env_kwargs", {}), **env_kwargs},
        "seed": seed,
        "timesteps": budget,
        "residual": residual,
        "n_envs": entry.get("n_envs", 1),
        # The run records the entry as it ran (budget, envs, env options: compared above).
        "hyperparams": _entry_settings(entry),
    }
    for key, value in wanted.items():
        found = meta.get(key)
        if key == "hyperparams" and isinstance(found, dict):
            found = _entry_settings(found)
        if found != value:
            return "mismatch", f"{key} is {found!r}, wanted {value!r}"
    if meta.get("status") == "complete" and meta.get("timesteps_done", 0) >= budget:
        return "reuse", "matching complete run"
    return "resume", f"matching run stopped at {meta.get('timesteps_done')} steps"


def _entry_settings(entry: dict[str, Any]) -> dict[str, Any]:
    """A hyperparameter entry without the budget, env count and env options."""
    return {k: v for k, v in entry.items() if k not in ("n_timesteps", "n_envs", "env_kwargs")}


def train_or_reuse(
    *,
    algos: list[str],
    seeds: list[int],
    timesteps: dict[str, int | None],
    env_id: str,
    env_kwargs: dict[str, Any],
    runs_dir: Path,
    retrain: bool,
    quick: bool,
    progress: bool,
    eval_freq: int | None = None,
    residuals: list[str | None] | None = None,
    label_suffix: str = "",
) -> tuple[list[Any], list[dict[str, Any]]]:
    """Train, resume or reuse every (algo, residual, seed) run; returns (PolicySpecs, run records).

    ``residuals``: None (a plain agent) and/or residual bases; a residual
    agent is labelled ``<algo>-residual-<base>``, with ``label_suffix`` after.
    """
    from agents.rundir import read_metadata
    from experiments.cli import UsageError
    from experiments.evaluate import PolicySpec

    specs, records = [], []
    plan = []
    residuals = [None] if residuals is None else residuals
    agents = [(algo, residual) for algo in algos for residual in residuals]
    for algo, residual in agents:
        for seed in seeds:
            path = run_dir_for(runs_dir, algo, env_id, seed, residual)
            action, why = check_run(
                path,
                algo=algo,
                env_id=env_id,
                env_kwargs=env_kwargs,
                seed=seed,
                timesteps=timesteps[algo],
                residual=residual,
            )
            if retrain and action != "train":
                action, why = "retrain", "--retrain"
            if action == "mismatch":
                if not quick:
                    raise UsageError(
                        f"{path} holds a run of another set-up ({why}); pass --retrain to "
                        "replace it, or --runs-dir to train elsewhere"
                    )
                action = "retrain"
            plan.append((algo, residual, seed, path, action, why))
    for algo, residual, seed, path, action, why in plan:
        print(f"  {_agent_name(algo, residual)} seed {seed}: {action} {path} ({why})")
    for algo, residual, seed, path, action, _ in plan:
        started = time.perf_counter()
        config = {
            "algo": algo,
            "env_id": env_id,
            "timesteps": timesteps[algo],
            "seed": seed,
            "env_kwargs": env_kwargs,
            "eval_freq": eval_freq,
            "residual": residual,
        }
        try:
            _train(config, action, path, quick=quick, progress=progress)
        except ValueError as exc:  # agents.ConfigError / HyperparamError / RunError
            raise UsageError(f"cannot train {algo} seed {seed} in {path}: {exc}") from None
        meta = read_metadata(path)
        records.append(
            {
                "algo": algo,
                "residual": residual,
                "seed": seed,
                "path": str(path),
                "action": {"retrain": "trained (replaced)", "train": "trained"}.get(action, action)
                + ("" if action == "reuse" else f" in {time.perf_counter() - started:.0f} s"),
                "timesteps": meta.get("timesteps_done"),
                "wall_time_s": meta.get("wall_time_s"),
            }
        )
    for algo, residual in agents:
        name = _agent_name(algo, residual)
        sources = tuple(str(run_dir_for(runs_dir, algo, env_id, s, residual)) for s in seeds)
        specs.append(PolicySpec(name + label_suffix, "agent", sources))
    return specs, records


def _agent_name(algo: str, residual: str | None) -> str:
    return algo if residual is None else f"{algo}-residual-{residual}"


def _train(config: dict[str, Any], action: str, path: Path, *, quick: bool, progress: bool) -> None:
    """Train (``train``/``retrain``) or resume one run; nothing for ``reuse``.

    ``config`` holds algo, env_id, timesteps, seed, env_kwargs and eval_freq.
    """
    from agents import TrainConfig, train

    if action in ("train", "retrain"):
        train(
            TrainConfig(
                **config,
                out=path,
                overwrite=action == "retrain",
                progress_bar=progress,
                tensorboard=not quick,
            )
        )
    elif action == "resume":
        train(
            TrainConfig(
                algo=config["algo"],
                env_id=config["env_id"],
                timesteps=config["timesteps"],
                residual=config["residual"],
                resume=path,
                progress_bar=progress,
            )
        )


def _command(args: argparse.Namespace) -> str:
    import shlex

    if sys.argv and Path(sys.argv[0]).name == "furuta":
        return shlex.join(["furuta", *sys.argv[1:]])
    return f"furuta compare (from Python: {args.argv_text})"


def run(args: argparse.Namespace) -> int:
    from experiments.cli import UsageError
    from experiments.cli_common import parse_env_kwargs
    from experiments.cli_evaluate import parse_policies
    from experiments.policies import BASELINES
    from experiments.scenarios import resolve_scenarios

    started = time.perf_counter()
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
    if args.seeds < 1:
        raise UsageError(f"--seeds must be at least 1, got {args.seeds}")
    if args.first_seed < 0:
        raise UsageError(f"--first-seed must be >= 0, got {args.first_seed}")
    if args.roa_grid is not None and (args.roa_grid < 0 or args.roa_grid == 1):
        raise UsageError(f"--roa-grid must be 0 or at least 2, got {args.roa_grid}")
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
    for b in args.baselines:
        if b not in BASELINES:
            raise UsageError(f"unknown baseline {b!r}; valid: {', '.join(BASELINES)}")
    timesteps = _timesteps(args.timesteps, algos, quick)
    env_kwargs = parse_env_kwargs(args.train_env_kwargs)
    try:
        furuta_gym.FurutaConfig.from_options(
            task=furuta_gym.ENV_IDS[args.train_env][0], **env_kwargs
        )
    except (TypeError, ValueError) as exc:
        raise UsageError(f"--train-env-kwargs: {exc}") from None
    try:
        scenarios = resolve_scenarios(args.scenario or (["quick"] if quick else ["all"]))
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    episodes = args.episodes if args.episodes is not None else (QUICK_EPISODES if quick else None)
    extra = parse_policies(args.policy)
    out = Path(args.out or ("report/quick" if quick else "report"))
    from experiments.cli_common import check_out_dir

    check_out_dir(out)  # before the work, not after it
    runs_dir = Path(args.runs_dir or ("runs/quick" if quick else "runs"))
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    progress = not args.no_progress

    print("1. H∞ design (Theorem 1, LMI (13), published model of section 5.2)")
    from experiments.cli_reproduce import synthesis_claims

    claims, design = synthesis_claims()
    for c in claims:
        print("  " + c.line())

    from experiments.evaluate import PolicySpec

    shipped_specs = []
    if args.pretrained or quick:
        from agents.pretrained import shipped

        shipped_specs = [
            PolicySpec(name, "agent", tuple(str(p) for p in paths))
            for name, paths in shipped().items()
        ]
        names = ", ".join(f"{s.label} ({len(s.sources)} seeds)" for s in shipped_specs)
        print(f"2. shipped pretrained agents: {names or 'none'}")
    print(
        f"{'   trained' if shipped_specs else '2. agents'}: {', '.join(algos)}"
        + (f" (and residual on {', '.join(args.residual)})" if args.residual else "")
        + f", seeds {seeds}, on {args.train_env}"
        if algos
        else "2. agents: none trained"
    )
    agent_specs, runs = [], []
    if algos:
        agent_specs, runs = train_or_reuse(
            algos=algos,
            seeds=seeds,
            timesteps=timesteps,
            env_id=args.train_env,
            env_kwargs=env_kwargs,
            runs_dir=runs_dir,
            retrain=args.retrain,
            quick=quick,
            progress=progress,
            eval_freq=args.train_eval_freq
            if args.train_eval_freq is not None
            else (0 if quick else None),
            residuals=[None, *dict.fromkeys(args.residual)],
            label_suffix="-quick" if quick else "",
        )
    agent_specs = shipped_specs + agent_specs
    baselines = ["hinf", *[b for b in args.baselines if b != "hinf"]]
    from experiments.evaluate import evaluate, training_mismatches

    specs = [PolicySpec(b, "baseline", (b,)) for b in dict.fromkeys(baselines)]
    specs += agent_specs + extra
    labels = [s.label for s in specs]
    if len(set(labels)) != len(labels):
        raise UsageError(f"two policies share a label: {labels}")

    n_text = episodes if episodes is not None else "default"
    print(f"3. evaluation: {len(specs)} policies × {len(scenarios)} scenarios, episodes {n_text}")
    warnings = training_mismatches(specs, scenarios)
    for w in warnings:
        print(f"  warning: {w}")
    sets = evaluate(specs, scenarios, episodes, keep=[0], estimates=True, progress=progress)

    from experiments.aggregate import summarize_sets
    from experiments.report import leaderboard, write_report

    rows = summarize_sets(sets, specs, scenarios)
    certificates = None
    roa_grid = args.roa_grid if args.roa_grid is not None else (5 if quick else 11)
    if roa_grid:
        from experiments.certificates import certify_specs

        print(f"   linear certificates and regions of attraction ({roa_grid}×{roa_grid} grid)")
        certificates = certify_specs(specs, roa_n=roa_grid, progress=progress)
    print(f"4. report: {out}/")
    config = {
        "quick": quick,
        "pretrained": [s.describe() for s in shipped_specs],
        "residual": args.residual,
        "algos": algos,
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
    paths = write_report(
        out,
        sets=sets,
        specs=specs,
        scenarios=scenarios,
        rows=rows,
        command=_command(args),
        started=started,
        config=config,
        design=design,
        runs=runs,
        gifs=not args.no_gif,
        progress=progress,
        warnings=warnings,
        certificates=certificates,
    )
    print("leaderboard (rank, fall rate and held rate over the distinct conditions):")
    for e in leaderboard(rows, specs, sets=sets, scenarios=scenarios):
        rank = f"={e['rank']}" if e["tied_with_above"] else f"{e['rank']}"
        fall, held = e["fall_rate"], e["held_rate"]
        text = f"fell {fall:.3f}, held {held:.3f}" if math.isfinite(fall) else "-"
        print(f"  {rank:>3s}. {e['policy']:12s} {text}")
    print(f"wrote {paths['report']} and {len(paths) - 1} more files")
    print(f"wall time {time.perf_counter() - started:.0f} s")
    return 0
