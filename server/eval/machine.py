"""The machine a sweep ran on, as far as it can change an episode: CPU, NumPy's SIMD, OpenBLAS.

A seed must mean the same course and the same episode on every machine. When two machines
disagree (`vlmpc eval verify`), these are the first suspects, so results.json records them in
`provenance.machine`:

- the CPU model (`/proc/cpuinfo`'s `model name`, else `platform.processor()`);
- the SIMD targets NumPy dispatches to on this CPU (`__cpu_baseline__`, and which of its
  `__cpu_dispatch__` targets `__cpu_features__` found — what `numpy.show_runtime()` prints);
- OpenBLAS's kernel set: the core type it picked at run time (asked from the loaded library,
  as threadpoolctl does) and the build configuration `numpy.show_config()` reports;
- OpenCV's CPU features (`cv2.getCPUFeaturesLine()`: `*` marks a dispatched one, `?` one
  that is compiled in but not used here);
- the environment variables that change those choices (`NPY_DISABLE_CPU_FEATURES`,
  `NPY_ENABLE_CPU_FEATURES`, `OPENBLAS_CORETYPE`, `OPENCV_CPU_DISABLE` and any other
  `NPY_*`, `OPENBLAS_*`, `OPENCV_CPU_*`), and the renderer's (`MUJOCO_GL`, Mesa's `GALLIUM_*`
  and llvmpipe's `LP_*`);
- the numpy, MuJoCo and OpenCV modules' own versions (the build imported, whichever
  distribution installed it).
"""

from __future__ import annotations

import ctypes
import importlib
import os
import platform
from pathlib import Path
from typing import Any

#: environment variables that change which kernels NumPy, OpenBLAS, OpenCV or the renderer
#: (MuJoCo's GL, Mesa's llvmpipe) use: always recorded, null when unset
ENV_VARS = (
    "NPY_DISABLE_CPU_FEATURES",
    "NPY_ENABLE_CPU_FEATURES",
    "OPENBLAS_CORETYPE",
    "OPENCV_CPU_DISABLE",
    "MUJOCO_GL",
    "GALLIUM_OVERRIDE_CPU_CAPS",
)
#: any other variable set with one of these prefixes is recorded too
ENV_PREFIXES = ("NPY_", "OPENBLAS_", "OPENCV_CPU_", "GALLIUM_", "LP_")
CPUINFO = Path("/proc/cpuinfo")
#: OpenBLAS's core-name getter as the plain, 64-bit-integer and scipy-openblas builds name it
CORENAME_SYMBOLS = tuple(
    f"{prefix}openblas_get_corename{suffix}"
    for prefix in ("", "scipy_")
    for suffix in ("", "64_", "64")
)


def cpu_model(cpuinfo: Path = CPUINFO) -> str | None:
    """The CPU's model name; None when neither /proc/cpuinfo nor the platform names it."""
    try:
        text = cpuinfo.read_text(encoding="utf-8", errors="replace")
    except OSError:
        text = ""
    for line in text.splitlines():
        key, sep, value = line.partition(":")
        if sep and key.strip() == "model name" and value.strip():
            return value.strip()
    return platform.processor() or None


def numpy_simd() -> dict[str, list[str]]:
    """NumPy's baseline SIMD and which dispatch targets it found and uses on this CPU."""
    try:
        umath = importlib.import_module("numpy._core._multiarray_umath")
    except ImportError:  # numpy < 2
        umath = importlib.import_module("numpy.core._multiarray_umath")
    features: dict[str, bool] = dict(getattr(umath, "__cpu_features__", {}))
    dispatch = [str(t) for t in getattr(umath, "__cpu_dispatch__", [])]
    return {
        "baseline": [str(t) for t in getattr(umath, "__cpu_baseline__", [])],
        "found": [t for t in dispatch if features.get(t)],
        "not_found": [t for t in dispatch if not features.get(t)],
    }


def _loaded_openblas() -> list[str]:
    """Paths of the OpenBLAS libraries mapped into this process (Linux; empty elsewhere)."""
    try:
        maps = Path("/proc/self/maps").read_text(encoding="utf-8", errors="replace")
    except OSError:
        return []
    paths = {line.split()[-1] for line in maps.splitlines() if "openblas" in line.lower()}
    return sorted(p for p in paths if p.startswith("/"))


def openblas_corename() -> str | None:
    """The core type OpenBLAS chose at run time (e.g. Haswell, SkylakeX, Zen), if it says."""
    import numpy  # noqa: F401  (loads NumPy's OpenBLAS)

    for path in _loaded_openblas():
        try:
            library = ctypes.CDLL(path)
        except OSError:
            continue
        for symbol in CORENAME_SYMBOLS:
            getter = getattr(library, symbol, None)
            if getter is None:
                continue
            getter.restype = ctypes.c_char_p
            name = getter()
            if isinstance(name, bytes) and name:
                return name.decode("ascii", errors="replace").strip()
    return None


def openblas_build() -> dict[str, str | None]:
    """NumPy's BLAS as its build configuration names it (`numpy.show_config()`)."""
    import numpy

    try:
        config: Any = numpy.show_config(mode="dicts") or {}
    except Exception:  # an old NumPy without mode=, or a config it cannot read
        config = {}
    blas: dict[str, Any] = config.get("Build Dependencies", {}).get("blas", {})
    return {
        "name": blas.get("name"),
        "version": blas.get("version"),
        "config": blas.get("openblas configuration"),
    }


def opencv_cpu() -> str | None:
    """OpenCV's baseline and dispatched CPU features as it prints them, None without cv2."""
    try:
        import cv2
    except ImportError:
        return None
    return str(cv2.getCPUFeaturesLine()).strip() or None


def _module_version(name: str) -> str | None:
    try:
        module = importlib.import_module(name)
    except ImportError:
        return None
    version = getattr(module, "__version__", None)
    return str(version) if version is not None else None


def environment() -> dict[str, str | None]:
    """The variables of ENV_VARS (None when unset) and any other OPENBLAS_* / NPY_* set."""
    found: dict[str, str | None] = {name: os.environ.get(name) for name in ENV_VARS}
    for name in sorted(os.environ):
        if name.startswith(ENV_PREFIXES) and name not in found:
            found[name] = os.environ[name]
    return found


def machine_info() -> dict[str, Any]:
    """What results.json records as `provenance.machine`."""
    return {
        "cpu_count": os.cpu_count(),
        "os": platform.platform(),
        "machine": platform.machine(),
        "cpu_model": cpu_model(),
        "numpy_simd": numpy_simd(),
        "openblas": {"corename": openblas_corename(), **openblas_build()},
        "opencv_cpu": opencv_cpu(),
        "env": environment(),
        "libraries": libraries(),
    }


def libraries() -> dict[str, str | None]:
    """The numpy, MuJoCo and OpenCV builds imported here (what a seed's results depend on)."""
    return {
        "numpy": _module_version("numpy"),
        "mujoco": _module_version("mujoco"),
        "opencv": _module_version("cv2"),
    }


def machine_summary(machine: dict[str, Any]) -> str:
    """One line: CPU, NumPy SIMD targets, OpenBLAS core, library versions ("?" when unknown:
    a file written before these fields were recorded)."""
    simd = machine.get("numpy_simd") or {}
    found = simd.get("found")
    blas = machine.get("openblas") or {}
    libraries = machine.get("libraries") or {}
    env = {k: v for k, v in (machine.get("env") or {}).items() if v}
    parts = [
        f"CPU {machine.get('cpu_model') or '?'} ({machine.get('machine') or '?'}, "
        f"{machine.get('cpu_count') or '?'} cores)",
        "NumPy SIMD " + (",".join(found) if found else "none" if found == [] else "?"),
        f"OpenBLAS {blas.get('corename') or '?'}",
        ", ".join(f"{name} {libraries.get(name) or '?'}" for name in ("numpy", "mujoco", "opencv")),
    ]
    if env:
        parts.append(" ".join(f"{k}={v}" for k, v in env.items()))
    return "; ".join(parts)
