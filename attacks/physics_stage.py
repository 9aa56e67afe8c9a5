"""The search's physical stage: candidates scored by simulated trials (issue 23).

The analytic search optimises the contact model; the attack's goal is physical: at the trial
force, grasps that held on the original fail on the adversarial object. After the search, this
stage

1. screens the search's kept candidates (its best, and the best of each of its last tenths,
   :func:`attacks.search.elites`): each is verified free of self-intersection, its grasps close
   on it (the run's contact model), and every grasp that held on the original is tried on it at
   the screening setting (PyBullet at ``screen_iterations`` solver iterations: fast, a few
   verdicts the solver's; MuJoCo at its converged setting);
2. refines the best of them for ``rounds`` rounds: a local move of the surface under the contacts
   of a grasp that still holds (the problem's ``local_move``, annealing's step sizes), kept when
   it is feasible and more grasps fail, or as many with a lower loss; only the grasps whose
   contacts the move shifted are tried again;
3. returns the chosen candidate, which the attack's converged trials then confirm (the ``after``
   trials of ``results.json``).

A candidate scores the grasps that fail (``held before, not after``), then its analytic loss.
The stage's state is plain data (:class:`StageState`), checkpointed after every candidate and
round, so an interrupted run resumes inside the stage to the same result.
"""

from __future__ import annotations

import hashlib
from dataclasses import asdict, dataclass, field, replace
from typing import Callable

import numpy as np

from harness.simulation.settings import TrialSettings
from harness.verdicts import held_in_sim

from .search import dense, sparse

#: contacts that moved less than this under a refining move keep their screened verdict, m
MOVED_M = 1e-4


@dataclass(frozen=True)
class PhysicsStageSettings:
    """The physical stage's budget.

    candidates : how many of the search's kept candidates are screened (its best first)
    rounds : refinement rounds
    screen_iterations : the screening trials' solver iterations (PyBullet's; MuJoCo screens at
        the run's own setting, :meth:`screening`; the confirming trials are the run's own,
        converged)
    """

    candidates: int = 5
    rounds: int = 12
    screen_iterations: int = 200

    def screening(self, trial: TrialSettings) -> TrialSettings:
        """The screening trials' settings: PyBullet's solver at ``screen_iterations``; MuJoCo's
        own, converged one (at about ten times PyBullet's converged speed it is already faster
        than PyBullet's screening, and no cheaper MuJoCo setting was measured safe)."""
        if trial.engine != "pybullet":
            return trial
        return replace(trial, bullet=replace(trial.solver, iterations=self.screen_iterations))


@dataclass
class StageState:
    """Where the stage stands (JSON-serialisable through :meth:`to_json`).

    screened : per candidate screened so far, its loss and the grasps (indices) that failed
    current : the chosen candidate's parameters (sparse, :func:`attacks.search.sparse`), its
        loss and failing grasps; round : refinement rounds done
    trials : screening trials run; rng : the refinement's random generator's state
    """

    screened: list = field(default_factory=list)
    current: dict | None = None
    current_loss: float = float("inf")
    current_fails: list = field(default_factory=list)
    round: int = 0
    trials: int = 0
    rng: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        out = asdict(self)
        out["current_loss"] = repr(float(self.current_loss))
        return out

    @classmethod
    def from_json(cls, data: dict) -> "StageState":
        return cls(**{**data, "current_loss": float(data["current_loss"])})


class PhysicsStage:
    """The stage of one attack.

    problem : the attack problem (evaluate, verify, local_move); objective : its objective (the
    grasps' re-closing); held : indices (into the grasps) of the attacked grasps that held on
    the original in the converged trials; screen : ``screen(adversarial, contacts, indices)`` →
    per index, its trial's record on that object (the caller builds the shapes and runs the
    trials at the screening setting); schedule : annealing's, for the refining moves' sizes
    """

    def __init__(self, problem, objective, held: list[int], screen: Callable, schedule,
                 settings: PhysicsStageSettings, seed: int):
        self.problem, self.objective, self.held = problem, objective, list(held)
        self.screen, self.schedule, self.settings, self.seed = screen, schedule, settings, seed
        self.attacked = [int(i) for i in objective.attacked]
        self._memo: dict[str, tuple] = {}

    def run(self, candidates: list[tuple[float, np.ndarray]], state: StageState | None,
            on_checkpoint: Callable[[StageState], None]) -> tuple[np.ndarray, StageState]:
        """The chosen candidate's parameters (M, 3) and the stage's final state."""
        state = state or StageState()
        rng = np.random.default_rng([self.seed, 23])
        if state.rng:
            rng.bit_generator.state = state.rng
        for loss, params in candidates[: self.settings.candidates][len(state.screened):]:
            fails = self._fails(params, self.held, []) if self.problem.verify(params).free else None
            state.trials += 0 if fails is None else len(self.held)
            state.screened.append({"loss": loss, "fails": fails})
            if fails is not None and _better(len(fails), loss, len(state.current_fails), state.current_loss,
                                             state.current is None):
                state.current, state.current_loss, state.current_fails = sparse(params), loss, fails
            state.rng = rng.bit_generator.state
            on_checkpoint(state)
        if state.current is None:  # nothing screened could be tried: the search's best stands
            return candidates[0][1], state
        local = [i for i, stage in enumerate(self.problem.stages) if stage.local]
        while state.round < self.settings.rounds and local and len(state.current_fails) < len(self.held):
            current = dense(state.current, self.problem.n_params)
            state.round += 1
            target = rng.choice([i for i in self.held if i not in state.current_fails])
            grasp = self.attacked.index(int(target))
            rows, delta = self.problem.local_move(local[-1], grasp, rng, self.schedule.tilt,
                                                  self.schedule.perturbation)
            params = current.copy()
            np.add.at(params, rows, delta)
            candidate = self.problem.verified(self.problem.evaluate(params))
            if candidate.feasible:
                moved = self._moved(current, candidate.params)
                fails = self._fails(candidate.params, [i for i in self.held if i in moved or i == target],
                                    [i for i in state.current_fails if i not in moved])
                state.trials += len([i for i in self.held if i in moved or i == target])
                if _better(len(fails), candidate.loss, len(state.current_fails), state.current_loss, False):
                    state.current, state.current_loss, state.current_fails = (sparse(candidate.params), candidate.loss,
                                                                              fails)
            state.rng = rng.bit_generator.state
            on_checkpoint(state)
        return dense(state.current, self.problem.n_params), state

    def _fails(self, params: np.ndarray, tried: list[int], known: list[int]) -> list[int]:
        """The held grasps that fail on the candidate: ``known`` (kept from before) and those of
        ``tried`` whose screening trial does not hold."""
        adversarial, contacts = self._closed(params)
        found = self.screen(adversarial, params, contacts, tried) if tried else {}
        return sorted(set(known) | {i for i, r in found.items() if held_in_sim(r) is not True})

    def _closed(self, params: np.ndarray) -> tuple:
        """The candidate's adversarial object and the grasps' contacts on it; the last few are
        kept, since a round asks for the current candidate's and its move's more than once."""
        key = hashlib.sha256(np.ascontiguousarray(params, dtype=np.float64).tobytes()).hexdigest()
        if key not in self._memo:
            adversarial = self.problem.deformed(params)
            self._memo[key] = (adversarial, self.objective.contacts_on(adversarial))
            while len(self._memo) > 3:
                self._memo.pop(next(iter(self._memo)))
        return self._memo[key]

    def _moved(self, before: np.ndarray, after: np.ndarray) -> set[int]:
        """The grasps whose contacts a move shifted by more than :data:`MOVED_M`."""
        a, b = self._closed(before)[1], self._closed(after)[1]
        out = set()
        for i in self.held:
            if a[i] is None or b[i] is None or a[i].points.shape != b[i].points.shape or \
                    np.abs(a[i].points - b[i].points).max() > MOVED_M:
                out.add(i)
        return out


def _better(fails: int, loss: float, best_fails: int, best_loss: float, first: bool) -> bool:
    return first or fails > best_fails or (fails == best_fails and loss < best_loss)


def stage_record(state: StageState, settings: PhysicsStageSettings, held: list[int]) -> dict:
    """What ``results.json`` records of the stage."""
    screened = [s for s in state.screened if s["fails"] is not None]
    return {"settings": asdict(settings), "held_on_original": len(held), "candidates_screened": len(screened),
            "candidates_refused": len(state.screened) - len(screened), "rounds": state.round,
            "screening_trials": state.trials, "screened_fails": len(state.current_fails),
            "chosen_loss": state.current_loss}


