"""Attack runs end to end: the run directory, validity of every returned mesh, determinism,
resuming, skipped grasps and bad input."""

import csv
import json
from dataclasses import replace

import numpy as np
import pytest
import trimesh

from console import advgrasp
from attacks.constraints import Budget
from attacks.intersection import SelfIntersectionCheck
from attacks import AdvGrasp, AnnealingSchedule, AttackConfig, GeneratorSpec
from attacks.schedule import TEMPERATURE_LEVELS
from harness.errors import ConfigError
from harness.generation import make_generator
from harness.io import json_safe
from harness.grasps import Contacts, GraspSet, save_grasps
from harness.objects import load_object
from harness.physics import METRIC_NAMES
from harness.cli.attack import print_summary
from harness.simulation import decomposition
from harness.simulation.decomposition import CoacdSettings, DecompositionError
from harness.simulation.settings import TrialSettings
from harness.verdicts import tally

SPEC = GeneratorSpec("antipodal", {}, 5, 0)


@pytest.fixture(scope="module")
def mug():
    obj = load_object("mug")
    return obj, list(make_generator("antipodal").generate(obj, 5, 0).grasps)


def as_attacked(obj):
    """The object as the attack works on it: its faces split to the default largest edge."""
    return obj.refined(AttackConfig().max_edge_m)


def attack(obj, grasps, run_dir, **config):
    config.setdefault("iterations", 60)
    config.setdefault("replan", False)
    config.setdefault("simulate", False)
    return AdvGrasp(AttackConfig(**config)).run(obj, grasps, 0, run_dir, SPEC)


def test_run_directory_and_results(mug, tmp_path):
    obj, grasps = mug
    attack(obj, grasps, tmp_path / "run", replan=True)
    files = {p.name for p in (tmp_path / "run").iterdir()}
    assert files == {"results.json", "original.obj", "adversarial.obj", "deformation.npz", "grasps.json",
                     "history.csv", "timings.json"}
    stored = json.loads((tmp_path / "run" / "results.json").read_text())
    assert stored["schema"] == "advgrasp.run/1" and stored["status"] == "complete"
    assert stored["attack"]["recipe"] == "advgrasp" and stored["attack"]["seed"] == 0
    assert stored["attack"]["parameters"]["budget"]["max_vertex_disp_m"] == 0.002
    assert set(stored["deformation"]) >= {"chamfer_m", "hausdorff_m", "mean_vertex_disp_m", "max_vertex_disp_m",
                                          "volume_change", "com_shift_m", "laplacian_energy"}
    for g in stored["grasps"]:
        assert set(g["before"]) == set(METRIC_NAMES) and set(g["after"]) == set(METRIC_NAMES)
    for name in METRIC_NAMES:
        if name == "force_closure":
            assert {"force_closure_rate_before", "force_closure_rate_after"} <= set(stored["summary"])
        else:
            assert {f"{name}_median_before", f"{name}_median_after", f"{name}_median_ratio"} <= set(stored["summary"])
    assert not any(key.endswith("_s") or "time" in key for key in stored["summary"])  # figures only
    assert stored["replanned"]["n"] > 0 and stored["environment"]["packages"]["numpy"]
    assert "per_evaluation_ms" in json.loads((tmp_path / "run" / "timings.json").read_text())
    original = trimesh.load(tmp_path / "run" / "original.obj", process=False)
    adversarial = trimesh.load(tmp_path / "run" / "adversarial.obj", process=False)
    assert np.array_equal(original.faces, adversarial.faces)  # same vertex order
    obj = as_attacked(obj)
    assert np.allclose(original.vertices, obj.vertices, atol=1e-12)
    assert original.volume == pytest.approx(load_object("mug").volume_m3, rel=1e-9)  # the same surface
    history = (tmp_path / "run" / "history.csv").read_text().splitlines()
    assert len(history) == 61 and history[0].startswith("evaluation,")
    # the stored deformation moves the original onto the adversarial mesh
    from attacks.run_directory import RunDirectory

    deformation, params = RunDirectory(tmp_path / "run").read_deformation(obj.vertices, obj.faces)
    assert np.allclose(deformation.displace_points(params, obj.vertices), adversarial.vertices, atol=1e-9)


@pytest.mark.parametrize("search", ["annealing", "random", "noise"])
@pytest.mark.parametrize("budget", [0.001, 0.005])
def test_every_returned_mesh_is_closed_intersection_free_and_within_budget(mug, tmp_path, search, budget):
    obj, grasps = mug
    attack(obj, grasps, tmp_path / "run", search=search, budget=Budget(budget), iterations=40)
    mesh = trimesh.load(tmp_path / "run" / "adversarial.obj", process=False)
    obj = as_attacked(obj)
    assert mesh.is_watertight and mesh.is_winding_consistent
    displacement = np.linalg.norm(mesh.vertices - obj.vertices, axis=1)
    assert displacement.max() <= budget * (1 + 1e-9)
    assert abs(mesh.volume / obj.volume_m3 - 1) <= 0.05
    # an independent check, triangle against triangle, of every pair that could meet
    assert SelfIntersectionCheck(obj.vertices, obj.faces).count(mesh.vertices) == 0


def test_same_seed_same_result_bit_for_bit(mug, tmp_path):
    obj, grasps = mug
    attack(obj, grasps, tmp_path / "a")
    attack(obj, grasps, tmp_path / "b")
    for name in ("results.json", "adversarial.obj", "history.csv"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name


def test_an_interrupted_run_resumes_to_the_same_result(mug, tmp_path):
    obj, grasps = mug
    attack(obj, grasps, tmp_path / "whole", iterations=80, checkpoint_every=20)

    def stop_at_forty(done, total, best):
        if done == 40:
            raise KeyboardInterrupt

    recipe = AdvGrasp(AttackConfig(iterations=80, checkpoint_every=20, replan=False, simulate=False))
    with pytest.raises(KeyboardInterrupt):
        recipe.run(obj, grasps, 0, tmp_path / "cut", SPEC, progress=stop_at_forty)
    assert json.loads((tmp_path / "cut" / "results.json").read_text())["status"] == "interrupted"
    assert (tmp_path / "cut" / "checkpoint.json").is_file()
    recipe.run(obj, grasps, 0, tmp_path / "cut", SPEC)
    for name in ("results.json", "adversarial.obj", "history.csv"):
        assert (tmp_path / "whole" / name).read_bytes() == (tmp_path / "cut" / name).read_bytes(), name
    assert not (tmp_path / "cut" / "checkpoint.json").exists()


def test_a_finished_run_is_not_redone_and_another_configuration_is_refused(mug, tmp_path):
    obj, grasps = mug
    first = attack(obj, grasps, tmp_path / "run")
    assert attack(obj, grasps, tmp_path / "run") == json.loads((tmp_path / "run" / "results.json").read_text())
    # the first run returns its record before JSON encoding (an infinite MinGF is inf, null in the file)
    assert json_safe(first["summary"]) == json.loads((tmp_path / "run" / "results.json").read_text())["summary"]
    with pytest.raises(ConfigError, match="another configuration"):
        attack(obj, grasps, tmp_path / "run", iterations=61)


def test_grasps_not_in_force_closure_are_skipped_and_recorded(mug, tmp_path):
    obj, grasps = mug
    c = grasps[0].contacts  # both fingers on the same spot: no force closure
    one_side = Contacts(c.points[[0, 0]], c.normals[[0, 0]], [0, 1])
    bad = type(grasps[0])(id="one-sided", gripper="their-gripper", pose=grasps[0].pose, contacts=one_side)
    record = AdvGrasp(AttackConfig(iterations=20, replan=False, simulate=False)).run(obj, grasps + [bad], 0, None, SPEC, f_max_N=70.0)
    skipped = [g for g in record["grasps"] if "skipped" in g]
    assert [g["id"] for g in skipped] == ["one-sided"] and "force closure" in skipped[0]["skipped"]
    assert record["summary"]["n_skipped"] == 1 and record["summary"]["n_attacked"] == len(grasps)
    with pytest.raises(ConfigError, match="none of the 1 grasps can be attacked"):
        AdvGrasp(AttackConfig(iterations=20, simulate=False)).run(obj, [bad], 0, None, SPEC, f_max_N=70.0)
    with pytest.raises(ConfigError, match="no grasps to attack"):
        AdvGrasp(AttackConfig(iterations=20, simulate=False)).run(obj, [], 0, None, SPEC)


def test_planning_again_keeps_the_generators_instruction(mug, monkeypatch):
    obj, grasps = mug
    said = []

    class Listener:
        def generate(self, obj, n, seed, instruction=None):
            said.append(instruction)
            return make_generator("antipodal").generate(obj, n, seed)

    monkeypatch.setattr("attacks.replanning.make_generator", lambda name, **settings: Listener())
    spec = GeneratorSpec("antipodal", {}, 3, 0, instruction="pinch the top")
    record = AdvGrasp(AttackConfig(iterations=10, simulate=False)).run(obj, grasps, 0, None, spec)
    assert said == ["pinch the top"] and record["replanned"]["n"] == 3


def test_the_centre_of_mass_part_is_reported_apart(mug, tmp_path):
    obj, grasps = mug
    record = attack(obj, grasps, tmp_path / "run")
    assert all("after_com_only" in g for g in record["grasps"])
    com = record["summary"]["min_grip_force_N_median_ratio_com_only"]
    assert 0.5 < com < 2.0
    from attacks.objective_settings import ObjectiveSettings

    only = attack(obj, grasps, tmp_path / "com", objective=ObjectiveSettings(centre_of_mass_only=True))
    after = [g["after"] for g in only["grasps"]]
    com_only = [g["after_com_only"] for g in only["grasps"]]
    assert after == com_only  # an attack that moves only the centre of mass keeps the contacts


def test_the_lift_margin_objective_is_a_log_hinge_at_one(mug):
    from attacks.objective import AttackObjective
    from attacks.objective_settings import ObjectiveSettings

    obj, grasps = mug
    objective = AttackObjective(obj, grasps, ObjectiveSettings(lift_metric="lift_margin"), 0.002)
    before = objective.lift_before  # the lift margins F_max / MinGF
    mingf = objective.metrics_before.min_grip_force_N[objective.attacked]
    assert before == pytest.approx(objective.f_max[objective.attacked] / mingf)
    assert np.all(before > 1)  # the mug's grasps lift it with margin to spare
    assert objective._lift_ratio(before) == pytest.approx(np.ones(len(before)))
    assert objective._lift_ratio(np.sqrt(before)) == pytest.approx(np.full(len(before), 0.5))  # half the log margin
    for unliftable in (1.0, 0.3, 0.0):  # at F_max, past it, broken outright: nothing left to gain
        assert np.all(objective._lift_ratio(np.full(len(before), unliftable)) == 0.0)
    original = objective.evaluate(objective.deformed(obj.vertices))
    assert original.lift_ratio == pytest.approx(np.ones(len(before))) and original.loss == pytest.approx(3.0)


def test_floors_stop_a_grasp_earning_past_its_margin(mug):
    """A floored ratio counts as the floor, the rest as they are; the floors are ratios in [0, 1)."""
    from attacks.objective import AttackObjective
    from attacks.objective_settings import ObjectiveSettings

    obj, grasps = mug
    v = obj.vertices
    bent = obj.vertices + 0.002 * np.sin(v[:, [1, 2, 0]] / 0.02)  # a smooth 2 mm ripple
    raw = AttackObjective(obj, grasps, ObjectiveSettings(), 0.002)
    value = raw.evaluate(raw.deformed(bent))
    # floors half-way to the largest ratio: the ratios below them (the ripple breaks some grasps: 0) are lifted
    floors = 0.5 * float(value.lift_ratio.max()), 0.5 * float(value.stability_ratio.max())
    assert min(floors) > 0
    floored = AttackObjective(obj, grasps, ObjectiveSettings(lift_floor=floors[0], stability_floor=floors[1]), 0.002)
    clipped = floored.evaluate(floored.deformed(bent))
    assert clipped.lift_ratio == pytest.approx(np.maximum(value.lift_ratio, floors[0]))
    assert clipped.stability_ratio == pytest.approx(np.maximum(value.stability_ratio, floors[1]))
    assert clipped.loss > value.loss  # some ratios lay below their floors
    assert clipped.loss == pytest.approx(2 * clipped.lift_ratio.mean() + clipped.stability_ratio.mean()
                                         + clipped.smoothness_term)
    for bad in ({"lift_floor": 1.0}, {"stability_floor": -0.1}):
        with pytest.raises(ConfigError, match="floors"):
            ObjectiveSettings(**bad)


@pytest.mark.slow
def test_annealing_beats_random_search_at_the_same_evaluation_count(tmp_path):
    obj = load_object("tomato_soup_can")
    grasps = list(make_generator("antipodal").generate(obj, 6, 0).grasps)
    losses = {}
    for search in ("annealing", "random"):
        record = AdvGrasp(AttackConfig(iterations=400, search=search, replan=False, simulate=False)).run(obj, grasps, 0, None, SPEC)
        losses[search] = record["search"]["best_loss"]
        assert record["search"]["best_loss"] < record["search"]["initial_loss"]
    assert losses["annealing"] < losses["random"]


@pytest.mark.parametrize("iterations", [60, 130])
def test_annealing_cools_over_the_whole_run_whatever_its_length(mug, tmp_path, iterations):
    """By default T falls through the same 50 levels in a run of any length, so a long run is not
    frozen for its second half; a set ``moves_per_temperature`` is kept."""
    schedule = AnnealingSchedule()
    for moves, levels in ((None, TEMPERATURE_LEVELS), (40, -(-iterations // 40))):
        run_dir = tmp_path / f"moves-{moves}"
        obj, grasps = mug  # two grasps: the schedule does not depend on them
        attack(obj, grasps[:2], run_dir, iterations=iterations, schedule=replace(schedule, moves_per_temperature=moves))
        with open(run_dir / "history.csv") as f:
            temperatures = [float(row["temperature"]) for row in csv.DictReader(f)]
        assert len(temperatures) == iterations
        assert len(set(temperatures[1:])) == levels
        assert temperatures[-1] == pytest.approx(schedule.initial_temperature * schedule.cooling ** (levels - 1))


def run_cli(*args):
    return advgrasp(*args)


def test_attack_cli_bad_input(tmp_path):
    empty = tmp_path / "empty.json"
    save_grasps(empty, GraspSet("mug", ()))
    cases = {
        "budget 0": (["--budget-m", "0"], "budget must be > 0"),
        "too small": (["--budget-m", "0.03"], "too small"),
        "no grasps": (["--grasps", str(empty)], "no grasps to attack"),
        "unknown search": (["--search", "genetic"], "unknown search 'genetic'; installed:"),
        "unknown shape": (["--sim-shape", "fresh"], "invalid choice"),
        "no solver iterations": (["--solver-iterations", "0"], "--solver-iterations must be at least 1, not 0"),
    }
    for label, (extra, message) in cases.items():
        result = run_cli("attack", "mug", "--generator", "antipodal", "-n", "3", "--iterations", "5",
                         "-o", str(tmp_path / label.replace(" ", "_")), *extra)
        assert result.returncode == 2, label
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and message in lines[0] and "Traceback" not in result.stderr, (label, lines)


def test_a_collision_shape_coacd_cannot_make_costs_the_trials_not_the_attack(mug, tmp_path, monkeypatch, capsys):
    """coacd failing on the adversarial mesh after the search: the run completes with its
    metrics, the grasps have no trial, and the error is recorded and printed."""
    obj, grasps = mug

    def refuse(vertices, faces, settings, where):
        raise DecompositionError(f"{where}: coacd failed on it (exit status -11: no message)")

    monkeypatch.setattr(decomposition, "run_coacd", refuse)
    record = attack(obj, grasps[:3], tmp_path / "run", iterations=20, simulate=True, sim_workers=1,
                    sim_shape="decomposed", trial=TrialSettings(coacd=CoacdSettings(threshold=0.5)))
    assert record["status"] == "complete" and "coacd failed on it" in record["simulation"]["error"]
    attacked = [g for g in record["grasps"] if "after" in g]
    assert attacked and not any("sim_success" in g[phase] for g in attacked for phase in ("before", "after"))
    assert record["summary"]["sim_success_rate_after"] is None and record["summary"]["min_grip_force_N_median_after"] > 0
    assert json.loads((tmp_path / "run" / "results.json").read_text())["status"] == "complete"
    print_summary(record, str(tmp_path / "run"))
    assert "no trials in simulation: mug: coacd failed on it" in capsys.readouterr().out


def test_attack_cli_writes_and_resumes(tmp_path):
    args = ["attack", "mug", "--generator", "antipodal", "-n", "3", "--iterations", "30", "--no-replan",
            "--no-sim", "-o", str(tmp_path / "run")]
    first = run_cli(*args)
    assert first.returncode == 0, first.stderr
    assert "min_grip_force_N" in first.stdout and "run directory" in first.stdout
    again = run_cli(*args)
    assert again.returncode == 0 and again.stdout == first.stdout  # the finished run is read back


@pytest.mark.parametrize("shape", ["moved", pytest.param("decomposed", marks=pytest.mark.slow)])
def test_simulated_attack_records_trials_before_and_after(mug, tmp_path, shape):
    """Both trials of a grasp close at the same force, 1.5 × its original MinGF (not the
    adversarial object's, which the attack raised), and the summary counts them as the tally does;
    the adversarial collision shape is made as asked and recorded."""
    obj, grasps = mug
    record = attack(obj, grasps[:3], tmp_path / "run", iterations=20, simulate=True, sim_workers=1,
                    trial=TrialSettings(force_factor=1.5), sim_shape=shape)
    attacked = [g for g in record["grasps"] if "after" in g]
    assert attacked
    for g in attacked:
        for phase in ("before", "after"):
            assert {"sim_success", "sim_slip_m", "sim_rotation_deg", "sim_unstable", "sim_outcome"} <= set(g[phase])
        assert g["before"]["sim_force_N"] == g["after"]["sim_force_N"] == pytest.approx(
            1.5 * g["before"]["min_grip_force_N"], rel=1e-9)
    assert any(g["after"]["min_grip_force_N"] != g["before"]["min_grip_force_N"] for g in attacked)
    for phase in ("before", "after"):
        counts = tally(g[phase] for g in attacked)
        summary = record["summary"]
        assert (summary[f"sim_success_rate_{phase}"], summary[f"sim_unstable_{phase}"],
                summary[f"sim_not_run_{phase}"]) == (counts.success_rate, counts.unstable, counts.not_run)
        assert counts.verdicts + counts.unstable + counts.not_run == len(attacked)
    simulation = record["simulation"]
    assert simulation["adversarial_coverage"]["covered_fraction"] > 0.95 and simulation["shape"] == shape
    made = simulation["shapes"]["after"]
    assert (made["method"] == "deformed pieces") == (shape == "moved")
    assert (made.get("cache") in ("hit", "miss")) == (shape == "decomposed")  # a decomposition of its own
