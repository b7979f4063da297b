"""Sensors of the ECP Model 220 (section 5): two encoders, and velocity estimates.

Only the two angles are measured. Each encoder has 4000 lines with 4x
interpolation, 16000 counts per revolution (1 count = 0.000392 rad). A reading
is modelled as

    y = q · round((θ + n) / q),   q = 2π / counts,   n ~ N(0, σ²) (optional)

and is delivered ``delay`` whole control steps late (optional). The
quantizer rounds to the nearest count, so it has no bias at zero.

The velocities in the observation are never the true ones (unless
``privileged=True``): they come from a first-order filtered difference of the
delayed readings, the discrete "dirty derivative"

    v_k = a v_{k-1} + (1 - a) (y_k - y_{k-1}) / Δt,   a = exp(-ω_f Δt)

i.e. the backward difference passed through the exact discretization of the
low-pass ω_f / (s + ω_f), with ω_f = 50 rad/s by default: fast compared with
the pendulum (7 rad/s) and still ten times slower than the 100 Hz control
rate's 628 rad/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np

from furuta_gym.safeio import short

__all__ = ["MAX_DELAY", "SensorConfig", "quantize"]

#: The longest measurement delay, control steps (10 s at 100 Hz): each step of delay is a
#: row of the readings' ring buffer in every env, so 10**9 would allocate gigabytes.
MAX_DELAY = 1000


@dataclass(frozen=True)
class SensorConfig:
    """Measurement model of both encoders and of the velocity estimate.

    Parameters
    ----------
    encoder_counts : int
        Counts per revolution of each encoder; 0 turns quantization off.
    noise_std : tuple[float, float]
        Standard deviation of Gaussian noise on the θ1 and θ2 readings, rad.
    delay : int
        Measurement delay in whole control steps.
    velocity_cutoff : float
        Cutoff ω_f of the velocity filter, rad/s.
    privileged : bool
        Observe the true state instead of the measurements (ablations only).
    """

    encoder_counts: int = 16000
    noise_std: tuple[float, float] = (0.0, 0.0)
    delay: int = 0
    velocity_cutoff: float = 50.0
    privileged: bool = False

    def __post_init__(self) -> None:
        if isinstance(self.encoder_counts, bool) or not isinstance(
            self.encoder_counts, (int, np.integer)
        ):
            raise ValueError(f"encoder_counts must be an integer, got {self.encoder_counts!r}")
        if self.encoder_counts < 0:
            raise ValueError(f"encoder_counts must be >= 0, got {self.encoder_counts}")
        noise: Any = self.noise_std  # any input until checked
        if isinstance(noise, (int, float, np.floating)) and not isinstance(noise, bool):
            noise = (float(noise), float(noise))
        try:
            if isinstance(noise, str | bytes):
                raise TypeError
            noise = tuple(float(v) for v in noise)
        except (TypeError, ValueError):
            raise ValueError(
                f"angle_noise_std must be a number or a (low, high) pair of numbers, "
                f"got {short(noise)}"
            ) from None
        if len(noise) != 2 or not all(math.isfinite(v) and v >= 0.0 for v in noise):
            raise ValueError(f"angle_noise_std must be >= 0 and finite, got {self.noise_std!r}")
        object.__setattr__(self, "noise_std", noise)
        if isinstance(self.delay, bool) or not isinstance(self.delay, (int, np.integer)):
            raise ValueError(
                f"measurement_delay must be a whole number of steps, got {self.delay!r}"
            )
        if not 0 <= self.delay <= MAX_DELAY:
            raise ValueError(
                f"measurement_delay must be 0 to {MAX_DELAY} control steps, got {self.delay}"
            )
        if not (math.isfinite(self.velocity_cutoff) and self.velocity_cutoff > 0.0):
            raise ValueError(
                f"velocity_cutoff must be positive (rad/s), got {self.velocity_cutoff!r}"
            )
        if not isinstance(self.privileged, (bool, np.bool_)):
            raise ValueError(f"privileged must be a bool, got {self.privileged!r}")

    @property
    def quantum(self) -> float:
        """One count in rad (0 when quantization is off)."""
        return 2.0 * math.pi / self.encoder_counts if self.encoder_counts else 0.0

    def filter_pole(self, dt: float) -> float:
        """The filter's discrete pole a = exp(-ω_f Δt) at control period ``dt``."""
        return math.exp(-self.velocity_cutoff * dt)


@nb.njit(cache=True, inline="always")
def quantize(theta, q):
    """Encoder reading of angle ``theta`` (rad) with one count ``q`` (rad); q = 0 is exact."""
    if q == 0.0:
        return theta
    return q * math.floor(theta / q + 0.5)
