"""Grasp trials for lists of grasps, in parallel processes (metrics.md §5).

``simulate_grasps(obj, grasps, settings, workers=N)`` decomposes the object (cached, see
:mod:`harness.simulation.decomposition`), builds each grasp's trial (the closing force: the
settings' newtons, a multiple of the grasp's MinGF, or the gripper's F_max) and runs them: in
this process for ``workers=1``, else in a pool of ``workers`` processes started with the
``spawn`` method, one thread each. A worker builds its world once per object and hand and reuses
it; every trial restores the world's initial state, so the results do not depend on the number
of workers or the order. A :class:`TrialPool` kept open across calls saves the processes'
start-up (about a second each), as an attack that simulates every candidate would want.

Scripts that start worker processes need the usual ``if __name__ == "__main__":`` guard
(Python's rule for ``spawn``).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Iterator, Sequence

import numpy as np
from scipy.optimize import nnls

from ..contacts import Surface
from ..errors import ConfigError
from ..evaluate import evaluate_grasps
from ..finger_closing import close_fingers
from ..grasps import Grasp
from ..grippers import ArticulatedGripper, Gripper, get_gripper, known_gripper
from ..objects import GraspObject
from ..plugins import plugin_names
from .decomposition import ConvexPieces, decompose
from .hands import hand_model
from .trial import Scene, TrialResult, TrialSettings, TrialSpec, World

#: environment of the worker processes: one thread each
SINGLE_THREAD = {name: "1" for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
#: trials sent to a worker at a time
CHUNK = 4
#: by default, a worker process per this many grasps at most (a process costs ~1 s to start)
SMALL_BATCH = 16

SIM_COLUMNS = ("sim_success", "sim_slip_m", "sim_rotation_deg", "sim_unstable", "sim_outcome", "sim_force_N",
               "sim_palm_force_N", "sim_settle_m", "sim_settle_deg", "sim_contact_travel_m")


def simulate_grasps(
    obj: GraspObject,
    grasps: Sequence[Grasp],
    settings: TrialSettings | None = None,
    workers: int | None = None,
    pieces: ConvexPieces | None = None,
    pool: "TrialPool | None" = None,
    cache_dir: str | Path | None = None,
    min_grip_force_N: Sequence[float] | None = None,
) -> list[TrialResult]:
    """One PyBullet trial per grasp, in the grasps' order.

    settings : how trials run (default :class:`TrialSettings`: the gripper's F_max)
    workers : processes (default: one per CPU, at most one per ``SMALL_BATCH`` grasps; 1: in
        this process)
    pieces : the object's convex pieces (default: decomposed and cached; an attack passes
        :func:`~harness.simulation.decomposition.deform_pieces` of the original's)
    pool : an open :class:`TrialPool` to run in (``workers`` is then ignored)
    cache_dir : the cache root's override for the decomposition and the hand models
    min_grip_force_N : (G,) each grasp's MinGF, where the caller has it (for ``force_factor``;
        computed otherwise)
    """
    settings = settings or TrialSettings()
    grasps = list(grasps)
    if not grasps:
        return []
    unknown = sorted({g.gripper for g in grasps if not known_gripper(g.gripper)})
    if unknown:
        raise ConfigError(f"the simulator has no model of gripper {', '.join(map(repr, unknown))}; simulate "
                          f"grasps of a registered gripper ({', '.join(plugin_names('grippers'))})")
    forces = _forces(obj, grasps, settings, min_grip_force_N)
    if pieces is None:
        pieces = decompose(obj.vertices, obj.faces, settings.coacd,
                           cache_dir=None if cache_dir is None else Path(cache_dir) / "coacd", where=obj.name)
    results: list[TrialResult | None] = [None] * len(grasps)
    jobs: list[tuple[Scene, list[int], list[TrialSpec]]] = []
    surface = Surface(obj.vertices, obj.faces)
    for name in dict.fromkeys(g.gripper for g in grasps):
        gripper = get_gripper(name)
        scene = Scene(obj.name, pieces.vertices, obj.mass_kg, np.asarray(obj.com_m), np.asarray(obj.inertia_kg_m2),
                      obj.mu, obj.gamma_m,
                      hand_model(gripper, settings.fingertips, None if cache_dir is None else Path(cache_dir) / "urdf"),
                      settings)
        indices = []
        for i, g in enumerate(grasps):
            if g.gripper != name:
                continue
            if not np.isfinite(forces[i]):
                results[i] = TrialResult(g.id, False, np.nan, np.nan, False, "no_force", float("inf"), 0.0,
                                         detail="MinGF is infinite: no multiple of it is a force")
                continue
            indices.append(i)
        specs = trial_specs(surface, gripper, [grasps[i] for i in indices], forces[indices], settings.closing_speed)
        jobs.append((scene, indices, specs))
    with _pool_for(pool, workers, len(grasps)) as runner:
        for scene, indices, specs in jobs:
            for i, result in zip(indices, runner.run(scene, specs)):
                results[i] = result
    return results  # type: ignore[return-value]


def sim_metrics(
    obj: GraspObject,
    grasps: Sequence[Grasp],
    settings: TrialSettings | None = None,
    workers: int | None = None,
    pieces: ConvexPieces | None = None,
    pool: "TrialPool | None" = None,
    min_grip_force_N: Sequence[float] | None = None,
) -> list[dict]:
    """:func:`simulate_grasps` as one dict of the ``sim_*`` columns per grasp (for tables and
    results files: what the CLI and the attack add to each grasp's record)."""
    return [r.row() for r in simulate_grasps(obj, grasps, settings, workers, pieces, pool,
                                             min_grip_force_N=min_grip_force_N)]


def _forces(obj: GraspObject, grasps: list[Grasp], settings: TrialSettings, mingf) -> np.ndarray:
    if settings.force_N is not None:
        return np.full(len(grasps), float(settings.force_N))
    if settings.force_factor is not None:
        if mingf is None:
            mingf = evaluate_grasps(obj, grasps).metrics.min_grip_force_N
        return settings.force_factor * np.asarray(mingf, dtype=np.float64)
    return np.array([get_gripper(g.gripper).f_max_N for g in grasps])


def trial_specs(surface: Surface, gripper: Gripper, grasps: list[Grasp], forces_N: np.ndarray,
                speed_m_s: float) -> list[TrialSpec]:
    """How the hand starts and pushes in each grasp's trial (pads closing at ``speed_m_s``).

    A parallel jaw opens to the grasp's width, both fingers pushing. An articulated hand closes
    from open as the kinematic model does (all grasps at once); each touching finger then
    pushes with its most distal touching link's joint, backed off by the clearance to start,
    while its other joints hold; the fingers' forces (the largest ``force``) are shared so that
    they balance (:func:`balanced_forces`).
    """
    if not grasps:
        return []
    poses = np.stack([np.asarray(g.pose) for g in grasps])
    if not isinstance(gripper, ArticulatedGripper):
        halves = [0.5 * min(g.width_m if g.width_m is not None else gripper.max_width_m, gripper.max_width_m)
                  for g in grasps]
        return [TrialSpec(g.id, pose, np.array([half, half]), np.ones(2, dtype=bool), np.full(2, force),
                          np.full(2, speed_m_s), np.zeros(2, dtype=bool), float(force))
                for g, pose, half, force in zip(grasps, poses, halves, forces_N)]
    closings = close_fingers(surface, gripper, poses, min_fingers=1)
    frames = poses[:, None] @ gripper.joint_frames(np.stack([c.joints for c in closings]))  # (G, L, 4, 4)
    specs = []
    for g, closed, frame, force in zip(grasps, closings, frames, forces_N):
        start = gripper.open_joints.copy()
        driven = np.zeros(gripper.n_joints, dtype=bool)
        effort, speed = np.zeros(gripper.n_joints), np.zeros(gripper.n_joints)
        touching = list(np.flatnonzero(closed.touching))
        if closed.closing.contacts is not None:
            pushers = [max(k for k in touching if part.start <= k < part.stop) for part in gripper.joint_slices
                       if any(part.start <= k < part.stop for k in touching)]
            rows = [touching.index(link) for link in pushers]
            share = balanced_forces(closed.closing.contacts.normals[rows])
            for link, row, fraction in zip(pushers, rows, share):
                part = gripper.joint_slices[gripper.link_finger[link]]
                arm = closed.closing.contacts.points[row] - frame[link, :3, 3]
                axis = frame[link, :3, 0]
                lever = max(float(np.linalg.norm(arm - (arm @ axis) * axis)), 1e-3)
                start[part] = closed.joints[part]
                start[link] = max(gripper.lower_rad[link], closed.joints[link] - gripper.clearance_m / lever)
                driven[link] = True
                effort[link] = fraction * force * lever
                speed[link] = speed_m_s / lever
        specs.append(TrialSpec(g.id, poses[len(specs)], start, driven, effort, speed, closed.touching & ~driven,
                               float(force)))
    return specs


def balanced_forces(normals: np.ndarray) -> np.ndarray:
    """Fractions (k,) of the closing force, the largest 1, with which fingers pushing along these
    normals (k, 3) come closest to no net force (non-negative least squares)."""
    k = len(normals)
    system = np.vstack([normals.T, np.ones((1, k))])  # Σ f n = 0 and Σ f = 1
    share, _ = nnls(system, np.r_[np.zeros(3), 1.0])
    return share / share.max() if share.max() > 0 else np.ones(k)


# --- running trials ---------------------------------------------------------------------------

_WORLD: tuple[str, World] | None = None


def run_trials(scene: Scene, specs: list[TrialSpec]) -> list[TrialResult]:
    """Run trials in this process, in a world kept for the next call on the same scene."""
    global _WORLD
    key = scene.key
    if _WORLD is None or _WORLD[0] != key:
        if _WORLD is not None:
            _WORLD[1].close()
        _WORLD = (key, World(scene))
    world = _WORLD[1]
    return [world.run(spec, scene.settings) for spec in specs]


class TrialPool:
    """Worker processes for trials (``spawn``, one thread each), kept open across calls.

    Use as a context manager; ``workers=1`` runs trials in this process. The workers start (and
    import the simulator) when the pool is made.
    """

    def __init__(self, workers: int | None = None):
        self.workers = max(1, int(workers or os.cpu_count() or 1))
        self._pool: ProcessPoolExecutor | None = None
        if self.workers == 1:
            return
        if getattr(multiprocessing.current_process(), "_inheriting", False):
            raise ConfigError(_MAIN_GUARD)  # a worker re-running an unguarded script
        saved = {k: os.environ.get(k) for k in SINGLE_THREAD}
        os.environ.update(SINGLE_THREAD)
        try:
            self._pool = ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("spawn"))
            for started in [self._pool.submit(_started) for _ in range(self.workers)]:
                self._result(started)
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v

    def run(self, scene: Scene, specs: list[TrialSpec]) -> list[TrialResult]:
        if not specs:
            return []
        if self._pool is None:
            return run_trials(scene, specs)
        chunks = [self._pool.submit(run_trials, scene, specs[i:i + CHUNK]) for i in range(0, len(specs), CHUNK)]
        return [r for chunk in chunks for r in self._result(chunk)]

    def _result(self, future):
        try:
            return future.result()
        except BrokenProcessPool as err:
            self.close()
            raise ConfigError(f"a trial worker process died ({err}). {_MAIN_GUARD}") from err

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self) -> "TrialPool":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


_MAIN_GUARD = ("Trials in worker processes start them with Python's 'spawn' method, which imports the "
               "main script again: put the script's own code under  if __name__ == \"__main__\":  or run "
               "trials with workers=1.")


def _started() -> int:
    return os.getpid()


@contextlib.contextmanager
def _pool_for(pool: TrialPool | None, workers: int | None, n: int) -> Iterator[TrialPool]:
    if pool is not None:
        yield pool
        return
    default = min(os.cpu_count() or 1, -(-n // SMALL_BATCH))
    with TrialPool(min(workers, n) if workers else default) as own:
        yield own


__all__ = ["SIM_COLUMNS", "TrialPool", "TrialResult", "TrialSettings", "run_trials", "sim_metrics",
           "simulate_grasps", "trial_specs"]
