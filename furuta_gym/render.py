"""Drawing of the Furuta pendulum with pygame (the optional ``render`` extra).

One picture serves render_mode "rgb_array" (videos, reports) and "human" (a
window). Left: the load disk seen from above, its arm at θ1 (clockwise
positive, 0 pointing up) and the operator's target as a red mark. Right: the
pendulum seen along the arm, at its true angle θ2, between the two coils
(lit in proportion to their current), with a magnified θ2 gauge below it
(full scale ±5°, because the paper's pendulum moves less than 1°).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

__all__ = ["FurutaRenderer", "Geometry"]

WIDTH, HEIGHT = 640, 400
BACKGROUND = (250, 250, 246)
INK = (40, 40, 48)
DISK = (190, 200, 215)
PENDULUM = (200, 60, 40)
COIL_OFF = (150, 150, 150)
COIL_ON = (255, 190, 0)
TARGET = (220, 30, 30)
GAUGE_DEG = 5.0  # full scale of the θ2 gauge, degrees


@dataclass(frozen=True)
class Geometry:
    """Where things are drawn, in pixels (x right, y down)."""

    disk_center: tuple[int, int] = (170, 190)
    disk_radius: int = 130
    pivot: tuple[int, int] = (470, 330)
    pendulum_length: int = 250
    coil_height: int = 210  # above the pivot
    coil_offset: int = 38  # left/right of the upright pendulum
    coil_size: tuple[int, int] = (22, 36)
    gauge_y: int = 372

    def arm_tip(self, theta1: float) -> tuple[float, float]:
        cx, cy = self.disk_center
        r = self.disk_radius - 12
        return cx + r * math.sin(theta1), cy - r * math.cos(theta1)

    def pendulum_tip(self, theta2: float) -> tuple[float, float]:
        px, py = self.pivot
        L = self.pendulum_length
        return px + L * math.sin(theta2), py - L * math.cos(theta2)

    def coil_center(self, side: int) -> tuple[int, int]:
        """Centre of the left (side=-1) or right (side=+1) coil."""
        px, py = self.pivot
        return px + side * self.coil_offset, py - self.coil_height

    def gauge_x(self, theta2: float) -> float:
        px = self.pivot[0]
        half = 140
        frac = max(-1.0, min(1.0, math.degrees(theta2) / GAUGE_DEG))
        return px + half * frac


def _require_pygame():
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    try:
        import pygame
    except ImportError:  # pragma: no cover - depends on the installation
        from gymnasium.error import DependencyNotInstalled

        raise DependencyNotInstalled(
            'pygame is needed to render: pip install "furuta-gym[render]" (or pip install pygame)'
        ) from None
    return pygame


class FurutaRenderer:
    """Draws one environment of a batch; ``mode`` is "rgb_array" or "human"."""

    def __init__(self, mode: str = "rgb_array", fps: int = 50, geometry: Geometry | None = None):
        self.pygame = _require_pygame()
        self.mode = mode
        self.fps = fps
        self.geometry = geometry or Geometry()
        self._window = None
        self._clock = None
        self._font = None
        self.surface = self.pygame.Surface((WIDTH, HEIGHT))

    def draw_batch(self, batch, i: int):
        """Draw env ``i`` of a :class:`furuta_gym.batch.FurutaBatch`."""
        return self.draw(
            state=batch.x[i],
            left_coil=float(batch.coil_currents[i, 0]),
            right_coil=float(batch.coil_currents[i, 1]),
            target=float(batch.target[i]),
            torque_fraction=float(batch.torque[i]) / batch.config.torque_limit,
            time=float(batch.time[i]),
        )

    def draw(
        self,
        state: np.ndarray,
        left_coil: float,
        right_coil: float,
        target: float = math.nan,
        torque_fraction: float = 0.0,
        time: float = 0.0,
    ) -> np.ndarray | None:
        """Draw a frame; returns an (H, W, 3) uint8 array in rgb_array mode."""
        pg = self.pygame
        g = self.geometry
        s = self.surface
        s.fill(BACKGROUND)
        theta1, theta2 = float(state[0]), float(state[2])

        # Top view: disk, arm, target.
        pg.draw.circle(s, DISK, g.disk_center, g.disk_radius)
        pg.draw.circle(s, INK, g.disk_center, g.disk_radius, 2)
        pg.draw.line(s, INK, g.disk_center, g.arm_tip(theta1), 6)
        pg.draw.circle(s, PENDULUM, g.arm_tip(theta1), 9)
        if math.isfinite(target):
            cx, cy = g.disk_center
            r = g.disk_radius
            tip = (cx + (r + 4) * math.sin(target), cy - (r + 4) * math.cos(target))
            pg.draw.circle(s, TARGET, tip, 7)

        # Side view: coils and pendulum.
        for side, current in ((-1, left_coil), (1, right_coil)):
            c = max(0.0, min(1.0, current))
            colour = tuple(int(o + c * (n - o)) for o, n in zip(COIL_OFF, COIL_ON, strict=True))
            w, h = g.coil_size
            cx, cy = g.coil_center(side)
            pg.draw.rect(s, colour, pg.Rect(cx - w // 2, cy - h // 2, w, h))
            pg.draw.rect(s, INK, pg.Rect(cx - w // 2, cy - h // 2, w, h), 1)
        pg.draw.line(s, INK, (g.pivot[0] - 60, g.pivot[1]), (g.pivot[0] + 60, g.pivot[1]), 3)
        pg.draw.line(s, PENDULUM, g.pivot, g.pendulum_tip(theta2), 5)
        pg.draw.circle(s, INK, g.pivot, 6)

        # θ2 gauge and torque bar.
        px = g.pivot[0]
        pg.draw.line(s, INK, (px - 140, g.gauge_y), (px + 140, g.gauge_y), 1)
        pg.draw.line(s, INK, (px, g.gauge_y - 6), (px, g.gauge_y + 6), 1)
        pg.draw.circle(s, PENDULUM, (g.gauge_x(theta2), g.gauge_y), 5)
        cx = g.disk_center[0]
        tf = max(-1.0, min(1.0, torque_fraction))
        bar = (
            pg.Rect(cx, 360, int(120 * tf), 10)
            if tf >= 0
            else pg.Rect(cx + int(120 * tf), 360, int(-120 * tf), 10)
        )
        pg.draw.rect(s, INK, pg.Rect(cx - 120, 360, 240, 10), 1)
        pg.draw.rect(s, (60, 110, 200), bar)

        self._text(f"t = {time:5.2f} s", (10, 8))
        self._text(f"θ1 = {math.degrees(theta1):7.1f}°", (10, 28))
        self._text(f"θ2 = {math.degrees(theta2):6.2f}°  (gauge ±{GAUGE_DEG:g}°)", (330, 8))
        self._text("torque", (cx - 30, 376))

        if self.mode == "human":
            if self._window is None:
                pg.display.init()
                self._window = pg.display.set_mode((WIDTH, HEIGHT))
                pg.display.set_caption("furuta-gym")
                self._clock = pg.time.Clock()
            self._window.blit(s, (0, 0))
            pg.event.pump()
            pg.display.flip()
            self._clock.tick(self.fps)
            return None
        return np.transpose(np.array(pg.surfarray.pixels3d(s)), axes=(1, 0, 2)).copy()

    def _text(self, text: str, pos: tuple[int, int]) -> None:
        pg = self.pygame
        if self._font is None:
            pg.font.init()
            self._font = pg.font.Font(None, 20)
        self.surface.blit(self._font.render(text, True, INK), pos)

    def close(self) -> None:
        if self._window is not None:
            self.pygame.display.quit()
            self._window = None
