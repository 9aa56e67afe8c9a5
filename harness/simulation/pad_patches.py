"""Collision shapes that carry the mesh under the pads (metrics.md §5, "collision shapes").

A convex piece cannot hold a dent: coacd's pieces bridge what an attack presses under a finger,
and their hulls stand up to a millimetre off the surface. Under a grasp's pads the simulator
must feel what the pad feels on the mesh itself. A rigid flat pad touches only the upper
envelope of the surface within its footprint: the convex hull of the surface there (a plane
first meets a set where it meets its hull). So a grasp's collision shape is:

- a *pad piece* under each of its contacts: the convex hull of the mesh's faces clipped to the
  pad's footprint prism, within :data:`REACH_DEPTH_M` of the contact along the pad's travel,
  and of their copies ``PATCH_THICKNESS_M`` deeper: its surface facing the pad is the mesh's
  envelope under the pad, exactly. The prism is the footprint itself, not grown: on a concave
  surface (a mug's inner wall) the surface just outside the pad rises towards it, and a hull
  taken over a wider prism stands before what the pad touches (0.7–0.8 mm on the mug). The
  prism stops that close to the contact because further along it meets other parts of the
  object (a mug's far wall, its handle) that lie beyond the finger and that the pad cannot
  reach;
- the object's coarse pieces, those that reach under a pad cut back behind it: each is clipped
  by the plane across the pad's travel through the deepest point of its pad piece (a convex piece
  stays convex when clipped by a plane), so that no coarse piece stands before a pad piece. A
  piece that lies wholly more than ``REACH_DEPTH_M`` before the contact is another part of the
  object beyond the finger and is kept whole.

:func:`pad_gap` measures what a pad feels: for the pad at rest and tilted by
±:data:`GAP_TILT_RAD`, the difference between where it first touches the collision shape (the
engine's margin included) and the mesh, over a grid on its footprint; the harness checks it
against :data:`MAX_GAP_M`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial import ConvexHull, QhullError
from scipy.spatial.transform import Rotation

from ..contacts import HIT, Surface
from ..geometry import perpendiculars
from ..grasps import Grasp
from ..grippers import ArticulatedGripper
from ..pads import Pads, pad_candidates, touch_pads
from .decomposition import ConvexPieces

#: how deep a pad piece reaches behind the surface, m
PATCH_THICKNESS_M = 0.003
#: how much deeper (and shallower) than the pad's contact a pad piece takes the surface, m
#: (deeper, a pad at rest or tilted a little cannot reach it; shallower lies beyond the pad)
REACH_DEPTH_M = 0.004
#: the largest distance allowed between what a pad feels on the collision shape and on the mesh, m
MAX_GAP_M = 0.0002
#: the pad's tilts the gap is measured at
GAP_TILT_RAD = np.radians(2.0)
#: how far outside the surface a measured pad starts, m
STANDOFF_M = 0.01


@dataclass(frozen=True)
class Footprints:
    """Pads resting on a surface: one row per contact.

    points : (k, 3) where each pad rests (its contact), m; directions : (k, 3) its travel (the
    contact's inward normal); axes : (k, 2, 3) unit vectors across it; half_extents : (k, 2) m
    """

    points: np.ndarray
    directions: np.ndarray
    axes: np.ndarray
    half_extents: np.ndarray

    def __len__(self) -> int:
        return len(self.points)


def grasp_footprints(grasp: Grasp, gripper) -> Footprints:
    """The pads of a grasp at rest on its contacts. An articulated hand's link faces travel along
    the contacts' normals, squares of its largest link's face. A parallel jaw's pads lie across
    the pose's x and z: travelling along the closing axis where a pad touches at a point or along
    an edge, along the contact's normal where it rests on an area (a flat pad pressed on a face
    lies in its plane; the object may have turned while the jaws squeezed it, so the pose's axis
    is where the pads started, and on the mug's inner wall it misses the touch by 1.4 mm)."""
    c = grasp.contacts
    normals = np.asarray(c.normals, dtype=np.float64)
    if isinstance(gripper, ArticulatedGripper):
        half = np.full(2, 0.5 * max(gripper.link_boxes[:, 0].max(), gripper.link_boxes[:, 2].max()))
        a, b = perpendiculars(normals)
        return Footprints(c.points, normals, np.stack([a, b], axis=1), np.tile(half, (len(c), 1)))
    y = grasp.pose[:3, 1]
    closing = np.where((c.fingers == 0)[:, None], -y, y)  # finger 0 closes towards −y
    area = np.zeros(len(c), dtype=bool) if c.patch_radius_m is None else np.asarray(c.patch_radius_m) > 0
    directions = np.where(area[:, None], normals, closing)
    x = grasp.pose[:3, 0] - (directions @ grasp.pose[:3, 0])[:, None] * directions
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    half = np.asarray(gripper.pad_half_extents_m, dtype=np.float64)
    return Footprints(c.points, directions, np.stack([x, np.cross(directions, x)], axis=1), np.tile(half, (len(c), 1)))


def clip_to_footprint(surface: Surface, point: np.ndarray, direction: np.ndarray, axes: np.ndarray,
                      half: np.ndarray) -> np.ndarray:
    """(n, 3) the vertices of the mesh's faces clipped to the footprint prism (a rectangle across
    ``direction`` through ``point``) within ``REACH_DEPTH_M`` of ``point`` along it, m."""
    rel = surface.triangles - point
    u, s, h = rel @ axes[0], rel @ axes[1], rel @ direction
    near = (u.max(axis=1) >= -half[0]) & (u.min(axis=1) <= half[0]) & (s.max(axis=1) >= -half[1]) & \
        (s.min(axis=1) <= half[1]) & (h.min(axis=1) <= REACH_DEPTH_M) & (h.max(axis=1) >= -REACH_DEPTH_M)
    out = []
    planes = ((axes[0], half[0]), (-axes[0], half[0]), (axes[1], half[1]), (-axes[1], half[1]),
              (direction, REACH_DEPTH_M), (-direction, REACH_DEPTH_M))
    for tri in surface.triangles[near]:
        polygon = list(tri)
        for axis, limit in planes:
            polygon = _clip_polygon(polygon, axis, float(axis @ point) + limit)
            if not polygon:
                break
        out += polygon
    return np.array(out).reshape(-1, 3)


def _clip_polygon(polygon: list[np.ndarray], normal: np.ndarray, limit: float) -> list[np.ndarray]:
    """The part of a convex polygon with ``x·normal ≤ limit`` (Sutherland–Hodgman, one plane)."""
    out = []
    for a, b in zip(polygon, polygon[1:] + polygon[:1]):
        da, db = a @ normal - limit, b @ normal - limit
        if da <= 0:
            out.append(a)
        if (da < 0 < db) or (db < 0 < da):
            out.append(a + (b - a) * (da / (da - db)))
    return out


def clip(piece: np.ndarray, normal: np.ndarray, offset: float) -> np.ndarray | None:
    """The convex piece (n, 3) with the half-space ``x·normal < offset`` cut off: the hull's
    vertices kept, plus where its edges cross the plane (None when nothing is left)."""
    depth = piece @ normal - offset
    if np.all(depth >= 0):
        return piece
    try:
        hull = ConvexHull(piece)
    except QhullError:
        return None
    edges = {tuple(sorted((int(a), int(b)))) for simplex in hull.simplices
             for a, b in ((simplex[0], simplex[1]), (simplex[1], simplex[2]), (simplex[2], simplex[0]))}
    kept = [piece[depth >= 0]]
    for a, b in edges:
        if (depth[a] < 0) != (depth[b] < 0):
            t = depth[a] / (depth[a] - depth[b])
            kept.append((piece[a] + t * (piece[b] - piece[a]))[None])
    points = np.vstack(kept)
    if len(points) < 4:
        return None
    try:
        return points[ConvexHull(points).vertices]
    except QhullError:
        return None


@dataclass(frozen=True)
class PatchedShape:
    """A grasp's collision shape and how it was made.

    pieces : the clipped coarse pieces (the first ``coarse``), then one pad piece per contact
    coarse : how many coarse pieces; clipped : how many of them were cut back behind a pad
    """

    pieces: ConvexPieces
    coarse: int
    clipped: int


def patched_shape(pieces: ConvexPieces, vertices: np.ndarray, faces: np.ndarray, pads: Footprints) -> PatchedShape:
    """The collision shape of one grasp (module docstring): ``pieces`` the object's coarse
    pieces (for an adversarial object, the original's moved), vertices (V, 3) m and faces (F, 3)
    its mesh, ``pads`` where the grasp's pads rest on it."""
    surface = Surface(vertices, faces)
    pad_pieces, cuts = [], []
    for point, direction, axes, half in zip(pads.points, pads.directions, pads.axes, pads.half_extents):
        points = clip_to_footprint(surface, point, direction, axes, half)
        if len(points) < 3:
            continue
        deepest = float(np.max(points @ direction))
        piece = np.vstack([points, points + PATCH_THICKNESS_M * direction])
        try:
            piece = piece[ConvexHull(piece).vertices]
        except QhullError:
            continue
        pad_pieces.append(np.ascontiguousarray(piece))
        cuts.append((point, direction, float(np.max(np.hypot(*half))), deepest))
    coarse, clipped = [], 0
    for piece, planes in zip(pieces.vertices, pieces.halfspaces):
        kept = piece
        for point, direction, reach, deepest in cuts:
            if np.max(planes[:, :3] @ point + planes[:, 3]) > reach:  # the piece is farther than the pad reaches
                continue
            if np.max(piece @ direction) < point @ direction - REACH_DEPTH_M:  # wholly before the pad: beyond the finger
                continue
            cut = clip(kept, direction, deepest)
            clipped += cut is None or cut.shape != kept.shape or not np.allclose(cut, kept)
            kept = cut
            if kept is None:
                break
        if kept is not None:
            coarse.append(np.ascontiguousarray(kept))
    record = {"method": "pad pieces", "coarse": dict(pieces.record), "coarse_clipped": int(clipped),
              "pad_pieces": len(pad_pieces), "patch_thickness_m": PATCH_THICKNESS_M}
    return PatchedShape(replace(pieces, vertices=tuple(coarse) + tuple(pad_pieces), record=record), len(coarse),
                        int(clipped))


def pad_gap(shape: PatchedShape, vertices: np.ndarray, faces: np.ndarray, pads: Footprints, margin_m: float) -> float:
    """The largest difference, m, between where each pad first touches the collision shape (its
    pieces grown by the engine's ``margin_m``) and where it first touches the mesh
    (:func:`harness.pads.touch_pads`, exactly, on both), the pad at rest and tilted by
    ±``GAP_TILT_RAD`` about either axis across it; a pad that touches the mesh but no piece
    counts as infinitely far (it would fall through)."""
    mesh = Surface(vertices, faces)
    hulls = [ConvexHull(piece) for piece in shape.pieces.vertices]
    offsets = np.cumsum([0] + [len(p) for p in shape.pieces.vertices])
    soup = Surface(np.vstack(shape.pieces.vertices),
                   np.vstack([_outward(h) + offset for h, offset in zip(hulls, offsets[:-1])]))
    centres, directions, axes, halves = [], [], [], []
    for point, direction, across, half in zip(pads.points, pads.directions, pads.axes, pads.half_extents):
        for axis, angle in ((None, 0.0), (0, GAP_TILT_RAD), (0, -GAP_TILT_RAD), (1, GAP_TILT_RAD), (1, -GAP_TILT_RAD)):
            turn = np.eye(3) if axis is None else Rotation.from_rotvec(angle * across[axis]).as_matrix()
            d = turn @ direction
            centres.append(point - STANDOFF_M * d)
            directions.append(d)
            axes.append(across @ turn.T)
            halves.append(half)
    moving = Pads(np.array(centres), np.array(directions), np.array(axes), np.array(halves),
                  np.full(len(centres), 2 * STANDOFF_M + REACH_DEPTH_M))
    on_mesh = touch_pads(mesh, moving, pad_candidates(mesh, moving, 0.0))
    # the faces in each pad's swept footprint from its start on: a piece wholly behind the pad
    # (a far wall beyond the finger) is not under it, one the pad starts in is (INSIDE)
    on_shape = touch_pads(soup, moving, pad_candidates(soup, moving, 0.0))
    touched = on_mesh.status == HIT
    if not touched.any():
        return 0.0
    gap = np.where(on_shape.status[touched] == HIT, on_shape.distance[touched] - margin_m, np.inf) - \
        on_mesh.distance[touched]
    return float(np.max(np.abs(gap)))


def _outward(hull: ConvexHull) -> np.ndarray:
    """The hull's triangles wound outward (qhull's simplices are not oriented)."""
    simplices = hull.simplices.copy()
    points = hull.points
    normals = np.cross(points[simplices[:, 1]] - points[simplices[:, 0]], points[simplices[:, 2]] - points[simplices[:, 0]])
    flip = np.einsum("ij,ij->i", normals, hull.equations[:, :3]) < 0
    simplices[flip] = simplices[flip][:, ::-1]
    return simplices
