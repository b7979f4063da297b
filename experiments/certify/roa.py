"""The nonlinear check of a certificate: does the pendulum settle, and from where?

* :func:`settle` runs a policy in the vector env from given initial states (all at once,
  one compiled batch) and classifies each episode: ``"settled"`` (never fell, and |θ2|
  stayed below ``tol`` over the last ``window`` seconds), ``"fell"`` (|θ2| passed the env's
  ``theta2_limit``) or ``"oscillating"`` (neither: a limit cycle, or too slow to settle).
* :func:`region_of_attraction` samples a grid of initial (θ2, θ̇2) and returns the settled
  map and its fraction: the sampled region of attraction of the nonlinear closed loop.

A stable linear certificate predicts "settled" near upright; an unstable one "fell" or
"oscillating". What the env adds to the linear loop: the torque limit, the encoder
quantization (whose limit cycle of a few counts is why ``tol`` defaults to 0.1°, about 4
counts) and the nonlinearity far from upright.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["MAX_ROA_GRID", "SETTLE_TOL_DEG", "ROAResult", "region_of_attraction", "settle"]

#: Largest grid side of :func:`region_of_attraction`: 201 × 201 = 40 401 episodes of 5 s,
#: stepped at once (106 s and 0.46 GB on 2 shared cores; ``furuta certify --roa``, ``--roa-grid``).
MAX_ROA_GRID = 201

#: |θ2| below which the pendulum counts as settled, degrees.
SETTLE_TOL_DEG = 0.1


def settle(
    make_policy: Callable[[Any], Any],
    states: np.ndarray,
    *,
    env_options: dict[str, Any] | None = None,
    horizon: float = 5.0,
    window: float = 1.0,
    tol_deg: float = SETTLE_TOL_DEG,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """Run ``make_policy(env)`` from each true initial state and classify the episodes.

    Parameters
    ----------
    make_policy : callable
        ``env -> policy`` with the baselines' ``predict``/``reset`` (for example
        ``experiments.run.policies.make_policy`` with a name bound).
    states : ndarray, shape (N, 4)
        Initial true states ``[θ1, θ̇1, θ2, θ̇2]`` (rad, rad/s).
    env_options : dict, optional
        Options of the Furuta env (``FurutaConfig``), task "hold" by default.
    horizon : float
        Episode length, s (5 s: the certificate's "within 5 s").
    window : float
        The final span over which |θ2| must stay below ``tol_deg``, s.
    tol_deg : float
        Settling band, degrees.
    seed : int
        Seed of the env (noise, if the options have any).

    Returns
    -------
    labels : ndarray of str, shape (N,)
        ``"settled"``, ``"oscillating"`` or ``"fell"``.
    tail_max_deg : ndarray, shape (N,)
        max |θ2| over the final window, degrees (inf after a fall).
    """
    from furuta_gym.vector import FurutaVectorEnv

    states = np.asarray(states, dtype=np.float64)
    if states.ndim != 2 or states.shape[1] != 4 or not np.all(np.isfinite(states)):
        raise ValueError(f"states must be finite with shape (N, 4), got {states.shape}")
    for label, value in (("horizon", horizon), ("window", window), ("tol_deg", tol_deg)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{label} must be positive, got {value!r}")
    n = states.shape[0]
    options = dict(env_options or {})
    env = FurutaVectorEnv(n, autoreset_mode="Disabled", **options)
    try:
        steps = round(horizon / env.config.dt)
        tail = max(1, round(window / env.config.dt))
        policy = make_policy(env)
        policy.reset()
        obs, _ = env.reset(seed=seed, options={"state": states})
        fell = np.zeros(n, dtype=bool)
        tail_max = np.zeros(n)
        limit = env.config.theta2_limit
        batch = env.batch
        action = np.zeros((n, 1), dtype=np.float32)
        for k in range(steps):
            action[:], _ = policy.predict(obs, deterministic=True)
            action[fell] = 0.0
            obs = _advance_alive(env, action, fell)
            th2 = np.abs(batch.x[:, 2])
            fell |= th2 > limit
            if k >= steps - tail:
                tail_max = np.maximum(tail_max, th2)
        tail_deg = np.where(fell, np.inf, np.degrees(tail_max))
        labels = np.where(fell, "fell", np.where(tail_deg < tol_deg, "settled", "oscillating"))
        return labels, tail_deg
    finally:
        env.close()


def _advance_alive(env: Any, action: np.ndarray, fell: np.ndarray) -> np.ndarray:
    """Step only the envs that have not fallen (the others are frozen where they fell)."""
    batch = env.batch
    batch.set_skip(fell)
    try:
        if batch.step(action[:, 0].astype(np.float64)):
            for i in batch.envs_needing_noise():
                batch.refill_noise(i, env.np_randoms[i])
    finally:
        batch.set_skip(None)
    return batch.obs.copy()


@dataclass(frozen=True)
class ROAResult:
    """A sampled region of attraction: ``settled[i, j]`` from (θ2[j], θ̇2[i])."""

    theta2_deg: np.ndarray
    dtheta2_deg_s: np.ndarray
    labels: np.ndarray
    fraction: float

    @property
    def settled(self) -> np.ndarray:
        """Boolean map, shape (len(dtheta2_deg_s), len(theta2_deg))."""
        return self.labels == "settled"

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {
            "theta2_deg": self.theta2_deg.tolist(),
            "dtheta2_deg_s": self.dtheta2_deg_s.tolist(),
            "labels": self.labels.tolist(),
            "fraction": self.fraction,
        }


def region_of_attraction(
    make_policy: Callable[[Any], Any],
    *,
    env_options: dict[str, Any] | None = None,
    theta2_max_deg: float = 15.0,
    dtheta2_max_deg_s: float = 60.0,
    n: int = 21,
    horizon: float = 5.0,
    tol_deg: float = SETTLE_TOL_DEG,
) -> ROAResult:
    """Sample the region of attraction on an ``n × n`` grid of initial (θ2, θ̇2).

    The grid spans ``±theta2_max_deg`` and ``±dtheta2_max_deg_s`` (the disk at rest at
    θ1 = 0); every point runs at once in the vector env for ``horizon`` seconds and counts
    when it ends ``"settled"`` (see :func:`settle`). ``fraction`` is the settled share of the
    grid.
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 2:
        raise ValueError(f"n must be an integer >= 2, got {n!r}")
    if n > MAX_ROA_GRID:
        raise ValueError(f"n must be at most {MAX_ROA_GRID} (a {MAX_ROA_GRID}² grid), got {n}")
    th = np.linspace(-theta2_max_deg, theta2_max_deg, n)
    om = np.linspace(-dtheta2_max_deg_s, dtheta2_max_deg_s, n)
    TH, OM = np.meshgrid(th, om)
    states = np.zeros((TH.size, 4))
    states[:, 2] = np.radians(TH.ravel())
    states[:, 3] = np.radians(OM.ravel())
    labels, _ = settle(
        make_policy, states, env_options=env_options, horizon=horizon, tol_deg=tol_deg
    )
    labels = labels.reshape(TH.shape)
    return ROAResult(th, om, labels, float(np.mean(labels == "settled")))
