"""How a set of trials ended, counted one way by every caller: the attack's summary, the report's
tables, the pytest plugin and the benchmarks.

A success rate is over the trials that ran to a verdict (``held``, ``slipped``, ``dropped``).
The others are neither success nor failure and are counted apart: ``unstable`` (the solver blew
up) and ``not_run`` (no trial could start: the open hand was already inside the object,
``start_collision``, or the grasp had no force to close at, ``no_force``). A hand grasp's
static-hand check has no outcome of its own; its ``sim_success`` is its verdict.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

OUTCOMES = ("held", "slipped", "dropped", "unstable", "start_collision", "no_force")
VERDICTS = ("held", "slipped", "dropped")
NOT_RUN = ("start_collision", "no_force")


def reached_verdict(outcome: str | None, unstable: bool | None = None) -> bool:
    """Whether a trial reached a verdict. A record without an outcome (a static-hand check, or a
    results file written before outcomes were recorded) reached one unless it blew up."""
    if outcome is None:
        return not unstable
    return outcome in VERDICTS


@dataclass(frozen=True)
class TrialTally:
    """How trials ended.

    success_rate : the share held among the trials that reached a verdict (None when none did)
    verdicts : how many trials reached one
    unstable : trials where the solver blew up
    not_run : trials that could not start (start collision, no force)
    """

    success_rate: float | None
    verdicts: int
    unstable: int
    not_run: int


def tally(records: Iterable[dict]) -> TrialTally:
    """The tally of trial records (each a grasp's ``sim_*`` keys; records without a trial,
    ``sim_success`` missing or None, are left out)."""
    held = verdicts = unstable = not_run = 0
    for r in records:
        if r.get("sim_success") is None:
            continue
        outcome = r.get("sim_outcome")
        if reached_verdict(outcome, r.get("sim_unstable")):
            verdicts += 1
            held += bool(r["sim_success"])
        elif outcome in NOT_RUN:
            not_run += 1
        else:
            unstable += 1
    return TrialTally(held / verdicts if verdicts else None, verdicts, unstable, not_run)
