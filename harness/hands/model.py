"""One interface for every hand backend: pose parameters → vertices, faces, joints, labels, limits.

A backend (:mod:`harness.hands.anny_hand`, :mod:`harness.hands.mano_hand`) supplies its rest
mesh, the joint that dominates each vertex's skinning, its skeleton at rest and ``skin``: joint
rotations (the common order and convention of :mod:`harness.hands.skeleton`) → posed vertices
and joints in its model frame. Everything else — degrees of freedom, limits, the hand frame,
vertex labels, the closed mesh — is built here from those, the same way for every backend.

A hand pose is the hand frame's pose in the object frame (the grasp's pose, 4×4) and the 22
joint values; the hand frame is that of :attr:`HandModel.frame`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import torch

from .closed import ClosedMesh, closed_mesh
from .labels import VertexLabels, vertex_labels
from .skeleton import (
    DOF_TABLE,
    N_JOINTS,
    Skeleton,
    dof_names,
    fingertip_vertices,
    local_rotations,
    lower_limits,
    upper_limits,
)


def rotation_from_6d(r: torch.Tensor) -> torch.Tensor:
    """(B, 6) → (B, 3, 3): Gram–Schmidt on two columns (Zhou et al.'s continuous rotations)."""
    a = r[:, :3] / torch.linalg.norm(r[:, :3], dim=-1, keepdim=True)
    b = r[:, 3:] - (a * r[:, 3:]).sum(-1, keepdim=True) * a
    b = b / torch.linalg.norm(b, dim=-1, keepdim=True)
    return torch.stack([a, b, torch.cross(a, b, dim=-1)], dim=-1)


def rotation_to_6d(rotation: torch.Tensor) -> torch.Tensor:
    """(B, 3, 3) → (B, 6): the first two columns, the inverse of :func:`rotation_from_6d`."""
    return rotation.transpose(1, 2)[:, :2].reshape(-1, 6)


@dataclass(frozen=True, eq=False)
class HandPose:
    """A batch of hand poses (torch, float64).

    rotation : (B, 3, 3) hand frame → object frame rotation
    translation : (B, 3) hand frame's origin in the object frame, m
    dofs : (B, 22) joint values, rad (order of :data:`harness.hands.skeleton.DOF_TABLE`)
    """

    rotation: torch.Tensor
    translation: torch.Tensor
    dofs: torch.Tensor

    def __len__(self) -> int:
        return self.dofs.shape[0]

    def matrices(self) -> np.ndarray:
        """(B, 4, 4) the poses as homogeneous transforms (numpy)."""
        out = np.tile(np.eye(4), (len(self), 1, 1))
        out[:, :3, :3] = self.rotation.detach().cpu().numpy()
        out[:, :3, 3] = self.translation.detach().cpu().numpy()
        return out

    @classmethod
    def from_arrays(cls, poses: np.ndarray, dofs: np.ndarray) -> HandPose:
        """From (B, 4, 4) poses and (B, 22) joint values."""
        poses = torch.as_tensor(np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4))
        dofs = torch.as_tensor(np.asarray(dofs, dtype=np.float64).reshape(len(poses), -1))
        return cls(poses[:, :3, :3], poses[:, :3, 3], dofs)


@dataclass(frozen=True, eq=False)
class PosedHand:
    """Hands in the object frame (torch).

    vertices : (B, V, 3) m; joints : (B, 16, 3) m (common order); tips : (B, 5, 3) fingertips, m
    """

    vertices: torch.Tensor
    joints: torch.Tensor
    tips: torch.Tensor


class HandModel:
    """A right hand: a backend's mesh and skinning behind the common skeleton.

    name : the backend's model name (``anny-hand.R``, ``mano-right``)
    rest_vertices : (V, 3) float, rest mesh in the model frame, m
    faces : (F, 3) int, outward winding; open at the wrist
    vertex_joint : (V,) int, the joint (common order) whose bone dominates each vertex's skinning
    skeleton : the rest skeleton in the model frame
    """

    def __init__(self, name: str, rest_vertices: np.ndarray, faces: np.ndarray, vertex_joint: np.ndarray,
                 skeleton: Skeleton):
        self.name = name
        self.rest_vertices = np.asarray(rest_vertices, dtype=np.float64)
        self.faces = np.asarray(faces, dtype=np.int64)
        self.vertex_joint = np.asarray(vertex_joint, dtype=np.int64)
        self.skeleton = skeleton
        self._axes = torch.as_tensor(skeleton.dof_axes)
        frame = self.frame
        self._to_hand = torch.as_tensor(frame[:3, :3].T.copy()), torch.as_tensor(frame[:3, 3].copy())

    # --- what the backend supplies -------------------------------------------------------

    def skin(self, rotations: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(B, 16, 3, 3) joint rotations → vertices (B, V, 3) and joints (B, 16, 3), model frame."""
        raise NotImplementedError

    # --- built from it ---------------------------------------------------------------------

    @property
    def n_dofs(self) -> int:
        return len(DOF_TABLE)

    @property
    def dof_names(self) -> tuple[str, ...]:
        return dof_names()

    @property
    def lower(self) -> np.ndarray:
        """(22,) lower joint limits, rad."""
        return lower_limits()

    @property
    def upper(self) -> np.ndarray:
        """(22,) upper joint limits, rad."""
        return upper_limits()

    @cached_property
    def labels(self) -> VertexLabels:
        return vertex_labels(self.rest_vertices, self.faces, self.vertex_joint, self.skeleton)

    @cached_property
    def closed(self) -> ClosedMesh:
        """The mesh with its wrist opening capped (for volumes and inside tests)."""
        return closed_mesh(self.faces, len(self.rest_vertices))

    @cached_property
    def tip_vertices(self) -> np.ndarray:
        """(5,) the vertex at each fingertip (:func:`~harness.hands.skeleton.fingertip_vertices`)."""
        return fingertip_vertices(self.rest_vertices, self.vertex_joint, self.skeleton.heads)

    @cached_property
    def frame(self) -> np.ndarray:
        """(4, 4) the hand frame in the model frame (:meth:`Skeleton.frame`), its origin moved
        along the palm normal onto the palm's skin: z out of the palm, y to the thumb side."""
        frame = self.skeleton.frame.copy()
        palm = self.rest_vertices[self.labels.region("palm")]
        frame[:3, 3] += ((palm - frame[:3, 3]) @ frame[:3, 2]).mean() * frame[:3, 2]
        return frame

    @cached_property
    def rest_in_hand_frame(self) -> tuple[np.ndarray, np.ndarray]:
        """The rest pose's vertices (V, 3) and joints (16, 3) in the hand frame, m (skinned once)."""
        with torch.no_grad():
            vertices, joints = self.model_frame_vertices(torch.zeros(1, self.n_dofs, dtype=torch.float64))
        return vertices[0].numpy(), joints[0].numpy()

    def rest_dofs(self) -> np.ndarray:
        """(22,) the joint values of the rest pose (all 0)."""
        return np.zeros(self.n_dofs)

    def model_frame_vertices(self, dofs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(B, 22) joint values → vertices (B, V, 3) and joints (B, 16, 3) in the hand frame."""
        vertices, joints = self.skin(local_rotations(self._axes, dofs))
        R, t = self._to_hand
        return (vertices - t) @ R.T, (joints - t) @ R.T

    def forward(self, pose: HandPose) -> PosedHand:
        """The posed hands in the object frame (differentiable in every field of ``pose``)."""
        vertices, joints = self.model_frame_vertices(pose.dofs)
        R, t = pose.rotation, pose.translation[:, None, :]
        vertices = vertices @ R.transpose(1, 2) + t
        joints = joints @ R.transpose(1, 2) + t
        return PosedHand(vertices, joints, vertices[:, self.tip_vertices])

    def describe(self) -> dict:
        return {"model": self.name, "vertices": len(self.rest_vertices), "faces": len(self.faces),
                "joints": N_JOINTS, "dofs": list(self.dof_names)}
