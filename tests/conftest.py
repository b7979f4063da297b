"""Shared test set-up: headless pygame, and small helpers."""

import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

# The CPU-independent torch kernels, as every furuta process (before any test imports torch)
from furuta_gym.determinism import apply as _apply_kernel_pins

_apply_kernel_pins()
