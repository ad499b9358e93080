"""Course files at the limits docs/courses.md allows, for the tests and benchmarks that check
the service copes with them: 200 obstacles, 3000 MuJoCo geoms, a 50 m x 50 m map."""

from __future__ import annotations

HEADER = """name = "{name}"
title = "{title}"
setting = "outdoor"
bounds = [-1.0, 49.0, -25.0, 25.0]
[goal]
x = 48.0
y = 0.0
"""


def _grid(kind_lines: str, count: int) -> str:
    out = []
    for i in range(count):
        x, y = 1.0 + (i % 20) * 2.4, -22.0 + (i // 20) * 4.5
        out.append(f"[[obstacles]]\n{kind_lines}\nx = {x:.2f}\ny = {y:.2f}\n")
    return "".join(out)


def largest_course(name: str = "largest", shift: float = 0.0) -> str:
    """200 bushes of 15 geoms each: the most geoms and obstacles a course may have (`shift`
    moves the toy by that many metres, making a different course of the same size)."""
    bush = 'kind = "bush"\nsize = [0.45, 0.45, 0.6]\nblobs = 12'
    text = HEADER.format(name=name, title="At the limits") + _grid(bush, 200)
    return text.replace("x = 48.0\n", f"x = {48.0 - shift:.2f}\n", 1)


def many_logs(name: str = "many-logs", count: int = 200) -> str:
    """`count` logs across the widest map (cheap to build, many to place and draw)."""
    log = 'kind = "log"\nsize = [0.2, 3.0, 0.2]'
    return HEADER.format(name=name, title=f"{count} logs") + _grid(log, count)
