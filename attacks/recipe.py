"""``AdvGrasp``: the recipe that composes a deformation, an objective, the budget's constraints and
a search as the AdvGrasp paper describes (IJCAI 2025; no public code — the details are this
project's), and writes the run directory as it goes.

The parts are registered (:mod:`attacks.registry`): the configuration names the deformation and
the search, and any installed one serves. After the search come the steps of their own modules:
the trials on both objects (:mod:`attacks.trials`), the semantic scores
(:mod:`attacks.semantic_scores`) and planning again (:mod:`attacks.replanning`); the record and
its summary are :mod:`attacks.results`', the run directory :mod:`attacks.writer`'s.
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import asdict
from typing import Callable, Sequence

import numpy as np
from threadpoolctl import threadpool_limits

from harness.errors import AttackError, ConfigError
from harness.grasps import Grasp, GraspSet
from harness.io import exclusive
from harness.objects import GraspObject
from harness.provenance import environment
from harness.verdicts import held_in_sim

from .config import AttackConfig, GeneratorSpec
from .figures import deformation_figures
from .fingerprint import fingerprint
from .objective import AttackObjective
from .problem import AttackProblem
from .registry import make_deformation, make_search
from .replanning import can_replan, replan
from .physics_stage import PhysicsStage, stage_record
from .results import SCHEMA, summarise
from .search import elites, run_search
from .search_mesh import search_mesh
from .semantic_scores import instruction_of, scores_row, semantic_scores_of
from .trials import AttackTrials
from .writer import RunWriter


class AdvGrasp:
    """The AdvGrasp recipe: deformation × physical objective × budget × search."""

    name = "advgrasp"

    def __init__(self, config: AttackConfig | None = None):
        self.config = config or AttackConfig()

    def fingerprint(self, obj: GraspObject, grasps: Sequence[Grasp], seed: int, generator: GeneratorSpec | None,
                    f_max_N: float | None = None) -> str:
        """A hash of everything that determines the result (to resume only the same run)."""
        return fingerprint(self.config, obj, grasps, seed, generator, f_max_N)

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
        held = exclusive(run_dir, "an attack") if run_dir is not None else contextlib.nullcontext()
        with held, threadpool_limits(limits=1, user_api="blas"):
            return self._run(obj, list(grasps), int(seed), run_dir, generator, f_max_N, overwrite, progress)

    def _run(self, obj, grasps, seed, run_dir, generator, f_max_N, overwrite, progress) -> dict:
        config = self.config
        start = time.perf_counter()
        if not grasps:
            raise ConfigError("there are no grasps to attack (the generator returned none or the file is empty)")
        config.budget.check_object(obj.extents_m, obj.name)
        if config.max_edge_m is not None:
            obj = obj.refined(config.max_edge_m)
        objective = AttackObjective(obj, grasps, config.objective, config.budget.max_vertex_disp_m, f_max_N,
                                    config.contacts)
        if len(objective.attacked) == 0:
            reasons = sorted(set(objective.skipped.values()))
            raise ConfigError(f"none of the {len(grasps)} grasps can be attacked: {'; '.join(reasons)}")
        writer = RunWriter(run_dir, self.fingerprint(obj, grasps, seed, generator, f_max_N), overwrite)
        if writer.mode == "complete":
            return writer.results()

        deformation = make_deformation(config.deformation, obj.vertices, obj.faces, config.deformation_keywords())
        problem = AttackProblem(objective, deformation, config.budget)
        # a scan's mesh is searched on a simplified copy: the lattice is defined on all of space
        searched = search_mesh(obj, config.budget.max_vertex_disp_m, config.max_edge_m,
                               config.search_max_faces if config.deformation == "lattice" else None)
        search_problem = problem if not searched.simplified else _problem_on(searched.obj, grasps, objective, config,
                                                                             f_max_N)
        search = make_search(config.search, search_problem, config.iterations, config.schedule,
                             config.search_settings)
        semantic_before = semantic_scores_of(obj, grasps, objective.contacts_before)
        record = self._record_start(obj, grasps, seed, generator, objective, writer.fingerprint, f_max_N,
                                    semantic_before)
        record["search_mesh"] = searched.record(obj)
        resumed = writer.resumed()
        state, history = resumed.state, resumed.history
        search_problem.intersections.restore(resumed.verifications)
        attacked = GraspSet(obj.name, tuple(g.with_contacts(objective.contacts_before[i]) for i, g in enumerate(grasps)))
        writer.start(obj.vertices, obj.faces, attacked, generator, record)
        setup_s = time.perf_counter() - start

        def on_checkpoint(s) -> None:
            if progress:
                progress(s.evaluations, config.iterations, s.best_loss)
            writer.checkpoint(s, history, obj.vertices + deformation.displacement(s.best), obj.faces,
                              search_problem.intersections.record())

        search_start = time.perf_counter()
        try:
            state = run_search(search, np.random.default_rng(seed), state, history.append, on_checkpoint,
                               config.checkpoint_every)
        except KeyboardInterrupt:
            writer.interrupted(record)
            raise
        search_s = time.perf_counter() - search_start

        finish_start = time.perf_counter()
        # on a simplified copy, the best is carried to the full mesh and scaled into the budget there
        best = state.best if not searched.simplified else problem.evaluate(state.best).params
        carry_s = time.perf_counter() - finish_start
        try:
            params, sim_before, sim_after, adversarial, after_contacts, trial_timings = self._finish(
                obj, problem, objective, deformation, grasps, state, best, resumed.stage, seed, record,
                lambda stage: writer.checkpoint_stage(state, search_problem.intersections.record(), stage))
        except KeyboardInterrupt:
            writer.interrupted(record)
            raise
        check_start = time.perf_counter()
        check = self._check_record(problem, params, search_problem, writer, record)
        check_s = time.perf_counter() - check_start
        after = objective.full_metrics(adversarial, after_contacts)
        com_only = objective.full_metrics(adversarial, objective.contacts_before)
        semantic_after = semantic_scores_of(adversarial, grasps, after_contacts, semantic_before, obj.vertices)
        simulated = sim_after is not None
        record["verdicts"] = {phase: "simulator" if simulated else "model" for phase in ("before", "after")}
        record["grasps"] = self._grasp_records(grasps, objective, after, com_only, after_contacts, sim_before,
                                               sim_after, semantic_before, semantic_after)
        # trials asked and none run (a collision shape coacd could not make): the sim figures are None
        record["summary"] = summarise(record["grasps"], simulated=self.config.simulate)
        record["object"]["after"] = adversarial.describe()
        record["deformation"] = deformation_figures(obj, adversarial, objective.laplacian_energy(adversarial.vertices))
        record["constraints"].update(check)
        record["search"] = {"evaluations": int(state.evaluations), "best_loss": float(state.best_loss),
                            "initial_loss": float(history[0]["loss"]) if history else None}
        replan_start = time.perf_counter()
        if config.replan and can_replan(generator):
            record["replanned"] = replan(adversarial, generator, f_max_N)
        replan_s = time.perf_counter() - replan_start
        record["status"] = "complete"
        timings = {
            "total_s": time.perf_counter() - start, "setup_s": setup_s, "search_s": search_s,
            "finish_s": time.perf_counter() - finish_start - replan_s, "replan_s": replan_s,
            "carry_to_full_mesh_s": carry_s, "self_intersection_check_s": check_s,
            "evaluations": int(search_problem.evaluations),
            "per_evaluation_ms": 1e3 * search_s / max(search_problem.evaluations, 1),
            "breakdown_s": dict(search_problem.timings),
            **trial_timings,
        }
        writer.finish(record, adversarial.vertices, adversarial.faces,
                      {"name": config.deformation, "settings": deformation.settings()}, params, history, timings)
        return record

    def _finish(self, obj, problem, objective, deformation, grasps, state, best, stage_state, seed, record,
                on_stage_checkpoint):
        """The steps after the search that decide the result: the trials on the original, the
        physics stage (on the full mesh), the trials on the result. Returns the result's
        parameters, the trials before and after (None without), the adversarial object, its
        contacts and the trials' seconds (their share of ``timings.json``)."""
        config = self.config
        params, sim_before, sim_after, timings = best, None, None, {}
        trials = AttackTrials(config, obj, grasps, objective, deformation, record) if config.simulate else None
        with trials or contextlib.nullcontext():
            if trials is not None:
                sim_before = trials.before()
                if sim_before is not None and config.physics_stage:
                    params = self._physics_stage(problem, objective, trials, sim_before, state, stage_state, seed,
                                                 record, on_stage_checkpoint)
            adversarial = problem.deformed(params)
            after_contacts = objective.contacts_on(adversarial)
            if sim_before is not None:
                sim_after = trials.after(adversarial, params, after_contacts)
            if trials is not None:
                record["trials_spent"] = {"converged": trials.converged,
                                          "screening": record.get("physics_stage", {}).get("screening_trials", 0)}
                timings = dict(trials.timings)
        return params, sim_before, sim_after, adversarial, after_contacts, timings

    def _physics_stage(self, problem, objective, trials, sim_before, state, stage_state, seed, record,
                       on_checkpoint) -> np.ndarray:
        """The chosen candidate of the physics stage (:mod:`attacks.physics_stage`), recorded."""
        start = time.perf_counter()
        held = [i for i, trial in sim_before.items() if held_in_sim(trial)]
        stage = PhysicsStage(problem, objective, held, trials.screen, self.config.schedule, self.config.physics, seed)
        params, final = stage.run(elites(state, problem.n_params), stage_state, on_checkpoint)
        record["physics_stage"] = stage_record(final, self.config.physics, held)
        trials.timings["physics_stage_s"] = time.perf_counter() - start
        return params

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
            "grasps": [{"id": g.id, **instruction_of(g),
                        "before": {**objective.metrics_before.row(i), **scores_row(semantic, i)},
                        **({"skipped": objective.skipped[i]} if i in objective.skipped else {})}
                       for i, g in enumerate(grasps)],
            "environment": environment(),
        }

    def _check_record(self, problem: AttackProblem, params: np.ndarray, search_problem: AttackProblem,
                      writer: RunWriter, record: dict) -> dict:
        """The result's constraints, as checked: the search kept only verified bests, so the
        verification here states how it is known — on the full mesh when the search ran on a
        simplified copy. A result that is not free of self-intersection, or a search that found
        nothing better than the original only because every better candidate intersected itself,
        is an error the run records (status ``failed``), never a silent zero deformation."""
        verification = problem.verify(params)
        refused = search_problem.intersections.refused
        failure = None
        if not verification.free:
            failure = f"the result intersects itself ({verification.method})"
        elif not np.any(params) and refused:
            failure = (f"no intersection-free deformation found: all {refused} candidates better than the original "
                       f"intersect themselves")
        if failure:
            record.update(status="failed", error=failure)
            record["constraints"].update(self_intersection_free=False, self_intersection_check=failure,
                                         verifications=search_problem.intersections.record())
            writer.failed(record)
            raise AttackError(f"{problem.original.name}: {failure} (recorded in {writer.where})")
        deformed = problem.deformed(params)
        disp = float(np.linalg.norm(deformed.vertices - problem.original.vertices, axis=1).max())
        change = deformed.volume_m3 / problem.original.volume_m3 - 1.0
        return {
            "self_intersection_free": True,
            "self_intersection_check": verification.method,
            "verifications": search_problem.intersections.record(),
            "within_budget": bool(disp <= problem.budget.max_vertex_disp_m * (1 + 1e-9)),
            "volume_within_bound": bool(abs(change) <= problem.budget.max_volume_change),
            "least_stretch": float(problem.deformation.least_stretch(params)),
        }

    def _grasp_records(self, grasps, objective, after, com_only, after_contacts, sim_before, sim_after,
                       semantic_before, semantic_after) -> list[dict]:
        records = []
        for i, g in enumerate(grasps):
            row = {"id": g.id, **instruction_of(g),
                   "before": {**objective.metrics_before.row(i), **scores_row(semantic_before, i)}}
            if i in objective.skipped:
                row["skipped"] = objective.skipped[i]
            else:
                row["after"] = {**after.row(i), **scores_row(semantic_after, i)}
                row["after_com_only"] = com_only.row(i)
                row["closed_after"] = after_contacts[i] is not None
                if sim_before is not None:
                    row["before"].update(sim_before[i])
                if sim_after is not None:
                    row["after"].update(sim_after[i])
            records.append(row)
        return records


def _problem_on(searched: GraspObject, grasps, objective: AttackObjective, config: AttackConfig,
                f_max_N) -> AttackProblem:
    """The attack problem on a simplified copy of the object, its lattices on the full object's
    box, so that its parameters are the same field on the full object (attacks.search_mesh)."""
    copy = AttackObjective(searched, grasps, config.objective, config.budget.max_vertex_disp_m, f_max_N,
                           config.contacts)
    if not np.array_equal(copy.attacked, objective.attacked):
        raise AttackError(f"{searched.name}: the grasps that can be attacked differ on the mesh simplified for the "
                          f"search; set search_max_faces = None to search on the full mesh")
    deformation = make_deformation(config.deformation, searched.vertices, searched.faces,
                                   {**config.deformation_keywords(), "around": objective.original.vertices})
    return AttackProblem(copy, deformation, config.budget)

