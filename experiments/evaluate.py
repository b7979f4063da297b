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
(:mod:`experiments.stats`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from experiments.scenarios import Scenario
from furuta_gym.metrics import METRICS, EpisodeTrace, episode_metrics

__all__ = [
    "EpisodeSet",
    "PolicySource",
    "PolicySpec",
    "evaluate",
    "parse_policy",
    "run_episodes",
    "sources_of",
    "training_mismatches",
]


@dataclass(frozen=True)
class PolicySpec:
    """A policy to evaluate: a label and one source per training seed.

    Attributes
    ----------
    label : str
        Its name in the results (``hinf``, ``ppo``...).
    kind : {"baseline", "agent"}
    sources : tuple of str
        The baseline's name, or the run directories (one per training seed).
    """

    label: str
    kind: str
    sources: tuple[str, ...]

    def describe(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "label": self.label,
            "kind": self.kind,
            "sources": list(self.sources),
        }
        if self.kind == "agent":
            out["runs"] = [_run_summary(Path(s)) for s in self.sources]
        return out


def _run_summary(path: Path) -> dict[str, Any]:
    """What results.json records of a trained run: its directory and metadata.json."""
    import json

    meta_path = path / "metadata.json"
    try:
        meta = json.loads(meta_path.read_text())
    except (OSError, ValueError):
        meta = None
    return {"path": str(path), "metadata": meta}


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
    from experiments.policies import BASELINES

    text = text.strip()
    if not text:
        raise ValueError("empty policy")
    if text in BASELINES:
        return PolicySpec(text, "baseline", (text,))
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

    def for_env(self, env: Any) -> Any:
        """The policy, built for ``env``'s control period and torque limit (baselines) or
        the loaded agent (reset)."""
        if self.spec.kind == "baseline":
            from experiments.policies import make_policy

            return make_policy(self.source, env)
        policy = self.load()
        policy.reset()
        return policy


def training_mismatches(specs: Iterable[PolicySpec], scenarios: Iterable[Scenario]) -> list[str]:
    """Where a learned policy is evaluated on settings it did not train with.

    Every policy is evaluated on the scenario's env, whatever it trained on
    (that is the fair comparison); this lists, for the report, the agents
    whose training env had another control period, torque limit or
    observation (``privileged``) than a scenario's, since their actions then
    mean something else than in training.
    """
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
                    out.append(f"{spec.sources[i]} on {s.name}: " + "; ".join(problems))
    return out


def sources_of(specs: Iterable[PolicySpec]) -> list[PolicySource]:
    """Every (spec, source) pair, in order."""
    return [PolicySource(s, i) for s in specs for i in range(len(s.sources))]


@dataclass
class EpisodeSet:
    """The episodes of one policy source in one scenario.

    Attributes
    ----------
    scenario : str
    policy : str
        The PolicySpec label.
    source : str
        The baseline name or run directory.
    train_seed : int or None
    episode : ndarray (n,) of int
        Episode indices i (seeds ``scenario.seed + i``).
    seed : ndarray (n,) of int
    steps : ndarray (n,) of int
        Steps played.
    metrics : dict of str -> ndarray (n,)
        Every metric of METRICS per episode.
    traces : dict of int -> EpisodeTrace
        The traces of the kept episodes (by episode index).
    estimates : dict of int -> ndarray (T, 3)
        The disturbance observer's (ŵ1, ŵ, ŵ3) of the kept episodes, when asked.
    observations : dict of int -> ndarray (T, 5)
        The observations after each step of the kept episodes.
    """

    scenario: str
    policy: str
    source: str
    train_seed: int | None
    episode: np.ndarray
    seed: np.ndarray
    steps: np.ndarray
    metrics: dict[str, np.ndarray]
    traces: dict[int, EpisodeTrace] = field(default_factory=dict)
    estimates: dict[int, np.ndarray] = field(default_factory=dict)
    observations: dict[int, np.ndarray] = field(default_factory=dict)


def run_episodes(
    make: Callable[[Any], Any],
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
        ``make(env) -> policy``; the policy has SB3's batched ``predict`` and ``reset``.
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
    from gymnasium.vector import AutoresetMode

    from furuta_gym.vector import FurutaVectorEnv

    groups = scenario.episode_groups(episodes)
    n = sum(len(idx) for _, idx in groups)
    keep = sorted({int(k) for k in keep})
    if any(k < 0 or k >= n for k in keep):
        raise ValueError(f"keep must list episode indices in [0, {n}), got {keep}")
    horizon = scenario.max_episode_steps
    seeds = scenario.episode_seeds(n)
    envs = []
    for options, idx in groups:
        env = FurutaVectorEnv(
            len(idx),
            scenario.task,
            max_episode_steps=horizon,
            autoreset_mode=AutoresetMode.NEXT_STEP,
            **options,
        )
        envs.append(env)
    dts = {e.config.dt for e in envs}
    limits = {e.config.torque_limit for e in envs}
    if len(dts) != 1 or len(limits) != 1:  # pragma: no cover - scenarios never do this
        raise ValueError("every episode group of a scenario needs one control rate and limit")
    dt, limit = dts.pop(), limits.pop()
    order = np.concatenate([idx for _, idx in groups])  # row r plays episode order[r]
    slices = []
    start = 0
    for _, idx in groups:
        slices.append(slice(start, start + len(idx)))
        start += len(idx)

    state_rec = np.zeros((horizon, n, 4))
    command_rec = np.zeros((horizon, n))
    target_rec = np.zeros((horizon, n))
    torque_rec = np.zeros((horizon, n))
    w_rec = np.zeros((horizon, n))
    keep_rows = np.array([int(np.flatnonzero(order == k)[0]) for k in keep], dtype=int)
    obs_size = envs[0].single_observation_space.shape[0]  # 5, or 7 for FurutaSwingUp-v0
    obs_rec = np.zeros((horizon, len(keep_rows), obs_size))
    est_rec = np.zeros((horizon, len(keep_rows), 3))

    obs = np.zeros((n, obs_size), dtype=np.float32)
    for env, sl, (_, idx) in zip(envs, slices, groups, strict=True):
        o, _ = env.reset(seed=[int(s) for s in seeds[idx]])
        obs[sl] = o
    command0 = obs[:, 4].astype(np.float64)  # the switches at reset: they act during step 1
    theta2_limits = {e.config.theta2_limit for e in envs}
    if len(theta2_limits) != 1:  # pragma: no cover - scenarios never do this
        raise ValueError("every episode group of a scenario needs one theta2_limit")
    theta2_limit = theta2_limits.pop()
    policy = make(envs[0])
    policy.reset()
    observer = None
    if estimates:
        from baselines.observer import DisturbanceObserver

        observer = DisturbanceObserver(dt=dt)
        observer.update(obs, np.zeros(n))
    steps = np.zeros(n, dtype=int)
    terminated = np.zeros(n, dtype=bool)
    active = np.ones(n, dtype=bool)
    episode_start = np.ones(n, dtype=bool)
    state = None
    actions = np.zeros((n, 1), dtype=np.float32)
    for k in range(horizon):
        action, state = policy.predict(
            obs, state=state, episode_start=episode_start, deterministic=True
        )
        actions[:] = np.asarray(action, dtype=np.float32).reshape(n, 1)
        episode_start[:] = False
        term = np.zeros(n, dtype=bool)
        trunc = np.zeros(n, dtype=bool)
        for env, sl in zip(envs, slices, strict=True):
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

    metrics = {name: np.full(n, math.nan) for name in METRICS}
    traces: dict[int, EpisodeTrace] = {}
    for r in range(n):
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
        for name, value in episode_metrics(trace).items():
            metrics[name][r] = value
        if order[r] in keep:
            traces[int(order[r])] = trace
    rank = np.argsort(order)  # back to episode order
    out = EpisodeSet(
        scenario=scenario.name,
        policy=labels[0],
        source=labels[1],
        train_seed=labels[2],
        episode=order[rank],
        seed=seeds[order[rank]],
        steps=steps[rank],
        metrics={name: v[rank] for name, v in metrics.items()},
        traces=traces,
    )
    for j, r in enumerate(keep_rows):
        T = int(steps[r])
        out.observations[int(order[r])] = obs_rec[:T, j].copy()
        if observer is not None:
            out.estimates[int(order[r])] = est_rec[:T, j].copy()
    for env in envs:
        env.close()
    return out


def evaluate(
    specs: Sequence[PolicySpec],
    scenarios: Sequence[Scenario],
    episodes: int | None = None,
    *,
    keep: Sequence[int] = (),
    estimates: bool = False,
    progress: bool = True,
) -> list[EpisodeSet]:
    """Every source of every policy on every scenario (one :func:`run_episodes` each).

    Scenarios with equal :meth:`Scenario.key` (a family's nominal level and
    ``operator``) are played once per source and the result shared. A
    progress bar (tqdm, on stderr) counts the (source, scenario) pairs.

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

    Returns
    -------
    list of EpisodeSet
        In order of sources, then scenarios.
    """
    import dataclasses

    from tqdm.auto import tqdm

    sources = sources_of(specs)
    out: list[EpisodeSet] = []
    bar = tqdm(
        total=len(sources) * len(scenarios), desc="evaluate", unit="run", disable=not progress
    )
    try:
        for src in sources:
            done: dict[str, EpisodeSet] = {}
            for scenario in scenarios:
                n = scenario.episodes if episodes is None else episodes
                bar.set_postfix_str(f"{src.spec.label} / {scenario.name}", refresh=False)
                key = f"{scenario.key()}|{n}"
                if key in done:
                    result = dataclasses.replace(done[key], scenario=scenario.name)
                else:
                    result = run_episodes(
                        src.for_env,
                        scenario,
                        n,
                        keep=[k for k in keep if k < n],
                        estimates=estimates,
                        labels=(src.spec.label, src.source, src.train_seed),
                    )
                    done[key] = result
                out.append(result)
                bar.update()
    finally:
        bar.close()
    return out
