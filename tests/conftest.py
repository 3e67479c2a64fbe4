"""Test-wide settings: headless rendering and a fixed thread count for reproducible timing."""

from __future__ import annotations

import os

# Must be set before mujoco creates a GL context; the Makefile sets it too.
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])
