"""The safe policy format: a trained network as tensors and JSON, loaded without pickle.

Loading a Stable-Baselines3 ``model.zip`` or a ``vecnormalize.pkl`` unpickles
Python objects, and unpickling runs whatever code the file names. Every
evaluation path of the project (``agents.load_policy``, ``furuta rollout``,
``evaluate``, ``play``, ``compare``, ``--replay`` and the shipped agents) reads
this format instead; only ``furuta train --resume`` still opens SB3's files.

Format ``furuta-gym/policy``, version :data:`FORMAT_VERSION` (1). A snapshot
directory holds, beside its ``metadata.json``:

``policy.pt``
    The ``state_dict`` of the SB3 policy module (actor and critics), a flat
    ``{name: tensor}`` mapping written by ``torch.save`` and read with
    ``torch.load(..., weights_only=True)``, which refuses anything but
    tensors and plain containers.
``policy.json``
    Everything else, as JSON::

        {
          "format": "furuta-gym/policy",
          "format_version": 1,
          "algorithm": "ppo",                      # the SB3 algorithm it came from
          "policy_class": "stable_baselines3.common.policies.ActorCriticPolicy",
          "policy_kwargs": {...},                  # the class's constructor arguments
          "observation_space": {"type": "Box", "low": [...], "high": [...],
                                "shape": [5], "dtype": "float32"},
          "action_space": {"type": "Box", ...},
          "recurrent": false,                      # LSTM state carried by predict
          "normalization": null | {                # VecNormalize's observation transform
              "norm_obs": true, "mean": [...], "var": [...], "count": 1234.0,
              "clip_obs": 10.0, "epsilon": 1e-08,
              "norm_reward": true, "clip_reward": 10.0, "gamma": 0.99
          },
          "weights": "policy.pt",
          "weights_sha256": "..."                  # checked before torch.load
        }

``policy_kwargs`` is SB3's own ``_get_constructor_parameters()`` (over the
algorithm's ``policy_kwargs``, for what a class leaves out) minus the spaces
and the learning-rate schedule (the optimizer is irrelevant to
inference and gets a zero rate). Classes in it (activation, optimizer,
features extractor) are written as dotted names and resolved only inside
:data:`CLASS_NAMESPACES` (``torch.nn``, ``torch.optim``, SB3's
``torch_layers``); nothing is imported by name from the file. Non-finite
floats (the observation bounds are ±inf) are written as the strings
``"inf"``, ``"-inf"`` and ``"nan"``; every finite float is written with
Python's shortest round-trip repr, so the statistics load bit for bit.

The policy is rebuilt by instantiating the class named in ``policy_class``,
which must be registered in :data:`POLICY_CLASSES` (PPO and A2C's
ActorCriticPolicy, SAC's SACPolicy, TD3 and DDPG's TD3Policy, and sb3-contrib's
TQCPolicy, CrossQPolicy and RecurrentActorCriticPolicy);
:func:`register_policy_class` adds another. The weights are then loaded with
``load_state_dict(strict=True)``.

:func:`read_policy` returns a :class:`SafePolicy`: SB3's ``predict`` on
normalized observations, plus :meth:`SafePolicy.torch_module`, a
``torch.nn.Module`` from raw observation to action (normalization -> network
-> action scaling, deterministic), through which autograd differentiates.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from agents.errors import RunError
from furuta_gym.runinfo import atomic_open, atomic_write, sha256
from furuta_gym.safeio import InputError, load_json, read_bytes, read_text, short

__all__ = [
    "CLASS_NAMESPACES",
    "FORMAT",
    "FORMAT_VERSION",
    "POLICY_CLASSES",
    "POLICY_JSON",
    "POLICY_WEIGHTS",
    "ActorModule",
    "ObsNormalization",
    "SafePolicy",
    "read_policy",
    "register_policy_class",
    "sha256",
    "write_policy",
]

FORMAT = "furuta-gym/policy"
FORMAT_VERSION = 1
POLICY_JSON = "policy.json"
POLICY_WEIGHTS = "policy.pt"


# --------------------------------------------------------------------------- registries
def _sb3_classes() -> dict[str, Callable[[], type]]:
    def sb3(module: str, name: str) -> Callable[[], type]:
        def get() -> type:
            import importlib

            return getattr(importlib.import_module(module), name)

        return get

    return {
        "stable_baselines3.common.policies.ActorCriticPolicy": sb3(
            "stable_baselines3.common.policies", "ActorCriticPolicy"
        ),
        "stable_baselines3.sac.policies.SACPolicy": sb3(
            "stable_baselines3.sac.policies", "SACPolicy"
        ),
        "stable_baselines3.td3.policies.TD3Policy": sb3(
            "stable_baselines3.td3.policies", "TD3Policy"
        ),
        "sb3_contrib.tqc.policies.TQCPolicy": sb3("sb3_contrib.tqc.policies", "TQCPolicy"),
        "sb3_contrib.crossq.policies.CrossQPolicy": sb3(
            "sb3_contrib.crossq.policies", "CrossQPolicy"
        ),
        "sb3_contrib.common.recurrent.policies.RecurrentActorCriticPolicy": sb3(
            "sb3_contrib.common.recurrent.policies", "RecurrentActorCriticPolicy"
        ),
    }


#: dotted class name -> function returning the SB3 policy class (imported only when used)
POLICY_CLASSES: dict[str, Callable[[], type]] = _sb3_classes()
#: policy classes whose ``predict`` carries a recurrent state
RECURRENT = {"sb3_contrib.common.recurrent.policies.RecurrentActorCriticPolicy"}

#: where the classes named inside policy_kwargs may come from (module name -> import)
CLASS_NAMESPACES = ("torch.nn", "torch.optim", "stable_baselines3.common.torch_layers")


def register_policy_class(cls: type, *, recurrent: bool = False) -> str:
    """Allow :func:`read_policy` to rebuild policies of class ``cls``; returns its dotted name.

    Parameters
    ----------
    cls : type
        A subclass of SB3's ``BasePolicy`` whose constructor takes
        ``(observation_space, action_space, lr_schedule, **policy_kwargs)``.
    recurrent : bool
        Its ``predict`` takes and returns a hidden state (like RecurrentPPO's).
    """
    name = _dotted(cls)
    POLICY_CLASSES[name] = lambda: cls
    if recurrent:
        RECURRENT.add(name)
    return name


def _dotted(cls: type) -> str:
    return f"{cls.__module__}.{cls.__qualname__}"


def _namespaces() -> dict[str, Any]:
    import importlib

    return {name: importlib.import_module(name) for name in CLASS_NAMESPACES}


# --------------------------------------------------------------------------- JSON values
def _encode(value: Any) -> Any:
    """A JSON value for a constructor argument (classes by name, inf as strings)."""
    if isinstance(value, type):
        class_name = value.__name__
        for name, module in _namespaces().items():
            if getattr(module, class_name, None) is value:
                return {"__class__": f"{name}.{class_name}"}
        raise ValueError(
            f"cannot write class {_dotted(value)} into {POLICY_JSON}: only classes of "
            f"{', '.join(CLASS_NAMESPACES)} are allowed"
        )
    if isinstance(value, dict):
        return {str(k): _encode(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_encode(v) for v in value]
    if isinstance(value, np.ndarray):
        return [_encode(v) for v in value.tolist()]
    if isinstance(value, (np.floating, float)):
        value = float(value)
        return value if math.isfinite(value) else str(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if value is None or isinstance(value, (bool, int, str)):
        return value
    raise ValueError(f"cannot write a {type(value).__name__} into {POLICY_JSON}: {short(value)}")


def _decode(value: Any, where: str) -> Any:
    if isinstance(value, dict):
        if set(value) == {"__class__"}:
            return _resolve_class(value["__class__"], where)
        return {k: _decode(v, where) for k, v in value.items()}
    if isinstance(value, list):
        return [_decode(v, where) for v in value]
    return value


def _resolve_class(name: Any, where: str) -> type:
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

    module, _, attr = str(name).rpartition(".")
    namespace = _namespaces().get(module)
    cls = getattr(namespace, attr, None) if namespace is not None and attr.isidentifier() else None
    allowed = (torch.nn.Module, torch.optim.Optimizer, BaseFeaturesExtractor)
    if not (isinstance(cls, type) and issubclass(cls, allowed)):
        raise RunError(
            f"{where}: class {short(name)} is not allowed (only modules and optimizers of "
            f"{', '.join(CLASS_NAMESPACES)})"
        )
    return cls


def _floats(values: Any, where: str) -> np.ndarray:
    try:
        return np.array([float(v) for v in values], dtype=np.float64)
    except (TypeError, ValueError):
        raise RunError(f"{where}: expected a list of numbers") from None


def _encode_space(space: Any) -> dict[str, Any]:
    from gymnasium import spaces

    if not isinstance(space, spaces.Box):
        raise ValueError(f"the safe policy format stores Box spaces only, got {space}")
    return {
        "type": "Box",
        "low": _encode(space.low.astype(np.float64).ravel()),
        "high": _encode(space.high.astype(np.float64).ravel()),
        "shape": list(space.shape),
        "dtype": str(space.dtype),
    }


def _decode_space(data: Any, where: str) -> Any:
    from gymnasium import spaces

    try:
        if data["type"] != "Box" or data["dtype"] not in ("float32", "float64"):
            raise ValueError
        shape = tuple(int(n) for n in data["shape"])
        dtype = np.dtype(data["dtype"])
        low = _floats(data["low"], where).reshape(shape).astype(dtype)
        high = _floats(data["high"], where).reshape(shape).astype(dtype)
        return spaces.Box(low, high, shape, dtype=dtype)
    except (KeyError, TypeError, ValueError):
        raise RunError(f"{where}: not a valid Box space") from None


# --------------------------------------------------------------------------- normalization
@dataclass(frozen=True)
class ObsNormalization:
    """VecNormalize's frozen observation transform, ``clip((obs - mean)/sqrt(var + eps), ±clip)``.

    Parameters
    ----------
    mean, var : ndarray
        Running mean and variance of the observations, float64, shape of the
        observation.
    count : float
        Samples behind them.
    clip_obs : float
        Bound of the normalized observation.
    epsilon : float
        Added to the variance.
    norm_obs : bool
        False: observations pass unchanged (a run that normalized rewards only).
    norm_reward, clip_reward, gamma
        The reward side of VecNormalize, recorded for completeness (evaluation
        never normalizes rewards).
    """

    mean: np.ndarray
    var: np.ndarray
    count: float
    clip_obs: float
    epsilon: float
    norm_obs: bool = True
    norm_reward: bool = False
    clip_reward: float = 10.0
    gamma: float = 0.99

    @classmethod
    def from_vecnormalize(cls, vecnormalize: Any) -> ObsNormalization:
        """A frozen copy of a live VecNormalize's statistics (Box observations)."""
        rms = vecnormalize.obs_rms
        return cls(
            mean=np.array(rms.mean, dtype=np.float64),
            var=np.array(rms.var, dtype=np.float64),
            count=float(rms.count),
            clip_obs=float(vecnormalize.clip_obs),
            epsilon=float(vecnormalize.epsilon),
            norm_obs=bool(vecnormalize.norm_obs),
            norm_reward=bool(vecnormalize.norm_reward),
            clip_reward=float(vecnormalize.clip_reward),
            gamma=float(vecnormalize.gamma),
        )

    def normalize_obs(self, obs: np.ndarray) -> np.ndarray:
        """Exactly VecNormalize.normalize_obs (float32 out), without the VecNormalize."""
        if not self.norm_obs:
            return np.asarray(obs)
        out = np.clip(
            (obs - self.mean) / np.sqrt(self.var + self.epsilon), -self.clip_obs, self.clip_obs
        )
        return out.astype(np.float32)

    def to_json(self) -> dict[str, Any]:
        """The statistics as JSON-safe values (arrays as lists), as ``policy.json`` stores them."""
        return {
            "norm_obs": self.norm_obs,
            "mean": _encode(self.mean),
            "var": _encode(self.var),
            "count": _encode(self.count),
            "clip_obs": _encode(self.clip_obs),
            "epsilon": _encode(self.epsilon),
            "norm_reward": self.norm_reward,
            "clip_reward": _encode(self.clip_reward),
            "gamma": _encode(self.gamma),
        }

    @classmethod
    def from_json(cls, data: Any, shape: tuple[int, ...], where: str) -> ObsNormalization:
        """Read :meth:`to_json`'s output back, checked against the observation ``shape``.

        ``where`` names the file in the error a malformed entry raises.
        """
        try:
            norm = cls(
                mean=_floats(data["mean"], where),
                var=_floats(data["var"], where),
                count=float(data["count"]),
                clip_obs=float(data["clip_obs"]),
                epsilon=float(data["epsilon"]),
                norm_obs=bool(data["norm_obs"]),
                norm_reward=bool(data.get("norm_reward", False)),
                clip_reward=float(data.get("clip_reward", 10.0)),
                gamma=float(data.get("gamma", 0.99)),
            )
        except (KeyError, TypeError, ValueError):
            raise RunError(f"{where}: malformed 'normalization'") from None
        if norm.mean.shape != (int(np.prod(shape)),) or norm.var.shape != norm.mean.shape:
            raise RunError(f"{where}: normalization statistics do not fit observations {shape}")
        finite = [norm.clip_obs, norm.epsilon, *norm.mean, *norm.var]
        if not all(math.isfinite(v) for v in finite) or np.any(norm.var < 0) or norm.epsilon < 0:
            raise RunError(f"{where}: normalization statistics are not finite and non-negative")
        return replace(norm, mean=norm.mean.reshape(shape), var=norm.var.reshape(shape))


# --------------------------------------------------------------------------- the policy
def _zero_rate(_progress_remaining: float) -> float:
    """The learning-rate schedule of a loaded policy: it is never trained."""
    return 0.0


class SafePolicy:
    """An SB3 policy rebuilt from the safe format, with its observation transform.

    Attributes
    ----------
    policy : stable_baselines3.common.policies.BasePolicy
        The network (a ``torch.nn.Module``) in evaluation mode, on the CPU.
    normalization : ObsNormalization or None
    spec : dict
        The parsed policy.json.
    recurrent : bool
        Whether ``predict`` carries a hidden state.
    """

    def __init__(
        self, policy: Any, normalization: ObsNormalization | None, spec: dict[str, Any]
    ) -> None:
        self.policy = policy
        self.normalization = normalization
        self.spec = spec
        self.recurrent = spec.get("policy_class") in RECURRENT
        self.observation_space = policy.observation_space
        self.action_space = policy.action_space
        policy.set_training_mode(False)

    def normalize_obs(self, obs: np.ndarray) -> np.ndarray:
        """The observation(s) as the network sees them."""
        return obs if self.normalization is None else self.normalization.normalize_obs(obs)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """SB3's ``BasePolicy.predict`` on already normalized observations."""
        return self.policy.predict(observation, state, episode_start, deterministic)

    def torch_module(self) -> Any:
        """A ``torch.nn.Module``: raw observations (N, n_obs) -> actions (N, n_act), differentiable.

        It chains the frozen normalization (as buffers), the network's
        deterministic action and SB3's action scaling: ``squash_output``
        policies (SAC, TD3, DDPG, TQC, CrossQ) rescale their tanh output from
        [-1, 1] to the action bounds; the others are clamped to them, as
        ``predict`` does (the clamp has zero gradient outside the bounds).
        Recurrent policies have no such module (their action depends on a state).
        """
        if self.recurrent:
            raise NotImplementedError("a recurrent policy has no stateless torch module")
        return ActorModule(self.policy, self.normalization)


class ActorModule(torch.nn.Module):
    """Raw observation -> action: normalization -> SB3 policy (deterministic) -> action scaling.

    Built by :meth:`SafePolicy.torch_module`; the normalization statistics
    are buffers (float64, as VecNormalize computes), the network is the SB3
    policy itself (its parameters are this module's).
    """

    # The buffers (registered in __init__; declared here for the type checker only).
    mean: torch.Tensor
    std: torch.Tensor
    low: torch.Tensor
    high: torch.Tensor

    def __init__(self, policy: Any, normalization: ObsNormalization | None) -> None:
        super().__init__()
        self.policy = policy
        self.normalize = normalization is not None and normalization.norm_obs
        self.clip = 0.0
        if normalization is not None and self.normalize:
            self.register_buffer("mean", torch.as_tensor(normalization.mean, dtype=torch.float64))
            scale = np.sqrt(normalization.var + normalization.epsilon)
            self.register_buffer("std", torch.as_tensor(scale, dtype=torch.float64))
            self.clip = float(normalization.clip_obs)
        space = policy.action_space
        self.register_buffer("low", torch.as_tensor(space.low, dtype=torch.float32))
        self.register_buffer("high", torch.as_tensor(space.high, dtype=torch.float32))
        self.squash = bool(policy.squash_output)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Actions (N, n_act) for raw observations (N, n_obs)."""
        action = self.policy._predict(self.normalized(obs), deterministic=True)
        return self.scaled(action)

    def normalized(self, obs: torch.Tensor) -> torch.Tensor:
        """What the network sees (float32): the frozen normalization, computed in float64."""
        x = obs
        if self.normalize:
            x = torch.clamp((x.double() - self.mean) / self.std, -self.clip, self.clip)
        return x.float()

    def scaled(self, action: torch.Tensor) -> torch.Tensor:
        """The network's deterministic action in the action bounds, as SB3's ``predict``."""
        if self.squash:
            return self.low + 0.5 * (action + 1.0) * (self.high - self.low)
        return torch.clamp(action, self.low, self.high)


# --------------------------------------------------------------------------- write / read
def write_policy(
    directory: Path,
    algorithm: str,
    policy: Any,
    vecnormalize: Any = None,
    policy_kwargs: dict[str, Any] | None = None,
) -> dict[str, str]:
    """Write policy.pt and policy.json for an SB3 policy (and its VecNormalize) into ``directory``.

    Parameters
    ----------
    directory : Path
        Created if needed.
    algorithm : str
        The algorithm's name (``ppo``...), recorded.
    policy : stable_baselines3.common.policies.BasePolicy
        ``model.policy`` of a trained algorithm; its class must be registered (a
        privileged critic's policy is first turned into its actor alone by
        :func:`agents.privileged.saved_actor`, as :mod:`agents.rundir` does).
    vecnormalize : VecNormalize or ObsNormalization, optional
    policy_kwargs : dict, optional
        The algorithm's ``policy_kwargs`` (``model.policy_kwargs``): they fill in
        constructor arguments the class does not report (RecurrentPPO's LSTM
        sizes); the class's own ``_get_constructor_parameters()`` wins.

    Returns
    -------
    dict
        ``{file name: sha256}`` of the two files.
    """
    directory = Path(directory)
    name = _dotted(type(policy))
    if name not in POLICY_CLASSES:
        raise ValueError(f"policy class {name} is not registered in agents.policy_format")
    kwargs = {**(policy_kwargs or {}), **policy._get_constructor_parameters()}
    for k in ("observation_space", "action_space", "lr_schedule"):
        kwargs.pop(k, None)
    if vecnormalize is not None and not isinstance(vecnormalize, ObsNormalization):
        vecnormalize = ObsNormalization.from_vecnormalize(vecnormalize)
    state = {k: v.detach().cpu().clone() for k, v in policy.state_dict().items()}
    with atomic_open(directory / POLICY_WEIGHTS, "wb") as f:
        torch.save(state, f)
    weights_hash = sha256(directory / POLICY_WEIGHTS)
    spec = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "algorithm": algorithm,
        "policy_class": name,
        "policy_kwargs": _encode(kwargs),
        "observation_space": _encode_space(policy.observation_space),
        "action_space": _encode_space(policy.action_space),
        "recurrent": name in RECURRENT,
        "normalization": None if vecnormalize is None else vecnormalize.to_json(),
        "weights": POLICY_WEIGHTS,
        "weights_sha256": weights_hash,
    }
    text = json.dumps(spec, indent=2, allow_nan=False) + "\n"
    atomic_write(directory / POLICY_JSON, text)
    return {POLICY_WEIGHTS: weights_hash, POLICY_JSON: sha256(directory / POLICY_JSON)}


#: bytes of policy.pt read at most (the shipped networks take under 100 kB)
MAX_WEIGHTS_BYTES = 256 * 2**20


#: policy_kwargs that size a network besides net_arch (SAC/TD3/TQC critics, RecurrentPPO)
SIZE_KEYS = ("n_critics", "n_quantiles", "lstm_hidden_size", "n_lstm_layers", "features_dim")


def _sizes(value: Any) -> list[int]:
    """Every integer in ``value`` (nested lists and mappings), booleans aside."""
    stack, out = [value], []
    while stack:
        item = stack.pop()
        if isinstance(item, dict):
            stack.extend(item.values())
        elif isinstance(item, list | tuple):
            stack.extend(item)
        elif isinstance(item, int) and not isinstance(item, bool):
            out.append(item)
    return out


def _check_sizes(kwargs: dict[str, Any], state: dict[str, Any], where: str, weights: Path) -> None:
    """Refuse ``policy_kwargs`` whose sizes the weights in ``state`` cannot hold, before
    any network is built (a crafted ``net_arch`` would otherwise allocate it): every width
    of ``net_arch`` must be a dimension of some weight tensor, ``net_arch`` can have no
    more layers than there are tensors, and no option of :data:`SIZE_KEYS` may exceed the
    largest dimension."""
    dims = {d for t in state.values() for d in t.shape}
    largest = max(dims, default=0)
    head = f"{weights} does not fit the architecture in {where}"
    widths = _sizes(kwargs.get("net_arch"))
    if len(widths) > len(state):
        raise RunError(f"{head}: net_arch has {len(widths)} layers, it {len(state)} tensors")
    missing = sorted({n for n in widths if n not in dims})
    if missing:
        raise RunError(f"{head}: net_arch width {missing[0]} is no dimension of its weights")
    for key in SIZE_KEYS:
        for n in _sizes(kwargs.get(key)):
            if not 0 <= n <= largest:
                raise RunError(
                    f"{head}: {key} {n} exceeds the largest dimension of its weights, {largest}"
                )


def read_policy(directory: Path) -> SafePolicy:
    """Rebuild the policy in ``directory`` from policy.json and policy.pt: no pickle is run.

    Raises
    ------
    RunError
        (a ValueError, one line) for a missing, malformed or foreign file, an
        unregistered class, weights that do not match the file's hash or the
        architecture.
    """
    directory = Path(directory)
    where = directory / POLICY_JSON
    try:
        spec = load_json(read_text(where, what="policy file"), f"malformed {where}")
    except FileNotFoundError:
        raise RunError(f"{directory} has no {POLICY_JSON}") from None
    except InputError as exc:
        raise RunError(str(exc)) from None
    if not isinstance(spec, dict) or spec.get("format") != FORMAT:
        raise RunError(f"{where} is not a {FORMAT} file")
    if spec.get("format_version") != FORMAT_VERSION:
        raise RunError(
            f"{where} has format version {short(spec.get('format_version'))}; "
            f"this version reads {FORMAT_VERSION}"
        )
    name = spec.get("policy_class")
    if not isinstance(name, str) or name not in POLICY_CLASSES:
        raise RunError(f"{where}: key 'policy_class' {short(name)} is not registered")
    obs_space = _decode_space(spec.get("observation_space"), str(where))
    act_space = _decode_space(spec.get("action_space"), str(where))
    kwargs = _decode(spec.get("policy_kwargs"), str(where))
    if not isinstance(kwargs, dict):
        raise RunError(f"{where}: 'policy_kwargs' must be an object")
    norm_data = spec.get("normalization")
    normalization = (
        None
        if norm_data is None
        else ObsNormalization.from_json(norm_data, obs_space.shape, str(where))
    )
    name_of_weights = spec.get("weights", POLICY_WEIGHTS)
    if not isinstance(name_of_weights, str) or not name_of_weights:
        raise RunError(
            f"{where}: key 'weights' must name the weights file beside it, "
            f"got {short(name_of_weights)}"
        )
    weights = directory / name_of_weights
    if weights.parent != directory:
        raise RunError(f"{where}: key 'weights' must name a file beside it")
    try:
        blob = read_bytes(weights, MAX_WEIGHTS_BYTES, what="weights file")
    except FileNotFoundError:
        raise RunError(f"{directory} has no {weights.name}") from None
    except InputError as exc:
        raise RunError(str(exc)) from None
    if hashlib.sha256(blob).hexdigest() != spec.get("weights_sha256"):
        raise RunError(
            f"{weights} does not match {where} (its SHA-256 differs): "
            "the files come from different saves"
        )
    try:
        state = torch.load(io.BytesIO(blob), map_location="cpu", weights_only=True)
    except Exception as exc:  # weights_only refuses pickled objects; a damaged file
        detail = str(exc).splitlines()[0] if str(exc) else ""
        raise RunError(f"cannot load {weights}: {type(exc).__name__}: {detail[:200]}") from None
    if not isinstance(state, dict) or not all(
        isinstance(k, str) and isinstance(v, torch.Tensor) for k, v in state.items()
    ):
        raise RunError(f"{weights} is not a mapping of names to tensors")
    _check_sizes(kwargs, state, str(where), weights)
    try:
        policy = POLICY_CLASSES[name]()(obs_space, act_space, _zero_rate, **kwargs)
    except Exception as exc:  # bad constructor arguments
        raise RunError(
            f"{where}: cannot build {name}: {type(exc).__name__}: {short(str(exc), 200)}"
        ) from None
    try:
        policy.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        first = str(exc).splitlines()[0]
        raise RunError(f"{weights} does not fit the architecture in {where}: {first}") from None
    if not all(
        bool(torch.isfinite(p).all()) for p in policy.state_dict().values() if p.is_floating_point()
    ):
        raise RunError(f"{weights} holds non-finite weights")
    return SafePolicy(policy, normalization, spec)
