"""Searches over a deformation's parameters, all at the same number of objective evaluations.

A search sees only the attack problem's interface (:class:`attacks.problem.AttackProblem`):
``n_params``, ``stages``, ``n_grasps``, ``budget_m``, ``evaluate(params, fill)`` and
``local_move(...)``. The built-in ones (``annealing`` in :mod:`attacks.annealing`; the baselines
``random`` and ``noise`` in :mod:`attacks.baselines`) are registered like any other, under the
``advgrasp.searches`` entry-point group, so another package adds one (CMA-ES, a gradient method)
without editing this one::

    [project.entry-points."advgrasp.searches"]
    cma = "my_package.cma:CMASearch"   # CMASearch(problem, evaluations, schedule, **settings)

The state of a search is plain data (:class:`SearchState`) so that an interrupted run resumes
where it stopped, bit for bit, random generator included.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Callable

import numpy as np

from harness.errors import ConfigError

from .problem import AttackProblem, Candidate
from .schedule import AnnealingSchedule

#: the searches this package registers (:mod:`attacks.registry` finds every installed one)
SEARCHES = ("annealing", "random", "noise")


@dataclass
class SearchState:
    """Where a search stands (JSON-serialisable through :meth:`to_json`).

    evaluations : objective evaluations done
    stage : the lattice stage moves change now
    current : (M, 3) the current stacked parameters; current_loss : their loss
    best, best_loss : the best feasible candidate so far
    temperature : annealing's current temperature
    resistance : (g,) how much each attacked grasp still resists in the current candidate (its
        lift plus stability ratio): annealing's local moves favour the grasps that resist most
    rng : the random generator's bit-generator state
    extra : a plugin search's own state (JSON-serialisable)
    elite : the best feasible candidate of each of the run's last ``ELITE_WINDOWS`` tenths, for
        the physics stage to screen (:mod:`attacks.physics_stage`): window → ``{"loss", "rows",
        "values"}`` (the parameters' non-zero rows)
    """

    evaluations: int
    stage: int
    current: np.ndarray
    current_loss: float
    best: np.ndarray
    best_loss: float
    temperature: float
    resistance: list = field(default_factory=list)
    rng: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)
    elite: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        out = asdict(self)
        for key in ("current", "best"):  # sparse: most of a cage's controls stay put
            out[key] = {**sparse(getattr(self, key)), "n": len(getattr(self, key))}
        for key in ("current_loss", "best_loss"):
            out[key] = repr(float(getattr(self, key)))  # exact, inf included
        return out

    @classmethod
    def from_json(cls, data: dict) -> "SearchState":
        data = {"extra": {}, "elite": {}, **data}
        for key in ("current", "best"):  # a checkpoint written before 2026-12-22 holds them dense
            stored = data[key]
            data[key] = dense(stored, int(stored["n"])) if isinstance(stored, dict) else \
                np.array(stored, dtype=np.float64).reshape(-1, 3)
        for key in ("current_loss", "best_loss"):
            data[key] = float(data[key])
        return cls(**data)


#: a history row: evaluation, stage, loss, best loss, temperature, accepted, and the candidate
HistoryRow = dict
#: the last tenths of a run whose best candidates the search keeps for the physics stage
ELITE_WINDOWS = 4


def sparse(params: np.ndarray) -> dict:
    """Parameters (M, 3) as their non-zero rows and values (JSON-serialisable, exact)."""
    rows = np.flatnonzero(np.any(params != 0.0, axis=1))
    return {"rows": rows.tolist(), "values": params[rows].tolist()}


def dense(stored: dict, n_params: int) -> np.ndarray:
    """The (M, 3) parameters of :func:`sparse`'s form."""
    params = np.zeros((n_params, 3))
    if stored["rows"]:
        params[np.asarray(stored["rows"], dtype=np.int64)] = np.asarray(stored["values"], dtype=np.float64)
    return params


def elites(state: SearchState, n_params: int) -> list[tuple[float, np.ndarray]]:
    """The search's kept candidates, (loss, params (M, 3)), best first, its best among them."""
    found = [(state.best_loss, state.best)]
    for entry in state.elite.values():
        params = dense(entry, n_params)
        if not any(np.array_equal(params, p) for _, p in found):
            found.append((float(entry["loss"]), params))
    return sorted(found, key=lambda c: c[0])


def history_row(state: SearchState, candidate: Candidate, accepted: bool) -> HistoryRow:
    v = candidate.value
    return {
        "evaluation": state.evaluations,
        "stage": state.stage,
        "loss": candidate.loss,
        "best_loss": state.best_loss,
        "temperature": state.temperature,
        "accepted": int(accepted),
        "lift_term": v.lift_term if v else float("nan"),
        "stability_term": v.stability_term if v else float("nan"),
        "smoothness_term": v.smoothness_term if v else float("nan"),
        "max_disp_m": candidate.max_disp_m,
        "volume_change": candidate.volume_change,
        "infeasible": candidate.reason or "",
    }


class Search:
    """A search: ``start`` makes the initial state, ``step`` does one evaluation."""

    name = ""

    def __init__(self, problem: AttackProblem, evaluations: int, schedule: AnnealingSchedule, **settings):
        if evaluations < 1:
            raise ConfigError(f"iterations must be ≥ 1, not {evaluations}")
        self.problem = problem
        self.total = evaluations
        self.schedule = schedule
        if settings:
            raise ConfigError(f"the {self.name} search has no settings {', '.join(sorted(settings))}")

    def start(self, rng: np.random.Generator) -> tuple[SearchState, HistoryRow]:
        zero = np.zeros((self.problem.n_params, 3))
        candidate = self.problem.evaluate(zero)
        state = SearchState(1, 0, zero, candidate.loss, zero, candidate.loss, self.schedule.initial_temperature,
                            _resistance(candidate), rng.bit_generator.state)
        return state, history_row(state, candidate, True)

    def step(self, state: SearchState, rng: np.random.Generator) -> HistoryRow:
        raise NotImplementedError

    def _record(self, state: SearchState, candidate: Candidate, accept: bool) -> HistoryRow:
        """Keep the candidate as the current one (``accept``) and as the best where it is better;
        a candidate that would be the best is verified free of self-intersection first, and
        neither kept nor accepted when it is not."""
        if candidate.feasible and candidate.loss < state.best_loss:
            candidate = self.problem.verified(candidate)
            accept = accept and candidate.feasible
        if accept:
            state.current, state.current_loss = candidate.params, candidate.loss
            state.resistance = _resistance(candidate)
        if candidate.feasible and candidate.loss < state.best_loss:
            state.best, state.best_loss = candidate.params, candidate.loss
        window = ELITE_WINDOWS - (self.total - state.evaluations - 1) * 10 // self.total
        if candidate.feasible and window >= 1 and candidate.loss < state.elite.get(str(window), {}).get("loss", np.inf):
            state.elite[str(window)] = {"loss": candidate.loss, **sparse(candidate.params)}
        state.evaluations += 1
        return history_row(state, candidate, accept)


def _resistance(candidate: Candidate) -> list:
    v = candidate.value
    return (v.lift_ratio + v.stability_ratio).tolist() if v is not None else []


def run_search(
    search: Search,
    rng: np.random.Generator,
    state: SearchState | None = None,
    on_row: Callable[[HistoryRow], None] = lambda row: None,
    on_checkpoint: Callable[[SearchState], None] = lambda state: None,
    checkpoint_every: int = 100,
) -> SearchState:
    """Run a search to its evaluation count, from ``state`` when resuming."""
    if state is None:
        state, row = search.start(rng)
        on_row(row)
    else:
        rng.bit_generator.state = state.rng
    while state.evaluations < search.total:
        on_row(search.step(state, rng))
        if state.evaluations % checkpoint_every == 0 or state.evaluations == search.total:
            state.rng = rng.bit_generator.state
            on_checkpoint(state)
    state.rng = rng.bit_generator.state
    return state
