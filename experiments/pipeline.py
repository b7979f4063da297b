"""The comparison as a graph of jobs: design → train → evaluate → certify → report.

:func:`run_compare` is what ``furuta compare`` does once its arguments are
parsed (:mod:`experiments.cli.compare` only parses and checks them):

1. Design: LMI (13) of Theorem 1 on the published model (K, γ), and the
   paper's K certified (:func:`experiments.certify.claims.synthesis_claims`).
2. Train: one job per (algorithm × recipe × seed) run that is not reused
   (:func:`plan_runs`, :func:`check_run`): a run directory whose
   metadata.json matches the requested set-up and is complete is reused, one
   that matches but stopped early is resumed, an empty one is trained. So a
   rerun after a kill reuses every run that finished.
3. Evaluate: the (policy source × scenario) shards of
   :func:`experiments.run.rollout.evaluate`. Each finished shard is kept in
   OUT/.shards/ (:mod:`experiments.run.shard_cache`) until the report is
   written, so a rerun after a kill plays only the shards that had not
   finished.
4. Certify and report: the linear certificates, then OUT/report.md
   (:mod:`experiments.report.writer`).

The training and evaluation jobs run on the executor given
(:mod:`experiments.run.executors`: here, in local processes or on Ray). Every
job carries its seeds, so every executor gives the same runs and the same
numbers.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "SHARDS_DIR",
    "CompareConfig",
    "RunPlan",
    "check_run",
    "plan_runs",
    "run_compare",
    "run_dir_for",
    "train_job",
    "train_or_reuse",
]

_LOG = logging.getLogger(__name__)

#: Where the pipeline reports its steps: one line at a time (``furuta compare`` passes
#: ``print``; by default the lines go to this module's logger at INFO level).
Say = Callable[[str], None]


#: where, in the report directory, finished evaluation shards wait for the report
SHARDS_DIR = ".shards"


@dataclass
class CompareConfig:
    """A resolved ``furuta compare``: every default filled in, every value checked.

    Attributes
    ----------
    out, runs_dir : Path
        The report directory; where runs are found and put.
    quick : bool
        --quick: quick runs are replaced freely, and labelled ``-quick``.
    shipped : list of PolicySpec, optional
        Shipped pretrained agents to include (--pretrained, --quick); None: not asked for.
    algos : list of str
    residuals : list of str
        Residual bases (each algorithm is also trained on each).
    plain : bool
        Also train the plain agents (False: the residual agents only, --residual-only).
    seeds : list of int
    timesteps : dict of str -> int or None
        Budget per algorithm (None: the hyperparameter file's).
    hyperparams : dict of str -> str
        The recipe file of an algorithm (--hyperparams); the others use
        ``agents/hyperparams/<algo>.yml``.
    train_env : str
    train_env_kwargs : dict
    train_eval_freq : int or None
    retrain : bool
    baselines : list of str
        hinf first.
    extra : list of PolicySpec
        --policy runs.
    scenarios : list of Scenario
    episodes : int or None
    gifs : bool
    video_policies : {"all", "key"}
        Whose videos (see :func:`experiments.report.writer.write_report`; --quick: "key").
    roa_grid : int
        0: no certificates.
    progress : bool
    command : str
        As results.json records it.
    record : dict
        The configuration results.json records.
    """

    out: Path
    runs_dir: Path
    quick: bool
    algos: list[str]
    seeds: list[int]
    timesteps: dict[str, int | None]
    train_env: str
    scenarios: list[Any]
    shipped: list[Any] | None = None
    residuals: list[str] = field(default_factory=list)
    plain: bool = True
    hyperparams: dict[str, str] = field(default_factory=dict)
    train_env_kwargs: dict[str, Any] = field(default_factory=dict)
    train_eval_freq: int | None = None
    retrain: bool = False
    baselines: list[str] = field(default_factory=lambda: ["hinf"])
    extra: list[Any] = field(default_factory=list)
    episodes: int | None = None
    gifs: bool = True
    video_policies: str = "all"
    roa_grid: int = 11
    progress: bool = True
    command: str = "furuta compare"
    record: dict[str, Any] = field(default_factory=dict)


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
    hyperparams: str | None = None,
) -> tuple[str, str]:
    """What to do with a run directory: ``("reuse" | "resume" | "train" | "mismatch", why)``.

    ``reuse``: complete and its metadata matches; ``resume``: it matches but
    stopped early (interrupted, running); ``train``: no run there;
    ``mismatch``: a run of another set-up (``why`` names the difference).
    ``hyperparams``: the recipe file (None: ``agents/hyperparams/<algo>.yml``).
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
        entry, _ = read_entry(hyperparams or default_file(algo), env_id)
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


@dataclass(frozen=True)
class RunPlan:
    """What to do with one training run: its set-up, directory and action.

    ``action`` is ``reuse``, ``resume``, ``train`` or ``retrain`` (see :func:`check_run`).
    """

    algo: str
    residual: str | None
    seed: int
    path: Path
    action: str
    why: str

    @property
    def name(self) -> str:
        return f"{_agent_name(self.algo, self.residual)} seed {self.seed}"


def plan_runs(
    *,
    algos: list[str],
    seeds: list[int],
    timesteps: dict[str, int | None],
    env_id: str,
    env_kwargs: dict[str, Any],
    runs_dir: Path,
    retrain: bool,
    quick: bool,
    residuals: list[str | None],
    hyperparams: dict[str, str] | None = None,
) -> list[RunPlan]:
    """Every (algo, residual, seed) run and what to do with it.

    ``hyperparams``: the recipe file of an algorithm (the others: their default file).

    Raises
    ------
    UsageError
        A full (not --quick) run directory holds another set-up and ``retrain`` is off.
    """
    from experiments.errors import UsageError

    plan = []
    for algo in algos:
        for residual in residuals:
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
                    hyperparams=(hyperparams or {}).get(algo),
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
                plan.append(RunPlan(algo, residual, seed, path, action, why))
    return plan


def train_job(
    config: dict[str, Any], action: str, path: str, *, quick: bool, progress: bool
) -> dict[str, Any]:
    """One training job: train (``train``/``retrain``) or resume the run at ``path``.

    ``config`` holds algo, env_id, timesteps, seed, env_kwargs, eval_freq,
    residual and hyperparams; the seed is the run's own, so the run is the same in any
    worker. Returns ``{"seconds": wall time}``, or ``{"error": text}`` when
    the set-up is rejected (agents.ConfigError / HyperparamError / RunError),
    a usage error for the caller to report.
    """
    started = time.perf_counter()
    try:
        _train(config, action, Path(path), quick=quick, progress=progress)
    except ValueError as exc:
        return {"error": str(exc)}
    return {"seconds": time.perf_counter() - started}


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
    hyperparams: dict[str, str] | None = None,
    label_suffix: str = "",
    executor: Any = None,
    say: Say | None = None,
    alongside: Sequence[tuple[Any, Callable[[Any], None]]] = (),
) -> tuple[list[Any], list[dict[str, Any]]]:
    """Train, resume or reuse every (algo, residual, seed) run; returns (PolicySpecs, run records).

    ``residuals``: None (a plain agent) and/or residual bases; a residual
    agent is labelled ``<algo>-residual-<base>``, with ``label_suffix`` after.
    ``hyperparams``: the recipe file of an algorithm (the others: its default file).
    ``alongside``: (job, store) pairs run on ``executor`` with the training jobs, after them
    in its queue (the evaluation shards of the policies already known keep the other
    workers busy while an agent trains); ``store`` gets each one's result.
    The runs to train or resume are jobs of ``executor`` (default: one after
    the other, here); with more than one worker their own progress bars are
    off, and one bar counts the runs.
    """
    from agents.rundir import read_metadata
    from experiments.errors import UsageError
    from experiments.run.executors import Job, SequentialExecutor
    from experiments.run.rollout import PolicySpec

    executor = executor or SequentialExecutor()
    residuals = [None] if residuals is None else residuals
    plan = plan_runs(
        algos=algos,
        seeds=seeds,
        timesteps=timesteps,
        env_id=env_id,
        env_kwargs=env_kwargs,
        runs_dir=runs_dir,
        retrain=retrain,
        quick=quick,
        residuals=residuals,
        hyperparams=hyperparams,
    )
    for p in plan:
        (say or _LOG.info)(f"  {p.name}: {p.action} {p.path} ({p.why})")
    todo = [p for p in plan if p.action != "reuse"]
    jobs = [
        Job(
            p.name,
            train_job,
            (
                {
                    "algo": p.algo,
                    "env_id": env_id,
                    "timesteps": timesteps[p.algo],
                    "seed": p.seed,
                    "env_kwargs": env_kwargs,
                    "eval_freq": eval_freq,
                    "residual": p.residual,
                    "hyperparams": (hyperparams or {}).get(p.algo),
                },
                p.action,
                str(p.path),
            ),
            {"quick": quick, "progress": progress and executor.workers == 1},
        )
        for p in todo
    ]
    results = executor.map(
        [*jobs, *(job for job, _ in alongside)],
        desc="train" if not alongside else "train (and evaluate)",
        progress=progress,
    )
    done = {p: next(results) for p in todo}
    for (_, store), result in zip(alongside, results, strict=True):
        store(result)
    records = []
    for p in plan:
        outcome = done.get(p, {})
        if "error" in outcome:
            raise UsageError(f"cannot train {p.algo} seed {p.seed} in {p.path}: {outcome['error']}")
        meta = read_metadata(p.path)
        action = {"retrain": "trained (replaced)", "train": "trained"}.get(p.action, p.action)
        if p.action != "reuse":
            action += f" in {outcome['seconds']:.0f} s"
        records.append(
            {
                "algo": p.algo,
                "residual": p.residual,
                "seed": p.seed,
                "path": str(p.path),
                "action": action,
                "timesteps": meta.get("timesteps_done"),
                "wall_time_s": meta.get("wall_time_s"),
            }
        )
    specs = []
    for algo in algos:
        for residual in residuals:
            name = _agent_name(algo, residual)
            sources = tuple(str(run_dir_for(runs_dir, algo, env_id, s, residual)) for s in seeds)
            specs.append(PolicySpec(name + label_suffix, "agent", sources))
    return specs, records


def _agent_name(algo: str, residual: str | None) -> str:
    return algo if residual is None else f"{algo}-residual-{residual}"


def _train(config: dict[str, Any], action: str, path: Path, *, quick: bool, progress: bool) -> None:
    """Train (``train``/``retrain``) or resume one run; nothing for ``reuse``.

    ``config`` holds algo, env_id, timesteps, seed, env_kwargs, eval_freq, residual and
    hyperparams (the recipe file, None: the default one).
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


def print_boards(
    board: list[dict[str, Any]],
    swing_board: list[dict[str, Any]],
    marked: frozenset[str] | set[str] = frozenset(),
    mark: str = "new",
    say: Say = print,
) -> None:
    """Report the holding and the swing-up leaderboards (``rank_policies`` entries, or the
    ones results.json keeps) a line at a time to ``say``; the policies in ``marked`` get
    ``<- mark`` after their line."""

    def tail(e: dict[str, Any]) -> str:
        return f"  <- {mark}" if e["policy"] in marked else ""

    if board:
        say(
            "leaderboard (protocol v3; rank, fall, navigated and held rates over the distinct "
            "conditions, the worst seed's navigated rate):"
        )
    for e in board:
        rank = f"={e['rank']}" if e["tied_with_above"] else f"{e['rank']}"
        fall, held, nav = e["fall_rate"], e["held_rate"], e["navigated_rate"]
        text = (
            f"fell {fall:.3f}, navigated {nav:.3f}, held {held:.3f}" if math.isfinite(fall) else "-"
        )
        worst = e.get("worst_seed_success_rate")
        text += "" if worst is None else f", worst seed navigated {worst:.3f}"
        say(f"  {rank:>3s}. {e['policy']:12s} {text}{tail(e)}")
    if swing_board:
        say("swing-up leaderboard (rank, swung-up rate and fall rate over the conditions):")
    for e in swing_board:
        rank = f"={e['rank']}" if e["tied_with_above"] else f"{e['rank']}"
        say(
            f"  {rank:>3s}. {e['policy']:12s} swung up {e['swung_up_rate']:.3f}, "
            f"fell {e['fall_rate']:.3f}{tail(e)}"
        )


#: (scenario, metric, label, format) of :func:`against_base`'s line, where evaluated
AGAINST_BASE = (
    ("operator", "rms_tracking", "operator RMS tracking", "{:.1f}°"),
    ("operator", "rms_torque", "operator RMS torque", "{:.4f} N·m"),
    ("montecarlo", "navigated", "Monte Carlo navigated", "{:.2f}"),
)


def against_base(
    board: list[dict[str, Any]], rows: list[dict[str, Any]], agent: str, base: str
) -> str | None:
    """One line: what a residual ``agent`` changed against its ``base`` controller (where its
    training started), from the leaderboard's rates and the summary ``rows``' means;
    None when either is not on ``board``."""
    entries = {e["policy"]: e for e in board}
    if agent not in entries or base not in entries:
        return None
    cells = {(r["policy"], r["scenario"], r["metric"]): r["mean"] for r in rows}
    parts = [
        f"{name} {entries[agent][key]:.3f} vs {entries[base][key]:.3f}"
        for name, key in (("fell", "fall_rate"), ("navigated", "navigated_rate"))
    ]
    for scenario, metric, name, fmt in AGAINST_BASE:
        a, b = cells.get((agent, scenario, metric)), cells.get((base, scenario, metric))
        if a is not None and b is not None and math.isfinite(a) and math.isfinite(b):
            parts.append(f"{name} {fmt.format(a)} vs {fmt.format(b)}")
    return f"  {agent} against its base {base} (where its training started): " + ", ".join(parts)


def summary_rows(
    sets: Any, specs: Any, scenarios: Any, executor: Any = None, progress: bool = False
) -> list[dict[str, Any]]:
    """:func:`experiments.protocol.aggregate.summarize_sets`, one job per policy on
    ``executor`` when it has more than one worker (its episodes and the paired
    baselines', without traces): the same rows, in the same order."""
    import dataclasses

    from experiments.protocol.aggregate import (
        PAIRED_BASELINES,
        add_cvar_ratios,
        summarize_policies,
        summarize_sets,
    )
    from experiments.run.executors import Job

    if executor is None or executor.workers <= 1 or len(specs) < 2:
        return summarize_sets(sets, specs, scenarios)
    bare = [dataclasses.replace(s, traces={}, estimates={}, observations={}) for s in sets]
    bases = [spec for spec in specs if spec.label in PAIRED_BASELINES]
    jobs = []
    for spec in specs:
        wanted = {spec.label, *PAIRED_BASELINES}
        own = [s for s in bare if s.policy in wanted]
        others = [b for b in bases if b.label != spec.label]
        args = (own, [spec, *others], scenarios)
        jobs.append(Job(f"summary {spec.label}", summarize_policies, args, {"only": [spec.label]}))
    parts = executor.map(jobs, desc="summary", progress=progress)
    return add_cvar_ratios([r for part in parts for r in part], scenarios)


def play_for_report(
    specs: Any,
    scenarios: Any,
    episodes: int | None,
    *,
    cache: Any,
    executor: Any = None,
    progress: bool = True,
    say: Say = print,
    announce: bool = True,
) -> list[Any]:
    """Every source of ``specs`` on the scenarios of its task, as the report needs them
    (:func:`experiments.run.rollout.evaluate`, the finished shards in ``cache`` reused and
    counted first: :func:`report_kept_shards`, unless ``announce`` is off).

    Episode 0's traces are kept only where the figures draw them
    (:data:`experiments.report.writer.TRACE_SCENARIOS`: memory), and the metrics are
    rounded to float32 (:func:`experiments.protocol.episode_store.float32_metrics`): what
    the lean result files hold, so the numbers of a run and of its files (``furuta
    leaderboard``) are the same.
    """
    from experiments.protocol.episode_store import float32_metrics
    from experiments.report.writer import TRACE_SCENARIOS
    from experiments.run.rollout import evaluate

    if announce:
        report_kept_shards(cache, specs, scenarios, episodes, say)
    return float32_metrics(
        evaluate(
            specs,
            scenarios,
            episodes,
            keep=[0],
            estimates=True,
            progress=progress,
            executor=executor,
            cache=cache,
            keep_in=TRACE_SCENARIOS,
        )
    )


def _shard_jobs(
    specs: Any, scenarios: Any, episodes: int | None, cache: Any
) -> list[tuple[Any, Callable[[Any], None]]]:
    """(job, store) pairs: the shards of ``specs`` that :func:`play_for_report` will ask for and
    ``cache`` does not hold, each stored in ``cache`` when played (so the evaluation loads them
    instead of playing them; a shard is found by its content, so one planned otherwise is
    only played again)."""
    from functools import partial

    from experiments.report.writer import TRACE_SCENARIOS
    from experiments.run.executors import Job
    from experiments.run.rollout import plan_shards, run_shard

    shards, _ = plan_shards(
        specs, scenarios, episodes, keep=[0], estimates=True, keep_in=TRACE_SCENARIOS
    )
    return [
        (Job(s.name, run_shard, (s,)), partial(cache.save, s)) for s in shards if not cache.has(s)
    ]


def report_kept_shards(
    cache: Any, specs: Any, scenarios: Any, episodes: int | None, say: Say = print
) -> int:
    """Report (to ``say``) how many of the evaluation's shards an interrupted run left in ``cache``
    (an :class:`experiments.run.shard_cache.ShardCache`) and return the count."""
    from experiments.report.writer import TRACE_SCENARIOS
    from experiments.run.rollout import plan_shards

    if not cache.directory.is_dir():
        return 0
    shards, _ = plan_shards(
        specs, scenarios, episodes, keep=[0], estimates=True, keep_in=TRACE_SCENARIOS
    )
    kept = sum(cache.has(s) for s in shards)
    if kept:
        say(f"   {kept} of {len(shards)} shards kept by an interrupted run: not played again")
    return kept


def run_compare(
    config: CompareConfig, executor: Any = None, say: Say | None = None
) -> dict[str, Any]:
    """Design, train, evaluate, certify and report as ``config`` says; report the steps.

    Parameters
    ----------
    config : CompareConfig
    executor : experiments.run.executors.Executor, optional
        Runs the training and evaluation jobs (default: one after the other, here).
    say : callable, optional
        Gets each progress line (the steps, the leaderboards, the files written); by
        default they go to this module's logger at INFO level. Progress bars follow
        ``config.progress``.

    Returns
    -------
    dict
        The paths written (experiments.report.writer.write_report), the leaderboard
        entries under ``"leaderboard"`` (the holding and navigation scenarios) and
        ``"swingup_leaderboard"`` (the swing-up ones), and the run records under ``"runs"``.
    """
    from experiments.errors import UsageError
    from experiments.run.executors import SequentialExecutor
    from experiments.run.rollout import PolicySpec
    from furuta_gym.runinfo import provenance

    say = say or _LOG.info
    started = time.perf_counter()
    prov = provenance()  # the code's git state, before the report files are replaced
    executor = executor or SequentialExecutor()
    progress = config.progress
    algos, seeds = config.algos, config.seeds

    say("1. H∞ design (Theorem 1, LMI (13), published model of section 5.2)")
    from experiments.certify.claims import synthesis_claims

    claims, design = synthesis_claims()
    for c in claims:
        say("  " + c.line())

    shipped_specs = list(config.shipped or [])
    if config.shipped is not None:
        names = ", ".join(f"{s.label} ({len(s.sources)} seeds)" for s in shipped_specs)
        say(f"2. shipped pretrained agents: {names or 'none'}")
    say(
        f"{'   trained' if shipped_specs else '2. agents'}: {', '.join(algos)}"
        + (
            (" (and" if config.plain else "")
            + f" residual on {', '.join(config.residuals)}"
            + (")" if config.plain else "")
            if config.residuals
            else ""
        )
        + f", seeds {seeds}, on {config.train_env}"
        + (f"; jobs on {executor.describe()}" if executor.workers > 1 else "")
        if algos
        else "2. agents: none trained"
    )
    agent_specs: list[PolicySpec] = []
    runs: list[dict[str, Any]] = []
    from experiments.run.shard_cache import ShardCache

    cache = ShardCache(config.out / SHARDS_DIR)
    scenarios, episodes = config.scenarios, config.episodes
    # While the agents train, the other workers play the shards of the policies already known.
    overlap = bool(algos) and executor.workers > 1
    known = [PolicySpec(b, "baseline", (b,)) for b in dict.fromkeys(config.baselines)]
    known += shipped_specs + list(config.extra)
    if overlap:
        report_kept_shards(cache, known, scenarios, episodes, say)
    if algos:
        agent_specs, runs = train_or_reuse(
            algos=algos,
            seeds=seeds,
            timesteps=config.timesteps,
            env_id=config.train_env,
            env_kwargs=config.train_env_kwargs,
            runs_dir=config.runs_dir,
            retrain=config.retrain,
            quick=config.quick,
            progress=progress,
            eval_freq=config.train_eval_freq,
            residuals=([None] if config.plain else []) + list(dict.fromkeys(config.residuals)),
            hyperparams=config.hyperparams,
            label_suffix="-quick" if config.quick else "",
            executor=executor,
            say=say,
            alongside=_shard_jobs(known, scenarios, episodes, cache) if overlap else (),
        )
    if overlap:
        report_kept_shards(cache, agent_specs, scenarios, episodes, say)
    agent_specs = shipped_specs + agent_specs
    from experiments.run.rollout import training_mismatches

    specs = [PolicySpec(b, "baseline", (b,)) for b in dict.fromkeys(config.baselines)]
    specs += agent_specs + list(config.extra)
    labels = [s.label for s in specs]
    if len(set(labels)) != len(labels):
        raise UsageError(f"two policies share a label: {labels}")

    from experiments.run.rollout import plays, policy_task

    idle = [s for s in specs if not any(plays(s, sc) for sc in scenarios)]
    for s in idle:
        task = "swing-up" if policy_task(s) == "swingup" else "holding"
        say(f"   {s.label}: a {task} policy, and no scenario of its task: left out")
    specs = [s for s in specs if s not in idle]
    if not specs:
        raise UsageError("no policy plays any of the scenarios")
    unplayed = [sc.name for sc in scenarios if not any(plays(s, sc) for s in specs)]
    if unplayed:
        say(f"   no policy of their task plays {', '.join(unplayed)}: left out")
        scenarios = [sc for sc in scenarios if sc.name not in unplayed]
    n_text = episodes if episodes is not None else "default"
    say(f"3. evaluation: {len(specs)} policies × {len(scenarios)} scenarios, episodes {n_text}")
    warnings = training_mismatches(specs, scenarios)
    for w in warnings:
        say(f"  warning: {w}")
    sets = play_for_report(
        specs,
        scenarios,
        episodes,
        cache=cache,
        executor=executor,
        progress=progress,
        say=say,
        announce=not overlap,
    )

    from experiments.report.writer import leaderboard, write_report

    rows = summary_rows(sets, specs, scenarios, executor, progress)
    certificates = None
    if config.roa_grid:
        from experiments.certify.certificates import certify_specs

        n = config.roa_grid
        say(f"   linear certificates and regions of attraction ({n}×{n} grid)")
        # the linear certificate is of the upright equilibrium of the holding task
        held = [s for s in specs if policy_task(s) != "swingup"]
        if held:
            certificates = certify_specs(held, roa_n=n, progress=progress)
    say(f"4. report: {config.out}/")
    board = leaderboard(rows, specs, sets=sets, scenarios=scenarios)
    swing_board = leaderboard(rows, specs, sets=sets, scenarios=scenarios, task="swingup")
    paths = write_report(
        config.out,
        sets=sets,
        specs=specs,
        scenarios=scenarios,
        rows=rows,
        command=config.command,
        started=started,
        config=config.record,
        design=design,
        runs=runs,
        gifs=config.gifs,
        video_policies=config.video_policies,
        progress=progress,
        warnings=warnings,
        certificates=certificates,
        lean=True,
        boards=(board, swing_board),
        provenance_record=prov,
    )
    cache.clear()  # the report holds everything now
    print_boards(board, swing_board, say=say)
    suffix = "-quick" if config.quick else ""
    for algo in algos:
        for base in dict.fromkeys(config.residuals):
            line = against_base(board, rows, f"{_agent_name(algo, base)}{suffix}", base)
            if line is not None:
                say(line)
    say(f"wrote {paths['report']} and {len(paths) - 1} more files")
    say(f"wall time {time.perf_counter() - started:.0f} s")
    return {**paths, "leaderboard": board, "swingup_leaderboard": swing_board, "runs": runs}
