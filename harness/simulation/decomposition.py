"""Collision shapes for the simulator: convex decomposition with coacd, cached on disk.

Bullet collides convex shapes; a concave object (a mug, a drill) becomes a compound of convex
pieces. coacd (Wei et al. 2022, approximate convex decomposition by collision-aware concavity)
takes seconds per mesh, so the pieces are cached under ``cache_folder("coacd")`` in a file named
by a key over the mesh (its vertex and face bytes), the coacd settings and coacd's version: a
second call on the same mesh with the same settings reads the file and runs no decomposition.
The settings, coacd's version and the time it took are recorded with the pieces.

An adversarial mesh keeps its original's vertex correspondence, so it needs no new
decomposition: :func:`deform_pieces` moves the original pieces' vertices by the same deformation
(a map defined on all of space) and takes each piece's convex hull again; :func:`coverage` says
how well the pieces still cover the deformed surface. A piece's hull vertices alone are too few
to carry an attack's local changes (a piece keeps at most ``max_hull_vertices``: the cracker box
is two pieces of 128, and a bump of 2 mm under a finger falls between them: after a 2 mm
attack, Bullet's contact normals on the moved pieces were the original's within 1.5°); given the
mesh's vertices, each piece also takes those on or within a millimetre of it, so that it is moved
as that part of the surface is. A piece stays convex, so a dent the deformation makes in it is
bridged: a fingertip in Bullet meets the bridge, not the dent's slope. For trials that should
see dents, :func:`attack_shapes` can instead decompose each mesh afresh (``decomposed``, with
the ``dents`` preset).

coacd aborts the whole process on some inputs (an empty mesh) and returns nonsense for others
(flat or NaN meshes), so a mesh is checked before and its pieces after, and coacd runs in a
child process: a crash there is reported as a :class:`DecompositionError`, not a dead session.
"""

from __future__ import annotations

import hashlib
import io
import json
import subprocess
import sys
import tempfile
import time
import zipfile
from dataclasses import asdict, dataclass, field, replace
from functools import cached_property
from importlib.metadata import version
from pathlib import Path
from typing import Callable, Mapping

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from ..errors import ConfigError, ObjectError
from ..io import atomic_write_bytes
from .cache import cache_folder, recalled, remember
from .shape_settings import ATTACK_SHAPES, PRESETS, CoacdSettings

CACHE_FORMAT = "advgrasp.coacd/1"
#: Smallest enclosed volume a mesh may have to be decomposed, m³ (1 mm³).
MIN_VOLUME_M3 = 1e-9


class DecompositionError(ObjectError):
    """A mesh could not be decomposed into convex pieces."""


@dataclass(frozen=True, eq=False)
class ConvexPieces:
    """An object's collision shape: convex pieces in the object frame.

    vertices : one (n_i, 3) float array per piece, metres; each piece is the convex hull of its
        vertices (every array spans a volume)
    mesh_hash : :func:`mesh_hash` of the mesh decomposed (for deformed pieces, the original's)
    record : how the pieces were made: method, settings, coacd version, seconds, cache hit
    """

    vertices: tuple[np.ndarray, ...]
    mesh_hash: str
    record: Mapping = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.vertices)

    @cached_property
    def halfspaces(self) -> tuple[np.ndarray, ...]:
        """One (m_i, 4) array per piece: outward unit normals and offsets, ``n·x + d ≤ 0`` inside."""
        return tuple(ConvexHull(v).equations for v in self.vertices)

    def with_surface(self, surface_vertices: np.ndarray, near_m: float) -> list[np.ndarray]:
        """Each piece's vertices and those of ``surface_vertices`` (V, 3) m inside it or within
        ``near_m`` of its faces (:func:`deform_pieces`); kept per surface, since an attack moves
        the same pieces with every candidate it tries."""
        surface = np.ascontiguousarray(surface_vertices, dtype=np.float64).reshape(-1, 3)
        key = (hashlib.sha256(surface.tobytes()).hexdigest(), float(near_m))
        memo = self.__dict__.setdefault("_with_surface", {})  # a frozen dataclass's own cache
        if key not in memo:
            memo[key] = [np.concatenate([v, surface[(surface @ h[:, :3].T + h[:, 3]).max(axis=1) <= near_m]])
                         for v, h in zip(self.vertices, self.halfspaces)]
        return memo[key]

    @cached_property
    def volume_m3(self) -> float:
        """The summed volume of the pieces (overlaps counted twice), m³."""
        return float(sum(ConvexHull(v).volume for v in self.vertices))


def mesh_hash(vertices: np.ndarray, faces: np.ndarray) -> str:
    """SHA-256 of a mesh's vertex (float64) and face (int64) bytes."""
    digest = hashlib.sha256(b"advgrasp-mesh/1")
    digest.update(np.ascontiguousarray(vertices, dtype="<f8").tobytes())
    digest.update(np.ascontiguousarray(faces, dtype="<i8").tobytes())
    return digest.hexdigest()


def _resolve_settings(settings: str | CoacdSettings) -> tuple[str | None, CoacdSettings]:
    """A preset's name and settings, or the given settings (no preset name)."""
    if isinstance(settings, CoacdSettings):
        return None, settings
    if settings not in PRESETS:
        raise ConfigError(f"unknown coacd preset {settings!r}; presets: {', '.join(PRESETS)}")
    return settings, PRESETS[settings]


def decompose(
    vertices: np.ndarray,
    faces: np.ndarray,
    settings: str | CoacdSettings = "fast",
    cache_dir: str | Path | None = None,
    where: str = "mesh",
) -> ConvexPieces:
    """The convex pieces of a closed mesh, from the cache or from coacd (then cached).

    vertices : (n, 3) float, metres; faces : (f, 3) int, outward winding
    settings : a preset name (``fast``, ``fine``, ``dents``) or :class:`CoacdSettings`
    cache_dir : the folder of cached pieces (default ``cache_folder("coacd")``)
    where : the mesh's name, for messages

    Raises :class:`DecompositionError` for a mesh coacd cannot decompose (empty, flat, not
    finite) or when coacd fails on it.
    """
    preset, chosen = _resolve_settings(settings)
    vertices, faces = _checked_mesh(vertices, faces, where)
    mesh_key = mesh_hash(vertices, faces)
    coacd_version = version("coacd")
    key = hashlib.sha256(json.dumps(
        {"format": CACHE_FORMAT, "mesh": mesh_key, "settings": asdict(chosen), "coacd": coacd_version},
        sort_keys=True).encode()).hexdigest()
    path = cache_folder("coacd", cache_dir) / f"{key[:40]}.npz"
    kept = recalled(path)  # made earlier in this process, when the cache could not be written
    cached = kept or _read_cache(path)
    if cached is not None:
        pieces, record = cached
        return ConvexPieces(pieces, mesh_key, {**record, "cache": "memory" if kept else "hit", "cache_file": str(path)})
    start = time.perf_counter()
    raw = run_coacd(vertices, faces, chosen, where)
    seconds = time.perf_counter() - start
    pieces, dropped = _valid_pieces(raw)
    pieces = tuple(hull_points(v, chosen.max_hull_vertices) for v in pieces)
    if not pieces:
        raise DecompositionError(
            f"{where}: coacd returned no convex piece with a volume ({len(raw)} degenerate); the mesh "
            "is probably flat or broken: repair it (advgrasp loads and repairs meshes) or pass another one")
    record = {"method": "coacd", "coacd_version": coacd_version, "preset": preset,
              "settings": asdict(chosen), "seconds": round(seconds, 3), "degenerate_pieces_dropped": dropped}
    try:
        _write_cache(path, pieces, record)
    except OSError as err:  # a read-only or full cache: the trials go on, from memory
        remember(path, (pieces, record), err)
    return ConvexPieces(pieces, mesh_key, {**record, "cache": "miss", "cache_file": str(path)})


def run_coacd(vertices: np.ndarray, faces: np.ndarray, settings: CoacdSettings, where: str) -> list[np.ndarray]:
    """coacd's pieces (their vertices), computed in a child Python process (files in, files out:
    no multiprocessing, so a caller's script needs no ``if __name__ == "__main__"`` guard)."""
    with tempfile.TemporaryDirectory(prefix="advgrasp-coacd-") as folder:
        given, taken = Path(folder) / "mesh.npz", Path(folder) / "pieces.npz"
        np.savez(given, vertices=vertices, faces=faces, kwargs=np.array(json.dumps(settings.coacd_kwargs())))
        child = subprocess.run(
            [sys.executable, "-c", f"from {__name__} import _child_main; _child_main()", str(given), str(taken)],
            capture_output=True, text=True)
        if child.returncode != 0 or not taken.is_file():
            detail = (child.stderr.strip().splitlines() or ["no message"])[-1]
            raise DecompositionError(
                f"{where}: coacd failed on it ({len(vertices)} vertices, {len(faces)} faces; exit status "
                f"{child.returncode}: {detail}); check that the mesh is closed and non-degenerate, or try "
                "other coacd settings")
        with np.load(taken, allow_pickle=False) as data:
            return np.split(data["points"], np.cumsum(data["counts"])[:-1])


def _child_main() -> None:
    """The child process of :func:`run_coacd`: ``mesh.npz`` in, ``pieces.npz`` out."""
    import coacd

    given, taken = sys.argv[1:3]
    with np.load(given, allow_pickle=False) as data:
        vertices, faces, kwargs = data["vertices"], data["faces"], json.loads(str(data["kwargs"]))
    coacd.set_log_level("error")
    parts = [np.asarray(v, dtype=np.float64).reshape(-1, 3) for v, _ in coacd.run_coacd(coacd.Mesh(vertices, faces), **kwargs)]
    np.savez(taken, points=np.concatenate(parts) if parts else np.zeros((0, 3)),
             counts=np.array([len(v) for v in parts], dtype=np.int64))


def _checked_mesh(vertices: np.ndarray, faces: np.ndarray, where: str) -> tuple[np.ndarray, np.ndarray]:
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or len(vertices) < 4:
        raise DecompositionError(f"{where}: a mesh to decompose needs at least 4 vertices of 3 coordinates "
                                 f"(got an array of shape {vertices.shape})")
    if not np.isfinite(vertices).all():
        raise DecompositionError(f"{where}: the mesh has NaN or infinite vertices; repair it first")
    if faces.ndim != 2 or faces.shape[1] != 3 or len(faces) < 4 or not np.issubdtype(faces.dtype, np.integer):
        raise DecompositionError(f"{where}: a mesh to decompose needs at least 4 triangles (faces of shape (f, 3))")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise DecompositionError(f"{where}: face indices out of range (0..{len(vertices) - 1})")
    tri = vertices[faces]
    volume = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6.0
    if not volume > MIN_VOLUME_M3:
        raise DecompositionError(
            f"{where}: the mesh encloses no volume ({volume:.3g} m³): it is flat, open or inside out; "
            "only closed, outward-wound meshes can be decomposed")
    return vertices, faces.astype(np.int64)


def _valid_pieces(raw: list[np.ndarray]) -> tuple[tuple[np.ndarray, ...], int]:
    """The pieces that span a volume, each reduced to its hull vertices; and how many did not."""
    out = []
    for v in raw:
        v = np.asarray(v, dtype=np.float64).reshape(-1, 3)
        if len(v) < 4 or not np.isfinite(v).all():
            continue
        try:
            hull = ConvexHull(v)
        except QhullError:
            continue
        if hull.volume > MIN_VOLUME_M3 * 1e-3:
            out.append(np.ascontiguousarray(v[hull.vertices]))
    return tuple(out), len(raw) - len(out)


def hull_points(points: np.ndarray, n: int) -> np.ndarray:
    """At most ``n`` of ``points`` (m, 3) whose hull keeps as much of theirs as it can: from the
    extremes along the eight diagonals (±1, ±1, ±1), repeatedly add, for the facets with the most beyond them, the point
    farthest beyond each (a greedy Quickhull that stops at ``n`` ≥ 8; deterministic)."""
    if len(points) <= n:
        return points
    diagonals = np.array(np.meshgrid([-1.0, 1.0], [-1.0, 1.0], [-1.0, 1.0])).reshape(3, -1)
    chosen = list(dict.fromkeys(int(i) for i in np.argmax(points @ diagonals, axis=0)))
    while len(chosen) < n:
        try:
            planes = ConvexHull(points[chosen]).equations
        except QhullError:  # the extremes are flat: add the point farthest from them
            gap = np.linalg.norm(points[:, None] - points[chosen][None], axis=2).min(axis=1)
            chosen.append(int(np.argmax(gap)))
            continue
        beyond = points @ planes[:, :3].T + planes[:, 3]  # (m, facets): > 0 outside
        best = np.argmax(beyond, axis=0)
        gain = beyond[best, np.arange(len(planes))]
        new = list(dict.fromkeys(int(best[f]) for f in np.argsort(-gain, kind="stable") if gain[f] > 1e-12))
        new = [i for i in new if i not in chosen]
        if not new:
            break
        chosen += new[: max(1, min(n - len(chosen), len(chosen) // 2))]
    return np.ascontiguousarray(points[np.sort(chosen)])


def _read_cache(path: Path) -> tuple[tuple[np.ndarray, ...], dict] | None:
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            record = json.loads(str(data["record"]))
            points, counts = data["points"], data["counts"]
    except (OSError, ValueError, KeyError, zipfile.BadZipFile):
        return None  # a damaged cache file is recomputed and replaced
    if record.get("format") != CACHE_FORMAT or counts.sum() != len(points):
        return None
    record.pop("format")
    return tuple(np.split(points, np.cumsum(counts)[:-1])), record


def _write_cache(path: Path, pieces: tuple[np.ndarray, ...], record: dict) -> None:
    buffer = io.BytesIO()
    np.savez(buffer, points=np.concatenate(pieces), counts=np.array([len(p) for p in pieces]),
             record=np.array(json.dumps({"format": CACHE_FORMAT, **record})))
    atomic_write_bytes(path, buffer.getvalue())


def deform_pieces(pieces: ConvexPieces, deform_fn: Callable[[np.ndarray], np.ndarray],
                  surface_vertices: np.ndarray | None = None, near_m: float = 0.001) -> ConvexPieces:
    """The pieces of a deformed object without a new decomposition.

    ``deform_fn`` maps (n, 3) points to (n, 3) points (a deformation defined on all of space, the
    one that made the adversarial mesh); each piece's vertices are moved by it and the piece
    becomes their convex hull again. With ``surface_vertices`` (the original mesh's (V, 3)
    vertices, m), each piece first takes those of them inside it or within ``near_m`` of its
    faces (module docstring), and keeps every vertex of its new hull. Check the result with
    :func:`coverage`.
    """
    groups = list(pieces.vertices) if surface_vertices is None else pieces.with_surface(surface_vertices, near_m)
    points = np.concatenate(groups)
    moved = np.asarray(deform_fn(points), dtype=np.float64)
    if moved.shape != points.shape or not np.isfinite(moved).all():
        raise ConfigError(f"the deformation must map (n, 3) points to finite (n, 3) points; it returned "
                          f"an array of shape {moved.shape}")
    split = np.split(moved, np.cumsum([len(v) for v in groups])[:-1])
    out, dropped = _valid_pieces(split)
    if not out:
        raise DecompositionError("the deformation flattened every convex piece of the collision shape")
    record = {"method": "deformed pieces", "original": dict(pieces.record), "degenerate_pieces_dropped": dropped,
              "surface_vertices_taken": 0 if surface_vertices is None else len(points) - sum(map(len, pieces.vertices)),
              "hull_vertices": sum(map(len, out))}
    return replace(pieces, vertices=out, record=record)


def attack_shapes(vertices: np.ndarray, faces: np.ndarray, adversarial_vertices: np.ndarray,
                  deform_fn: Callable[[np.ndarray], np.ndarray] | None, settings: str | CoacdSettings = "fast",
                  shape: str = "moved", cache_dir: Path | str | None = None,
                  where: str = "object") -> tuple[ConvexPieces, ConvexPieces]:
    """The original's and the adversarial object's collision shapes for a before/after trial.

    vertices (V, 3), faces (F, 3) : the original mesh, m; adversarial_vertices (V, 3) : the
    adversarial mesh's (same faces), which ``deform_fn`` made from ``vertices`` (needed for
    ``moved`` only).
    shape ``moved``: the original's pieces (``settings``) with its mesh's vertices on them,
    unmoved and moved by the deformation (:func:`deform_pieces`), so that the two differ by the
    attack alone and the adversarial mesh costs no decomposition; a dent the attack presses into
    a piece is bridged by the piece's hull. ``decomposed``: each mesh decomposed on its own with
    ``settings`` (one more coacd run per adversarial mesh, cached like any other): with settings
    fine enough (the ``dents`` preset) a piece ends at a dent's rim and Bullet's finger can
    reach its slope.
    """
    if shape not in ATTACK_SHAPES:
        raise ConfigError(f"the adversarial collision shape must be one of {', '.join(ATTACK_SHAPES)}, not {shape!r}")
    if shape == "moved" and deform_fn is None:
        raise ConfigError("the moved collision shape needs the deformation that made the adversarial mesh")
    original = decompose(vertices, faces, settings, cache_dir=cache_dir, where=where)
    if shape == "decomposed":
        return original, decompose(adversarial_vertices, faces, settings, cache_dir=cache_dir,
                                   where=f"{where} (adversarial)")
    return (deform_pieces(original, lambda points: points, vertices),
            deform_pieces(original, deform_fn, vertices))


@dataclass(frozen=True)
class Coverage:
    """How well convex pieces cover a surface (sampled).

    inside_fraction : fraction of the surface samples inside some piece
    covered_fraction : fraction inside or within ``tolerance_m`` of some piece
    max_gap_m : the largest distance of a sample outside every piece, m (by facet planes: exact
        off a face, an underestimate near a piece's edges and corners)
    tolerance_m, samples : how it was measured
    """

    inside_fraction: float
    covered_fraction: float
    max_gap_m: float
    tolerance_m: float
    samples: int


def coverage(
    pieces: ConvexPieces,
    vertices: np.ndarray,
    faces: np.ndarray,
    samples: int = 4000,
    tolerance_m: float = 0.002,
    seed: int = 0,
) -> Coverage:
    """Sample a surface (area-uniform, seeded) and measure how much of it the pieces cover."""
    rng = np.random.default_rng(seed)
    tri = np.asarray(vertices, dtype=np.float64)[np.asarray(faces)]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    which = rng.choice(len(tri), size=samples, p=area / area.sum())
    r1, r2 = rng.random((2, samples))
    r1 = np.sqrt(r1)
    points = ((1 - r1)[:, None] * tri[which, 0] + (r1 * (1 - r2))[:, None] * tri[which, 1]
              + (r1 * r2)[:, None] * tri[which, 2])
    gap = np.min([(points @ h[:, :3].T + h[:, 3]).max(axis=1) for h in pieces.halfspaces], axis=0)
    return Coverage(
        inside_fraction=float(np.mean(gap <= 1e-9)),
        covered_fraction=float(np.mean(gap <= tolerance_m)),
        max_gap_m=float(max(gap.max(), 0.0)),
        tolerance_m=float(tolerance_m),
        samples=int(samples),
    )
