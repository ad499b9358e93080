"""Data files users may replace (skill tables, prompt sets, courses): one way to read them.

Each is a TOML file shipped inside a package and picked by name, or a user's file picked by
path. Errors name the file and, after validation, the field at fault.
"""

from __future__ import annotations

import tomllib
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import ValidationError


def read_toml(
    name_or_path: str | Path,
    *,
    package: str,
    folder: str,
    presets: Sequence[str],
    kind: str,
    error: type[Exception],
) -> tuple[dict[str, Any], str]:
    """The parsed file and how to name it in messages (`kind 'name'` or the path).

    `presets` are the shipped names found as `package/folder/NAME.toml`; anything else is a path.
    """
    if isinstance(name_or_path, str) and name_or_path in presets:
        resource = resources.files(package).joinpath(folder, f"{name_or_path}.toml")
        text, source = resource.read_text(encoding="utf-8"), f"{kind} {name_or_path!r}"
    else:
        path = Path(name_or_path)
        if not path.is_file():
            raise error(f"{kind} {str(path)!r} is neither a preset {list(presets)} nor a file")
        text, source = path.read_text(encoding="utf-8"), str(path)
    try:
        return tomllib.loads(text), source
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{source}: not valid TOML: {exc}") from exc


def describe_validation_error(exc: ValidationError, source: str) -> str:
    """`source: field.path: problem; …` — every problem, each with the field it is about."""
    problems = "; ".join(
        f"{'.'.join(str(p) for p in err['loc']) or '(file)'}: {err['msg']}" for err in exc.errors()
    )
    return f"{source}: {problems}"
