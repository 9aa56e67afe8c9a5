"""The default hand (Anny's right hand) and the hand-optim generator with its defaults on a YCB
object: force-closure grasps with captions, read back from a grasps file, drawn and scored from
the command line. Slow: the first use of Anny builds its model data and compiles warp's kernel
(about 80 s, cached afterwards); the hand is loaded once for the module."""

import json

import numpy as np
import pytest
import trimesh

from attacks.recipe import AdvGrasp, AttackConfig, GeneratorSpec
from harness.cli.main import main
from harness.evaluate import evaluate_grasps
from harness.generation import make_generator
from harness.grasps import load_grasps, save_grasps
from harness.hands.backends import load_hand
from harness.hands.grasps import grasp_hand
from harness.hands.labels import PAD
from harness.hands.skeleton import PALM
from harness.objects import load_object
from harness.simulation.hand_plausibility import intersection_volume_cm3, penetration_depth_cm

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def anny():
    return load_hand("anny")


@pytest.fixture(scope="module")
def soup():
    return load_object("tomato_soup_can")


@pytest.fixture(scope="module")
def grasps(soup, anny, tmp_path_factory):
    grasp_set = make_generator("hand-optim").generate(soup, 2, 0)  # the defaults: a pinch, anywhere
    path = tmp_path_factory.mktemp("hands") / "grasps.json"
    save_grasps(path, grasp_set)
    return grasp_set, path


def test_anny_hand(anny):
    assert anny.name == "anny-hand.R" and len(anny.rest_vertices) == 1609
    closed = anny.closed
    mesh = trimesh.Trimesh(closed.vertices(anny.rest_vertices), closed.faces, process=False)
    assert mesh.is_watertight and mesh.volume > 2e-4  # an adult hand: about 270 cm³
    palm = anny.labels.region("palm")
    normals = trimesh.Trimesh(anny.rest_vertices, anny.faces, process=False).vertex_normals[palm]
    assert np.mean(normals @ anny.frame[:3, 2]) > 0.7  # the frame's z leaves the palm
    assert np.all(anny.labels.side[anny.labels.region("thumb_pad")] == PAD)
    assert set(np.unique(anny.labels.part)) == set(range(PALM + 1))


def test_default_generator_gives_pinches_in_force_closure(soup, anny, grasps):
    grasp_set, _ = grasps
    assert 1 <= len(grasp_set) <= 2 and grasp_set.meta["manner"] == "pinch"
    evaluation = evaluate_grasps(soup, grasp_set.grasps)  # the human hand's F_max from its gripper model
    assert np.all(evaluation.metrics.force_closure) and np.all(evaluation.f_max_N == 50.0)
    meta = grasp_set.meta  # every fit is kept or counted under the first check it failed
    assert meta["kept"] + sum(meta["rejected"].values()) == meta["fits"]
    for grasp in grasp_set.grasps:
        assert grasp.gripper == "human-hand" and set(grasp.contacts.fingers.tolist()) == {0, 1}
        assert grasp.hand["manner"] == "pinch"
        assert grasp.hand["caption"].startswith("The thumb and the index finger pinch the ")
        hand, vertices = grasp_hand(grasp)
        assert penetration_depth_cm(soup, vertices) <= 0.3
        assert intersection_volume_cm3(soup, hand.closed.vertices(vertices), hand.closed.faces) <= 5.0


def test_hands_covering_more_of_the_object_than_allowed_are_rejected(soup, anny):
    strict = make_generator("hand-optim", max_intersection_volume_cm3=1e-6, restarts=8, max_rounds=1)
    grasp_set = strict.generate(soup, 1, 0)
    assert grasp_set.meta["rejected"].get("intersection volume", 0) > 0
    for grasp in grasp_set.grasps:  # only hands that cover none of the object's voxels
        hand, vertices = grasp_hand(grasp)
        assert intersection_volume_cm3(soup, hand.closed.vertices(vertices), hand.closed.faces) == 0.0


def test_grasps_file_round_trip_and_the_command_line(soup, grasps, tmp_path, capsys):
    grasp_set, path = grasps
    again = load_grasps(path)
    for a, b in zip(grasp_set.grasps, again.grasps):
        assert np.allclose(grasp_hand(a)[1], grasp_hand(b)[1])
    sheet = tmp_path / "sheet.png"
    assert main(["hands", "render", "tomato_soup_can", "--grasps", str(path), "-o", str(sheet)]) == 0
    assert sheet.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    capsys.readouterr()
    assert main(["hands", "score", "tomato_soup_can", "--grasps", str(path), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert len(rows) == len(grasp_set)
    assert all(0 <= r["penetration_depth_cm"] <= 0.3 and r["sim_displacement_cm"] <= 1.0 for r in rows)
    assert all(r["caption"] == g.hand["caption"] for r, g in zip(rows, grasp_set.grasps))
    assert main(["hands", "render", "tomato_soup_can", "--grasps", str(path), "--region", "top",
                 "-o", str(sheet)]) == 2


def test_an_attack_on_hand_grasps_reports_the_static_hand_test_before_and_after(soup, grasps):
    """A hand has no PyBullet trial: the attack records PD, SIV and SD (metrics.md §5) on both
    objects, the hand where it was, and calls a grasp held when SD stays under the slip limit."""
    grasp_set, _ = grasps
    config = AttackConfig(iterations=6, simulate=True, replan=False)
    record = AdvGrasp(config).run(soup, grasp_set.grasps, 0, None, GeneratorSpec("hand-optim", {}, 2, 0))
    for grasp in record["grasps"]:
        for phase in ("before", "after"):
            figures = grasp[phase]
            assert {"penetration_depth_cm", "intersection_volume_cm3", "sim_displacement_cm"} <= set(figures)
            assert figures["sim_success"] == (figures["sim_displacement_cm"] < 1.0)
    held = np.mean([g["before"]["sim_success"] for g in record["grasps"]])
    assert record["summary"]["sim_success_rate_before"] == held == 1.0  # kept grasps passed SD ≤ 1 cm
