"""The SemGrasp tokenizer beside SemGrasp's Table 1, and the one / two / three-token ablation (issue 8).

For each checkpoint (trained with ``advgrasp train semgrasp ... --levels 1|2|3``), every grasp on
the dataset's held-out objects is encoded and decoded by the checkpoint's tokenizer (no test-time
refinement, as in SemGrasp's table) and scored: MPVPE against the grasp it came from (mm), and the
decoded hand's PD (cm), SIV (cm³) and SD (cm) on the object (metrics.md §5, one function each in
:mod:`harness.simulation.hand_plausibility`). A first row scores the dataset's own held-out grasps
the same way, the floor a reconstruction is measured against.

Run: python benchmarks/semgrasp_tokenizer.py DATASET CHECKPOINT [CHECKPOINT ...] [--output FILE]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from harness.dataset.hands import load_dataset
from harness.hands.backends import load_hand
from harness.io import atomic_write_text, json_safe
from harness.objects import load_object
from harness.semgrasp.pipeline import load_checkpoint, models_of, settings_of
from harness.semgrasp.tokenizer import mpvpe_mm
from harness.semgrasp.training import hand_skin, samples_of
from harness.simulation.decomposition import decompose
from harness.simulation.hand_plausibility import hand_plausibility

#: SemGrasp (Li et al., 2024), Table 1, its ⟨o, m, r⟩ VQ-VAE on OakInk
SEMGRASP_TABLE_1 = {"mpvpe_mm": 14.97, "penetration_depth_cm": 0.46, "intersection_volume_cm3": 2.72,
                    "sim_displacement_cm": 2.14}
COLUMNS = ("mpvpe_mm", "penetration_depth_cm", "intersection_volume_cm3", "sim_displacement_cm")


def plausibility(hand, objects: dict, names: list[str], vertices: np.ndarray) -> dict[str, float]:
    """Mean PD, SIV and SD of hands (N, V, 3) m on the objects ``names`` (N,)."""
    rows = [hand_plausibility(objects[n][0], v, hand.closed.vertices(v), hand.closed.faces, objects[n][1],
                              long_run=False).row()
            for n, v in zip(names, vertices)]
    return {k: float(np.mean([r[k] for r in rows])) for k in COLUMNS[1:]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset")
    parser.add_argument("checkpoints", nargs="+")
    parser.add_argument("--output", help="write the table's figures here as JSON")
    args = parser.parse_args()
    dataset = load_dataset(args.dataset)
    held_out = [r for r in dataset.records if r.object in set(dataset.split.test_objects)]
    names = [r.object for r in held_out]
    objects = {}
    for n in dict.fromkeys(names):
        obj = load_object(n)
        objects[n] = (obj, decompose(obj.vertices, obj.faces, where=n))
    hand = load_hand()
    skin = hand_skin(hand)
    every = torch.arange(len(held_out))
    results = {}
    with torch.no_grad():
        truth = None
        for path in args.checkpoints:
            record = load_checkpoint(path)
            settings = settings_of(record)
            tokenizer, _ = models_of(record)
            samples = samples_of([(r.object, r.pose, r.joints) for r in held_out], settings.points, settings.seed)
            if truth is None:
                truth = skin(*samples.poses(every))
                results["dataset"] = {"mpvpe_mm": 0.0, **plausibility(hand, objects, names, truth.numpy())}
            decoded = skin(*samples.poses(every, tokenizer(samples.params, samples.features(tokenizer)).reconstruction))
            t = settings.tokenizer
            label = ["⟨o⟩", "⟨o, m⟩", "⟨o, m, r⟩"][t.levels - 1] + f" {'/'.join(map(str, t.codebook_sizes[:t.levels]))}"
            results[f"{label} ({Path(path).name})"] = {"mpvpe_mm": float(mpvpe_mm(decoded, truth)),
                                                       **plausibility(hand, objects, names, decoded.numpy())}
            print(f"{label}: done", flush=True)
    print(f"\n{len(held_out)} grasps on the held-out objects {', '.join(objects)} of {args.dataset}\n")
    print("| tokens, codebooks | MPVPE mm | PD cm | SIV cm³ | SD cm |")
    print("|---|---|---|---|---|")
    for label, row in {**results, "SemGrasp Table 1, ⟨o, m, r⟩": SEMGRASP_TABLE_1}.items():
        print(f"| {label} | " + " | ".join(f"{row[k]:.2f}" for k in COLUMNS) + " |")
    if args.output:
        atomic_write_text(Path(args.output), json.dumps(json_safe({"dataset": args.dataset, "rows": results}), indent=1))


if __name__ == "__main__":
    main()
