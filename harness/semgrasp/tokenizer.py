"""SemGrasp's grasp tokenizer: a hierarchical VQ-VAE that turns a hand grasp on an object into
three discrete tokens — orientation ⟨o⟩, manner ⟨m⟩, refinement ⟨r⟩ — and back (torch).

A grasp enters as a parameter vector relative to its object (:func:`grasp_parameters`): the hand
frame's rotation (6D, Zhou et al.), its origin relative to the object's bounding-box centre over
the object's size (half the bounding-box diagonal), and the hand's joint values. ⟨o⟩ encodes the
rotation and origin; ⟨m⟩ the joint values given ⟨o⟩; ⟨r⟩ what the first two leave wrong (the
residual of every parameter) given both, so it refines. Every encoder and decoder also sees the
object: :class:`ObjectEncoder` features of points on its surface (a PointNet: a shared MLP and a
max pool) and its size. ``levels`` 1 (one token decodes everything), 2 (⟨o, m⟩) or 3 (⟨o, m, r⟩)
gives the ablation of SemGrasp's Table 1.

Codes are picked by nearest neighbour and passed straight through to the decoder; the
quantisation loss is the codebook term ‖sg(z) − e‖² plus β‖z − sg(e)‖² (van den Oord et al.).
The reconstruction loss is on the hand's vertices (:func:`reconstruction_mm2`), so that each
joint counts by how far it moves the skin.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn

from ..errors import ConfigError
from ..hands.model import rotation_from_6d, rotation_to_6d

#: rotation (6) and origin (3) of the hand frame
POSE_DIM = 9


@dataclass(frozen=True)
class TokenizerConfig:
    """The tokenizer's shape.

    codebook_sizes : codes of ⟨o⟩, ⟨m⟩, ⟨r⟩ (the first ``levels`` are used)
    code_dim : the length of a code vector
    hidden : width of the encoders' and decoders' hidden layers
    object_features : length of the point-cloud features
    levels : 1, 2 or 3 tokens (the ablation)
    commitment : β, the weight of the commitment term
    dofs : the hand's joint values (22 for the harness's hands)
    """

    codebook_sizes: tuple[int, int, int] = (64, 256, 256)
    code_dim: int = 64
    hidden: int = 256
    object_features: int = 128
    levels: int = 3
    commitment: float = 0.25
    dofs: int = 22

    def __post_init__(self) -> None:
        if self.levels not in (1, 2, 3):
            raise ConfigError(f"levels must be 1, 2 or 3, not {self.levels!r}")
        if len(self.codebook_sizes) != 3 or min(self.codebook_sizes) < 2:
            raise ConfigError("codebook_sizes must be three sizes ≥ 2 (⟨o⟩, ⟨m⟩, ⟨r⟩)")
        if min(self.code_dim, self.hidden, self.object_features, self.dofs) < 1 or self.commitment < 0:
            raise ConfigError("code_dim, hidden, object_features and dofs must be ≥ 1, commitment ≥ 0")

    def describe(self) -> dict:
        return asdict(self)


def grasp_parameters(rotation: torch.Tensor, translation: torch.Tensor, dofs: torch.Tensor,
                     centre: torch.Tensor, size: torch.Tensor) -> torch.Tensor:
    """(B, 9 + dofs) the tokenizer's input: rotation (B, 3, 3) as 6D, the origin (B, 3) m
    relative to the object's centre (B, 3) m over its size (B,) m, and the joint values (B, dofs)."""
    return torch.cat([rotation_to_6d(rotation), (translation - centre) / size[:, None], dofs], dim=-1)


def pose_from_parameters(x: torch.Tensor, centre: torch.Tensor, size: torch.Tensor
                         ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The inverse of :func:`grasp_parameters`: rotation (B, 3, 3), origin (B, 3) m, joints."""
    return rotation_from_6d(x[:, :6]), centre + x[:, 6:9] * size[:, None], x[:, POSE_DIM:]


def _mlp(inputs: int, hidden: int, outputs: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(inputs, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(),
                         nn.Linear(hidden, outputs))


class ObjectEncoder(nn.Module):
    """A PointNet: points (B, N, 3) on the object's surface, centred and over its size, → a shared
    MLP per point → a max over the points; the log of the size (B,) m appended: (B, features + 1)."""

    def __init__(self, features: int):
        super().__init__()
        self.points = nn.Sequential(nn.Linear(3, 64), nn.ReLU(), nn.Linear(64, 128), nn.ReLU(),
                                    nn.Linear(128, features))

    def forward(self, points: torch.Tensor, size: torch.Tensor) -> torch.Tensor:
        return torch.cat([self.points(points).amax(dim=1), torch.log(size)[:, None]], dim=-1)


@dataclass(frozen=True, eq=False)
class Quantised:
    """One level's quantisation.

    codes : (B, D) the chosen code vectors, passed straight through to the encoder's output
    indices : (B,) the chosen codes (the tokens)
    loss : the codebook plus β × commitment term, averaged over the batch
    """

    codes: torch.Tensor
    indices: torch.Tensor
    loss: torch.Tensor


class VectorQuantiser(nn.Module):
    """A codebook of ``size`` vectors of length ``dim``: nearest-neighbour codes.

    Encoder outputs and codes are unit vectors (l2-normalised codes, as in ViT-VQGAN): the
    nearest code is the most similar in direction, and however large the reconstruction's
    gradients, the encoder cannot run away from the codebook (with raw vectors, the vertex loss
    in mm² pushed the encoder's outputs thousands of units from every code and training
    diverged).

    In training, two guards against the codebook collapsing onto a few codes (the usual failure
    of VQ-VAEs when the encoder's outputs start far from the initial codes): the first batch
    initialises the codebook with encoder outputs, and a code whose use (a moving average of its
    share of the batches, 1 = an equal share) falls below ``dead_use`` is moved onto an encoder
    output of the current batch (codebook restarts, as in Jukebox and SoundStream).
    """

    def __init__(self, size: int, dim: int, commitment: float, dead_use: float = 0.03, decay: float = 0.99):
        super().__init__()
        self.codebook = nn.Embedding(size, dim)
        nn.init.uniform_(self.codebook.weight, -1.0 / size, 1.0 / size)
        self.commitment, self.dead_use, self.decay = commitment, dead_use, decay
        self.register_buffer("use", torch.ones(size))
        self.register_buffer("initialised", torch.tensor(False))

    def codes(self, indices: torch.Tensor) -> torch.Tensor:
        """(B, D) the unit code vectors of tokens (B,)."""
        return nn.functional.normalize(self.codebook(indices), dim=-1)

    def forward(self, z: torch.Tensor) -> Quantised:
        z = nn.functional.normalize(z, dim=-1)
        if self.training and not bool(self.initialised):
            self._move_codes(torch.ones(len(self.use), dtype=torch.bool), z)
            self.initialised.fill_(True)
        indices = (z @ nn.functional.normalize(self.codebook.weight, dim=-1).T).argmax(dim=-1)
        e = self.codes(indices)
        loss = (e - z.detach()).square().sum(-1).mean() + self.commitment * (z - e.detach()).square().sum(-1).mean()
        if self.training:
            share = torch.bincount(indices, minlength=len(self.use)).to(self.use) * (len(self.use) / len(z))
            self.use.mul_(self.decay).add_((1.0 - self.decay) * share)
            self._move_codes(self.use < self.dead_use, z)
        return Quantised(z + (e - z).detach(), indices, loss)

    @torch.no_grad()
    def _move_codes(self, which: torch.Tensor, z: torch.Tensor) -> None:
        """Codes ``which`` (K,) bool onto random rows of ``z`` (with replacement when too few)."""
        n = int(which.sum())
        if n:
            rows = torch.randint(0, len(z), (n,)) if n > len(z) else torch.randperm(len(z))[:n]
            self.codebook.weight[which] = z.detach()[rows].to(self.codebook.weight)
            self.use[which] = 1.0


@dataclass(frozen=True, eq=False)
class Encoded:
    """A batch through the tokenizer: the reconstruction (B, 9 + dofs), the tokens (B, levels)
    and the quantisation loss (the sum over the levels)."""

    reconstruction: torch.Tensor
    tokens: torch.Tensor
    quantisation_loss: torch.Tensor


class GraspTokenizer(nn.Module):
    """⟨o⟩, ⟨m⟩, ⟨r⟩ (module docstring); objects enter as :class:`ObjectEncoder` inputs."""

    def __init__(self, config: TokenizerConfig = TokenizerConfig()):
        super().__init__()
        self.config = c = config
        f, d, h, full = c.object_features + 1, c.code_dim, c.hidden, POSE_DIM + c.dofs
        self.objects = ObjectEncoder(c.object_features)
        one = c.levels == 1
        self.encode_o = _mlp((full if one else POSE_DIM) + f, h, d)
        self.decode_o = _mlp(d + f, h, full if one else POSE_DIM)
        if c.levels >= 2:
            self.encode_m = _mlp(c.dofs + d + f, h, d)
            self.decode_m = _mlp(2 * d + f, h, c.dofs)
        if c.levels == 3:
            self.encode_r = _mlp(full + 2 * d + f, h, d)
            self.decode_r = _mlp(3 * d + f, h, full)
        self.quantisers = nn.ModuleList(VectorQuantiser(c.codebook_sizes[i], d, c.commitment) for i in range(c.levels))

    def object_features(self, points: torch.Tensor, size: torch.Tensor) -> torch.Tensor:
        return self.objects(points, size)

    def forward(self, x: torch.Tensor, features: torch.Tensor) -> Encoded:
        """Encode and decode parameters (B, 9 + dofs) of grasps on objects with ``features``."""
        c = self.config
        pose = x if c.levels == 1 else x[:, :POSE_DIM]
        o = self.quantisers[0](self.encode_o(torch.cat([pose, features], dim=-1)))
        levels = [o]
        if c.levels >= 2:
            levels.append(self.quantisers[1](self.encode_m(torch.cat([x[:, POSE_DIM:], o.codes, features], dim=-1))))
        if c.levels == 1:
            reconstruction = self.decode_o(torch.cat([o.codes, features], -1))
        else:
            reconstruction = self._coarse(o.codes, levels[1].codes, features)
        if c.levels == 3:  # ⟨r⟩ sees what ⟨o, m⟩ decode to and codes the difference
            residual = (x - reconstruction).detach()
            levels.append(self.quantisers[2](self.encode_r(torch.cat([residual, o.codes, levels[1].codes, features],
                                                                      dim=-1))))
            reconstruction = reconstruction + self._refinement([q.codes for q in levels], features)
        return Encoded(reconstruction, torch.stack([q.indices for q in levels], -1), sum(q.loss for q in levels))

    def decode(self, tokens: torch.Tensor, features: torch.Tensor) -> torch.Tensor:
        """Parameters (B, 9 + dofs) of the tokens (B, levels) on objects with ``features``."""
        return self._decode([q.codes(tokens[:, i]) for i, q in enumerate(self.quantisers)], features)

    def _coarse(self, o: torch.Tensor, m: torch.Tensor, features: torch.Tensor) -> torch.Tensor:
        return torch.cat([self.decode_o(torch.cat([o, features], -1)), self.decode_m(torch.cat([o, m, features], -1))], -1)

    def _refinement(self, codes: list[torch.Tensor], features: torch.Tensor) -> torch.Tensor:
        return self.decode_r(torch.cat([*codes, features], -1))

    def _decode(self, codes: list[torch.Tensor], features: torch.Tensor) -> torch.Tensor:
        if self.config.levels == 1:
            return self.decode_o(torch.cat([codes[0], features], -1))
        coarse = self._coarse(codes[0], codes[1], features)
        return coarse if self.config.levels == 2 else coarse + self._refinement(codes, features)


def reconstruction_mm2(predicted: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """The reconstruction loss: mean squared vertex distance (B, V, 3) m → mm²."""
    return ((predicted - target) * 1000.0).square().sum(-1).mean()


def hand_mpvpe_mm(predicted: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Each hand's mean per-vertex position error (B,) mm, of hands (B, V, 3) m."""
    return torch.linalg.norm(predicted - target, dim=-1).mean(dim=-1) * 1000.0


def mpvpe_mm(predicted: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """MPVPE: the mean per-vertex position error of hands (B, V, 3) m, mm (SemGrasp's Table 1)."""
    return hand_mpvpe_mm(predicted, target).mean()
