"""The installed packages are the versions `constraints.txt` pins.

A seed names a course and an episode only with the same MuJoCo, NumPy and OpenCV (MuJoCo 4.2.0
gave other generated courses than 4.1.0). An old venv or a hand-made one with other versions
fails here first, naming the packages, instead of somewhere deep in the sim tests.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from packaging.requirements import Requirement

CONSTRAINTS = Path(__file__).parents[2] / "constraints.txt"


def pins() -> dict[str, str]:
    found = {}
    for line in CONSTRAINTS.read_text(encoding="utf-8").splitlines():
        line = line.split("#")[0].strip()
        if line:
            requirement = Requirement(line)
            (spec,) = requirement.specifier
            assert spec.operator == "==", f"{line}: pin an exact version"
            found[requirement.name] = spec.version
    return found


def test_every_pin_is_exact_and_the_numeric_packages_are_pinned() -> None:
    assert {"mujoco", "mujoco-core", "numpy", "opencv-python-headless"} <= set(pins())


def test_installed_versions_are_the_pinned_ones() -> None:
    wrong = []
    for name, pinned in pins().items():
        try:
            installed = version(name)
        except PackageNotFoundError:
            continue  # an extra this venv does not install
        if installed != pinned:
            wrong.append(f"{name} {installed} (pinned {pinned})")
    assert not wrong, "run `make test` (it reinstalls from constraints.txt): " + ", ".join(wrong)
