#!/usr/bin/env python3
"""Summarises docs/results/stability/run.sh: per method, size and form, the median kernel time of
the kernel sets (before issue #12: d94ebc5; its stable forms as first landed: fbdbbf8;
e36d2ab; today's without and with the prefetch, and today's for rays leaving glass), the median over the alternating runs of each
run's median, and stable/textbook as the median over the runs of each run's own ratio (both forms
are measured in the same process, minutes apart from the other runs)."""
import glob
import json
import os
import statistics
import sys

d = sys.argv[1]


def load(pattern):
    times, ratios = {}, {}
    for f in sorted(glob.glob(os.path.join(d, pattern))):
        run = {}
        for r in json.load(open(f))["records"]:
            if r.get("kind") == "kernel":
                key = (r["method"], r["log2_rays"], r["form"])
                times.setdefault(key, []).append(r["kernel_s"])
                run[key] = r["kernel_s"]
        for (m, n, form), t in run.items():
            if form == "stable" and (m, n, "textbook") in run:
                ratios.setdefault((m, n), []).append(t / run[(m, n, "textbook")])
    return ({k: statistics.median(v) for k, v in times.items()},
            {k: statistics.median(v) for k, v in ratios.items()})


names = ["before", "first", "previous", "noprefetch", "after", "leaving"]
sets = [load(f"{n}-*.json") for n in names]
runs = len(glob.glob(os.path.join(d, "after-*.json")))
print(f"Kernel time, median over {runs} alternating runs of each run's median (15 samples), float "
      "planar r16, PoCL on the CPU; 2^16 rays fit in the cache, 2^24 do not. before: d94ebc5 "
      "(before issue #12); first: fbdbbf8 (its stable forms as first landed); previous: e36d2ab; "
      "noprefetch: today's kernels without the prefetch (--prefetch-rays 0); after: today's "
      "kernels; leaving: today's kernels, rays from eta1 = 1.5 into eta2 = 1 (eta = 1.5, most "
      "totally reflected). stable/textbook: the median of each run's ratio.\n")
print("| method | rays | form | " + " | ".join(f"{n} (µs)" for n in names) +
      " | after/previous | stable/textbook " + " | ".join(names) + " |")
print("|---" * (5 + 2 * len(names)) + "|")
after = sets[-1][0]
for (m, n, f) in sorted(after):
    t = [s[0].get((m, n, f)) for s in sets]
    q = [s[1].get((m, n), float("nan")) for s in sets]
    cells = " | ".join(f"{x * 1e6:.1f}" if x else "—" for x in t)
    ratios = " | ".join(f"{x:.3f}" for x in q)
    print(f"| {m} | 2^{n} | {f} | {cells} | {t[4] / t[2]:.3f} | {ratios} |")
