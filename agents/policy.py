"""A trained agent as a policy with the baselines' interface.

:func:`load_policy` reads a run directory written by :func:`agents.train` and
returns a :class:`LoadedPolicy`::

    policy = load_policy("runs/ppo-FurutaHold-v0-0")
    policy.reset()
    action, state = policy.predict(obs, state=None, episode_start=None, deterministic=True)

It reads only the safe policy files (policy.json, policy.pt:
:mod:`agents.policy_format`) and metadata.json, and never unpickles: a
crafted model.zip or vecnormalize.pkl in the folder is not opened. It takes
the raw Furuta observation (5,) or a batch (N, 5), exactly like the
controllers of :mod:`baselines.controllers`, and:

1. normalizes it with the run's saved VecNormalize statistics, frozen (they are
   never updated at evaluation);
2. asks the Stable-Baselines3 policy network for its action;
3. for a residual run, adds the base controller's action on the raw observation
   (with its own per-row memory, cleared by ``episode_start`` and ``reset``)
   and clips to [-1, 1], exactly as :class:`agents.residual.ResidualVecEnv`
   did in training.

:meth:`LoadedPolicy.torch_module` gives steps 1-2 and the action scaling as
one ``torch.nn.Module``, for autograd.

Every problem with the directory (missing, no or malformed metadata.json,
missing, corrupt or foreign policy files, files of two different saves) raises
:class:`agents.rundir.RunError`, a ValueError with a one-line message. A run
saved before the safe format gets a message naming ``furuta export-policy``,
which converts a run the user trusts.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from agents import rundir
from agents.hyperparams import ALGOS
from agents.policy_format import POLICY_JSON, POLICY_WEIGHTS, ActorModule, read_policy
from agents.residual import RESIDUALS, make_residual
from agents.rundir import RunError, read_metadata

__all__ = ["LoadedPolicy", "load_policy"]

OBS_SIZE = 5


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
        self.residual = residual
        self.metadata = dict(metadata or {})
        self.path = path
        self.name = str(path) if path is not None else self.metadata.get("algorithm", "agent")

    def reset(self) -> None:
        """Forget the residual controller's memory (the network itself has none)."""
        if self.residual is not None:
            self.residual.reset()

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
        [-1, 1]; ``state`` is passed through (the networks are memoryless), or,
        for a recurrent policy, is its LSTM state (None to start).
        """
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        if single:
            obs = obs[None, :]
        if obs.ndim != 2 or obs.shape[1] != OBS_SIZE:
            raise ValueError(
                f"observation must have shape ({OBS_SIZE},) or (N, {OBS_SIZE}), "
                f"got {np.shape(observation)}"
            )
        if not np.all(np.isfinite(obs)):
            raise ValueError("observation must be finite")
        if getattr(self.model, "recurrent", False):
            action, state = self.model.predict(
                self.normalize(obs), state, episode_start, deterministic=deterministic
            )
        else:
            action, _ = self.model.predict(self.normalize(obs), deterministic=deterministic)
        action = np.asarray(action, dtype=np.float32).reshape(len(obs), 1)
        if self.residual is not None:
            base, _ = self.residual.predict(obs, episode_start=episode_start)
            action = np.clip(action + base, -1.0, 1.0).astype(np.float32)
        return (action[0] if single else action), state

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
            torch). Without it a residual run raises ValueError.
        """
        if self.residual is not None and not network_only:
            raise ValueError(
                "a residual policy adds the base controller's action outside torch; "
                "pass network_only=True for the network's part alone"
            )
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


def _load_safe(directory: Path, meta: dict[str, Any]) -> Any:
    """The SafePolicy of a snapshot, its files checked against metadata.json's hashes."""
    if "sha256" not in meta or not (directory / POLICY_JSON).exists():
        raise RunError(OLD_RUN.format(dir=directory, files=f"{POLICY_JSON}, {POLICY_WEIGHTS}"))
    rundir.check_files(directory, meta, (POLICY_JSON, POLICY_WEIGHTS))
    safe = read_policy(directory)
    if safe.spec.get("algorithm") != meta["algorithm"]:
        raise RunError(
            f"{directory / POLICY_JSON} holds a {safe.spec.get('algorithm')} policy, "
            f"metadata.json says {meta['algorithm']}"
        )
    obs_shape = getattr(safe.observation_space, "shape", None)
    act_shape = getattr(safe.action_space, "shape", None)
    if obs_shape != (OBS_SIZE,) or act_shape != (1,):
        raise RunError(
            f"{directory} is not a Furuta agent: observation space {safe.observation_space}, "
            f"action space {safe.action_space}"
        )
    if bool(meta["normalize"]) != (safe.normalization is not None):
        raise RunError(
            f"{directory / POLICY_JSON}: normalization statistics "
            f"{'missing' if meta['normalize'] else 'present'}, but metadata.json says "
            f"normalize={meta['normalize']!r}"
        )
    return safe


def load_policy(path: str | Path) -> LoadedPolicy:
    """Load a trained run (its directory, a snapshot in it, or its model.zip) as a policy.

    Parameters
    ----------
    path : str or Path
        A directory written by :func:`agents.train` (the run, ``best/`` or a
        checkpoint), or the ``policy.json`` (or ``model.zip``, which is not
        read) inside one.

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
    """
    path = Path(path)
    named_file = path.is_file() and path.name in (rundir.MODEL, POLICY_JSON)
    directory = path.parent if named_file else path
    meta = read_metadata(directory)
    algo = meta["algorithm"]
    if algo not in ALGOS:
        raise RunError(f"{directory / 'metadata.json'}: unknown algorithm {algo!r}")
    safe = _load_safe(directory, meta)
    residual = None
    if meta["residual"] is not None:
        if meta["residual"] not in RESIDUALS:
            raise RunError(f"{directory}: unknown residual base {meta['residual']!r}")
        control = meta["control"]
        try:
            residual = make_residual(
                meta["residual"],
                dt=float(control["dt"]),
                torque_limit=float(control["torque_limit"]),
            )
        except (TypeError, KeyError, ValueError):
            raise RunError(f"malformed {directory / 'metadata.json'}: bad 'control'") from None
    return LoadedPolicy(safe, safe.normalization, residual, meta, directory)
