"""Do trial outcomes depend on the solver's iteration count? Per generator and object.

The same grasps (the generator's, seeded) are tried at F_max with each ``--iterations`` count
(everything else the trial's defaults). A trial whose outcome changes with more iterations was
not converged: its verdict is the solver's, not the grasp's. Per count: trials held of those
run, the median and largest rotation relative to the palm (degrees; held means < 10°), the
trials whose verdict (held or not) differs from the largest count's, and the seconds taken.
Run: python benchmarks/sim_convergence.py [--generators three-finger antipodal]
[--objects mug tomato_soup_can] [-n 8] [--iterations 100 300 1000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from harness.generation import make_generator
from harness.objects import load_object
from harness.simulation.trials import TrialSettings, simulate_grasps


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--generators", nargs="+", default=["three-finger", "antipodal"])
    parser.add_argument("--objects", nargs="+", default=["mug", "tomato_soup_can"])
    parser.add_argument("-n", type=int, default=8, help="grasps per generator and object")
    parser.add_argument("--iterations", nargs="+", type=int, default=[100, 300, 1000])
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args(argv)
    if min(args.iterations) < 1 or args.n < 1:
        parser.error("iteration counts and -n must be at least 1")
    counts = sorted(args.iterations)
    print("| generator | object | iterations | held | median / largest turn ° | verdicts ≠ "
          f"{counts[-1]} iterations | s |\n|---|---|---:|---:|---:|---:|---:|")
    for name in args.generators:
        for object_name in args.objects:
            obj = load_object(object_name)
            grasps = make_generator(name).generate(obj, args.n, 0).grasps
            runs = {}
            for count in counts:
                start = time.perf_counter()
                results = simulate_grasps(obj, grasps, TrialSettings(solver_iterations=count), workers=args.workers)
                runs[count] = ([r for r in results if r.outcome != "start_collision"], time.perf_counter() - start)
            converged = [r.success for r in runs[counts[-1]][0]]
            for count in counts:
                results, seconds = runs[count]
                turns = np.array([r.rotation_deg for r in results])
                changed = sum(r.success != c for r, c in zip(results, converged))
                turn = f"{np.nanmedian(turns):.1f} / {np.nanmax(turns):.1f}" if len(turns) else "–"
                print(f"| {name} | {object_name} | {count} | {sum(r.success for r in results)}/{len(results)} | "
                      f"{turn} | {changed} | {seconds:.0f} |")


if __name__ == "__main__":
    main()
