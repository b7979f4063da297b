"""Hyperparameter files in rl-baselines3-zoo's format, read without the zoo.

A file ``agents/hyperparams/<algo>.yml`` maps environment ids (or ``default``)
to one entry each, as in rl-baselines3-zoo (rl_zoo3)::

    FurutaHold-v0:
      n_timesteps: 200000          # default training budget, env steps
      policy: MlpPolicy
      n_envs: 8
      normalize: "dict(norm_obs=True, norm_reward=True)"   # or true / a mapping
      learning_rate: lin_3e-4      # linear decay to 0 over the budget
      policy_kwargs: "dict(net_arch=[64, 64], activation_fn=nn.Tanh)"
      ...                          # any other keyword of the algorithm's constructor

The conversion follows rl_zoo3's ``ExperimentManager`` (``read_hyperparameters``
and ``_preprocess_hyperparams``), so the same file trains unchanged there:

* ``learning_rate``, ``clip_range``, ``clip_range_vf``: ``lin_<x>`` is a
  schedule decaying linearly from x to 0 over training; a number is a constant.
* ``normalize``: ``true`` wraps the env in VecNormalize; a mapping (or a string
  ``dict(...)``) gives its keyword arguments. ``gamma`` is copied from the
  algorithm's, as the zoo does.
* ``policy_kwargs``, ``replay_buffer_kwargs``: a mapping or a ``dict(...)``
  string, evaluated here by a restricted evaluator (literals, ``dict(...)``,
  ``nn.<Module>`` activations, ``th.optim.<Optimizer>``): no arbitrary code.
* ``noise_type`` (``normal`` or ``ornstein-uhlenbeck``) and ``noise_std``:
  action noise of the off-policy algorithms.
* ``train_freq`` given as a list becomes a tuple.
* ``env_kwargs``: environment options, merged under the caller's.
* ``privileged_critic`` (this project's, not the zoo's; PPO and A2C, ``MlpPolicy``):
  ``true`` trains an asymmetric actor-critic, whose critic also sees privileged
  features of the true state and the operator's target (:mod:`agents.privileged`);
  the actor, the only part saved for evaluation, sees the standard observation.
* ``limit_observation`` (this project's; residual runs, ``furuta train --residual``):
  ``true`` appends the torque limit the base is told, over the run's own, to the network's
  observation (:func:`agents.residual.limit_column`), in training and at evaluation alike.
* ``residual_scale`` (this project's; residual runs): a number in (0, 1], the policy's
  action is multiplied by it before the base's is added (the residual's authority, a share
  of the torque limit), in training and at evaluation alike. Default 1.

The zoo's wrapper and callback keys (``env_wrapper``, ``vec_env_wrapper``,
``frame_stack``, ``callback``, ``monitor_kwargs``) are rejected: the Furuta
runs use the native batched VecEnv. Every problem raises
:class:`HyperparamError` (a ValueError) naming the file and the key.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from agents.errors import HyperparamError
from furuta_gym.safeio import InputError, load_yaml, read_text, short

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm

__all__ = [
    "ALGOS",
    "CONTRIB",
    "DEFAULT_DIR",
    "HyperparamError",
    "Hyperparams",
    "algo_class",
    "default_file",
    "read_entry",
    "resolve",
    "safe_eval",
]

#: algorithm name (rl_zoo3's) -> class name, in stable_baselines3 or sb3_contrib
ALGOS = {
    "ppo": "PPO",
    "sac": "SAC",
    "td3": "TD3",
    "a2c": "A2C",
    "ddpg": "DDPG",
    "tqc": "TQC",
    "crossq": "CrossQ",
    "ppo_lstm": "RecurrentPPO",
}
#: the algorithms of sb3_contrib
CONTRIB = ("tqc", "crossq", "ppo_lstm")
OFF_POLICY = ("sac", "td3", "ddpg", "tqc", "crossq")
#: algorithms whose ``privileged_critic`` may be true (an ActorCriticPolicy: a critic
#: beside the actor, :mod:`agents.privileged`)
PRIVILEGED_CRITIC_ALGOS = ("ppo", "a2c")
#: algorithms whose policy has a memory (an LSTM state passed through ``predict``)
RECURRENT = ("ppo_lstm",)
DEFAULT_DIR = Path(__file__).resolve().parent / "hyperparams"

SCHEDULE_KEYS = ("learning_rate", "clip_range", "clip_range_vf")
KWARGS_KEYS = ("policy_kwargs", "replay_buffer_kwargs")
UNSUPPORTED = ("env_wrapper", "vec_env_wrapper", "frame_stack", "callback", "monitor_kwargs")
#: set by the trainer, not by a hyperparameter file
RESERVED = ("env", "seed", "device", "verbose", "tensorboard_log", "_init_setup_model")
NORMALIZE_KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon")


def default_file(algo: str) -> Path:
    """``agents/hyperparams/<algo>.yml``."""
    return DEFAULT_DIR / f"{algo}.yml"


# --------------------------------------------------------------------------- safe evaluation
def _allowed_names() -> dict[str, Any]:
    import torch
    from stable_baselines3.common.sb2_compat.rmsprop_tf_like import RMSpropTFLike

    return {"nn": torch.nn, "th": torch, "torch": torch, "RMSpropTFLike": RMSpropTFLike}


def safe_eval(text: str, *, what: str = "expression") -> Any:
    """Evaluate a zoo-style ``dict(...)`` string without running arbitrary code.

    Allowed: numbers, strings, booleans, None, lists, tuples, ``{...}`` and
    ``dict(key=value, ...)``, unary minus, and attribute paths to torch modules
    and optimizers (``nn.Tanh``, ``th.nn.ReLU``, ``th.optim.Adam``) or
    ``RMSpropTFLike``.

    Raises
    ------
    HyperparamError
        On a syntax error or anything outside that grammar.
    """
    import torch

    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise HyperparamError(f"{what}: cannot parse {short(text)} ({exc.msg})") from None
    names = _allowed_names()

    def ev(node: ast.AST) -> Any:
        if isinstance(node, ast.Constant):
            return node.value
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            value = ev(node.operand)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise HyperparamError(f"{what}: sign applied to a non-number in {short(text)}")
            return -value if isinstance(node.op, ast.USub) else value
        if isinstance(node, ast.List):
            return [ev(e) for e in node.elts]
        if isinstance(node, ast.Tuple):
            return tuple(ev(e) for e in node.elts)
        if isinstance(node, ast.Dict):
            if any(k is None for k in node.keys):
                raise HyperparamError(f"{what}: ** is not allowed in {short(text)}")
            return {
                ev(k): ev(v) for k, v in zip(node.keys, node.values, strict=True) if k is not None
            }
        if isinstance(node, ast.Call):
            if not (isinstance(node.func, ast.Name) and node.func.id == "dict") or node.args:
                raise HyperparamError(
                    f"{what}: only dict(key=value, ...) calls are allowed, in {short(text)}"
                )
            if any(k.arg is None for k in node.keywords):
                raise HyperparamError(f"{what}: ** is not allowed in {short(text)}")
            return {k.arg: ev(k.value) for k in node.keywords}
        if isinstance(node, (ast.Name, ast.Attribute)):
            path = []
            while isinstance(node, ast.Attribute):
                path.append(node.attr)
                node = node.value
            if not isinstance(node, ast.Name):
                raise HyperparamError(f"{what}: unsupported expression in {short(text)}")
            if node.id in ("True", "False", "None"):  # pragma: no cover (Constant in py3.8+)
                return {"True": True, "False": False, "None": None}[node.id]
            if node.id not in names:
                raise HyperparamError(
                    f"{what}: unknown name {short(node.id)} in {short(text)} "
                    f"(allowed: {', '.join(names)})"
                )
            value = names[node.id]
            for attr in reversed(path):
                if attr.startswith("_") or not hasattr(value, attr):
                    raise HyperparamError(
                        f"{what}: unknown attribute {short(attr)} in {short(text)}"
                    )
                value = getattr(value, attr)
            ok = isinstance(value, type) and (
                issubclass(value, (torch.nn.Module, torch.optim.Optimizer))
            )
            if not ok:
                raise HyperparamError(
                    f"{what}: {short(text)} names {short(value)}; only torch module and optimizer "
                    "classes may be named"
                )
            return value
        raise HyperparamError(
            f"{what}: unsupported expression {ast.dump(node)[:60]} in {short(text)}"
        )

    return ev(tree.body)


# --------------------------------------------------------------------------- reading
def read_entry(path: str | Path, env_id: str) -> tuple[dict[str, Any], str]:
    """The raw entry for ``env_id`` (or ``default``) of a hyperparameter file.

    Returns
    -------
    entry : dict
        A copy of the entry, as written in the file.
    key : str
        The key it was found under (``env_id`` or ``"default"``).

    Raises
    ------
    HyperparamError
        The file is missing or unreadable, is not valid YAML, is not a mapping,
        or has no entry for ``env_id`` nor a ``default`` one.
    """
    path = Path(path)
    try:
        text = read_text(path, what="hyperparameter file")
    except FileNotFoundError:
        raise HyperparamError(
            f"cannot read hyperparameter file {path}: No such file or directory"
        ) from None
    except InputError as exc:
        raise HyperparamError(str(exc)) from None
    try:
        data = load_yaml(text, path)
    except InputError as exc:
        raise HyperparamError(f"malformed hyperparameter file {exc}") from None
    if not isinstance(data, dict):
        raise HyperparamError(
            f"malformed hyperparameter file {path}: expected a mapping of env ids to "
            f"hyperparameters, got {type(data).__name__}"
        )
    key = env_id if env_id in data else "default" if "default" in data else None
    if key is None:
        listed = ", ".join(map(str, data)) or "none"
        raise HyperparamError(
            f"hyperparameter file {path} has no entry for {env_id} nor a 'default' one "
            f"(entries: {listed})"
        )
    entry = data[key]
    if not isinstance(entry, dict):
        raise HyperparamError(
            f"malformed hyperparameter file {path}: the entry {short(key)} must be a mapping, "
            f"got {type(entry).__name__}"
        )
    return dict(entry), key


# --------------------------------------------------------------------------- conversion
@dataclass
class Hyperparams:
    """A resolved hyperparameter entry, ready for a Stable-Baselines3 constructor.

    Attributes
    ----------
    algo : str
        Algorithm name (a key of :data:`ALGOS`).
    n_timesteps : int
        Training budget from the file, env steps (all environments together).
    n_envs : int
        Number of parallel environments.
    normalize : dict or None
        VecNormalize keyword arguments, None without normalization.
    env_kwargs : dict
        Environment options from the file.
    algo_kwargs : dict
        Keyword arguments of the algorithm's constructor (policy included), with
        schedules and noise objects built.
    raw : dict
        The entry as written (after overrides), for the run's metadata.
    source : str
        Where it came from (``file#key``).
    privileged_critic : bool
        Train an asymmetric actor-critic (:mod:`agents.privileged`): the training envs
        append the privileged features, and ``algo_kwargs["policy"]`` is
        :class:`agents.privileged.PrivilegedActorCriticPolicy`.
    limit_observation : bool
        The network is told its base's torque limit (:func:`agents.residual.limit_column`);
        a residual run's only.
    residual_scale : float
        The policy's action is scaled by it before the base's is added, in (0, 1]; a residual
        run's only when not 1.
    """

    algo: str
    n_timesteps: int
    n_envs: int
    normalize: dict[str, Any] | None
    env_kwargs: dict[str, Any]
    algo_kwargs: dict[str, Any]
    raw: dict[str, Any]
    source: str = ""
    privileged_critic: bool = False
    limit_observation: bool = False
    residual_scale: float = 1.0


def algo_class(algo: str) -> type[BaseAlgorithm]:
    """The model class of ``algo``: from stable_baselines3, or sb3_contrib (:data:`CONTRIB`).

    Raises
    ------
    HyperparamError
        ``algo`` is not a key of :data:`ALGOS`.
    """
    if algo not in ALGOS:
        raise HyperparamError(f"unknown algorithm {short(algo)}; valid: {', '.join(ALGOS)}")
    package = importlib.import_module("sb3_contrib" if algo in CONTRIB else "stable_baselines3")
    return getattr(package, ALGOS[algo])


def _positive_int(value: Any, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise HyperparamError(f"{what} must be a positive integer, got {short(value)}")
    if isinstance(value, float) and not (math.isfinite(value) and value == int(value)):
        raise HyperparamError(f"{what} must be a positive integer, got {short(value)}")
    if int(value) < 1:
        raise HyperparamError(f"{what} must be a positive integer, got {short(value)}")
    return int(value)


def _schedule(value: Any, what: str) -> Any:
    from stable_baselines3.common.utils import ConstantSchedule, LinearSchedule

    if isinstance(value, str):
        kind, sep, number = value.partition("_")
        try:
            start = float(number) if sep and kind == "lin" else None
        except ValueError:
            start = None
        if start is None or not math.isfinite(start):
            raise HyperparamError(
                f"{what}: {short(value)} is not a schedule; write lin_<value> (linear decay to 0) "
                "or a number (YAML reads 3e-4 as a string: write !!float 3e-4 or 0.0003)"
            )
        return LinearSchedule(start, 0.0, 1.0)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise HyperparamError(f"{what} must be a number or lin_<value>, got {short(value)}")
    # Negative clip ranges mean "off" in SB3, as in the zoo.
    return float(value) if value < 0 else ConstantSchedule(float(value))


#: widest layer and most layers a net_arch may ask for (the shipped agents use 2 × 64-256)
MAX_LAYER_WIDTH, MAX_LAYERS = 4096, 16


def _check_net_arch(value: Any, what: str) -> None:
    """net_arch: a list of layer widths, or a mapping of such lists (pi, vf, qf), each
    width an integer in [1, MAX_LAYER_WIDTH], at most MAX_LAYERS layers."""
    lists = list(value.values()) if isinstance(value, dict) else [value]
    for layers in lists:
        if not isinstance(layers, list | tuple) or len(layers) > MAX_LAYERS:
            raise HyperparamError(
                f"{what} must be a list of at most {MAX_LAYERS} layer widths (or a mapping "
                f"of such lists), got {short(value)}"
            )
        for width in layers:
            if isinstance(width, bool) or not isinstance(width, int):
                raise HyperparamError(
                    f"{what}: a layer width must be an integer, got {short(width)}"
                )
            if not 1 <= width <= MAX_LAYER_WIDTH:
                raise HyperparamError(
                    f"{what}: a layer width must be in [1, {MAX_LAYER_WIDTH}], got {width}"
                )


def _mapping(value: Any, what: str) -> dict[str, Any]:
    if isinstance(value, str):
        value = safe_eval(value, what=what)
    if not isinstance(value, dict):
        raise HyperparamError(f"{what} must be a mapping or a dict(...) string, got {short(value)}")
    return dict(value)


def _normalize(value: Any, gamma: Any, where: str) -> dict[str, Any] | None:
    if value is None or value is False:
        return None
    kwargs = {} if value is True else _mapping(value, f"{where}: normalize")
    unknown = sorted(set(kwargs) - set(NORMALIZE_KEYS))
    if unknown:
        raise HyperparamError(
            f"{where}: unknown normalize option(s) {unknown}; valid: {list(NORMALIZE_KEYS)}"
        )
    if gamma is not None:
        kwargs["gamma"] = gamma  # as rl_zoo3: the algorithm's discount
    return kwargs


def _action_noise(noise_type: Any, noise_std: Any, where: str) -> Any:
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

    if isinstance(noise_std, bool) or not isinstance(noise_std, (int, float)) or noise_std < 0:
        raise HyperparamError(f"{where}: noise_std must be a number >= 0, got {short(noise_std)}")
    kind = str(noise_type).strip()
    cls = {"normal": NormalActionNoise, "ornstein-uhlenbeck": OrnsteinUhlenbeckActionNoise}.get(
        kind
    )
    if cls is None:
        raise HyperparamError(
            f"{where}: unknown noise_type {short(noise_type)}; valid: normal, ornstein-uhlenbeck"
        )
    return cls(mean=np.zeros(1), sigma=float(noise_std) * np.ones(1))


def _check_types(cls: type[BaseAlgorithm], entry: dict[str, Any], where: str) -> None:
    """Check each value against the type of the constructor's default (bool, int, float).

    So that a bad value (``--override n_epochs=abc``) is refused before training starts,
    not by the first update. Integral floats (``buffer_size: 1e6``) become ints; keys
    whose default is None or a string (SAC's ``ent_coef="auto"``), the schedules and
    tuples (``train_freq: [4, step]``) are left to the algorithm.
    """
    params = inspect.signature(cls.__init__).parameters
    for name, value in entry.items():
        default = params[name].default if name in params else None
        if name in SCHEDULE_KEYS or default is None or default is inspect.Parameter.empty:
            continue
        number = not isinstance(value, bool) and isinstance(value, (int, float))
        if isinstance(default, bool):
            if not isinstance(value, bool):
                raise HyperparamError(f"{where}: {name} must be true or false, got {short(value)}")
        elif isinstance(default, int):
            if isinstance(value, (tuple, list)) and name == "train_freq":
                continue
            if not (number and math.isfinite(value) and value == int(value)):
                raise HyperparamError(f"{where}: {name} must be an integer, got {short(value)}")
            entry[name] = int(value)
        elif isinstance(default, float) and not (number and math.isfinite(value)):
            raise HyperparamError(f"{where}: {name} must be a number, got {short(value)}")


def resolve(
    algo: str,
    env_id: str,
    path: str | Path | None = None,
    overrides: dict[str, Any] | None = None,
) -> Hyperparams:
    """Read and convert the hyperparameters of ``algo`` on ``env_id``.

    Parameters
    ----------
    algo : str
        One of :data:`ALGOS`.
    env_id : str
        The entry to read (falls back to ``default``).
    path : str or Path, optional
        The file; default ``agents/hyperparams/<algo>.yml``.
    overrides : dict, optional
        Entries replacing the file's (same keys and formats as in the file).

    Raises
    ------
    HyperparamError
        Anything that makes the entry unusable (see the module docstring).
    """
    cls = algo_class(algo)
    path = Path(path) if path is not None else default_file(algo)
    entry, key = read_entry(path, env_id)
    entry.update(overrides or {})
    where = f"{path} [{key}]"
    raw = dict(entry)

    for name in UNSUPPORTED:
        if name in entry:
            raise HyperparamError(f"{where}: {short(name)} is not supported by furuta train")
    for name in RESERVED:
        if name in entry:
            raise HyperparamError(f"{where}: {short(name)} is set by furuta train, not by the file")
    if "n_timesteps" not in entry:
        raise HyperparamError(f"{where}: n_timesteps is missing")
    n_timesteps = _positive_int(entry.pop("n_timesteps"), f"{where}: n_timesteps")
    n_envs = _positive_int(entry.pop("n_envs", 1), f"{where}: n_envs")
    if "policy" not in entry:
        raise HyperparamError(f"{where}: policy is missing (e.g. policy: MlpPolicy)")
    if entry["policy"] not in cls.policy_aliases:
        raise HyperparamError(
            f"{where}: unknown policy {short(entry['policy'])} for {algo}; "
            f"valid: {', '.join(cls.policy_aliases)}"
        )
    env_kwargs = _mapping(entry.pop("env_kwargs", {}) or {}, f"{where}: env_kwargs")
    privileged = entry.pop("privileged_critic", False)
    if not isinstance(privileged, bool):
        raise HyperparamError(
            f"{where}: privileged_critic must be true or false, got {short(privileged)}"
        )
    if privileged and algo not in PRIVILEGED_CRITIC_ALGOS:
        raise HyperparamError(
            f"{where}: privileged_critic applies to {', '.join(PRIVILEGED_CRITIC_ALGOS)} only "
            f"(an actor-critic policy), not {algo}"
        )
    if privileged and entry["policy"] != "MlpPolicy":
        raise HyperparamError(
            f"{where}: privileged_critic needs policy: MlpPolicy, got {short(entry['policy'])}"
        )
    limit_observation = entry.pop("limit_observation", False)
    if not isinstance(limit_observation, bool):
        raise HyperparamError(
            f"{where}: limit_observation must be true or false, got {short(limit_observation)}"
        )
    scale = entry.pop("residual_scale", 1.0)
    if not _is_scale(scale):
        raise HyperparamError(
            f"{where}: residual_scale must be a number in (0, 1], got {short(scale)}"
        )
    normalize = _normalize(entry.pop("normalize", None), entry.get("gamma"), where)

    for name in SCHEDULE_KEYS:
        if name in entry:
            entry[name] = _schedule(entry[name], f"{where}: {name}")
    for name in KWARGS_KEYS:
        if name in entry:
            entry[name] = _mapping(entry[name], f"{where}: {name}")
    if "net_arch" in entry.get("policy_kwargs", {}):
        _check_net_arch(entry["policy_kwargs"]["net_arch"], f"{where}: policy_kwargs.net_arch")
    if isinstance(entry.get("train_freq"), list):
        entry["train_freq"] = tuple(entry["train_freq"])
    has_type, has_std = "noise_type" in entry, "noise_std" in entry
    if has_type or has_std:
        if not (has_type and has_std):
            raise HyperparamError(f"{where}: noise_type and noise_std go together")
        if algo not in OFF_POLICY:
            raise HyperparamError(f"{where}: action noise applies to {', '.join(OFF_POLICY)} only")
        entry["action_noise"] = _action_noise(
            entry.pop("noise_type"), entry.pop("noise_std"), where
        )

    valid = set(inspect.signature(cls.__init__).parameters) - {"self", *RESERVED}
    unknown = sorted(set(entry) - valid)
    if unknown:
        raise HyperparamError(
            f"{where}: unknown hyperparameter(s) {unknown} for {algo}; "
            f"valid: {', '.join(sorted(valid))}"
        )
    _check_types(cls, entry, where)
    if privileged:
        from agents.privileged import PRIVILEGED_FEATURES, PrivilegedActorCriticPolicy

        entry["policy"] = PrivilegedActorCriticPolicy
        kwargs = entry.setdefault("policy_kwargs", {})
        if "share_features_extractor" in kwargs or "n_privileged" in kwargs:
            raise HyperparamError(
                f"{where}: privileged_critic sets share_features_extractor and n_privileged"
            )
        kwargs["n_privileged"] = len(PRIVILEGED_FEATURES)
    return Hyperparams(
        algo=algo,
        n_timesteps=n_timesteps,
        n_envs=n_envs,
        normalize=normalize,
        env_kwargs=env_kwargs,
        algo_kwargs=entry,
        raw=raw,
        source=f"{path}#{key}",
        privileged_critic=privileged,
        limit_observation=limit_observation,
        residual_scale=float(scale),
    )


def _is_scale(value: Any) -> bool:
    """``residual_scale``'s check: a finite number in (0, 1], not a bool."""
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    return number and math.isfinite(value) and 0.0 < value <= 1.0
