"""SemGrasp instruction-following on a dataset's held-out objects and phrasings (issue 8).

For every held-out object of DATASET, every distinct instruction its grasps were phrased with from
the held-out templates (at most ``--instructions`` per object, spread over its manners and
regions), each of the checkpoint's predictors samples ``-n`` grasps with the ``semgrasp``
generator. Each grasp is scored (metrics.md §7): ``contact_agreement`` with its instruction, and
``text_alignment`` of its caption with its own instruction and with a mismatched one (an
instruction of the same object whose grasp has another manner: one that differs only in the
region may not say it, "pinch it"). Prints one row per
predictor: grasps returned of those asked, mean contact agreement, mean alignment with the own and
the mismatched instruction, and the share of grasps whose own alignment is the higher.

Run: python benchmarks/semgrasp_following.py DATASET [--checkpoint FILE] [-n 4] [--instructions 6]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from generators.semgrasp import shipped_checkpoint
from harness.dataset.hands import load_dataset
from harness.generation import make_generator
from harness.io import atomic_write_text, json_safe
from harness.objects import load_object
from harness.semantics.alignment import text_alignments
from harness.semantics.scores import semantic_scores


def held_out_instructions(dataset, limit: int) -> dict[str, list[tuple[str, str]]]:
    """Per held-out object, (instruction, manner/region) pairs from the held-out templates: the
    distinct ones, taken in turn from each manner/region so that a limit keeps them spread."""
    templates = set(dataset.split.test_templates)
    out = {}
    for name in dataset.split.test_objects:
        groups: dict[str, list[str]] = {}
        seen: set[str] = set()
        for record in dataset.records:
            if record.object == name:
                key = f"{record.manner}/{record.region}"
                for p in record.phrasings:
                    if p.template in templates and p.text not in seen:
                        seen.add(p.text)
                        groups.setdefault(key, []).append(p.text)
        chosen = []
        for i in range(max((len(v) for v in groups.values()), default=0)):
            chosen += [(texts[i], key) for key, texts in sorted(groups.items()) if i < len(texts)]
        out[name] = chosen[:limit]
    return out


def mismatched(instructions: list[tuple[str, str]], i: int) -> str | None:
    """The next instruction of the list whose grasp has another manner."""
    manner = instructions[i][1].split("/")[0]
    others = [text for text, k in instructions[i + 1:] + instructions[:i] if k.split("/")[0] != manner]
    return others[0] if others else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset")
    parser.add_argument("--checkpoint", default=str(shipped_checkpoint()))
    parser.add_argument("-n", type=int, default=4, help="grasps asked per instruction")
    parser.add_argument("--instructions", type=int, default=6, help="at most this many per held-out object")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--output", help="write every grasp's scores here as JSON")
    args = parser.parse_args()
    dataset = load_dataset(args.dataset)
    asked = held_out_instructions(dataset, args.instructions)
    predictors = list(make_generator("semgrasp", checkpoint=args.checkpoint).predictors)
    rows = []
    for predictor in predictors:
        generator = make_generator("semgrasp", checkpoint=args.checkpoint, predictor=predictor)
        for name, instructions in asked.items():
            obj = load_object(name)
            for i, (instruction, key) in enumerate(instructions):
                grasps = generator.generate(obj, args.n, args.seed, instruction=instruction).grasps
                other = mismatched(instructions, i)
                if not grasps:
                    rows.append({"predictor": predictor, "object": name, "instruction": instruction, "grasps": 0})
                    continue
                scores = semantic_scores(obj, grasps)
                wrong = (text_alignments([other] * len(grasps), list(scores.captions)) if other
                         else np.full(len(grasps), np.nan))
                rows.append({"predictor": predictor, "object": name, "instruction": instruction, "asked_for": key,
                             "mismatched": other, "grasps": len(grasps),
                             "contact_agreement": scores.contact_agreement.tolist(),
                             "text_alignment": scores.text_alignment.tolist(), "text_alignment_mismatched":
                             wrong.tolist(), "captions": list(scores.captions)})
                checked = scores.contact_agreement[~np.isnan(scores.contact_agreement)]
                print(f"{predictor} {name}: {instruction!r} → {len(grasps)} grasps, contact agreement "
                      + (f"{checked.mean():.2f}" if len(checked) else "– (nothing checkable asked)"), flush=True)
    n_asked = sum(len(v) for v in asked.values()) * args.n
    print(f"\n{len(asked)} held-out objects, {sum(len(v) for v in asked.values())} instructions, {args.n} grasps asked "
          f"each; checkpoint {args.checkpoint}\n")
    print("| predictor | grasps / asked | contact agreement | alignment, own | alignment, mismatched | own > mismatched |")
    print("|---|---|---|---|---|---|")
    for predictor in predictors:
        mine = [r for r in rows if r["predictor"] == predictor and r["grasps"]]
        agreement = np.concatenate([r["contact_agreement"] for r in mine]) if mine else np.array([np.nan])
        own = np.concatenate([r["text_alignment"] for r in mine]) if mine else np.array([np.nan])
        wrong = np.concatenate([r["text_alignment_mismatched"] for r in mine]) if mine else np.array([np.nan])
        paired = ~np.isnan(wrong)
        wins = float(np.mean(own[paired] > wrong[paired])) if paired.any() else float("nan")
        print(f"| {predictor} | {sum(r['grasps'] for r in mine)} / {n_asked} | {np.nanmean(agreement):.2f} | "
              f"{np.nanmean(own):.3f} | {np.nanmean(wrong):.3f} | {wins:.0%} |")
    if args.output:
        atomic_write_text(Path(args.output), json.dumps(json_safe({"checkpoint": args.checkpoint, "n": args.n,
                                                                   "seed": args.seed, "rows": rows}), indent=1))


if __name__ == "__main__":
    main()
