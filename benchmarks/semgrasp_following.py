"""SemGrasp instruction-following on a dataset's held-out objects and phrasings (issue 8).

For every held-out object of DATASET, every distinct instruction its grasps were phrased with from
the held-out templates (at most ``--instructions`` per object, spread over its manners and
regions), each of the checkpoint's predictors samples ``-n`` grasps with the ``semgrasp``
generator. Each grasp is scored (metrics.md §7): ``contact_agreement`` with its instruction, and
``text_alignment`` of its caption with its own instruction and with a mismatched one (an
instruction of the same object and kind, direct or intent, whose grasp has another manner: one
that differs only in the region may not say it, "pinch it"). Prints one row per
predictor: grasps returned of those asked, mean contact agreement, mean alignment with the own and
the mismatched instruction, and the share of grasps whose own alignment is the higher. A first
row scores the dataset's own grasps of the same instructions the same way: the hand-optim grasps
the predictors learned from, so what a model trained on them can be expected to reach.

Run: python benchmarks/semgrasp_following.py DATASET [--checkpoint FILE] [-n 4] [--instructions 6]
     [--set temperature=0.5 ...] [--plausibility]

``--plausibility`` adds PD, SIV and SD (metrics.md §5) of every grasp: of the refined grasps the
generator returns, beside the dataset's.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from generators.semgrasp import shipped_checkpoint
from harness.cli.options import parse_settings
from harness.dataset.hands import load_dataset
from harness.generation import make_generator
from harness.hands.grasps import grasp_hand, hand_grasp
from harness.hands.regions import object_regions
from harness.io import atomic_write_text, json_safe
from harness.objects import load_object
from harness.semantics.alignment import text_alignments
from harness.semantics.scores import semantic_scores
from harness.simulation.decomposition import decompose
from harness.simulation.hand_plausibility import hand_plausibility

#: the hand figures of metrics.md §5 that ``--plausibility`` adds, mean per grasp
PLAUSIBILITY = ("penetration_depth_cm", "intersection_volume_cm3", "sim_displacement_cm")


def held_out_instructions(dataset, limit: int) -> dict[str, list[tuple[str, str, str]]]:
    """Per held-out object, (instruction, manner/region, kind) from the held-out templates: the
    distinct ones, taken in turn from each manner/region so that a limit keeps them spread."""
    templates = set(dataset.split.test_templates)
    out = {}
    for name in dataset.split.test_objects:
        groups: dict[str, list[tuple[str, str]]] = {}
        seen: set[str] = set()
        for record in dataset.records:
            if record.object == name:
                key = f"{record.manner}/{record.region}"
                for p in record.phrasings:
                    if p.template in templates and p.text not in seen:
                        seen.add(p.text)
                        groups.setdefault(key, []).append((p.text, p.kind))
        chosen = []
        for i in range(max((len(v) for v in groups.values()), default=0)):
            chosen += [(texts[i][0], key, texts[i][1]) for key, texts in sorted(groups.items()) if i < len(texts)]
        out[name] = chosen[:limit]
    return out


def mismatched(instructions: list[tuple[str, str, str]], i: int) -> str | None:
    """The next instruction of the list of the same kind (direct, intent) whose grasp has another
    manner: a direct instruction against an intent one would compare wordings, not grasps."""
    _, key, kind = instructions[i]
    manner = key.split("/")[0]
    others = [text for text, k, c in instructions[i + 1:] + instructions[:i] if c == kind and k.split("/")[0] != manner]
    return others[0] if others else None


def dataset_grasps(dataset, hand, obj, regions, instruction: str) -> list:
    """The dataset's own grasps that ``instruction`` was phrased from, as grasps carrying it: what
    the predictors learn to imitate, so their scores bound what a model trained on them can reach."""
    records = [r for r in dataset.records if r.object == obj.name and any(p.text == instruction for p in r.phrasings)]
    return [hand_grasp(hand, obj, regions, r.pose, r.joints, f"d{i:04d}", instruction=instruction)[0]
            for i, r in enumerate(records)]


def plausibility(obj, grasps, pieces) -> dict[str, list[float]]:
    """PD, SIV and SD of hand grasps on ``obj`` (metrics.md §5), one value per grasp each."""
    rows = []
    for g in grasps:
        hand, vertices = grasp_hand(g)
        rows.append(hand_plausibility(obj, vertices, hand.closed.vertices(vertices), hand.closed.faces, pieces,
                                       long_run=False).row())
    return {k: [r[k] for r in rows] for k in PLAUSIBILITY}


def scored_row(obj, grasps, instruction: str, key: str, other: str | None, source: str, pieces=None) -> dict:
    """One instruction's grasps scored: agreement, own and mismatched alignment (metrics.md §7);
    with the object's convex ``pieces``, PD, SIV and SD too."""
    row = {"source": source, "object": obj.name, "instruction": instruction, "asked_for": key, "mismatched": other,
           "grasps": len(grasps)}
    if not grasps:
        return row
    if pieces is not None:
        row.update(plausibility(obj, grasps, pieces))
    scores = semantic_scores(obj, grasps)
    wrong = text_alignments([other] * len(grasps), list(scores.captions)) if other else np.full(len(grasps), np.nan)
    checked = scores.contact_agreement[~np.isnan(scores.contact_agreement)]
    print(f"{source} {obj.name}: {instruction!r} → {len(grasps)} grasps, contact agreement "
          + (f"{checked.mean():.2f}" if len(checked) else "– (nothing checkable asked)"), flush=True)
    return {**row, "contact_agreement": scores.contact_agreement.tolist(), "text_alignment":
            scores.text_alignment.tolist(), "text_alignment_mismatched": wrong.tolist(),
            "captions": list(scores.captions)}


def table_row(source: str, rows: list[dict], asked: int | None) -> str:
    mine = [r for r in rows if r["source"] == source and r["grasps"]]
    if not mine:
        return f"| {source} | 0 / {asked if asked is not None else '–'} | – | – | – | – |"
    agreement, own, wrong = (np.concatenate([r[k] for r in mine]) for k in
                             ("contact_agreement", "text_alignment", "text_alignment_mismatched"))
    paired = ~np.isnan(wrong)
    wins = f"{np.mean(own[paired] > wrong[paired]):.0%}" if paired.any() else "–"
    physical = "".join(f" {np.mean(np.concatenate([r[k] for r in mine])):.2f} |" for k in PLAUSIBILITY if k in mine[0])
    return (f"| {source} | {sum(r['grasps'] for r in mine)} / {asked if asked is not None else '–'} | "
            f"{np.nanmean(agreement):.2f} | {np.nanmean(own):.3f} | {np.nanmean(wrong):.3f} | {wins} |" + physical)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset")
    parser.add_argument("--checkpoint", default=str(shipped_checkpoint()))
    parser.add_argument("-n", type=int, default=4, help="grasps asked per instruction")
    parser.add_argument("--instructions", type=int, default=6, help="at most this many per held-out object")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--set", dest="settings", action="append", default=[], metavar="KEY=VALUE",
                        help="a semgrasp generator setting for every predictor (repeatable), e.g. temperature=0.5")
    parser.add_argument("--plausibility", action="store_true",
                        help="also PD, SIV and SD of every grasp (metrics.md §5; slow: a simulation per grasp)")
    parser.add_argument("--output", help="write every grasp's scores here as JSON")
    args = parser.parse_args()
    dataset = load_dataset(args.dataset)
    asked = held_out_instructions(dataset, args.instructions)
    settings = parse_settings(args.settings)
    first = make_generator("semgrasp", checkpoint=args.checkpoint, **settings)
    generators = {name: (first if name == first.predictor_name else
                         make_generator("semgrasp", checkpoint=args.checkpoint, predictor=name, **settings))
                  for name in first.predictors}
    rows = []
    for name, instructions in asked.items():
        obj = load_object(name)
        regions = object_regions(obj.vertices, obj.faces, seed=0)
        pieces = decompose(obj.vertices, obj.faces, where=name) if args.plausibility else None
        for i, (instruction, key, _) in enumerate(instructions):
            other = mismatched(instructions, i)
            rows.append(scored_row(obj, dataset_grasps(dataset, first.hand, obj, regions, instruction), instruction,
                                   key, other, "dataset", pieces))
            for predictor, generator in generators.items():
                grasps = generator.generate(obj, args.n, args.seed, instruction=instruction).grasps
                rows.append(scored_row(obj, grasps, instruction, key, other, predictor, pieces))
    n_asked = sum(len(v) for v in asked.values()) * args.n
    print(f"\n{len(asked)} held-out objects, {sum(len(v) for v in asked.values())} instructions, {args.n} grasps asked "
          f"each; checkpoint {args.checkpoint}; settings {settings or 'the defaults'}\n")
    extra = " PD cm | SIV cm³ | SD cm |" if args.plausibility else ""
    print("| grasps of | grasps / asked | contact agreement | alignment, own | alignment, mismatched | own > mismatched |"
          + extra)
    print("|---|---|---|---|---|---|" + "---|" * (3 if args.plausibility else 0))
    print(table_row("dataset", rows, None))
    for predictor in generators:
        print(table_row(predictor, rows, n_asked))
    if args.output:
        atomic_write_text(Path(args.output), json.dumps(json_safe({
            "checkpoint": args.checkpoint, "n": args.n, "seed": args.seed, "settings": settings, "rows": rows}),
            indent=1))


if __name__ == "__main__":
    main()
