#!/usr/bin/env python3
"""Tables from bench/attributes_gpu.sh's results (docs/BENCHMARKS.md).

  bench/attributes_report.py RESULTS_DIR [CHART_CSV]

1. The advance and the whole step of the three builds (pre: before the advance checked
   positions; check: the advance checking them; new: a look every 32 steps), as the
   best of the rounds, and new over each.
2. The whole step with 0, 2 and 8 carried attributes on 1 and 4 ranks: particle-steps/s,
   the ratio to none, and the step's time as bytes at the copy roof measured in the same
   call (bench step's copy of 8 B x N): copy bandwidth / particle-steps per second. The
   CSV (attributes, ranks, bytes) feeds drift chart csv.
"""
import csv
import glob
import json
import os
import sys

d = sys.argv[1]
print(open(os.path.join(d, "device.txt")).read().strip())

best = {}
roof = []
for f in sorted(glob.glob(os.path.join(d, "step-*.json"))):
    which, field = os.path.basename(f).split("-")[1:3]
    j = json.load(open(f))
    roof.append(j["copy_bandwidth_bytes_per_second"])
    for r in j["results"]:
        k = (field, r["precision"], which)
        adv, whole = r["advance_particle_steps_per_second"], r["particle_steps_per_second"]
        a0, w0 = best.get(k, (0, 0))
        best[k] = (max(a0, adv), max(w0, whole))
print("\n1. advance and whole step (best of rounds), 1e8 particles, p-s/s")
print(f"{'field':9} {'prec':8} {'pre adv':>9} {'check adv':>9} {'new adv':>9} {'new/pre':>8} {'new/check':>9} "
      f"{'new step/pre step':>17}")
for field in ("vortex", "rotation"):
    for prec in ("float64", "float32"):
        try:
            pre, chk, new = (best[(field, prec, w)] for w in ("pre", "check", "new"))
        except KeyError:
            continue
        print(f"{field:9} {prec:8} {pre[0]:9.3e} {chk[0]:9.3e} {new[0]:9.3e} {new[0] / pre[0]:8.3f} "
              f"{new[0] / chk[0]:9.3f} {new[1] / pre[1]:17.3f}")
bw = max(roof) if roof else 0
print(f"\ncopy roof (best of the calls): {bw / 1e9:.0f} GB/s")

print("\n2. whole step with carried attributes (best of rounds), vortex, 200 steps")
runs = {}
for f in sorted(glob.glob(os.path.join(d, "run-np*.json"))):
    name = os.path.basename(f)[len("run-"):-len(".json")]
    np_, kind, _ = name.split("-")
    j = json.load(open(f))
    runs[(np_, kind)] = max(runs.get((np_, kind), 0), j["particle_steps_per_second"])
rows = []
count = {"zero": 0, "two": 2, "eight": 8}
print(f"{'ranks':6} {'attributes':>10} {'p-s/s':>10} {'vs none':>8} {'B/p-step at roof':>17}")
for np_ in ("np1", "np4"):
    for kind in ("zero", "two", "eight"):
        if (np_, kind) not in runs:
            continue
        ps = runs[(np_, kind)]
        ratio = ps / runs[(np_, "zero")] if (np_, "zero") in runs else float("nan")
        bytes_ = bw / ps if ps > 0 else float("nan")
        print(f"{np_[2:]:6} {count[kind]:10d} {ps:10.3e} {ratio:8.3f} {bytes_:17.1f}")
        rows.append({"attributes": count[kind], "ranks": np_[2:] + (" rank" if np_ == "np1" else " ranks"),
                     "bytes_per_particle_step": round(bytes_, 2)})
if len(sys.argv) > 2 and rows:
    with open(sys.argv[2], "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["attributes", "ranks", "bytes_per_particle_step"])
        w.writeheader()
        w.writerows(rows)
