"""Hyperparameter search with Optuna: :func:`tune`.

A study samples hyperparameters for one algorithm on one env, trains each trial
with :func:`agents.train` on a short budget (``TuneConfig.timesteps``), scores
it on a *validation* set of seeded episodes, and writes the best trial's
hyperparameters as a zoo-format file that ``furuta train --hyperparams`` reads.

Search spaces
    rl_zoo3's conventions (``hyperparams_opt``): one sampler per algorithm
    (:data:`SAMPLERS`), categorical choices for sizes and frequencies, log-uniform
    learning rates, ``one_minus_gamma`` and ``one_minus_gae_lambda`` for the
    on-policy discounts, named network sizes (``tiny``/``small``/``medium``/``big``),
    ``gradient_steps = train_freq`` off-policy, TQC's ``n_quantiles`` and
    ``top_quantiles_to_drop_per_net``. Adapted here: ranges suited to a 100 Hz
    plant (discounts up to 0.999), gSDE and ``log_std_init`` for the on-policy
    and SAC-like algorithms, a constant or linear learning rate. A sampler
    returns the trial's values in the zoo's file format (``policy_kwargs`` as a
    ``dict(...)`` string, ``lin_<x>`` schedules), laid over the base entry of
    the shipped file (``agents/hyperparams/<algo>.yml``, or ``hyperparams``).
Validation score (maximized)
    :func:`validation_score`: the protocol's score
    (:func:`furuta_gym.metrics.protocol_score`: falls first, then episodes not
    navigated (protocol v3: not held, or on a scenario with commands a disk
    that did not follow them; without commands the same as not held), then
    tracking and the steady pendulum angle) as one number,
    ``-((n + 1)·falls + not_navigated + cost)`` over the n validation episodes. The
    cost in [0, 1] is the mean per-episode :func:`episode_cost`: for a survivor
    the mean of x / (x + x_ref) over steady RMS θ2, RMS tracking (when there is
    a target) and RMS torque, with x_ref in :data:`REFERENCE` (about the H∞
    baseline's values, so a cost near 0.5 is its level); for a fall
    0.5 + 0.5·RMS θ2/θ2_lim (the missing steps at θ2_lim), so that among
    policies that fall as often, falling later and nearer upright scores
    better (a slope for the search while every trial falls). One more fall
    always scores worse, whatever the other metrics; a fall never improves a
    metric. On FurutaSwingUp-v0 the swing-up protocol
    (:func:`furuta_gym.metrics.swingup_score`) instead:
    ``-((n + 1)·not_swung_up + falls + cost)`` with :func:`swingup_episode_cost`
    (time to upright and work against :data:`SWINGUP_REFERENCE`, the
    ``swingup`` baseline's; 0.5 + 0.5·(1 − uptime) for an episode not swung up).
Seeds
    Validation episodes use seeds from :data:`VALIDATION_SEED` upwards; the
    trial's training seeds (``seed + i``, i < n_envs) and the periodic-
    evaluation seeds of training (``TrainConfig.eval_seed + i``) must not meet
    them, nor any range in ``TuneConfig.forbidden_seeds`` (the evaluation
    scenarios: ``furuta tune`` passes them). :func:`check_seeds` asserts it
    before any trial.
Pruning
    Each trial is scored ``n_evaluations`` times, evenly over its budget, and
    reports each score to Optuna; the median pruner stops a trial whose score
    is below the median of earlier trials at the same step (after
    ``n_startup_trials`` trials, and not in the first third of the budget).
    A trial whose sampled settings SB3 rejects, or whose training diverges
    (NaN), is pruned too, with the reason in its ``error`` attribute.
Storage and workers
    An Optuna storage: a journal file (default ``runs/tune/<study>.journal``)
    or an RDB URL (``sqlite:///tune.db``...). Several workers (``n_jobs``
    processes, or more commands with ``resume``) share one study; the study
    stops at ``n_trials`` finished (complete or pruned) trials between them:
    a worker takes the next trial only while fewer are finished or running,
    and a trial that turns out to be surplus (two workers asking at once) is
    failed before it samples anything, so no trial is run twice. ``resume``
    continues a study; trials left running by a killed worker of this machine
    are failed and their parameters queued again.
"""

from __future__ import annotations

import contextlib
import json
import math
import multiprocessing
import os
import shutil
import socket
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from stable_baselines3.common.callbacks import BaseCallback

from agents.config import TrainConfig, portable_path
from agents.errors import ConfigError
from agents.hyperparams import ALGOS, default_file, read_entry, resolve
from furuta_gym.policy import Policy
from furuta_gym.runinfo import atomic_write, provenance
from furuta_gym.safeio import short
from furuta_gym.tasks import HOLD, SWINGUP, Task

__all__ = [
    "REFERENCE",
    "SAMPLERS",
    "SWINGUP_REFERENCE",
    "VALIDATION_SEED",
    "TuneConfig",
    "TuneResult",
    "ValidationSet",
    "check_seeds",
    "episode_cost",
    "not_success_text",
    "open_storage",
    "swingup_episode_cost",
    "tune",
    "validation_score",
    "write_best",
]

#: First seed of the validation episodes (the evaluation scenarios use 100 000-400 000 + i,
#: training small seeds, training's periodic evaluation 10 000 + i).
VALIDATION_SEED = 500_000
#: Scales x_ref of the validation cost: about the H∞ observer controller's (16) values on
#: the validation episodes (steady RMS θ2 0.04° on hold, 0.17-0.19° on pulses and operator;
#: operator RMS tracking 18.3°; RMS torque 0.0013-0.0055 N·m), so a cost near 0.5 is its level.
REFERENCE = {
    "steady_rms_theta2": 0.1,  # deg, after the settling time (furuta_gym.metrics)
    "rms_tracking": 18.0,  # deg (NaN without a target: left out)
    "rms_torque": 0.004,  # N·m
}
#: x_ref of the swing-up validation cost: about the swingup baseline's nominal time to upright
#: (2.84 s) and work (1.86 J)
SWINGUP_REFERENCE = {"time_to_upright": 2.8, "work": 1.9}
TUNE_DIR = Path("runs") / "tune"


# --------------------------------------------------------------------------- validation
@dataclass(frozen=True)
class ValidationSet:
    """Seeded validation episodes: episode i is ``env_id`` with ``options``, seed ``seed + i``.

    Parameters
    ----------
    name : str
        For reports (``"hold-validation"``...).
    env_id : str
        A Furuta env id.
    options : dict
        Env options (FurutaConfig fields).
    episodes : int
        Number of episodes.
    seed : int
        First seed.
    """

    name: str
    env_id: str
    options: dict[str, Any]
    episodes: int
    seed: int

    @property
    def seeds(self) -> range:
        return range(self.seed, self.seed + self.episodes)


def episode_cost(metrics: dict[str, float]) -> float:
    """One episode's cost in [0, 1]: for a survivor the mean of x/(x + x_ref) (module doc);
    for a fall 0.5 + 0.5·RMS θ2/θ2_lim, RMS θ2 counting the missing steps at θ2_lim
    (:mod:`furuta_gym.metrics`), so a later fall costs less than an early one. Falls are
    counted apart in :func:`validation_score`, so this only orders policies that fall as
    often: it gives the search a slope while every trial still falls."""
    from furuta_gym.metrics import THETA2_LIMIT

    if metrics["fell"]:
        share = metrics["rms_theta2"] / math.degrees(THETA2_LIMIT)
        return float(0.5 + 0.5 * min(max(share, 0.0), 1.0))
    terms = [
        metrics[k] / (metrics[k] + ref)
        for k, ref in REFERENCE.items()
        if not math.isnan(metrics[k])
    ]
    return float(np.mean(terms)) if terms else 0.0


def swingup_episode_cost(metrics: dict[str, float]) -> float:
    """One swing-up episode's cost in [0, 1]: swung up, the mean of x/(x + x_ref) over the
    time to upright and the work (:data:`SWINGUP_REFERENCE`); otherwise 0.5 + 0.5·(1 −
    uptime), so that among policies that swing up as often, being up for longer scores
    better (a slope for the search while no trial swings up yet)."""
    if not metrics["swung_up"]:
        uptime = metrics["uptime"]
        return float(0.5 + 0.5 * (1.0 - min(max(uptime, 0.0), 1.0)))
    terms = [metrics[k] / (metrics[k] + ref) for k, ref in SWINGUP_REFERENCE.items()]
    return float(0.5 * np.mean(terms))


def validation_score(episodes: Sequence[dict[str, float]], task: Task = HOLD) -> dict[str, float]:
    """The validation score of a policy from its episodes' metrics (maximized).

    The protocol's score (:func:`furuta_gym.metrics.protocol_score`: fall rate,
    then not-navigated rate, then tracking and steady θ2) made one number for
    Optuna: ``-((n + 1)·falls + not_navigated + cost)`` over the n episodes, so
    one more fall always scores worse whatever else changes, then one more
    episode not navigated (protocol v3; on FurutaHold-v0, without commands,
    the same as not held), then the mean :func:`episode_cost` (in [0, 1]),
    which also weighs the effort.

    With ``task="swingup"`` (FurutaSwingUp-v0) the swing-up protocol instead:
    ``-((n + 1)·not_swung_up + falls + cost)`` with :func:`swingup_episode_cost`
    (a fall is never swung up, so one more episode not swung up always scores
    worse).

    Parameters
    ----------
    episodes : sequence of dict
        :func:`agents.evaluation.evaluate`'s metrics, all validation sets pooled.
    task : {"hold", "nav", "swingup"}
        The validation env's task.

    Returns
    -------
    dict
        ``score``, ``falls``, ``not_navigated`` and ``not_held`` (counts),
        ``fall_rate``, ``navigated_rate``, ``held_rate``, ``cost`` and
        ``episodes``; on the swing-up also
        ``not_swung_up`` (count) and ``swung_up_rate``.
    """
    from furuta_gym.metrics import protocol_score

    if not episodes:
        raise ValueError("no validation episodes")
    n = len(episodes)
    swing = task == SWINGUP
    fall_rate, not_nav_rate, _, _ = protocol_score(episodes)
    not_held_rate = float(np.mean([1.0 - float(e["held"]) for e in episodes]))
    falls, not_held = round(fall_rate * n), round(not_held_rate * n)
    not_nav = round(not_nav_rate * n)
    cost = float(np.mean([(swingup_episode_cost if swing else episode_cost)(e) for e in episodes]))
    if not math.isfinite(cost):
        raise ValueError("a validation metric is not finite")
    out = {
        "falls": float(falls),
        "not_navigated": float(not_nav),
        "not_held": float(not_held),
        "fall_rate": fall_rate,
        "navigated_rate": 1.0 - not_nav_rate,
        "held_rate": 1.0 - not_held_rate,
        "cost": cost,
        "episodes": float(n),
    }
    if not swing:
        return {"score": -((n + 1) * falls + not_nav + cost), **out}
    not_up_rate = protocol_score(episodes, SWINGUP)[0]
    not_up = round(not_up_rate * n)
    out.update(not_swung_up=float(not_up), swung_up_rate=1.0 - not_up_rate)
    return {"score": -((n + 1) * not_up + falls + cost), **out}


def _evaluate(policy: Policy, validation: Sequence[ValidationSet]) -> dict[str, float]:
    from agents.evaluation import evaluate
    from furuta_gym import ENV_IDS

    episodes: list[dict[str, float]] = []
    for v in validation:
        episodes += evaluate(policy, v.env_id, v.options, n_episodes=v.episodes, seed=v.seed)
    tasks = {SWINGUP if ENV_IDS[v.env_id][0] == SWINGUP else HOLD for v in validation}
    if len(tasks) != 1:
        raise ConfigError("the validation sets mix the swing-up task with the holding ones")
    return validation_score(episodes, tasks.pop())


# --------------------------------------------------------------------------- search spaces
class _Code(str):
    """A value written unquoted in a ``dict(...)`` string (``nn.Tanh``)."""


def _dict_text(mapping: dict[str, Any]) -> str:
    """``{"net_arch": [64], "activation_fn": _Code("nn.Tanh")}`` -> ``dict(net_arch=[64], ...)``."""

    def text(v: Any) -> str:
        if isinstance(v, _Code):
            return str(v)
        if isinstance(v, dict):
            return _dict_text(v)
        return repr(v)

    return "dict(" + ", ".join(f"{k}={text(v)}" for k, v in mapping.items()) + ")"


ON_POLICY_NETS = {"tiny": [64], "small": [64, 64], "medium": [256, 256]}
OFF_POLICY_NETS = {"small": [64, 64], "medium": [256, 256], "big": [400, 300]}
ACTIVATIONS = {"tanh": "nn.Tanh", "relu": "nn.ReLU"}


def _learning_rate(trial: Any, low: float, high: float) -> float | str:
    lr = trial.suggest_float("learning_rate", low, high, log=True)
    schedule = trial.suggest_categorical("lr_schedule", ["constant", "linear"])
    return f"lin_{lr:.6g}" if schedule == "linear" else float(f"{lr:.6g}")


def _sde(trial: Any, out: dict[str, Any], policy_kwargs: dict[str, Any]) -> None:
    """gSDE (the zoo's choice for continuous control) and the initial log std."""
    policy_kwargs["log_std_init"] = round(trial.suggest_float("log_std_init", -3.0, 0.0), 4)
    if trial.suggest_categorical("use_sde", [False, True]):
        out["use_sde"] = True
        out["sde_sample_freq"] = trial.suggest_categorical("sde_sample_freq", [-1, 8, 32, 128])


def _on_policy(
    trial: Any, n_envs: int, timesteps: int, *, recurrent: bool = False
) -> dict[str, Any]:
    # Rollouts no longer than the trial's budget (fixed per study, so the choices are too).
    fits = [n for n in (64, 128, 256, 512, 1024) if n * n_envs <= timesteps] or [64]
    n_steps = trial.suggest_categorical("n_steps", fits)
    batch_size = trial.suggest_categorical("batch_size", [64, 128, 256, 512])
    gamma = 1.0 - trial.suggest_float("one_minus_gamma", 1e-4, 0.03, log=True)
    gae_lambda = 1.0 - trial.suggest_float("one_minus_gae_lambda", 1e-4, 0.1, log=True)
    net = trial.suggest_categorical("net_arch", list(ON_POLICY_NETS))
    activation = trial.suggest_categorical("activation_fn", list(ACTIVATIONS))
    layers = ON_POLICY_NETS[net]
    policy_kwargs: dict[str, Any] = {
        "net_arch": {"pi": layers, "vf": layers},
        "activation_fn": _Code(ACTIVATIONS[activation]),
    }
    out: dict[str, Any] = {
        "n_steps": n_steps,
        # A minibatch no larger than a rollout (the zoo leaves this as a TODO).
        "batch_size": min(batch_size, n_steps * n_envs),
        "gamma": round(gamma, 6),
        "gae_lambda": round(gae_lambda, 6),
        "learning_rate": _learning_rate(trial, 1e-5, 2e-3),
        "ent_coef": float(f"{trial.suggest_float('ent_coef', 1e-8, 0.1, log=True):.4g}"),
        "clip_range": trial.suggest_categorical("clip_range", [0.1, 0.2, 0.3, 0.4]),
        "n_epochs": trial.suggest_categorical("n_epochs", [1, 5, 10, 20]),
        "max_grad_norm": round(trial.suggest_float("max_grad_norm", 0.3, 2.0), 3),
    }
    if recurrent:
        policy_kwargs["lstm_hidden_size"] = trial.suggest_categorical(
            "lstm_hidden_size", [16, 32, 64]
        )
        policy_kwargs["enable_critic_lstm"] = trial.suggest_categorical(
            "enable_critic_lstm", [False, True]
        )
        policy_kwargs["shared_lstm"] = False
    _sde(trial, out, policy_kwargs)
    out["policy_kwargs"] = _dict_text(policy_kwargs)
    return out


def sample_ppo(trial: Any, n_envs: int, timesteps: int) -> dict[str, Any]:
    """PPO: the zoo's space, plus gSDE, log_std_init and the learning-rate schedule."""
    return _on_policy(trial, n_envs, timesteps)


def sample_ppo_lstm(trial: Any, n_envs: int, timesteps: int) -> dict[str, Any]:
    """RecurrentPPO: PPO's space plus the LSTM's size and whether the critic has one."""
    return _on_policy(trial, n_envs, timesteps, recurrent=True)


def sample_a2c(trial: Any, n_envs: int, timesteps: int) -> dict[str, Any]:
    """A2C: the zoo's space (short rollouts), plus gSDE and log_std_init."""
    gamma = 1.0 - trial.suggest_float("one_minus_gamma", 1e-4, 0.03, log=True)
    gae_lambda = 1.0 - trial.suggest_float("one_minus_gae_lambda", 1e-4, 0.1, log=True)
    net = trial.suggest_categorical("net_arch", ["small", "medium"])
    activation = trial.suggest_categorical("activation_fn", list(ACTIVATIONS))
    layers = ON_POLICY_NETS[net]
    policy_kwargs: dict[str, Any] = {
        "net_arch": {"pi": layers, "vf": layers},
        "activation_fn": _Code(ACTIVATIONS[activation]),
    }
    out: dict[str, Any] = {
        "n_steps": trial.suggest_categorical("n_steps", [8, 16, 32, 64, 128]),
        "gamma": round(gamma, 6),
        "gae_lambda": round(gae_lambda, 6),
        "learning_rate": _learning_rate(trial, 1e-5, 2e-3),
        "ent_coef": float(f"{trial.suggest_float('ent_coef', 1e-8, 0.1, log=True):.4g}"),
        "max_grad_norm": round(trial.suggest_float("max_grad_norm", 0.3, 2.0), 3),
    }
    _sde(trial, out, policy_kwargs)
    out["policy_kwargs"] = _dict_text(policy_kwargs)
    return out


def _off_policy(trial: Any, timesteps: int, *, tau: bool = True) -> dict[str, Any]:
    train_freq = trial.suggest_categorical("train_freq", [1, 4, 8, 16, 32])
    starts = trial.suggest_categorical("learning_starts", [0, 1000, 10000])
    out: dict[str, Any] = {
        "gamma": trial.suggest_categorical("gamma", [0.98, 0.99, 0.995, 0.998, 0.999]),
        "learning_rate": _learning_rate(trial, 1e-5, 1e-2),
        "batch_size": trial.suggest_categorical("batch_size", [64, 128, 256, 512]),
        "buffer_size": trial.suggest_categorical("buffer_size", [10_000, 100_000, 1_000_000]),
        # At most a quarter of the trial's budget spent before learning.
        "learning_starts": min(starts, timesteps // 4),
        "train_freq": train_freq,
        "gradient_steps": train_freq,  # as the zoo: one gradient step per env step
    }
    if tau:
        out["tau"] = trial.suggest_categorical("tau", [0.001, 0.005, 0.01, 0.02, 0.05])
    return out


def _entropy(trial: Any, out: dict[str, Any], policy_kwargs: dict[str, Any]) -> None:
    """SAC-like: automatic entropy towards a sampled target, optional gSDE."""
    out["ent_coef"] = "auto"
    out["target_entropy"] = trial.suggest_categorical("target_entropy", [-1.0, -3.0, -5.0])
    if trial.suggest_categorical("use_sde", [False, True]):
        out["use_sde"] = True
        policy_kwargs["log_std_init"] = round(trial.suggest_float("log_std_init", -4.0, 1.0), 4)


def sample_sac(trial: Any, n_envs: int, timesteps: int) -> dict[str, Any]:
    """SAC: the zoo's space (the net sizes, tau, train_freq), the entropy target, gSDE."""
    out = _off_policy(trial, timesteps)
    policy_kwargs: dict[str, Any] = {
        "net_arch": OFF_POLICY_NETS[trial.suggest_categorical("net_arch", list(OFF_POLICY_NETS))]
    }
    _entropy(trial, out, policy_kwargs)
    out["policy_kwargs"] = _dict_text(policy_kwargs)
    return out


def sample_tqc(trial: Any, n_envs: int, timesteps: int) -> dict[str, Any]:
    """TQC: SAC's space plus the quantiles per critic and how many top ones to drop."""
    out = _off_policy(trial, timesteps)
    n_quantiles = trial.suggest_int("n_quantiles", 5, 50)
    policy_kwargs: dict[str, Any] = {
        "net_arch": OFF_POLICY_NETS[trial.suggest_categorical("net_arch", list(OFF_POLICY_NETS))],
        "n_quantiles": n_quantiles,
    }
    out["top_quantiles_to_drop_per_net"] = trial.suggest_int(
        "top_quantiles_to_drop_per_net", 0, n_quantiles - 1
    )
    _entropy(trial, out, policy_kwargs)
    out["policy_kwargs"] = _dict_text(policy_kwargs)
    return out


def sample_crossq(trial: Any, n_envs: int, timesteps: int) -> dict[str, Any]:
    """CrossQ: SAC's space without tau (no target networks), the policy delay, a wider critic."""
    out = _off_policy(trial, timesteps, tau=False)
    out["policy_delay"] = trial.suggest_categorical("policy_delay", [1, 3, 5])
    pi = OFF_POLICY_NETS[trial.suggest_categorical("net_arch", ["small", "medium"])]
    width = trial.suggest_categorical("critic_width", [256, 512, 1024])
    policy_kwargs: dict[str, Any] = {"net_arch": {"pi": pi, "qf": [width, width]}}
    _entropy(trial, out, policy_kwargs)
    out["policy_kwargs"] = _dict_text(policy_kwargs)
    return out


def sample_td3(trial: Any, n_envs: int, timesteps: int) -> dict[str, Any]:
    """TD3 and DDPG: the zoo's space, action noise (normal, Ornstein-Uhlenbeck or none)."""
    out = _off_policy(trial, timesteps)
    net = trial.suggest_categorical("net_arch", list(OFF_POLICY_NETS))
    out["policy_kwargs"] = _dict_text({"net_arch": OFF_POLICY_NETS[net]})
    noise = trial.suggest_categorical("noise_type", ["normal", "ornstein-uhlenbeck", "none"])
    if noise != "none":
        out["noise_type"] = noise
        out["noise_std"] = round(trial.suggest_float("noise_std", 0.0, 1.0), 4)
    return out


#: algorithm -> sampler(trial, n_envs, timesteps) -> zoo-format entries
SAMPLERS: dict[str, Callable[[Any, int, int], dict[str, Any]]] = {
    "ppo": sample_ppo,
    "ppo_lstm": sample_ppo_lstm,
    "a2c": sample_a2c,
    "sac": sample_sac,
    "tqc": sample_tqc,
    "crossq": sample_crossq,
    "td3": sample_td3,
    "ddpg": sample_td3,
}
#: keys a sampler may set for noise; removed from the base entry when a trial samples "none"
_NOISE_KEYS = ("noise_type", "noise_std")


# --------------------------------------------------------------------------- configuration
@dataclass
class TuneConfig:
    """One study.

    Parameters
    ----------
    algo : str
        A key of :data:`agents.hyperparams.ALGOS` (and :data:`SAMPLERS`).
    env_id : str
        The env trials train on.
    validation : sequence of ValidationSet
        The validation episodes (``furuta tune`` uses the main scenarios of the
        env with validation seeds).
    n_trials : int
        Finished (complete or pruned) trials the study stops at, all workers together.
    timesteps : int, optional
        Training budget of each trial; None: a fifth of the base entry's n_timesteps.
    n_evaluations : int
        Validation scores per trial (evenly over its budget), reported for pruning.
    storage : str, optional
        A journal file path, or an RDB URL (``sqlite:///file.db``); None:
        ``runs/tune/<study_name>.journal``.
    study_name : str, optional
        Default ``<algo>-<env_id>``.
    resume : bool
        Continue the study in the storage (it must exist); otherwise it must not.
    seed : int
        Training seed of every trial (trials differ by hyperparameters only), and
        seed of the sampler.
    n_jobs : int
        Worker processes sharing the study.
    out : Path, optional
        The best hyperparameters, zoo format; None: ``runs/tune/<study_name>.yml``.
    hyperparams : Path, optional
        The base file whose entry the samples are laid over; None: the shipped one.
    env_kwargs : dict
        Training env options (over the entry's).
    residual : str, optional
        Tune a residual on this base (:data:`agents.bases.RESIDUALS`); its trials train and
        validate the sum, as ``furuta train --residual`` does.
    sampler : {"tpe", "random"}
    pruner : {"median", "none"}
    n_startup_trials : int
        Random trials before TPE models, and trials before the pruner prunes.
    forbidden_seeds : sequence of range
        Seeds validation must not use (the evaluation scenarios').
    progress_bar : bool
        A bar over trials with the best score so far.
    """

    algo: str
    env_id: str = "FurutaHold-v0"
    validation: Sequence[ValidationSet] = ()
    n_trials: int = 20
    timesteps: int | None = None
    n_evaluations: int = 4
    storage: str | None = None
    study_name: str | None = None
    resume: bool = False
    seed: int = 0
    n_jobs: int = 1
    out: Path | None = None
    hyperparams: Path | None = None
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    residual: str | None = None
    sampler: str = "tpe"
    pruner: str = "median"
    n_startup_trials: int = 5
    forbidden_seeds: Sequence[range] = ()
    progress_bar: bool = True

    @property
    def name(self) -> str:
        return self.study_name or f"{self.algo}-{self.env_id}"

    @property
    def storage_text(self) -> str:
        return self.storage or str(TUNE_DIR / f"{self.name}.journal")

    @property
    def out_path(self) -> Path:
        return Path(self.out) if self.out is not None else TUNE_DIR / f"{self.name}.yml"

    def base_file(self) -> Path:
        """The file whose entry the trials start from: ``--hyperparams``, or the shipped one."""
        return Path(self.hyperparams) if self.hyperparams else default_file(self.algo)

    def budget(self) -> int:
        """Training env steps per trial."""
        if self.timesteps is not None:
            return int(self.timesteps)
        return max(resolve(self.algo, self.env_id, self.base_file()).n_timesteps // 5, 1)

    def validate(self) -> None:
        """Check the fields and the seeds; :class:`ConfigError` naming the first bad one."""
        if self.storage is not None and not str(self.storage).strip():
            raise ConfigError(
                "storage (--storage) must be a journal file path or an RDB URL, got ''"
            )
        if self.algo not in ALGOS or self.algo not in SAMPLERS:
            raise ConfigError(f"unknown algorithm {self.algo!r}; valid: {', '.join(SAMPLERS)}")
        for name, minimum in (
            ("n_trials", 1),
            ("n_evaluations", 1),
            ("seed", 0),
            ("n_jobs", 1),
            ("n_startup_trials", 0),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
                raise ConfigError(f"{name} must be an integer >= {minimum}, got {short(value)}")
        if self.timesteps is not None and (
            isinstance(self.timesteps, bool) or not isinstance(self.timesteps, int)
        ):
            raise ConfigError(f"timesteps must be a positive integer, got {self.timesteps!r}")
        if self.sampler not in ("tpe", "random"):
            raise ConfigError(f"unknown sampler {self.sampler!r}; valid: tpe, random")
        if self.pruner not in ("median", "none"):
            raise ConfigError(f"unknown pruner {self.pruner!r}; valid: median, none")
        if not self.validation:
            raise ConfigError("no validation set")
        entry = resolve(self.algo, self.env_id, self.base_file())  # the base entry reads
        from agents.train import _env_config

        try:
            _env_config(self.env_id, {**entry.env_kwargs, **self.env_kwargs})
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"bad env options for {self.env_id}: {exc}") from None
        # the residual's name, and that it fits the env, as furuta train checks them
        TrainConfig(algo=self.algo, env_id=self.env_id, residual=self.residual).validate()
        budget = self.budget()
        if budget < self.n_evaluations:
            raise ConfigError(
                f"timesteps ({budget}) must be at least n_evaluations ({self.n_evaluations})"
            )
        check_seeds(self, n_envs=entry.n_envs)


def check_seeds(config: TuneConfig, n_envs: int) -> None:
    """Assert that the validation seeds meet no training, training-evaluation or forbidden seed.

    Raises
    ------
    ConfigError
        Naming the validation set and the range it overlaps.
    """
    train = TrainConfig(algo=config.algo)
    reserved = [
        ("the trials' training envs", range(config.seed, config.seed + n_envs)),
        (
            "training's periodic evaluation",
            range(train.eval_seed, train.eval_seed + train.n_eval_episodes),
        ),
        *(("an evaluation scenario", r) for r in config.forbidden_seeds),
    ]
    sets = list(config.validation)
    for i, v in enumerate(sets):
        if v.episodes < 1:
            raise ConfigError(f"validation set {v.name!r}: episodes must be >= 1")
        others = [(f"validation set {w.name!r}", w.seeds) for w in sets[i + 1 :]]
        for what, seeds in [*reserved, *others]:
            if _overlap(v.seeds, seeds):
                raise ConfigError(
                    f"validation set {v.name!r} (seeds {v.seeds.start}-{v.seeds.stop - 1}) "
                    f"overlaps the seeds of {what} ({seeds.start}-{seeds.stop - 1})"
                )


def _overlap(a: range, b: range) -> bool:
    return max(a.start, b.start) < min(a.stop, b.stop)


# --------------------------------------------------------------------------- storage
def open_storage(text: str) -> Any:
    """An Optuna storage: an RDB URL (``dialect://...``) or a journal file path.

    Raises
    ------
    ConfigError
        The URL cannot be opened or the journal's folder cannot be created.
    """
    import optuna

    if "://" in text:
        try:
            return optuna.storages.RDBStorage(text)
        except Exception as exc:  # SQLAlchemy's errors: bad dialect, unreachable server...
            raise ConfigError(
                f"cannot open storage {text!r}: {type(exc).__name__}: {exc}"
            ) from None
    from optuna.storages.journal import JournalFileBackend, JournalStorage

    path = Path(text)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        return JournalStorage(JournalFileBackend(str(path)))
    except OSError as exc:
        raise ConfigError(f"cannot open journal {path}: {exc.strerror or exc}") from None
    except ValueError as exc:  # json.JSONDecodeError: Optuna replays the journal here
        raise ConfigError(_damaged(path, exc)) from None


def _damaged(path: Any, exc: ValueError) -> str:
    """The one line for a journal with a line that is not Optuna's JSON."""
    detail = exc.msg if isinstance(exc, json.JSONDecodeError) else short(str(exc))
    return (
        f"cannot read journal {path}: a line is not a valid journal entry ({detail}); "
        "it was not written by Optuna, or was edited"
    )


def _fingerprint(config: TuneConfig) -> dict[str, Any]:
    """What a study's trials depend on: a resumed study must have the same."""
    return {
        "algo": config.algo,
        "env_id": config.env_id,
        "timesteps": config.budget(),
        "n_evaluations": config.n_evaluations,
        "seed": config.seed,
        "env_kwargs": config.env_kwargs,
        "residual": config.residual,
        "base_entry": read_entry(config.base_file(), config.env_id)[0],  # its content, not path
        "validation": [
            [v.name, v.env_id, v.options, v.episodes, v.seed] for v in config.validation
        ],
    }


def _json(value: Any) -> Any:
    return yaml.safe_load(yaml.safe_dump(value))  # tuples -> lists, as the storage returns


def _open_study(config: TuneConfig, *, create: bool) -> Any:
    import optuna

    storage = open_storage(config.storage_text)
    try:
        names = [s.study_name for s in optuna.get_all_study_summaries(storage)]
    except ValueError as exc:  # a damaged journal line, met while replaying
        raise ConfigError(_damaged(config.storage_text, exc)) from None
    exists = config.name in names
    fingerprint = _json(_fingerprint(config))
    if create and not config.resume:
        if exists:
            raise ConfigError(
                f"study {config.name!r} already exists in {config.storage_text}; continue it "
                "with --resume, or give another --study-name or --storage"
            )
        study = optuna.create_study(storage=storage, study_name=config.name, direction="maximize")
        study.set_user_attr("config", fingerprint)
        study.set_user_attr("provenance", _json(provenance()))
        return study
    if not exists:
        raise ConfigError(f"no study {config.name!r} in {config.storage_text} to resume")
    study = optuna.load_study(storage=storage, study_name=config.name)
    saved = study.user_attrs.get("config")
    if saved != fingerprint:
        diff = sorted(k for k in fingerprint if (saved or {}).get(k) != fingerprint[k])
        raise ConfigError(
            f"study {config.name!r} in {config.storage_text} was started with other settings "
            f"({', '.join(diff)} differ): resume it with the same options"
        )
    return study


# --------------------------------------------------------------------------- trials
def _finished_states() -> tuple[Any, ...]:
    from optuna.trial import TrialState

    return (TrialState.COMPLETE, TrialState.PRUNED)


def _active(study: Any) -> list[Any]:
    """Finished and running trials: what counts toward ``n_trials``."""
    from optuna.trial import TrialState

    return study.get_trials(
        deepcopy=False, states=(TrialState.COMPLETE, TrialState.PRUNED, TrialState.RUNNING)
    )


def _n_finished(study: Any) -> int:
    return len(study.get_trials(deepcopy=False, states=_finished_states()))


class _Surplus(Exception):
    """A trial asked for after the study had enough (failed before sampling)."""


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _fail_stale(study: Any) -> int:
    """Fail the running trials of dead workers of this machine; queue their parameters again."""
    from optuna.trial import TrialState

    host, failed = socket.gethostname(), 0
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        worker = t.user_attrs.get("worker") or {}
        if worker.get("host") != host or _alive(int(worker.get("pid", -1))):
            continue
        # Optuna has no public call to fail another process's trial; the storage's is stable.
        study._storage.set_trial_state_values(t._trial_id, state=TrialState.FAIL)
        failed += 1
        if t.params:
            study.enqueue_trial(t.params, user_attrs={"retry_of": t.number})
    return failed


class _ValidationCallback(BaseCallback):
    """SB3 callback: validation scores at evenly spaced steps, reported to the trial."""

    def __init__(
        self,
        trial: Any,
        config: TuneConfig,
        budget: int,
        env_kwargs: dict[str, Any],
        limit_observation: bool = False,
        residual_scale: float = 1.0,
    ) -> None:
        super().__init__()
        self.trial = trial
        self.config = config
        self.env_kwargs = env_kwargs
        self.limit_observation = limit_observation  # the trial's entry's (agents.residual)
        self.residual_scale = residual_scale
        self.freq = max(budget // config.n_evaluations, 1)
        self.next = self.freq
        self.scores: list[dict[str, float]] = []

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.next and len(self.scores) < self.config.n_evaluations:
            self.next += self.freq
            self.validate()
        return True

    def validate(self) -> None:
        import optuna

        from agents.policy import LoadedPolicy
        from agents.policy_format import ObsNormalization
        from agents.privileged import deployable
        from furuta_gym.observation import observation_options

        # As training's own evaluation: the live network, frozen observation statistics.
        vecnorm = self.model.get_vec_normalize_env()
        frozen = None if vecnorm is None else ObsNormalization.from_vecnormalize(vecnorm)
        # The trial's observation options (its entry's env_kwargs, then --env-kwargs) and
        # env (its raw observation size): the policy builds what the network sees itself.
        from agents.train import _env_config

        observation = observation_options(self.env_kwargs)
        env = _env_config(self.config.env_id, self.env_kwargs)
        # control.dt: the period of a filtered command (command_filter)
        meta = {"env_id": self.config.env_id, "control": {"dt": env.dt}}
        residual = None
        if self.config.residual is not None:
            from agents.residual import make_residual

            residual = make_residual(self.config.residual, dt=env.dt, torque_limit=env.torque_limit)
        model, frozen = deployable(self.model, frozen)  # a privileged critic's actor alone
        # limit_observation: the trial's own limit, which its base has here (column 1)
        limit = residual.torque_limit if residual is not None and self.limit_observation else None
        policy = LoadedPolicy(
            model,
            frozen,
            residual,
            meta,
            observation=observation,
            limit=limit,
            scale=self.residual_scale,
        )
        result = _evaluate(policy, self.config.validation)
        result["timesteps"] = int(self.num_timesteps)
        self.scores.append(result)
        self.trial.report(result["score"], step=int(self.num_timesteps))
        self.trial.set_user_attr("evaluations", self.scores)
        if self.config.pruner != "none" and self.trial.should_prune():
            raise optuna.TrialPruned(f"score {result['score']:.4f} at {self.num_timesteps} steps")


def _objective(config: TuneConfig, study: Any, budget: int, n_envs: int) -> Callable[[Any], float]:
    import optuna

    from agents.hyperparams import resolve
    from agents.train import train

    def objective(trial: Any) -> float:
        rank = sum(1 for t in _active(study) if t.number < trial.number) + 1
        if rank > config.n_trials:
            study.stop()
            raise _Surplus(f"trial {trial.number}: the study has {config.n_trials} trials")
        trial.set_user_attr("worker", {"host": socket.gethostname(), "pid": os.getpid()})
        sampled = SAMPLERS[config.algo](trial, n_envs, budget)
        trial.set_user_attr("hyperparams", sampled)
        started = time.perf_counter()
        tmp = Path(tempfile.mkdtemp(prefix=f"furuta-tune-{trial.number}-"))
        try:
            # The trial trains on exactly the entry a best trial would be written as.
            entry_file = tmp / "trial.yml"
            entry = _base_entry(config, sampled)
            atomic_write(entry_file, yaml.safe_dump({config.env_id: entry}, sort_keys=False))
            # the env options the trial trains with, merged as train merges them
            resolved = resolve(config.algo, config.env_id, entry_file)
            env_kwargs = {**resolved.env_kwargs}
            env_kwargs.update(config.env_kwargs)
            callback = _ValidationCallback(
                trial,
                config,
                budget,
                env_kwargs,
                resolved.limit_observation,
                resolved.residual_scale,
            )
            train(
                TrainConfig(
                    algo=config.algo,
                    env_id=config.env_id,
                    timesteps=budget,
                    seed=config.seed,
                    env_kwargs=dict(config.env_kwargs),
                    residual=config.residual,
                    hyperparams=entry_file,
                    out=tmp / "run",
                    overwrite=True,
                    progress_bar=False,
                    eval_freq=0,
                    checkpoint_freq=0,
                    tensorboard=False,
                    callbacks=[callback],
                )
            )
        except optuna.TrialPruned:
            trial.set_user_attr("wall_time_s", round(time.perf_counter() - started, 2))
            raise
        except ValueError as exc:  # rejected settings (ConfigError) or a diverged network
            trial.set_user_attr("error", f"{type(exc).__name__}: {str(exc)[:300]}")
            trial.set_user_attr("wall_time_s", round(time.perf_counter() - started, 2))
            raise optuna.TrialPruned(str(exc)[:100]) from None
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        trial.set_user_attr("wall_time_s", round(time.perf_counter() - started, 2))
        if not callback.scores:  # pragma: no cover (the last evaluation falls on the budget)
            raise RuntimeError("trial finished without a validation score")
        last = callback.scores[-1]
        for key in ("falls", "not_navigated", "not_held", "fall_rate", "held_rate", "cost"):
            trial.set_user_attr(key, last[key])
        for key in ("not_swung_up", "swung_up_rate"):  # the swing-up task's
            if key in last:
                trial.set_user_attr(key, last[key])
        return float(last["score"])

    return objective


def not_success_text(values: dict[str, Any]) -> str:
    """``not navigated N`` (an older study: ``not held N``), or on the swing-up
    ``not swung up N``."""
    if "not_swung_up" in values:
        return f"not swung up {values['not_swung_up']:.0f}"
    if values.get("not_navigated") is not None:
        return f"not navigated {values['not_navigated']:.0f}"
    return f"not held {values.get('not_held', 0):.0f}"


def _base_entry(config: TuneConfig, sampled: dict[str, Any]) -> dict[str, Any]:
    """The base file's entry with a trial's values laid over it (noise keys go together)."""
    entry, _ = read_entry(config.base_file(), config.env_id)
    if config.algo in ("td3", "ddpg") and "noise_type" not in sampled:
        for key in _NOISE_KEYS:
            entry.pop(key, None)
    entry.update(sampled)
    return entry


def _sampler(config: TuneConfig, worker: int, n_existing: int) -> Any:
    import optuna

    seed = int(np.random.SeedSequence([config.seed, worker, n_existing]).generate_state(1)[0])
    if config.sampler == "random":
        return optuna.samplers.RandomSampler(seed=seed)
    return optuna.samplers.TPESampler(n_startup_trials=config.n_startup_trials, seed=seed)


def _pruner(config: TuneConfig, budget: int) -> Any:
    import optuna

    if config.pruner == "none":
        return optuna.pruners.NopPruner()
    freq = max(budget // config.n_evaluations, 1)
    return optuna.pruners.MedianPruner(
        n_startup_trials=config.n_startup_trials,
        n_warmup_steps=(config.n_evaluations // 3) * freq,
    )


def _work(config: TuneConfig, worker: int, on_trial: Callable[[Any], None] | None = None) -> None:
    """One worker: run trials of the study until it has ``n_trials``."""
    import optuna

    from furuta_gym.determinism import apply

    apply()  # before torch's first operator (furuta_gym.determinism)
    import torch

    optuna.logging.set_verbosity(optuna.logging.ERROR)
    torch.set_num_threads(1)
    study = _open_study(config, create=False)
    _fail_stale(study)  # e.g. a killed worker's trial, when its task is run again (Ray)
    budget = config.budget()
    n_envs = resolve(config.algo, config.env_id, config.base_file()).n_envs
    study.sampler = _sampler(config, worker, len(study.get_trials(deepcopy=False)))
    study.pruner = _pruner(config, budget)

    def stop_when_done(study: Any, trial: Any) -> None:
        if on_trial is not None:
            on_trial(study)
        if len(_active(study)) >= config.n_trials:
            study.stop()

    if len(_active(study)) >= config.n_trials:
        return
    study.optimize(
        _objective(config, study, budget, n_envs),
        n_trials=None,
        catch=(_Surplus,),
        callbacks=[stop_when_done],
        gc_after_trial=True,
    )


def _worker_main(config: TuneConfig, worker: int) -> None:  # pragma: no cover (subprocess)
    _work(config, worker)


def _spread(
    config: TuneConfig,
    spread: Callable[[Callable[..., None], list[tuple[Any, ...]]], Any],
    study: Any,
    update: Callable[[Any], None],
) -> None:
    """Run the workers through ``spread`` (in a thread) while this one keeps the bar."""
    import threading

    failure: list[BaseException] = []

    def body() -> None:
        try:
            spread(_worker_main, [(config, i) for i in range(config.n_jobs)])
        except BaseException as exc:  # re-raised in the caller's thread
            failure.append(exc)

    thread = threading.Thread(target=body, name="tune-workers", daemon=True)
    thread.start()
    while thread.is_alive():
        thread.join(timeout=1.0)
        update(study)
    if failure:
        raise failure[0]


# --------------------------------------------------------------------------- results
@dataclass
class TuneResult:
    """What a study found.

    Attributes
    ----------
    study_name, storage : str
    best_number : int or None
        The best complete trial (None if none completed).
    best_score : float
    best_values : dict
        Its validation figures (falls, fall_rate, cost) and wall time.
    hyperparams : dict
        The zoo-format entry written to ``out``.
    out : Path or None
    finished, pruned, failed : int
        Trials in each state.
    wall_time_s : float
        This call's wall time.
    """

    study_name: str
    storage: str
    best_number: int | None
    best_score: float
    best_values: dict[str, Any]
    hyperparams: dict[str, Any]
    out: Path | None
    finished: int
    pruned: int
    failed: int
    wall_time_s: float


def write_best(config: TuneConfig, study: Any) -> tuple[Any, dict[str, Any]]:
    """Write the best complete trial's entry as a zoo-format file; (trial, entry).

    The entry is the base file's with the trial's values; its ``n_timesteps`` is
    the base entry's (the full training budget, not the trial's). The file is
    read back with :func:`agents.hyperparams.resolve` before it replaces ``out``.
    """
    best = study.best_trial
    entry = _base_entry(config, best.user_attrs["hyperparams"])
    # Paths as a run records them (never this machine's absolute path where avoidable).
    storage = config.storage_text
    storage = storage if "://" in storage else str(portable_path(storage))
    residual = f" --residual {config.residual}" if config.residual else ""
    lines = [
        f"# {config.algo} on {config.env_id}: the best of `furuta tune` study {config.name!r}",
        f"# ({storage}), trial {best.number}: validation score {best.value:.4f}",
        f"# (falls {best.user_attrs.get('falls', 0):.0f}, {not_success_text(best.user_attrs)}, "
        f"cost {best.user_attrs.get('cost', 0):.4f}",
        f"# on {sum(v.episodes for v in config.validation)} validation episodes, seeds from "
        f"{min(v.seed for v in config.validation)}), after {config.budget()} training steps"
        f" (seed {config.seed}).",
        f"# Over the base entry of {config.base_file().name}; n_timesteps is the base entry's.",
        f"# Train it: furuta train --algo {config.algo} --env {config.env_id}{residual} "
        f"--hyperparams {portable_path(config.out_path)}",
    ]
    text = "\n".join(lines) + "\n" + yaml.safe_dump({config.env_id: entry}, sort_keys=False)
    out = config.out_path
    out.parent.mkdir(parents=True, exist_ok=True)
    check = out.with_name(out.name + ".check.yml")
    atomic_write(check, text)
    try:
        resolve(config.algo, config.env_id, check)  # the round trip, before replacing out
        os.replace(check, out)
    finally:
        check.unlink(missing_ok=True)
    return best, entry


@contextlib.contextmanager
def _bar(config: TuneConfig, study: Any) -> Iterator[Callable[[Any], None]]:
    from tqdm.auto import tqdm

    bar = tqdm(
        total=config.n_trials,
        initial=min(_n_finished(study), config.n_trials),
        desc=f"tune {config.name}",
        unit="trial",
        disable=not config.progress_bar,
    )

    def update(study: Any) -> None:
        done = min(_n_finished(study), config.n_trials)
        bar.update(done - bar.n)
        try:
            best = study.best_trial
            bar.set_postfix_str(f"best {best.value:.4f} (trial {best.number})")
        except ValueError:
            pass

    try:
        yield update
    finally:
        update(study)
        bar.close()


def tune(
    config: TuneConfig,
    spread: Callable[[Callable[..., None], list[tuple[Any, ...]]], Any] | None = None,
) -> TuneResult:
    """Run (or continue) a study as ``config`` says; write the best entry; return the result.

    ``spread(fn, arguments)``, when given, runs the ``config.n_jobs`` workers
    ``fn(*arguments[i])`` wherever it likes and returns when all have
    finished (``furuta tune --jobs/--ray`` passes an executor's, from
    :mod:`experiments.run.executors`); without it, ``n_jobs`` spawned processes
    of this machine run them. Either way the workers share the study in the
    storage, so the storage must be one they all reach (an absolute journal
    path on a shared file system, or an RDB URL).

    Raises
    ------
    ConfigError
        A bad configuration or storage, a study that exists without ``resume``
        (or is missing with it), or one started with other settings.
    """
    import optuna
    from optuna.trial import TrialState

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    config.validate()
    started = time.perf_counter()
    study = _open_study(config, create=True)
    _fail_stale(study)
    with _bar(config, study) as update:
        if spread is not None:
            _spread(config, spread, study, update)
        elif config.n_jobs == 1:
            _work(config, 0, on_trial=update)
        else:
            ctx = multiprocessing.get_context("spawn")
            procs = [
                ctx.Process(target=_worker_main, args=(config, i), daemon=False)
                for i in range(config.n_jobs)
            ]
            for p in procs:
                p.start()
            try:
                while any(p.is_alive() for p in procs):
                    update(study)
                    for p in procs:
                        p.join(timeout=1.0 / len(procs))
            except KeyboardInterrupt:
                for p in procs:
                    p.terminate()
                raise
            finally:
                for p in procs:
                    p.join()
    trials = study.get_trials(deepcopy=False)
    counts = {s: sum(1 for t in trials if t.state == s) for s in TrialState}
    entry: dict[str, Any]
    best_number, best_score, values, entry, out = None, -math.inf, {}, {}, None
    if counts[TrialState.COMPLETE]:
        best, entry = write_best(config, study)
        best_number, best_score, out = best.number, float(best.value), config.out_path
        keys: tuple[str, ...] = (
            "falls",
            "not_navigated",
            "not_held",
            "fall_rate",
            "held_rate",
            "cost",
        )
        keys += ("wall_time_s",)
        values = {k: best.user_attrs.get(k) for k in keys}
        values.update(
            {
                k: best.user_attrs[k]
                for k in ("not_swung_up", "swung_up_rate")
                if k in best.user_attrs
            }
        )
    return TuneResult(
        study_name=config.name,
        storage=config.storage_text,
        best_number=best_number,
        best_score=best_score,
        best_values=values,
        hyperparams=entry,
        out=out,
        finished=counts[TrialState.COMPLETE] + counts[TrialState.PRUNED],
        pruned=counts[TrialState.PRUNED],
        failed=counts[TrialState.FAIL],
        wall_time_s=time.perf_counter() - started,
    )
