"""Labelled in-context example images for VLM-PC + IC.

A folder of images whose file names are their labels: one or two skills joined by `_`
(`Backward.jpg`, `Crawl_Left.jpg`), optionally after a number that orders them
(`1_Backward.jpg`, `2_Climb.png`). The authors used four real photos: a blocked view → Backward;
a low cushion with the toy beyond → Climb; under a bench → Crawl or Left; facing a wall → Right
or Backward. Other files (a README, hidden files) are ignored; a bad label is an error that
names the file.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from planner.errors import PromptError
from planner.images import ImageSettings, encode_rgb, read_rgb
from planner.messages import ImagePart
from vlmpc_types import Skill

IMAGE_SUFFIXES = frozenset({".jpg", ".jpeg", ".png", ".webp", ".bmp"})
MAX_EXAMPLES = 16  # every example is re-sent with every request of the episode


@dataclass(frozen=True, slots=True)
class InContextExample:
    skills: tuple[Skill, ...]
    image: ImagePart
    source: str

    @property
    def label(self) -> str:
        """As the prompt says it: "Crawl" or "Crawl or Left"."""
        return " or ".join(s.value for s in self.skills)


def parse_label(stem: str) -> tuple[Skill, ...]:
    """`Crawl_Left` -> (Crawl, Left); a leading ordering number is skipped; PromptError else."""
    tokens = [t for t in stem.split("_") if t]
    if tokens and tokens[0].isdigit():
        tokens = tokens[1:]
    choices = [s.value for s in Skill]
    if not 1 <= len(tokens) <= 2:
        raise PromptError(
            f"label {stem!r} must name one or two skills joined by '_' (e.g. Crawl_Left), "
            f"from {choices}"
        )
    skills = []
    for token in tokens:
        try:
            skills.append(Skill.parse(token))
        except ValueError:
            raise PromptError(
                f"label {stem!r}: {token!r} is not a skill; expected one of {choices}"
            ) from None
    if len(skills) == 2 and skills[0] == skills[1]:
        raise PromptError(f"label {stem!r} names {skills[0].value} twice")
    return tuple(skills)


def load_examples(
    folder: str | Path, settings: ImageSettings = ImageSettings()
) -> list[InContextExample]:
    """Read, label and encode every example image in `folder`, in file-name order."""
    root = Path(folder)
    if not root.is_dir():
        raise PromptError(f"in-context example folder {str(root)!r} is not a folder")
    files = sorted(
        p
        for p in root.iterdir()
        if p.is_file() and not p.name.startswith(".") and p.suffix.lower() in IMAGE_SUFFIXES
    )
    if not files:
        raise PromptError(
            f"in-context example folder {str(root)!r} holds no images "
            f"({', '.join(sorted(IMAGE_SUFFIXES))})"
        )
    if len(files) > MAX_EXAMPLES:
        raise PromptError(f"{str(root)!r} holds {len(files)} examples; at most {MAX_EXAMPLES}")
    examples = []
    for path in files:
        try:
            skills = parse_label(path.stem)
        except PromptError as exc:
            raise PromptError(f"{path}: {exc}") from None
        image = encode_rgb(read_rgb(path), settings, pinned=True)
        examples.append(InContextExample(skills=skills, image=image, source=str(path)))
    return examples
