"""The episode's life: states and the only transitions allowed between them.

    created ──► running ⇄ paused
       │           │         │
       └───────────┴─────────┴──► succeeded | timed_out | stopped | failed | interrupted

A terminal state is final. `interrupted` is set at start-up for episodes a crash left open.
"""

from __future__ import annotations

import enum

from server.errors import InvalidTransitionError


class EpisodeState(enum.StrEnum):
    CREATED = "created"
    RUNNING = "running"
    PAUSED = "paused"
    SUCCEEDED = "succeeded"
    TIMED_OUT = "timed_out"
    STOPPED = "stopped"
    FAILED = "failed"
    INTERRUPTED = "interrupted"

    @property
    def terminal(self) -> bool:
        return self in TERMINAL


TERMINAL = frozenset(
    {
        EpisodeState.SUCCEEDED,
        EpisodeState.TIMED_OUT,
        EpisodeState.STOPPED,
        EpisodeState.FAILED,
        EpisodeState.INTERRUPTED,
    }
)

#: The one table of allowed transitions.
TRANSITIONS: dict[EpisodeState, frozenset[EpisodeState]] = {
    EpisodeState.CREATED: frozenset(
        {EpisodeState.RUNNING, EpisodeState.STOPPED, EpisodeState.FAILED, EpisodeState.INTERRUPTED}
    ),
    EpisodeState.RUNNING: frozenset({EpisodeState.PAUSED} | TERMINAL),
    EpisodeState.PAUSED: frozenset({EpisodeState.RUNNING} | TERMINAL),
    **{state: frozenset() for state in TERMINAL},
}

#: States a crash can leave behind; marked interrupted on the next start.
OPEN_STATES = (EpisodeState.CREATED, EpisodeState.RUNNING, EpisodeState.PAUSED)


def can_transition(current: EpisodeState, target: EpisodeState) -> bool:
    return target in TRANSITIONS[current]


def check_transition(current: EpisodeState, target: EpisodeState) -> EpisodeState:
    """Return `target` if allowed from `current`, else raise InvalidTransitionError."""
    if not can_transition(current, target):
        raise InvalidTransitionError(f"episode is {current.value}; cannot become {target.value}")
    return target
