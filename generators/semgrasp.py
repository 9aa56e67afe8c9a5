"""SemGrasp-style human-hand grasps from a language instruction (``semgrasp``).

The instruction is embedded (all-MiniLM-L6-v2, shipped offline), the object encoded by the
tokenizer's point-cloud encoder from points on its surface; the checkpoint's predictor samples
⟨o, m, r⟩ token sets (temperature and top-k over each token), the tokenizer decodes each into a
hand pose and joint values, and a light test-time refinement (SemGrasp's optional step) pulls the
manner's pads onto the surface nearest them and out of the object: a short run of hand-optim's
descent (:class:`harness.hands.synthesis.HandFitter`) from the decoded hand, its goals the pads'
closest surface points. The manner is the instruction's (a pinch when it names none). Refined
grasps are returned by their refinement energy, lowest first (the synthesis's weighted terms
without the fading target pull: pads on the surface, nothing inside it, forces that balance, as
DexGraspNet-style pipelines rank their fits), so that ``oversample`` draws more token sets to
choose from; unrefined ones in the order drawn. Those without any contact are left out. ``meta``
has the token sets and refinement energies of the grasps returned, in their order.

Settings (``--set KEY=VALUE``): ``checkpoint`` (a file written by ``advgrasp train semgrasp``;
default ``$ADVGRASP_SEMGRASP_CHECKPOINT``, else the checkpoint shipped in the package: its data,
command and figures are in ``harness/data/semgrasp/README.md``), ``predictor`` (transformer or
classifier; default the checkpoint's first), ``temperature``, ``top_k``, ``oversample`` (token
sets drawn per grasp asked), ``refine_steps`` (0: the decoded hands as they are).
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import asdict, dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np
import torch

from harness.errors import ConfigError
from harness.generation import require_at_least, settings_from
from harness.grasps import GraspSet
from harness.hands.backends import load_hand
from harness.hands.field import object_field
from harness.hands.grasps import hand_grasp
from harness.hands.manners import manner as manner_named
from harness.hands.model import HandPose
from harness.hands.regions import object_regions
from harness.hands.synthesis import HandFitter, SynthesisSettings, pads
from harness.objects import GraspObject
from harness.semantics.alignment import embedding
from harness.semgrasp.pipeline import load_checkpoint, models_of, settings_of
from harness.semgrasp.tokenizer import pose_from_parameters
from harness.semgrasp.training import surface_cloud

from .hand_optim import parse_instruction

CHECKPOINT_ENV = "ADVGRASP_SEMGRASP_CHECKPOINT"


def shipped_checkpoint() -> Path:
    """The checkpoint that ships in the package."""
    return Path(str(resources.files("harness") / "data" / "semgrasp" / "semgrasp.pt"))


@dataclass(frozen=True)
class SemGraspGeneratorSettings:
    """checkpoint : the trained models (None: ``$ADVGRASP_SEMGRASP_CHECKPOINT``)
    predictor : which of the checkpoint's predictors samples (None: its first)
    temperature, top_k : sampling over each token (temperature 0: the most likely tokens)
    oversample : token sets drawn per grasp asked
    refine_steps : descent steps of the test-time refinement (0: none)
    """

    checkpoint: str | None = None
    predictor: str | None = None
    temperature: float = 1.0
    top_k: int | None = 8
    oversample: int = 2
    refine_steps: int = 40

    def __post_init__(self) -> None:
        require_at_least(self, {"temperature": 0, "top_k": 1, "oversample": 1, "refine_steps": 0})


def _models(path: str):
    """A checkpoint's models, read once per file version (a retrained file is read again)."""
    stat = Path(path).stat() if Path(path).is_file() else None
    return _read_models(path, stat.st_mtime_ns if stat else None, stat.st_size if stat else None)


@lru_cache(maxsize=4)
def _read_models(path: str, mtime_ns: int | None, size: int | None):
    record = load_checkpoint(path)
    tokenizer, predictors = models_of(record)
    digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]
    return record, settings_of(record), tokenizer, predictors, digest


class SemGraspGenerator:
    """Hand grasps for an instruction, sampled from a trained SemGrasp checkpoint."""

    name = "semgrasp"

    def __init__(self, **settings):
        self.settings = settings_from(self.name, SemGraspGeneratorSettings, settings)
        path = self.settings.checkpoint or os.environ.get(CHECKPOINT_ENV)
        if not path:
            path = shipped_checkpoint()
            if not path.is_file():  # a source tree stripped of its package data
                raise ConfigError(f"the shipped semgrasp checkpoint is missing ({path}): train one with "
                                  f"`advgrasp train semgrasp DATASET -o FILE`, then --set checkpoint=FILE or "
                                  f"{CHECKPOINT_ENV}=FILE")
        self.path = str(Path(path).expanduser().resolve())
        self.record, self.trained, self.tokenizer, self.predictors, self.digest = _models(self.path)
        name = self.settings.predictor or next(iter(self.predictors))
        if name not in self.predictors:
            raise ConfigError(f"the checkpoint has no {name!r} predictor; it has {', '.join(self.predictors)}")
        self.predictor_name, self.predictor = name, self.predictors[name]
        self.hand = load_hand(self.trained.hand_model)

    def generate(self, obj: GraspObject, n: int, seed: int, instruction: str | None = None) -> GraspSet:
        if int(n) < 1:
            raise ConfigError(f"the number of grasps must be ≥ 1, not {n}")
        if not instruction or not instruction.strip():
            raise ConfigError("semgrasp grasps follow an instruction: give one (--instruction \"pinch the top\")")
        s = self.settings
        points, centre, size = surface_cloud(obj.vertices, obj.faces, self.trained.points, seed)
        m = int(n) * int(s.oversample)
        with torch.no_grad():
            condition = self.tokenizer.object_features(torch.as_tensor(points, dtype=torch.float32)[None],
                                                       torch.tensor([size], dtype=torch.float32))
            text = torch.as_tensor(embedding(instruction), dtype=torch.float32)[None]
            tokens = self.predictor.sample(text.expand(m, -1), condition.expand(m, -1), s.temperature, s.top_k,
                                           generator=torch.Generator().manual_seed(int(seed)))
            params = self.tokenizer.decode(tokens, condition.expand(m, -1))
            rotation, origin, dofs = pose_from_parameters(params.double(), torch.as_tensor(centre)[None].expand(m, -1),
                                                          torch.full((m,), size, dtype=torch.float64))
        manner = manner_named(parse_instruction(instruction)[0] or "pinch")
        regions = object_regions(obj.vertices, obj.faces, seed=0)
        pose = HandPose(rotation, origin, torch.maximum(torch.minimum(dofs, torch.as_tensor(self.hand.upper)),
                                                        torch.as_tensor(self.hand.lower)))
        energy = None
        if s.refine_steps:
            pose, energy = self._refine(obj, regions, manner, pose)
        grasps, chosen = [], []
        for i in (np.arange(m) if energy is None else np.argsort(energy, kind="stable")):
            matrix = np.eye(4)
            matrix[:3, :3], matrix[:3, 3] = pose.rotation[i].numpy(), pose.translation[i].numpy()
            grasp, found = hand_grasp(self.hand, obj, regions, matrix, pose.dofs[i].numpy(), f"g{len(grasps):04d}",
                                      instruction=instruction)
            if len(found):
                grasps.append(grasp)
                chosen.append(int(i))
            if len(grasps) == n:
                break
        meta = {"generator": self.name, "seed": int(seed), "instruction": instruction, "manner": manner.name,
                "settings": asdict(self.settings), "checkpoint": {"path": self.path, "sha256_16": self.digest},
                "drawn": m, "tokens": tokens[chosen].tolist(),
                "refinement_energy": None if energy is None else energy[chosen].tolist()}
        return GraspSet(obj.name, tuple(grasps), meta)

    def _refine(self, obj, regions, manner, pose: HandPose) -> tuple[HandPose, np.ndarray]:
        """A short descent from the decoded hands, the manner's pads pulled to their closest
        surface points, and each refined hand's energy (B,) (module docstring)."""
        field = object_field(obj.vertices, obj.faces)
        synthesis = SynthesisSettings(steps=int(self.settings.refine_steps))
        fitter = HandFitter(self.hand, obj, field, regions, synthesis)
        with torch.no_grad():
            centres = pads(self.hand, manner.name).centres(self.hand.forward(pose).vertices)
            goals = centres - field.distance(centres)[..., None] * field.normal(centres)
        refined, terms = fitter.fit(manner, goals.numpy(), pose)
        return refined, synthesis.weights.total(terms, target_scale=0.0)


__all__ = ["SemGraspGenerator", "SemGraspGeneratorSettings", "shipped_checkpoint"]
