"""Test-wide set-up: offscreen rendering defaults before anything imports MuJoCo."""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault(
    "MESA_SHADER_CACHE_DIR", str(Path(__file__).resolve().parents[1] / "data" / "mesa-shader-cache")
)
