"""Data files users may replace (skill tables, prompt sets, courses): one way to read them.

Each is a TOML file shipped inside a package and picked by name, or a user's file picked by
path. Errors name the file and, after validation, the field at fault. Arrays and inline tables
may nest at most `MAX_TOML_DEPTH` deep: the text is scanned before it is parsed, because
`tomllib` parses nesting by recursion and a few hundred levels raise RecursionError.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import ValidationError

MAX_TOML_DEPTH = 16
_SPECIAL = re.compile(r"[#\"'\[\]{}=,.\n]")
#: From just after a string's opening quote(s) to just after its closing one(s).
_STRING_END = {
    '"""': re.compile(r'(?:[^\\"]|\\.|"(?!""))*+"""(?:"{0,2})', re.S),
    "'''": re.compile(r"(?:[^']|'(?!''))*+'''(?:'{0,2})"),
    '"': re.compile(r'(?:[^"\\\n]|\\.)*+"'),
    "'": re.compile(r"[^'\n]*+'"),
}


def toml_depth(text: str) -> int:
    """How deep the text nests: arrays and inline tables inside each other (a table header
    counts as one or two), or the parts of a dotted key (`a.b.c`: 3), outside strings and
    comments. An unterminated string ends the scan: the parser rejects it anyway."""
    depth = deepest = dots = most_dots = 0
    at = 0
    while (found := _SPECIAL.search(text, at)) is not None:
        char, at = found.group(), found.end()
        if char == ".":  # a key's dot, or a number's (which is one of one part)
            dots += 1
            most_dots = max(most_dots, dots)
        elif char == "#":
            line_end = text.find("\n", at)
            at = len(text) if line_end < 0 else line_end
        elif char in "\"'":
            quote = char * 3 if text.startswith(char * 3, found.start()) else char
            end = _STRING_END[quote].match(text, found.start() + len(quote))
            if end is None:
                break
            at = end.end()
        else:  # a bracket, "=", "," or a line end: a dotted key ends at each
            dots = 0
            if char in "[{":
                depth += 1
                deepest = max(deepest, depth)
            elif char in "]}":
                depth = max(depth - 1, 0)
    return max(deepest, most_dots + 1)


def parse_toml(text: str, source: str, error: type[Exception]) -> dict[str, Any]:
    """The parsed text; `error` naming `source` when it is not TOML or nests too deeply."""
    depth = toml_depth(text)
    if depth > MAX_TOML_DEPTH:
        raise error(
            f"{source}: arrays, tables and dotted keys nest {depth} deep; "
            f"at most {MAX_TOML_DEPTH} levels are allowed"
        )
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{source}: not valid TOML: {exc}") from exc
    except RecursionError as exc:  # the scan missed nesting (it never should): still refused
        raise error(f"{source}: arrays and tables nest too deeply") from exc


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
    return parse_toml(text, source, error), source


def describe_validation_error(exc: ValidationError, source: str) -> str:
    """`source: field.path: problem; …` — every problem, each with the field it is about."""
    problems = "; ".join(
        f"{'.'.join(str(p) for p in err['loc']) or '(file)'}: {err['msg']}" for err in exc.errors()
    )
    return f"{source}: {problems}"
