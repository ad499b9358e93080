"""Property tests over the course schema: whatever a caller writes into a course file, loading it
either gives a course that places, maps (as strict JSON) and builds in MuJoCo, or raises
CourseError naming a field. Nothing else escapes. (The upload path: tests/server.)

Examples are few and derandomized (a fixed set per test function), so CI runs the same cases
in a few seconds; the strategies mix sane values (so many examples load and get built) with
NaN, infinities, 1e308, negatives, wrong kinds and deep nesting.
"""

from __future__ import annotations

from typing import Any

import tomli_w
from hypothesis import given, settings
from hypothesis import strategies as st

from robot_driver.sim.course import CourseError, parse_course
from tests.sim.course_strategies import PROFILE, courses, loads_and_builds, obstacles_of_every_kind


@PROFILE
@given(courses(), st.integers(0, 2**31 - 1))
def test_any_course_loads_and_builds_or_names_a_field(data: dict[str, Any], seed: int) -> None:
    try:
        spec = parse_course(tomli_w.dumps(data))
    except CourseError as exc:
        assert str(exc).startswith("course: ") and exc.field is not None, str(exc)
        return
    loads_and_builds(spec, seed)
    loads_and_builds(spec, seed + 1)


@settings(PROFILE, max_examples=300)  # one obstacle each: fast
@given(obstacles_of_every_kind())
def test_every_kind_builds_whatever_its_rules_let_through(data: dict[str, Any]) -> None:
    """The per-kind rules are what keeps the builders from asking MuJoCo for negative sizes."""
    try:
        spec = parse_course(tomli_w.dumps(data))
    except CourseError as exc:
        assert exc.field is not None and exc.field.startswith("obstacles.0."), str(exc)
        return
    loads_and_builds(spec, 0)


@PROFILE
@given(
    st.one_of(
        st.integers(1, 3000).map(lambda d: "x = " + "[" * d + "1" + "]" * d),
        st.integers(1, 3000).map(lambda d: "x = " + "{ a = " * d + "1" + " }" * d),
        st.integers(1, 3000).map(lambda d: "[" + ".".join(["t"] * d) + "]\nv = 1"),
        st.text(alphabet="[]{}=\"'#.,\n abc1", max_size=400),
        st.text(max_size=200),
    )
)
def test_any_text_is_a_course_or_a_course_error(body: str) -> None:
    text = 'name = "deep"\nsetting = "indoor"\n' + body + "\n[goal]\nx = 1.0\ny = 0.0\n"
    try:
        parse_course(text)
    except CourseError:
        return
