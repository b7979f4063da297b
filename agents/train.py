"""Train a Stable-Baselines3 agent on a Furuta environment: :func:`train`.

The set-up, top to bottom (each step is a function below):

1. ``_plan``: validate the :class:`~agents.config.TrainConfig` and read the
   hyperparameter entry (rl-baselines3-zoo format, :mod:`agents.hyperparams`);
   on ``resume``, the saved run's configuration and newest checkpoint.
2. ``_make_env``: ``n_envs`` training envs in the compiled batch
   (:class:`agents.vec_env.FurutaSB3VecEnv`, env i seeded ``seed + i``), wrapped
   by :class:`agents.residual.ResidualVecEnv` for residual runs, then by
   VecNormalize when the entry normalizes (statistics restored on resume).
3. ``_make_model``: the SB3 model (CPU, seeded), or the checkpoint's model and
   replay buffer on resume.
4. Learning, with callbacks: periodic evaluation on ``n_eval_episodes`` fixed
   seeds with the project's metrics (:mod:`agents.evaluation`), logged to
   TensorBoard and ``evaluations.json``, the best model kept in ``best/``
   (chosen by :func:`selection_key`: the protocol's score, fewest falls
   first, never the return); periodic checkpoints in ``checkpoints/<steps>/``.
5. The end, Ctrl-C or SIGTERM: a checkpoint, then the snapshot (the safe
   policy files, ``model.zip``, ``vecnormalize.pkl``, ``metadata.json``) in
   the run directory (see :mod:`agents.rundir`), all written atomically.
   After an interrupt, :class:`~agents.errors.TrainingInterrupted` is
   raised; ``resume`` continues from the checkpoint, with the learning-rate
   schedules where they were. The steps of an on-policy rollout that was not
   yet trained on are not counted: the resumed run collects them again.
   Checkpoints also come every ``checkpoint_seconds`` of wall-clock time
   (default 5 min), between rollouts.
6. A training whose network weights become non-finite (a diverging loss)
   stops at once with :class:`~agents.errors.TrainingDiverged`: nothing of
   it is saved, the last good checkpoint is kept and named.

A resumed run is reproducible given its checkpoint (the RNGs are reseeded
with ``furuta_gym.seeds.training_seed(seed, timesteps_done)``), but not
bit-equal to an uninterrupted run: the envs restart their episodes at the
checkpoint. Every training seed, resumed or not, comes from the reserved
training range, disjoint from every evaluation and validation seed (checked).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shlex
import shutil
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import yaml
from stable_baselines3.common.callbacks import BaseCallback

from agents import rundir
from agents.config import CHECKPOINT_SECONDS, TrainConfig, portable_path
from agents.errors import ConfigError, RunError, TrainingDiverged, TrainingInterrupted
from agents.evaluation import evaluate, summarize
from agents.hyperparams import ALGOS, OFF_POLICY, Hyperparams, algo_class, resolve
from agents.policy import LoadedPolicy
from agents.policy_format import ObsNormalization
from agents.privileged import deployable
from agents.residual import EpisodeLimitBase, ResidualVecEnv, make_residual
from furuta_gym import ENV_IDS
from furuta_gym.batch import S_TLIM
from furuta_gym.determinism import apply as apply_kernel_pins
from furuta_gym.determinism import record as kernel_pins
from furuta_gym.metrics import protocol_score
from furuta_gym.observation import OBSERVATION_OPTIONS, observation_options
from furuta_gym.runinfo import (
    DirectoryLocked,
    Terminated,
    atomic_write,
    atomic_write_json,
    deferred_interrupts,
    directory_lock,
    provenance,
    remove_orphan_temp_files,
    sigterm_interrupts,
    temp_path,
)
from furuta_gym.safeio import short
from furuta_gym.seeds import (
    MAX_TRAINING_ENVS,
    check_evaluation_seeds,
    check_training_seeds,
    training_seed,
)

__all__ = ["saved_config", "selection_key", "train", "train_command"]

EVALUATIONS = "evaluations.json"


# --------------------------------------------------------------------------- 1. plan
@dataclass
class _Plan:
    """What a run will do, resolved from its config."""

    config: TrainConfig
    hp: Hyperparams
    run_dir: Path
    timesteps: int
    n_envs: int
    env_kwargs: dict[str, Any]
    eval_freq: int
    checkpoint_freq: int
    checkpoint: Path | None = None  # resume from here
    previous: dict[str, Any] | None = None  # the checkpoint's metadata
    clear: bool = False  # remove the previous run's files (overwrite) before writing


#: A first rollout (on-policy: n_steps × n_envs env steps; off-policy: one step of every
#: env) may be at most this many times the budget: SB3 collects it whole before it looks
#: at the budget, so a larger one spends the run far past what was asked.
ROLLOUT_BUDGET_RATIO = 100


def _first_rollout(algo: str, hp: Hyperparams, n_envs: int) -> tuple[int, str]:
    """Env steps SB3 takes before it first checks the budget, and how they are counted."""
    import inspect

    if algo in OFF_POLICY:
        return n_envs, f"one step of each of the {n_envs} envs"
    n_steps = hp.algo_kwargs.get("n_steps")
    if n_steps is None:
        n_steps = inspect.signature(algo_class(algo)).parameters["n_steps"].default
    return int(n_steps) * n_envs, f"n_steps × n_envs = {n_steps} × {n_envs}"


def _plan(config: TrainConfig) -> _Plan:
    checkpoint = previous = None
    if config.resume is not None:
        config, checkpoint, previous = _resume_config(config)
    config.validate()
    hp = resolve(config.algo, config.env_id, config.hyperparams, config.overrides)
    timesteps = config.timesteps if config.timesteps is not None else hp.n_timesteps
    n_envs = config.n_envs if config.n_envs is not None else hp.n_envs
    if n_envs > MAX_TRAINING_ENVS:
        where = "--n-envs" if config.n_envs is not None else f"{hp.source}: n_envs"
        raise ConfigError(f"{where} must be at most {MAX_TRAINING_ENVS}, got {n_envs}")
    run_dir = config.run_dir()
    taken = (run_dir / rundir.METADATA).exists() or rundir.latest_checkpoint(run_dir) is not None
    if checkpoint is None and taken and not config.overwrite:
        raise ConfigError(
            f"{run_dir} already holds a run; continue it with --resume {run_dir}, "
            "or pass --overwrite or another --out"
        )
    if previous is not None and previous["timesteps_done"] >= timesteps:
        raise ConfigError(
            f"{run_dir} has trained {previous['timesteps_done']} of {timesteps} steps: "
            "nothing to resume (pass a larger --timesteps to train on)"
        )
    rollout, how = _first_rollout(config.algo, hp, n_envs)
    if rollout > ROLLOUT_BUDGET_RATIO * timesteps:
        raise ConfigError(
            f"one rollout of {config.algo} ({how} = {rollout} env steps) is more than "
            f"{ROLLOUT_BUDGET_RATIO}× the budget of {timesteps} steps (SB3 collects it whole): "
            "lower --n-envs or n_steps, or raise --timesteps"
        )
    eval_freq = max(timesteps // 10, 1) if config.eval_freq is None else config.eval_freq
    ckpt_freq = max(timesteps // 5, 1) if config.checkpoint_freq is None else config.checkpoint_freq
    return _Plan(
        config=config,
        hp=hp,
        run_dir=run_dir,
        timesteps=timesteps,
        n_envs=n_envs,
        env_kwargs={**hp.env_kwargs, **config.env_kwargs},
        eval_freq=eval_freq,
        checkpoint_freq=ckpt_freq,
        checkpoint=checkpoint,
        previous=previous,
        clear=checkpoint is None and taken,
    )


def saved_config(run_dir: str | Path) -> TrainConfig:
    """The configuration a run was started with, from its newest checkpoint.

    Raises
    ------
    ConfigError
        The directory does not exist or has no complete checkpoint.
    """
    return _saved(Path(run_dir))[0]


def _saved(run_dir: Path) -> tuple[TrainConfig, Path, dict[str, Any]]:
    if not run_dir.is_dir():
        raise ConfigError(f"cannot resume {run_dir}: no such run directory")
    checkpoint = rundir.latest_checkpoint(run_dir)
    if checkpoint is None:
        raise ConfigError(f"cannot resume {run_dir}: it has no complete checkpoint")
    try:
        meta = rundir.read_metadata(checkpoint)
        saved = TrainConfig.from_dict(meta["config"])
    except (RunError, KeyError, TypeError) as exc:
        raise ConfigError(f"cannot resume {run_dir}: {exc}") from None
    return saved, checkpoint, meta


def _resume_config(given: TrainConfig) -> tuple[TrainConfig, Path, dict[str, Any]]:
    """The saved configuration of the run in ``given.resume`` and its newest checkpoint."""
    assert given.resume is not None  # _plan calls it for a resumed run only
    run_dir = Path(given.resume)
    saved, checkpoint, meta = _saved(run_dir)
    if given.algo != saved.algo:
        raise ConfigError(f"cannot resume {run_dir} with {given.algo}: it trains {saved.algo}")
    if given.env_id != saved.env_id:
        raise ConfigError(f"cannot resume {run_dir} on {given.env_id}: it trains {saved.env_id}")
    saved.out = run_dir
    saved.resume = None
    saved.overwrite = False
    # The entry this run trained with, whatever happened to the original file since.
    saved.hyperparams = run_dir / "hyperparams.yml"
    saved.overrides = {}
    saved.timesteps = given.timesteps if given.timesteps is not None else meta["timesteps"]
    saved.progress_bar = given.progress_bar
    saved.verbose = given.verbose
    saved.torch_threads = given.torch_threads
    saved.callbacks = list(given.callbacks)
    return saved, checkpoint, meta


# --------------------------------------------------------------------------- 2. env
def _make_env(plan: _Plan) -> tuple[Any, Any]:
    """The training VecEnv and its VecNormalize (or None)."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecEnv, VecNormalize

    from agents.vec_env import FurutaSB3VecEnv

    cfg = plan.config
    seed = _training_seed(plan, 0)  # reseeded by the model (and on resume) anyway
    env: VecEnv
    native: FurutaSB3VecEnv | None = None
    try:
        if cfg.vec_env == "native":
            env = native = FurutaSB3VecEnv(
                cfg.env_id, plan.n_envs, env_kwargs=plan.env_kwargs, seed=seed, info_keys=()
            )
        else:
            env = make_vec_env(
                cfg.env_id, n_envs=plan.n_envs, seed=seed, env_kwargs=plan.env_kwargs
            )
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"bad env options for {cfg.env_id}: {exc}") from None
    if plan.hp.limit_observation and cfg.residual is None:
        raise ConfigError(f"{plan.hp.source}: limit_observation needs --residual")
    if plan.hp.residual_scale != 1.0 and cfg.residual is None:
        raise ConfigError(f"{plan.hp.source}: residual_scale needs --residual")
    if plan.hp.limit_observation and plan.hp.privileged_critic:
        raise ConfigError(f"{plan.hp.source}: limit_observation and privileged_critic together")
    if cfg.residual is not None:
        raw = None
        if observation_options(plan.env_kwargs) != observation_options({}):
            if native is None:  # (cfg.vec_env != "native")
                raise ConfigError(
                    "a residual run with mask_theta1, history or command_filter needs the "
                    "native vec_env"
                )
            batch = native.venv.batch  # the controller reads the raw sensors, as at evaluation
            raw = batch.obs.copy
        base = _residual(plan)
        if plan.env_kwargs.get("torque_limit_range") is not None:
            if native is None:
                raise ConfigError("a residual run with torque_limit_range needs the native vec_env")
            # each row's base is told its episode's limit, as furuta evaluate tells a scenario's
            sens = native.venv.batch.sens
            base = EpisodeLimitBase(cfg.residual, dt=base.dt, limits=lambda: sens[:, S_TLIM])
        limits = None
        if plan.hp.limit_observation:  # the network is told the limit its base is told
            if native is None:
                raise ConfigError("limit_observation needs the native vec_env")
            told = native.venv.batch.sens
            limits = lambda: told[:, S_TLIM].copy()  # noqa: E731
        nominal = _env_config(cfg.env_id, plan.env_kwargs).torque_limit
        env = ResidualVecEnv(
            env, base, raw, limits=limits, nominal_limit=nominal, scale=plan.hp.residual_scale
        )
    if plan.hp.privileged_critic:
        if native is None:
            raise ConfigError("privileged_critic needs the native vec_env")
        from agents.privileged import PrivilegedVecEnv

        env = PrivilegedVecEnv(env, native)  # the critic's features, in training only
    normalizer = None
    if plan.hp.normalize is not None:
        saved = plan.checkpoint / rundir.VECNORMALIZE if plan.checkpoint else None
        if saved is not None:
            try:
                normalizer = VecNormalize.load(str(saved), env)
            except Exception as exc:  # a damaged pickle
                raise ConfigError(f"cannot resume: {saved}: {type(exc).__name__}: {exc}") from None
            normalizer.training = True
        else:
            normalizer = VecNormalize(env, **plan.hp.normalize)
        env = normalizer
    return env, normalizer


# --------------------------------------------------------------------------- 3. model
def _make_model(plan: _Plan, env: Any) -> Any:
    cls = algo_class(plan.config.algo)
    tb = str(plan.run_dir / "tb") if plan.config.tensorboard else None
    if plan.checkpoint is None:
        try:
            return cls(
                env=env,
                seed=_training_seed(plan, 0),
                device="cpu",
                verbose=plan.config.verbose,
                tensorboard_log=tb,
                **plan.hp.algo_kwargs,
            )
        except (TypeError, ValueError, AssertionError, KeyError, RuntimeError) as exc:
            raise ConfigError(
                f"{plan.hp.source}: rejected by {ALGOS[plan.config.algo]}: {short(str(exc), 200)}"
            ) from None
    try:
        # (Any: the algorithm's own class; the off-policy ones add load_replay_buffer.)
        model: Any = cls.load(
            plan.checkpoint / rundir.MODEL,
            env=env,
            device="cpu",
            tensorboard_log=tb,
            verbose=plan.config.verbose,
        )
        if (plan.checkpoint / rundir.REPLAY_BUFFER).exists():
            model.load_replay_buffer(plan.checkpoint / rundir.REPLAY_BUFFER)
    except Exception as exc:  # a damaged checkpoint
        raise ConfigError(
            f"cannot resume from {plan.checkpoint}: {type(exc).__name__}: {exc}"
        ) from None
    model.set_random_seed(_training_seed(plan, model.num_timesteps))
    return model


def _training_seed(plan: _Plan, steps_done: int) -> int:
    """The seed of the envs and RNGs, from the reserved training range (furuta_gym.seeds).

    Training env i is reset with this seed + i (SB3's ``VecEnv.seed``); the
    range is disjoint from every evaluation and validation seed (asserted),
    also after a resume, which reseeds with the steps already done.
    """
    seed = training_seed(plan.config.seed, steps_done)
    check_training_seeds(seed, plan.n_envs)
    check_evaluation_seeds(plan.config.eval_seed, plan.config.n_eval_episodes, "validation")
    return seed


# --------------------------------------------------------------------------- 4. callbacks
class _Run:
    """Book-keeping shared by the callbacks: metadata, timing, evaluations, best score."""

    def __init__(self, plan: _Plan, normalizer: Any) -> None:
        self.plan = plan
        self.normalizer = normalizer
        prev = plan.previous or {}
        self.created = prev.get("created") or _now()
        self.wall_before = float(prev.get("wall_time_s") or 0.0)
        self.started = time.perf_counter()
        self.steps_at_start = int(prev.get("timesteps_done") or 0)
        self.best_key: tuple[float, ...] | None = None
        self.evaluations: list[dict[str, Any]] = []
        self.best: dict[str, Any] | None = None
        if plan.previous is not None:
            # The best snapshot may be newer than the checkpoint (after a hard kill).
            best_dir = plan.run_dir / rundir.BEST_DIR
            try:
                self.best = rundir.read_metadata(best_dir)["best"]
            except RunError:
                self.best = prev.get("best")
            self.best_key = selection_key(self.best) if self.best else None
            self.evaluations = [
                e for e in _read_evaluations(plan.run_dir) if e["timesteps"] <= self.steps_at_start
            ]
        self.last_eval: dict[str, Any] | None = prev.get("evaluation")
        self.provenance = provenance()
        self.kernel_pins = kernel_pins()

    def wall_time(self) -> float:
        return self.wall_before + time.perf_counter() - self.started

    def metadata(self, model: Any, status: str) -> dict[str, Any]:
        plan, cfg = self.plan, self.plan.config
        env_config = _env_config(cfg.env_id, plan.env_kwargs)
        wall = self.wall_time()
        done = int(model.num_timesteps)
        return {
            "schema": rundir.SCHEMA,
            "status": status,
            "algorithm": cfg.algo,
            "env_id": cfg.env_id,
            "env_kwargs": plan.env_kwargs,
            "control": {"dt": env_config.dt, "torque_limit": env_config.torque_limit},
            "observation": observation_options(plan.env_kwargs),
            "residual": cfg.residual,
            "hyperparams": _entry_ran(plan),
            "hyperparams_source": _portable_source(plan.hp.source),
            "command": shlex.join(train_command(cfg, plan.hp, plan.timesteps)),
            "n_envs": plan.n_envs,
            "normalize": plan.hp.normalize,
            "seed": cfg.seed,
            "timesteps": plan.timesteps,
            "timesteps_done": done,
            "wall_time_s": round(wall, 3),
            "steps_per_s": round(done / wall, 1) if wall > 0 else None,
            "evaluation": self.last_eval,
            "best": self.best,
            "config": _portable_config(cfg),
            "provenance": self.provenance,
            "kernel_pins": self.kernel_pins,
            "created": self.created,
            "updated": _now(),
        }

    def frozen_normalizer(self) -> Any:
        """A frozen copy of the live observation statistics."""
        if self.normalizer is None:
            return None
        return ObsNormalization.from_vecnormalize(self.normalizer)

    def snapshot(self, directory: Path, model: Any, status: str, replay: bool = False) -> Path:
        _check_finite(model)  # never save a diverged network
        with deferred_interrupts():
            return rundir.save_snapshot(
                directory,
                model,
                self.normalizer,
                self.metadata(model, status),
                replay_buffer=replay,
            )

    def checkpoint(self, model: Any) -> Path:
        """A checkpoint, written whole into a temporary directory, then renamed into place."""
        steps = int(model.num_timesteps)
        directory = self.plan.run_dir / rundir.CHECKPOINT_DIR / str(steps)
        replay = self.plan.config.algo in OFF_POLICY
        with deferred_interrupts():
            tmp = temp_path(directory)
            self.snapshot(tmp, model, "checkpoint", replay=replay)
            if directory.exists():  # a second checkpoint at the same step (the final one)
                old = temp_path(directory)
                os.replace(directory, old)
                os.replace(tmp, directory)
                shutil.rmtree(old, ignore_errors=True)
            else:
                os.replace(tmp, directory)
        rundir.prune_checkpoints(self.plan.run_dir)
        return directory


class _Periodic(BaseCallback):
    """Calls :meth:`act` at every multiple of ``freq`` env steps."""

    def __init__(self, run: _Run, freq: int) -> None:
        super().__init__()
        self.run = run
        self.freq = freq
        self.last = run.steps_at_start

    def _on_step(self) -> bool:
        if _crossed(self.last, self.num_timesteps, self.freq):
            self.last = self.num_timesteps
            self.act()
        return True

    def act(self) -> None:
        raise NotImplementedError


class _EvalCallback(_Periodic):
    """Periodically: evaluate with the project's metrics, log, keep the best model."""

    def act(self) -> None:
        self.evaluate()

    def evaluate(self) -> dict[str, Any]:
        run, cfg = self.run, self.run.plan.config
        self.last = self.num_timesteps
        _check_finite(self.model)
        residual = _residual(run.plan) if cfg.residual else None
        env_kwargs = run.plan.env_kwargs
        observation = observation_options(env_kwargs)
        # (a privileged critic's actor alone, on the standard observation, as saved)
        model, normalizer = deployable(self.model, run.frozen_normalizer())
        told = run.plan.hp.limit_observation
        dt = _env_config(cfg.env_id, env_kwargs).dt  # the period of a filtered command
        policy = LoadedPolicy(  # env_id: its raw observation size (7 on FurutaSwingUp-v0)
            model,
            normalizer,
            residual,
            {"env_id": cfg.env_id, "control": {"dt": dt}},
            observation=observation,
            # limit_observation: the run's own limit, which its base has here (column 1)
            limit=None if residual is None or not told else residual.torque_limit,
            scale=run.plan.hp.residual_scale,
        )
        # The policy is given the raw observations, as at evaluation, and builds what the
        # network sees itself (furuta_gym.observation).
        # A residual's base there has the run's torque_limit, so the episodes do too (the
        # training draws of torque_limit_range are left out: the base would not be told them).
        raw_kwargs = {
            k: v
            for k, v in env_kwargs.items()
            if k not in OBSERVATION_OPTIONS and not (cfg.residual and k == "torque_limit_range")
        }
        episodes = evaluate(
            policy,
            cfg.env_id,
            raw_kwargs,
            n_episodes=cfg.n_eval_episodes,
            seed=cfg.eval_seed,
        )
        summary: dict[str, Any] = {
            "timesteps": int(self.num_timesteps),
            "wall_time_s": round(run.wall_time(), 3),
            **summarize(episodes),
        }
        # (inf, where every episode fell, is recorded as null: JSON has no inf)
        summary["protocol_score"] = [
            v if math.isfinite(v) else None
            for v in protocol_score(episodes, ENV_IDS[cfg.env_id][0])
        ]
        for name, value in summary.items():
            if name not in ("timesteps", "wall_time_s", "protocol_score") and not math.isnan(value):
                self.logger.record(f"eval/{name}", value)
        run.last_eval = summary
        run.evaluations.append(summary)
        atomic_write_json(run.plan.run_dir / EVALUATIONS, run.evaluations)
        key = selection_key(summary)
        if run.best_key is None or key < run.best_key:
            run.best_key = key
            run.best = summary
            run.snapshot(run.plan.run_dir / rundir.BEST_DIR, self.model, "best")
        return summary


class _CheckpointCallback(_Periodic):
    """Periodically (every ``freq`` steps, and every ``seconds`` of wall time): a checkpoint.

    An on-policy algorithm's step-based checkpoint waits for the start of the
    next rollout, when the steps collected are trained on; the wall-clock one
    is always taken there (for off-policy algorithms, every ``train_freq``).
    """

    def __init__(self, run: _Run, freq: int, seconds: float) -> None:
        super().__init__(run, freq)
        self.seconds = float(seconds)
        self.last_time = time.monotonic()
        self.on_policy = run.plan.config.algo not in OFF_POLICY
        self.due = False

    def _on_step(self) -> bool:
        if _crossed(self.last, self.num_timesteps, self.freq):
            self.last = self.num_timesteps
            if self.on_policy:
                self.due = True
            else:
                self.act()
        return True

    def _on_rollout_start(self) -> None:
        late = self.seconds > 0 and time.monotonic() - self.last_time >= self.seconds
        if (self.due or late) and self.num_timesteps > self.run.steps_at_start:
            self.due = False
            self.act()

    def act(self) -> None:
        self.run.checkpoint(self.model)
        self.last_time = time.monotonic()


class _Diverged(Exception):
    """The network's weights are no longer finite."""


class _Progress(BaseCallback):
    """The steps trained on so far, and the divergence check between rollouts.

    At the start of each rollout the previous update is complete: its steps
    count as trained, and the weights must be finite.
    """

    def __init__(self, run: _Run) -> None:
        super().__init__()
        self.trained = run.steps_at_start

    def _on_rollout_start(self) -> None:
        _check_finite(self.model)
        self.trained = int(self.num_timesteps)

    def _on_step(self) -> bool:
        return True


# --------------------------------------------------------------------------- train
def train(config: TrainConfig) -> Path:
    """Train an agent as ``config`` says; returns the run directory.

    Raises
    ------
    ConfigError
        (a ValueError) for a bad configuration, hyperparameter file, env
        option or resume directory, before any training.
    TrainingInterrupted
        (a KeyboardInterrupt) after Ctrl-C or SIGTERM, once the checkpoint is saved.
    TrainingDiverged
        (a RuntimeError) when the weights become non-finite.
    furuta_gym.determinism.KernelPinError
        (a RuntimeError) when torch already ran other kernels than the pinned,
        CPU-independent ones in this process (the pins are applied first).

    The run directory is locked (:func:`furuta_gym.runinfo.directory_lock`)
    for the whole run: a second writer gets a ConfigError naming the holder.
    """
    run_dir = config.run_dir()
    lock = contextlib.ExitStack()
    try:
        lock.enter_context(directory_lock(run_dir, "a furuta train run"))
    except DirectoryLocked as exc:
        raise ConfigError(str(exc)) from None
    except OSError as exc:
        raise ConfigError(
            f"cannot write the run directory {run_dir}: {exc.strerror or exc}"
        ) from None
    with lock:
        for d in (run_dir, run_dir / rundir.CHECKPOINT_DIR, run_dir / rundir.BEST_DIR):
            remove_orphan_temp_files(d)  # of a writer that was killed (ours only, not below)
        return _train(config)


def _train(config: TrainConfig) -> Path:
    apply_kernel_pins()  # before torch's first operator (furuta_gym.determinism)
    import torch

    plan = _plan(config)
    cfg = plan.config
    torch.set_num_threads(cfg.torch_threads)
    env, normalizer = _make_env(plan)
    try:
        model = _make_model(plan, env)
        if plan.clear:
            rundir.clear_run(plan.run_dir)
        plan.run_dir.mkdir(parents=True, exist_ok=True)
        _write_hyperparams(plan)
        run = _Run(plan, normalizer)
        evaluator = _EvalCallback(run, plan.eval_freq)
        progress = _Progress(run)
        checkpointer = _CheckpointCallback(run, plan.checkpoint_freq, cfg.checkpoint_seconds)
        callbacks = [progress, evaluator, checkpointer, *cfg.callbacks]
        remaining = plan.timesteps - int(model.num_timesteps)
        interrupted: KeyboardInterrupt | None = None
        try:
            with sigterm_interrupts():
                try:
                    model.learn(
                        remaining,
                        callback=callbacks,
                        progress_bar=cfg.progress_bar,
                        reset_num_timesteps=plan.checkpoint is None,
                        tb_log_name="run",
                    )
                except KeyboardInterrupt as exc:
                    interrupted = exc
                    if cfg.algo not in OFF_POLICY:
                        # an unfinished rollout was not trained on: the resume collects it again
                        model.num_timesteps = min(int(model.num_timesteps), progress.trained)
                except _Diverged:
                    raise
                except Exception as exc:
                    if _weights_finite(model) and not _invalid_distribution(exc):
                        raise
                    raise _Diverged from None
                with deferred_interrupts():
                    if interrupted is None and plan.eval_freq > 0:
                        if evaluator.last < model.num_timesteps:
                            evaluator.evaluate()
                    checkpoint = run.checkpoint(model)
                    status = "complete" if interrupted is None else "interrupted"
                    run.snapshot(plan.run_dir, model, status)
        except _Diverged:
            raise TrainingDiverged(
                plan.run_dir, rundir.latest_checkpoint(plan.run_dir), int(model.num_timesteps)
            ) from None
        if interrupted is not None:
            raise TrainingInterrupted(
                plan.run_dir,
                checkpoint,
                int(model.num_timesteps),
                terminated=isinstance(interrupted, Terminated),
            )
    finally:
        env.close()
    return plan.run_dir


# --------------------------------------------------------------------------- helpers
def selection_key(summary: dict[str, Any]) -> tuple[float, ...]:
    """How ``best/`` is chosen among the periodic evaluations: the smallest key wins.

    The protocol's score of the evaluation's episodes
    (:func:`furuta_gym.metrics.protocol_score`, recorded in the summary as
    ``protocol_score``): fall rate, then the rate of episodes not navigated
    (protocol v3: not held, or on FurutaNav-v0 a disk that did not follow the
    commands; on FurutaHold-v0 the same as not held), then
    the RMS tracking error, then the steady RMS θ2; on FurutaSwingUp-v0 the
    swing-up score (:func:`furuta_gym.metrics.swingup_score`: episodes not
    swung up, falls, time to upright, work). Never the return, whose
    +1 per step alive term dwarfs the differences that matter. A summary
    without a score (an older run) ranks last.
    """
    score = summary.get("protocol_score")
    if not isinstance(score, (list, tuple)) or not score:
        return (math.inf,)
    return tuple(math.inf if v is None else float(v) for v in score)


def _weights_finite(model: Any) -> bool:
    """Whether every floating-point tensor of the policy is finite."""
    import torch

    return all(
        bool(torch.isfinite(t).all())
        for t in model.policy.state_dict().values()
        if t.is_floating_point()
    )


def _invalid_distribution(exc: BaseException) -> bool:
    """Whether ``exc`` is torch.distributions refusing its parameters (NaN mean, zero scale...).

    That is how a diverged update usually surfaces inside SB3 (e.g. PPO with a
    learning rate of 1000 drives log_std to -1000: finite weights, zero scale).
    """
    if not isinstance(exc, ValueError):
        return False
    tb = exc.__traceback__
    while tb is not None and tb.tb_next is not None:
        tb = tb.tb_next
    return tb is not None and "distributions" in Path(tb.tb_frame.f_code.co_filename).parts


def _check_finite(model: Any) -> None:
    if not _weights_finite(model):
        raise _Diverged


def _crossed(last: int, now: int, freq: int) -> bool:
    """Whether a multiple of ``freq`` lies in (last, now]: the schedule survives a resume."""
    return freq > 0 and now // freq > last // freq


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _env_config(env_id: str, env_kwargs: dict[str, Any]) -> Any:
    import gymnasium as gym

    from furuta_gym.config import FurutaConfig

    kwargs = {**gym.spec(env_id).kwargs, **env_kwargs}
    kwargs.pop("max_episode_steps", None)
    return FurutaConfig.from_options(**kwargs)


def _residual(plan: _Plan) -> Any:
    """A fresh base controller for the run's env (control period and torque limit)."""
    assert plan.config.residual is not None  # called for residual runs only
    env_config = _env_config(plan.config.env_id, plan.env_kwargs)
    return make_residual(
        plan.config.residual, dt=env_config.dt, torque_limit=env_config.torque_limit
    )


def _entry_ran(plan: _Plan) -> dict[str, Any]:
    """The hyperparameter entry as it ran: the file's (with overrides) and the budget, envs
    and env options actually used (hyperparams.yml and metadata.json record it)."""
    entry = {**plan.hp.raw, "n_timesteps": plan.timesteps, "n_envs": plan.n_envs}
    if plan.env_kwargs:
        entry["env_kwargs"] = plan.env_kwargs
    return entry


def _portable_source(source: str) -> str:
    """``file#entry`` of a recipe, the file as :func:`~agents.config.portable_path` has it."""
    path, sep, key = source.rpartition("#")
    return f"{portable_path(path)}{sep}{key}" if sep else str(portable_path(source))


def _portable_config(cfg: TrainConfig) -> dict[str, Any]:
    """The recorded config: paths portable, ``out`` only when given relative (a machine's
    absolute run directory is of no use elsewhere; the run directory is where this file is)."""
    out = cfg.to_dict()
    out["hyperparams"] = portable_path(cfg.hyperparams)
    out["resume"] = portable_path(cfg.resume)
    out["out"] = (
        None if cfg.out is None or Path(cfg.out).is_absolute() else Path(cfg.out).as_posix()
    )
    return out


def train_command(config: TrainConfig, hp: Hyperparams, timesteps: int) -> list[str]:
    """The ``furuta train`` command line that repeats a run, portable (no machine path).

    The recipe file (``--hyperparams``, relative to the project) and its entry
    (``--env``), the seed, the full budget (``--timesteps``), and every other
    option that differs from the command's default. Left out: the run
    directory, ``--overwrite``, the progress bar and verbosity (they do not
    change what is trained), and ``eval_seed``, which the command line cannot
    set. ``experiments.cli.train`` parses it back into the same configuration
    (tests/experiments/cli/test_reproduce_agent.py checks it on every shipped agent).

    Parameters
    ----------
    config : TrainConfig
        The run's configuration.
    hp : Hyperparams
        The entry it resolved to (its ``source`` names the file).
    timesteps : int
        The training budget, env steps.

    Returns
    -------
    list of str
        ``["furuta", "train", "--algo", ...]``.
    """
    source = hp.source.rpartition("#")[0] or hp.source
    argv = ["furuta", "train", "--algo", config.algo, "--env", config.env_id]
    argv += ["--hyperparams", str(portable_path(source))]
    argv += ["--seed", str(config.seed), "--timesteps", str(int(timesteps))]
    if config.n_envs is not None:
        argv += ["--n-envs", str(config.n_envs)]
    if config.residual is not None:
        argv += ["--residual", config.residual]
    changed = {
        k: v
        for k, v in config.env_kwargs.items()
        if k not in hp.env_kwargs or hp.env_kwargs[k] != v
    }
    if changed:
        argv += ["--env-kwargs", *(f"{k}={v!r}" for k, v in changed.items())]
    if config.overrides:
        argv += ["--override", *(f"{k}={v!r}" for k, v in config.overrides.items())]
    if config.eval_freq is not None:
        argv += ["--eval-freq", str(config.eval_freq)]
    if config.n_eval_episodes != 5:
        argv += ["--eval-episodes", str(config.n_eval_episodes)]
    if config.checkpoint_freq is not None:
        argv += ["--checkpoint-freq", str(config.checkpoint_freq)]
    if config.checkpoint_seconds != CHECKPOINT_SECONDS:
        argv += ["--checkpoint-minutes", str(config.checkpoint_seconds / 60)]
    if not config.tensorboard:
        argv.append("--no-tensorboard")
    if config.vec_env != "native":
        argv += ["--vec-env", config.vec_env]
    if config.torch_threads != 1:
        argv += ["--threads", str(config.torch_threads)]
    return argv


def _write_hyperparams(plan: _Plan) -> None:
    """The entry used, in the zoo's format, so ``--hyperparams run/hyperparams.yml`` repeats it."""
    text = yaml.safe_dump({plan.config.env_id: _entry_ran(plan)}, sort_keys=False)
    atomic_write(plan.run_dir / "hyperparams.yml", text)


def _read_evaluations(run_dir: Path) -> list[dict[str, Any]]:
    try:
        data = json.loads((run_dir / EVALUATIONS).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return []
    return (
        [e for e in data if isinstance(e, dict) and "timesteps" in e]
        if isinstance(data, list)
        else []
    )
