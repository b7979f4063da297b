"""The names of the residual bases, without importing Stable-Baselines3.

The one list the CLI's ``--residual`` choices come from (``furuta train`` and ``furuta
compare``'s pipeline); :mod:`agents.residual` builds the controllers.
"""

from __future__ import annotations

__all__ = ["RESIDUALS", "STATEFUL_RESIDUALS", "SWINGUP_RESIDUALS"]

#: name -> description of the base controllers a residual policy can learn on
RESIDUALS = {
    "hinf": "the paper's observer-based H∞ controller (16)",
    "lqr": "LQR on the reduced model (10), on the velocity estimates",
    "lqg": "LQG: a Kalman filter on the delay-augmented plant and discrete LQR (its filter "
    "is fed the torque applied)",
    "lqg-track": "lqg plus the command's planned reference (its filter is fed the torque applied)",
    "swingup": "issue 23's swing-up: the torque law on the reduced energy and its lqg-catch "
    "(its filter is fed the torque applied; FurutaSwingUp-v0)",
    "swingup-pump": "swingup, the residual acting only while it pumps: near upright its "
    "lqg-catch runs alone (FurutaSwingUp-v0)",
    "swingup-v1": "issue 16's swing-up controller with its LQR catch, the base of the shipped "
    "ppo-residual-swingup (FurutaSwingUp-v0)",
}

#: the residual bases of FurutaSwingUp-v0 (the others are of the holding envs)
SWINGUP_RESIDUALS = ("swingup", "swingup-pump", "swingup-v1")

#: the bases whose observer (a Kalman filter's prediction) is fed the torque the env applied
STATEFUL_RESIDUALS = ("lqg", "lqg-track", "swingup", "swingup-pump")
