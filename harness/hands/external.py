"""Hand grasps made elsewhere (the real SemGrasp, any other hand-grasp model), given as posed hand
vertices: (N, V, 3) in the object frame, m, with the topology of the harness's hand model (Anny's
1609 vertices by default, MANO's with the mano backend; MANO parameters are posed into vertices
by :meth:`harness.hands.mano_hand.ManoHand.pose_parameters` first).

The contacts are found from the vertices as hand-optim's are (:func:`harness.hands.contacts.hand_contacts`:
vertices within 3 mm, one contact per touching segment), so every metric applies. No joint
values are fitted: the grasp's ``pose`` is the hand frame fitted rigidly (Kabsch) to the palm's
vertices, its ``joints`` none, and its ``hand`` record keeps the vertices (rounded to 0.01 mm)
and their source, so that the same hand can be placed on a deformed object, drawn and scored
(:func:`harness.hands.grasps.grasp_hand`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import GraspFileError
from ..grasps import Grasp
from ..objects import GraspObject
from .contacts import hand_contacts
from .grasps import hand_record
from .gripper import NAME
from .model import HandModel
from .regions import ObjectRegions
from .skeleton import PALM

#: decimals of the vertices a grasp keeps (metres: 0.01 mm)
VERTEX_DECIMALS = 5
#: a hand larger than this across is not in metres
MAX_HAND_EXTENT_M = 1.0


def hand_frame_pose(hand: HandModel, vertices: np.ndarray) -> np.ndarray:
    """(4, 4) the hand frame's pose in the object frame that best maps the rest palm onto the
    palm of posed vertices (V, 3) (least squares, a proper rotation)."""
    rest = hand.rest_in_hand_frame[0]
    palm = hand.labels.part == PALM
    a, b = rest[palm], vertices[palm]
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    u, _, vt = np.linalg.svd((a - ca).T @ (b - cb))
    d = np.sign(np.linalg.det(vt.T @ u.T))
    rotation = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    pose = np.eye(4)
    pose[:3, :3] = rotation
    pose[:3, 3] = cb - rotation @ ca
    return pose


def check_vertices(hand: HandModel, vertices: np.ndarray, where: str) -> np.ndarray:
    """(N, V, 3) float64 hand vertices, or a :class:`GraspFileError` that says what is wrong."""
    vertices = np.asarray(vertices, dtype=np.float64)
    V = len(hand.rest_vertices)
    if vertices.ndim == 2:
        vertices = vertices[None]
    if vertices.ndim != 3 or vertices.shape[1:] != (V, 3):
        raise GraspFileError(f"{where}: hand vertices must be an (N, {V}, 3) array for the hand {hand.name}, "
                             f"got shape {vertices.shape}")
    if not np.isfinite(vertices).all():
        raise GraspFileError(f"{where}: the hand vertices hold NaN or infinite values")
    extent = np.ptp(vertices, axis=1).max() if len(vertices) else 0.0
    if extent > MAX_HAND_EXTENT_M:
        raise GraspFileError(f"{where}: a hand spans {extent:.3g} across; give the vertices in metres")
    return vertices


def vertex_grasps(hand: HandModel, obj: GraspObject, regions: ObjectRegions, vertices: np.ndarray, source: str,
                  instructions: Sequence[str | None], scores: Sequence[float] | None = None) -> list[Grasp]:
    """Grasps of posed hands (vertices (N, V, 3), checked) on an object (module docstring); ids
    ``hand-0000``, ... in order. A hand that touches nothing gets no contacts."""
    grasps = []
    for i, posed in enumerate(vertices):
        found = hand_contacts(obj.vertices, obj.faces, posed, hand.labels, regions)
        record = {**hand_record(hand, found), "source": source,
                  "vertices": np.round(posed, VERTEX_DECIMALS).tolist()}
        grasps.append(Grasp(id=f"hand-{i:04d}", gripper=NAME, pose=hand_frame_pose(hand, posed),
                            contacts=found.contacts if len(found) else None,
                            score=None if scores is None else float(scores[i]), instruction=instructions[i],
                            hand=record))
    return grasps
