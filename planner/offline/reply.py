"""The offline planner's answer, written in the VLM-PC reply form.

A VLM-PC reply has an analysis of what the last skill achieved and what the image shows, a
numbered multi-step plan (with, in the first reply, reasons it might fail), and ends in the three
words `yes/no SKILL MAGNITUDE`. Writing the same form means the parser, the recorder and the
dashboard treat this baseline exactly like a model, and a reader can audit each measurement.
"""

from __future__ import annotations

from planner.offline.choice import Choice, deg, describe_path
from planner.offline.memory import Memory
from planner.offline.perception import Scene
from planner.offline.progress import StepOutcome


def _analysis(outcome: StepOutcome, scene: Scene, memory: Memory) -> str:
    sentences = [outcome.describe()]
    if scene.obscured:
        sentences.append("Most of the depth image is closer than 0.12 m: the camera is obscured.")
    elif scene.has_depth:
        ahead = describe_path(scene.ahead)
        if scene.from_colour:
            sentences.append(
                "There is no depth image; the floor and what stands on it are judged from their "
                "colour, heights from a flat floor (an overhang is not seen). Straight ahead: "
                f"{ahead}."
            )
        else:
            sentences.append(f"Depth straight ahead: {ahead}.")
        free = [p for p in scene.paths if p.kind.value == "free" and p.distance >= 1.0]
        if free:
            degrees = ", ".join(f"{deg(p.heading)}" for p in free)
            sentences.append(f"Free headings (deg, positive left): {degrees}.")
        else:
            sentences.append("No heading in view is free for a metre.")
    else:
        sentences.append("There is no depth image, so obstacles are judged by progress alone.")
    if scene.goal is not None:
        far = f", about {scene.goal.distance:.1f} m away" if scene.goal.distance else ""
        sentences.append(
            f"The red chew toy is visible at {deg(scene.goal.bearing)} deg{far} "
            f"({scene.goal.pixels} red pixels)."
        )
    else:
        sentences.append("The red chew toy is not in view.")
    sentences.append(f"The robot faces {deg(memory.heading)} deg from its starting direction.")
    if memory.failures:
        recent = memory.failures[-3:]
        tried = ", ".join(f"{f.skill.value} (step {f.step})" for f in recent)
        sentences.append(f"Recent actions without progress: {tried}.")
    if memory.plan and len(memory.plan) > 1:
        following = memory.plan[1]
        step = f"{following.skill.value} {following.magnitude.value}"
        sentences.append(f"The previous plan's next step was {step}.")
    return " ".join(sentences)


def compose(choice: Choice, outcome: StepOutcome, scene: Scene, memory: Memory) -> str:
    """The whole reply text; its last three words are `yes/no Skill Magnitude`."""
    first = outcome.skill is None
    progress = "no" if outcome.progress is False else "yes"
    plan_lines = [
        f"{i}. **{step.skill.value} ({step.magnitude.value})**: {step.why}."
        for i, step in enumerate(choice.plan, start=1)
    ]
    parts = [
        "## Analysis:",
        "",
        _analysis(outcome, scene, memory),
        "",
        "## Multi-Step Plan:" if first else "## Revised Multi-Step Plan:",
        "",
        *plan_lines,
    ]
    if choice.risks:
        parts += ["", "**Reasons the Plan Might Fail:**", ""]
        parts += [f"- {risk[0].upper()}{risk[1:]}." for risk in choice.risks]
    reason = choice.reason[0].upper() + choice.reason[1:]
    parts += [
        "",
        "## Next Action:",
        "",
        f"{reason}.",
        "",
        f"{progress} {choice.skill.value} {choice.magnitude.value}",
    ]
    return "\n".join(parts)
