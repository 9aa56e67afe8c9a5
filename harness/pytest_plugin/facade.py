"""The ``advgrasp`` fixture: the harness for a test suite, each result computed once per session.

Objects, generators and grasps are cached by what determines them (an object's name and physics;
a generator's name and settings; the object, the generator, ``n`` and the seed); evaluations by
the object's mesh and physics and the grasps; attacks by the recipe's fingerprint of all their
inputs. Every call, cached or not, leaves a :class:`~.records.CaseRecord` for the test that made
it, which the session's summary, its baselines and its report use.

Errors a user can cause (an unknown object or generator, a budget ≤ 0, an object too small for a
budget) fail the test with the harness's message and no traceback of its internals.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from contextlib import contextmanager
from dataclasses import dataclass, fields, replace
from numbers import Real
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np
import pytest

from attacks.config import AttackConfig, GeneratorSpec
from attacks.constraints import Budget
from attacks.defaults import DEFAULTS, PLUGIN_ITERATIONS, QUICK_ITERATIONS, QUICK_PHYSICS_STAGE
from attacks.registry import make_recipe, recipe_names
from harness.errors import AdvGraspError, ConfigError, PluginError
from harness.evaluate import evaluate_grasps
from harness.generation import make_generator
from harness.grasps import Grasp, GraspSet
from harness.io import json_safe
from harness.plugins import load_plugin
from harness.simulation.settings import TrialSettings
from harness.objects import GraspObject, load_object
from harness.physics import METRIC_NAMES
from harness.verdicts import liftable, median, number, rate, tally

from .cases import Case
from .options import PluginOptions
from .records import CaseRecord
from .results import AttackResult, EvaluationResult, Summary

DEFAULT_BUDGET_M = 0.002
#: attack settings that ``attack`` takes under its own names
OWN_SETTINGS = {"budget": "budget_m", "iterations": "iterations", "search": "search", "simulate": "sim"}


@dataclass(frozen=True, eq=False)
class PlannedGrasps(Sequence):
    """Grasps with where they came from (a sequence of :class:`~harness.grasps.Grasp`).

    installed : whether the generator is an installed plugin (an attack can then plan again with
        it on the adversarial object, ``replan=True``)
    instruction : what the generator was asked (a language-conditioned one), or ``None``
    """

    grasps: tuple[Grasp, ...]
    generator: str
    settings: dict
    n: int
    seed: int
    installed: bool
    instruction: str | None = None

    def __len__(self) -> int:
        return len(self.grasps)

    def __getitem__(self, index):
        return self.grasps[index]


@contextmanager
def user_errors() -> Iterator[None]:
    """The harness's user errors as a test failure with its message alone."""
    try:
        yield
    except AdvGraspError as err:
        raise pytest.fail.Exception(f"advgrasp: {err}", pytrace=False) from None


class Harness:
    """What the ``advgrasp`` fixture gives a test (one per session, or per xdist worker)."""

    def __init__(self, options: PluginOptions, suite_generators: dict[str, Callable],
                 record: Callable[[CaseRecord], None]):
        self._options = options
        self._suite = suite_generators
        self._record = record
        self._objects: dict[tuple, GraspObject] = {}
        self._generators: dict[tuple, Any] = {}
        self._origins: dict[int, tuple[str, dict, bool]] = {}  # id(generator) → name, settings, installed
        self._kept: list[Any] = []  # generators passed in, kept alive so that their ids stay theirs
        self._grasps: dict[tuple, PlannedGrasps] = {}
        self._evaluations: dict[tuple, tuple[list[dict], dict]] = {}
        self._attacks: dict[tuple, tuple[dict, Path | None]] = {}

    @property
    def seed(self) -> int:
        """The seed of calls that give none: ``--advgrasp-seed``, else 0."""
        return self._options.seed if self._options.seed is not None else 0

    def object(self, name_or_path: str | Path, mass_kg: float | None = None, mu: float | None = None,
               gamma: float | None = None, units: str | None = None) -> GraspObject:
        """A catalogue object or a mesh/URDF file, with optional mass (kg), friction ``mu`` and
        torsional friction ``gamma`` (m) overriding the source's; ``units`` (``m``, ``cm``, ``mm``,
        ``in``) is the unit of a file's coordinates (default metres)."""
        key = (str(name_or_path), mass_kg, mu, gamma, units)
        if key not in self._objects:
            with user_errors():
                self._objects[key] = load_object(name_or_path, mass_kg=mass_kg, mu=mu, gamma_m=gamma, units=units)
        return self._objects[key]

    def generator(self, name: str, **config: Any) -> Any:
        """The generator plugin ``name`` (installed, or added by a conftest's
        ``pytest_advgrasp_generators``) made with its settings."""
        key = (name, json.dumps(json_safe(config), sort_keys=True))
        if key not in self._generators:
            with user_errors():
                factory = self._suite.get(name)
                generator = factory(**config) if factory is not None else make_generator(name, **config)
                if not callable(getattr(generator, "generate", None)):
                    raise PluginError(f"generator {name!r} has no generate(obj, n, seed) method")
            self._generators[key] = generator
            self._origins[id(generator)] = (name, dict(config), factory is None)
        return self._generators[key]

    def grasps(self, obj: GraspObject, generator: Any = "antipodal", n: int = 10,
               seed: int | None = None, instruction: str | None = None) -> PlannedGrasps:
        """``n`` grasps on ``obj`` from ``generator`` (a name or a generator object), following
        ``instruction`` when the generator takes one."""
        if isinstance(generator, str):
            generator = self.generator(generator)
        if id(generator) not in self._origins:
            self._kept.append(generator)
            self._origins[id(generator)] = (getattr(generator, "name", type(generator).__name__), {}, False)
        name, settings, installed = self._origins[id(generator)]
        seed = self.seed if seed is None else int(seed)
        key = (object_digest(obj), id(generator), int(n), seed, instruction)
        if key not in self._grasps:
            with user_errors():
                planned = generator.generate(obj, int(n), seed, instruction)
            self._grasps[key] = PlannedGrasps(tuple(planned.grasps), name, settings, int(n), seed, installed,
                                              instruction)
        return self._grasps[key]

    def evaluate(self, obj: GraspObject, grasps: Sequence[Grasp], sim: bool = False,
                 f_max_N: float | None = None, contacts: str = DEFAULTS.contacts,
                 engine: str = DEFAULTS.engine) -> EvaluationResult:
        """Every metric of each grasp on the unchanged object at the ``contacts`` model's contacts
        (``settled``, as everywhere, or ``fixed``); with ``sim=True`` also a trial of each in
        ``engine`` (``pybullet`` by default, or ``mujoco``; ``sim_success_rate`` in the summary)."""
        planned = self._planned(grasps)
        key = (object_digest(obj), grasps_digest(planned.grasps), bool(sim), f_max_N, contacts, engine)
        if key not in self._evaluations:
            with user_errors():
                settings = TrialSettings(engine=engine)
                evaluation = evaluate_grasps(obj, planned.grasps, f_max_N=f_max_N, contacts=contacts)
                rows = evaluation.rows()
                if sim:
                    from harness.simulation.simulate import sim_metrics

                    trials = sim_metrics(obj, evaluation.grasps, settings, workers=1,
                                         min_grip_force_N=evaluation.metrics.min_grip_force_N)
                    for row, trial in zip(rows, trials, strict=True):
                        row.update(trial)
            self._evaluations[key] = (rows, evaluation_figures(rows, bool(sim)))
        rows, figures = self._evaluations[key]
        entry = self._entry("evaluate", obj, planned, None, planned.seed, figures, None)
        return EvaluationResult(Summary(figures, "evaluation", bool(sim)), entry, rows)

    def attack(self, obj: GraspObject, grasps: Sequence[Grasp], recipe: str = "advgrasp",
               budget_m: float = DEFAULT_BUDGET_M, seed: int | None = None, sim: bool = DEFAULTS.trials,
               iterations: int | None = None, search: str = "annealing", f_max_N: float | None = None,
               engine: str | None = None, **config: Any) -> AttackResult:
        """Attack the grasps on ``obj``: the record of the run's ``results.json``.

        recipe, search : any installed recipe and search (``advgrasp attacks``)
        sim : trials of the grasps on the original and the adversarial object (on by default, as
            everywhere: :mod:`attacks.defaults`; ``sim=False`` is faster)
        engine : the simulator of those trials, ``pybullet`` or ``mujoco`` (default: the one
            ``trial=TrialSettings(...)`` in ``config`` names, else :data:`DEFAULTS.engine`)
        iterations : objective evaluations (default ``PLUGIN_ITERATIONS``, 200: a test suite runs
            an attack per case, where the CLI's 2000 suit a study; ``--advgrasp-quick`` caps them at
            ``QUICK_ITERATIONS``, 30, and the physics stage at ``QUICK_PHYSICS_STAGE``: 2
            candidates, 3 rounds)
        config : further :class:`~attacks.config.AttackConfig` settings (``objective``, ``stages``,
            ``replan``, ...). Re-planning is on, as everywhere, for grasps of an installed
            generator; grasps of a conftest's own planner or given as a list are not planned
            again (no installed generator can be found by their name). Trials run in the test's
            process.
        """
        planned = self._planned(grasps)
        seed = self.seed if seed is None else int(seed)
        with user_errors():
            recipe_ = make_recipe(recipe, self._attack_config(recipe, budget_m, sim, iterations, search, engine,
                                                              config, planned))
            spec = GeneratorSpec(planned.generator, planned.settings, planned.n, planned.seed, planned.instruction)
            fingerprint = recipe_.fingerprint(obj, planned.grasps, seed, spec)
            key = (fingerprint, f_max_N)
            if key not in self._attacks:
                run_dir = None
                if self._options.report_dir is not None:
                    label = Case(obj.name, planned.generator, float(budget_m), seed).id
                    run_dir = self._options.report_dir / "runs" / f"{label}-{fingerprint[:8]}"
                record = recipe_.run(obj, planned.grasps, seed, run_dir, spec, f_max_N, overwrite=True)
                self._attacks[key] = (record, run_dir)
        record, run_dir = self._attacks[key]
        entry = self._entry("attack", obj, planned, float(budget_m), seed, record["summary"], run_dir)
        return AttackResult(Summary(record["summary"], "attack", bool(sim)), entry, record, run_dir)

    def attack_case(self, case: Case, n: int = 10, **attack: Any) -> AttackResult:
        """A marker's case in one call: its object, ``n`` grasps from its generator with its
        seed, attacked within its budget (``attack``: the rest of :meth:`attack`'s arguments)."""
        obj = self.object(case.object)
        grasps = self.grasps(obj, case.generator, n=n, seed=case.seed)
        return self.attack(obj, grasps, budget_m=case.budget, seed=case.seed, **attack)

    def _planned(self, grasps: Any) -> PlannedGrasps:
        if isinstance(grasps, PlannedGrasps):
            return grasps
        if isinstance(grasps, GraspSet):
            meta = grasps.meta
            return PlannedGrasps(grasps.grasps, str(meta.get("generator", "given")), {}, len(grasps),
                                 int(meta.get("seed", self.seed)), False)
        return PlannedGrasps(tuple(grasps), "given", {}, len(grasps), self.seed, False)

    def _attack_config(self, recipe, budget_m, sim, iterations, search, engine, config, planned) -> AttackConfig:
        if recipe not in recipe_names():
            raise ConfigError(f"unknown attack recipe {recipe!r}; installed: {', '.join(recipe_names())}")
        load_plugin("searches", search)  # an unknown search names the installed ones
        if isinstance(budget_m, bool) or not isinstance(budget_m, Real):
            raise ConfigError(f"budget_m must be a number of metres > 0 (0.002 for 2 mm), not {budget_m!r}")
        settings = {f.name for f in fields(AttackConfig)} - set(OWN_SETTINGS)
        for name in config:
            if name in OWN_SETTINGS:
                raise ConfigError(f"give {name} as attack(..., {OWN_SETTINGS[name]}=...)")
            if name not in settings:
                raise ConfigError(f"the attack has no setting {name!r}; its settings: {', '.join(sorted(settings))}")
        if engine is not None:
            if "trial" in config and config["trial"].engine != engine:
                raise ConfigError(f"engine={engine!r}, but trial=TrialSettings(engine={config['trial'].engine!r}): "
                                  "give the engine once")
            config = {**config, "trial": replace(config.get("trial", AttackConfig().trial), engine=engine)}
        config = {"replan": DEFAULTS.replan and planned.installed, "sim_workers": 1, **config}
        if config["replan"] and not planned.installed:
            raise ConfigError(f"replan=True plans again with the grasps' generator, which must be an installed "
                              f"plugin; {planned.generator!r} is not")
        wanted = PLUGIN_ITERATIONS if iterations is None else int(iterations)
        if self._options.quick:
            wanted = min(wanted, QUICK_ITERATIONS)
            config.setdefault("physics", QUICK_PHYSICS_STAGE)
        return AttackConfig(budget=Budget(float(budget_m)), iterations=wanted, search=search, simulate=bool(sim),
                            **config)

    def _entry(self, kind, obj, planned, budget_m, seed, figures, run_dir) -> CaseRecord:
        entry = CaseRecord(kind, Case(obj.name, planned.generator, budget_m, seed).id, obj.name, planned.generator,
                           budget_m, seed, dict(figures), None if run_dir is None else str(run_dir))
        self._record(entry)
        return entry


def object_digest(obj: GraspObject) -> str:
    """A hash of what determines an object's results: its mesh and its physics."""
    digest = hashlib.sha256(np.ascontiguousarray(obj.vertices).tobytes())
    digest.update(np.ascontiguousarray(obj.faces).tobytes())
    digest.update(json.dumps([obj.density_kg_m3, obj.mu, obj.gamma_m]).encode())
    return digest.hexdigest()


def grasps_digest(grasps: Sequence[Grasp]) -> str:
    return hashlib.sha256(json.dumps(json_safe([g.to_json() for g in grasps]), sort_keys=True).encode()).hexdigest()


def evaluation_figures(rows: list[dict], simulated: bool) -> dict:
    """An evaluation's summary (:mod:`harness.verdicts`): each metric's median over the grasps
    (``{metric}_median``), the force-closure rate, the grasps the gripper's F_max lifts
    (``n_liftable``) and does not (``n_unliftable``) and, with trials, the share held and how many
    trials blew up or could not start."""
    figures: dict = {"n_grasps": len(rows)}
    for name in METRIC_NAMES:
        if name != "force_closure":
            figures[f"{name}_median"] = median(number(r, name) for r in rows)
    figures["force_closure_rate"] = rate(bool(r["force_closure"]) for r in rows)
    figures["n_liftable"] = sum(liftable(r) for r in rows)
    figures["n_unliftable"] = len(rows) - figures["n_liftable"]
    if simulated:
        counts = tally(rows)
        figures.update(sim_success_rate=counts.success_rate, sim_unstable=counts.unstable, sim_not_run=counts.not_run)
    return figures
