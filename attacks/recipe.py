"""``AdvGrasp``: the recipe that combines a deformation, an objective, the budget and a search as
the AdvGrasp paper describes (IJCAI 2025; no public code — the details are this project's), and
writes the run directory as it goes.

Grasps that carry an instruction get their semantic scores (metrics.md §7) before and after, beside
the physical metrics, and their record the instruction; the contacts they are scored on are found
again on the adversarial object (:mod:`harness.semantics.scores`).
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import asdict, dataclass, field, replace
from typing import Callable, Sequence

import numpy as np
from threadpoolctl import threadpool_limits

from harness.errors import ConfigError
from harness.evaluate import evaluate_grasps
from harness.generation import make_generator
from harness.grasps import Grasp, GraspSet, save_grasps
from harness.hands.gripper import NAME as HUMAN_HAND
from harness.io import json_safe
from harness.objects import GraspObject
from harness.physics import METRIC_NAMES
from harness.provenance import environment
from harness.semantics import SEMANTIC_NAMES
from harness.simulation.decomposition import ATTACK_SHAPES, DecompositionError, attack_shapes, coverage
from harness.simulation.trial import TrialSettings
from harness.simulation.tally import tally

from .constraints import Budget, SelfIntersectionCheck
from .deformation import DEFAULT_PADDING, DEFAULT_STAGES, LatticeDeformation
from .figures import deformation_figures
from .objective import AttackObjective, ObjectiveSettings
from .problem import AttackProblem
from .rundir import ADVERSARIAL, GRASPS, ORIGINAL, SCHEMA, RunDirectory
from .search import AnnealingSchedule, SearchState, make_search, run_search

#: how many times the verified result may be halved if the pairwise check finds an intersection
MAX_SHRINKS = 6


@dataclass(frozen=True)
class AttackConfig:
    """Everything that defines an attack (recorded in full with the results).

    budget : the change allowed; stages : lattice stages, coarse to fine (attacks.deformation)
    register : take the deformation's best-fit rigid motion out (a robot registers the object)
    iterations : objective evaluations, whatever the search; search : annealing, random, noise
    schedule : the annealing schedule; objective : what the attack aims at
    padding : the lattice box's margin around the object, as a fraction of its largest extent
    replan : let the generator plan again on the adversarial object
    max_edge_m : the original's faces are split until no edge is longer (the same surface, so
        that the finest lattice can bend it under a finger; None: never)
    checkpoint_every : evaluations between checkpoints
    simulate : validate the attacked grasps in PyBullet on the original and the adversarial
        object (metrics.md §5); trial : the trials' settings; sim_workers : processes for them
    sim_shape : how the adversarial object's collision shape is made
        (:func:`harness.simulation.decomposition.attack_shapes`): ``moved`` (the original's
        pieces, moved; it bridges dents) or ``decomposed`` (a decomposition of its own with the
        trial's coacd settings; use the ``dents`` preset for one that keeps them)
    """

    budget: Budget = field(default_factory=Budget)
    stages: tuple[str, ...] = DEFAULT_STAGES
    register: bool = True
    iterations: int = 2000
    search: str = "annealing"
    schedule: AnnealingSchedule = field(default_factory=AnnealingSchedule)
    objective: ObjectiveSettings = field(default_factory=ObjectiveSettings)
    padding: float = DEFAULT_PADDING
    replan: bool = True
    max_edge_m: float | None = 0.007
    checkpoint_every: int = 100
    simulate: bool = False
    trial: TrialSettings = field(default_factory=TrialSettings)
    sim_workers: int | None = None
    sim_shape: str = "moved"

    def __post_init__(self) -> None:
        if int(self.iterations) < 1:
            raise ConfigError(f"iterations must be ≥ 1, not {self.iterations}")
        if self.sim_shape not in ATTACK_SHAPES:
            raise ConfigError(f"sim_shape must be one of {', '.join(ATTACK_SHAPES)}, not {self.sim_shape!r}")
        if len(self.schedule.stage_fractions) != len(self.stages):
            fractions = _default_fractions(len(self.stages))
            object.__setattr__(self, "schedule", replace(self.schedule, stage_fractions=fractions))

    def to_json(self) -> dict:
        out = asdict(self)
        out["stages"] = list(self.stages)
        return out


def _default_fractions(n: int) -> tuple[float, ...]:
    """Most evaluations on the finest stage, the rest spread over the coarser ones."""
    if n == 1:
        return (1.0,)
    return tuple([0.2 / (n - 1)] * (n - 1) + [0.8])


@dataclass(frozen=True)
class GeneratorSpec:
    """Where the grasps came from (recorded), and how to plan again on the adversarial object."""

    name: str
    settings: dict = field(default_factory=dict)
    n: int = 10
    seed: int = 0
    instruction: str | None = None  #: for a language-conditioned generator, planning again too


def summarise(records: Sequence[dict], simulated: bool = False) -> dict:
    """Figures only, no timings: per metric the mean before and after over the attacked grasps,
    and the median of after/before (a grasp broken outright counting as infinite for MinGF), plus
    counts of the grasps that lost closure or can no longer be lifted; for grasps with semantic
    scores, their means before and after (over the attacked grasps that have one); with trials,
    the success rates with the trials that blew up or could not start
    (:mod:`harness.simulation.tally`)."""
    attacked = [r for r in records if "after" in r]
    out: dict = {"n_grasps": len(records), "n_attacked": len(attacked), "n_skipped": len(records) - len(attacked)}
    if not attacked:
        return out
    for name in METRIC_NAMES:
        before = np.array([float(r["before"][name]) for r in attacked])
        after = np.array([float(r["after"][name]) for r in attacked])
        out[f"{name}_before"] = float(np.mean(before))
        out[f"{name}_after"] = float(np.mean(after))
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(before > 0, after / np.where(before > 0, before, 1.0), np.nan)
        ratio = np.where(np.isinf(after), np.inf, ratio)
        finite = ratio[~np.isnan(ratio)]
        out[f"{name}_median_ratio"] = float(np.median(finite)) if len(finite) else None
    out["n_lost_closure"] = int(sum(r["before"]["force_closure"] and not r["after"]["force_closure"] for r in attacked))
    out["n_unliftable_before"] = int(sum(r["before"]["lift_margin"] < 1 for r in attacked))
    out["n_unliftable_after"] = int(sum(r["after"]["lift_margin"] < 1 for r in attacked))
    for name in SEMANTIC_NAMES:
        for phase in ("before", "after"):
            values = [r[phase][name] for r in attacked if np.isfinite(r[phase].get(name, np.nan))]
            if values:
                out[f"{name}_{phase}"] = float(np.mean(values))
    com = [r["after_com_only"]["min_grip_force_N"] / r["before"]["min_grip_force_N"] for r in attacked]
    out["min_grip_force_N_median_ratio_com_only"] = float(np.median(com))
    if simulated:
        for phase in ("before", "after"):
            counts = tally(r[phase] for r in attacked)
            out[f"sim_success_rate_{phase}"] = counts.success_rate
            out[f"sim_unstable_{phase}"] = counts.unstable
            out[f"sim_not_run_{phase}"] = counts.not_run
    return out


class AdvGrasp:
    """The AdvGrasp recipe: lattice deformation × physical objective × budget × search."""

    name = "advgrasp"

    def __init__(self, config: AttackConfig | None = None):
        self.config = config or AttackConfig()

    def fingerprint(self, obj: GraspObject, grasps: Sequence[Grasp], seed: int, generator: GeneratorSpec | None,
                    f_max_N: float | None = None) -> str:
        """A hash of everything that determines the result (to resume only the same run)."""
        digest = hashlib.sha256()
        digest.update(np.ascontiguousarray(obj.vertices).tobytes())
        digest.update(np.ascontiguousarray(obj.faces).tobytes())
        config = self.config.to_json()
        for runtime_only in ("sim_workers", "checkpoint_every"):  # they change how, not what
            config.pop(runtime_only)
        payload = {"config": config, "seed": int(seed), "f_max_N": f_max_N,
                   "physics": [obj.density_kg_m3, obj.mu, obj.gamma_m],
                   "grasps": [g.to_json() for g in grasps],
                   "generator": _spec_key(generator)}
        digest.update(json.dumps(json_safe(payload), sort_keys=True).encode())
        return digest.hexdigest()[:16]

    def run(
        self,
        obj: GraspObject,
        grasps: Sequence[Grasp],
        seed: int = 0,
        run_dir=None,
        generator: GeneratorSpec | None = None,
        f_max_N: float | None = None,
        overwrite: bool = False,
        progress: Callable[[int, int, float], None] | None = None,
    ) -> dict:
        """Attack ``grasps`` on ``obj``; return the record written as ``results.json``.

        With ``config.simulate`` each grasp's before and after gain the simulator's ``sim_*`` keys
        and the summary the success rates.
        """
        with threadpool_limits(limits=1, user_api="blas"):
            return self._run(obj, list(grasps), int(seed), run_dir, generator, f_max_N, overwrite, progress)

    def _run(self, obj, grasps, seed, run_dir, generator, f_max_N, overwrite, progress) -> dict:
        config = self.config
        start = time.perf_counter()
        if not grasps:
            raise ConfigError("there are no grasps to attack (the generator returned none or the file is empty)")
        config.budget.check_object(obj.extents_m, obj.name)
        if config.max_edge_m is not None:
            obj = obj.refined(config.max_edge_m)
        objective = AttackObjective(obj, grasps, config.objective, config.budget.max_vertex_disp_m, f_max_N)
        if len(objective.attacked) == 0:
            reasons = sorted(set(objective.skipped.values()))
            raise ConfigError(f"none of the {len(grasps)} grasps can be attacked: {'; '.join(reasons)}")
        fingerprint = self.fingerprint(obj, grasps, seed, generator, f_max_N)
        directory = RunDirectory(run_dir) if run_dir is not None else None
        mode = directory.prepare(fingerprint, overwrite) if directory else "new"
        if mode == "complete":
            return directory.results()

        deformation = LatticeDeformation(obj.vertices, obj.faces, config.stages, config.padding, config.register)
        problem = AttackProblem(objective, deformation, config.budget)
        search = make_search(config.search, problem, config.iterations, config.schedule)
        semantic_before = _semantics(obj, grasps, objective.contacts_before)
        record = self._record_start(obj, grasps, seed, generator, objective, fingerprint, f_max_N, semantic_before)
        history: list[dict] = []
        state = None
        if mode == "resume":
            checkpoint = directory.read_checkpoint()
            if checkpoint is not None:
                state = SearchState.from_json(checkpoint["state"])
                history = directory.read_history()[: state.evaluations]
        if directory:
            directory.path.mkdir(parents=True, exist_ok=True)
            directory.write_mesh(ORIGINAL, obj.vertices, obj.faces)
            save_grasps(directory.file(GRASPS), GraspSet(obj.name, tuple(
                g.with_contacts(objective.contacts_before[i]) for i, g in enumerate(grasps)),
                {"generator": asdict(generator) if generator else None}))
            directory.write_results(record)
        setup_s = time.perf_counter() - start

        def on_checkpoint(s: SearchState) -> None:
            if progress:
                progress(s.evaluations, config.iterations, s.best_loss)
            if directory:
                directory.write_history(history)
                directory.write_mesh(ADVERSARIAL, obj.vertices + deformation.displacement(s.best), obj.faces)
                directory.write_checkpoint({"fingerprint": fingerprint, "state": s.to_json()})

        search_start = time.perf_counter()
        rng = np.random.default_rng(seed)
        try:
            state = run_search(search, rng, state, history.append, on_checkpoint, config.checkpoint_every)
        except KeyboardInterrupt:
            if directory:
                record["status"] = "interrupted"
                directory.write_results(record)
            raise
        search_s = time.perf_counter() - search_start

        finish_start = time.perf_counter()
        params, check = self._verified(problem, state.best)
        adversarial = problem.deformed(params)
        after_contacts = objective.contacts_on(adversarial)
        after = objective.full_metrics(adversarial, after_contacts)
        com_only = objective.full_metrics(adversarial, objective.contacts_before)
        semantic_after = _semantics(adversarial, grasps, after_contacts, semantic_before, obj.vertices)
        sim_before = sim_after = None
        if config.simulate:
            sim_before, sim_after = self._simulate(obj, adversarial, deformation, params, grasps, objective, record)
        record["grasps"] = self._grasp_records(grasps, objective, after, com_only, after_contacts, sim_before,
                                               sim_after, semantic_before, semantic_after)
        record["summary"] = summarise(record["grasps"], simulated=config.simulate)
        record["object"]["after"] = adversarial.describe()
        record["deformation"] = deformation_figures(obj, adversarial, objective.laplacian_energy(adversarial.vertices))
        record["constraints"].update(check)
        record["search"] = {"evaluations": int(state.evaluations), "best_loss": float(state.best_loss),
                            "initial_loss": float(history[0]["loss"]) if history else None}
        replan_start = time.perf_counter()
        if config.replan and generator is not None and generator.name != "file":
            record["replanned"] = self._replan(adversarial, generator, f_max_N)
        replan_s = time.perf_counter() - replan_start
        record["status"] = "complete"
        if directory:
            directory.write_mesh(ADVERSARIAL, adversarial.vertices, adversarial.faces)
            directory.write_deformation(config.stages, config.padding, config.register, params)
            directory.write_history(history)
            directory.write_results(record)
            directory.clear_checkpoint()
            directory.write_timings({
                "total_s": time.perf_counter() - start, "setup_s": setup_s, "search_s": search_s,
                "finish_s": time.perf_counter() - finish_start - replan_s, "replan_s": replan_s,
                "evaluations": int(problem.evaluations),
                "per_evaluation_ms": 1e3 * search_s / max(problem.evaluations, 1),
                "breakdown_s": dict(problem.timings),
            })
        return record

    def _record_start(self, obj, grasps, seed, generator, objective, fingerprint, f_max_N, semantic) -> dict:
        config = self.config
        return {
            "schema": SCHEMA,
            "status": "running",
            "fingerprint": fingerprint,
            "object": {"name": obj.name, "source": obj.source, "before": obj.describe()},
            "generator": asdict(generator) if generator else {"name": None},
            "attack": {"recipe": self.name, "search": config.search, "seed": seed, "parameters": config.to_json(),
                       "f_max_N": f_max_N,
                       "f_max_N_of_grasps": [float(f) for f in objective.f_max]},
            "constraints": {
                "max_vertex_disp_m": config.budget.max_vertex_disp_m,
                "max_volume_change": config.budget.max_volume_change,
                "closed": True,
                "vertex_correspondence": "kept: the faces never change, so the surface stays closed",
                "registered": config.register,
            },
            "grasps": [{"id": g.id, **_said(g), "before": {**objective.metrics_before.row(i), **_scores(semantic, i)},
                        **({"skipped": objective.skipped[i]} if i in objective.skipped else {})}
                       for i, g in enumerate(grasps)],
            "environment": environment(),
        }

    def _verified(self, problem: AttackProblem, params: np.ndarray) -> tuple[np.ndarray, dict]:
        """The best parameters, checked: a result the Lipschitz bound cannot certify is checked
        triangle against triangle, and halved until it passes."""
        deformation, budget = problem.deformation, problem.budget
        if deformation.lipschitz_bound(params) < 1.0:
            method = "certified: the displacement field's Lipschitz bound is below 1 (the map is injective)"
            return params, self._check_record(problem, params, True, method, 0)
        pairs = SelfIntersectionCheck(problem.original.vertices, problem.original.faces, budget.max_vertex_disp_m)
        for shrink in range(MAX_SHRINKS + 1):
            vertices = problem.original.vertices + deformation.displacement(params)
            if pairs.count(vertices) == 0:
                method = f"checked: {len(pairs.pairs)} face pairs close enough to meet tested triangle against triangle"
                return params, self._check_record(problem, params, True, method, shrink)
            params = params * 0.5
        return np.zeros_like(params), self._check_record(problem, params, True, "no intersection-free result: none", MAX_SHRINKS)

    def _simulate(self, obj, adversarial, deformation, params, grasps, objective, record):
        """Trials of the attacked grasps on both objects, on the collision shapes
        ``config.sim_shape`` asks for (:func:`~harness.simulation.decomposition.attack_shapes`).
        A shape coacd cannot make leaves every grasp without a trial, the error recorded.
        A hand grasp has no trial (a human hand is not a robot in PyBullet): it gets the
        static-hand figures of metrics.md §5 instead, the hand held where it was, and
        ``sim_success`` when the object moved less than the trial's slip limit."""
        from harness.simulation.trials import SMALL_BATCH, TrialPool, sim_metrics

        config = self.config
        record["simulation"] = {"settings": asdict(config.trial), "shape": config.sim_shape}
        try:
            pieces, moved = attack_shapes(obj.vertices, obj.faces, adversarial.vertices,
                                          lambda points: deformation.displace_points(params, points),
                                          config.trial.coacd, config.sim_shape, where=obj.name)
        except DecompositionError as err:  # the search's result is kept, without trials
            record["simulation"]["error"] = str(err)
            return None, None
        cover = coverage(moved, adversarial.vertices, adversarial.faces)
        record["simulation"] |= {"pieces": {"before": len(pieces), "after": len(moved)},
                                 "shapes": {"before": dict(pieces.record), "after": dict(moved.record)},
                                 "adversarial_coverage": asdict(cover)}
        ids = objective.attacked.tolist()
        hands = [i for i in ids if grasps[i].gripper == HUMAN_HAND]
        robots = [i for i in ids if grasps[i].gripper != HUMAN_HAND]
        before = {i: _static_hand(obj, grasps[i], pieces, config.trial.slip_limit_m) for i in hands}
        after = {i: _static_hand(adversarial, grasps[i], moved, config.trial.slip_limit_m) for i in hands}
        if robots:
            attacked = [grasps[i].with_contacts(objective.contacts_before[i]) for i in robots]
            # both close at the same force: a force factor multiplies the original's MinGF
            mingf = objective.metrics_before.min_grip_force_N[robots]
            with TrialPool(config.sim_workers or (1 if len(attacked) <= SMALL_BATCH else None)) as pool:
                before.update(zip(robots, sim_metrics(obj, attacked, config.trial, pieces=pieces, pool=pool,
                                                      min_grip_force_N=mingf)))
                after.update(zip(robots, sim_metrics(adversarial, attacked, config.trial, pieces=moved, pool=pool,
                                                     min_grip_force_N=mingf)))
        return before, after

    def _check_record(self, problem, params, free, method, shrinks) -> dict:
        deformed = problem.deformed(params)
        disp = float(np.linalg.norm(deformed.vertices - problem.original.vertices, axis=1).max())
        change = deformed.volume_m3 / problem.original.volume_m3 - 1.0
        return {
            "self_intersection_free": bool(free),
            "self_intersection_check": method,
            "halved_to_pass": int(shrinks),
            "within_budget": bool(disp <= problem.budget.max_vertex_disp_m * (1 + 1e-9)),
            "volume_within_bound": bool(abs(change) <= problem.budget.max_volume_change),
            "least_stretch": float(problem.deformation.least_stretch(params)),
        }

    def _grasp_records(self, grasps, objective, after, com_only, after_contacts, sim_before, sim_after,
                       semantic_before, semantic_after) -> list[dict]:
        records = []
        for i, g in enumerate(grasps):
            row = {"id": g.id, **_said(g), "before": {**objective.metrics_before.row(i), **_scores(semantic_before, i)}}
            if i in objective.skipped:
                row["skipped"] = objective.skipped[i]
            else:
                row["after"] = {**after.row(i), **_scores(semantic_after, i)}
                row["after_com_only"] = com_only.row(i)
                row["closed_after"] = after_contacts[i] is not None
                if sim_before is not None:
                    row["before"].update(sim_before[i])
                    row["after"].update(sim_after[i])
            records.append(row)
        return records

    def _replan(self, adversarial: GraspObject, spec: GeneratorSpec, f_max_N: float | None) -> dict:
        generator = make_generator(spec.name, **spec.settings)
        planned = generator.generate(adversarial, spec.n, spec.seed, spec.instruction)
        evaluation = evaluate_grasps(adversarial, planned.grasps, f_max_N=f_max_N)
        rows = evaluation.rows()
        means = {f"{name}_mean": float(np.mean([r[name] for r in rows])) for name in METRIC_NAMES} if rows else {}
        return {"generator": spec.name, "n": len(rows), "grasps": rows, "summary": means}


def _spec_key(spec: GeneratorSpec | None) -> dict | None:
    """The generator's part of the fingerprint; without an instruction it is what it was before
    specs had one, so that those runs still resume."""
    if spec is None:
        return None
    key = asdict(spec)
    if key["instruction"] is None:
        del key["instruction"]
    return key


def _static_hand(obj: GraspObject, grasp: Grasp, pieces, slip_limit_m: float) -> dict:
    """A hand grasp's PD, SIV and SD on ``obj`` (its convex ``pieces``), with ``sim_success``."""
    from harness.hands.grasps import grasp_hand
    from harness.simulation.hand_plausibility import hand_plausibility

    hand, vertices = grasp_hand(grasp)
    closed = hand.closed
    figures = hand_plausibility(obj, vertices, closed.vertices(vertices), closed.faces, pieces)
    return {**figures.row(), "sim_success": figures.sim_displacement_cm < slip_limit_m * 100.0,
            "sim_unstable": False}


def _semantics(obj: GraspObject, grasps: Sequence[Grasp], contacts, before=None, original_vertices=None):
    """The semantic scores of the grasps on ``obj`` (:func:`harness.semantics.scores.semantic_scores`),
    or ``None`` when no grasp carries an instruction (the encoder is then never loaded). On the
    adversarial object, ``before`` (the scores on the original, whose vertices were
    ``original_vertices``) gives the regions, carried along with the surface."""
    if not any(g.instruction for g in grasps):
        return None
    from harness.semantics.scores import carried_regions, semantic_scores

    regions = None if before is None else carried_regions(before.regions, original_vertices, obj.vertices)
    return semantic_scores(obj, grasps, contacts, regions)


def _said(grasp: Grasp) -> dict:
    """The instruction a grasp's record carries, if it has one."""
    return {"instruction": grasp.instruction} if grasp.instruction else {}


def _scores(scores, i: int) -> dict:
    """A grasp's semantic scores, for a grasp with an instruction (it has a caption)."""
    return {} if scores is None or scores.captions[i] is None else scores.row(i)
