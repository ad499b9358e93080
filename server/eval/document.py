"""The versioned `results.json`: provenance, courses, cells and every trial; and re-rendering.

`SCHEMA_VERSION` names the document's shape; `docs/results.schema.json` is its JSON Schema
(the tests validate every document a sweep writes against it). A document holds:

- `provenance`: vlmpc's version and git revision, Python and the key packages' versions, the
  machine (`server.eval.machine`: CPU model and count, OS, NumPy's SIMD targets, OpenBLAS's
  core type, the environment variables that change them), and the settings that matter for
  the figures — skill table, task, history policies, budget, the prompt set's hash, the
  runner's step cap and caps, and the statistics' parameters (`vlmpc eval verify` re-runs the
  trials under the recorded ones).
- `courses`: each course's file hash (sha256 of its TOML), origin and witness when it has one.
- `cells` and `averages` (`server.eval.cells.Row.to_dict`), `cost`, and every trial.

Cells are derived from the trials, so `vlmpc eval report DIR` (`rerender`) rebuilds the
Markdown, CSV and plots from the trials and keeps the provenance and courses it recorded.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import json
import platform
import subprocess
from importlib import resources
from pathlib import Path
from typing import Any

from planner.pricing import Price, PriceTable
from server.eval import stats
from server.eval.cost import record_usd
from server.eval.machine import machine_info
from server.eval.plan import SweepSpec, Trial
from server.eval.report import write_report
from server.eval.results import StepPoint, TrialRecord
from server.settings import Settings

SCHEMA_VERSION = 1
RESULTS_FILE = "results.json"
#: packages whose version can change a figure (simulation, rendering, model SDKs, numbers)
KEY_PACKAGES = (
    "numpy",
    "mujoco",
    "opencv-python-headless",
    "matplotlib",
    "openai",
    "anthropic",
    "sqlalchemy",
    "pydantic",
)
REPO = Path(__file__).resolve().parents[2]


class DocumentError(ValueError):
    """A results file that cannot be read back (missing, not JSON, another schema version)."""


def sha256_text(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _version(package: str) -> str | None:
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return None


@functools.cache
def git_revision() -> str | None:
    """The checkout's commit (with `-dirty` when it has changes), None outside a git checkout.
    Read once per process: the code it runs does not change, and a sweep's manifest records
    and its report then name the same revision (two `git` calls less per sweep)."""
    try:
        head = subprocess.run(
            ["git", "-C", str(REPO), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(REPO), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return f"{head}-dirty" if dirty else head


def data_file_hash(package: str, folder: str, name: str) -> str | None:
    """sha256 of a shipped data file by preset name, or of a user's file by path."""
    resource = resources.files(package).joinpath(folder, f"{name}.toml")
    if resource.is_file():
        return sha256_text(resource.read_text(encoding="utf-8"))
    path = Path(name)
    return sha256_text(path.read_text(encoding="utf-8")) if path.is_file() else None


def course_info(name: str, settings: Settings) -> dict[str, Any]:
    """A course's file hash, origin and witness (when it has one), as the sweep offered it."""
    from server.courses import CourseCatalog

    entry = CourseCatalog.from_settings(settings).get(name)
    info = entry.info()
    if isinstance(entry.source, Path):
        digest: str | None = sha256_text(entry.source.read_text(encoding="utf-8"))
    else:
        digest = data_file_hash("robot_driver.sim", "courses", entry.source)
    return {
        "name": name,
        "sha256": digest,
        "source": info["source"],
        "origin": info["origin"],
        "witness": info["witness"],
    }


def witness_seconds(courses: list[dict[str, Any]]) -> dict[str, float]:
    """Course -> its witness's skill seconds, for the courses that have a witness."""
    found = {}
    for course in courses:
        witness = course.get("witness") or {}
        seconds = witness.get("skill_seconds")
        if seconds:
            found[course["name"]] = float(seconds)
    return found


def provenance(
    settings: Settings, spec: SweepSpec, prices: PriceTable | None = None
) -> dict[str, Any]:
    """What produced the figures: code, interpreter, packages, machine and settings (with the
    prices of the sweep's models, so a re-rendered report costs them the same)."""
    from planner.prompts import default_prompts_for
    from planner.skills import load_skill_table
    from server.backends import default_backends

    # The table the trials ran: the backend's own where it runs one only (the Go2's), and
    # the prompts a model was given for it.
    backend_table = default_backends().get(spec.backend).skill_table
    skill_table = backend_table or settings.defaults.skill_table
    prompts = default_prompts_for(load_skill_table(skill_table).offered)
    runner = settings.runner
    return {
        "vlmpc_version": _version("vlmpc"),
        "git_revision": git_revision(),
        "python": platform.python_version(),
        "packages": {name: _version(name) for name in KEY_PACKAGES},
        "machine": machine_info(),
        "settings": {
            "skill_table": skill_table,
            "skill_table_sha256": data_file_hash("planner", "data/skills", skill_table),
            "history_policies": list(spec.histories),
            "budget_s": spec.budget_s,
            "prompts": prompts,
            "prompts_sha256": data_file_hash("planner", "data/prompts", prompts),
            "task": settings.defaults.task,
            "random_magnitude": settings.models.random_magnitude,
            "max_steps": runner.max_steps,
            "max_consecutive_failures": runner.max_consecutive_failures,
            "caps": {
                "max_tokens": runner.max_tokens,
                "max_cost_usd": runner.max_cost_usd,
                "max_images_per_request": runner.max_images_per_request,
            },
            "price_table": str(settings.models.price_table or "shipped"),
            "prices": {
                model: (None if price is None else price.model_dump())
                for model in spec.models
                for price in [prices.lookup(model) if prices is not None else None]
            },
        },
        "statistics": {
            "success_interval": "wilson",
            "median_interval": "percentile bootstrap",
            "bootstrap_resamples": stats.RESAMPLES,
            "bootstrap_seed": stats.SEED,
            "confidence": 0.95,
        },
    }


def document_extra(
    provenance_data: dict[str, Any], courses: list[dict[str, Any]]
) -> dict[str, Any]:
    return {"schema_version": SCHEMA_VERSION, "provenance": provenance_data, "courses": courses}


# ------------------------------------------------------------------------------ reading back
def load(folder: Path) -> dict[str, Any]:
    """The results document in `folder` (a sweep's out folder) or the file `folder` names."""
    path = folder if folder.is_file() else folder / RESULTS_FILE
    if not path.is_file():
        raise DocumentError(f"{folder}: no {RESULTS_FILE}")
    try:
        document: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise DocumentError(f"{path}: not valid JSON: {exc}") from exc
    if not isinstance(document, dict):
        raise DocumentError(f"{path}: not a results document (a JSON object)")
    version = document.get("schema_version")
    if version != SCHEMA_VERSION:
        raise DocumentError(
            f"{path}: schema_version {version!r}; this vlmpc reads version {SCHEMA_VERSION}"
        )
    return document


def spec_of(document: dict[str, Any]) -> SweepSpec:
    data = document["spec"]
    return SweepSpec(
        courses=tuple(data["courses"]),
        methods=tuple(data["methods"]),
        models=tuple(data.get("models", ())),
        histories=tuple(data.get("histories", ("full",))),
        trials=int(data["trials"]),
        budget_s=float(data["budget_s"]),
        seed=int(data["seed"]),
        repeats=int(data.get("repeats", 1)),
        backend=data.get("backend", "sim"),
        suite=data.get("suite"),
        robots=tuple(data.get("robots", ())),
    )


def record_of(data: dict[str, Any]) -> TrialRecord:
    """A trial of the document as the record reports and plots are made from."""
    path = [
        StepPoint(
            p["index"],
            p["skill"],
            p["magnitude"],
            p["progress"],
            p["pose_before"],
            p["pose_after"],
            p["error"],
        )
        for p in data.get("path", [])
    ]
    return TrialRecord(
        trial=Trial.from_dict(data),
        episode_id=data["episode_id"],
        state=data["state"],
        success=bool(data["success"]),
        skill_seconds=float(data["skill_seconds"]),
        wall_seconds=float(data["wall_seconds"]),
        model_seconds=float(data["model_seconds"]),
        steps=int(data["steps"]),
        end_reason=data.get("end_reason"),
        robot=data.get("robot") or data.get("backend", "sim"),
        usage=dict(data.get("usage", {})),
        decide_seconds=list(data.get("decide_seconds", [])),
        call_latencies=list(data.get("call_latencies", [])),
        path=path,
    )


def rerender(folder: Path, *, plots: bool = True, settings: Settings | None = None) -> Path:
    """Write results.md, results.csv (and the plots) again from the folder's results.json;
    the plots read the courses from the course folders `settings` name. `folder` may also
    name the results.json itself; the files are written beside it."""
    document = load(folder)
    if folder.is_file():
        folder = folder.parent
    spec = spec_of(document)
    records = [record_of(t) for t in document["trials"]]
    courses = document.get("courses", [])
    provenance_data = document.get("provenance", {})
    recorded = provenance_data.get("settings", {}).get("prices", {})
    table = PriceTable({m: Price(**p) for m, p in recorded.items() if p is not None})

    def cost(model: str | None, prompt: int, completion: int, cached: int) -> float | None:
        if model is None:
            return 0.0
        price = table.prices.get(model)  # keyed by the sweep's model specs
        return None if price is None else price.cost(prompt, completion, cached)

    write_report(
        spec,
        records,
        folder,
        witnesses=witness_seconds(courses),
        prices=record_usd(cost),
        extra=document_extra(provenance_data, courses),
    )
    if plots:
        from server.errors import ServiceError
        from server.eval.plots import write_plots

        try:
            write_plots(spec, records, folder / "plots", settings)
        except ServiceError as exc:  # a course the settings do not offer
            raise DocumentError(
                f"plots: {exc.reason} (give --data-dir with the sweep's course folder, "
                "or --no-plots)"
            ) from exc
    return folder / "results.md"
