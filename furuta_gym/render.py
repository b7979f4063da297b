"""Drawing of the Furuta pendulum with pygame (the optional ``render`` extra).

One picture serves render_mode "rgb_array" (videos, reports), render_mode
"human" (a window) and the live window of ``furuta play``, so that a video
looks like the window. The frame is 640 x 400 pixels:

* top left, the load disk seen from above: its arm at θ1 (clockwise
  positive, 0 pointing up), the pendulum's foot as a red dot, the operator's
  target as a red mark on the rim, and a bar of the motor torque below it;
* top middle, the pendulum seen along the arm at its true angle θ2, between
  the two coils (lit in proportion to their current, the pressed switch's
  label in bold), with a magnified θ2 gauge below the pivot (full scale
  ±5°, because the paper's pendulum moves less than 1°);
* top right, the numbers (time, angles, torque, w, the switches) and any
  lines the caller adds (``furuta play`` lists its policies and keys there);
* bottom, four scrolling traces of the last ``span`` seconds: θ1 (and the
  target), θ2, the torque T1, and the magnets' equivalent tilt w against the
  disturbance observer's ŵ1, ŵ3 when the caller supplies them. The vertical
  scales grow and shrink in 1-2-5 steps with the data shown; faint lines
  mark whole seconds so the scrolling is visible.

The traces are made of the samples the renderer was given: every call of
:meth:`FurutaRenderer.draw_batch` (an env's ``render()``) adds one, and a
sample with an earlier time than the last (a reset) clears them.
"""

from __future__ import annotations

import io
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from furuta_gym.tasks import SWINGUP

__all__ = [
    "HEIGHT",
    "WIDTH",
    "FurutaRenderer",
    "Geometry",
    "Sample",
    "nice_limits",
    "w_panel_title",
]

WIDTH, HEIGHT = 640, 400
BACKGROUND = (250, 250, 246)
PANEL = (238, 238, 232)
GRID = (222, 222, 214)
INK = (40, 40, 48)
FAINT = (130, 130, 138)
DISK = (190, 200, 215)
PENDULUM = (200, 60, 40)
COIL_OFF = (150, 150, 150)
COIL_ON = (255, 190, 0)
TARGET = (220, 30, 30)
TORQUE = (60, 110, 200)
W_HAT1 = (60, 110, 200)
W_HAT3 = (230, 130, 20)
WARNING = (200, 30, 30)
GAUGE_DEG = 5.0  # full scale of the θ2 gauge, degrees
SPAN = 10.0  # seconds of history in the traces
_COLUMNS = 8  # time, θ1 °, θ2 °, T1, w, ŵ1, ŵ3 (mrad), target °

#: A HUD line: text, or (text, RGB colour).
Line = str | tuple[str, tuple[int, int, int]]


class Sample(NamedTuple):
    """What one frame shows about the plant at one time."""

    time: float
    theta1: float
    theta2: float
    torque: float  # N·m
    torque_limit: float  # N·m
    left_coil: float  # normalized current, 0..1
    right_coil: float
    command: float  # -1, 0, +1
    target: float = math.nan  # rad, NaN: no target
    w: float = math.nan  # the magnets' equivalent tilt, rad
    w_hat1: float = math.nan  # observer estimates, rad
    w_hat3: float = math.nan


@dataclass(frozen=True)
class Geometry:
    """Where things are drawn, in pixels (x right, y down)."""

    disk_center: tuple[int, int] = (100, 116)
    disk_radius: int = 80
    torque_bar_y: int = 212
    side_view: tuple[int, int, int, int] = (200, 0, 240, 228)  # x, y, w, h (the pendulum's clip)
    pivot: tuple[int, int] = (320, 196)
    pendulum_length: int = 160
    coil_height: int = 135  # above the pivot
    coil_offset: int = 26  # left/right of the upright pendulum
    coil_size: tuple[int, int] = (14, 26)
    gauge_y: int = 214
    gauge_half: int = 80  # pixels from the centre to ±GAUGE_DEG
    hud: tuple[int, int] = (448, 4)  # top left of the text column
    hud_step: int = 16  # line spacing
    traces: tuple[tuple[int, int, int, int], ...] = (
        (4, 232, 314, 80),
        (322, 232, 314, 80),
        (4, 318, 314, 80),
        (322, 318, 314, 80),
    )

    @classmethod
    def swingup(cls) -> Geometry:
        """The side view of FurutaSwingUp-v0: a shorter pendulum on a pivot halfway up, so
        that it fits hanging as well as upright (the gauge stays under its tip)."""
        return cls(pivot=(320, 114), pendulum_length=94, coil_height=78, gauge_y=220)

    def arm_tip(self, theta1: float) -> tuple[float, float]:
        """The pendulum's foot on the disk (top view) at disk angle ``theta1``."""
        cx, cy = self.disk_center
        r = self.disk_radius - 10
        return cx + r * math.sin(theta1), cy - r * math.cos(theta1)

    def pendulum_tip(self, theta2: float) -> tuple[float, float]:
        """The pendulum's tip (side view) at its true angle ``theta2``."""
        px, py = self.pivot
        L = self.pendulum_length
        return px + L * math.sin(theta2), py - L * math.cos(theta2)

    def coil_center(self, side: int) -> tuple[int, int]:
        """Centre of the left (side=-1) or right (side=+1) coil."""
        px, py = self.pivot
        return px + side * self.coil_offset, py - self.coil_height

    def gauge_x(self, theta2: float) -> float:
        """Abscissa of the magnified θ2 gauge's marker (clamped to full scale)."""
        frac = max(-1.0, min(1.0, math.degrees(theta2) / GAUGE_DEG))
        return self.pivot[0] + self.gauge_half * frac


def nice_limits(lo: float, hi: float, min_span: float) -> tuple[float, float]:
    """Axis limits around [lo, hi]: multiples of a 1-2-5 step, at least ``min_span`` apart."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        lo = hi = 0.0
    span = max(hi - lo, min_span)
    raw = span / 2.0
    e = 10.0 ** math.floor(math.log10(raw))
    step = next(m * e for m in (1.0, 2.0, 5.0, 10.0) if m * e >= raw * (1.0 - 1e-9))
    mid = 0.5 * (lo + hi)
    a = math.floor(min(lo, mid - min_span / 2) / step + 1e-9) * step
    b = math.ceil(max(hi, mid + min_span / 2) / step - 1e-9) * step
    return a, max(b, a + step)


def _require_pygame():
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    try:
        import pygame
    except ImportError:
        from gymnasium.error import DependencyNotInstalled

        raise DependencyNotInstalled(
            'pygame is needed to render: pip install "furuta-gym[render]" (or pip install pygame)'
        ) from None
    return pygame


def w_panel_title(w_hat1: np.ndarray, w_hat3: np.ndarray) -> str:
    """Title of the w panel: ŵ1, ŵ3 (eq. 17) are named only when some are drawn.

    They are drawn when the caller supplies them (``furuta play``, which runs the
    disturbance observer); an env's ``render()`` has only the magnets' true w.
    """
    estimated = bool(np.isfinite(w_hat1).any() or np.isfinite(w_hat3).any())
    return "w  ŵ1  ŵ3, mrad" if estimated else "w, mrad"


class FurutaRenderer:
    """Draws the Furuta pendulum and its recent history.

    Parameters
    ----------
    mode : {"rgb_array", "human"}
        "rgb_array" returns frames as arrays; "human" shows them in a window.
    fps : float
        Frames per second of simulated time in "human" mode (with ``pace``).
    geometry : Geometry, optional
        The layout.
    span : float
        Seconds of history in the traces.
    pace : bool
        In "human" mode, show at most ``fps`` frames per simulated second and
        wait so that the window follows simulated time in real time (what an
        env's render_mode "human" needs: it draws on every step). ``furuta
        play`` paces itself and passes False.
    caption : str
        The window's title.
    """

    def __init__(
        self,
        mode: str = "rgb_array",
        fps: float = 50,
        geometry: Geometry | None = None,
        *,
        span: float = SPAN,
        pace: bool = True,
        caption: str = "furuta-gym",
    ) -> None:
        if mode not in ("rgb_array", "human"):
            raise ValueError(f"mode must be 'rgb_array' or 'human', got {mode!r}")
        if not (math.isfinite(fps) and fps > 0 and math.isfinite(span) and span > 0):
            raise ValueError(f"fps and span must be positive, got fps={fps!r}, span={span!r}")
        self.pygame = _require_pygame()
        self.mode = mode
        self.fps = fps
        self.span = float(span)
        self.pace = pace
        self.caption = caption
        self.geometry = geometry or Geometry()
        self._auto_geometry = geometry is None  # the swing-up's when drawing its batch
        self._window: Any = None  # pygame's display surface, once open
        self._clock: Any = None
        self._fonts: dict[int, Any] = {}
        self._hist = np.empty((1024, _COLUMNS))  # time and the traced values, one row a sample
        self._n = 0
        self._latest: Sample | None = None
        self._shown_time: float | None = None
        self.surface = self.pygame.Surface((WIDTH, HEIGHT))

    # --------------------------------------------------------------- samples
    def record(self, sample: Sample) -> None:
        """Add a sample to the traces (an earlier time than the last one clears them)."""
        n = self._n
        if n and sample.time < self._hist[n - 1, 0]:
            n = 0
            self._shown_time = None
        elif n and sample.time == self._hist[n - 1, 0]:
            n -= 1
        if n == len(self._hist):  # full: drop what is out of the window, or grow
            keep = self._hist[:n, 0] >= sample.time - self.span
            kept = self._hist[:n][keep]
            if len(kept) > n // 2:
                self._hist = np.concatenate([kept, np.empty((len(self._hist), _COLUMNS))])
            else:
                self._hist[: len(kept)] = kept
            n = len(kept)
        self._hist[n] = (
            sample.time,
            math.degrees(sample.theta1),
            math.degrees(sample.theta2),
            sample.torque,
            1e3 * sample.w,
            1e3 * sample.w_hat1,
            1e3 * sample.w_hat3,
            math.degrees(sample.target),
        )
        self._n = n + 1
        self._latest = sample

    def record_batch(
        self, batch: Any, i: int, *, w_hat: tuple[float, float] = (math.nan, math.nan)
    ) -> Sample:
        """Record env ``i`` of a :class:`furuta_gym.batch.FurutaBatch`; returns the sample."""
        if self._auto_geometry:
            swingup = batch.config.task == SWINGUP
            self.geometry = Geometry.swingup() if swingup else Geometry()
            self._auto_geometry = False
        sample = Sample(
            time=float(batch.time[i]),
            theta1=float(batch.x[i, 0]),
            theta2=float(batch.x[i, 2]),
            torque=float(batch.torque[i]),
            torque_limit=float(batch.config.torque_limit),
            left_coil=float(batch.coil_currents[i, 0]),
            right_coil=float(batch.coil_currents[i, 1]),
            command=float(batch.command[i]),
            target=float(batch.target[i]),
            w=float(batch.w[i]),
            w_hat1=float(w_hat[0]),
            w_hat3=float(w_hat[1]),
        )
        self.record(sample)
        return sample

    def clear(self) -> None:
        """Forget the history."""
        self._n = 0
        self._latest = None
        self._shown_time = None

    # --------------------------------------------------------------- drawing
    def draw_batch(
        self,
        batch: Any,
        i: int,
        *,
        w_hat: tuple[float, float] = (math.nan, math.nan),
        lines: Sequence[Line] = (),
    ) -> np.ndarray | None:
        """Record env ``i`` of a batch and draw the frame (see :meth:`render`)."""
        self.record_batch(batch, i, w_hat=w_hat)
        return self.render(lines)

    def draw(
        self,
        state: np.ndarray,
        left_coil: float,
        right_coil: float,
        target: float = math.nan,
        torque_fraction: float = 0.0,
        time: float = 0.0,
        *,
        torque_limit: float = 0.2,
        command: float | None = None,
        w: float = math.nan,
        w_hat: tuple[float, float] = (math.nan, math.nan),
        lines: Sequence[Line] = (),
    ) -> np.ndarray | None:
        """Record a state given by its parts and draw the frame (see :meth:`render`).

        ``state`` is ``[θ1, θ̇1, θ2, θ̇2]``; ``command`` defaults to the coil
        that carries more current.
        """
        if command is None:
            command = float(np.sign(right_coil - left_coil))
        self.record(
            Sample(
                time=float(time),
                theta1=float(state[0]),
                theta2=float(state[2]),
                torque=float(torque_fraction) * torque_limit,
                torque_limit=float(torque_limit),
                left_coil=float(left_coil),
                right_coil=float(right_coil),
                command=float(command),
                target=float(target),
                w=float(w),
                w_hat1=float(w_hat[0]),
                w_hat3=float(w_hat[1]),
            )
        )
        return self.render(lines)

    def render(self, lines: Sequence[Line] = ()) -> np.ndarray | None:
        """Draw the latest sample and the traces, with ``lines`` added to the text column.

        Returns an (H, W, 3) uint8 array in "rgb_array" mode; in "human" mode
        shows the frame and returns None.
        """
        if self._latest is None:
            raise RuntimeError("nothing to draw: record a sample first")
        if self.mode == "human" and self.pace and self._too_soon():
            self.pygame.event.pump()  # keep the window responsive
            return None
        self._paint(self._latest, lines)
        if self.mode == "human":
            self._show()
            return None
        return self.frame()

    def frame(self) -> np.ndarray:
        """The picture last drawn, as an (H, W, 3) uint8 array."""
        view = self.pygame.surfarray.pixels3d(self.surface)  # locks the surface until deleted
        try:
            return view.transpose(1, 0, 2).copy()
        finally:
            del view

    def png_bytes(self) -> bytes:
        """The picture last drawn, as PNG."""
        buf = io.BytesIO()
        self.pygame.image.save(self.surface, buf, "frame.png")
        return buf.getvalue()

    def save_png(self, path: str | os.PathLike) -> Path:
        """Save the picture last drawn as a PNG file (atomically)."""
        from furuta_gym.runinfo import atomic_write

        return atomic_write(path, self.png_bytes())

    # ---------------------------------------------------------------- window
    def open(self) -> None:
        """Open the window ("human" mode); drawing opens it too."""
        if self.mode != "human" or self._window is not None:
            return
        pg = self.pygame
        pg.display.init()
        self._window = pg.display.set_mode((WIDTH, HEIGHT))
        pg.display.set_caption(self.caption)
        self._clock = pg.time.Clock()

    def _too_soon(self) -> bool:
        assert self._latest is not None  # render() checked it
        last, t = self._shown_time, self._latest.time
        return last is not None and 0.0 <= t - last < 1.0 / self.fps - 1e-9

    def _show(self) -> None:
        pg = self.pygame
        self.open()
        self._window.blit(self.surface, (0, 0))
        pg.event.pump()
        pg.display.flip()
        if self.pace:
            assert self._latest is not None  # render() checked it
            t, last = self._latest.time, self._shown_time
            gap = t - last if last is not None and t > last else 1.0 / self.fps
            self._clock.tick(1.0 / gap)
            self._shown_time = t

    def close(self) -> None:
        """Close the window, if one was opened."""
        if self._window is not None:
            self.pygame.display.quit()
            self._window = None

    # ---------------------------------------------------------------- pieces
    def _font(self, size: int):
        if size not in self._fonts:
            self.pygame.font.init()
            self._fonts[size] = self.pygame.font.Font(None, size)
        return self._fonts[size]

    def _text(
        self,
        text: str,
        pos: tuple[float, float],
        colour: tuple[int, int, int] = INK,
        size: int = 18,
        anchor: str = "topleft",
    ) -> None:
        img = self._font(size).render(text, True, colour)
        rect = img.get_rect(**{anchor: (round(pos[0]), round(pos[1]))})
        self.surface.blit(img, rect)

    def _paint(self, s: Sample, lines: Sequence[Line]) -> None:
        self.surface.fill(BACKGROUND)
        self._paint_disk(s)
        self._paint_side(s)
        self._paint_hud(s, lines)
        self._paint_traces()

    def _paint_disk(self, s: Sample) -> None:
        pg, g, surf = self.pygame, self.geometry, self.surface
        cx, cy = g.disk_center
        pg.draw.circle(surf, DISK, g.disk_center, g.disk_radius)
        pg.draw.circle(surf, INK, g.disk_center, g.disk_radius, 2)
        for k in range(12):  # ticks every 30° so that a turning disk is seen to turn
            a = s.theta1 + k * math.pi / 6
            r0, r1 = g.disk_radius - (9 if k == 0 else 5), g.disk_radius
            pg.draw.line(
                surf,
                INK,
                (cx + r0 * math.sin(a), cy - r0 * math.cos(a)),
                (cx + r1 * math.sin(a), cy - r1 * math.cos(a)),
                1,
            )
        pg.draw.line(surf, INK, g.disk_center, g.arm_tip(s.theta1), 6)
        pg.draw.circle(surf, PENDULUM, g.arm_tip(s.theta1), 8)
        pg.draw.circle(surf, INK, g.disk_center, 4)
        if math.isfinite(s.target):
            r = g.disk_radius + 5
            pg.draw.circle(
                surf, TARGET, (cx + r * math.sin(s.target), cy - r * math.cos(s.target)), 6
            )
        self._text("disk, from above", (8, 4), FAINT, 16)
        # Torque bar.
        half = g.disk_radius
        y = g.torque_bar_y
        frac = max(-1.0, min(1.0, s.torque / s.torque_limit)) if s.torque_limit > 0 else 0.0
        width = round(half * abs(frac))
        left = cx if frac >= 0 else cx - width
        pg.draw.rect(surf, TORQUE, pg.Rect(left, y, width, 9))
        pg.draw.rect(surf, INK, pg.Rect(cx - half, y, 2 * half, 9), 1)
        pg.draw.line(surf, INK, (cx, y - 2), (cx, y + 10), 1)
        self._text("T1", (cx - half - 4, y - 1), FAINT, 16, "topright")

    def _paint_side(self, s: Sample) -> None:
        pg, g, surf = self.pygame, self.geometry, self.surface
        clip = pg.Rect(g.side_view)
        px, py = g.pivot
        surf.set_clip(clip)
        for side, current, name in ((-1, s.left_coil, "SW1"), (1, s.right_coil, "SW2")):
            c = max(0.0, min(1.0, current))
            colour = tuple(int(o + c * (n - o)) for o, n in zip(COIL_OFF, COIL_ON, strict=True))
            w, h = g.coil_size
            cx, cy = g.coil_center(side)
            pg.draw.rect(surf, colour, pg.Rect(cx - w // 2, cy - h // 2, w, h))
            pg.draw.rect(surf, INK, pg.Rect(cx - w // 2, cy - h // 2, w, h), 1)
            pressed = s.command * side > 0
            self._text(
                name,
                (cx + side * (w // 2 + 4), cy),
                INK if pressed else FAINT,
                20 if pressed else 16,
                "midright" if side < 0 else "midleft",
            )
        # Magnified gauge of θ2 under the pivot.
        y, half = g.gauge_y, g.gauge_half
        pg.draw.line(surf, INK, (px - half, y), (px + half, y), 1)
        for frac in (-1.0, -0.5, 0.0, 0.5, 1.0):
            tick = 5 if frac == 0.0 else 3
            pg.draw.line(surf, INK, (px + frac * half, y - tick), (px + frac * half, y + tick), 1)
        self._text(f"±{GAUGE_DEG:g}°", (px + half + 4, y), FAINT, 15, "midleft")
        pg.draw.circle(surf, PENDULUM, (g.gauge_x(s.theta2), y), 5)
        # Base and pendulum, at the true angle.
        pg.draw.line(surf, INK, (px - 50, py), (px + 50, py), 3)
        pg.draw.line(surf, PENDULUM, g.pivot, g.pendulum_tip(s.theta2), 5)
        pg.draw.circle(surf, INK, g.pivot, 6)
        surf.set_clip(None)
        self._text("pendulum, along the arm", (clip.x + 8, 4), FAINT, 16)

    def _paint_hud(self, s: Sample, lines: Sequence[Line]) -> None:
        g = self.geometry
        x, y = g.hud
        switch = {-1.0: "SW1 (left)", 0.0: "off", 1.0: "SW2 (right)"}.get(s.command, "?")
        rows: list[Line] = [
            f"t   {s.time:8.2f} s",
            f"θ1  {math.degrees(s.theta1):8.1f}°",
            f"θ2  {math.degrees(_wrap(s.theta2)):8.3f}°",  # (swing-up: past ±180°, wrapped)
            f"T1  {s.torque:8.4f} N·m",
            f"w   {1e3 * s.w:8.2f} mrad" if math.isfinite(s.w) else "w          -",
        ]
        if math.isfinite(s.w_hat1) or math.isfinite(s.w_hat3):
            rows.append(f"ŵ1 {1e3 * s.w_hat1:6.2f}  ŵ3 {1e3 * s.w_hat3:6.2f}")
        if math.isfinite(s.target):
            rows.append(f"target {math.degrees(s.target):7.1f}°")
        rows.append(f"coils  {switch}")
        for k, row in enumerate([*rows, *lines]):
            text, colour = (row, INK) if isinstance(row, str) else row
            self._text(text, (x, y + k * g.hud_step), colour, 17)

    def _paint_traces(self) -> None:
        if not self._n:
            return
        h = self._hist[: self._n]
        now = h[-1, 0]
        h = h[h[:, 0] >= now - self.span]
        t = h[:, 0]
        target = h[:, 7]
        w_title = w_panel_title(h[:, 5], h[:, 6])
        panels = [
            ("θ1 disk, °", [(h[:, 1], INK), (target, TARGET)], None, 10.0),
            ("θ2 pendulum, °", [(h[:, 2], PENDULUM)], 0.0, 0.5),
            ("T1 torque, N·m", [(h[:, 3], TORQUE)], 0.0, 0.01),
            (w_title, [(h[:, 4], INK), (h[:, 5], W_HAT1), (h[:, 6], W_HAT3)], 0.0, 1.0),
        ]
        for rect, (title, series, centre, floor) in zip(self.geometry.traces, panels, strict=True):
            self._trace(self.pygame.Rect(rect), t, now, title, series, centre, floor)

    def _trace(
        self,
        rect: Any,
        t: np.ndarray,
        now: float,
        title: str,
        series: list[tuple[np.ndarray, tuple[int, int, int]]],
        centre: float | None,
        floor: float,
    ) -> None:
        pg, surf = self.pygame, self.surface
        pg.draw.rect(surf, PANEL, rect)
        values = np.concatenate([v[np.isfinite(v)] for v, _ in series])
        if values.size == 0:
            lo = hi = 0.0
        elif centre is None:
            lo, hi = float(values.min()), float(values.max())
        else:
            m = float(np.abs(values - centre).max())
            lo, hi = centre - m, centre + m
        lo, hi = nice_limits(lo, hi, floor)
        if centre is not None:  # keep the centre in the middle
            m = max(centre - lo, hi - centre)
            lo, hi = centre - m, centre + m

        def ys(v: np.ndarray) -> np.ndarray:
            return rect.bottom - 1 - (v - lo) / (hi - lo) * (rect.height - 2)

        span = self.span
        for sec in range(math.ceil(now - span), math.floor(now) + 1):  # whole seconds
            x = rect.right - 1 - (now - sec) / span * (rect.width - 2)
            if x > rect.left:
                pg.draw.line(surf, GRID, (x, rect.top), (x, rect.bottom - 1), 1)
        if lo < 0.0 < hi:
            y0 = float(ys(np.array(0.0)))
            pg.draw.line(surf, FAINT, (rect.left, y0), (rect.right - 1, y0), 1)
        xs = rect.right - 1 - (now - t) / span * (rect.width - 2)
        stride = max(1, -(-len(t) // rect.width))  # about one point a pixel
        surf.set_clip(rect)
        for v, colour in series:
            finite = np.isfinite(v)
            if not finite.any():
                continue
            pts = np.column_stack([xs, ys(np.where(finite, v, 0.0))])
            # Draw each run of finite values as its own polyline.
            edges = np.flatnonzero(np.diff(np.concatenate([[0], finite.astype(np.int8), [0]])))
            for a, b in zip(edges[::2], edges[1::2], strict=True):
                run = pts[np.unique(np.r_[a:b:stride, b - 1])]  # keep the newest point
                if len(run) >= 2:
                    pg.draw.lines(surf, colour, False, run.tolist(), 2 if colour == INK else 1)
                else:
                    pg.draw.circle(surf, colour, run[0].tolist(), 1)
        surf.set_clip(None)
        pg.draw.rect(surf, GRID, rect, 1)
        self._text(title, (rect.left + 4, rect.top + 2), INK, 16)
        self._text(_fmt(hi), (rect.right - 4, rect.top + 2), FAINT, 15, "topright")
        self._text(_fmt(lo), (rect.right - 4, rect.bottom - 2), FAINT, 15, "bottomright")
        self._text(f"{span:g} s", (rect.left + 4, rect.bottom - 2), FAINT, 15, "bottomleft")


def _wrap(theta: float) -> float:
    """An angle wrapped to [-π, π), rad."""
    return theta - 2.0 * math.pi * math.floor((theta + math.pi) / (2.0 * math.pi))


def _fmt(v: float) -> str:
    """An axis limit, short."""
    if v == 0:
        return "0"
    return f"{v:+.3g}"
