"""Grasps for an articulated three-finger gripper (default the Robotiq 3-Finger model).

Sample approach poses around the object: an approach axis uniform on the sphere, a roll about it
uniform, the tool-centre point aimed at a point of the object's bounding box (within
``aim_fraction`` of its half-extents about the centre), backed off along the approach until the
palm clears the object by ``palm_clearance_m``. Keep the poses where the open hand is free of the
object (python-fcl), close the fingers kinematically until they touch
(:func:`harness.finger_closing.close_fingers`: one contact per touching pad, the normal averaged
under the pad), keep closings whose hand, just short of touching, is free of the object, score
them at the contacts where the free object comes to rest (the settled model,
:func:`harness.settling.settle_fingers`, as ``evaluate`` finds them), and keep the grasps whose ``lift_margin`` (harness.physics, the gripper's F_max) is at least
``min_lift_margin``. Grasps are ranked by lift margin, near-duplicates (tool-centre points within
``min_separation_m`` and approach axes within ``min_approach_angle_deg``) suppressed; each carries
its contacts and its closed joint values. Seeded and deterministic.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harness.errors import ConfigError
from harness.evaluate import physics_for
from harness.finger_closing import close_fingers
from harness.settling import DEFAULT_CONTACT_MODEL, check_contact_model, settle_fingers
from harness.generation import SampledGenerator, distinct_best, require_at_least, settings_from
from harness.geometry import perpendiculars
from harness.grasps import Grasp
from harness.grippers import ArticulatedGripper, get_gripper
from harness.objects import GraspObject
from harness.physics import WrenchAnalysis, lift_margin

DEFAULT_GRIPPER = "robotiq-3f"
#: closed joints are pulled back by this fraction of their travel for the collision check
BACK_OFF_FRACTION = 0.03


@dataclass(frozen=True)
class ThreeFingerSettings:
    """Settings of the three-finger sampler.

    poses_per_round : approach poses sampled per round
    max_rounds : rounds before giving up on ``oversample × n`` candidates
    oversample : candidates gathered per grasp asked for, before ranking
    aim_fraction : how far from the bounding box's centre the TCP may aim (fraction of half-extents)
    palm_clearance_m : gap between the palm and the object in the open pose, m
    min_fingers : fingers that must touch
    min_lift_margin : the least F_max / MinGF a grasp must have
    min_separation_m, min_approach_angle_deg : near-duplicate suppression
    cone_edges : K of the friction cones
    contacts : the contact model the fingers close with (``settled``: the links' flat pads; the
        object's slide is the evaluation's, :mod:`harness.settling`; or ``fixed``)
    """

    poses_per_round: int = 300
    max_rounds: int = 10
    oversample: float = 2.0
    aim_fraction: float = 0.5
    palm_clearance_m: float = 0.01
    min_fingers: int = 2
    min_lift_margin: float = 1.0
    min_separation_m: float = 0.01
    min_approach_angle_deg: float = 15.0
    contacts: str = DEFAULT_CONTACT_MODEL
    cone_edges: int = 8

    def __post_init__(self) -> None:
        check_contact_model(self.contacts)
        require_at_least(self, {"poses_per_round": 1, "max_rounds": 1, "min_fingers": 1, "oversample": 1,
                                "palm_clearance_m": 0, "min_lift_margin": 0, "min_separation_m": 0,
                                "min_approach_angle_deg": 0, "cone_edges": 3})
        if not 0 <= self.aim_fraction <= 1:
            raise ConfigError("aim_fraction must be in [0, 1]")


class ThreeFingerGenerator(SampledGenerator):
    """Approach-and-close grasps for an articulated gripper."""

    name = "three-finger"

    def __init__(self, gripper: str = DEFAULT_GRIPPER, **settings):
        self.settings = settings_from(self.name, ThreeFingerSettings, settings)
        model = get_gripper(gripper)
        if not isinstance(model, ArticulatedGripper):
            raise ConfigError(f"generator 'three-finger' needs an articulated gripper (robotiq-3f), "
                              f"not the {model.kind} {gripper!r}; use the antipodal generator for it")
        self.gripper = model

    def approach_poses(self, obj: GraspObject, rng: np.random.Generator) -> np.ndarray:
        """(m, 4, 4) open-hand poses: random approach and roll, aimed into the bounding box,
        backed off until the palm clears the object."""
        s, g = self.settings, self.gripper
        m = s.poses_per_round
        z = rng.normal(size=(m, 3))
        z /= np.linalg.norm(z, axis=1, keepdims=True)
        a, b = perpendiculars(z)
        roll = 2 * np.pi * rng.random(m)
        x = np.cos(roll)[:, None] * a + np.sin(roll)[:, None] * b
        y = np.cross(z, x)
        lo, hi = obj.vertices.min(axis=0), obj.vertices.max(axis=0)
        aim = 0.5 * (lo + hi) + s.aim_fraction * 0.5 * (hi - lo) * (2 * rng.random((m, 3)) - 1)
        rotation = np.stack([x, y, z], axis=2)  # columns: gripper axes in the object frame
        local = np.einsum("mji,nj->mni", rotation, obj.vertices) - np.einsum("mji,mj->mi", rotation, aim)[:, None]
        half = 0.5 * g.palm_extents_m[:2] + s.palm_clearance_m
        over_palm = np.all(np.abs(local[..., :2] - g.palm_centre_m[:2]) <= half, axis=2)
        palm_top = g.palm_centre_m[2] + 0.5 * g.palm_extents_m[2] + s.palm_clearance_m
        back = np.where(over_palm, palm_top - local[..., 2], -np.inf).max(axis=1)
        poses = np.zeros((m, 4, 4))
        poses[:, :3, :3] = rotation
        poses[:, :3, 3] = aim - np.maximum(back, 0.0)[:, None] * z
        poses[:, 3, 3] = 1.0
        return poses

    def _round(self, obj, surface, collision, rng, rejected):
        g = self.gripper
        poses = self.approach_poses(obj, rng)
        free = np.array([not collision.in_collision(p, g.open_joints) for p in poses], dtype=bool)
        rejected["met the object with the hand open (too large for the hand?)"] += int((~free).sum())
        poses = poses[free]
        closings = close_fingers(surface, g, poses, min_fingers=self.settings.min_fingers,
                                 pads=self.settings.contacts == "settled")
        out_p, out_q, out_c = [], [], []
        for pose, closed in zip(poses, closings):
            if closed.closing.contacts is None:
                rejected[f"closed on fewer than {self.settings.min_fingers} fingers"] += 1
                continue
            short = g.open_joints + (1.0 - BACK_OFF_FRACTION) * (closed.joints - g.open_joints)
            if collision.in_collision(pose, short):
                rejected["had a link other than a pad pass through the object"] += 1
                continue  # a link other than a pad, or the palm, would pass through the object
            out_p.append(pose)
            out_q.append(closed.joints)
            out_c.append(closed.closing.contacts)
        if self.settings.contacts == "settled" and out_p:
            # the contacts scored are where the free object comes to rest, as evaluate finds them
            settled = [s.closing.contacts for s in settle_fingers(surface, g, np.stack(out_p), obj.mu)]
            keep = [i for i, c in enumerate(settled) if c is not None]
            rejected["slid out of the fingers while they balanced"] += len(out_p) - len(keep)
            out_p, out_q, out_c = [out_p[i] for i in keep], [out_q[i] for i in keep], [settled[i] for i in keep]
        return out_p, out_q, out_c

    def _rank(self, obj, poses, joints, contacts, n):
        if not poses:
            return []
        s = self.settings
        analysis = WrenchAnalysis(contacts, physics_for(obj, self.gripper.f_max_N, s.cone_edges))
        score = lift_margin(analysis)
        order = [i for i in np.argsort(-score, kind="stable") if score[i] >= s.min_lift_margin and score[i] > 0]
        kept = distinct_best(order, np.array([p[:3, 3] for p in poses]), np.array([p[:3, 2] for p in poses]), n,
                             s.min_separation_m, s.min_approach_angle_deg, axis_sign_matters=True)
        return [
            Grasp(id=f"g{rank:04d}", gripper=self.gripper.name, pose=poses[i], contacts=contacts[i],
                  joints=joints[i], score=float(score[i]))
            for rank, i in enumerate(kept)
        ]
