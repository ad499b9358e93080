from __future__ import annotations

from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.errors import ReplyParseError
from planner.parsing import extract_plan, parse_reply
from vlmpc_types import Magnitude, Skill

C, S, M, L = Skill.CRAWL, Magnitude.SMALL, Magnitude.MEDIUM, Magnitude.LARGE


def test_the_nine_replies_of_the_paper_log(outdoor2: dict[str, Any]) -> None:
    for reply, (progress, skill, magnitude) in zip(
        outdoor2["replies"], outdoor2["decisions"], strict=True
    ):
        parsed = parse_reply(reply)
        assert (parsed.progress, parsed.skill.value, parsed.magnitude.value) == (
            progress == "yes",
            skill,
            magnitude,
        )
        assert parsed.plan and parsed.plan[0] == (parsed.skill, parsed.magnitude)
        assert parsed.reasoning.endswith("plan.")  # "Let's proceed with the first step …"
    first = parse_reply(outdoor2["replies"][0])
    assert [(s.value, m.value) for s, m in first.plan] == [
        ("Crawl", "Small"),
        ("Walk", "Medium"),
        ("Left", "Small"),
        ("Walk", "Medium"),
        ("Right", "Small"),
    ]


@pytest.mark.parametrize(
    ("reply", "expected"),
    [
        ("yes Crawl Small", (True, C, S)),
        ("Reasoning.\n\nno Backward Large\n", (False, Skill.BACKWARD, L)),
        ("**yes Crawl Small**", (True, C, S)),
        ("**yes** **Crawl** **Small**", (True, C, S)),
        ("### yes Crawl Small", (True, C, S)),
        ("`yes` `Crawl` `Small`", (True, C, S)),
        ("```\nyes Crawl Small\n```", (True, C, S)),
        ('"yes Crawl Small"', (True, C, S)),
        ("“yes Crawl Small.”", (True, C, S)),
        ("'yes', 'Crawl', 'Small'.", (True, C, S)),
        ("YES CRAWL SMALL", (True, C, S)),
        ("yEs cRaWl sMaLl", (True, C, S)),
        ("  yes   Crawl \t Small  \n\n\n", (True, C, S)),
        ("yes\nCrawl\nSmall", (True, C, S)),
        ("yes, Crawl, Small.", (True, C, S)),
        ("yes - Crawl - Small!", (True, C, S)),
        ("yes Crawl (Small)", (True, C, S)),
        ("yes: Crawl: Small;", (True, C, S)),
        ("**Progress:** yes **Action:** Crawl **Magnitude:** Small", (True, C, S)),
        ("Next action: no Turn Left Medium", (False, Skill.LEFT, M)),
        ("Final answer: yes Walk Large", (True, Skill.WALK, L)),
        ("yes Crawl Small\n</answer>", (True, C, S)),
        ("> yes Climb Medium", (True, Skill.CLIMB, M)),
        ("- yes Right Small", (True, Skill.RIGHT, S)),
        ("no Backwards Small", (False, Skill.BACKWARD, S)),
        ("No progress. Crawl Small", (False, C, S)),
        ("Crawl Small", (None, C, S)),  # progress word missing: motion still clear
        ("I think Walk Small would be wrong; yes Crawl Medium", (True, C, M)),
    ],
)
def test_reply_shapes(reply: str, expected: tuple[bool | None, Skill, Magnitude]) -> None:
    parsed = parse_reply(reply)
    assert (parsed.progress, parsed.skill, parsed.magnitude) == expected


@pytest.mark.parametrize(
    "reply",
    [
        None,
        "",
        "   \n\t ",
        "I am not sure what to do.",
        "yes Crawl",  # no magnitude
        "yes Small Crawl",  # reversed
        "yes Jump Small",  # not a skill
        "yes Crawl Tiny",  # not a magnitude
        "yes/no Walk/Crawl/Left/Right/Backward/Climb Small/Medium/Large",  # parroted format
        "yes Crawl Small. Let me know if you want another plan.",  # words after the decision
        "**",
        "12345 !!!",
    ],
)
def test_unparseable_replies_raise_a_clear_error(reply: str | None) -> None:
    with pytest.raises(ReplyParseError) as info:
        parse_reply(reply)
    assert "empty reply" in str(info.value) or "does not end in" in str(info.value)
    assert info.value.reply == reply


def test_two_word_replies_for_no_history() -> None:
    assert parse_reply("Crawl Small", words=2).progress is None
    parsed = parse_reply("The path is clear.\n\n**Walk Medium**", words=2)
    assert (parsed.skill, parsed.magnitude, parsed.progress) == (Skill.WALK, M, None)
    assert parsed.reasoning == "The path is clear."
    assert parse_reply("yes Crawl Small", words=2).progress is None
    with pytest.raises(ReplyParseError, match="SKILL MAGNITUDE"):
        parse_reply("Walk", words=2)


def test_reasoning_drops_the_final_words_and_their_labels() -> None:
    reply = "The bench is low.\n\n**Next Action:**\n\n**yes Crawl Small**\n"
    assert parse_reply(reply).reasoning == "The bench is low."


@pytest.mark.parametrize(
    ("reply", "plan"),
    [
        ("1. **Crawl (Small)**: under it.\n2. **Walk (Medium)**: on.", [(C, S), (Skill.WALK, M)]),
        ("1) Crawl Small - under\n2) Left Large - around", [(C, S), (Skill.LEFT, L)]),
        ("1. Turn Left (Small)\n2. Walk Medium", [(Skill.LEFT, S), (Skill.WALK, M)]),
        ("- 1. **Climb** (Medium): over", [(Skill.CLIMB, M)]),
        (
            "1. Crawl (Small)\n2. Walk (Medium)\n\nRevised:\n1. Backward (Small)",
            [(Skill.BACKWARD, S)],
        ),
        ("1. The bench might be too low (Small gap)\n2. Crawl", []),
        ("no numbered plan here", []),
        ("", []),
    ],
)
def test_plan_extraction(reply: str, plan: list[tuple[Skill, Magnitude]]) -> None:
    assert extract_plan(reply) == plan


# --- properties ------------------------------------------------------------------------------

_wrap = st.sampled_from(["{}", "**{}**", "`{}`", '"{}"', "'{}'", "*{}*", "({})", "{}.", "{},"])
_case = st.sampled_from([str.lower, str.upper, str.title, lambda w: w])
_sep = st.sampled_from([" ", "  ", "\n", " \n ", ", ", " - ", "\t"])
_tail = st.sampled_from(["", "\n", "\n\n", ".", "**", "  \n", "!\n", "`", "\r\n"])
_reasoning = st.text(max_size=300)


@settings(max_examples=300, deadline=None)
@given(
    reasoning=_reasoning,
    progress=st.booleans(),
    skill=st.sampled_from(list(Skill)),
    magnitude=st.sampled_from(list(Magnitude)),
    wraps=st.lists(_wrap, min_size=3, max_size=3),
    cases=st.lists(_case, min_size=3, max_size=3),
    seps=st.lists(_sep, min_size=2, max_size=2),
    tail=_tail,
)
def test_decorated_endings_parse_whatever_precedes_them(
    reasoning: str,
    progress: bool,
    skill: Skill,
    magnitude: Magnitude,
    wraps: list[str],
    cases: list[Any],
    seps: list[str],
    tail: str,
) -> None:
    words = ["yes" if progress else "no", skill.value, magnitude.value]
    styled = [w.format(c(word)) for w, c, word in zip(wraps, cases, words, strict=True)]
    reply = f"{reasoning}\n\n{styled[0]}{seps[0]}{styled[1]}{seps[1]}{styled[2]}{tail}"
    parsed = parse_reply(reply)
    assert (parsed.progress, parsed.skill, parsed.magnitude) == (progress, skill, magnitude)


@settings(max_examples=500, deadline=None)
@given(st.one_of(st.none(), st.text(max_size=400), st.binary(max_size=200).map(repr)))
def test_no_input_crashes_the_parser(reply: str | None) -> None:
    try:
        parsed = parse_reply(reply)
    except ReplyParseError:
        return
    assert isinstance(parsed.skill, Skill) and isinstance(parsed.magnitude, Magnitude)


@settings(max_examples=200, deadline=None)
@given(
    steps=st.lists(
        st.tuples(st.sampled_from(list(Skill)), st.sampled_from(list(Magnitude))),
        min_size=1,
        max_size=6,
    ),
    style=st.sampled_from(["{n}. **{s} ({m})**: why", "{n}) {s} {m} - why", "{n}. {s} ({m})"]),
)
def test_numbered_plans_round_trip(steps: list[tuple[Skill, Magnitude]], style: str) -> None:
    lines = [style.format(n=i + 1, s=s.value, m=m.value) for i, (s, m) in enumerate(steps)]
    reply = "Analysis: stuck.\n\n" + "\n".join(lines) + "\n\nyes " + steps[0][0].value + " Small"
    assert extract_plan(reply) == steps
