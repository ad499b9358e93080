"""The model-based planners: VLM-PC and its ablations, one class driven by a method's prompts.

Per step: encode the frame, build the user turn (Initial Prompt first, then the Successive
Prompt, the full instruction again every `reminder_every` responses), apply the history policy,
call the model, parse the reply's last words. A reply that does not parse gets one corrective
re-ask; a second failure is a no-motion decision whose `error` says why, and that step stays
out of the history (so the model never sees a turn it did not answer).
"""

from __future__ import annotations

import asyncio
import logging
import re
from collections.abc import Sequence
from dataclasses import replace

from planner.base import CallRecord, Decision, Planner, Usage
from planner.clients.base import Completion, SamplingParams, VlmClient
from planner.errors import ReplyParseError
from planner.examples import InContextExample
from planner.history import HistoryPolicy, apply_policy
from planner.images import ImageSettings, encode_rgb
from planner.messages import ImagePart, Message, Part, TextPart
from planner.parsing import ParsedReply, extract_plan, parse_reply
from planner.prompts import MethodPrompts
from vlmpc_types import ExecutionResult, Observation

log = logging.getLogger(__name__)


class VlmPlanner(Planner):
    uses_model = True

    def __init__(
        self,
        client: VlmClient,
        prompts: MethodPrompts,
        *,
        examples: Sequence[InContextExample] = (),
        sampling: SamplingParams | None = None,
        images: ImageSettings = ImageSettings(),
        history: HistoryPolicy = HistoryPolicy(),
        max_images: int | None = None,
    ) -> None:
        if prompts.uses_examples and not examples:
            raise ValueError(f"method {prompts.method!r} needs in-context examples")
        self.method = prompts.method
        self.client = client
        self.prompts = prompts
        self.examples = list(examples)
        self.sampling = sampling or client.default_sampling
        self.images = images
        self.history_policy = history
        #: images per request: the episode's cap and the provider's limit, the lower one
        limits = [n for n in (max_images, client.max_images_per_request) if n is not None]
        self.max_images = min(limits) if limits else None
        self._history: list[Message] = []
        self._responses = 0
        #: what the next turn must say about the last skill before the image (the goal cut it)
        self._note: str | None = None

    @property
    def history(self) -> list[Message]:
        """The conversation so far (answered turns only); empty for No History."""
        return list(self._history)

    def reset(self) -> None:
        self._history.clear()
        self._responses = 0
        self._note = None

    def observe_result(self, result: ExecutionResult) -> None:
        """A skill the goal detector cut short (and the episode went on: the operator said
        not reached) is told in the next turn, so the history is what the robot did."""
        if result.info.get("goal_seen"):
            applied = result.applied
            skill = f"{applied.skill.value} {applied.magnitude.value}"
            self._note = self.prompts.goal_cut_short_text(skill, result.seconds, applied.duration)

    async def decide(self, observation: Observation) -> Decision:
        image = await asyncio.to_thread(
            encode_rgb, observation.rgb, self.images, step=observation.step
        )
        user = self._user_turn(image)
        conversation = [*self._history, user]
        decision = Decision(skill=None, magnitude=None)
        first = await self._call(conversation, decision, "query")
        words = self.prompts.words
        try:
            parsed = parse_reply(first.text, words, self.prompts.skills)
            exchange = [user, Message.assistant(first.text)]
        except ReplyParseError as first_error:
            log.warning("%s: unparseable reply, re-asking once: %s", self.method, first_error)
            corrective = self.prompts.corrective
            if first.text.strip():
                retry = [*conversation, Message.assistant(first.text), Message.user(corrective)]
                kept = retry[len(self._history) :]
            else:
                # No empty assistant turn (Anthropic rejects one): repeat the turn, asking again.
                retry = [*self._history, user.with_parts((*user.parts, TextPart(corrective)))]
                kept = [user]
            second = await self._call(retry, decision, "reask")
            try:
                parsed = parse_reply(second.text, words, self.prompts.skills)
            except ReplyParseError as second_error:
                decision.error = (
                    f"parse failure after one re-ask: first reply: {first_error}; "
                    f"second reply: {second_error}"
                )
                decision.reasoning = (second.text or first.text).strip()
                decision.plan = extract_plan(second.text) or extract_plan(first.text)
                log.warning("%s: no-motion step: %s", self.method, decision.error)
                return decision
            exchange = [*kept, Message.assistant(second.text)]
            if not parsed.reasoning and first.text.strip():
                parsed = _with_reasoning(parsed, first.text)
        if self.prompts.history:
            self._history.extend(_summarised(exchange, parsed, observation.step))
            self._responses += 1
        decision.skill, decision.magnitude = parsed.skill, parsed.magnitude
        decision.progress = parsed.progress
        decision.reasoning = parsed.reasoning
        decision.plan = parsed.plan
        return decision

    def _user_turn(self, image: ImagePart) -> Message:
        p = self.prompts
        note, self._note = self._note, None
        if not p.history or self._responses == 0:
            turn = self._initial_turn(image)
        elif p.reminder and p.reminder_every and self._responses % p.reminder_every == 0:
            turn = Message.user(p.reminder, image)
        else:
            assert p.successive is not None
            turn = Message.user(p.successive, image)
        return turn if note is None else turn.with_parts((TextPart(note), *turn.parts))

    def _initial_turn(self, image: ImagePart) -> Message:
        p = self.prompts
        if not p.uses_examples:
            return Message.user(p.initial, image)
        parts: list[Part] = [TextPart(p.initial_head), TextPart(p.examples_intro)]
        for example in self.examples:
            parts += [TextPart(p.example_text(example.label)), example.image]
        if p.initial_tail:
            parts.append(TextPart(p.initial_tail))
        parts.append(image)
        return Message.user(*parts)

    async def _call(self, conversation: list[Message], decision: Decision, kind: str) -> Completion:
        messages, stats = apply_policy(
            conversation,
            self.history_policy,
            self.client.estimate_image_tokens,
            self.prompts.image_omitted,
            self.max_images,
        )
        completion = await self.client.complete(messages, self.sampling)
        usage = Usage()
        usage.add(completion.usage)
        usage.images_sent = stats.images
        usage.estimated_image_tokens = stats.estimated_image_tokens
        decision.usage.add(usage)
        decision.latency_s += completion.latency_s
        decision.raw.append(completion.text)
        decision.calls.append(
            CallRecord(
                kind=kind,
                usage=usage,
                latency_s=completion.latency_s,
                dropped_images=stats.dropped_images,
            )
        )
        return completion


SUMMARY_WORDS = 10


def _summarised(exchange: list[Message], parsed: ParsedReply, step: int) -> list[Message]:
    """The exchange with the one-line summaries a compact history shows once it is old."""
    progress = {True: "yes", False: "no", None: "unknown"}[parsed.progress]
    plain = re.sub(r"[#*_`>]+", " ", parsed.reasoning)
    words = plain.split()
    heading = next((i for i, w in enumerate(words[:4]) if w.endswith(":")), None)
    if heading is not None:  # "Analysis:", "Multi-Step Plan:" say nothing on one line
        words = words[heading + 1 :]
    excerpt = " ".join(words[:SUMMARY_WORDS]) + (" …" if len(words) > SUMMARY_WORDS else "")
    reply = f"{parsed.skill.value} {parsed.magnitude.value}, progress {progress}: {excerpt}"
    first, *middle, last = exchange
    return [
        replace(first, summary=f"(step {step})"),
        *middle,
        replace(last, summary=reply.rstrip(": ")),
    ]


def _with_reasoning(parsed: ParsedReply, text: str) -> ParsedReply:
    """A re-asked reply that is only the final words borrows the first reply's reasoning."""
    return ParsedReply(
        skill=parsed.skill,
        magnitude=parsed.magnitude,
        progress=parsed.progress,
        reasoning=text.strip(),
        plan=parsed.plan or extract_plan(text),
    )
