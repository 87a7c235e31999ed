#!/usr/bin/env python3
"""Tables from bench/track_gpu.sh's results (docs/BENCHMARKS.md).

  bench/track_report.py RESULTS_DIR

1. The advance of the three builds (pre: before the advance checked positions; hook: the
   distance's hook a runtime branch in every launch; new: launches compiled with or without
   the distance), the best of the rounds, the spread of the rounds, and new over each; and
   alt (another build of new's code) where it ran.
2. The whole step of hook and new with and without the distance attribute (the best of
   the rounds), and its cost: with / without.
"""
import glob
import json
import os
import sys

d = sys.argv[1]
print(open(os.path.join(d, "device.txt")).read().strip())
tests = os.path.join(d, "tests.txt")
if os.path.exists(tests):
    print(open(tests).read().strip())

adv = {}
for f in sorted(glob.glob(os.path.join(d, "step-*.json"))):
    which, field = os.path.basename(f).split("-")[1:3]
    for r in json.load(open(f))["results"]:
        adv.setdefault((field, r["precision"], which), []).append(r["advance_particle_steps_per_second"])


def spread(v):
    return (max(v) - min(v)) / max(v) if v else 0


print("\n1. advance (best of rounds; spread = (best - worst) / best), 1e8 particles, particle-steps/s")
alt = any(k[2] == "alt" for k in adv)
print(f"{'field':9} {'prec':8} {'pre':>9} {'hook':>9} {'new':>9} {'spread':>7} {'new/pre':>8} {'new/hook':>8}"
      + (f" {'alt':>9} {'alt/pre':>8}" if alt else ""))
for field in ("vortex", "rotation"):
    for prec in ("float64", "float32"):
        try:
            pre, hook, new = (adv[(field, prec, w)] for w in ("pre", "hook", "new"))
        except KeyError:
            continue
        a = adv.get((field, prec, "alt"), [])
        s = max(spread(pre), spread(hook), spread(new), spread(a))
        print(f"{field:9} {prec:8} {max(pre):9.3e} {max(hook):9.3e} {max(new):9.3e} {s:7.3f} "
              f"{max(new) / max(pre):8.3f} {max(new) / max(hook):8.3f}"
              + (f" {max(a):9.3e} {max(a) / max(pre):8.3f}" if a else ""))

runs = {}
for f in sorted(glob.glob(os.path.join(d, "run-*.json"))):
    which, attrs = os.path.basename(f)[len("run-"):-len(".json")].split("-")[:2]
    runs.setdefault((which, attrs), []).append(json.load(open(f))["particle_steps_per_second"])
print("\n2. whole step, vortex, 1 rank, 2e7 particles, 200 steps (best of rounds), particle-steps/s")
print(f"{'build':6} {'none':>9} {'distance':>9} {'with/without':>12}")
for which in ("hook", "new"):
    if (which, "none") in runs and (which, "distance") in runs:
        a, b = max(runs[(which, "none")]), max(runs[(which, "distance")])
        print(f"{which:6} {a:9.3e} {b:9.3e} {b / a:12.3f}")
