"""What hangs off each step besides its own events: hooks called once the planner has
decided and once the step is recorded (as dm_control's `Environment.step` calls its task's
hooks). The ledger of totals is the step's own; these only watch.
"""

from __future__ import annotations

from server.metrics import Metrics
from server.runner.caps import CapMeter
from server.runner.draft import StepDraft


class StepListener:
    """A step's hooks; each does nothing unless overridden."""

    def decided(self, draft: StepDraft) -> None:
        """The planner has answered: `draft.decision` and `draft.cost` are set."""

    def recorded(self, draft: StepDraft) -> None:
        """The step's row is committed."""


class CapsListener(StepListener):
    """Counts each decision's usage against the episode's token and cost caps."""

    def __init__(self, caps: CapMeter) -> None:
        self.caps = caps

    def decided(self, draft: StepDraft) -> None:
        assert draft.cost is not None
        self.caps.add(draft.cost.usage)


class MetricsListener(StepListener):
    """The Prometheus decision latency, tokens and steps, labelled by robot and planner method."""

    def __init__(self, metrics: Metrics, robot: str, method: str) -> None:
        self.metrics = metrics
        self.robot = robot
        self.method = method

    def decided(self, draft: StepDraft) -> None:
        assert draft.cost is not None
        usage = draft.cost.usage
        self.metrics.model_latency.labels(self.robot, self.method).observe(draft.cost.seconds)
        self.metrics.tokens.labels("prompt").inc(usage.prompt_tokens)
        self.metrics.tokens.labels("completion").inc(usage.completion_tokens)

    def recorded(self, draft: StepDraft) -> None:
        kind = "motion" if draft.result is not None else "no_motion"
        self.metrics.steps.labels(self.robot, self.method, kind).inc()
