"""Collision shapes for the simulator: coacd decomposition, its cache, deformed pieces."""

from dataclasses import asdict

import numpy as np
import pytest
import trimesh
from scipy.spatial import ConvexHull

from harness.errors import ConfigError
from harness.simulation import decomposition
from harness.simulation.decomposition import (
    PRESETS, CoacdSettings, DecompositionError, attack_shapes, coverage, decompose, deform_pieces, hull_points,
    mesh_hash,
)


@pytest.fixture
def counted(monkeypatch):
    """Counts the calls that reach coacd."""
    calls = []
    real = decomposition.run_coacd

    def run(*args):
        calls.append(args[-1])
        return real(*args)

    monkeypatch.setattr(decomposition, "run_coacd", run)
    return calls


def l_shape() -> trimesh.Trimesh:
    """A closed, concave L of two boxes, its faces subdivided (so a bend deforms them)."""
    a = trimesh.creation.box(extents=(0.08, 0.02, 0.02), transform=trimesh.transformations.translation_matrix([0.03, 0, 0]))
    b = trimesh.creation.box(extents=(0.02, 0.06, 0.02), transform=trimesh.transformations.translation_matrix([0, 0.02, 0]))
    mesh = a.union(b, engine="manifold")
    for _ in range(3):
        mesh = mesh.subdivide()
    return mesh


def test_second_call_hits_the_cache_and_records_the_settings(tmp_path, counted):
    mesh = l_shape()
    first = decompose(mesh.vertices, mesh.faces, "fast", cache_dir=tmp_path, where="L")
    assert counted == ["L"] and first.record["cache"] == "miss" and len(first) >= 2
    second = decompose(mesh.vertices, mesh.faces, "fast", cache_dir=tmp_path, where="L")
    assert counted == ["L"] and second.record["cache"] == "hit"  # no second decomposition
    assert all(np.array_equal(a, b) for a, b in zip(first.vertices, second.vertices))
    assert second.record["settings"] == asdict(PRESETS["fast"]) and second.record["preset"] == "fast"
    assert second.record["coacd_version"] and second.mesh_hash == mesh_hash(mesh.vertices, mesh.faces)
    # other settings or another mesh are another key
    decompose(mesh.vertices, mesh.faces, CoacdSettings(threshold=0.2), cache_dir=tmp_path, where="L")
    moved = mesh.vertices + [0.001, 0, 0]
    decompose(moved, mesh.faces, "fast", cache_dir=tmp_path, where="moved")
    assert counted == ["L", "L", "moved"]


def test_the_cache_folder_follows_the_environment(tmp_path, monkeypatch, counted):
    monkeypatch.setenv("ADVGRASP_CACHE", str(tmp_path))
    box = trimesh.creation.box(extents=(0.05, 0.04, 0.03))
    pieces = decompose(box.vertices, box.faces, where="box")
    assert pieces.record["cache_file"].startswith(str(tmp_path / "coacd"))
    assert len(list((tmp_path / "coacd").glob("*.npz"))) == 1


def test_meshes_coacd_cannot_decompose_are_reported(tmp_path, counted):
    flat = np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0.1, 0.1, 0]], float)
    with pytest.raises(DecompositionError, match="flat: the mesh encloses no volume"):
        decompose(flat, np.array([[0, 1, 2], [1, 3, 2], [0, 2, 1], [1, 2, 3]]), cache_dir=tmp_path, where="flat")
    tetra = np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0, 0, np.nan]])
    with pytest.raises(DecompositionError, match="NaN"):
        decompose(tetra, np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]]), cache_dir=tmp_path, where="nan")
    with pytest.raises(DecompositionError, match="at least 4 vertices"):
        decompose(np.zeros((0, 3)), np.zeros((0, 3), int), cache_dir=tmp_path, where="empty")
    assert counted == []  # refused before coacd
    # coacd itself aborts the process on an empty mesh: the child's crash is a clean error here
    with pytest.raises(DecompositionError, match="coacd failed on it"):
        decomposition.run_coacd(np.zeros((0, 3)), np.zeros((0, 3), np.int64), PRESETS["fast"], "empty")


def test_deformed_pieces_cover_the_deformed_mesh(tmp_path):
    mesh = l_shape()
    pieces = decompose(mesh.vertices, mesh.faces, "fast", cache_dir=tmp_path)
    assert coverage(pieces, mesh.vertices, mesh.faces).covered_fraction > 0.99

    def bend(points):  # a smooth map of all of space, as a cage deformation is
        x, y, z = points.T
        return np.column_stack([x, y + 4.0 * x**2, z * (1 + 3.0 * x)])

    bent = bend(mesh.vertices)
    moved = deform_pieces(pieces, bend)
    assert len(moved) == len(pieces) and moved.record["method"] == "deformed pieces"
    assert moved.record["original"]["cache"] in ("hit", "miss")
    # a bend of 2 cm over 8 cm: the L's pieces are its two boxes (18 hull vertices), whose moved
    # corners cut the bulging side's chords by up to 3.4 mm
    fit = coverage(moved, bent, mesh.faces, tolerance_m=0.003, seed=1)
    stale = coverage(pieces, bent, mesh.faces, tolerance_m=0.003, seed=1)
    assert fit.covered_fraction > 0.95 and fit.max_gap_m < 0.004
    assert stale.covered_fraction < 0.9  # the undeformed pieces do not: the check is not vacuous
    # with the mesh's vertices on each piece moved too, the pieces hold the bent surface whole
    dense = deform_pieces(pieces, bend, mesh.vertices)
    exact = coverage(dense, bent, mesh.faces, tolerance_m=0.003, seed=1)
    assert exact.inside_fraction > 0.999 and exact.max_gap_m < 1e-9
    assert dense.record["surface_vertices_taken"] >= len(mesh.vertices)
    assert dense.record["hull_vertices"] > moved.record["hull_vertices"]
    with pytest.raises(Exception, match="must map"):
        deform_pieces(pieces, lambda p: p[:, :2])


def height_over_centre(shape) -> float:
    """The top of a collision shape on the vertical line x = y = 0, m: the highest top of the
    pieces that the line passes through."""
    tops = []
    for h in shape.halfspaces:  # rows (a, b, c, d): a x + b y + c z + d ≤ 0 inside
        up, down, side = h[:, 2] > 1e-9, h[:, 2] < -1e-9, np.abs(h[:, 2]) <= 1e-9
        if (h[side, 3] > 1e-9).any():
            continue  # the line misses this piece
        top, bottom = (-h[up, 3] / h[up, 2]).min(), (-h[down, 3] / h[down, 2]).max()
        if top >= bottom:
            tops.append(top)
    return max(tops)


def subdivided_box() -> trimesh.Trimesh:
    """A 6 × 6 × 4 cm box whose faces are split into 3.75 mm squares (a cage bends them)."""
    mesh = trimesh.creation.box(extents=(0.06, 0.06, 0.04))
    for _ in range(4):
        mesh = mesh.subdivide()
    return mesh


def test_moved_pieces_carry_a_bump_under_a_finger(tmp_path):
    """A 2 mm bump 5 mm wide on a box's face, the scale of an attack under a pad: the pieces'
    own corners do not see it, the pieces with the face's vertices do (the height of the
    collision shape over the bump's centre)."""
    mesh = subdivided_box()
    pieces = decompose(mesh.vertices, mesh.faces, "fast", cache_dir=tmp_path)

    def bump(points):
        r2 = (points[:, 0] ** 2 + points[:, 1] ** 2) / 0.005**2
        out = points.copy()
        out[:, 2] += 0.002 * np.exp(-r2) * (points[:, 2] > 0.015)
        return out

    assert height_over_centre(deform_pieces(pieces, bump)) == pytest.approx(0.02, abs=1e-6)
    assert height_over_centre(deform_pieces(pieces, bump, mesh.vertices)) == pytest.approx(0.022, abs=1e-4)
    # as the attack's trials make them
    before, after = attack_shapes(mesh.vertices, mesh.faces, bump(mesh.vertices), bump, cache_dir=tmp_path)
    assert height_over_centre(before) == pytest.approx(0.02, abs=1e-6)
    assert height_over_centre(after) == pytest.approx(0.022, abs=1e-4)


def test_a_dent_under_a_finger_is_bridged_by_moved_pieces_and_kept_by_its_own_decomposition(tmp_path, counted):
    """A 3 mm dent 8 mm wide in a box's top: the moved pieces stay convex and span it (the top
    stays at 20 mm, where a finger in Bullet stops); the adversarial mesh decomposed on its own
    with the ``dents`` preset ends pieces at the dent, whose bottom is then the shape's top."""
    mesh = subdivided_box()

    def dent(points):
        out = points.copy()
        out[:, 2] -= 0.003 * np.exp(-(points[:, 0] ** 2 + points[:, 1] ** 2) / 0.008**2) * (points[:, 2] > 0.015)
        return out

    dented = dent(mesh.vertices)
    _, moved = attack_shapes(mesh.vertices, mesh.faces, dented, dent, "dents", cache_dir=tmp_path, where="box")
    assert height_over_centre(moved) == pytest.approx(0.02, abs=1e-6)
    assert counted == ["box"]  # the moved shape decomposes only the original
    before, after = attack_shapes(mesh.vertices, mesh.faces, dented, dent, "dents", "decomposed",
                                  cache_dir=tmp_path, where="box")
    assert counted == ["box", "box (adversarial)"]  # the original's pieces came from the cache
    assert height_over_centre(before) == pytest.approx(0.02, abs=1e-6)
    assert height_over_centre(after) == pytest.approx(0.017, abs=3e-4)
    assert after.record["preset"] == "dents" and len(after) > len(before)
    assert coverage(after, dented, mesh.faces, tolerance_m=0.001).covered_fraction > 0.99
    with pytest.raises(ConfigError, match="must be one of moved, decomposed"):
        attack_shapes(mesh.vertices, mesh.faces, dented, dent, shape="fresh")
    with pytest.raises(ConfigError, match="needs the deformation"):
        attack_shapes(mesh.vertices, mesh.faces, dented, None, "dents", "moved", cache_dir=tmp_path)


def test_hull_points_keep_the_hull():
    cube = trimesh.creation.box(extents=(0.1, 0.1, 0.1)).subdivide().subdivide()
    kept = hull_points(cube.vertices, 8)
    assert len(kept) == 8 and np.isclose(ConvexHull(kept).volume, cube.volume)  # the corners
    sphere = trimesh.creation.icosphere(4, radius=0.05)
    assert ConvexHull(hull_points(sphere.vertices, 128)).volume > 0.93 * ConvexHull(sphere.vertices).volume
    assert hull_points(cube.vertices[:5], 8).shape == (5, 3)
