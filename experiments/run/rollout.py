"""Batched evaluation of policies on scenarios.

One call of :func:`run_episodes` plays every episode of a scenario with one
policy at once: each episode is a sub-environment of a
:class:`furuta_gym.vector.FurutaVectorEnv` (episode ``i`` seeded
``scenario.seed + i``), and the policy gets one batched ``predict`` per
control step for all of them. When a scenario draws env-wide options per
episode (Monte Carlo sensors), its episode groups are separate vector envs
stepped in lockstep, their observations concatenated for the one
``predict`` call. The vector env equals N single envs bit for bit (tested in
furuta_gym), so these episodes are the episodes of ``gymnasium.make`` with
the same seeds (tested here too).

Each sub-environment plays exactly one episode: it ends at its first
termination (fall) or truncation (the registered time limit); what the
vector env does after that (autoreset) is ignored. Metrics are computed by
:func:`furuta_gym.metrics.episode_metrics` on the recorded true state,
command, target, torque and w of the steps up to and including the last.

A policy is named by a :class:`PolicySpec`: a baseline (``hinf``,
``hinf-ideal``, ``lqr``, ``zero``), one trained run's directory, or a group
of run directories of the same agent trained with different seeds
(``LABEL=DIR1,DIR2,DIR3``), whose episodes are pooled by the statistics
(:mod:`experiments.protocol.stats`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from experiments.protocol.records import EpisodeSet, PolicySpec
from experiments.protocol.scenarios import Scenario
from furuta_gym.metrics import METRICS, EpisodeTrace, episode_metrics
from furuta_gym.policy import Policy
from furuta_gym.tasks import HOLD, SWINGUP, Task

__all__ = [
    "SWINGUP_BASELINES",
    "EpisodeSet",
    "PolicySource",
    "PolicySpec",
    "Shard",
    "evaluate",
    "parse_policy",
    "plan_shards",
    "plays",
    "policy_task",
    "run_episodes",
    "run_lockstep",
    "run_shard",
    "scenario_task",
    "sources_of",
    "training_mismatches",
    "unplayed",
]


def parse_policy(text: str) -> PolicySpec:
    """Parse ``NAME``, ``DIR`` or ``[LABEL=]DIR[,DIR...]`` into a PolicySpec.

    A baseline name gives a baseline; anything else must name existing run
    directories (comma-separated for several training seeds of one agent).
    The default label of runs is the first directory's name.

    Raises
    ------
    ValueError
        On an empty spec, an unknown baseline or a missing directory.
    """
    from experiments.run.policies import BASELINES

    text = text.strip()
    if not text:
        raise ValueError("empty policy")
    if text in BASELINES:
        return PolicySpec(text, "baseline", (text,))
    from agents.pretrained import shipped

    agents = shipped()
    if text in agents:  # a shipped agent: all its training seeds
        return PolicySpec(text, "agent", tuple(str(p) for p in agents[text]))
    label, sep, rest = text.partition("=")
    if not sep:
        label, rest = "", text
    sources = tuple(s.strip() for s in rest.split(",") if s.strip())
    if not sources:
        raise ValueError(f"policy {text!r} names no run directory")
    for s in sources:
        if not Path(s).is_dir():
            raise ValueError(
                f"unknown policy {s!r}: not a baseline ({', '.join(BASELINES)}) "
                "nor an existing run directory"
            )
    if len(set(sources)) != len(sources):
        raise ValueError(f"policy {text!r} names a run directory twice")
    tasks = {policy_task(PolicySpec("", "agent", (s,))) for s in sources}
    if len(tasks) > 1:
        raise ValueError(
            f"policy {text!r} pools runs of different tasks (swing-up and holding): "
            "its seeds must be runs of one task"
        )
    label = label.strip() or Path(sources[0]).name
    if label in BASELINES:
        raise ValueError(f"a trained policy cannot be labelled {label!r}, a baseline's name")
    return PolicySpec(label, "agent", sources)


@dataclass
class PolicySource:
    """Builds the policy object of one source for an env (loads a run once).

    Parameters
    ----------
    spec : PolicySpec
    index : int
        Which of ``spec.sources``.
    """

    spec: PolicySpec
    index: int = 0
    _loaded: Any = field(default=None, repr=False)

    @property
    def source(self) -> str:
        return self.spec.sources[self.index]

    @property
    def train_seed(self) -> int | None:
        """The training seed recorded in the run's metadata (None for a baseline)."""
        if self.spec.kind != "agent":
            return None
        meta = self.metadata or {}
        seed = meta.get("seed")
        return int(seed) if isinstance(seed, int) else None

    @property
    def metadata(self) -> dict[str, Any] | None:
        if self.spec.kind != "agent":
            return None
        return getattr(self.load(), "metadata", None)

    def load(self) -> Any:
        """The loaded agent (cached); raises ValueError for a bad run directory."""
        if self._loaded is None:
            from agents import load_policy

            self._loaded = load_policy(Path(self.source))
        return self._loaded

    def for_env(self, env: Any) -> Policy:
        """The policy, built for ``env``'s control period and torque limit (baselines) or
        the loaded agent or custom object (reset)."""
        if self.spec.kind == "custom":
            policy = self.spec.objects[self.index]
            if callable(getattr(policy, "reset", None)):
                policy.reset()
            return _Resettable(policy)
        if self.spec.kind == "baseline":
            from experiments.run.policies import make_policy

            return make_policy(self.source, env)
        policy = self.load()
        policy.reset()
        return policy


class _Resettable:
    """A custom policy with a ``reset`` (a no-op when the object has none)."""

    def __init__(self, policy: Any) -> None:
        self.policy = policy  # any object with predict; reset optional

    def predict(self, *args: Any, **kwargs: Any) -> tuple[np.ndarray, Any]:
        return self.policy.predict(*args, **kwargs)

    def reset(self) -> None:
        if callable(getattr(self.policy, "reset", None)):
            self.policy.reset()


def training_mismatches(specs: Iterable[PolicySpec], scenarios: Iterable[Scenario]) -> list[str]:
    """Where a learned policy is evaluated on settings it did not train with.

    Every policy is evaluated on the scenario's env, whatever it trained on
    (that is the fair comparison); this lists, for the report, the agents
    whose training env had another control period, torque limit or
    observation (``privileged``) than a scenario's, since their actions then
    mean something else than in training.
    """
    from agents.config import portable_path
    from furuta_gym.config import FurutaConfig

    scenarios = list(scenarios)
    out = []
    for spec in specs:
        if spec.kind != "agent":
            continue
        for i in range(len(spec.sources)):
            meta = PolicySource(spec, i).metadata or {}
            control = meta.get("control") or {}
            trained_privileged = bool((meta.get("env_kwargs") or {}).get("privileged", False))
            for s in scenarios:
                if not plays(spec, s):
                    continue
                options = s.episode_groups(1)[0][0]
                config = FurutaConfig.from_options(task=s.task, **options)
                problems = []
                if control.get("dt") is not None and abs(control["dt"] - config.dt) > 1e-12:
                    problems.append(f"control period {control['dt']} s, evaluated at {config.dt}")
                limit = control.get("torque_limit")
                if limit is not None and abs(limit - config.torque_limit) > 1e-12:
                    problems.append(f"torque limit {limit} N·m, evaluated at {config.torque_limit}")
                if trained_privileged != config.privileged:
                    problems.append(
                        f"trained with privileged={trained_privileged}, "
                        f"evaluated with {config.privileged}"
                    )
                if problems:
                    shown = portable_path(spec.sources[i])  # no machine path in a report
                    out.append(f"{shown} on {s.name}: " + "; ".join(problems))
    return out


#: the baselines of the swing-up task (FurutaSwingUp-v0); the others are holding controllers
SWINGUP_BASELINES = ("swingup",)


def policy_task(spec: PolicySpec) -> Task | None:
    """The task a policy is for: ``"swingup"`` or ``"hold"`` (holding and navigation).

    A baseline of :data:`SWINGUP_BASELINES` and an agent trained on
    FurutaSwingUp-v0 (its metadata's ``env_id``) swing up; every other
    baseline and agent holds. A custom policy (None) is for any task, and so
    is a run whose metadata cannot be read (loading it then says why).
    """
    if spec.kind == "custom":
        return None
    if spec.kind == "baseline":
        return SWINGUP if spec.sources[0] in SWINGUP_BASELINES else HOLD
    path = Path(spec.sources[0]) / "metadata.json"
    try:
        stamp = path.stat().st_mtime_ns
    except OSError:
        return None  # loading the run reports what is wrong with it
    return _run_task(str(path), stamp)


@functools.lru_cache(maxsize=1024)
def _run_task(path: str, stamp: int) -> Task | None:
    """A run's task from its metadata's ``env_id`` (None if it cannot be read), read once per
    version of the file (:func:`plays` asks for every policy × scenario pair)."""
    import json

    del stamp  # the cache key: a rewritten metadata.json is read again
    try:
        meta = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None  # loading the run reports what is wrong with it
    if not isinstance(meta, dict):
        return None
    return SWINGUP if meta.get("env_id") == "FurutaSwingUp-v0" else HOLD


def scenario_task(scenario: Scenario) -> Task:
    """``"swingup"`` for a FurutaSwingUp-v0 scenario, ``"hold"`` for the holding and nav ones."""
    return SWINGUP if scenario.task == SWINGUP else HOLD


def plays(spec: PolicySpec, scenario: Scenario) -> bool:
    """Whether ``spec`` plays ``scenario``: a swing-up policy the swing-up scenarios, a
    holding policy the holding and navigation ones (their observations differ: 7 columns on
    FurutaSwingUp-v0, 5 elsewhere), a custom policy every scenario."""
    task = policy_task(spec)
    return task is None or task == scenario_task(scenario)


def unplayed(specs: Iterable[PolicySpec], scenarios: Sequence[Scenario]) -> dict[str, list[str]]:
    """Policy label -> the scenarios it does not play (:func:`plays`), for those with any."""
    out = {}
    for spec in specs:
        skipped = [s.name for s in scenarios if not plays(spec, s)]
        if skipped:
            out[spec.label] = skipped
    return out


def sources_of(specs: Iterable[PolicySpec]) -> list[PolicySource]:
    """Every (spec, source) pair, in order."""
    return [PolicySource(s, i) for s in specs for i in range(len(s.sources))]


def run_episodes(
    make: Callable[[Any], Policy],
    scenario: Scenario,
    episodes: int | None = None,
    *,
    keep: Sequence[int] = (),
    estimates: bool = False,
    labels: tuple[str, str, int | None] = ("", "", None),
) -> EpisodeSet:
    """Play ``episodes`` episodes of ``scenario`` with the policy ``make(env)`` returns.

    Parameters
    ----------
    make : callable
        ``make(env) -> policy``: a :class:`furuta_gym.policy.Policy` (SB3's batched
        ``predict``, and ``reset``).
        Called once, with the first group's vector env (every group has the
        same control period and torque limit).
    scenario : Scenario
    episodes : int, optional
        Number of episodes (default ``scenario.episodes``).
    keep : sequence of int
        Episode indices whose full traces (and observations) to keep.
    estimates : bool
        Also run the disturbance observer (17) on every episode and keep its
        estimates for the ``keep`` episodes.
    labels : (policy label, source, train seed)
        Stored in the result.

    Returns
    -------
    EpisodeSet
    """
    return run_lockstep(make, [scenario], episodes, keep=keep, estimates=estimates, labels=labels)[
        0
    ]


def run_lockstep(
    make: Callable[[Any], Policy],
    scenarios: Sequence[Scenario],
    episodes: int | None = None,
    *,
    keep: Sequence[int] = (),
    estimates: bool = False,
    labels: tuple[str, str, int | None] = ("", "", None),
) -> list[EpisodeSet]:
    """:func:`run_episodes` for several scenarios at once, stepped in lockstep.

    The episode groups of every scenario (one vector env each) are stepped
    together, with one batched ``predict`` per control step for all of them:
    the levels of a robustness family cost little more than one scenario.
    Each episode is still exactly the episode its scenario and seed define
    (the policy is stateless across rows: baselines and loaded agents act on
    each row's observation alone). The scenarios must share an env id, a
    control period and a torque limit; ``episodes`` and ``keep`` apply to
    each. Returns one EpisodeSet per scenario, in order. The vector envs are closed
    however it ends (a ``predict`` that raises, an interrupt).
    """
    envs: list[tuple[Any, int, np.ndarray]] = []  # filled by _lockstep, closed here
    try:
        return _lockstep(
            make, scenarios, episodes, keep=keep, estimates=estimates, labels=labels, envs=envs
        )
    finally:
        for env, _, _ in envs:
            env.close()


def _lockstep(
    make: Callable[[Any], Policy],
    scenarios: Sequence[Scenario],
    episodes: int | None,
    *,
    keep: Sequence[int],
    estimates: bool,
    labels: tuple[str, str, int | None],
    envs: list[tuple[Any, int, np.ndarray]],
) -> list[EpisodeSet]:
    """The body of :func:`run_lockstep`; appends every vector env it makes to ``envs``."""
    from gymnasium.vector import AutoresetMode

    from furuta_gym.vector import FurutaVectorEnv

    if not scenarios:
        raise ValueError("run_lockstep needs at least one scenario")
    if len({s.env_id for s in scenarios}) != 1:
        raise ValueError("scenarios run in lockstep must share an env id")
    horizon = scenarios[0].max_episode_steps
    # Rows: every (scenario, group) in order; row r is episode order[r] of scenario owner[r].
    per_scenario = []
    slices, owner, order = [], [], []
    start = 0
    for j, scenario in enumerate(scenarios):
        groups = scenario.episode_groups(episodes)
        n = sum(len(idx) for _, idx in groups)
        per_scenario.append((n, scenario.episode_seeds(n)))
        for options, idx in groups:
            envs.append(
                (
                    FurutaVectorEnv(
                        len(idx),
                        scenario.task,
                        max_episode_steps=horizon,
                        autoreset_mode=AutoresetMode.NEXT_STEP,
                        **options,
                    ),
                    j,
                    idx,
                )
            )
            slices.append(slice(start, start + len(idx)))
            start += len(idx)
            owner.append(np.full(len(idx), j))
            order.append(idx)
    owner_arr = np.concatenate(owner)
    order_arr = np.concatenate(order)
    N = start
    keep = sorted({int(k) for k in keep})
    for n, _ in per_scenario:
        if any(k < 0 or k >= n for k in keep):
            raise ValueError(f"keep must list episode indices in [0, {n}), got {keep}")
    dts = {e.config.dt for e, _, _ in envs}
    limits = {e.config.torque_limit for e, _, _ in envs}
    theta2_limits = {e.config.theta2_limit for e, _, _ in envs}
    if len(dts) != 1 or len(limits) != 1 or len(theta2_limits) != 1:
        raise ValueError(
            "scenarios run together need one control rate, torque limit and theta2_limit"
        )
    dt, limit, theta2_limit = dts.pop(), limits.pop(), theta2_limits.pop()

    state_rec = np.zeros((horizon, N, 4))
    command_rec = np.zeros((horizon, N))
    target_rec = np.zeros((horizon, N))
    torque_rec = np.zeros((horizon, N))
    w_rec = np.zeros((horizon, N))
    keep_rows = np.array(
        [r for r in range(N) if order_arr[r] in keep], dtype=int
    )  # every scenario's kept episodes
    obs_shape = envs[0][0].single_observation_space.shape
    assert obs_shape is not None  # (a Box)
    obs_size = obs_shape[0]  # 5, or 7 for FurutaSwingUp-v0
    obs_rec = np.zeros((horizon, len(keep_rows), obs_size))
    est_rec = np.zeros((horizon, len(keep_rows), 3))

    obs = np.zeros((N, obs_size), dtype=np.float32)
    for (env, j, idx), sl in zip(envs, slices, strict=True):
        o, _ = env.reset(seed=[int(s) for s in per_scenario[j][1][idx]])
        obs[sl] = o
    command0 = obs[:, 4].astype(np.float64)  # the switches at reset: they act during step 1
    policy = make(envs[0][0])
    policy.reset()
    observer = None
    if estimates:
        from baselines.observer import DisturbanceObserver

        observer = DisturbanceObserver(dt=dt)
        observer.update(obs, np.zeros(N))
    steps = np.zeros(N, dtype=int)
    terminated = np.zeros(N, dtype=bool)
    active = np.ones(N, dtype=bool)
    episode_start = np.ones(N, dtype=bool)
    state = None
    actions = np.zeros((N, 1), dtype=np.float32)
    for k in range(horizon):
        action, state = policy.predict(
            obs, state=state, episode_start=episode_start, deterministic=True
        )
        actions[:] = np.asarray(action, dtype=np.float32).reshape(N, 1)
        episode_start[:] = False
        term = np.zeros(N, dtype=bool)
        trunc = np.zeros(N, dtype=bool)
        for (env, _, _), sl in zip(envs, slices, strict=True):
            if not active[sl].any():
                continue  # every episode of this group has ended: its rows are not read
            o, _, te, tr, info = env.step(actions[sl])
            obs[sl] = o
            term[sl], trunc[sl] = te, tr
            state_rec[k, sl] = info["state"]
            command_rec[k, sl] = info["command"]
            target_rec[k, sl] = info["target"]
            torque_rec[k, sl] = info["torque"]
            w_rec[k, sl] = info["w"]
        if observer is not None:
            w1, w_rate, w3 = observer.update(obs, torque_rec[k])
            est_rec[k] = np.stack([w1, w_rate, w3], axis=1)[keep_rows]
        obs_rec[k] = obs[keep_rows]
        steps[active] += 1
        ended = active & (term | trunc)
        terminated[ended] = term[ended]
        active &= ~ended
        if not active.any():
            break

    out = []
    for j, scenario in enumerate(scenarios):
        n, seeds = per_scenario[j]
        rows = np.flatnonzero(owner_arr == j)
        metrics = {name: np.full(n, math.nan) for name in METRICS}
        traces: dict[int, EpisodeTrace] = {}
        for r in rows:
            T = int(steps[r])
            trace = EpisodeTrace(
                dt=dt,
                state=state_rec[:T, r],
                command=command_rec[:T, r],
                target=target_rec[:T, r],
                torque=torque_rec[:T, r],
                w=w_rec[:T, r],
                terminated=bool(terminated[r]),
                torque_limit=limit,
                horizon=horizon,
                command0=float(command0[r]),
                theta2_limit=theta2_limit,
            )
            i = int(order_arr[r])
            for name, value in episode_metrics(trace).items():
                metrics[name][i] = value
            if i in keep:
                traces[i] = trace
        result = EpisodeSet(
            scenario=scenario.name,
            policy=labels[0],
            source=labels[1],
            train_seed=labels[2],
            episode=np.arange(n),
            seed=seeds,
            steps=np.zeros(n, dtype=int),
            metrics=metrics,
            traces=traces,
        )
        result.steps[order_arr[rows]] = steps[rows]
        for jj, r in enumerate(keep_rows):
            if owner_arr[r] != j:
                continue
            T = int(steps[r])
            result.observations[int(order_arr[r])] = obs_rec[:T, jj].copy()
            if observer is not None:
                result.estimates[int(order_arr[r])] = est_rec[:T, jj].copy()
        out.append(result)
    return out


@dataclass(frozen=True)
class Shard:
    """One evaluation job: one policy source on one lockstep chunk of scenarios.

    Everything the episodes depend on is here (the scenarios carry their
    seeds), so a shard gives the same episodes in any process.

    Attributes
    ----------
    spec : PolicySpec
    index : int
        Which of ``spec.sources``.
    scenarios : tuple of Scenario
        Run together by :func:`run_lockstep`.
    episodes : int or None
    keep : tuple of int
    estimates : bool
    """

    spec: PolicySpec
    index: int
    scenarios: tuple[Scenario, ...]
    episodes: int | None = None
    keep: tuple[int, ...] = ()
    estimates: bool = False

    @property
    def name(self) -> str:
        first = self.scenarios[0]
        where = first.family if first.family and len(self.scenarios) > 1 else first.name
        more = f" (+{len(self.scenarios) - 1})" if len(self.scenarios) > 1 else ""
        return f"{self.spec.label}[{self.index}] / {where}{more}"


def run_shard(shard: Shard) -> list[EpisodeSet]:
    """Play a shard (one :func:`run_lockstep`): its EpisodeSets, one per scenario."""
    if shard.spec.kind == "agent":
        import torch

        torch.set_num_threads(1)  # as furuta evaluate: small MLPs, one thread per worker
    src = PolicySource(shard.spec, shard.index)
    return run_lockstep(
        src.for_env,
        list(shard.scenarios),
        shard.episodes,
        keep=list(shard.keep),
        estimates=shard.estimates,
        labels=(shard.spec.label, src.source, src.train_seed),
    )


def plan_shards(
    specs: Sequence[PolicySpec],
    scenarios: Sequence[Scenario],
    episodes: int | None = None,
    *,
    keep: Sequence[int] = (),
    estimates: bool = False,
    keep_in: Sequence[str] | None = None,
) -> tuple[list[Shard], list[list[tuple[int, int]]]]:
    """The shards of :func:`evaluate`, and where each scenario's result comes from.

    Returns ``(shards, where)``: ``where[k][j]`` is ``(shard, position)`` of
    scenario ``j`` for the k-th source (:func:`sources_of` order), or
    ``(-1, -1)`` where the policy is for another task (:func:`plays`: a
    swing-up policy plays only the swing-up scenarios, a holding policy only
    the others). Scenarios with equal :meth:`Scenario.key` and episode count
    are played once per source. ``keep_in``: keep the traces of ``keep`` only in the
    shards that play one of these scenarios (None: in every shard).
    """
    sources = [(spec, i) for spec in specs for i in range(len(spec.sources))]
    position = {s.name: j for j, s in enumerate(scenarios)}
    shards: list[Shard] = []
    where: list[list[tuple[int, int]]] = []

    def count(s: Scenario) -> int:
        return s.episodes if episodes is None else episodes

    tasks = {spec.label: [s for s in scenarios if plays(spec, s)] for spec in specs}
    for spec, i in sources:
        done: dict[str, tuple[int, int]] = {}
        row: list[tuple[int, int]] = [(-1, -1)] * len(scenarios)  # (-1, -1): not played
        for chunk in _lockstep_chunks(tasks[spec.label], episodes):
            todo: list[Scenario] = []
            for scenario in chunk:
                key = f"{scenario.key()}|{count(scenario)}"
                if key not in done and all(f"{t.key()}|{count(t)}" != key for t in todo):
                    todo.append(scenario)
            if todo:
                fewest = min(count(s) for s in todo)
                for p, scenario in enumerate(todo):
                    done[f"{scenario.key()}|{count(scenario)}"] = (len(shards), p)
                shards.append(
                    Shard(
                        spec,
                        i,
                        tuple(todo),
                        episodes,
                        tuple(k for k in sorted({int(k) for k in keep}) if k < fewest)
                        if keep_in is None or any(t.name in keep_in for t in todo)
                        else (),
                        estimates,
                    )
                )
            for scenario in chunk:
                row[position[scenario.name]] = done[f"{scenario.key()}|{count(scenario)}"]
        where.append(row)
    return shards, where


def evaluate(
    specs: Sequence[PolicySpec],
    scenarios: Sequence[Scenario],
    episodes: int | None = None,
    *,
    keep: Sequence[int] = (),
    estimates: bool = False,
    progress: bool = True,
    executor: Any = None,
    cache: Any = None,
    keep_in: Sequence[str] | None = None,
) -> list[EpisodeSet]:
    """Every source of every policy on every scenario of its task, as shards run by ``executor``.

    A policy plays the scenarios of its task (:func:`plays`): the swing-up
    policies (``swingup``, agents trained on FurutaSwingUp-v0) the swing-up
    scenarios, the others the holding and navigation ones.
    A shard (:class:`Shard`, :func:`plan_shards`) is one source on one
    scenario, or on the levels of a family played in lockstep
    (:func:`run_lockstep`). Scenarios with equal :meth:`Scenario.key` (a
    family's nominal level and ``operator``) are played once per source and
    the result shared. The shards are the same whatever runs them, and each
    one's episodes depend on the shard alone, so every executor gives the
    same episodes bit for bit. A progress bar (tqdm, on stderr) counts the
    shards.

    Parameters
    ----------
    specs : sequence of PolicySpec
    scenarios : sequence of Scenario
    episodes : int, optional
        Episodes per scenario (default: each scenario's own).
    keep, estimates
        As in :func:`run_episodes`, for every pair.
    progress : bool
        Show the progress bar.
    executor : experiments.run.executors.Executor, optional
        Runs the shards (default: one after the other, here). A process or
        Ray executor needs picklable policies: baselines and run directories
        are; custom policy objects must be.
    cache : experiments.run.shard_cache.ShardCache, optional
        Shards found there are loaded, not played; each shard played is saved
        there as soon as it is done (so a killed run loses none it finished).
    keep_in : sequence of str, optional
        Keep the traces only where these scenarios are played (:func:`plan_shards`):
        ``furuta compare`` keeps episode 0 of the scenarios its figures draw, not of
        every scenario (memory).

    Returns
    -------
    list of EpisodeSet
        In order of sources, then scenarios (the ones each plays).
    """
    import dataclasses

    from experiments.run.executors import Job, SequentialExecutor

    shards, where = plan_shards(
        specs, scenarios, episodes, keep=keep, estimates=estimates, keep_in=keep_in
    )
    results: list[Any] = [None] * len(shards)
    todo = []
    for k, shard in enumerate(shards):
        results[k] = cache.load(shard) if cache is not None else None
        if results[k] is None:
            todo.append(k)
    jobs = [Job(shards[k].name, run_shard, (shards[k],)) for k in todo]
    executor = executor or SequentialExecutor()
    played = executor.map(jobs, desc="evaluate", progress=progress)
    for k, result in zip(todo, played, strict=True):
        results[k] = result
        if cache is not None:
            cache.save(shards[k], result)
    out: list[EpisodeSet] = []
    for row in where:
        for scenario, (k, p) in zip(scenarios, row, strict=True):
            if k < 0:  # the policy is for another task (plays)
                continue
            result = results[k][p]
            if result.scenario != scenario.name:
                result = dataclasses.replace(result, scenario=scenario.name)
            out.append(result)
    return out


#: at most this many episodes are stepped in lockstep (memory: ~130 kB per Nav episode)
LOCKSTEP_EPISODES = 1200


def _lockstep_chunks(scenarios: Sequence[Scenario], episodes: int | None) -> list[list[Scenario]]:
    """Scenarios to run together: the levels of one family (same env, control rate and torque
    limit, same episode count), in chunks of at most :data:`LOCKSTEP_EPISODES` episodes; every
    other scenario alone."""
    chunks: list[list[Scenario]] = []
    by_family: dict[str, list[Scenario]] = {}
    for s in scenarios:
        if s.family is None:
            chunks.append([s])
        else:
            if s.family not in by_family:
                by_family[s.family] = []
                chunks.append(by_family[s.family])
            by_family[s.family].append(s)
    out = []
    for chunk in chunks:
        n = max(s.episodes for s in chunk) if episodes is None else episodes
        size = max(1, LOCKSTEP_EPISODES // n)
        out += [chunk[i : i + size] for i in range(0, len(chunk), size)]
    return out
