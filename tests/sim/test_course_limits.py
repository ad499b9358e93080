"""Course files whose numbers, kinds and fields do not mean what they say are refused on load,
naming the field and the rule; each case here loaded (or crashed the loader) before the limits.

Ranges and rules: `robot_driver/sim/course_limits.py`, `obstacle_rules.py`, docs/courses.md.
"""

from __future__ import annotations

import glob
from pathlib import Path

import mujoco
import numpy as np
import pytest

from robot_driver.sim import course_limits as lim
from robot_driver.sim.course import CourseError, load_course_file, parse_course, place_seeded
from robot_driver.sim.obstacles import KINDS, add_obstacle, parts
from robot_driver.sim.placed import PlacedObstacle
from vlmpc_types.datafiles import MAX_TOML_DEPTH, toml_depth

ROOT = Path(__file__).parents[2]
HEAD = """name = "limits"
setting = "outdoor"
[goal]
x = 3.0
y = 0.0
"""
LOG = """[[obstacles]]
kind = "log"
x = 1.5
y = 0.0
size = [0.1, 2.0, 0.1]
"""


def _refused(text: str, field: str | None, rule: str) -> CourseError:
    """The course is refused; the error's first field is `field` and it states `rule`."""
    with pytest.raises(CourseError, match=rule) as info:
        parse_course(text)
    assert info.value.field == field, str(info.value)
    if field is not None:
        assert f"{field}: " in str(info.value), "the message names the field"
    return info.value


def _obstacle(kind: str, size: str, extra: str = "") -> str:
    return f'[[obstacles]]\nkind = "{kind}"\nx = 1.5\ny = 0.0\nsize = [{size}]\n{extra}\n'


def test_every_shipped_and_kept_course_fits_the_limits_comfortably() -> None:
    files = [
        *glob.glob(str(ROOT / "robot_driver/sim/courses/*.toml")),
        *glob.glob(str(ROOT / "tests/sim/data/generated/*.toml")),
        *glob.glob(str(ROOT / "tests/offline/courses/*.toml")),
        str(ROOT / "tests/sim/data/every-kind.toml"),
    ]
    assert len(files) >= 60
    for path in files:
        spec = load_course_file(path)
        assert len(spec.obstacles) <= lim.MAX_OBSTACLES / 5, path
        geoms = sum(parts(ob.kind, ob.size, ob) for ob in spec.obstacles)
        assert geoms <= lim.MAX_PARTS / 5, (path, geoms)
        assert toml_depth(Path(path).read_text(encoding="utf-8")) <= 2


@pytest.mark.parametrize(
    ("change", "field", "rule"),
    [
        (("size = [0.1, 2.0, 0.1]", "size = [inf, 2.0, inf]"), "obstacles.0.size.0", "finite"),
        (("size = [0.1, 2.0, 0.1]", "size = [0.1, nan, 0.1]"), "obstacles.0.size.1", "finite"),
        (("size = [0.1, 2.0, 0.1]", "size = [0.1, 1e308, 0.1]"), "obstacles.0.size.1", "20"),
        (("size = [0.1, 2.0, 0.1]", "size = [0.1, 1e-9, 0.1]"), "obstacles.0.size.1", "0.01"),
        (("x = 1.5", "x = nan"), "obstacles.0.x", "finite"),
        (("x = 1.5", "x = -1e308"), "obstacles.0.x", "greater than or equal to -50"),
        (("x = 1.5", "x = 1.5\nz = 40.0"), "obstacles.0.z", "less than or equal to 3"),
        (("x = 1.5", "x = 1.5\nyaw_deg = inf"), "obstacles.0.yaw_deg", "finite"),
        (("x = 1.5", "x = 1.5\nyaw_deg = 7200"), "obstacles.0.yaw_deg", "360"),
        (("x = 1.5", "x = 1.5\ncolour = [0.5, nan, 0.5]"), "obstacles.0.colour.1", "finite"),
        (("x = 1.5", "x = 1.5\nrandom = { x = inf }"), "obstacles.0.random.x", "finite"),
        (("x = 1.5", "x = 1.5\nrandom = { y = 1e9 }"), "obstacles.0.random.y", "5"),
        (("x = 3.0", "x = inf"), "goal.x", "finite"),
    ],
)
def test_numbers_are_finite_and_in_range(change: tuple[str, str], field: str, rule: str) -> None:
    _refused((HEAD + LOG).replace(*change), field, rule)


@pytest.mark.parametrize(
    ("extra", "field", "rule"),
    [
        ("bounds = [6.0, -1.0, -3.0, 3.0]", "bounds.1", "xmax -1 must be at least 1 m above"),
        ("bounds = [-1.0, 6.0, 3.0, 3.0]", "bounds.3", "ymax 3 must be at least 1 m above"),
        ("bounds = [-1.0, 6.0, -inf, 3.0]", "bounds.2", "finite"),
        ("bounds = [-50.0, 50.0, -1.0, 1.0]", "bounds", "at most 10 times"),
        ("bounds = [-1.0, 2.0, -3.0, 3.0]", "goal", r"\(3, 0\) lies outside the bounds"),
        ("success_radius = inf", "success_radius", "finite"),
        ("success_radius = 0.0", "success_radius", "0.1"),
        ("success_radius = 40.0", "success_radius", "2"),
        ("budget_s = nan", "budget_s", "finite"),
        ("budget_s = 1e9", "budget_s", "3600"),
        ("[start]\nx = 2.0\nrandom = { colour = 0.1 }", "start.random.colour", "not drawn"),
        ("[start]\nyaw_deg = -inf", "start.yaw_deg", "finite"),
        ("[witness]\nskills = ['Walk Small']\nskill_seconds = inf", "witness.skill_seconds", "fin"),
        (
            "[witness]\nskills = ['Walk Small']\nskill_seconds = 1\nlayout_seed = -1",
            "witness.layout_seed",
            "greater than or equal to 0",
        ),
    ],
)
def test_course_wide_fields_are_checked(extra: str, field: str, rule: str) -> None:
    if extra.startswith("["):  # a table of its own, after [goal]
        text = HEAD + extra + "\n"
    else:
        text = HEAD.replace('setting = "outdoor"\n', f'setting = "outdoor"\n{extra}\n')
    _refused(text, field, rule)


def test_the_toy_heading_is_not_drawn_so_asking_for_it_is_an_error() -> None:
    text = HEAD.replace("[goal]\n", "[goal]\nrandom = { x = 0.1, yaw_deg = 10.0 }\n")
    _refused(text, "goal.random.yaw_deg", "yaw_deg is not drawn for the toy; its random takes x, y")


def test_deep_nesting_is_a_load_error_not_a_recursion_error(tmp_path: Path) -> None:
    deep = HEAD + "[origin]\nchallenges = " + "[" * 500 + "]" * 500 + "\n"
    error = _refused(deep, None, "nest 500 deep")
    assert f"at most {MAX_TOML_DEPTH}" in str(error)
    path = tmp_path / "deep.toml"
    path.write_text(deep, encoding="utf-8")
    with pytest.raises(CourseError, match=str(path)):
        load_course_file(path)
    tables = HEAD + "x = " + "{ a = " * 300 + "1" + " }" * 300 + "\n"
    _refused(tables, None, "nest 300 deep")
    dotted = HEAD + "[" + ".".join(["a"] * 2000) + "]\nb = 1\n"
    _refused(dotted, None, "nest 2000 deep")


def test_brackets_in_strings_and_comments_do_not_count() -> None:
    quoted = '"[[[[[[[[[[[[[[[[[[[[{{{{{{{{{{.......................'
    lines = f'title = \'{quoted}\' # {quoted}\ndescription = """\n{quoted}\n"""\n'
    text = HEAD.replace('setting = "outdoor"\n', f'setting = "outdoor"\n{lines}')
    assert toml_depth(text) == 2, "x = 3.0: a float counts as a key of two parts"
    spec = parse_course(text)
    assert spec.title == quoted and quoted in spec.description


def test_too_many_obstacles() -> None:
    walls = "".join(_obstacle("wall", "0.1, 1.0, 1.0") for _ in range(lim.MAX_OBSTACLES + 1))
    _refused(HEAD + walls, "obstacles", f"at most {lim.MAX_OBSTACLES} items")


@pytest.mark.parametrize(
    ("obstacle", "field", "rule"),
    [
        (_obstacle("bamboo", "20.0, 20.0, 2.0", "spacing = 0.08"), "obstacles", "geoms"),
        (_obstacle("bush", "20.0, 20.0, 1.0") * 2, "obstacles", "8106 MuJoCo geoms"),
        (_obstacle("bamboo", "0.8, 2.0, 2.4", "spacing = 0.0001"), "obstacles.0.spacing", "0.08"),
    ],
)
def test_courses_too_big_to_build_are_refused(obstacle: str, field: str, rule: str) -> None:
    """Without the limit these asked MuJoCo for 125,000 stems (or 320 million)."""
    wide = HEAD.replace('"outdoor"', '"outdoor"\nbounds = [-20, 20, -20, 20]')
    _refused(wide + obstacle, field, rule)


#: (kind, size, kind fields, the field named, the rule's words, whether MuJoCo would fail)
KIND_RULES = [
    (
        "log",
        "0.3, 4.0, 0.1",
        "",
        "size.2",
        "a log is round.*must equal it \\(0.3\\), not 0.1",
        False,
    ),
    ("stool", "0.4, 0.3, 0.5", "", "size.1", "a stool is round.*must equal it \\(0.4\\)", False),
    ("stool", "0.4, 0.4, 0.04", "", "size.2", "taller than its 0.05 m seat", True),
    ("cushion", "0.1, 1.6, 0.3", "", "size.2", "must be below its depth", True),
    ("cushion", "0.5, 0.05, 0.02", "", "size.1", "seam", True),
    ("couch", "0.15, 2.0, 0.85", "", "size.0", "deeper than its 0.2 m back", True),
    ("couch", "0.9, 0.3, 0.85", "", "size.1", "wider than its two 0.14 m arms", True),
    ("couch", "0.9, 2.0, 0.85", "gap = 0.9", "gap", "gap 0.9 must be below the height", True),
    ("couch", "0.9, 2.0, 0.85", "gap = 0.4", "gap", "the default seat_height 0.45 must be", True),
    ("couch", "0.9, 2.0, 0.85", "seat_height = 0.3", "seat_height", "above the default gap", True),
    ("couch", "0.9, 2.0, 0.45", "", "size.2", "above the default seat_height 0.45", True),
    ("bench", "0.05, 1.6, 0.8", "", "size.0", "three seat slats", True),
    ("bench", "0.45, 1.6, 0.8", "gap = 0.78", "gap", "by more than the 0.04 m seat", False),
    ("bench", "0.45, 1.6, 0.26", "", "size.2", "the default gap 0.24 must be below", False),
    ("plank", "0.015, 2.0, 0.1", "", "size.0", "grain lines", True),
    ("hill", "0.5, 4.0, 0.3", "", "size.0", "the default top_length 0.6 .*below the length", False),
    ("hill", "2.4, 4.0, 0.3", "top_length = 2.4", "top_length", "must be below the length", False),
    ("hill", "2.4, 4.0, 0.08", "", "size.2", "taller than its 0.1 m crust", True),
    ("hill", "2.4, 0.015, 0.3", "", "size.1", "width must be over 0.02", True),
    ("log", "0.1, 2.0, 0.1", "gap = 0.05", "gap", "does not apply to kind 'log'", False),
    ("wall", "0.1, 2.0, 1.0", "blobs = 3", "blobs", "it takes no fields of its own", False),
    ("bush", "0.8, 2.0, 1.0", "spacing = 0.2", "spacing", "it takes blobs", False),
]


@pytest.mark.parametrize(("kind", "size", "extra", "field", "rule", "crashes"), KIND_RULES)
def test_each_kind_says_which_fields_it_reads_and_what_they_need(
    kind: str, size: str, extra: str, field: str, rule: str, crashes: bool
) -> None:
    _refused(HEAD + _obstacle(kind, size, extra), f"obstacles.0.{field}", rule)
    if crashes:  # what the builder made of it before: a model MuJoCo refuses to compile
        values = tuple(float(v) for v in size.split(","))
        params = {k.strip(): float(v) for k, v in [extra.split("=")]} if extra else {}
        placed = PlacedObstacle(0, kind, kind, 0, 0, 0, 0, values, (0.5, 0.5, 0.5), params)
        spec = mujoco.MjSpec()
        add_obstacle(spec, placed, np.random.default_rng(0))
        with pytest.raises(ValueError, match="must be positive"):
            spec.compile()


def test_the_geom_count_is_what_the_builders_add() -> None:
    course = place_seeded(load_course_file(ROOT / "tests/sim/data/every-kind.toml"), 0)
    spec = load_course_file(ROOT / "tests/sim/data/every-kind.toml")
    for ob, placed in zip(spec.obstacles, course.obstacles, strict=True):
        model_spec = mujoco.MjSpec()
        add_obstacle(model_spec, placed, np.random.default_rng(0))
        built = model_spec.compile().ngeom
        counted = parts(ob.kind, ob.size, ob)
        if ob.kind == "bamboo":  # leaves on about half the stems: the count is the most
            assert counted // 2 < built <= counted
        else:
            assert built == counted, ob.kind
    assert set(KINDS) == {ob.kind for ob in spec.obstacles}
