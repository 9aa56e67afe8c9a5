"""Search methods over the lattice parameters, all at the same number of objective evaluations.

* ``annealing`` — simulated annealing, multi-resolution: the evaluations are split over the
  lattice stages (coarse to fine) and a move changes only the current stage's control points,
  the coarser stages' fields staying in the sum. A move perturbs a random subset of the control
  points that move the surface under one randomly chosen contact (on a global Bernstein lattice
  that is all of them) by a Gaussian step whose scale is a fraction of the cage cell; a worse
  candidate is accepted with probability exp(−Δ/T), T cooling geometrically every
  ``moves_per_temperature`` evaluations — by default a fiftieth of the run, so that a run of any
  length cools over its whole length (a fixed 40 froze a 5000-evaluation run from its midpoint on,
  acceptance 1–2%, the loss barely moving).
* ``random`` — random search over the same cage: independent uniform control displacements of
  every stage, scaled to use the whole budget.
* ``noise`` — random smooth noise of the same budget: a random Gaussian field on the coarsest
  lattice, scaled to use the whole budget.

The state of a search is plain data (:class:`SearchState`) so that an interrupted run resumes
where it stopped, bit for bit, random generator included.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Callable

import numpy as np

from harness.errors import ConfigError

from .deformation import BSplineLattice
from .problem import AttackProblem, Candidate

SEARCHES = ("annealing", "random", "noise")

#: temperature levels of a run whose schedule leaves ``moves_per_temperature`` unset
TEMPERATURE_LEVELS = 50


@dataclass(frozen=True)
class AnnealingSchedule:
    """Simulated annealing's schedule.

    initial_temperature : T₀, in units of the loss (2 + 1 on the original object by default)
    cooling : T is multiplied by this every ``moves_per_temperature`` evaluations
    moves_per_temperature : evaluations per temperature; None: the run split evenly into
        ``TEMPERATURE_LEVELS`` temperatures (40 evaluations each in a run of 2000), so that T ends
        at T₀·cooling⁴⁹ whatever the run's length
    perturbation : standard deviation of a move, as a fraction of the cage cell per axis
    move_fraction : fraction of the control points a move perturbs (global lattices)
    tilt : standard deviation of the slope of a local move's ramp (local lattices), rad
    stage_fractions : share of the evaluations given to each lattice stage (coarse to fine)
    """

    initial_temperature: float = 0.01
    cooling: float = 0.95
    moves_per_temperature: int | None = None
    perturbation: float = 0.05
    move_fraction: float = 0.25
    tilt: float = 0.3
    stage_fractions: tuple[float, ...] = (0.05, 0.05, 0.1, 0.8)

    def __post_init__(self) -> None:
        if not (self.initial_temperature > 0 and 0 < self.cooling <= 1
                and (self.moves_per_temperature is None or self.moves_per_temperature >= 1)):
            raise ConfigError("annealing needs initial_temperature > 0, 0 < cooling ≤ 1, moves_per_temperature ≥ 1")
        if not (self.perturbation > 0 and 0 < self.move_fraction <= 1):
            raise ConfigError("annealing needs perturbation > 0 and 0 < move_fraction ≤ 1")
        if any(f <= 0 for f in self.stage_fractions):
            raise ConfigError("stage fractions must be positive")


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

    def to_json(self) -> dict:
        out = asdict(self)
        for key in ("current", "best"):
            out[key] = getattr(self, key).tolist()
        for key in ("current_loss", "best_loss"):
            out[key] = repr(float(getattr(self, key)))  # exact, inf included
        return out

    @classmethod
    def from_json(cls, data: dict) -> "SearchState":
        data = dict(data)
        for key in ("current", "best"):
            data[key] = np.array(data[key], dtype=np.float64).reshape(-1, 3)
        for key in ("current_loss", "best_loss"):
            data[key] = float(data[key])
        return cls(**data)


#: a history row: evaluation, stage, loss, best loss, temperature, accepted, and the candidate
HistoryRow = dict


def stage_schedule(evaluations: int, fractions: tuple[float, ...], n_stages: int) -> list[int]:
    """The evaluation index at which each stage starts."""
    if len(fractions) != n_stages:
        raise ConfigError(f"{len(fractions)} stage fractions for {n_stages} lattice stages")
    shares = np.cumsum(fractions) / np.sum(fractions)
    return [0] + [int(round(evaluations * s)) for s in shares[:-1]]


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

    def __init__(self, problem: AttackProblem, evaluations: int, schedule: AnnealingSchedule):
        if evaluations < 1:
            raise ConfigError(f"iterations must be ≥ 1, not {evaluations}")
        self.problem = problem
        self.total = evaluations
        self.schedule = schedule

    def start(self, rng: np.random.Generator) -> tuple[SearchState, HistoryRow]:
        zero = np.zeros((self.problem.deformation.n_params, 3))
        candidate = self.problem.evaluate(zero)
        state = SearchState(1, 0, zero, candidate.loss, zero, candidate.loss, self.schedule.initial_temperature,
                            _resistance(candidate), rng.bit_generator.state)
        return state, history_row(state, candidate, True)

    def step(self, state: SearchState, rng: np.random.Generator) -> HistoryRow:
        raise NotImplementedError

    def _record(self, state: SearchState, candidate: Candidate, accept: bool) -> HistoryRow:
        if accept:
            state.current, state.current_loss = candidate.params, candidate.loss
            state.resistance = _resistance(candidate)
        if candidate.feasible and candidate.loss < state.best_loss:
            state.best, state.best_loss = candidate.params, candidate.loss
        state.evaluations += 1
        return history_row(state, candidate, accept)


class SimulatedAnnealing(Search):
    name = "annealing"

    def step(self, state: SearchState, rng: np.random.Generator) -> HistoryRow:
        s, problem = self.schedule, self.problem
        starts = stage_schedule(self.total, s.stage_fractions, len(problem.deformation.lattices))
        state.stage = max(i for i, start in enumerate(starts) if state.evaluations >= start)
        if s.moves_per_temperature:
            level = state.evaluations // s.moves_per_temperature
        else:
            level = state.evaluations * TEMPERATURE_LEVELS // self.total
        state.temperature = s.initial_temperature * s.cooling ** level
        params = state.current.copy()
        lattice = problem.deformation.lattices[state.stage]
        if isinstance(lattice, BSplineLattice) and len(problem.attacked_contacts[0]):
            rows, delta = self._local_move(state.stage, lattice, rng, state)
        else:
            rows, delta = self._global_move(state.stage, lattice, rng)
        np.add.at(params, rows, delta)
        candidate = problem.evaluate(params)
        delta_loss = candidate.loss - state.current_loss
        accept = bool(candidate.feasible and (delta_loss <= 0 or rng.random() < np.exp(-delta_loss / state.temperature)))
        return self._record(state, candidate, accept)

    def _global_move(self, stage, lattice, rng):
        """A Gaussian step on a random subset of the stage's control points."""
        block = self.problem.deformation.blocks[stage]
        rows = np.arange(block.start, block.stop)
        moving = rows[rng.random(len(rows)) < self.schedule.move_fraction]
        if len(moving) == 0:
            moving = rows[rng.integers(len(rows), size=1)]
        return moving, rng.normal(size=(len(moving), 3)) * (self.schedule.perturbation * lattice.cell_size)

    def _local_move(self, stage, lattice, rng, state):
        """Local tilts and pushes of the surface under the contacts of one grasp, chosen with a
        probability that grows with how much it still resists: the control points around each
        contact get a tapered linear ramp along its normal (a B-spline reproduces a linear field
        exactly, so under the pad the surface turns by about the ramp's slope)."""
        points, normals, owner = self.problem.attacked_contacts
        weight = np.asarray(state.resistance, dtype=np.float64) + 0.05
        grasp = rng.choice(len(weight), p=weight / weight.sum())
        block = self.problem.deformation.blocks[stage]
        reach = 2.0 * lattice.cell_size.max()
        rows_all, deltas = [], []
        for k in np.flatnonzero(owner == grasp):
            rows = self.problem.controls_near_contacts[stage][k]
            q = lattice.control_points[rows - block.start] - points[k]
            outward = -normals[k]
            u = rng.normal(size=3)
            u -= (u @ outward) * outward
            u /= np.linalg.norm(u)
            taper = np.clip(1.0 - np.linalg.norm(q, axis=1) / reach, 0.0, 1.0) ** 2
            slope = rng.normal() * self.schedule.tilt
            push = rng.normal() * self.schedule.perturbation * lattice.cell_size.mean()
            rows_all.append(rows)
            deltas.append((taper * (slope * (q @ u) + push))[:, None] * outward)
        return np.concatenate(rows_all), np.vstack(deltas)


def _resistance(candidate: Candidate) -> list:
    v = candidate.value
    return (v.lift_ratio + v.stability_ratio).tolist() if v is not None else []


class RandomSearch(Search):
    name = "random"

    def step(self, state: SearchState, rng: np.random.Generator) -> HistoryRow:
        n = self.problem.deformation.n_params
        params = rng.uniform(-1.0, 1.0, size=(n, 3)) * self.problem.budget.max_vertex_disp_m
        return self._record(state, self.problem.evaluate(params, fill=True), False)


class SmoothNoise(Search):
    name = "noise"

    def step(self, state: SearchState, rng: np.random.Generator) -> HistoryRow:
        deformation = self.problem.deformation
        params = np.zeros((deformation.n_params, 3))
        block = deformation.blocks[0]
        params[block] = rng.normal(size=(block.stop - block.start, 3))
        return self._record(state, self.problem.evaluate(params, fill=True), False)


def make_search(name: str, problem: AttackProblem, evaluations: int, schedule: AnnealingSchedule) -> Search:
    classes = {c.name: c for c in (SimulatedAnnealing, RandomSearch, SmoothNoise)}
    if name not in classes:
        raise ConfigError(f"unknown search {name!r}; choose one of {', '.join(SEARCHES)}")
    return classes[name](problem, evaluations, schedule)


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
