"""What results.json records about the machine (`provenance.machine`): the CPU model, NumPy's
SIMD targets, OpenBLAS's core type, OpenCV's CPU features, the variables that switch them and
the numeric libraries' versions — on the package's small real sweep, and with a SIMD target
switched off by `NPY_DISABLE_CPU_FEATURES` in a fresh interpreter."""

from __future__ import annotations

import importlib
import json
import os
import subprocess
import sys
from pathlib import Path

import cv2
import jsonschema
import numpy as np
import pytest

from server.eval.machine import cpu_model, environment, machine_info, machine_summary
from server.eval.sweep import SweepResult
from server.settings import Settings

ROOT = Path(__file__).resolve().parents[2]
SCHEMA = json.loads((ROOT / "docs/results.schema.json").read_text(encoding="utf-8"))
Sweep = tuple[SweepResult, Settings, str]


def env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if not k.startswith("VLMPC_")}


def test_provenance_records_the_machine(sweep: Sweep) -> None:
    document = json.loads((sweep[0].out / "results.json").read_text(encoding="utf-8"))
    jsonschema.Draft202012Validator(SCHEMA).validate(document)
    machine = document["provenance"]["machine"]
    assert machine["cpu_model"] and machine["cpu_model"] == cpu_model()
    simd = machine["numpy_simd"]
    umath = importlib.import_module("numpy._core._multiarray_umath")
    dispatch, features = umath.__cpu_dispatch__, umath.__cpu_features__
    assert simd["baseline"] == list(umath.__cpu_baseline__)
    assert simd["found"] == [t for t in dispatch if features[t]]
    assert sorted(simd["found"] + simd["not_found"]) == sorted(dispatch)
    assert set(machine["env"]) >= {
        "NPY_DISABLE_CPU_FEATURES", "OPENBLAS_CORETYPE", "OPENCV_CPU_DISABLE", "MUJOCO_GL"
    }  # fmt: skip
    assert machine["opencv_cpu"] == cv2.getCPUFeaturesLine().strip()
    assert machine["env"]["OPENBLAS_CORETYPE"] == os.environ.get("OPENBLAS_CORETYPE")
    blas = machine["openblas"]
    assert set(blas) == {"corename", "name", "version", "config"}
    if "openblas" in str(blas["name"]):
        assert blas["corename"] and blas["version"]
    assert machine["libraries"]["numpy"] == np.__version__
    assert machine["libraries"]["mujoco"] and machine["libraries"]["opencv"]
    settings = document["provenance"]["settings"]
    assert settings["task"] == "the red chew toy" and settings["random_magnitude"] == "uniform"
    assert machine["cpu_model"] in machine_summary(machine)


def test_cpu_model_and_the_numpy_switches(tmp_path: Path) -> None:
    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text("processor\t: 0\nmodel name\t: Test CPU 9000\nflags\t\t: fpu\n")
    assert cpu_model(cpuinfo) == "Test CPU 9000"
    found = machine_info()["numpy_simd"]["found"]
    if not found:
        pytest.skip("NumPy dispatches to no target above its baseline on this CPU")
    switched_off = found[-1]
    probe = (
        "import json; from server.eval.machine import machine_info; m = machine_info(); "
        "print(json.dumps([m['numpy_simd'], m['env']]))"
    )
    run = subprocess.run(
        [sys.executable, "-c", probe],
        capture_output=True,
        text=True,
        timeout=60,
        env={**env(), "NPY_DISABLE_CPU_FEATURES": switched_off, "LP_NUM_THREADS": "1"},
        cwd=ROOT,
    )
    assert run.returncode == 0, run.stderr
    simd, variables = json.loads(run.stdout)
    assert switched_off not in simd["found"] and switched_off in simd["not_found"]
    assert variables["NPY_DISABLE_CPU_FEATURES"] == switched_off
    assert variables["LP_NUM_THREADS"] == "1"  # llvmpipe's LP_* are kept too
    assert environment()["NPY_DISABLE_CPU_FEATURES"] == os.environ.get("NPY_DISABLE_CPU_FEATURES")
