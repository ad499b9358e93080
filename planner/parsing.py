"""Reading a decision from the end of a model reply.

The prompts ask for replies that end in `yes/no SKILL MAGNITUDE` (two words, SKILL MAGNITUDE,
for No History). Models decorate those words: markdown (`**Crawl**`, `### yes Crawl Small`,
backticks), punctuation, quotes, odd case, labels ("Action: Crawl, Magnitude: Small"), trailing
newlines or tags. The parser reads words from the end of the reply, skipping a small set of
label words, and fails with `ReplyParseError` when the last words are not a skill and a
magnitude. It never raises anything else, whatever the input.

It also pulls out the numbered multi-step plan (`1. **Crawl (Small)**: …`) for display.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from planner.errors import ReplyParseError
from vlmpc_types import Magnitude, Skill

#: label words models put around the final words; skipped when reading from the end
LABEL_WORDS = frozenset(
    {
        "action",
        "actions",
        "answer",
        "command",
        "decision",
        "final",
        "magnitude",
        "next",
        "output",
        "progress",
        "response",
        "skill",
        "turn",
    }
)
_SKILLS = {s.value.lower(): s for s in Skill} | {"backwards": Skill.BACKWARD}
_MAGNITUDES = {m.value.lower(): m for m in Magnitude}
_PROGRESS = {"yes": True, "no": False}
_WORD = re.compile(r"[A-Za-z]+")
_DECORATION = " \t\r\n*#`_~>-:|\"'“”‘’([{<"
_PLAN_ITEM = re.compile(r"^\s*(?:[-*+]\s*)?(?:\*\*)?(\d{1,2})[.)]\s+(.+)$")
_PLAN_HEAD_END = re.compile(r":|\s[-–—]\s|—")
_MAX_WORDS_TAIL = 12  # label words skipped at most, so a long trailing sentence still fails


@dataclass(frozen=True, slots=True)
class ParsedReply:
    skill: Skill
    magnitude: Magnitude
    #: the yes/no word; None when the method does not ask for it or the reply left it out
    progress: bool | None
    #: the reply without its final decision words
    reasoning: str
    plan: list[tuple[Skill, Magnitude]] = field(default_factory=list)


def parse_reply(
    reply: str | None, words: int = 3, offered: frozenset[Skill] | None = None
) -> ParsedReply:
    """Read `[yes/no] SKILL MAGNITUDE` from the end of `reply`.

    `words` is 3 when the prompt asked for the progress word, 2 when it did not (No History).
    A missing progress word with a valid skill and magnitude is accepted (progress None): the
    motion decision is what matters and it is unambiguous. `offered`: the actions the prompts
    offered (None: all); a reply ending in another is in the wrong format too.
    """
    if words not in (2, 3):
        raise ValueError("words must be 2 or 3")
    if reply is None or not reply.strip():
        raise ReplyParseError("empty reply", reply)
    tokens = list(_WORD.finditer(reply))
    found: list[re.Match[str]] = []  # magnitude, skill, then progress: read backwards
    for token in reversed(tokens[-_MAX_WORDS_TAIL:]):
        word = token.group().lower()
        if word in LABEL_WORDS:
            continue
        wanted = (_MAGNITUDES, _SKILLS, _PROGRESS)[len(found)]
        if word not in wanted:
            break
        found.append(token)
        if len(found) == words:
            break
    if len(found) < 2:
        ending = " ".join(t.group() for t in tokens[-words:]) or reply.strip()[-40:]
        expected = "yes/no SKILL MAGNITUDE" if words == 3 else "SKILL MAGNITUDE"
        raise ReplyParseError(
            f"reply does not end in {expected} (skills {[s.value for s in Skill]}, magnitudes "
            f"{[m.value for m in Magnitude]}); it ends in {ending!r}",
            reply,
        )
    magnitude = _MAGNITUDES[found[0].group().lower()]
    skill = _SKILLS[found[1].group().lower()]
    if offered is not None and skill not in offered:
        names = [s.value for s in Skill if s in offered]
        raise ReplyParseError(
            f"reply ends in {skill.value}, which this robot cannot do; the actions are {names}",
            reply,
        )
    progress = _PROGRESS[found[2].group().lower()] if len(found) == 3 else None
    reasoning = _strip_labels(reply[: found[-1].start()])
    plan = extract_plan(reply)
    return ParsedReply(
        skill=skill,
        magnitude=magnitude,
        progress=progress,
        reasoning=reasoning,
        plan=plan if offered is None else [step for step in plan if step[0] in offered],
    )


def _strip_labels(text: str) -> str:
    """Drop decoration and label words ("**Next Action:**") left before the final words."""
    while True:
        text = text.rstrip(_DECORATION)
        last = re.search(r"[A-Za-z]+\Z", text[-64:])
        if last is None or last.group().lower() not in LABEL_WORDS:
            return text.strip()
        text = text[: len(text) - len(last.group())]


def extract_plan(reply: str | None) -> list[tuple[Skill, Magnitude]]:
    """The last numbered list in `reply` whose items start with a skill and a magnitude.

    Items look like `1. **Crawl (Small)**: why …`, `2) Walk Medium - why …` or
    `3. Turn Left (Small)`. A list restarts at item 1; the reply's last complete list wins (the
    revised plan comes after any earlier one).
    """
    if not reply:
        return []
    plans: list[list[tuple[Skill, Magnitude]]] = []
    current: list[tuple[Skill, Magnitude]] = []
    for line in reply.splitlines():
        match = _PLAN_ITEM.match(line)
        if match is None:
            continue
        number, body = int(match.group(1)), match.group(2)
        item = _plan_item(body)
        if number == 1 or not current:
            if current:
                plans.append(current)
            current = []
        if item is not None:
            current.append(item)
    if current:
        plans.append(current)
    return plans[-1] if plans else []


def _plan_item(body: str) -> tuple[Skill, Magnitude] | None:
    head = _PLAN_HEAD_END.split(body, maxsplit=1)[0]
    words = [w.lower() for w in _WORD.findall(head) if w.lower() not in LABEL_WORDS][:4]
    if not words or words[0] not in _SKILLS:
        return None
    magnitude = next((_MAGNITUDES[w] for w in words[1:] if w in _MAGNITUDES), None)
    return (_SKILLS[words[0]], magnitude) if magnitude else None
