"""How a set of trials ended, counted one way by the attack's summary, the report's tables,
the suite's tables, the pytest plugin and ``sim_after_attack.py``.

A success rate is over every trial except those where the solver blew up (``unstable``: the
simulator's failure, not the grasp's), which are counted apart. A trial that could not start
counts as a failure and is also counted (``not_run``): the open hand was already inside the
object (``start_collision``: the grasp cannot be carried out as planned, so a planner whose
grasps collide, or an attack whose bulge meets the planned opening, must not look better for
it), or the grasp had no force to close at (``no_force``: MinGF is infinite, no force holds it).
A hand grasp's static-hand check has no outcome of its own; its ``sim_success`` is its verdict.
:func:`reached_verdict` tells the trials the simulator judged apart from those it could not start,
for studies of the physics alone (``sim_agreement.py``).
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


def trial_kind(success: bool | None, outcome: str | None, unstable: bool | None) -> str | None:
    """How one trial record counts: ``verdict`` (in the rate), ``not_run`` (a failure in the
    rate, counted apart), ``unstable`` (left out of the rate), or None without a trial
    (``sim_success`` None)."""
    if success is None:
        return None
    if reached_verdict(outcome, unstable):
        return "verdict"
    return "not_run" if outcome in NOT_RUN else "unstable"


@dataclass(frozen=True)
class TrialTally:
    """How trials ended.

    success_rate : the share held among the trials that did not blow up, those that could not
        start counted as failures (None when every trial blew up, or there was none)
    verdicts : how many trials the simulator judged (held, slipped, dropped)
    unstable : trials where the solver blew up (left out of the rate)
    not_run : trials that could not start (start collision, no force; failures in the rate)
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
        kind = trial_kind(r.get("sim_success"), r.get("sim_outcome"), r.get("sim_unstable"))
        if kind == "verdict":
            verdicts += 1
            held += bool(r["sim_success"])
        elif kind == "not_run":
            not_run += 1
        elif kind == "unstable":
            unstable += 1
    counted = verdicts + not_run
    return TrialTally(held / counted if counted else None, verdicts, unstable, not_run)
