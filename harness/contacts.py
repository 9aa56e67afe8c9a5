"""Where grippers meet a surface: ray queries, pad-averaged contact normals and jaw closing.

A parallel jaw closes along its closing axis: each finger's pad centre moves from its open
position until it meets the surface; the contact point is that first hit. The contact normal is
the area-weighted mean normal of the surface under the pad (metrics.md §2): rays from a fixed
equal-area pattern of points on the pad disc (radius ``pad_radius_m``) find the surface the pad
covers; each hit counts with the surface area it stands for (1/|cos| of its tilt, capped), and
hits further than a pad radius from the contact in depth are not under the pad. A single facet's
normal would jump at creases under tiny deformations; this average does not.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from .geometry import perpendiculars
from .grasps import Contacts
from .grippers.base import ParallelJawGripper

PAD_SAMPLES = 19
_MIN_COS = 0.2
_EPS = 1e-12


@lru_cache(maxsize=None)
def pad_pattern(n: int = PAD_SAMPLES) -> np.ndarray:
    """(n, 2) points of an equal-area (Vogel) spiral on the unit disc, the first at the centre."""
    k = np.arange(n)
    r = np.sqrt(k / (n - 1)) if n > 1 else np.zeros(1)
    angle = k * np.pi * (3.0 - np.sqrt(5.0))
    return np.column_stack([r * np.cos(angle), r * np.sin(angle)])


class Surface:
    """Exact (float64) ray queries on a triangle mesh.

    vertices : (n, 3) float, metres; faces : (f, 3) int, outward winding
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray):
        self.vertices = np.asarray(vertices, dtype=np.float64)
        self.faces = np.asarray(faces, dtype=np.int64)

    @cached_property
    def triangles(self) -> np.ndarray:
        return self.vertices[self.faces]

    @cached_property
    def face_normals(self) -> np.ndarray:
        tri = self.triangles
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), _EPS)

    @cached_property
    def _intersector(self):
        mesh = trimesh.Trimesh(self.vertices, self.faces, process=False, validate=False)
        return mesh.ray

    @cached_property
    def _centroid_tree(self) -> tuple[cKDTree, float]:
        tri = self.triangles
        centroid = tri.mean(axis=1)
        reach = float(np.linalg.norm(tri - centroid[:, None], axis=2).max())
        return cKDTree(centroid), reach

    def faces_near(self, points: np.ndarray, radius: float | np.ndarray) -> list[np.ndarray]:
        """For each point (k, 3), the faces with any part possibly within ``radius`` (one, or (k,)
        one per point) of it, in ascending order."""
        tree, reach = self._centroid_tree
        return [np.array(sorted(ids), dtype=np.int64)
                for ids in tree.query_ball_point(points, np.asarray(radius, dtype=np.float64) + reach)]

    def first_hits(self, origins: np.ndarray, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance to and face of the first hit of each ray (inf and -1 on a miss), whole mesh.

        The face is found by the mesh's ray intersector (Embree where available, float32); the
        distance is recomputed in float64 on that face's plane.
        """
        origins = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
        dirs = np.asarray(dirs, dtype=np.float64).reshape(-1, 3)
        t = np.full(len(origins), np.inf)
        face = np.full(len(origins), -1, dtype=np.int64)
        if len(origins) == 0:
            return t, face
        index_tri, index_ray = self._intersector.intersects_id(origins, dirs, multiple_hits=False)[:2]
        if len(index_tri):
            n = self.face_normals[index_tri]
            v0 = self.triangles[index_tri, 0]
            denom = np.einsum("ij,ij->i", dirs[index_ray], n)
            exact = np.einsum("ij,ij->i", v0 - origins[index_ray], n) / np.where(np.abs(denom) > _EPS, denom, np.nan)
            good = np.isfinite(exact) & (exact >= 0)
            t[index_ray[good]] = exact[good]
            face[index_ray[good]] = index_tri[good]
        return t, face

    def normals_of(self, faces: np.ndarray) -> np.ndarray:
        """(..., 3) outward unit normals of the given faces."""
        tri = self.vertices[self.faces[faces]]
        n = np.cross(tri[..., 1, :] - tri[..., 0, :], tri[..., 2, :] - tri[..., 0, :])
        return n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), _EPS)

    def first_hits_among(
        self, origins: np.ndarray, directions: np.ndarray, candidates: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """First hits against a candidate face set per group of parallel rays (Möller–Trumbore,
        float64).

        origins : (n, r, 3); directions : (n, 3), one per group; candidates : (n, C) face
        indices, -1 padding. Returns t (n, r) (inf on a miss) and face (n, r) (-1 on a miss).

        The rays of a group share their direction, so Möller–Trumbore's cross products depend on
        the group and the face only: with P = d × e₂, Q = e₁ × d and N = e₁ × e₂, a ray's
        barycentric u, v and distance t are dot products s·P, s·Q, s·N of s = o − v₀.
        """
        valid = candidates >= 0
        tri = self.vertices[self.faces[np.where(valid, candidates, 0)]]  # (n, C, 3, 3)
        v0, e1, e2 = tri[:, :, 0], tri[:, :, 1] - tri[:, :, 0], tri[:, :, 2] - tri[:, :, 0]
        d = directions[:, None, :]
        P, Q, N = np.cross(d, e2), np.cross(e1, d), np.cross(e1, e2)
        det = np.einsum("nck,nck->nc", e1, P)
        scale = np.linalg.norm(e1, axis=-1) * np.linalg.norm(e2, axis=-1)
        regular = valid & (np.abs(det) > _EPS * scale)
        inv = 1.0 / np.where(regular, det, 1.0)

        def dot(M):  # (o − v₀)·M for every ray and face: (n, r, C)
            return (origins @ M.transpose(0, 2, 1)) - np.einsum("nck,nck->nc", v0, M)[:, None, :]

        u, v, t = dot(P) * inv[:, None], dot(Q) * inv[:, None], dot(N) * inv[:, None]
        tol = 1e-12
        hit = regular[:, None] & (u >= -tol) & (v >= -tol) & (u + v <= 1 + tol) & (t >= 0)
        t = np.where(hit, t, np.inf)
        best = np.argmin(t, axis=2)
        t_best = np.take_along_axis(t, best[..., None], axis=2)[..., 0]
        face = np.where(np.isfinite(t_best), np.take_along_axis(candidates, best, axis=1), -1)
        return t_best, face


@dataclass(frozen=True)
class Probes:
    """How each finger pad meets the surface: one probe per contact.

    origins : (k, 3) pad centres before closing, m
    directions : (k, 3) unit directions the pads move in
    pad_axes : (k, 2, 3) unit vectors spanning each pad's plane
    travel : (k,) how far each pad may move, m
    """

    origins: np.ndarray
    directions: np.ndarray
    pad_axes: np.ndarray
    travel: np.ndarray

    def __len__(self) -> int:
        return len(self.origins)

    @classmethod
    def along_normals(cls, contacts: Contacts, standoff_m: float) -> "Probes":
        """Probes that come back onto given contacts along their inward normals, from
        ``standoff_m`` outside (for grasps whose gripper has no closing rule here)."""
        n = contacts.normals
        a, b = perpendiculars(n)
        return cls(contacts.points - standoff_m * n, n, np.stack([a, b], axis=1), np.full(len(n), 2 * standoff_m))


#: probe outcomes
HIT, MISSED, INSIDE = 0, 1, 2


@dataclass(frozen=True)
class ProbeHits:
    """Where probes met the surface.

    points : (k, 3) contact points (NaN where missed); normals : (k, 3) pad-averaged inward normals
    distance : (k,) how far each pad moved; status : (k,) HIT, MISSED or INSIDE (started inside)
    """

    points: np.ndarray
    normals: np.ndarray
    distance: np.ndarray
    status: np.ndarray


def probe_surface(
    surface: Surface, probes: Probes, pad_radius_m: float, candidates: np.ndarray | None = None
) -> ProbeHits:
    """Move every probe until its pad centre meets the surface; average the normal under the pad.

    ``candidates`` (k, C) restricts each probe's rays to those faces (-1 padding).
    """
    pattern = pad_pattern() * pad_radius_m  # (r, 2)
    origins = (probes.origins[:, None, :] + pattern[None, :, 0, None] * probes.pad_axes[:, None, 0]
               + pattern[None, :, 1, None] * probes.pad_axes[:, None, 1])  # (k, r, 3)
    dirs = np.broadcast_to(probes.directions[:, None, :], origins.shape)
    k, r = origins.shape[:2]
    if candidates is None:
        t, face = surface.first_hits(origins.reshape(-1, 3), dirs.reshape(-1, 3))
        t, face = t.reshape(k, r), face.reshape(k, r)
    else:
        t, face = surface.first_hits_among(origins, probes.directions, candidates)
    normals_out = np.where(face[..., None] >= 0, surface.normals_of(np.maximum(face, 0)), 0.0)
    facing = np.einsum("krx,kx->kr", normals_out, probes.directions)  # < 0: the surface faces the pad
    status = np.full(k, HIT)
    status[~np.isfinite(t[:, 0]) | (t[:, 0] > probes.travel)] = MISSED
    status[np.isfinite(t[:, 0]) & (facing[:, 0] >= 0)] = INSIDE
    finite = np.isfinite(t)
    t = np.where(finite, t, 0.0)
    under = finite & finite[:, :1] & (np.abs(t - t[:, :1]) <= pad_radius_m) & (facing < 0)
    weight = np.where(under, 1.0 / np.maximum(-facing, _MIN_COS), 0.0)
    normal = -(weight[..., None] * normals_out).sum(axis=1)
    length = np.linalg.norm(normal, axis=1, keepdims=True)
    hit = status == HIT
    normal = np.where(hit[:, None], normal / np.where(length > 0, length, 1.0), np.nan)
    points = np.where(hit[:, None], probes.origins + t[:, :1] * probes.directions, np.nan)
    return ProbeHits(points, normal, np.where(hit, t[:, 0], np.nan), status)


@dataclass(frozen=True)
class Closing:
    """The outcome of closing a gripper: contacts, or why there are none.

    contacts : the contacts found (``None`` when closing failed)
    reason : why closing failed ("finger 1 closes on nothing", ...)
    """

    contacts: Contacts | None
    reason: str | None = None


def jaw_probes(gripper: ParallelJawGripper, poses: np.ndarray, widths_m: np.ndarray) -> Probes:
    """Two probes per grasp (finger 0, finger 1), grasp-major: poses (G, 4, 4), widths (G,)."""
    y, tcp = poses[:, :3, 1], poses[:, :3, 3]
    half = 0.5 * np.asarray(widths_m, dtype=np.float64)[:, None]
    origins = np.stack([tcp + half * y, tcp - half * y], axis=1).reshape(-1, 3)
    dirs = np.stack([-y, y], axis=1).reshape(-1, 3)
    axes = np.repeat(np.stack([poses[:, :3, 0], poses[:, :3, 2]], axis=1), 2, axis=0)
    return Probes(origins, dirs, axes, np.repeat(np.asarray(widths_m, dtype=np.float64), 2))


def jaw_closings(hits: ProbeHits, widths_m: np.ndarray) -> list[Closing]:
    """Pairs of probe hits (grasp-major, as :func:`jaw_probes` orders them) to closings."""
    out = []
    for g, width in enumerate(widths_m):
        reason = None
        for finger in (0, 1):
            status = hits.status[2 * g + finger]
            if status == INSIDE:
                reason = f"finger {finger} starts inside the object"
            elif status == MISSED:
                reason = f"finger {finger} closes on nothing"
            if reason:
                break
        if reason is None and hits.distance[2 * g] + hits.distance[2 * g + 1] > width + 1e-9:
            reason = "the fingers pass each other before touching the object"
        if reason is not None:
            out.append(Closing(None, reason))
        else:
            pair = slice(2 * g, 2 * g + 2)
            out.append(Closing(Contacts(hits.points[pair], hits.normals[pair], np.array([0, 1]))))
    return out


def close_parallel_jaw(
    surface: Surface,
    gripper: ParallelJawGripper,
    pose: np.ndarray,
    width_m: float,
    candidates: np.ndarray | None = None,
) -> Closing:
    """Close a parallel jaw opened to ``width_m`` at ``pose`` (gripper → object frame).

    ``candidates`` (2, C) restricts each finger's rays to those faces (the attack re-closes
    against the deformed faces near the old contacts); without it the whole mesh is searched.
    """
    return close_parallel_jaws(surface, gripper, pose[None], np.array([width_m]), candidates)[0]


def close_parallel_jaws(
    surface: Surface,
    gripper: ParallelJawGripper,
    poses: np.ndarray,
    widths_m: np.ndarray,
    candidates: np.ndarray | None = None,
) -> list[Closing]:
    """:func:`close_parallel_jaw` for many grasps at once: poses (G, 4, 4), widths (G,),
    candidates (2G, C) (finger rows grasp-major) or ``None``."""
    if len(poses) == 0:
        return []
    widths_m = np.asarray(widths_m, dtype=np.float64)
    hits = probe_surface(surface, jaw_probes(gripper, poses, widths_m), gripper.pad_radius_m, candidates)
    return jaw_closings(hits, widths_m)
