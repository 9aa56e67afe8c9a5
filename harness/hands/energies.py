"""The energies hand synthesis minimises, one function each, batched over B hands (torch).

Lengths enter in millimetres (``MM`` per metre) so that the terms are of order one; every
function returns (B,) energies. The object is fixed: its signed distance ``sd`` (negative inside)
and outward normals come from :class:`harness.hands.field.DistanceField`.
"""

from __future__ import annotations

import torch

MM = 1000.0


def target(centres: torch.Tensor, goals: torch.Tensor) -> torch.Tensor:
    """Pads towards their target points: Σ_k |c_k − t_k|², mm². centres, goals : (B, K, 3) m."""
    return ((centres - goals) * MM).square().sum(dim=(-1, -2))


def soft_min(values: torch.Tensor, temperature: float, dim: int = -1) -> torch.Tensor:
    """A smooth minimum: −τ log Σ exp(−v / τ)."""
    return -temperature * torch.logsumexp(-values / temperature, dim=dim)


def touch(pad_sd: list[torch.Tensor], press_m: torch.Tensor, temperature_m: float = 0.0005) -> torch.Tensor:
    """Each pad touches, pressed in by ``press_m``: Σ_k (softmin_v sd_v + press_k)², mm².

    pad_sd : one (B, n_k) tensor of the signed distances of pad k's vertices, m; press_m : (K,)
    how deep each pad aims to press in, m (negative: how far it aims to stay off)
    """
    closest = torch.stack([soft_min(sd, temperature_m) for sd in pad_sd], dim=-1)  # (B, K)
    return ((closest + press_m) * MM).square().sum(dim=-1)


def align(pad_normals: torch.Tensor, surface_normals: torch.Tensor) -> torch.Tensor:
    """Pads face the surface they touch: Σ_k (1 + n_pad · n_surface), unitless (0 to 2 each).

    pad_normals : (B, K, 3) unit outward normals of the pads' skin; surface_normals : (B, K, 3)
    unit outward normals of the object at the pads
    """
    return (1.0 + (pad_normals * surface_normals).sum(dim=-1)).sum(dim=-1)


def penetration(sd: torch.Tensor, allowance_m: torch.Tensor) -> torch.Tensor:
    """No vertex deeper than its allowance: Σ_v relu(−sd_v − a_v)², mm². sd : (B, V) m;
    allowance_m : (V,) m (pads may press in a little, as skin does)."""
    return (torch.relu(-sd - allowance_m) * MM).square().sum(dim=-1)


def footprint(sd: torch.Tensor, areas_m2: torch.Tensor, within_m: float) -> torch.Tensor:
    """The skin near the surface, a stand-in for the intersection volume of metrics.md §5, cm³:
    Σ_v a_v relu(d − sd_v) for vertex areas a_v (V,) m². That volume counts the object's surface
    voxels whose centres, up to about 4 mm outside the surface, the hand covers; skin at height h
    over the surface covers, per unit area, about d − h of such centres' height (d the voxels'
    reach), whether or not the hand penetrates. So a grasp that touches with its fingertips
    scores better than one that lays pads flat."""
    return (areas_m2 * torch.relu(within_m - sd)).sum(dim=-1) * 1e6


def clearance(sd: torch.Tensor, mask: torch.Tensor, gap_m: float) -> torch.Tensor:
    """The masked vertices (V,) bool stay ``gap_m`` off the surface: Σ relu(gap − sd)², mm²."""
    return (torch.relu(gap_m - sd[:, mask]) * MM).square().sum(dim=-1)


def force_closure(points: torch.Tensor, normals_in: torch.Tensor, com: torch.Tensor,
                  length_m: float) -> torch.Tensor:
    """DexGraspNet's force-closure energy: unit forces along the contact normals balance, force
    and torque (torques over the object's torque length L): |Σ n_k|² + |Σ (p_k − c) × n_k / L|².

    points : (B, K, 3) contact points, m; normals_in : (B, K, 3) unit inward normals; com : (3,)
    """
    force = normals_in.sum(dim=1)
    torque = torch.cross(points - com, normals_in, dim=-1).sum(dim=1) / length_m
    return force.square().sum(dim=-1) + torque.square().sum(dim=-1)


def opposition(points: torch.Tensor, normals_in: torch.Tensor) -> torch.Tensor:
    """Two pads push against each other along the line between them: (1 − n_0·u)² + (1 + n_1·u)²,
    u the unit vector from contact 0 to contact 1; 0 for an antipodal pair.

    points : (B, 2, 3) the two contacts, m; normals_in : (B, 2, 3) their unit inward normals.
    Two soft contacts are in force closure only when the line between them lies inside both
    friction cones. :func:`force_closure` counts the pair's torque over the object's length, so
    on a large object it barely minds two opposed pads that slid apart along the surface: on
    the mug's wall, thumb inside and index outside 16 mm apart in height, 62° off the line.
    """
    u = points[:, 1] - points[:, 0]
    u = u / torch.linalg.norm(u, dim=-1, keepdim=True).clamp_min(1e-9)
    return (1 - (normals_in[:, 0] * u).sum(dim=-1)).square() + (1 + (normals_in[:, 1] * u).sum(dim=-1)).square()


def self_collision(segments: torch.Tensor, other: torch.Tensor, radius_m: float) -> torch.Tensor:
    """Fingers keep apart: Σ relu(r − |a − b|)² over point pairs of different fingers, mm².

    segments : (B, 5, P, 3) points along each finger's centre line, m; other : (5, 5) bool, the
    finger pairs to test (each pair once)
    """
    a, b = torch.nonzero(other, as_tuple=True)
    d = torch.linalg.norm(segments[:, a, :, None, :] - segments[:, b, None, :, :], dim=-1)  # (B, pairs, P, P)
    return (torch.relu(radius_m - d) * MM).square().sum(dim=(-1, -2, -3))


def forearm(sd: torch.Tensor, radius_m: float) -> torch.Tensor:
    """The forearm, a line of points behind the wrist, stays out of the object by its radius:
    Σ relu(r − sd)², mm². sd : (B, P) m."""
    return (torch.relu(radius_m - sd) * MM).square().sum(dim=-1)


def posture(dofs: torch.Tensor, base: torch.Tensor, coupled: tuple[torch.Tensor, torch.Tensor]) -> torch.Tensor:
    """A natural posture: near the manner's starting one, and each finger's DIP flexing about
    two thirds of its PIP (the tendons couple them): Σ (q − q₀)² + Σ (q_dip − ⅔ q_pip)², rad².

    dofs : (B, 22); base : (22,); coupled : (pip indices, dip indices)
    """
    pip, dip = coupled
    return (dofs - base).square().sum(dim=-1) + (dofs[:, dip] - (2.0 / 3.0) * dofs[:, pip]).square().sum(dim=-1)
