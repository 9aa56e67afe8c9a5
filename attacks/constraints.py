"""The attack's budget and the checks that keep an adversarial object a valid one.

* Largest vertex displacement ≤ ``max_vertex_disp_m``. With vertex correspondence kept this
  bounds the Hausdorff distance between the surfaces. A candidate's control displacements are
  scaled down until it fits: the deformation is linear in them, so this is exact.
* Relative volume change ≤ ``max_volume_change``, again by scaling (volume change is close to
  linear in a small deformation; the result is checked, never assumed).
* Closed and free of self-intersection. The faces never change, so the surface stays closed.
  During the search no candidate may fold the surface: the symmetric part of the field's
  Jacobian stays above −0.7 at every vertex (−1 is where a shell starts to fold through itself;
  :meth:`attacks.deformation.LatticeDeformation.least_stretch`). The returned result is then
  either certified — the deformation φ(x) = x + d(x) is injective when the Lipschitz constant
  of d is below 1, and for these lattices ‖∂d/∂x_a‖ ≤ max|Δ_a c| / cell_a — or checked triangle
  against triangle (:class:`SelfIntersectionCheck`) among the faces close enough to meet, and
  halved until it passes (attacks.recipe). The original must itself be free of
  self-intersection (repaired meshes are). Faces of the original that already touch without
  sharing a vertex — seams where a handle meets a body, T-junctions — are left out of the
  check: the field maps such a seam onto itself, but the faces are flat between their vertices,
  so they may cross there by the field's curvature times a face's size squared (about 0.1 µm on
  the mug), which neither the certificate nor any deformation short of none can rule out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from harness.errors import ConfigError

#: the smallest object extent, in budgets, for which an attack makes sense (a budget of a fifth of
#: the thinnest extent; the fold and self-intersection checks guard what the deformation does)
MIN_EXTENT_IN_BUDGETS = 5.0


@dataclass(frozen=True)
class Budget:
    """How much the attack may change the object.

    max_vertex_disp_m : largest displacement of any vertex, m (default 2 mm)
    max_volume_change : largest relative change of the enclosed volume (default 5%)
    """

    max_vertex_disp_m: float = 0.002
    max_volume_change: float = 0.05

    def __post_init__(self) -> None:
        if not (np.isfinite(self.max_vertex_disp_m) and self.max_vertex_disp_m > 0):
            raise ConfigError(f"the displacement budget must be > 0 m, not {self.max_vertex_disp_m!r}")
        if not (np.isfinite(self.max_volume_change) and 0 < self.max_volume_change < 1):
            raise ConfigError(f"the volume bound must be in (0, 1), not {self.max_volume_change!r}")

    def check_object(self, extents_m: np.ndarray, name: str) -> None:
        """Refuse an object too small for this budget (the cage would fold it)."""
        smallest = float(np.min(extents_m))
        if smallest < MIN_EXTENT_IN_BUDGETS * self.max_vertex_disp_m:
            raise ConfigError(
                f"{name} is too small for a {self.max_vertex_disp_m * 1e3:g} mm budget: its smallest extent is "
                f"{smallest * 1e3:.1f} mm; use a budget below {smallest / MIN_EXTENT_IN_BUDGETS * 1e3:.2f} mm"
            )


#: faces of the original closer than this without sharing a vertex already touch (a seam), m
TOUCHING_M = 1e-6


class SelfIntersectionCheck:
    """Triangle–triangle tests among face pairs that could meet under a bounded deformation.

    Faces farther apart than twice the budget (plus their sizes) cannot touch when no vertex
    moves more than the budget; faces that share a vertex are left out (they meet there), and so
    are faces that already touch in the original (module docstring; ``touching`` counts them).
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, max_disp_m: float):
        self.faces = np.asarray(faces, dtype=np.int64)
        tri = np.asarray(vertices)[self.faces]
        centre = tri.mean(axis=1)
        reach = np.linalg.norm(tri - centre[:, None], axis=2).max(axis=1)
        pairs = cKDTree(centre).query_pairs(2 * max_disp_m + 2 * reach.max(), output_type="ndarray")
        if len(pairs):
            a, b = self.faces[pairs[:, 0]], self.faces[pairs[:, 1]]
            shares = (a[:, :, None] == b[:, None, :]).any(axis=(1, 2))
            gap = np.linalg.norm(centre[pairs[:, 0]] - centre[pairs[:, 1]], axis=1)
            pairs = pairs[~shares & (gap <= 2 * max_disp_m + reach[pairs[:, 0]] + reach[pairs[:, 1]])]
        pairs = pairs.reshape(-1, 2)
        # only faces whose bounding spheres overlap can touch
        near = np.flatnonzero(np.linalg.norm(centre[pairs[:, 0]] - centre[pairs[:, 1]], axis=1)
                              <= reach[pairs[:, 0]] + reach[pairs[:, 1]] + TOUCHING_M)
        touching = np.zeros(len(pairs), dtype=bool)
        touching[near] = _touching(tri[pairs[near, 0]], tri[pairs[near, 1]])
        self.touching = int(touching.sum())
        self.pairs = pairs[~touching]

    def count(self, vertices: np.ndarray) -> int:
        """How many of the candidate face pairs intersect in ``vertices``."""
        if len(self.pairs) == 0:
            return 0
        tri = np.asarray(vertices)[self.faces]
        hits = 0
        for start in range(0, len(self.pairs), 200_000):
            chunk = self.pairs[start:start + 200_000]
            hits += int(triangles_intersect(tri[chunk[:, 0]], tri[chunk[:, 1]]).sum())
        return hits


def _touching(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Whether a vertex of a[i] lies within TOUCHING_M of triangle b[i] or one of b[i]'s within
    TOUCHING_M of a[i] (each (n, 3, 3))."""
    out = np.zeros(len(a), dtype=bool)
    for points, triangles in ((a, b), (b, a)):
        for k in range(3):
            closest = trimesh.triangles.closest_point(triangles, points[:, k])
            out |= np.linalg.norm(closest - points[:, k], axis=1) <= TOUCHING_M
    return out


def triangles_intersect(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Whether triangles a[i] and b[i] (each (n, 3, 3)) intersect: an edge of one crosses the
    other (non-coplanar pairs; coplanar overlap is not detected)."""
    return _edges_cross(a, b) | _edges_cross(b, a)


def _edges_cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    v0, e1, e2 = b[:, 0], b[:, 1] - b[:, 0], b[:, 2] - b[:, 0]
    out = np.zeros(len(a), dtype=bool)
    for i, j in ((0, 1), (1, 2), (2, 0)):
        origin, seg = a[:, i], a[:, j] - a[:, i]
        p = np.cross(seg, e2)
        det = np.einsum("ij,ij->i", e1, p)
        ok = np.abs(det) > 1e-20
        inv = 1.0 / np.where(ok, det, 1.0)
        s = origin - v0
        u = np.einsum("ij,ij->i", s, p) * inv
        q = np.cross(s, e1)
        v = np.einsum("ij,ij->i", seg, q) * inv
        t = np.einsum("ij,ij->i", e2, q) * inv
        out |= ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0) & (t <= 1)
    return out
