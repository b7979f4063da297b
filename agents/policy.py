"""A trained agent as a policy with the baselines' interface.

:func:`load_policy` reads a run directory written by :func:`agents.train` and
returns a :class:`LoadedPolicy`::

    policy = load_policy("runs/ppo-FurutaHold-v0-0")
    policy.reset()
    action, state = policy.predict(obs, state=None, episode_start=None, deterministic=True)

It takes the raw Furuta observation (5,) or a batch (N, 5), exactly like the
controllers of :mod:`baselines.controllers`, and:

1. normalizes it with the run's saved VecNormalize statistics, frozen (they are
   never updated at evaluation);
2. asks the Stable-Baselines3 model for its action;
3. for a residual run, adds the base controller's action on the raw observation
   (with its own per-row memory, cleared by ``episode_start`` and ``reset``)
   and clips to [-1, 1], exactly as :class:`agents.residual.ResidualVecEnv`
   did in training.

Every problem with the directory (missing, no or malformed metadata.json, a
corrupt or foreign model.zip, bad normalization statistics) raises
:class:`agents.rundir.RunError`, a ValueError with a one-line message.
"""

from __future__ import annotations

import pickle
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from agents.hyperparams import ALGOS, RECURRENT, algo_class
from agents.residual import RESIDUALS, make_residual
from agents.rundir import MODEL, VECNORMALIZE, RunError, read_metadata

__all__ = ["LoadedPolicy", "load_policy"]

OBS_SIZE = 5
#: the raw observation sizes of the Furuta envs: 5, and 7 for FurutaSwingUp-v0 (sin θ2, cos θ2)
OBS_SIZES = (OBS_SIZE, 7)


class LoadedPolicy:
    """A Stable-Baselines3 model with its frozen normalization and residual base.

    Parameters
    ----------
    model : stable_baselines3 BaseAlgorithm
        The trained model.
    normalizer : VecNormalize or None
        Detached (no venv), ``training=False``: only ``normalize_obs`` is used.
    residual : controller or None
        The base controller whose action is added (residual runs).
    metadata : dict
        The run's metadata.json.
    path : Path, optional
        Where it was loaded from.
    """

    def __init__(
        self,
        model: Any,
        normalizer: Any = None,
        residual: Any = None,
        metadata: dict[str, Any] | None = None,
        path: Path | None = None,
    ) -> None:
        self.model = model
        self.normalizer = normalizer
        if normalizer is not None:
            normalizer.training = False
            normalizer.norm_reward = False
        self.residual = residual
        self.metadata = dict(metadata or {})
        self.path = path
        self.name = str(path) if path is not None else self.metadata.get("algorithm", "agent")
        #: the network has a memory (RecurrentPPO's LSTM)
        self.recurrent = any(isinstance(model, algo_class(a)) for a in RECURRENT)
        self._memory: Any = None  # the LSTM state after the last call, one row per episode

    def reset(self) -> None:
        """Forget the residual controller's memory and the network's (LSTM) state."""
        if self.residual is not None:
            self.residual.reset()
        self._memory = None

    def normalize(self, observation: np.ndarray) -> np.ndarray:
        """What the network sees: the observation(s) under the frozen statistics."""
        obs = np.asarray(observation, dtype=np.float32)
        return obs if self.normalizer is None else self.normalizer.normalize_obs(obs)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Normalized torque actions for one observation (5,) or a batch (N, 5).

        Returns ``(action, state)``: action of shape (1,) or (N, 1), float32 in
        [-1, 1]. A memoryless network passes ``state`` through. A recurrent one
        (``ppo_lstm``) returns its LSTM state, and keeps it like the baselines'
        controllers keep theirs: called with ``state=None``, it continues from
        its own last state (cleared by :meth:`reset`, per row by
        ``episode_start``, and when the batch size changes), so callers that
        only call ``reset()`` between episodes run it correctly; an explicit
        ``state`` (SB3's convention) is used as given.
        """
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        if single:
            obs = obs[None, :]
        size = self.model.observation_space.shape[0]
        if obs.ndim != 2 or obs.shape[1] != size:
            raise ValueError(
                f"observation must have shape ({size},) or (N, {size}), got {np.shape(observation)}"
            )
        if not np.all(np.isfinite(obs)):
            raise ValueError("observation must be finite")
        if self.recurrent:
            action, state = self._predict_recurrent(obs, state, episode_start, deterministic)
        else:
            action, _ = self.model.predict(self.normalize(obs), deterministic=deterministic)
        action = np.asarray(action, dtype=np.float32).reshape(len(obs), 1)
        if self.residual is not None:
            base, _ = self.residual.predict(obs, episode_start=episode_start)
            action = np.clip(action + base, -1.0, 1.0).astype(np.float32)
        return (action[0] if single else action), state

    def _predict_recurrent(
        self, obs: np.ndarray, state: Any, episode_start: Any, deterministic: bool
    ) -> tuple[np.ndarray, Any]:
        n = len(obs)
        if state is None:
            state = self._memory
            if state is not None and np.shape(state[0])[1] != n:
                state = None  # another batch: new episodes
        if episode_start is None:
            starts = np.full(n, state is None)
        else:
            starts = np.broadcast_to(np.asarray(episode_start, dtype=bool).reshape(-1), (n,))
        action, state = self.model.predict(
            self.normalize(obs),
            state=state,
            episode_start=np.array(starts, dtype=np.float32),
            deterministic=deterministic,
        )
        self._memory = state
        return action, state

    def __repr__(self) -> str:
        algo = self.metadata.get("algorithm", "?")
        residual = self.metadata.get("residual")
        extra = f" + {residual}" if residual else ""
        return f"LoadedPolicy({algo}{extra} on {self.metadata.get('env_id', '?')}, {self.name})"


def _load_model(algo: str, path: Path) -> Any:
    cls = algo_class(algo)
    if not path.is_file():
        raise RunError(f"{path.parent} has no {MODEL}")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # SB3 warns about objects it could not unpickle
            model = cls.load(path, device="cpu")
    except Exception as exc:  # any failure to read a foreign or damaged archive
        detail = str(exc).splitlines()[0] if str(exc) else ""
        raise RunError(
            f"cannot load {path}: not a valid Stable-Baselines3 {ALGOS[algo]} model "
            f"({type(exc).__name__}{': ' + detail if detail else ''})"
        ) from None
    obs_shape = getattr(model.observation_space, "shape", None)
    act_shape = getattr(model.action_space, "shape", None)
    if obs_shape not in [(n,) for n in OBS_SIZES] or act_shape != (1,):
        raise RunError(
            f"{path} is not a Furuta agent: observation space {model.observation_space}, "
            f"action space {model.action_space}"
        )
    return model


def _load_normalizer(path: Path) -> Any:
    from stable_baselines3.common.vec_env import VecNormalize

    try:
        with open(path, "rb") as f:
            normalizer = pickle.load(f)
    except FileNotFoundError:
        raise RunError(
            f"{path.parent} trained with normalization but has no {VECNORMALIZE}"
        ) from None
    except Exception as exc:  # a truncated or foreign pickle
        raise RunError(f"cannot load {path}: {type(exc).__name__}: {exc}") from None
    mean = getattr(getattr(normalizer, "obs_rms", None), "mean", None)
    if not isinstance(normalizer, VecNormalize) or np.shape(mean) not in [(n,) for n in OBS_SIZES]:
        raise RunError(f"{path} does not hold VecNormalize statistics of a Furuta env")
    return normalizer


def load_policy(path: str | Path, env: Any = None) -> LoadedPolicy:
    """Load a trained run (its directory, a snapshot in it, or its model.zip) as a policy.

    Parameters
    ----------
    path : str or Path
        A directory written by :func:`agents.train` (the run, ``best/`` or a
        checkpoint), or the ``model.zip`` inside one.
    env : optional
        The env the policy will act in, as for the baselines' ``for_env``: a
        Furuta env or wrapper, or a Gymnasium vector env of them in any mode
        (``gymnasium.make_vec``; ``predict`` takes its batched observations).
        A residual run's base controller then uses this env's control period
        and torque limit; a warning names any setting that differs from
        training. Without it, the training env's settings are used.

    Returns
    -------
    LoadedPolicy
        ``.predict``/``.reset`` like the baselines; ``.metadata`` is the run's
        metadata.json.

    Raises
    ------
    RunError
        (a ValueError) for a missing directory, missing or malformed metadata,
        a corrupt or foreign model.zip, or unusable normalization statistics.
    TypeError
        ``env`` is not a Furuta environment.
    """
    path = Path(path)
    directory = path.parent if path.suffix == ".zip" and path.is_file() else path
    meta = read_metadata(directory)
    algo = meta["algorithm"]
    if algo not in ALGOS:
        raise RunError(f"{directory / 'metadata.json'}: unknown algorithm {algo!r}")
    model = _load_model(algo, directory / MODEL)
    normalizer = _load_normalizer(directory / VECNORMALIZE) if meta["normalize"] else None
    residual = None
    if meta["residual"] is not None:
        if meta["residual"] not in RESIDUALS:
            raise RunError(f"{directory}: unknown residual base {meta['residual']!r}")
        control = meta["control"] if env is None else _control_of(env, meta)
        try:
            residual = make_residual(
                meta["residual"],
                dt=float(control["dt"]),
                torque_limit=float(control["torque_limit"]),
            )
        except (TypeError, KeyError, ValueError):
            raise RunError(f"malformed {directory / 'metadata.json'}: bad 'control'") from None
    elif env is not None:
        _control_of(env, meta)  # checks the env and warns about a change of settings
    return LoadedPolicy(model, normalizer, residual, meta, directory)


def _control_of(env: Any, meta: dict[str, Any]) -> dict[str, float]:
    """``{"dt", "torque_limit"}`` of ``env`` (single or vector, any mode), checked against
    the spaces of a Furuta agent; warns when they differ from the run's training env."""
    from furuta_gym.envinfo import config_of, single_spaces

    config = config_of(env)
    observation, action = single_spaces(env)
    if getattr(observation, "shape", None) not in [(n,) for n in OBS_SIZES] or getattr(
        action, "shape", None
    ) != (1,):
        raise TypeError(
            f"{env!r} does not have the Furuta spaces: observation {observation}, action {action}"
        )
    control = {"dt": config.dt, "torque_limit": config.torque_limit}
    trained = meta.get("control") or {}
    changed = [
        f"{name} {trained[name]} in training, {value} here"
        for name, value in control.items()
        if isinstance(trained.get(name), (int, float)) and abs(trained[name] - value) > 1e-12
    ]
    if changed:
        warnings.warn(
            f"{meta.get('algorithm', 'the agent')} acts in an env unlike its training env: "
            + "; ".join(changed),
            stacklevel=3,
        )
    return control
