"""One grasp trial in PyBullet (metrics.md §5), and the world it runs in.

A :class:`World` holds one PyBullet DIRECT client with one object and one hand and is reused for
every trial on them; each trial first restores the state saved when the world was built, so a
trial's outcome does not depend on the trials before it (nor on how trials are split among
processes). The trial:

1. the hand opens at the grasp pose (a parallel jaw to the grasp's opening, an articulated hand
   to its closed joints with the driven joints backed off by the gripper's clearance); a hand
   that starts deeper than ``penetration_tol_m`` in the object's convex pieces (the shapes
   themselves, Bullet's collision margin taken off) is not run (outcome ``start_collision``);
2. close, ``close_s``: gravity is off (the object floats where it stands, as on a table without
   friction), the fingers close at ``closing_speed`` with at most the trial's force: each finger
   joint's velocity motor is limited to that force, so blocked fingers push with it along their
   closing axis. A parallel jaw's two fingers are geared together (as the Panda's and the
   2F-85's are): they push with twice the force between them, shared as the load requires. An
   articulated finger pushes with its most distal touching link's joint (torque = its share of
   the force × that joint's distance to the contact); its other joints hold;
3. lift ``lift_m`` along +z of the object frame over ``lift_s`` (minimum-jerk), gravity on;
4. hold ``hold_s``; then, if ``shake_s`` > 0, shake along a seeded random direction.

Gravity acts on the object alone (an external force at its centre of mass every step): the hand
is driven by its joints, as an arm's controller would, so its own weight, which would add to or
take from the finger force, plays no part.

Outcomes: the object's motion relative to the palm from the end of closing to the end gives
``slip_m`` (of the centre of mass) and ``rotation_deg``; ``success`` = both under their limits.
Its motion while the fingers close (from the placed pose to the end of closing) is reported apart
as ``settle_m`` and ``settle_deg``: a floating object that the fingers meet where their forces
cannot balance slides or turns into a pose where they can, and then holds. A static contact
model scores the grasp where it was placed; these say how far from there the object came to
rest. ``contact_travel_m`` is how far the fingers' contacts moved over the object's surface from
the end of closing to the end (the largest over the finger links touching at both moments): a
grasp that slides under the load onto a spot where it can hold, within the slip limit, shows it
there.
A trial ends early once the object is ``drop_m`` away (``dropped``; the motion is then what it
was at that moment). A NaN or a jump of the object's speed (more than ``jump_m_s`` or
``jump_rad_s`` in one step) marks the trial ``unstable``: neither success nor failure.

Friction (Bullet multiplies the two bodies' coefficients, and adds spinning friction as
``spin_a · mu_b + spin_b · mu_a``): the hand gets lateral friction 1 and no spinning or rolling
friction, the object its ``mu`` (lateral) and ``gamma_m`` (spinning), so a contact gets ``mu``
and ``gamma_m`` exactly; the simulator's friction cone is Bullet's (two friction directions).
"""

from __future__ import annotations

import hashlib
import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from ._quiet import pybullet
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from ..errors import ConfigError
from ..objects import GRAVITY_M_S2
from .decomposition import CoacdSettings
from .hands import CARRIAGE_JOINTS, HandModel

#: the hand's friction (metrics.md §5: 1, so that a contact gets the object's mu)
HAND_FRICTION = 1.0
#: the carriage's motor force limit, N, and its position gain: it follows its path stiffly
CARRIAGE_FORCE_N = 2000.0
CARRIAGE_GAIN = 0.8
#: torque with which an articulated finger's non-driven joints hold, N·m
HOLD_TORQUE_NM = 50.0
HOLD_GAIN = 1.0
#: how often the object's motion relative to the palm is checked (for an early end), steps
CHECK_EVERY = 12
#: Bullet's collision margin on convex hulls, m: it grows the object's pieces and a hand's mesh
#: links by this much all round (spheres and boxes it leaves as they are), so a contact's
#: distance is the shapes' gap less both margins. Set explicitly (it is PyBullet's default) so
#: that the start check can measure depth in the shapes themselves.
COLLISION_MARGIN_M = 0.001


@dataclass(frozen=True)
class TrialSettings:
    """How a trial runs.

    force_N : closing force per finger, N (default: the gripper's F_max)
    force_factor : instead, this multiple of each grasp's MinGF
    time_step_s, solver_iterations : Bullet's fixed step and its solver's iterations (all of
        them every step: no early exit on a small residual). At 100 iterations, most held
        three-finger trials at F_max and some parallel-jaw ones were not converged: the object
        crept round in the fingers and the verdict was the solver's
        (``benchmarks/sim_convergence.py`` against 960 steps/s at 1000 iterations)
    close_s, closing_speed : closing time, s, and the pads' closing speed, m/s
    lift_m, lift_s, hold_s : the lift (along +z of the object frame) and the hold
    shake_s, shake_amplitude_m, shake_hz : the optional shake (0 s: none)
    slip_limit_m, rotation_limit_deg : what counts as held
    drop_m : relative motion at which a trial ends early
    jump_m_s, jump_rad_s : the speed jump in one step that marks a blow-up
    penetration_tol_m : how deep the open hand may start in the object's convex pieces, m
    fingertips : ``pads`` (the fingers' own shape) or ``points`` (a parallel jaw's pads as
        spheres of the pad radius: the model's point contacts; see :mod:`harness.simulation.hands`)
    coacd : the decomposition preset or settings
    seed : seeds the shake's direction
    """

    force_N: float | None = None
    force_factor: float | None = None
    time_step_s: float = 1.0 / 240.0
    solver_iterations: int = 1000
    close_s: float = 0.3
    closing_speed: float = 0.1
    lift_m: float = 0.10
    lift_s: float = 1.0
    hold_s: float = 1.0
    shake_s: float = 0.0
    shake_amplitude_m: float = 0.01
    shake_hz: float = 2.0
    slip_limit_m: float = 0.01
    rotation_limit_deg: float = 10.0
    drop_m: float = 0.05
    jump_m_s: float = 1.0
    jump_rad_s: float = 50.0
    penetration_tol_m: float = 0.002
    fingertips: str = "points"
    coacd: str | CoacdSettings = "fast"
    seed: int = 0

    def __post_init__(self) -> None:
        if self.force_N is not None and self.force_factor is not None:
            raise ConfigError("give the closing force in newtons or as a multiple of MinGF, not both")
        for name in ("force_N", "force_factor"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                raise ConfigError(f"{name} must be a positive number, not {value!r}")
        for name in ("time_step_s", "closing_speed", "lift_s", "slip_limit_m", "rotation_limit_deg", "drop_m"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"trial setting {name} must be positive")
        for name in ("close_s", "hold_s", "shake_s", "lift_m"):
            if getattr(self, name) < 0:
                raise ConfigError(f"trial setting {name} must be ≥ 0")
        if int(self.solver_iterations) < 1:
            raise ConfigError("solver_iterations must be ≥ 1")

    def steps(self, seconds: float) -> int:
        return int(round(seconds / self.time_step_s))


@dataclass(frozen=True)
class TrialResult:
    """The outcome of one trial.

    grasp_id : the grasp's id
    success : held after the hold (and shake): moved < slip_limit_m and turned < rotation_limit_deg
    slip_m : motion of the centre of mass relative to the palm, m (NaN when not run)
    rotation_deg : rotation relative to the palm, degrees (NaN when not run)
    unstable : the solver blew up: neither success nor failure
    outcome : one of ``held``, ``slipped``, ``dropped``, ``unstable``, ``start_collision``,
        ``no_force`` (MinGF is infinite, so no multiple of it is a force)
    force_N : the closing force per finger, N
    simulated_s : simulated time, s
    palm_force_N : normal force between the palm and the object at the end, N (a grasp the
        palm carries is one the contact model, which knows only the fingers, does not describe)
    settle_m, settle_deg : the object's motion relative to the palm while the fingers closed,
        m (of the centre of mass) and degrees (NaN when not run)
    contact_travel_m : how far the contacts moved over the object from the end of closing to
        the end, m: the largest over the finger links touching at both moments (NaN when none
        did, or not run)
    detail : what went wrong, where something did
    """

    grasp_id: str
    success: bool
    slip_m: float
    rotation_deg: float
    unstable: bool
    outcome: str
    force_N: float
    simulated_s: float
    palm_force_N: float = float("nan")
    settle_m: float = float("nan")
    settle_deg: float = float("nan")
    contact_travel_m: float = float("nan")
    detail: str | None = None

    def row(self) -> dict:
        """The ``sim_*`` columns of this trial."""
        return {"sim_success": self.success, "sim_slip_m": self.slip_m, "sim_rotation_deg": self.rotation_deg,
                "sim_unstable": self.unstable, "sim_outcome": self.outcome, "sim_force_N": self.force_N,
                "sim_palm_force_N": self.palm_force_N, "sim_settle_m": self.settle_m, "sim_settle_deg": self.settle_deg,
                "sim_contact_travel_m": self.contact_travel_m}


@dataclass(frozen=True, eq=False)
class Scene:
    """What a world is built from (picklable, sent to worker processes).

    pieces : convex pieces' vertices, object frame, m
    mass_kg, com_m (3,), inertia_kg_m2 (3, 3) about the centre of mass, mu, gamma_m : the object
    hand : the gripper's simulator model
    """

    object_name: str
    pieces: tuple[np.ndarray, ...]
    mass_kg: float
    com_m: np.ndarray
    inertia_kg_m2: np.ndarray
    mu: float
    gamma_m: float
    hand: HandModel
    settings: TrialSettings

    @property
    def key(self) -> str:
        digest = hashlib.sha256()
        for v in self.pieces:
            digest.update(np.ascontiguousarray(v, dtype="<f8").tobytes())
        digest.update(repr((self.mass_kg, self.com_m.tolist(), self.inertia_kg_m2.tolist(), self.mu, self.gamma_m,
                            str(self.hand.urdf_path), self.settings.time_step_s,
                            self.settings.solver_iterations)).encode())
        return digest.hexdigest()


@dataclass(frozen=True, eq=False)
class TrialSpec:
    """One trial to run.

    pose : (4, 4) grasp pose, gripper → object frame
    opening : (F,) the finger joints' start values (a parallel jaw: half its opening per finger)
    driven : (F,) bool, the joints that push (force-limited); the others hold their start value
    effort : (F,) the driven joints' force (N) or torque (N·m) limit
    speed : (F,) the driven joints' closing speed (m/s or rad/s)
    touching : (F,) bool, links that start touching the object (an articulated finger's held
        links): the start-collision check leaves them out
    force_N : the closing force per finger, N
    """

    grasp_id: str
    pose: np.ndarray
    opening: np.ndarray
    driven: np.ndarray
    effort: np.ndarray
    speed: np.ndarray
    touching: np.ndarray
    force_N: float


def configure_engine(client: int, settings: TrialSettings) -> None:
    """A trial's engine parameters on a client: its fixed time step, its solver iterations all run
    every step (no early exit on a small residual), and Bullet's sequential-impulse solver, named
    although it is PyBullet's default: PyBullet's MLCP solvers (Dantzig, PGS) leave out spinning
    friction, so a ball held at 0.95 × its spin limit turned at 25 rad/s under them."""
    pybullet.setPhysicsEngineParameter(fixedTimeStep=settings.time_step_s,
                                       numSolverIterations=int(settings.solver_iterations), numSubSteps=0,
                                       deterministicOverlappingPairs=1, solverResidualThreshold=0.0,
                                       constraintSolverType=pybullet.CONSTRAINT_SOLVER_LCP_SI, physicsClientId=client)


def set_contact_materials(body: int, links: list[int], lateral: float, spinning: float, client: int) -> None:
    """Friction of a body's links (-1: the base); rolling friction off."""
    for link in links:
        pybullet.changeDynamics(body, link, lateralFriction=lateral, spinningFriction=spinning, rollingFriction=0.0,
                                restitution=0.0, physicsClientId=client)


def object_body(client: int, pieces: tuple[np.ndarray, ...], mass_kg: float, com_m: np.ndarray,
                inertia_kg_m2: np.ndarray, mu: float, gamma_m: float) -> tuple[int, np.ndarray]:
    """The object as a free body at the origin of the world (its frame): a compound of its convex
    pieces (each (n, 3) m) with its mass, centre of mass (3,) m and inertia (3, 3) kg m² about it,
    no damping, and its friction. Returns the body and its inertial frame's orientation (a quaternion,
    x y z w), which Bullet needs again to place the body by its centre of mass."""
    with tempfile.TemporaryDirectory(prefix="advgrasp-pieces-") as folder:
        path = Path(folder) / "pieces.obj"
        path.write_text(pieces_obj_text(pieces))
        shape = pybullet.createCollisionShape(pybullet.GEOM_MESH, fileName=str(path), physicsClientId=client)
    moments, axes = np.linalg.eigh(inertia_kg_m2)
    if np.linalg.det(axes) < 0:
        axes[:, 0] *= -1
    orientation = Rotation.from_matrix(axes).as_quat()
    body = pybullet.createMultiBody(baseMass=mass_kg, baseCollisionShapeIndex=shape, basePosition=[0, 0, 0],
                                    baseInertialFramePosition=np.asarray(com_m).tolist(),
                                    baseInertialFrameOrientation=orientation.tolist(), physicsClientId=client)
    pybullet.changeDynamics(body, -1, localInertiaDiagonal=np.maximum(moments, 1e-9).tolist(),
                            linearDamping=0.0, angularDamping=0.0, collisionMargin=COLLISION_MARGIN_M,
                            physicsClientId=client)
    set_contact_materials(body, [-1], mu, gamma_m, client)
    return body, orientation


def pieces_obj_text(pieces: tuple[np.ndarray, ...]) -> str:
    """The pieces as one OBJ with an object per piece (PyBullet makes it a compound of hulls)."""
    lines, offset = [], 1
    for i, v in enumerate(pieces):
        lines.append(f"o piece{i}")
        lines += [f"v {a:.9g} {b:.9g} {c:.9g}" for a, b, c in v]
        lines += [f"f {a + offset} {b + offset} {c + offset}" for a, b, c in ConvexHull(v).simplices]
        offset += len(v)
    return "\n".join(lines) + "\n"


class World:
    """A PyBullet DIRECT client holding one object and one hand (built with the scene's time step
    and solver iterations; every other setting is the trial's own)."""

    def __init__(self, scene: Scene):
        self.scene = scene
        s = self.settings = scene.settings
        self.client = c = pybullet.connect(pybullet.DIRECT)
        configure_engine(c, s)
        pybullet.setGravity(0, 0, 0, physicsClientId=c)
        self.object, self.inertial_orientation = object_body(c, scene.pieces, scene.mass_kg, scene.com_m,
                                                             scene.inertia_kg_m2, scene.mu, scene.gamma_m)
        self.hand = pybullet.loadURDF(str(scene.hand.urdf_path), useFixedBase=True,
                                      flags=pybullet.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c)
        names = {pybullet.getJointInfo(self.hand, j, physicsClientId=c)[1].decode(): j
                 for j in range(pybullet.getNumJoints(self.hand, physicsClientId=c))}
        self.carriage = [names[n] for n in CARRIAGE_JOINTS]
        self.palm = names["carriage_z"]
        self.fingers = [names[n] for n in scene.hand.finger_joints]
        set_contact_materials(self.hand, [self.palm, *self.fingers], HAND_FRICTION, 0.0, c)
        self.margins = {}  # per hand link, its collision margin, m
        for link in (-1, *names.values()):
            meshes = any(shape[2] == pybullet.GEOM_MESH
                         for shape in pybullet.getCollisionShapeData(self.hand, link, physicsClientId=c))
            self.margins[link] = COLLISION_MARGIN_M if meshes else 0.0
            pybullet.changeDynamics(self.hand, link, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                                    collisionMargin=COLLISION_MARGIN_M, physicsClientId=c)
        if scene.hand.kind == "parallel_jaw":
            gear = pybullet.createConstraint(self.hand, self.fingers[0], self.hand, self.fingers[1],
                                             pybullet.JOINT_GEAR, [0, 1, 0], [0, 0, 0], [0, 0, 0], physicsClientId=c)
            pybullet.changeConstraint(gear, gearRatio=-1, maxForce=10000, erp=0.2, physicsClientId=c)
        self.initial_state = pybullet.saveState(physicsClientId=c)

    def close(self) -> None:
        pybullet.disconnect(self.client)

    # --- one trial -------------------------------------------------------------------------

    def run(self, spec: TrialSpec, settings: TrialSettings | None = None) -> TrialResult:
        """One trial; ``settings`` (default the scene's) must share the world's time step and
        solver iterations."""
        s = self.settings = settings or self.scene.settings
        c = self.client
        pybullet.restoreState(self.initial_state, physicsClientId=c)
        self._forget_contacts()
        self._place(spec)
        depth = self._start_depth(spec)
        if depth > s.penetration_tol_m:
            return self._result(spec, "start_collision", np.nan, np.nan, 0.0,
                                f"the open hand starts {depth * 1000:.1f} mm deep in the object's convex pieces")
        self._drive_fingers(spec)
        rng = np.random.default_rng(s.seed)
        shake_axis = rng.normal(size=3)
        shake_axis /= np.linalg.norm(shake_axis)
        tracker = _Tracker(s)
        placed = self._relative_pose()
        steps = 0
        for phase, n in (("close", s.steps(s.close_s)), ("lift", s.steps(s.lift_s)), ("hold", s.steps(s.hold_s)),
                         ("shake", s.steps(s.shake_s))):
            if phase == "lift":
                tracker.reference = self._relative_pose()
                tracker.settle = _motion(placed, tracker.reference)
                tracker.contacts = self._contacts_on_object()
            for i in range(n):
                if phase in ("lift", "shake") or (phase == "hold" and i == 0):  # the hold's target stays
                    self._move_carriage(phase, (i + 1) / n, shake_axis)
                state = self._step(gravity=phase != "close")
                steps += 1
                jump = tracker.jump(*state)
                if jump:
                    return self._result(spec, "unstable", np.nan, np.nan, steps * s.time_step_s, jump)
                if phase != "close" and steps % CHECK_EVERY == 0:
                    slip, _ = _motion(tracker.reference, self._relative_pose())
                    if slip > s.drop_m:
                        return self._finish(spec, tracker, steps, "dropped")
        return self._finish(spec, tracker, steps, None)

    def _start_depth(self, spec: TrialSpec) -> float:
        """How deep the placed hand is in the object's pieces, m (0 when apart): the deepest of
        its links', less the links the spec lets start touching, with both shapes' margins off."""
        c = self.client
        pybullet.performCollisionDetection(physicsClientId=c)
        allowed = {link for link, touching in zip(self.fingers, spec.touching) if touching}
        return max([0.0, *(-p[8] - COLLISION_MARGIN_M - self.margins[p[3]]
                            for p in pybullet.getContactPoints(self.hand, self.object, physicsClientId=c)
                            if p[3] not in allowed)])

    def _forget_contacts(self) -> None:
        """Break the hand-object contact manifolds that the trial before left: restoreState keeps
        them, and their warm-start impulses carried into this trial's first steps (a mug grasp
        slipped 3.19 mm after four others in the same world, 2.66 mm in a fresh one)."""
        pybullet.resetBasePositionAndOrientation(self.object, [100.0, 100.0, 100.0], [0.0, 0.0, 0.0, 1.0],
                                                 physicsClientId=self.client)
        pybullet.performCollisionDetection(physicsClientId=self.client)

    def _place(self, spec: TrialSpec) -> None:
        c = self.client
        pose = spec.pose
        pybullet.resetBasePositionAndOrientation(self.hand, pose[:3, 3].tolist(),
                                                 Rotation.from_matrix(pose[:3, :3]).as_quat().tolist(), physicsClientId=c)
        for joint in self.carriage:
            pybullet.resetJointState(self.hand, joint, 0.0, 0.0, physicsClientId=c)
        for joint, value in zip(self.fingers, spec.opening):
            pybullet.resetJointState(self.hand, joint, float(value), 0.0, physicsClientId=c)
        pybullet.resetBasePositionAndOrientation(self.object, self.scene.com_m.tolist(), self.inertial_orientation.tolist(),
                                                 physicsClientId=c)
        pybullet.resetBaseVelocity(self.object, [0, 0, 0], [0, 0, 0], physicsClientId=c)
        self.up = pose[2, :3].tolist()  # object +z in the mount frame
        self.mount_rotation = pose[:3, :3]

    def _drive_fingers(self, spec: TrialSpec) -> None:
        c = self.client
        pybullet.setJointMotorControlArray(self.hand, self.carriage, pybullet.POSITION_CONTROL, targetPositions=[0.0] * 3,
                                           forces=[CARRIAGE_FORCE_N] * 3, positionGains=[CARRIAGE_GAIN] * 3,
                                           physicsClientId=c)
        sign = -1.0 if self.scene.hand.kind == "parallel_jaw" else 1.0  # a jaw closes as its joints shrink
        for joint, value, driven, effort, speed in zip(self.fingers, spec.opening, spec.driven, spec.effort, spec.speed):
            if driven:
                pybullet.setJointMotorControl2(self.hand, joint, pybullet.VELOCITY_CONTROL, targetVelocity=sign * float(speed),
                                               force=float(effort), physicsClientId=c)
            else:
                pybullet.setJointMotorControl2(self.hand, joint, pybullet.POSITION_CONTROL, targetPosition=float(value),
                                               force=HOLD_TORQUE_NM, positionGain=HOLD_GAIN, physicsClientId=c)

    def _move_carriage(self, phase: str, u: float, shake_axis: np.ndarray) -> None:
        s = self.settings
        if phase == "lift":
            height = s.lift_m * (10 * u**3 - 15 * u**4 + 6 * u**5)
            speed = s.lift_m * (30 * u**2 - 60 * u**3 + 30 * u**4) / s.lift_s
            target, velocity = [height * a for a in self.up], [speed * a for a in self.up]
        elif phase == "hold":
            target, velocity = [s.lift_m * a for a in self.up], [0.0, 0.0, 0.0]
        else:
            angle = 2 * math.pi * s.shake_hz * u * s.shake_s
            axis = (self.mount_rotation.T @ shake_axis).tolist()
            offset = s.shake_amplitude_m * math.sin(angle)
            speed = s.shake_amplitude_m * 2 * math.pi * s.shake_hz * math.cos(angle)
            target = [s.lift_m * a + offset * b for a, b in zip(self.up, axis)]
            velocity = [speed * b for b in axis]
        pybullet.setJointMotorControlArray(
            self.hand, self.carriage, pybullet.POSITION_CONTROL, targetPositions=target,
            targetVelocities=velocity, forces=[CARRIAGE_FORCE_N] * 3, positionGains=[CARRIAGE_GAIN] * 3,
            physicsClientId=self.client)

    def _step(self, gravity: bool) -> tuple[tuple, tuple]:
        c = self.client
        if gravity:
            com = pybullet.getBasePositionAndOrientation(self.object, physicsClientId=c)[0]
            pybullet.applyExternalForce(self.object, -1, [0.0, 0.0, -self.scene.mass_kg * GRAVITY_M_S2], com,
                                        pybullet.WORLD_FRAME, physicsClientId=c)
        pybullet.stepSimulation(physicsClientId=c)
        return pybullet.getBaseVelocity(self.object, physicsClientId=c)

    def _relative_pose(self) -> tuple[tuple, tuple]:
        """The object's inertial frame in the palm's frame: position (3,) m and quaternion (4,)
        x y z w."""
        c = self.client
        palm = pybullet.getLinkState(self.hand, self.palm, computeForwardKinematics=True, physicsClientId=c)
        position, orientation = pybullet.getBasePositionAndOrientation(self.object, physicsClientId=c)
        return _in_frame(palm[4], palm[5], position, orientation)

    def _contacts_on_object(self) -> dict[int, np.ndarray]:
        """Per touching finger link, its contact point in the object's inertial frame (3,), m
        (PyBullet's base frame: rigid with the object, centred on its centre of mass): the
        normal-force-weighted mean of Bullet's contact points."""
        c = self.client
        position, orientation = pybullet.getBasePositionAndOrientation(self.object, physicsClientId=c)
        points: dict[int, list] = {}
        for p in pybullet.getContactPoints(self.hand, self.object, physicsClientId=c):
            if p[3] in self.fingers and p[9] > 0:
                points.setdefault(p[3], []).append((p[9], p[6]))
        out = {}
        for link, hits in points.items():
            weights = np.array([w for w, _ in hits])
            world = np.average(np.array([q for _, q in hits]), axis=0, weights=weights)
            out[link] = np.array(_in_frame(position, orientation, world, (0.0, 0.0, 0.0, 1.0))[0])
        return out

    def _finish(self, spec: TrialSpec, tracker: "_Tracker", steps: int, outcome: str | None) -> TrialResult:
        s = self.settings
        slip, turn = _motion(tracker.reference, self._relative_pose())
        if not (np.isfinite(slip) and np.isfinite(turn)):
            return self._result(spec, "unstable", np.nan, np.nan, steps * s.time_step_s, "NaN in the object's pose")
        held = slip < s.slip_limit_m and turn < s.rotation_limit_deg
        outcome = outcome or ("held" if held else "slipped")
        palm = sum(p[9] for p in pybullet.getContactPoints(self.hand, self.object, linkIndexA=self.palm,
                                                            physicsClientId=self.client))
        end = self._contacts_on_object()
        moved = [np.linalg.norm(end[link] - point) for link, point in tracker.contacts.items() if link in end]
        return self._result(spec, outcome, slip, turn, steps * s.time_step_s, None, success=outcome == "held",
                            palm_force_N=palm, settle=tracker.settle, travel=max(moved, default=np.nan))

    def _result(self, spec, outcome, slip, turn, simulated, detail, success=False, palm_force_N=np.nan,
                settle=(np.nan, np.nan), travel=np.nan) -> TrialResult:
        return TrialResult(spec.grasp_id, bool(success), float(slip), float(turn), outcome == "unstable", outcome,
                           float(spec.force_N), float(simulated), float(palm_force_N), float(settle[0]),
                           float(settle[1]), float(travel), detail)


class _Tracker:
    """Watches the object's velocity for NaNs and jumps; holds the reference relative pose (the
    end of closing), the motion that led to it and the contacts there."""

    def __init__(self, settings: TrialSettings):
        self.settings = settings
        self.last: tuple[tuple, tuple] | None = None
        self.reference = np.eye(4)
        self.settle = (np.nan, np.nan)
        self.contacts: dict[int, np.ndarray] = {}

    def jump(self, v: tuple, w: tuple) -> str | None:
        s = self.settings
        if not all(map(math.isfinite, v + w)):
            return "NaN in the object's velocity"
        if self.last is not None:
            dv = math.dist(v, self.last[0])
            dw = math.dist(w, self.last[1])
            if dv > s.jump_m_s or dw > s.jump_rad_s:
                return f"the object's speed jumped by {dv:.3g} m/s, {dw:.3g} rad/s in one step"
        self.last = (v, w)
        return None


def _in_frame(frame_position, frame_orientation, position, orientation) -> tuple[tuple, tuple]:
    """A pose (position, quaternion x y z w) given in the world, in the frame of another."""
    inverse = _conjugate(frame_orientation)
    return _rotate(inverse, [a - b for a, b in zip(position, frame_position)]), _multiply(inverse, orientation)


def _motion(reference: tuple[tuple, tuple], now: tuple[tuple, tuple]) -> tuple[float, float]:
    """Translation (m) and rotation angle (degrees) between two relative poses (position,
    quaternion x y z w)."""
    x, y, z, w = _multiply(_conjugate(reference[1]), now[1])
    turn = 2.0 * math.atan2(math.sqrt(x * x + y * y + z * z), abs(w))
    return math.dist(now[0], reference[0]), math.degrees(turn)


# Quaternions (x, y, z, w) in plain floats: the relative pose is taken every few steps, where
# scipy's rotations cost more than the step, and PyBullet's own transform helpers are float32
# (multiplyTransforms, getDifferenceQuaternion: errors of 1e-8).
def _multiply(a, b) -> tuple[float, float, float, float]:
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


def _conjugate(q) -> tuple[float, float, float, float]:
    return -q[0], -q[1], -q[2], q[3]


def _rotate(q, v) -> tuple[float, float, float]:
    """``v`` turned by ``q`` (normalised: PyBullet's quaternions are unit only to about 1e-8)."""
    scale = 1.0 / (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return tuple(scale * a for a in _multiply(_multiply(q, (*v, 0.0)), _conjugate(q))[:3])
