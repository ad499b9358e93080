"""The paper's own results (Table 1 and the in-context table), to print beside ours.

Five real trials per method and course, a 100 s cap on executed skill time, a failure counted
as 100 s. Keys are our course and method names.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class PaperCell:
    avg_s: float
    median_s: float
    success_pct: float


PAPER_TRIALS = 5
PAPER_BUDGET_S = 100.0

#: course -> method -> the paper's figures
TABLE_1: dict[str, dict[str, PaperCell]] = {
    "indoor-1": {
        "random": PaperCell(100, 100, 0),
        "no-history": PaperCell(100, 100, 0),
        "no-multistep": PaperCell(57.2, 34, 60),
        "vlm-pc": PaperCell(66.7, 46.7, 60),
    },
    "indoor-2": {
        "random": PaperCell(93.9, 100, 20),
        "no-history": PaperCell(87.9, 100, 20),
        "no-multistep": PaperCell(82.9, 100, 40),
        "vlm-pc": PaperCell(37.1, 35.3, 80),
        "vlm-pc+ic": PaperCell(13.5, 13.7, 100),
    },
    "outdoor-1": {
        "random": PaperCell(84.2, 100, 20),
        "no-history": PaperCell(82, 100, 20),
        "no-multistep": PaperCell(81.5, 100, 20),
        "vlm-pc": PaperCell(49.4, 17, 60),
        "vlm-pc+ic": PaperCell(10.0, 10.0, 100),
    },
    "outdoor-2": {
        "random": PaperCell(92, 100, 20),
        "no-history": PaperCell(100, 100, 0),
        "no-multistep": PaperCell(100, 100, 0),
        "vlm-pc": PaperCell(68.8, 65.5, 60),
    },
    "outdoor-3": {
        "random": PaperCell(100, 100, 0),
        "no-history": PaperCell(49.6, 17.1, 60),
        "no-multistep": PaperCell(57.4, 42, 60),
        "vlm-pc": PaperCell(61.7, 50.5, 60),
    },
}
PAPER_COURSES = tuple(TABLE_1)


def paper_cell(course: str | None, method: str) -> PaperCell | None:
    """The paper's figures for one course and method, None where the paper has none."""
    return TABLE_1.get(course or "", {}).get(method)


def paper_average(method: str, courses: list[str] | None = None) -> PaperCell | None:
    """The paper's figures averaged over `courses` (default its five), when it ran them all."""
    chosen = [c for c in (courses or PAPER_COURSES) if c in TABLE_1]
    cells = [TABLE_1[c][method] for c in chosen if method in TABLE_1[c]]
    if not chosen or len(cells) != len(chosen):
        return None
    n = len(cells)
    return PaperCell(
        round(sum(c.avg_s for c in cells) / n, 1),
        round(sum(c.median_s for c in cells) / n, 1),
        round(sum(c.success_pct for c in cells) / n, 1),
    )
