"""The collision shapes that carry the mesh under a grasp's pads (issue 23, deliverable 4), on a
thin-walled cup whose convex pieces are known exactly: its base and four walls."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from harness.contacts import Surface
from harness.grasps import Grasp
from harness.grippers import get_gripper
from harness.objects import load_object
from harness.settling import close_grasps
from harness.simulation.bullet_world import OBJECT_MARGIN_M, BulletWorld
from harness.simulation.decomposition import ConvexPieces
from harness.simulation.hands import hand_model
from harness.simulation.pad_patches import (MAX_GAP_M, PATCH_THICKNESS_M, REACH_DEPTH_M, grasp_footprints, pad_gap,
                                            patched_shape)
from harness.simulation.settings import Scene, TrialSettings
from harness.simulation.specs import trial_specs

OUTER, WALL, HEIGHT = 0.08, 0.006, 0.06  # m: an open box, 8 cm square, 6 cm tall, walls 6 mm thick


def slabs() -> list[np.ndarray]:
    """The cup as five boxes' corners (base, then the walls at −x, +x, −y, +y): its exact pieces."""
    h, t = OUTER / 2, WALL
    bounds = [((-h, -h, 0), (h, h, t)), ((-h, -h, t), (-h + t, h, HEIGHT)), ((h - t, -h, t), (h, h, HEIGHT)),
              ((-h + t, -h, t), (h - t, -h + t, HEIGHT)), ((-h + t, h - t, t), (h - t, h, HEIGHT))]
    return [np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
            for lo, hi in bounds]


@pytest.fixture(scope="module")
def cup(tmp_path_factory):
    mesh = trimesh.boolean.union([trimesh.convex.convex_hull(s) for s in slabs()], engine="manifold")
    assert mesh.is_volume
    path = tmp_path_factory.mktemp("cup") / "cup.stl"
    mesh.export(path)
    return load_object(path, mass_kg=0.2, mu=0.5)


@pytest.fixture(scope="module")
def wall_pinch(cup) -> Grasp:
    """The Panda pinching the +y wall from above, 1 cm below its rim, closing along y: one pad on
    the outer face, the other inside the cup, where the pad's prism runs on through the far wall."""
    pose = np.eye(4)
    pose[:3, :3] = [[-1, 0, 0], [0, 1, 0], [0, 0, -1]]
    pose[:3, 3] = [0, OUTER / 2 - WALL / 2, HEIGHT - 0.012]
    gripper = get_gripper("panda")
    grasp = Grasp("wall", "panda", pose, width_m=WALL + 2 * gripper.clearance_m)
    [closing] = close_grasps(Surface(cup.vertices, cup.faces), gripper, [grasp], cup.mu)
    assert closing.contacts is not None, closing.reason
    return grasp.with_contacts(closing.contacts)


def test_a_pad_piece_keeps_to_the_surface_near_its_contact(cup, wall_pinch):
    """The prism under the inner pad meets the far wall 7 cm before the contact: that wall lies
    beyond the finger, so the pad piece leaves it out, and the far wall's own piece stays whole."""
    pads = grasp_footprints(wall_pinch, get_gripper("panda"))
    shape = patched_shape(ConvexPieces(tuple(slabs()), "cup"), cup.vertices, cup.faces, pads)
    pad_pieces = shape.pieces.vertices[shape.coarse:]
    assert len(pad_pieces) == 2
    for piece, point, direction in zip(pad_pieces, pads.points, pads.directions):
        depth = (piece - point) @ direction
        assert depth.min() >= -REACH_DEPTH_M - 1e-9 and depth.max() <= REACH_DEPTH_M + PATCH_THICKNESS_M + 1e-9
    far_wall = slabs()[3]
    assert any(p.shape == far_wall.shape and np.allclose(np.sort(p, axis=0), np.sort(far_wall, axis=0))
               for p in shape.pieces.vertices[:shape.coarse])
    assert pad_gap(shape, cup.vertices, cup.faces, pads, OBJECT_MARGIN_M) <= MAX_GAP_M


def test_the_open_hand_starts_clear_of_a_patched_thin_wall(cup, wall_pinch, cache):
    """A pinch of a thin wall starts free in the simulator with the pads' pieces as with the
    exact pieces (the pad piece once bridged the cup to its far wall: 6 cm deep)."""
    gripper = get_gripper("panda")
    pads = grasp_footprints(wall_pinch, gripper)
    [spec] = trial_specs(Surface(cup.vertices, cup.faces), gripper, [wall_pinch], np.array([20.0]), 0.1)
    hand = hand_model(gripper, TrialSettings().fingertips, cache_dir=cache / "urdf")
    for pieces in (ConvexPieces(tuple(slabs()), "cup"),
                   patched_shape(ConvexPieces(tuple(slabs()), "cup"), cup.vertices, cup.faces, pads).pieces):
        world = BulletWorld(Scene(cup.name, pieces.vertices, cup.mass_kg, cup.com_m, cup.inertia_kg_m2, cup.mu,
                                  cup.gamma_m, hand, TrialSettings()))
        try:
            world.reset()
            world.place(spec)
            assert world.start_depth(spec) == 0.0
        finally:
            world.close()


def tube_sectors(inner: float = 0.03, outer: float = 0.04, height: float = 0.06, n: int = 48) -> list[np.ndarray]:
    """A tube (radii m) as n sectors, each the exact convex hull of its eight corners."""
    angles = np.linspace(0.0, 2 * np.pi, n + 1)
    return [np.array([[r * np.cos(a), r * np.sin(a), z] for r in (inner, outer) for a in (a0, a1) for z in (0.0, height)])
            for a0, a1 in zip(angles[:-1], angles[1:])]


def test_a_pad_on_a_concave_wall_feels_the_mesh_not_a_hull_wider_than_itself(tmp_path):
    """Inside a tube a flat pad rests on its two edges; the surface just beyond them rises towards
    it, so a pad piece taken over a grown footprint would touch first (0.44 mm here)."""
    sectors = tube_sectors()
    path = tmp_path / "tube.stl"
    trimesh.boolean.union([trimesh.convex.convex_hull(s) for s in sectors], engine="manifold").export(path)
    tube = load_object(path, mass_kg=0.2, mu=0.5)
    pose = np.eye(4)
    pose[:3, :3] = [[-1, 0, 0], [0, 1, 0], [0, 0, -1]]
    pose[:3, 3] = [0, 0.035, 0.04]
    gripper = get_gripper("panda")
    grasp = Grasp("wall", "panda", pose, width_m=0.01 + 2 * gripper.clearance_m)
    [closing] = close_grasps(Surface(tube.vertices, tube.faces), gripper, [grasp], tube.mu)
    assert closing.contacts is not None, closing.reason
    pads = grasp_footprints(grasp.with_contacts(closing.contacts), gripper)
    shape = patched_shape(ConvexPieces(tuple(sectors), "tube"), tube.vertices, tube.faces, pads)
    assert pad_gap(shape, tube.vertices, tube.faces, pads, OBJECT_MARGIN_M) <= MAX_GAP_M
