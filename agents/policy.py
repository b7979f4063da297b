"""A trained agent as a policy with the baselines' interface.

:func:`load_policy` reads a run directory written by :func:`agents.train` and
returns a :class:`LoadedPolicy`::

    policy = load_policy("runs/ppo-FurutaHold-v0-seed0")
    policy.reset()
    action, state = policy.predict(obs, state=None, episode_start=None, deterministic=True)

It reads only the safe policy files (policy.json, policy.pt:
:mod:`agents.policy_format`) and metadata.json, and never unpickles: a
crafted model.zip or vecnormalize.pkl in the folder is not opened. It takes
the raw Furuta observation (5,) or a batch (N, 5), exactly like the
controllers of :mod:`baselines.controllers`, and:

1. turns it into what the network trained on, with the run's observation
   options (``mask_theta1``, ``history``, recorded in its metadata) through
   the env's own :class:`furuta_gym.observation.AgentObservation`, which
   keeps the last observations and this policy's own last actions per row
   (cleared by ``episode_start`` and ``reset``); then normalizes it with the
   run's saved VecNormalize statistics, frozen (they are never updated at
   evaluation);
2. asks the Stable-Baselines3 policy network for its action;
3. for a residual run, adds the base controller's action on the raw observation
   (with its own per-row memory, cleared by ``episode_start`` and ``reset``)
   and clips to [-1, 1], exactly as :class:`agents.residual.ResidualVecEnv`
   did in training. A run trained with ``limit_observation`` also shows the network the
   torque limit its base is told, over the run's own (:func:`agents.residual.limit_column`,
   appended after step 1's observation), as the wrapper did in training; one trained with
   ``residual_scale`` scales the network's action by it before the base's is added.

:meth:`LoadedPolicy.torch_module` gives steps 1-2 and the action scaling as
one ``torch.nn.Module``, for autograd.

Every problem with the directory (missing, no or malformed metadata.json,
missing, corrupt or foreign policy files, files of two different saves) raises
:class:`agents.rundir.RunError`, a ValueError with a one-line message. A run
saved before the safe format gets a message naming ``furuta export-policy``,
which converts a run the user trusts.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from agents import rundir
from agents.hyperparams import ALGOS, RECURRENT, algo_class
from agents.policy_format import POLICY_JSON, POLICY_WEIGHTS, ActorModule, read_policy
from agents.residual import (
    LIMIT_OBSERVATION,
    RESIDUAL_SCALE,
    RESIDUALS,
    FilteredBase,
    feed_applied,
    gate_policy,
    limit_column,
    make_residual,
    scaled,
)
from agents.rundir import RunError, read_metadata
from furuta_gym.observation import (
    OBS_SIZE,
    AgentObservation,
    ObservationOptions,
    observation_options,
)
from furuta_gym.safeio import short

if TYPE_CHECKING:
    from baselines.controllers import Controller

__all__ = ["LoadedPolicy", "limit_nominal", "load_policy", "residual_scale", "run_observation"]


def raw_observation_size(metadata: dict[str, Any]) -> int:
    """The size of the env's raw observation a run was trained on: 5, or 7 on
    FurutaSwingUp-v0 (sin θ2 and cos θ2 appended)."""
    from furuta_gym.batch import SWINGUP_OBS_SIZE

    return SWINGUP_OBS_SIZE if metadata.get("env_id") == "FurutaSwingUp-v0" else OBS_SIZE


def limit_nominal(metadata: dict[str, Any]) -> float | None:
    """The run's own torque limit (N·m) if its network is told its base's limit
    (``limit_observation`` in the entry it ran, :mod:`agents.residual`), else None."""
    entry = metadata.get("hyperparams") or {}
    if not (isinstance(entry, dict) and entry.get(LIMIT_OBSERVATION) is True):
        return None
    return float((metadata.get("control") or {})["torque_limit"])


def residual_scale(metadata: dict[str, Any]) -> float:
    """The run's ``residual_scale`` (the entry it ran, :mod:`agents.residual`), default 1."""
    entry = metadata.get("hyperparams") or {}
    scale = entry.get(RESIDUAL_SCALE, 1.0) if isinstance(entry, dict) else 1.0
    if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not 0 < scale <= 1:
        raise ValueError(f"residual_scale must be a number in (0, 1], got {short(scale)}")
    return float(scale)


def run_observation(metadata: dict[str, Any]) -> ObservationOptions:
    """A run's observation options (``mask_theta1``, ``history``, ``command_filter``) from
    its metadata."""
    recorded = metadata.get("observation")
    if recorded is None:  # runs recorded before the option existed: their env options
        recorded = metadata.get("env_kwargs") or {}
    return observation_options(recorded)


def run_dt(metadata: dict[str, Any]) -> float | None:
    """The control period (s) a run trained at (its metadata's ``control.dt``; None if not
    recorded): the period of its filtered command (``command_filter``)."""
    dt = (metadata.get("control") or {}).get("dt")
    return float(dt) if isinstance(dt, (int, float)) and not isinstance(dt, bool) else None


class LoadedPolicy:
    """A Stable-Baselines3 model with its frozen normalization and residual base.

    Parameters
    ----------
    model : agents.policy_format.SafePolicy or stable_baselines3 BaseAlgorithm
        The trained network (loaded from the safe files, or live in training).
    normalizer : agents.policy_format.ObsNormalization or None
        The frozen observation statistics: only ``normalize_obs`` is used.
    residual : controller or None
        The base controller whose action is added (residual runs).
    metadata : dict
        The run's metadata.json.
    path : Path, optional
        Where it was loaded from.
    observation : dict, optional
        The observation options the network trained with (``mask_theta1``,
        ``history``); default: the metadata's.
    limit : float, optional
        ``limit_observation``: the run's own torque limit, N·m; the network is shown
        ``residual.torque_limit / limit`` as its last input. Default: the metadata's
        (:func:`limit_nominal`).
    scale : float, optional
        ``residual_scale``: the network's action is multiplied by it before the base's is
        added. Default: the metadata's (:func:`residual_scale`).

    Raises
    ------
    ValueError
        ``limit``, or a ``scale`` other than 1, without a residual (no base).
    """

    def __init__(
        self,
        model: Any,
        normalizer: Any = None,
        residual: Controller | FilteredBase | None = None,
        metadata: dict[str, Any] | None = None,
        path: Path | None = None,
        observation: Mapping[str, Any] | None = None,
        limit: float | None = None,
        scale: float | None = None,
    ) -> None:
        self.model = model
        self.normalizer = normalizer
        self.residual = residual
        self.metadata = dict(metadata or {})
        self.path = path
        self.name = str(path) if path is not None else self.metadata.get("algorithm", "agent")
        options = observation if observation is not None else run_observation(self.metadata)
        self.observation_options = observation_options(options)
        #: the control period of the filtered command (the training env's), s
        self.dt = run_dt(self.metadata)
        self.raw_size = raw_observation_size(self.metadata)
        #: limit_observation's run torque limit, N·m (None: the network is not told it)
        self.limit_nominal = limit if limit is not None else limit_nominal(self.metadata)
        if self.limit_nominal is not None and residual is None:
            raise ValueError("limit_observation tells the network its base's limit: no base")
        #: residual_scale: the network's action is multiplied by it (1: unchanged)
        self.residual_scale = scale if scale is not None else residual_scale(self.metadata)
        if self.residual_scale != 1.0 and residual is None:
            raise ValueError("residual_scale scales a residual's action: no base")
        self._agent: AgentObservation | None = None
        self._last_action: np.ndarray | None = None

        #: the network has a memory (RecurrentPPO's LSTM)
        self.recurrent = bool(getattr(model, "recurrent", False)) or any(
            isinstance(model, algo_class(a)) for a in RECURRENT
        )
        self._memory: Any = None  # the LSTM state after the last call, one row per episode

    def reset(self) -> None:
        """Forget the observation history, the residual controller's memory and the
        network's (LSTM) state."""
        self._agent = None
        self._last_action = None
        if self.residual is not None:
            self.residual.reset()
        self._memory = None

    def agent_observation(
        self, observation: np.ndarray, episode_start: np.ndarray | None = None
    ) -> np.ndarray:
        """What the network is given for raw observations (N, 5), before normalization.

        Advances the history (with the actions this policy returned last), so
        call it once per step; rows with ``episode_start`` (all rows on the
        first call, or when N changes) start a new history.
        """
        obs = np.asarray(observation, dtype=np.float32)
        opts = self.observation_options
        if not opts["mask_theta1"] and opts["history"] == 0 and "command_filter" not in opts:
            return obs
        n = len(obs)
        agent = self._agent
        if agent is None or agent.num_envs != n or self._last_action is None:
            agent = self._agent = AgentObservation(n, **opts, dt=self.dt, raw_size=self.raw_size)
            agent.reset(None, obs)
            return agent.obs.copy()
        agent.push(obs, self._last_action)
        if episode_start is not None:
            starts = np.flatnonzero(np.asarray(episode_start, dtype=bool).reshape(-1))
            if len(starts):
                agent.reset(starts, obs[starts])
        return agent.obs.copy()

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
        size = self.raw_size
        if obs.ndim != 2 or obs.shape[1] != size:
            raise ValueError(
                f"observation must have shape ({size},) or (N, {size}), got {np.shape(observation)}"
            )
        if not np.all(np.isfinite(obs)):
            raise ValueError("observation must be finite")
        seen = self.agent_observation(obs, episode_start)
        if self.limit_nominal is not None:  # the limit the base is told, as in training
            assert self.residual is not None  # (checked in __init__)
            told = limit_column(self.residual.torque_limit, self.limit_nominal, len(obs))
            seen = np.concatenate([seen, told], axis=1)
        if self.recurrent:
            action, state = self._predict_recurrent(seen, state, episode_start, deterministic)
        else:
            action, _ = self.model.predict(self.normalize(seen), deterministic=deterministic)
        action = np.asarray(action, dtype=np.float32).reshape(len(obs), 1)
        if self.residual is not None:
            base, _ = self.residual.predict(obs, episode_start=episode_start)
            action = gate_policy(self.residual, scaled(action, self.residual_scale))
            action = np.clip(action + base, -1.0, 1.0).astype(np.float32)
            feed_applied(self.residual, base, action)
        self._last_action = np.clip(action[:, 0], -1.0, 1.0)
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

    def torch_module(self, network_only: bool = False) -> Any:
        """The policy as a ``torch.nn.Module``: raw observations (N, 5) -> actions (N, 1).

        Normalization (frozen statistics) -> network (deterministic action) ->
        action scaling to [-1, 1], all in torch, so autograd differentiates the
        action with respect to the observation (or the weights). It computes
        what :meth:`predict` returns, in float32.

        Parameters
        ----------
        network_only : bool
            For a residual run, accept a module without the base controller's
            action (which :meth:`predict` adds, with its own memory, outside
            torch). Without it a residual run raises ValueError. (A
            ``limit_observation`` run's module takes the limit column last.)

        Raises
        ------
        NotImplementedError
            For a recurrent policy (its action depends on its LSTM state).
        """
        if self.residual is not None and not network_only:
            raise ValueError(
                "a residual policy adds the base controller's action outside torch; "
                "pass network_only=True for the network's part alone"
            )
        if self.recurrent:
            raise NotImplementedError("a recurrent policy has no stateless torch module")
        if hasattr(self.model, "torch_module"):
            return self.model.torch_module()
        return ActorModule(self.model.policy, self.normalizer)

    def __repr__(self) -> str:
        algo = self.metadata.get("algorithm", "?")
        residual = self.metadata.get("residual")
        extra = f" + {residual}" if residual else ""
        return f"LoadedPolicy({algo}{extra} on {self.metadata.get('env_id', '?')}, {self.name})"


OLD_RUN = (
    "{dir} was saved without the safe policy files ({files}) that evaluation reads "
    "(an older furuta-gym); if you trust where it came from, convert it with: "
    "furuta export-policy {dir}"
)


def _load_safe(directory: Path, meta: dict[str, Any], obs_size: int = OBS_SIZE) -> Any:
    """The SafePolicy of a snapshot, its files checked against metadata.json's hashes."""
    if "sha256" not in meta or not (directory / POLICY_JSON).exists():
        raise RunError(OLD_RUN.format(dir=directory, files=f"{POLICY_JSON}, {POLICY_WEIGHTS}"))
    try:
        rundir.check_files(directory, meta, (POLICY_JSON, POLICY_WEIGHTS))
    except RunError as exc:
        latest = rundir.latest_checkpoint(directory)
        if latest is None:
            raise
        raise RunError(f"{exc}; the newest checkpoint is {latest} ({latest.name} steps)") from None
    safe = read_policy(directory)
    if safe.spec.get("algorithm") != meta["algorithm"]:
        raise RunError(
            f"{directory / POLICY_JSON} holds a {safe.spec.get('algorithm')} policy, "
            f"metadata.json says {meta['algorithm']}"
        )
    obs_shape = getattr(safe.observation_space, "shape", None)
    act_shape = getattr(safe.action_space, "shape", None)
    if obs_shape != (obs_size,) or act_shape != (1,):
        raise RunError(
            f"{directory} is not a Furuta agent: observation space {safe.observation_space}, "
            f"action space {safe.action_space}"
        )
    if bool(meta["normalize"]) != (safe.normalization is not None):
        raise RunError(
            f"{directory / POLICY_JSON}: normalization statistics "
            f"{'missing' if meta['normalize'] else 'present'}, but metadata.json says "
            f"normalize={short(meta['normalize'])}"
        )
    return safe


def load_policy(path: str | Path, env: Any = None) -> LoadedPolicy:
    """Load a trained run (its directory or a snapshot in it) as a policy, without unpickling.

    Parameters
    ----------
    path : str or Path
        A directory written by :func:`agents.train` (the run, ``best/`` or a
        checkpoint), or the ``policy.json`` (or ``model.zip``, which is not
        read) inside one.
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
        missing, corrupt or foreign policy files, files of two saves, or a run
        saved before the safe format (convert it with ``furuta export-policy``).
    TypeError
        ``env`` is not a Furuta environment.
    """
    path = Path(path)
    named_file = path.is_file() and path.name in (rundir.MODEL, POLICY_JSON)
    directory = path.parent if named_file else path
    meta = read_metadata(directory)
    algo = meta["algorithm"]
    if algo not in ALGOS:
        raise RunError(f"{directory / 'metadata.json'}: unknown algorithm {short(algo)}")
    try:
        observation = run_observation(meta)
        size = AgentObservation(
            1, **observation, dt=run_dt(meta), raw_size=raw_observation_size(meta)
        ).size
        told = limit_nominal(meta)
        residual_scale(meta)
    except (TypeError, ValueError, KeyError):
        raise RunError(
            f"malformed {directory / 'metadata.json'}: bad observation or residual options"
        ) from None
    if told is not None and meta["residual"] is None:
        raise RunError(
            f"malformed {directory / 'metadata.json'}: limit_observation without a residual"
        )
    safe = _load_safe(directory, meta, size + (told is not None))
    residual = None
    if meta["residual"] is not None:
        if meta["residual"] not in RESIDUALS:
            raise RunError(f"{directory}: unknown residual base {short(meta['residual'])}")
        control = meta["control"] if env is None else _control_of(env, meta, safe)
        try:
            residual = make_residual(
                meta["residual"],
                dt=float(control["dt"]),
                torque_limit=float(control["torque_limit"]),
            )
        except (TypeError, KeyError, ValueError):
            raise RunError(f"malformed {directory / 'metadata.json'}: bad 'control'") from None
    elif env is not None:
        _control_of(env, meta, safe)  # checks the env, warns about a change of settings
    return LoadedPolicy(safe, safe.normalization, residual, meta, directory, observation)


def _control_of(env: Any, meta: dict[str, Any], model: Any) -> dict[str, float]:
    """``{"dt", "torque_limit"}`` of ``env`` (single or vector, any mode), whose spaces must
    be the model's; warns when the settings differ from the run's training env."""
    from furuta_gym.envinfo import config_of, single_spaces

    config = config_of(env)
    observation, action = single_spaces(env)
    raw = (raw_observation_size(meta),)
    if getattr(observation, "shape", None) != raw or getattr(action, "shape", None) != (1,):
        raise TypeError(
            f"{short(env)} does not have the agent's spaces: observation {observation}, action "
            f"{action}; the agent takes raw observations of shape {raw} and acts in shape (1,)"
        )
    control = {"dt": config.dt, "torque_limit": config.torque_limit}
    trained = meta.get("control") or {}
    changed = [
        f"{name} {trained[name]} in training, {value} here"
        for name, value in control.items()
        if isinstance(trained.get(name), (int, float)) and abs(trained[name] - value) > 1e-12
    ]
    privileged = bool((meta.get("env_kwargs") or {}).get("privileged", False))
    if privileged != bool(config.privileged):
        changed.append(f"privileged={privileged} in training, {bool(config.privileged)} here")
    if changed:
        warnings.warn(
            f"{meta.get('algorithm', 'the agent')} acts in an env unlike its training env: "
            + "; ".join(changed),
            stacklevel=3,
        )
    return control
