"""Every planner method by name: its description, whether it asks a model, and its builder.

The CLI (`vlmpc plan`), the service and the evaluation all build planners through this table,
so a method added here is offered everywhere. A prompt file may define further model methods
of its own; `build_planner` builds those from the file.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

from planner.base import Planner
from planner.clients.base import SamplingParams, VlmClient
from planner.errors import PromptError
from planner.examples import load_examples
from planner.history import HistoryPolicy
from planner.images import ImageSettings
from planner.prompts import DEFAULT_PROMPTS, PromptSet, Task, default_prompts_for, load_prompts
from planner.random_planner import MagnitudePolicy, RandomPlanner, parse_magnitude_policy
from planner.skills import SkillTable
from planner.vlm_planner import VlmPlanner
from vlmpc_types import Magnitude, Skill


@dataclass(frozen=True, slots=True)
class PlannerOptions:
    """What one episode's planner may be built from; each method reads the fields it uses.

    `random_magnitude` may be the text a user typed ("uniform", "small"): only the random
    method parses it, so a bad value fails that method alone."""

    client: VlmClient | None = None
    task: Task = field(default_factory=Task)
    prompts: PromptSet | str | Path = DEFAULT_PROMPTS
    examples: str | Path | None = None
    images: ImageSettings = field(default_factory=ImageSettings)
    history: HistoryPolicy = field(default_factory=HistoryPolicy)
    sampling: SamplingParams | None = None
    seed: int | None = None
    random_magnitude: MagnitudePolicy | str = "uniform"
    max_images: int | None = None
    skills: SkillTable | None = None


PlannerBuilder = Callable[[PlannerOptions], Planner]


@dataclass(frozen=True, slots=True)
class PlannerMethod:
    """One method users select. `uses_examples`: it takes a folder of labelled images."""

    name: str
    description: str
    uses_model: bool
    build: PlannerBuilder
    uses_examples: bool = False


def _prompts_for(options: PlannerOptions) -> PromptSet:
    """The options' prompts; for a table that offers fewer skills than the paper's, the preset
    that offers exactly its skills in place of the default. Prompts that offer the model a
    skill the table lacks (or leave one out) are refused."""
    prompts, table = options.prompts, options.skills
    if table is not None and prompts == DEFAULT_PROMPTS:
        prompts = default_prompts_for(table.offered)
    prompt_set = prompts if isinstance(prompts, PromptSet) else load_prompts(prompts)
    if table is not None and prompt_set.skills != frozenset(table.offered):
        offered = [s.value for s in table.offered]
        raise PromptError(
            f"prompts {prompt_set.name!r} offer the model "
            f"{sorted(s.value for s in prompt_set.skills)}, but skill table {table.name!r} "
            f"offers {offered}"
        )
    return prompt_set


def _model_planner(method: str, options: PlannerOptions) -> Planner:
    prompt_set = _prompts_for(options)
    if method not in prompt_set.methods:
        known = [*prompt_set.methods, *(m for m in METHODS if m not in MODEL_METHODS)]
        raise PromptError(f"unknown method {method!r}; expected one of {known}")
    method_prompts = prompt_set.for_method(method, options.task)
    if method_prompts.uses_examples and options.examples is None:
        raise PromptError(f"method {method!r} needs a folder of labelled example images")
    if options.examples is not None and not method_prompts.uses_examples:
        raise PromptError(f"in-context examples apply to vlm-pc+ic only, not {method!r}")
    if options.client is None:
        raise ValueError(f"method {method!r} asks a model: pass a VLM client")
    loaded = load_examples(options.examples, options.images) if options.examples is not None else []
    return VlmPlanner(
        options.client,
        method_prompts,
        examples=loaded,
        sampling=options.sampling,
        images=options.images,
        history=options.history,
        max_images=options.max_images,
    )


def _random_planner(options: PlannerOptions) -> Planner:
    policy = options.random_magnitude
    if not isinstance(policy, Magnitude):
        policy = parse_magnitude_policy(policy)
    skills = tuple(Skill) if options.skills is None else options.skills.offered
    return RandomPlanner(seed=options.seed, magnitude=policy, skills=skills)


def _offline_planner(options: PlannerOptions, *, use_depth: bool = True) -> Planner:
    from planner.offline import OfflinePlanner, OfflineSettings

    settings = None if use_depth else OfflineSettings(use_depth=False)
    return OfflinePlanner(settings, skills=options.skills)


def _model_method(name: str, description: str, *, uses_examples: bool = False) -> PlannerMethod:
    return PlannerMethod(name, description, True, partial(_model_planner, name), uses_examples)


#: the model methods; each has prompts in the shipped prompt file
MODEL_METHOD_TABLE = (
    _model_method("vlm-pc", "VLM-PC: history + multi-step planning (the paper's method)"),
    _model_method(
        "vlm-pc+ic", "VLM-PC with labelled in-context example images", uses_examples=True
    ),
    _model_method("no-multistep", "ablation: history, no multi-step plan"),
    _model_method("no-history", "ablation: a fresh conversation each step"),
)

#: the offline planner ships in planner/offline/; it is offered when that package is installed
OFFLINE_METHOD_TABLE = (
    PlannerMethod(
        "offline",
        "offline planner: depth/colour heuristics, no model (baseline, not a VLM)",
        False,
        _offline_planner,
    ),
    PlannerMethod(
        "offline-rgb",
        "the offline planner with the depth image withheld (an RGB-only camera)",
        False,
        partial(_offline_planner, use_depth=False),
    ),
)

RANDOM_METHOD = PlannerMethod(
    "random", "uniformly random skill (baseline, no model)", False, _random_planner
)


def _installed() -> tuple[PlannerMethod, ...]:
    offline = importlib.util.find_spec("planner.offline.planner") is not None
    return (
        *(OFFLINE_METHOD_TABLE if offline else ()),
        *MODEL_METHOD_TABLE,
        RANDOM_METHOD,
    )


#: every installed method by name, in the order lists show them
PLANNER_METHODS: dict[str, PlannerMethod] = {m.name: m for m in _installed()}
METHODS = tuple(PLANNER_METHODS)
MODEL_METHODS = tuple(m.name for m in MODEL_METHOD_TABLE)


def build_planner(
    method: str,
    *,
    client: VlmClient | None = None,
    task: Task = Task(),
    prompts: PromptSet | str | Path = DEFAULT_PROMPTS,
    examples: str | Path | None = None,
    images: ImageSettings = ImageSettings(),
    history: HistoryPolicy = HistoryPolicy(),
    sampling: SamplingParams | None = None,
    seed: int | None = None,
    random_magnitude: MagnitudePolicy | str = "uniform",
    max_images: int | None = None,
    skills: SkillTable | None = None,
) -> Planner:
    """A fresh planner for one episode. Model methods need `client`; `vlm-pc+ic` needs
    `examples` (a folder of labelled images, see planner.examples); `sampling` None takes the
    client's default (the paper's for OpenAI-style endpoints); `max_images` caps the images
    of one request (the client's provider limit applies as well); `skills` is the table the
    offline planner commands from (default: the paper's)."""
    options = PlannerOptions(
        client=client,
        task=task,
        prompts=prompts,
        examples=examples,
        images=images,
        history=history,
        sampling=sampling,
        seed=seed,
        random_magnitude=random_magnitude,
        max_images=max_images,
        skills=skills,
    )
    entry = PLANNER_METHODS.get(method)
    if entry is None:
        return _model_planner(method, options)  # a method of a custom prompt file
    return entry.build(options)
