"""Flat rectangular finger pads meeting a surface: where a rigid pad comes to rest, and the
contact it makes (metrics.md §2, "settled contacts").

A pad moves along its normal ``d`` until it first touches the object: the touch is the point of
the surface, within the pad's footprint (the rectangle swept along ``d``), that is least far
along ``d``. On a triangle mesh that minimum lies at a vertex inside the footprint, where a mesh
edge crosses the footprint's boundary, or where a pad corner's ray meets a face; all three are
searched exactly among candidate faces. The contact is then:

- its patch: the points of the surface within ``PATCH_TOLERANCE_M`` of the pad's plane, sampled
  on a grid over the pad; the contact point is the patch's centroid (uniform pressure), and its
  torsion radius ρ the mean distance of the patch from that centroid: a pressed patch resists
  torsion by ``mu · ρ`` per newton beyond the material's own ``gamma`` (soft finger);
- its normal: the pad's own normal when the pad's face touches (a vertex, a curve, a face
  flush with it: a flat rigid pad pushes along its normal, and a dent smaller than the pad is
  bridged by it); the object's face normal when only the pad's rim touches (the pad's edge or
  corner resting on a face that slopes away under it).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .contacts import HIT, INSIDE, MISSED, Surface

#: how close to the pad's plane a point of the surface counts as touching, m: a rigid pad on a
#: curved surface touches a point, on a face flush with it the whole overlap
PATCH_TOLERANCE_M = 5e-5
#: samples per side of the grid of cell centres over a pad that find its patch
PATCH_GRID = 7
#: grid samples a patch needs to count as an area (fewer: a point or a segment, located exactly)
AREA_SAMPLES = 3
#: how far inside the footprint a touch must be to count as the pad's face touching, as a
#: fraction of the pad's half extent
RIM = 0.98


@dataclass(frozen=True)
class Pads:
    """Rigid rectangular pads about to close on a surface: one row per pad.

    centres : (k, 3) pad centres at the start, m
    directions : (k, 3) unit directions the pads move in (into the object)
    axes : (k, 2, 3) unit vectors along the pad's width and its length
    half_extents : (k, 2) half the pad's width and length, m
    travel : (k,) how far each pad may move, m
    """

    centres: np.ndarray
    directions: np.ndarray
    axes: np.ndarray
    half_extents: np.ndarray
    travel: np.ndarray

    def __len__(self) -> int:
        return len(self.centres)


@dataclass(frozen=True)
class PadTouches:
    """Where pads came to rest.

    status : (k,) HIT, MISSED (nothing within the travel) or INSIDE (the surface reaches behind
        the pad's start: the open finger is in the object)
    distance : (k,) how far each pad moved, m (NaN unless HIT)
    points : (k, 3) contact points, the patches' centroids, m; normals : (k, 3) inward unit
        normals of the contact forces (NaN unless HIT)
    torsion_radius_m : (k,) the patches' mean distance from their centroids, m
    face_touch : (k,) bool, whether the pad's face (not only its rim) touches
    """

    status: np.ndarray
    distance: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    torsion_radius_m: np.ndarray
    face_touch: np.ndarray


def _frame(points: np.ndarray, pads: Pads) -> np.ndarray:
    """Points (k, ..., 3) in each pad's frame: (u, s, h) along its width, length and travel."""
    rel = points - pads.centres.reshape(-1, *([1] * (points.ndim - 2)), 3)
    axes = np.concatenate([pads.axes, pads.directions[:, None, :]], axis=1)  # (k, 3, 3)
    return (rel.reshape(len(rel), -1, 3) @ axes.transpose(0, 2, 1)).reshape(rel.shape)


def _in_footprint(u: np.ndarray, s: np.ndarray, half: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """Whether footprint coordinates (k, N) lie within the pad's rectangle (times ``scale``)."""
    return (np.abs(u) <= half[:, :1] * scale + 1e-12) & (np.abs(s) <= half[:, 1:] * scale + 1e-12)


def _candidate_points(surface: Surface, pads: Pads, candidates: np.ndarray):
    """Every point where a pad's first touch can lie, in the pads' frames: (u, s, h, face, grid),
    each (k, N): vertices inside the footprint, mesh edges crossing its sides, and the rays of
    its corners and of a grid of cell centres over it (``grid``: those samples). Points that
    are not candidates have h = inf."""
    k = len(pads)
    valid = candidates >= 0
    half = pads.half_extents
    tri = surface.vertices[surface.faces[np.where(valid, candidates, 0)]]  # (k, C, 3, 3)
    local = _frame(tri, pads)  # (k, C, 3 vertices, 3: u, s, h)
    face = np.broadcast_to(candidates[..., None], local.shape[:3])
    parts = [(local[..., 0], local[..., 1], np.where(valid[..., None], local[..., 2], np.inf), face)]
    a, b = local, np.roll(local, -1, axis=2)  # the three edges of every face
    for coordinate, other in ((0, 1), (1, 0)):
        for sign in (-1.0, 1.0):
            side = sign * half[:, coordinate][:, None, None]
            span = b[..., coordinate] - a[..., coordinate]
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (side - a[..., coordinate]) / span
                across = a[..., other] + t * (b[..., other] - a[..., other])
                height = a[..., 2] + t * (b[..., 2] - a[..., 2])
            ok = valid[..., None] & (np.abs(span) > 1e-15) & (t >= 0) & (t <= 1)
            u_s = (np.broadcast_to(side, across.shape), across) if coordinate == 0 else (across,
                                                                                         np.broadcast_to(side, across.shape))
            parts.append((*u_s, np.where(ok, height, np.inf), face))
    grid = (2 * np.arange(PATCH_GRID) + 1) / PATCH_GRID - 1
    unit = np.array([(x, z) for x in (-1.0, 1.0) for z in (-1.0, 1.0)] + [(x, z) for x in grid for z in grid])
    offsets = unit[None] * half[:, None, :]  # (k, 4 + G², 2)
    origins = (pads.centres[:, None, :] + offsets[..., 0, None] * pads.axes[:, None, 0]
               + offsets[..., 1, None] * pads.axes[:, None, 1])
    back = np.max(np.where(valid[..., None], np.abs(local[..., 2]), 0.0), axis=(1, 2)) + 1e-3
    t, hit_face = surface.first_hits_among(origins - back[:, None, None] * pads.directions[:, None, :],
                                           pads.directions, candidates)
    parts.append((offsets[..., 0], offsets[..., 1], t - back[:, None], hit_face))
    u, s, h, f = (np.concatenate([p[i].reshape(k, -1) for p in parts], axis=1) for i in range(4))
    with np.errstate(invalid="ignore"):
        h = np.where(_in_footprint(u, s, half), h, np.inf)
    u, s = np.where(np.isfinite(h), u, 0.0), np.where(np.isfinite(h), s, 0.0)
    is_grid = np.zeros(u.shape[1], dtype=bool)
    is_grid[-PATCH_GRID**2:] = True
    return u, s, h, f, is_grid


#: the most (pads × candidate faces × rays) computed at once, to bound the memory it takes
CHUNK_WORK = 2_000_000


def touch_pads(surface: Surface, pads: Pads, candidates: np.ndarray) -> PadTouches:
    """Move every pad along its direction until it first touches the surface among its
    candidate faces (``candidates`` (k, C), -1 padding); the contact it makes there (module
    docstring). Only the faces that can reach the patch are searched (:func:`_near_touch`);
    pads are taken in chunks whose arrays stay within ``CHUNK_WORK`` cells."""
    rays = 4 + PATCH_GRID**2
    size = max(1, CHUNK_WORK // max(1, candidates.shape[1] * rays))
    parts = []
    for i in range(0, len(pads), size):
        rows = pad_rows(pads, slice(i, i + size))
        parts.append(_touch_pads(surface, rows, _near_touch(surface, rows, candidates[i:i + size])))
    if len(parts) == 1:
        return parts[0]
    return PadTouches(*(np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(PadTouches)))


def _near_touch(surface: Surface, pads: Pads, candidates: np.ndarray) -> np.ndarray:
    """The candidates (k, C') that can hold a pad's first touch or its patch. A candidate
    vertex inside the footprint is a point of the surface the pad reaches, so the touch is no
    farther along than the nearest such vertex: a face wholly beyond it (and the patch's
    tolerance) cannot matter. A pad's swept column crosses the whole object; this keeps the
    faces near its touch (an exact cut, not an approximation)."""
    valid = candidates >= 0
    local = _frame(surface.vertices[surface.faces[np.where(valid, candidates, 0)]], pads)  # (k, C, 3, 3)
    inside = valid[..., None] & _in_footprint(local[..., 0].reshape(len(pads), -1),
                                              local[..., 1].reshape(len(pads), -1),
                                              pads.half_extents).reshape(valid.shape + (3,))
    ceiling = np.min(np.where(inside, local[..., 2], np.inf), axis=(1, 2)) + 2 * PATCH_TOLERANCE_M
    keep = valid & (local[..., 2].min(axis=2) <= ceiling[:, None])
    if keep.all():
        return candidates
    return padded([c[k] for c, k in zip(candidates, keep)])


def pad_rows(pads: Pads, rows: slice) -> Pads:
    """The pads of ``rows``."""
    return Pads(pads.centres[rows], pads.directions[rows], pads.axes[rows], pads.half_extents[rows], pads.travel[rows])


def _touch_pads(surface: Surface, pads: Pads, candidates: np.ndarray) -> PadTouches:
    u, s, h, face, is_grid = _candidate_points(surface, pads, candidates)
    half = pads.half_extents
    best = h.min(axis=1)
    status = np.full(len(pads), HIT)
    status[~np.isfinite(best) | (best > pads.travel)] = MISSED
    status[np.isfinite(best) & (best < -PATCH_TOLERANCE_M)] = INSIDE
    hit = status == HIT
    within = np.isfinite(h) & (h <= best[:, None] + PATCH_TOLERANCE_M)
    on_grid = within & is_grid[None]
    area = on_grid.sum(axis=1) >= AREA_SAMPLES
    # the patch: its grid samples where it is an area, else the exact points of the touch
    weight = np.where(area[:, None], on_grid, within & ~is_grid[None]).astype(np.float64)
    count = np.maximum(weight.sum(axis=1), 1.0)
    mean = np.stack([(weight * u).sum(axis=1), (weight * s).sum(axis=1)], axis=1) / count[:, None]
    # a point or a segment: the middle of its extent, not the mean of its points, which would
    # follow the mesh's vertices (the touch is the same on a finer triangulation of the surface)
    touching = weight > 0
    low = np.stack([np.min(np.where(touching, c, np.inf), axis=1) for c in (u, s)], axis=1)
    high = np.stack([np.max(np.where(touching, c, -np.inf), axis=1) for c in (u, s)], axis=1)
    middle = np.where(np.isfinite(low) & np.isfinite(high), 0.5 * (low + high), 0.0)
    centre = np.where(area[:, None], mean, middle)
    spread = np.hypot(u - centre[:, :1], s - centre[:, 1:])
    # an area's mean distance from its centroid; a few boundary points (a segment) a quarter of its length
    radius = np.where(area, (weight * spread).sum(axis=1) / count,
                      0.5 * np.max(np.where(within, spread, 0.0), axis=1))
    points = (pads.centres + centre[:, :1] * pads.axes[:, 0] + centre[:, 1:] * pads.axes[:, 1]
              + np.where(hit, best, 0.0)[:, None] * pads.directions)
    face_touch = np.any(within & _in_footprint(u, s, half, RIM), axis=1)
    # a rim's normal: the mean of the distinct normals of the faces it rests on (a facet split
    # into several triangles counts once)
    pad, where = np.nonzero(within & (face >= 0))
    inward = -surface.normals_of(face[pad, where])
    _, first = np.unique(np.column_stack([pad, np.round(inward, 6)]), axis=0, return_index=True)
    rim = np.zeros((len(pads), 3))
    np.add.at(rim, pad[first], inward[first])
    length = np.linalg.norm(rim, axis=1, keepdims=True)
    rim = np.where(length > 1e-12, rim / np.where(length > 0, length, 1.0), pads.directions)
    normals = np.where(face_touch[:, None], pads.directions, rim)
    nan = np.full(3, np.nan)
    return PadTouches(status, np.where(hit, best, np.nan), np.where(hit[:, None], points, nan),
                      np.where(hit[:, None], normals, nan), np.where(hit, radius, np.nan), face_touch & hit)


def padded(groups: list[np.ndarray]) -> np.ndarray:
    """(k, C) the face-index groups in rows, -1 padding."""
    table = np.full((len(groups), max([len(g) for g in groups] + [1])), -1, dtype=np.int64)
    for row, faces in enumerate(groups):
        table[row, : len(faces)] = faces
    return table


def pad_candidates(surface: Surface, pads: Pads, margin_m: float) -> np.ndarray:
    """(k, C) the faces (-1 padding) that may lie in each pad's swept footprint: its rectangle
    grown by ``margin_m``, from ``margin_m`` behind its start to as far past its travel (the
    faces near the swept box first, from the mesh's tree of face centroids; then every pad's
    faces tested at once, in chunks whose arrays stay within ``CHUNK_WORK`` cells)."""
    middle = pads.centres + 0.5 * pads.travel[:, None] * pads.directions
    reach = np.sqrt(np.sum((pads.half_extents + margin_m) ** 2, axis=1) + (0.5 * pads.travel + margin_m) ** 2)
    nearby = padded(surface.faces_near(middle, reach))
    size = max(1, CHUNK_WORK // max(1, nearby.shape[1] * 9))
    groups = []
    for i in range(0, len(pads), size):
        rows = slice(i, i + size)
        faces = nearby[rows]
        valid = faces >= 0
        local = _frame(surface.triangles[np.where(valid, faces, 0)], pad_rows(pads, rows))  # (k, C, 3, 3)
        a, b, c = local[:, :, 0], local[:, :, 1], local[:, :, 2]  # each face's three vertices' (u, s, h)
        low, high = np.minimum(np.minimum(a, b), c), np.maximum(np.maximum(a, b), c)
        hx, hz = (pads.half_extents[rows] + margin_m).T[:, :, None]
        near = valid & (low[..., 0] <= hx) & (high[..., 0] >= -hx) & (low[..., 1] <= hz) & \
            (high[..., 1] >= -hz) & (high[..., 2] >= -margin_m) & \
            (low[..., 2] <= pads.travel[rows, None] + margin_m)
        groups += [row[keep] for row, keep in zip(faces, near)]
    return padded(groups)
