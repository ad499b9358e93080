"""What a sweep runs: courses × arms (method, model, history) × trials, and its manifest.

A trial is named by a key that holds everything that makes it the same trial (course, method,
model, history, trial number, seed, budget), so a sweep written into the same out folder again
(resumed after Ctrl-C, or extended with more trials or methods) runs only the keys it has not
finished. The manifest is `trials.jsonl` in the out folder: one line per started and per
finished trial, appended and flushed as they happen, so a crash loses nothing it wrote.

Seeds: trial i of every arm on a course uses `seed + i`, so methods and models are compared on
the same course layouts, as the paper compares them on the same real courses. With `repeats`
K > 1 each layout is run K times; repeat r > 0 gives the planner its own seed
(`seed + i + REPEAT_SEED_STRIDE * r`) on the same layout, so pass^k can be read off.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

MANIFEST = "trials.jsonl"
SPEC_FILE = "sweep.json"
#: episode states after which a trial counts as done (stopped / interrupted are run again)
DONE_STATES = frozenset({"succeeded", "timed_out", "failed"})
#: a finished record's revision when none was written (older records, no git checkout)
UNKNOWN_REVISION = "unknown"
#: repeat r of a layout seeded s gives the planner seed s + REPEAT_SEED_STRIDE * r
REPEAT_SEED_STRIDE = 100_000


class SweepError(ValueError):
    """A sweep that cannot run as asked (unknown course or method, a VLM method without model)."""


@dataclass(frozen=True, slots=True)
class Arm:
    """One thing being compared: a method, with its model and history policy when it asks one."""

    method: str
    model: str | None = None
    history: str | None = None

    @property
    def label(self) -> str:
        """`vlm-pc`, `vlm-pc [gpt-4o]`, `vlm-pc [gpt-4o, last-5]` (model named without URL)."""
        extras = [short_model(self.model)] if self.model else []
        if self.history and self.history != "full":
            extras.append(self.history)
        return f"{self.method} [{', '.join(extras)}]" if extras else self.method


def short_model(spec: str | None) -> str:
    """`openai-compat:qwen@http://…` -> `qwen`; `openai:gpt-4o` -> `gpt-4o`."""
    if not spec:
        return ""
    return spec.partition(":")[2].split("@http", 1)[0] or spec


@dataclass(frozen=True, slots=True)
class Trial:
    course: str
    arm: Arm
    index: int
    seed: int
    budget_s: float
    repeat: int = 0
    #: sim, or emulator (the real driver, UDP and camera path against a course emulator)
    backend: str = "sim"

    @property
    def key(self) -> str:
        a = self.arm
        # repeat 0 keeps the key it had before repeats existed: old out folders still resume
        again = f"|r{self.repeat}" if self.repeat else ""
        key = (
            f"{self.course}|{a.method}|{a.model or '-'}|{a.history or '-'}|"
            f"{self.index}|{self.seed}|{self.budget_s:g}{again}"
        )
        return key if self.backend == "sim" else f"{key}|{self.backend}"

    @property
    def planner_seed(self) -> int:
        """The planner's seed: the layout's seed on repeat 0, another one on each repeat."""
        return self.seed + REPEAT_SEED_STRIDE * self.repeat

    @property
    def layout(self) -> tuple[str, int]:
        """What pairs trials across arms and sweeps: the course and its layout seed."""
        return (self.course, self.seed)

    def to_dict(self) -> dict[str, Any]:
        return {
            "key": self.key,
            "course": self.course,
            **asdict(self.arm),
            "index": self.index,
            "seed": self.seed,
            "repeat": self.repeat,
            "planner_seed": self.planner_seed,
            "budget_s": self.budget_s,
            "backend": self.backend,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Trial:
        arm = Arm(data["method"], data.get("model"), data.get("history"))
        return cls(
            data["course"],
            arm,
            int(data["index"]),
            int(data["seed"]),
            data["budget_s"],
            int(data.get("repeat", 0)),
            data.get("backend", "sim"),
        )


@dataclass(frozen=True, slots=True)
class SweepSpec:
    courses: tuple[str, ...]
    methods: tuple[str, ...]
    models: tuple[str, ...] = ()
    histories: tuple[str, ...] = ("full",)
    trials: int = 5
    budget_s: float = 100.0
    seed: int = 0
    repeats: int = 1
    backend: str = "sim"
    #: what the courses are when a suite named them (e.g. generator version and seeds)
    suite: dict[str, Any] | None = None
    #: named robots (the robots file's) the trials are spread over, one trial per robot at a
    #: time; () runs on workers of `backend`. Which robot runs a trial is not in its key.
    robots: tuple[str, ...] = ()

    def arms(self, model_methods: set[str]) -> list[Arm]:
        """Every arm: a method that asks a model once per model and history policy."""
        arms: list[Arm] = []
        for method in self.methods:
            if method not in model_methods:
                arms.append(Arm(method))
                continue
            if not self.models:
                raise SweepError(f"method {method!r} asks a model: give --models")
            arms += [Arm(method, m, h) for m in self.models for h in self.histories]
        return arms

    def plan(self, model_methods: set[str]) -> list[Trial]:
        """All trials, interleaved so an interrupted sweep has a little of everything."""
        arms = self.arms(model_methods)
        return [
            Trial(course, arm, i, self.seed + i, self.budget_s, r, self.backend)
            for r in range(self.repeats)
            for i in range(self.trials)
            for course in self.courses
            for arm in arms
        ]

    def to_dict(self) -> dict[str, Any]:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


@dataclass(slots=True)
class TrialOutcome:
    """What a worker reports for one trial (the database holds the full record)."""

    key: str
    episode_id: str | None
    state: str
    success: bool = False
    skill_seconds: float = 0.0
    wall_seconds: float = 0.0
    steps: int = 0
    reason: str | None = None
    worker: str = ""
    #: the robot it ran on (a named robot's name, else the backend's)
    robot: str = ""

    @property
    def done(self) -> bool:
        return self.episode_id is not None and self.state in DONE_STATES


@dataclass(slots=True)
class Manifest:
    """The out folder's record of which episodes are this sweep's trials."""

    folder: Path
    finished: dict[str, dict[str, Any]] = field(default_factory=dict)
    started: dict[str, str] = field(default_factory=dict)
    #: the code's revision, written into each finished record: a folder resumed after a code
    #: change keeps trials of the old code, and says so (`revisions`)
    revision: str | None = None

    @classmethod
    def open(cls, folder: Path) -> Manifest:
        folder.mkdir(parents=True, exist_ok=True)
        manifest = cls(folder)
        path = folder / MANIFEST
        if path.is_file():
            for line in path.read_text(encoding="utf-8").splitlines():
                try:
                    record = json.loads(line)
                except json.JSONDecodeError:
                    continue  # a line cut short by a crash
                if record.get("event") == "finished" and record.get("state") in DONE_STATES:
                    manifest.finished[record["key"]] = record
                elif record.get("event") == "started" and record.get("episode_id"):
                    manifest.started[record["key"]] = record["episode_id"]
        return manifest

    def write_spec(self, spec: SweepSpec, trials: list[Trial]) -> None:
        data = {"spec": spec.to_dict(), "trials": [t.to_dict() for t in trials]}
        target = self.folder / SPEC_FILE
        partial = target.with_suffix(".part")
        partial.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
        os.replace(partial, target)

    def _append(self, record: dict[str, Any]) -> None:
        with (self.folder / MANIFEST).open("a", encoding="utf-8") as out:
            out.write(json.dumps(record) + "\n")
            out.flush()
            os.fsync(out.fileno())

    def record_started(self, trial: Trial, episode_id: str) -> None:
        self.started[trial.key] = episode_id
        self._append({"event": "started", "key": trial.key, "episode_id": episode_id})

    def record_finished(self, trial: Trial, outcome: TrialOutcome) -> None:
        record = {
            "event": "finished",
            **trial.to_dict(),
            **asdict(outcome),
            "revision": self.revision,
        }
        if outcome.done:
            self.finished[trial.key] = record
        self._append(record)

    def episode_ids(self, trials: list[Trial]) -> dict[str, str]:
        """Trial key -> episode id for the finished trials among `trials`."""
        return {t.key: self.finished[t.key]["episode_id"] for t in trials if t.key in self.finished}

    def revisions(self, keys: set[str], *, others_only: bool = False) -> dict[str, int]:
        """How many of the finished trials `keys` each code revision ran ("unknown": a record
        from before revisions were written, or outside a git checkout); with `others_only`,
        only revisions other than this code's."""
        counts: dict[str, int] = {}
        for key in sorted(keys):
            revision = self.finished[key].get("revision") or UNKNOWN_REVISION
            counts[revision] = counts.get(revision, 0) + 1
        if others_only:
            counts.pop(self.revision or UNKNOWN_REVISION, None)
        return counts

    def unfinished_started(self) -> dict[str, str]:
        """Started trials with no finished record: episodes an interruption may have left open."""
        return {k: e for k, e in self.started.items() if k not in self.finished}
