"""An asymmetric actor-critic: a critic that sees what the actor cannot (training only).

Pinto et al. (2018, "Asymmetric actor critic for image-based robot learning") train the
critic on the simulator's true state while the actor acts on its own observations: the
critic is used only in training, so it may see anything the simulator knows. On
FurutaNav-v0 with ``reward_weights: tracking`` the reward's tracking term depends on
``θ1 − target`` (the operator's target, ``info["target"]``), which the policy never sees
(θ1 is masked, the target is not observed): a critic on the policy's observation cannot
explain the return (its explained variance was −0.16 to 0.07 on issue 24's recipe).

With ``privileged_critic: true`` in a PPO or A2C recipe (:class:`agents.hyperparams.Hyperparams`):

* :class:`PrivilegedVecEnv` appends :data:`PRIVILEGED_FEATURES` to every training
  observation (after the residual wrapper, before VecNormalize, so they are normalized
  like the rest), also to the ``terminal_observation`` a truncated episode bootstraps from;
* :class:`PrivilegedActorCriticPolicy` is SB3's ActorCriticPolicy whose actor's features
  extractor (:class:`ActorFeatures`) drops those columns, and whose critic reads them all
  (``share_features_extractor=False``, separate first layers):
  the actor's action does not depend on them, bit for bit;
* what is saved for evaluation (policy.json / policy.pt, written by
  :func:`agents.policy_format.write_policy` from :func:`saved_actor`, as
  :mod:`agents.rundir` saves and ``furuta export-policy`` converts a run)
  is a plain ActorCriticPolicy on the standard observation, with the actor's weights and
  the observation statistics of the standard columns: every evaluation path (``furuta
  evaluate``, ``compare``, ``play``, ``export-policy``, ONNX, linearization) plays it on the
  standard observation like any other run. Its value head is the privileged critic with
  the privileged inputs at their training mean (their normalized value 0), never used to act.
  ``model.zip`` keeps the whole privileged model, for ``furuta train --resume``.

The evaluation envs never have the features: only the training VecEnv is wrapped.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, MlpExtractor
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from agents.policy_format import ObsNormalization, SafePolicy, _dotted

__all__ = [
    "PRIVILEGED_FEATURES",
    "PRIVILEGED_POLICY_KWARGS",
    "ActorFeatures",
    "PrivilegedActorCriticPolicy",
    "PrivilegedVecEnv",
    "deployable",
    "privileged_features",
    "saved_actor",
    "standard_normalization",
]

#: The privileged features, appended in this order to the training observation:
#: ``tracking_error`` = wrap(θ1 − target) / track_scale (0 when the command source has no
#: target; track_scale is the reward's, rad), then the true (unmasked, undelayed,
#: noiseless) state θ1 (rad), θ̇1 (rad/s), θ2 (rad, wrapped to [-π, π)), θ̇2 (rad/s), and
#: the magnets' equivalent tilt w = T2 / (m g l_cg) (rad, section 4.1; ``info["w"]``): the
#: disturbance, 0 when the magnets are off.
PRIVILEGED_FEATURES = ("tracking_error", "theta1", "theta1_dot", "theta2", "theta2_dot", "w")
#: policy_kwargs of a privileged critic that the saved actor does not take
PRIVILEGED_POLICY_KWARGS = ("n_privileged", "share_features_extractor")


def _wrapped(angle: np.ndarray) -> np.ndarray:
    """Angles in [-π, π), rad."""
    return np.remainder(angle + math.pi, 2.0 * math.pi) - math.pi


def privileged_features(
    state: np.ndarray, target: np.ndarray, w: np.ndarray, track_scale: float
) -> np.ndarray:
    """The :data:`PRIVILEGED_FEATURES` of N envs, (N, 6) float32.

    Parameters
    ----------
    state : numpy.ndarray
        The true states ``[θ1, θ̇1, θ2, θ̇2]``, (N, 4), rad and rad/s.
    target : numpy.ndarray
        The operator's target disk angles, (N,), rad; NaN where the source has none.
    w : numpy.ndarray
        The magnets' equivalent tilt, (N,), rad.
    track_scale : float
        The reward's tracking scale (``RewardWeights.track_scale``), rad.
    """
    x = np.asarray(state, dtype=np.float64).reshape(-1, 4)
    t = np.asarray(target, dtype=np.float64).reshape(-1)
    has = np.isfinite(t)
    error = np.where(has, _wrapped(x[:, 0] - np.where(has, t, 0.0)) / track_scale, 0.0)
    tilt = np.asarray(w, dtype=np.float64).reshape(-1)
    out = np.column_stack([error, x[:, 0], x[:, 1], _wrapped(x[:, 2]), x[:, 3], tilt])
    return out.astype(np.float32)


class PrivilegedVecEnv(VecEnvWrapper):
    """Appends the :data:`PRIVILEGED_FEATURES` of the native batch to every observation.

    Parameters
    ----------
    venv : VecEnv
        The training VecEnv (possibly :class:`agents.residual.ResidualVecEnv`) over
        ``native``; its observations are passed through, the features appended.
    native : agents.vec_env.FurutaSB3VecEnv
        The compiled batch under it, whose true states and targets are read. Its
        ``final_info_keys`` are set so that the info of an env whose episode ended holds
        its last state, target and tilt: the ``terminal_observation`` gets their features.
    """

    def __init__(self, venv: VecEnv, native: Any) -> None:
        base = venv.observation_space
        assert isinstance(base, spaces.Box)
        n = len(PRIVILEGED_FEATURES)
        space = spaces.Box(
            np.concatenate([base.low, np.full(n, -np.inf, dtype=np.float32)]),
            np.concatenate([base.high, np.full(n, np.inf, dtype=np.float32)]),
            dtype=np.float32,
        )
        super().__init__(venv, observation_space=space)
        self.native = native
        native.final_info_keys = ("state", "target", "w")
        self.track_scale = float(native.config.reward_weights.track_scale)

    def _now(self, obs: np.ndarray) -> np.ndarray:
        batch = self.native.venv.batch
        extra = privileged_features(batch.x, batch.target, batch.w, self.track_scale)
        return np.concatenate([np.asarray(obs, dtype=np.float32), extra], axis=1)

    def reset(self) -> np.ndarray:
        """The envs' first observations, the features appended."""
        return self._now(np.asarray(self.venv.reset()))

    def step_async(self, actions: np.ndarray) -> None:
        """Step the envs with ``actions`` (passed through)."""
        self.venv.step_async(actions)

    def step_wait(self):
        """``(obs, rewards, dones, infos)``, the features appended to ``obs`` and to every
        ``terminal_observation`` (the last state's; the state, target and tilt put in the
        info for them are taken out again)."""
        obs, rewards, dones, infos = self.venv.step_wait()
        for info in infos:
            if "terminal_observation" in info:
                target = info.pop("target")
                extra = privileged_features(
                    info.pop("state"),
                    np.nan if target is None else target,
                    info.pop("w"),
                    self.track_scale,
                )
                info["terminal_observation"] = np.concatenate(
                    [np.asarray(info["terminal_observation"], dtype=np.float32), extra[0]]
                )
        return self._now(np.asarray(obs)), rewards, dones, infos


class ActorFeatures(BaseFeaturesExtractor):
    """The actor's features: the observation without its last ``n_privileged`` entries."""

    def __init__(self, observation_space: spaces.Box, n_privileged: int) -> None:
        size = int(np.prod(observation_space.shape))
        super().__init__(observation_space, size - n_privileged)
        self.size = size - n_privileged

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        """The first ``features_dim`` entries of the flattened observations."""
        return torch.flatten(observations, start_dim=1)[:, : self.size]


class _AsymmetricMlpExtractor(torch.nn.Module):
    """MlpExtractor's policy and value networks on inputs of different sizes (same names)."""

    def __init__(
        self, actor_dim: int, critic_dim: int, net_arch: Any, activation_fn: Any, device: Any
    ) -> None:
        super().__init__()
        actor = MlpExtractor(actor_dim, net_arch, activation_fn, device)
        critic = MlpExtractor(critic_dim, net_arch, activation_fn, device)
        self.policy_net = actor.policy_net
        self.value_net = critic.value_net
        self.latent_dim_pi = actor.latent_dim_pi
        self.latent_dim_vf = critic.latent_dim_vf

    def forward(self, features: tuple[torch.Tensor, torch.Tensor]) -> tuple[Any, Any]:
        pi, vf = features
        return self.forward_actor(pi), self.forward_critic(vf)

    def forward_actor(self, features: torch.Tensor) -> torch.Tensor:
        return self.policy_net(features)

    def forward_critic(self, features: torch.Tensor) -> torch.Tensor:
        return self.value_net(features)


class PrivilegedActorCriticPolicy(ActorCriticPolicy):
    """SB3's ActorCriticPolicy whose actor ignores the last ``n_privileged`` observation entries.

    The critic reads the whole observation (standard + privileged); the actor's features
    extractor (:class:`ActorFeatures`) cuts the privileged columns off before its first
    layer, so its action is a function of the standard observation alone.

    Parameters
    ----------
    observation_space : gymnasium.spaces.Box
        The standard observation followed by ``n_privileged`` entries.
    action_space, lr_schedule, **kwargs
        As ActorCriticPolicy (``share_features_extractor`` is always False).
    n_privileged : int
        How many trailing entries are privileged (:data:`PRIVILEGED_FEATURES`).
    """

    def __init__(
        self,
        observation_space: spaces.Box,
        action_space: spaces.Space,
        lr_schedule: Any,
        *args: Any,
        n_privileged: int = len(PRIVILEGED_FEATURES),
        **kwargs: Any,
    ) -> None:
        size = int(np.prod(observation_space.shape))
        if not 0 < n_privileged < size:
            raise ValueError(
                f"n_privileged must be in [1, {size - 1}] for observations of size {size}, "
                f"got {n_privileged}"
            )
        self.n_privileged = int(n_privileged)
        kwargs["share_features_extractor"] = False
        super().__init__(observation_space, action_space, lr_schedule, *args, **kwargs)

    def _build_mlp_extractor(self) -> None:
        # (called by _build, once SB3 made its two FlattenExtractors: the actor's is replaced)
        space = self.observation_space
        assert isinstance(space, spaces.Box)  # (the constructor's type)
        self.pi_features_extractor = ActorFeatures(space, self.n_privileged)
        self.features_extractor = self.pi_features_extractor
        self.mlp_extractor = _AsymmetricMlpExtractor(  # type: ignore[assignment]
            self.pi_features_extractor.features_dim,
            self.vf_features_extractor.features_dim,
            self.net_arch,
            self.activation_fn,
            self.device,
        )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data["n_privileged"] = self.n_privileged
        return data

    def actor_view(self) -> ActorCriticPolicy:
        """A plain ActorCriticPolicy on the standard observation, acting as this one does.

        The actor's weights are copied; the value head is this critic with the privileged
        inputs at 0 (in the normalized units the critic sees; never used to act). Its
        constructor arguments are this policy's, ``n_privileged`` and the unshared
        extractors aside, so :func:`agents.policy_format.read_policy` rebuilds it.
        """
        full = self.observation_space
        assert isinstance(full, spaces.Box)  # (the constructor's type)
        n = full.low.size - self.n_privileged
        space = spaces.Box(full.low[:n], full.high[:n], dtype=np.float32)
        kwargs = self._get_constructor_parameters()
        for key in ("observation_space", "action_space", "lr_schedule", *PRIVILEGED_POLICY_KWARGS):
            kwargs.pop(key, None)
        view = ActorCriticPolicy(space, self.action_space, _zero_rate, **kwargs)
        state = {}
        for name, tensor in self.state_dict().items():
            if name == "mlp_extractor.value_net.0.weight":
                tensor = tensor[:, :n]
            state[name] = tensor.detach().clone()
        view.load_state_dict(state, strict=True)
        view.set_training_mode(False)
        return view


def _zero_rate(_progress_remaining: float) -> float:
    return 0.0


def standard_normalization(
    normalization: ObsNormalization | None, n_privileged: int
) -> ObsNormalization | None:
    """The statistics of the standard columns only (the privileged ones cut off)."""
    if normalization is None:
        return None
    n = normalization.mean.size - n_privileged
    return replace(normalization, mean=normalization.mean[:n], var=normalization.var[:n])


def saved_actor(
    policy: Any, vecnormalize: Any, policy_kwargs: dict[str, Any] | None
) -> tuple[Any, Any, dict[str, Any] | None]:
    """What :func:`agents.policy_format.write_policy` is given to save a policy.

    ``(policy, vecnormalize, policy_kwargs)`` unchanged, or for a
    :class:`PrivilegedActorCriticPolicy` its :meth:`~PrivilegedActorCriticPolicy.actor_view`,
    the statistics of the standard columns (an :class:`~agents.policy_format.ObsNormalization`)
    and the algorithm's ``policy_kwargs`` without :data:`PRIVILEGED_POLICY_KWARGS`: the saved
    run is a plain actor on the standard observation.
    """
    if not isinstance(policy, PrivilegedActorCriticPolicy):
        return policy, vecnormalize, policy_kwargs
    if vecnormalize is not None and not isinstance(vecnormalize, ObsNormalization):
        vecnormalize = ObsNormalization.from_vecnormalize(vecnormalize)
    kwargs = {k: v for k, v in (policy_kwargs or {}).items() if k not in PRIVILEGED_POLICY_KWARGS}
    norm = standard_normalization(vecnormalize, policy.n_privileged)
    return policy.actor_view(), norm, kwargs


def deployable(model: Any, normalization: ObsNormalization | None) -> tuple[Any, Any]:
    """What evaluation plays of a live model: ``(model, normalization)`` unchanged, or for
    a privileged critic a :class:`~agents.policy_format.SafePolicy` of its
    :meth:`~PrivilegedActorCriticPolicy.actor_view` and the standard columns' statistics.

    Training's periodic evaluation and ``furuta tune``'s validation play this, as
    evaluation plays the saved files.
    """
    policy = getattr(model, "policy", None)
    if not isinstance(policy, PrivilegedActorCriticPolicy):
        return model, normalization
    norm = standard_normalization(normalization, policy.n_privileged)
    view = policy.actor_view()
    spec = {"algorithm": None, "policy_class": _dotted(type(view))}
    return SafePolicy(view, norm, spec), norm
