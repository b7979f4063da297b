"""Classical controllers as policies, with the interface of Stable-Baselines3 models.

Every controller reads the environment's observation vector, the very one
the learned agents get::

    obs = [θ1, θ2, θ̇1, θ̇2, c]   (encoder angles, filtered velocity estimates, command)

and returns the environment's normalized action ``T1 / torque_limit``,
clipped to [-1, 1], under the same torque limit. ``predict`` accepts one
observation of shape (5,) or a batch (N, 5), like an SB3 model::

    action, state = controller.predict(obs, state=None, episode_start=None, deterministic=True)

Controllers with a memory (the compensator of (16)) keep it per batch row;
``reset()`` clears all rows and ``episode_start`` (a bool per row, as SB3's
vectorized evaluation passes it) clears the rows whose episode just began. A
row is also initialized on its first call.

Controllers
-----------
* :class:`HInfObserverController`: the paper's controller (16), the gain of
  (15) on the first-order compensators ṗi = -10 pi + 5 θi, scaled by 0.3.
* :class:`HInfStateFeedback`: (15), ``u = K [θ̇1, θ2, θ̇2]`` on the env's
  velocity estimates, for any gain K.
* :class:`LQRController`: the LQR gain of the reduced model (10).
* :class:`StateSpaceController`: any discrete linear controller
  (:class:`baselines.loop.DiscreteController`), the form of the delay-robust designs.
* :class:`ZeroController`: no torque.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from baselines.designs import frozen
from baselines.loop import DiscreteController
from baselines.paper import PAPER_COMPENSATOR_A, PAPER_COMPENSATOR_B, PAPER_K, PAPER_SCALE
from furuta_gym.envinfo import config_of

__all__ = [
    "Controller",
    "HInfObserverController",
    "HInfStateFeedback",
    "LQRController",
    "StateSpaceController",
    "ZeroController",
    "control_settings",
    "frozen_realization",
    "rest_gain",
    "row_products",
]

OBS_SIZE = 5


def control_settings(env: Any) -> tuple[float, float]:
    """(control period s, torque limit N·m) of a Furuta env or wrapper, or of a Gymnasium
    vector env of them in any mode (``make_vec``: native, sync, async); see
    :func:`furuta_gym.envinfo.config_of`."""
    config = config_of(env)
    return config.dt, config.torque_limit


def row_products(X: np.ndarray, M: np.ndarray) -> np.ndarray:
    """``X @ M.T``, row by row, computed without BLAS.

    A controller's step multiplies a batch of states (N, n) by small matrices. NumPy's
    ``@`` hands that to the BLAS library, whose kernel is chosen for the CPU at run time
    (OpenBLAS: Haswell, Zen, SkylakeX, Sandybridge...) and sums in a kernel-dependent order:
    the same state and matrices give torques whose last bits depend on the machine
    (measured: Haswell and Zen agree, Sandybridge and Nehalem differ). ``np.einsum`` without
    ``optimize`` never calls BLAS, and its loops are NumPy's own: the same bits under any
    ``OPENBLAS_CORETYPE`` or ``NPY_DISABLE_CPU_FEATURES``. (The design matrices themselves
    come from LAPACK and still carry kernel-dependent last bits, about 1e-16 to 1e-11
    relative; ``make check-kernels`` bounds them.)

    Parameters
    ----------
    X : ndarray, shape (N, n)
    M : ndarray, shape (m, n)

    Returns
    -------
    ndarray, shape (N, m)
    """
    return np.einsum("nj,ij->ni", X, M, optimize=False)


class Controller:
    """Base class: SB3-style ``predict`` on Furuta observations.

    Parameters
    ----------
    torque_limit : float
        Torque at action ±1, N·m (the env's ``torque_limit``).
    dt : float
        Control period, s (the env's ``1 / control_hz``).
    """

    name = "controller"

    def __init__(self, *, torque_limit: float = 0.2, dt: float = 0.01) -> None:
        for label, value in (("torque_limit", torque_limit), ("dt", dt)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{label} must be a positive number, got {value!r}")
        self.torque_limit = float(torque_limit)
        self.dt = float(dt)
        self._started = np.zeros(0, dtype=bool)

    @classmethod
    def for_env(cls, env: Any, **kwargs: Any) -> Controller:
        """Build with the control period and torque limit of ``env``."""
        dt, limit = control_settings(env)
        return cls(torque_limit=limit, dt=dt, **kwargs)

    def reset(self) -> None:
        """Forget every row's memory (call at the start of new episodes)."""
        self._started = np.zeros(0, dtype=bool)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        """Normalized actions for one observation (5,) or a batch (N, 5).

        Returns ``(action, None)`` with action of shape (1,) or (N, 1), float32.
        """
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        if single:
            obs = obs[None, :]
        if obs.ndim != 2 or obs.shape[1] < OBS_SIZE:
            # (FurutaSwingUp-v0 appends sin θ2, cos θ2: columns 0-4 mean the same there.)
            raise ValueError(
                f"observation must have shape ({OBS_SIZE},) or (N, {OBS_SIZE}) (or more "
                f"columns, as FurutaSwingUp-v0's), got {obs.shape}"
            )
        if not np.all(np.isfinite(obs)):
            raise ValueError("observation must be finite")
        n = obs.shape[0]
        if self._started.shape != (n,):
            self._started = np.zeros(n, dtype=bool)
        if episode_start is not None:
            starts = np.asarray(episode_start, dtype=bool).reshape(-1)
            if starts.shape != (n,):
                raise ValueError(f"episode_start must have {n} entries, got {starts.shape}")
            self._started &= ~starts
        fresh = ~self._started
        if fresh.any():
            self._start_rows(obs, fresh)
            self._started[:] = True
        torque = self._torque(obs)
        action = np.clip(torque / self.torque_limit, -1.0, 1.0).astype(np.float32)[:, None]
        return (action[0] if single else action), None

    def discrete_realization(self) -> DiscreteController:
        """This controller as a discrete state-space from ``obs[:4]`` to T1 (N·m), at ``dt``.

        What :mod:`baselines.loop` closes around the env's plant (``furuta certify``).
        Every controller here is linear (before the torque limit's clipping).
        """
        raise NotImplementedError

    def _start_rows(self, obs: np.ndarray, rows: np.ndarray) -> None:
        """Initialize the memory of ``rows`` from their first observation."""

    def _torque(self, obs: np.ndarray) -> np.ndarray:
        """Motor torque T1 (N·m) per row; advances the memory by one control period."""
        raise NotImplementedError


class HInfObserverController(Controller):
    """The paper's controller (16), the H∞ gain (15) with velocity compensators.

    ``u = s · (K1 ṗ1 + K2 θ2 + K3 ṗ2)``, ``ṗi = a pi + b θi`` (a = -10, b = 5 1/s),
    s = 0.3, on the measured angles θ1, θ2 only (obs[0], obs[1]). Below
    10 rad/s, ṗi ≈ 0.5·θ̇i: a low-passed half-velocity.

    The compensator is discretized exactly at the control period Δt for an
    angle held over the period (zero-order hold)::

        ṗ_k = a p_k + b θ_k,      p_{k+1} = e^{aΔt} p_k + (e^{aΔt} - 1)/a · b θ_k

    and starts at rest, ``p = -(b/a) θ`` (ṗ = 0), on an episode's first
    observation.

    Parameters
    ----------
    K : array_like, shape (3,) or (1, 3)
        Gain on ``[ṗ1, θ2, ṗ2]``, N·m per rad/s, rad, rad/s (default (15)).
    scale : float
        The factor s (default 0.3).
    a, b : float
        Compensator constants, 1/s (default -10 and 5).
    """

    name = "hinf"

    def __init__(
        self,
        K: Any = PAPER_K,
        *,
        scale: float = PAPER_SCALE,
        a: float = PAPER_COMPENSATOR_A,
        b: float = PAPER_COMPENSATOR_B,
        torque_limit: float = 0.2,
        dt: float = 0.01,
    ) -> None:
        super().__init__(torque_limit=torque_limit, dt=dt)
        self.K = _gain(K)
        for label, value in (("scale", scale), ("a", a), ("b", b)):
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ValueError(f"{label} must be a finite number, got {value!r}")
        if a >= 0:
            raise ValueError(f"the compensator pole a must be negative (1/s), got {a!r}")
        self.scale, self.a, self.b = float(scale), float(a), float(b)
        self._phi = math.exp(a * self.dt)
        self._gamma = (self._phi - 1.0) / a * b
        self.p = np.zeros((0, 2))

    def reset(self) -> None:
        super().reset()
        self.p = np.zeros((0, 2))

    def _start_rows(self, obs: np.ndarray, rows: np.ndarray) -> None:
        if self.p.shape[0] != obs.shape[0]:
            self.p = np.zeros((obs.shape[0], 2))
        self.p[rows] = -(self.b / self.a) * obs[rows, :2]

    def discrete_realization(self) -> DiscreteController:
        """States p = [p1, p2]: ``p_{k+1} = e^{aΔt} p + (e^{aΔt} − 1)/a · b θ``,
        ``u = s (K1 (a p1 + b θ1) + K2 θ2 + K3 (a p2 + b θ2))``."""
        K1, K2, K3 = self.K
        s, a, b = self.scale, self.a, self.b
        Bc = np.zeros((2, 4))
        Bc[0, 0] = Bc[1, 1] = self._gamma
        Cc = s * a * np.array([[K1, K3]])
        Dc = s * np.array([[K1 * b, K2 + K3 * b, 0.0, 0.0]])
        return DiscreteController(self._phi * np.eye(2), Bc, Cc, Dc, self.dt, self.name)

    def _torque(self, obs: np.ndarray) -> np.ndarray:
        theta = obs[:, :2]
        p_dot = self.a * self.p + self.b * theta
        self.p = self._phi * self.p + self._gamma * theta
        K1, K2, K3 = self.K
        return self.scale * (K1 * p_dot[:, 0] + K2 * theta[:, 1] + K3 * p_dot[:, 1])


class HInfStateFeedback(Controller):
    """State feedback (15), ``u = K [θ̇1, θ2, θ̇2]``, on the env's velocity estimates.

    Parameters
    ----------
    K : array_like, shape (3,) or (1, 3)
        Gain, N·m per (rad/s, rad, rad/s); default the paper's (15). Any
        synthesized gain (``baselines.hinf.synthesize(...).K``) fits.
    """

    name = "hinf-ideal"

    def __init__(self, K: Any = PAPER_K, *, torque_limit: float = 0.2, dt: float = 0.01):
        super().__init__(torque_limit=torque_limit, dt=dt)
        self.K = _gain(K)

    def discrete_realization(self) -> DiscreteController:
        """A static gain: ``u = K2 θ2 + K1 θ̇1 + K3 θ̇2`` on the observation."""
        K1, K2, K3 = self.K
        return DiscreteController.static([[0.0, K2, K1, K3]], self.dt, self.name)

    def _torque(self, obs: np.ndarray) -> np.ndarray:
        K1, K2, K3 = self.K
        return K1 * obs[:, 2] + K2 * obs[:, 1] + K3 * obs[:, 3]


class LQRController(HInfStateFeedback):
    """LQR state feedback on the reduced model (10), on the env's velocity estimates.

    Parameters
    ----------
    A, B2 : array_like, optional
        The design model; default the published matrices of section 5.2.
    Q, R : array_like, optional
        Weights; default ``baselines.lqr.lqr_gain``'s (the zᵀz of eq. 11).
    """

    name = "lqr"

    def __init__(
        self,
        A: Any = None,
        B2: Any = None,
        Q: Any = None,
        R: Any = None,
        *,
        torque_limit: float = 0.2,
        dt: float = 0.01,
    ) -> None:
        from baselines.lqr import lqr_gain
        from furuta_gym.linear import PUBLISHED_A, PUBLISHED_B2

        default = A is None and B2 is None and Q is None and R is None
        A = PUBLISHED_A if A is None else A
        B2 = PUBLISHED_B2 if B2 is None else B2
        K = lqr_gain(A, B2, Q, R)
        if default:  # the committed bits (baselines.designs), checked against K
            K = frozen("lqr", dt, {"K": K})["K"]
        super().__init__(K, torque_limit=torque_limit, dt=dt)


class StateSpaceController(Controller):
    """A discrete linear controller ``u = Cc ξ + Dc o``, ``ξ⁺ = Ac ξ + Bc o``, per batch row.

    ``o = obs[:4] = [θ1, θ2, θ̇1, θ̇2]`` measured; u is T1 in N·m. A row starts at the
    controller's rest for its first observation, ``ξ = (I − Ac)⁻¹ Bc o`` (zeros if
    ``I − Ac`` is singular). Subclasses design the realization; its ``dt`` must be the
    env's control period.

    Parameters
    ----------
    realization : DiscreteController
        The controller at the control period.
    rest : ndarray, shape (nc, 4), optional
        The map from a first observation to the rest state; default :func:`rest_gain`
        (designs pass their committed one, :func:`frozen_realization`).
    """

    name = "state-space"

    def __init__(
        self,
        realization: DiscreteController,
        *,
        rest: np.ndarray | None = None,
        torque_limit: float = 0.2,
        dt: float = 0.01,
    ) -> None:
        super().__init__(torque_limit=torque_limit, dt=dt)
        if not math.isclose(realization.dt, self.dt, rel_tol=1e-9):
            raise ValueError(
                f"the realization is for Δt = {realization.dt} s, the controller runs at {dt} s"
            )
        self.realization = realization
        nc = realization.order
        self._rest = rest_gain(realization) if rest is None else np.asarray(rest, dtype=float)
        if self._rest.shape != (nc, 4):
            raise ValueError(f"rest must have shape ({nc}, 4), got {self._rest.shape}")
        self.xi = np.zeros((0, nc))

    def reset(self) -> None:
        super().reset()
        self.xi = np.zeros((0, self.realization.order))

    def discrete_realization(self) -> DiscreteController:
        """The realization it runs."""
        return dataclasses.replace(self.realization, name=self.name)

    def _start_rows(self, obs: np.ndarray, rows: np.ndarray) -> None:
        if self.xi.shape[0] != obs.shape[0]:
            self.xi = np.zeros((obs.shape[0], self.realization.order))
        self.xi[rows] = row_products(obs[rows, :4], self._rest)

    def _torque(self, obs: np.ndarray) -> np.ndarray:
        r = self.realization
        o = obs[:, :4]
        u = row_products(self.xi, r.Cc) + row_products(o, r.Dc)
        self.xi = row_products(self.xi, r.Ac) + row_products(o, r.Bc)
        return u[:, 0]


class ZeroController(Controller):
    """No torque at all (the open-loop reference)."""

    name = "zero"

    def discrete_realization(self) -> DiscreteController:
        """The zero gain."""
        return DiscreteController.static(np.zeros((1, 4)), self.dt, self.name)

    def _torque(self, obs: np.ndarray) -> np.ndarray:
        return np.zeros(obs.shape[0])


def rest_gain(realization: DiscreteController) -> np.ndarray:
    """``(I − Ac)⁻¹ Bc``, shape (nc, 4): the controller's rest state per observation
    (zeros if ``I − Ac`` is singular)."""
    nc = realization.order
    try:
        return np.linalg.solve(np.eye(nc) - realization.Ac, realization.Bc)
    except np.linalg.LinAlgError:
        return np.zeros((nc, 4))


def frozen_realization(
    name: str, realization: DiscreteController, **extra: np.ndarray
) -> tuple[DiscreteController, np.ndarray, dict[str, np.ndarray]]:
    """A design's realization, rest map (:func:`rest_gain`) and ``extra`` matrices, as
    committed in :mod:`baselines.designs` at its Δt (checked against these fresh ones), or
    as given where the table has no ``(name, Δt)``. Call only for a design's default
    parameters.

    Returns
    -------
    (DiscreteController, ndarray, dict)
        The realization (named as ``realization``), its rest map and the extra matrices.
    """
    r = realization
    fresh = {"Ac": r.Ac, "Bc": r.Bc, "Cc": r.Cc, "Dc": r.Dc, "rest": rest_gain(r), **extra}
    m = frozen(name, r.dt, fresh)
    ctrl = DiscreteController(m["Ac"], m["Bc"], m["Cc"], m["Dc"], r.dt, r.name)
    return ctrl, m["rest"], {k: m[k] for k in extra}


def _gain(K: Any) -> np.ndarray:
    k = np.asarray(K, dtype=np.float64)
    if k.shape not in ((3,), (1, 3)):
        raise ValueError(f"K must have shape (3,) or (1, 3) for [θ̇1, θ2, θ̇2], got {k.shape}")
    if not np.all(np.isfinite(k)):
        raise ValueError("K must be finite")
    return k.reshape(3).copy()
