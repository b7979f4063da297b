"""The configuration of a training run, as one dataclass.

Everything :func:`agents.train` does is decided by a :class:`TrainConfig`
(CleanRL style): read it top to bottom to know the set-up. ``furuta train``
builds one from its flags.
"""

from __future__ import annotations

import dataclasses
import json
import math
import numbers
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agents.bases import RESIDUALS, SWINGUP_RESIDUALS
from agents.errors import ConfigError
from agents.hyperparams import ALGOS
from furuta_gym.safeio import short

__all__ = [
    "PROJECT_ROOT",
    "RUNS_DIR",
    "VEC_ENVS",
    "TrainConfig",
    "portable_path",
    "project_file",
    "run_dir_name",
]

#: Where runs go unless ``out`` says otherwise.
RUNS_DIR = Path("runs")
#: The directory holding the ``agents`` package: the repository (or site-packages), so a
#: recipe recorded as ``agents/hyperparams/ppo.yml`` names the same file on every machine.
PROJECT_ROOT = Path(__file__).resolve().parent.parent


def portable_path(path: str | Path | None) -> str | None:
    """A path as a run records it: no machine's absolute path where it can be avoided.

    Relative to :data:`PROJECT_ROOT` when inside it (the shipped recipes:
    ``agents/hyperparams/ppo.yml``), else relative to the working directory when
    inside it, else as given (a user's own file elsewhere). POSIX separators.
    """
    if path is None:
        return None
    given = Path(path)
    if not given.is_absolute():
        return given.as_posix()
    resolved = given.resolve()
    for base in (PROJECT_ROOT, Path.cwd().resolve()):
        try:
            return resolved.relative_to(base).as_posix()
        except ValueError:
            continue
    return given.as_posix()


def project_file(path: str | Path) -> Path:
    """Where a recorded relative path is: under :data:`PROJECT_ROOT` when it exists there
    (how :func:`portable_path` records the project's files), else as given."""
    given = Path(path)
    if not given.is_absolute() and (PROJECT_ROOT / given).exists():
        return PROJECT_ROOT / given
    return given


def run_dir_name(
    algo: str, env_id: str, seed: int, residual: str | None = None, runs_dir: Path = RUNS_DIR
) -> Path:
    """The one naming scheme of run directories: ``runs/<algo>-<env>-seed<k>[-residual-<base>]``.

    ``furuta train`` writes there by default and ``furuta compare`` looks there.
    """
    name = f"{algo}-{env_id}-seed{seed}"
    if residual:
        name += f"-residual-{residual}"
    return Path(runs_dir) / name


#: Wall-clock seconds between checkpoints by default (besides checkpoint_freq): 5 minutes.
CHECKPOINT_SECONDS = 300.0
#: VecEnv implementations: the compiled batch (default) or SB3's DummyVecEnv of single envs.
VEC_ENVS = ("native", "dummy")


@dataclass
class TrainConfig:
    """One training run.

    Parameters
    ----------
    algo : {"ppo", "sac", "td3", "a2c", "ddpg", "tqc", "crossq", "ppo_lstm"}
        The Stable-Baselines3 algorithm (the last three from sb3-contrib;
        ``ppo_lstm`` is RecurrentPPO, rl_zoo3's name).
    env_id : str
        A Furuta env id (``furuta_gym.ENV_IDS``).
    timesteps : int, optional
        Training budget, env steps summed over the parallel envs; None: the
        hyperparameter entry's ``n_timesteps``.
    seed : int
        Seeds the networks, the exploration and the training envs (env i: seed + i).
    n_envs : int, optional
        Parallel environments; None: the entry's ``n_envs``.
    env_kwargs : dict
        Env options (``furuta_gym.FurutaConfig`` fields), over the entry's
        ``env_kwargs``. JSON values only, so the run can be recorded and resumed.
    hyperparams : str or Path, optional
        A hyperparameter file in rl-baselines3-zoo's format; None:
        ``agents/hyperparams/<algo>.yml``.
    overrides : dict
        Hyperparameters replacing the file's (same keys and formats).
    residual : {"hinf", "lqr", "lqg", "lqg-track", "swingup", "swingup-v1"}, optional
        Learn a residual on top of this controller (see :mod:`agents.residual`).
    out : Path, optional
        The run directory; None: ``runs/<algo>-<env_id>-<seed>`` (with
        ``-residual-<base>`` for residual runs).
    resume : Path, optional
        Continue the run in this directory from its newest checkpoint; its
        saved configuration applies, except ``timesteps`` (a new total budget,
        if given), ``progress_bar``, ``verbose`` and ``torch_threads``.
        ``algo`` and ``env_id`` must be the run's (``agents.saved_config(dir)``
        returns its configuration).
    overwrite : bool
        Replace a finished or interrupted run already in ``out``.
    progress_bar : bool
        Show SB3's progress bar.
    eval_freq : int, optional
        Env steps between evaluations; None: a tenth of the budget; 0: none.
    n_eval_episodes : int
        Episodes per evaluation (seeds ``eval_seed``, ``eval_seed + 1``, ...).
    eval_seed : int
        First evaluation seed, the same for every run so runs are compared on
        the same episodes (far from the training seeds).
    checkpoint_freq : int, optional
        Env steps between checkpoints; None: a fifth of the budget; 0: only
        at the end or on an interrupt.
    checkpoint_seconds : float
        Also checkpoint when this much wall-clock time (s) passed since the
        last one (default 300: a SIGKILL loses at most 5 minutes); 0: never
        on time. Taken between rollouts, once the collected steps are trained.
    tensorboard : bool
        Write TensorBoard logs to ``out/tb``.
    vec_env : {"native", "dummy"}
        The compiled batched VecEnv, or SB3's DummyVecEnv of single envs.
    torch_threads : int
        ``torch.set_num_threads`` for the run (small MLPs are fastest on one).
    verbose : int
        SB3's verbosity (0: quiet, 1: training logs).
    callbacks : list
        Extra SB3 callbacks (not recorded in the metadata).
    """

    algo: str
    env_id: str = "FurutaHold-v0"
    timesteps: int | None = None
    seed: int = 0
    n_envs: int | None = None
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    hyperparams: str | Path | None = None
    overrides: dict[str, Any] = field(default_factory=dict)
    residual: str | None = None
    out: Path | None = None
    resume: Path | None = None
    overwrite: bool = False
    progress_bar: bool = True
    eval_freq: int | None = None
    n_eval_episodes: int = 5
    eval_seed: int = 10_000
    checkpoint_freq: int | None = None
    checkpoint_seconds: float = CHECKPOINT_SECONDS
    tensorboard: bool = True
    vec_env: str = "native"
    torch_threads: int = 1
    verbose: int = 0
    callbacks: list[Any] = field(default_factory=list)

    def validate(self) -> None:
        """Check every field; raise :class:`ConfigError` naming the first bad one."""
        import furuta_gym

        if self.algo not in ALGOS:
            raise ConfigError(f"unknown algorithm {self.algo!r}; valid: {', '.join(ALGOS)}")
        if self.env_id not in furuta_gym.ENV_IDS:
            raise ConfigError(
                f"unknown env {self.env_id!r}; valid: {', '.join(furuta_gym.ENV_IDS)}"
            )
        _check_int("timesteps", self.timesteps, minimum=1, optional=True)
        _check_int("seed", self.seed, minimum=0)
        _check_int("n_envs", self.n_envs, minimum=1, optional=True)
        _check_int("eval_freq", self.eval_freq, minimum=0, optional=True)
        _check_int("n_eval_episodes", self.n_eval_episodes, minimum=1)
        _check_int("eval_seed", self.eval_seed, minimum=0)
        from furuta_gym.seeds import check_evaluation_seeds

        try:
            check_evaluation_seeds(self.eval_seed, self.n_eval_episodes, "eval_seed: validation")
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        _check_int("checkpoint_freq", self.checkpoint_freq, minimum=0, optional=True)
        seconds = self.checkpoint_seconds
        if isinstance(seconds, bool) or not isinstance(seconds, numbers.Real):
            raise ConfigError(f"checkpoint_seconds must be a number, got {seconds!r}")
        if not math.isfinite(seconds) or seconds < 0:
            raise ConfigError(f"checkpoint_seconds must be finite and >= 0, got {seconds!r}")
        _check_int("torch_threads", self.torch_threads, minimum=1)
        _check_int("verbose", self.verbose, minimum=0)
        if self.residual is not None and self.residual not in RESIDUALS:
            raise ConfigError(
                f"unknown residual base {self.residual!r}; valid: {', '.join(RESIDUALS)}"
            )
        if self.residual is not None and (self.residual in SWINGUP_RESIDUALS) != (
            self.env_id == "FurutaSwingUp-v0"
        ):
            raise ConfigError(
                f"a residual on {self.residual} does not fit {self.env_id}: the swing-up "
                "controller is the base of FurutaSwingUp-v0, hinf and lqr of the other envs"
            )
        if self.vec_env not in VEC_ENVS:
            raise ConfigError(f"unknown vec_env {self.vec_env!r}; valid: {', '.join(VEC_ENVS)}")
        for name in ("env_kwargs", "overrides"):
            value = getattr(self, name)
            if not isinstance(value, dict):
                raise ConfigError(f"{name} must be a dict, got {type(value).__name__}")
            try:
                json.dumps(value, allow_nan=False)
            except (TypeError, ValueError) as exc:
                raise ConfigError(
                    f"{name} must hold JSON values (numbers, strings, lists, dicts) so the run "
                    f"can be recorded and resumed: {exc}"
                ) from None

    def run_dir(self) -> Path:
        """The run directory: ``out``, the resumed run, or the default scheme."""
        if self.resume is not None:
            return Path(self.resume)
        if self.out is not None:
            return Path(self.out)
        return run_dir_name(self.algo, self.env_id, self.seed, self.residual)

    def to_dict(self) -> dict[str, Any]:
        """The recorded fields (JSON values; callbacks left out)."""
        out = {}
        for f in dataclasses.fields(self):
            if f.name == "callbacks":
                continue
            value = getattr(self, f.name)
            out[f.name] = str(value) if isinstance(value, Path) else value
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainConfig:
        """Inverse of :meth:`to_dict` (unknown keys are ignored, for older runs)."""
        names = {f.name for f in dataclasses.fields(cls)} - {"callbacks"}
        kwargs = {k: v for k, v in data.items() if k in names}
        for name in ("out", "resume"):
            if kwargs.get(name) is not None:
                kwargs[name] = Path(kwargs[name])
        return cls(**kwargs)


def _check_int(name: str, value: Any, *, minimum: int, optional: bool = False) -> None:
    if value is None and optional:
        return
    ok = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if not ok or value < minimum:
        kind = "a positive integer" if minimum == 1 else f"an integer >= {minimum}"
        raise ConfigError(f"{name} must be {kind}, got {short(value)}")
