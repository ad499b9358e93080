"""A seed means the same course and the same episode on every x86-64 CPU.

Two processes compute the fingerprints (`server/eval/fingerprint.py`: two generated courses,
two referee checks, two head renders, four episodes): one on this CPU's own kernels, one with
every run-time choice by CPU features turned down (`BASELINE_KERNELS_ENV`: NumPy's SIMD
dispatch, OpenCV's, OpenBLAS's core type, llvmpipe's code generation). An AVX-512 machine
and an AVX2 machine each run both, so between them every path is compared. Both must agree
with each other and with the fingerprints stored in `data/fingerprints.json` (made with the
versions `constraints.txt` pins; regenerate with `python -m server.eval.fingerprint >
tests/eval/data/fingerprints.json` only for a change that is meant to move them, see
docs/courses.md#reproducibility).
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from server.eval.fingerprint import BASELINE_KERNELS_ENV

ROOT = Path(__file__).parents[2]
STORED = json.loads((Path(__file__).parent / "data" / "fingerprints.json").read_text())
KEPT = ROOT / "tests" / "sim" / "data" / "generated"
# Kernels whose results differ between NumPy's baseline and its AVX2 / AVX-512 code: computed in
# both processes, they prove the baseline settings reached the libraries.
SENTINEL = """
import hashlib, json, cv2, numpy as np
x = np.linspace(-40.0, 40.0, 4001)
values = np.concatenate([np.exp(x / 10), np.arctan2(x, 3.0), np.sin(x.astype(np.float32))])
print(json.dumps({"numpy": hashlib.sha256(values.tobytes()).hexdigest(),
                  "opencv": cv2.getCPUFeaturesLine()}))
"""


def _env(extra: dict[str, str]) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in BASELINE_KERNELS_ENV}
    return env | {"MUJOCO_GL": env.get("MUJOCO_GL", "egl")} | extra


def _start(args: list[str], extra: dict[str, str]) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, *args],
        cwd=ROOT,
        env=_env(extra),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _finish(process: subprocess.Popen[str]) -> Any:
    out, err = process.communicate(timeout=280)
    assert process.returncode == 0, err[-3000:]
    return json.loads(out)


@pytest.fixture(scope="module")
def paths() -> dict[str, Any]:
    """Both kernel paths' fingerprints, computed at the same time (one process per core)."""
    running = {
        "default": _start(["-m", "server.eval.fingerprint"], {}),
        "baseline": _start(["-m", "server.eval.fingerprint"], BASELINE_KERNELS_ENV),
    }
    return {name: _finish(process) for name, process in running.items()}


def _differences(a: dict[str, Any], b: dict[str, Any]) -> list[str]:
    keys = sorted(set(a) | set(b))
    return [
        f"{k}:\n    {a.get(k, {}).get('summary')}\n    {b.get(k, {}).get('summary')}"
        for k in keys
        if a.get(k, {}).get("sha256") != b.get(k, {}).get("sha256")
    ]


def test_the_baseline_settings_reach_numpy_and_opencv() -> None:
    """Without this the comparison below could pass by comparing one path with itself."""
    default = _finish(_start(["-c", SENTINEL], {}))
    baseline = _finish(_start(["-c", SENTINEL], BASELINE_KERNELS_ENV))
    assert default["numpy"] != baseline["numpy"]
    assert "AVX2?" in baseline["opencv"] and "AVX2?" not in default["opencv"]


def test_both_kernel_paths_give_the_same_fingerprints(paths: dict[str, Any]) -> None:
    different = _differences(paths["default"]["prints"], paths["baseline"]["prints"])
    assert not different, "default vs baseline kernels:\n" + "\n".join(different)


def test_fingerprints_are_the_stored_ones(paths: dict[str, Any]) -> None:
    different = _differences(STORED["prints"], paths["default"]["prints"])
    assert not different, (
        f"stored (made with {STORED['versions']}) vs this machine "
        f"({paths['default']['versions']}):\n" + "\n".join(different)
    )


def test_generated_fingerprints_are_the_kept_files(paths: dict[str, Any]) -> None:
    for key, value in paths["default"]["prints"].items():
        if key.startswith("generator:"):
            name = value["summary"].split(":")[0]
            kept = hashlib.sha256((KEPT / f"{name}.toml").read_bytes()).hexdigest()
            assert value["sha256"] == kept, f"{name}: regenerate tests/sim/data/generated"
