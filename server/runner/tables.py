"""Which skill table an episode runs: the request's, else its backend's, else the default.

A backend whose robot can execute only one table (the Go2's firmware: `go2`) refuses any
other; a table that does not offer every skill can be driven by a model method only where a
prompt preset offers the model exactly its skills (`go2.toml` for `go2`; `vlmpc skills show
NAME` lists what a table lacks).
"""

from __future__ import annotations

from planner.prompts import prompts_for_table
from planner.skills import PRESETS, SkillTable, SkillTableError, load_skill_table
from server.backends.spec import BackendEntry
from server.errors import BadRequestError
from server.planners import MethodEntry


def skill_table_for(
    requested: str | None, backend: BackendEntry, default: str, method: MethodEntry
) -> SkillTable:
    """The validated table; BadRequestError naming the field otherwise."""
    if requested is not None and requested not in PRESETS:
        raise BadRequestError(
            f"unknown skill table {requested!r}; presets {list(PRESETS)}", field="skill_table"
        )
    name = requested or backend.skill_table or default
    if backend.skill_table is not None and name != backend.skill_table:
        raise BadRequestError(
            f"backend {backend.name!r} executes skill table {backend.skill_table!r} only",
            field="skill_table",
        )
    try:
        skills = load_skill_table(name)
    except SkillTableError as exc:
        raise BadRequestError(str(exc), field="skill_table") from exc
    if skills.unavailable and method.uses_model and prompts_for_table(skills.offered) is None:
        lacking = ", ".join(s.value for s in skills.unavailable)
        raise BadRequestError(
            f"method {method.name!r} asks a model, and no prompt preset offers exactly the "
            f"skills of table {skills.name!r} (it has no {lacking}); use a method without a "
            "model (offline-rgb, random)",
            field="method",
        )
    return skills
