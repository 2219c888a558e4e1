#!/usr/bin/env python3
"""Summarises docs/results/stability/run.sh: per method, size and form, the median kernel time of
the three kernel sets (before issue #12: d94ebc5; its stable forms as first landed: fbdbbf8;
today's), medians of each run's median over the alternating runs, and stable/textbook in each."""
import glob
import json
import os
import statistics
import sys

d = sys.argv[1]


def load(pattern):
    times = {}
    for f in sorted(glob.glob(os.path.join(d, pattern))):
        for r in json.load(open(f))["records"]:
            if r.get("kind") == "kernel":
                key = (r["method"], r["log2_rays"], r["form"])
                times.setdefault(key, []).append(r["kernel_s"])
    return {k: statistics.median(v) for k, v in times.items()}


sets = [("before", load("before-*.json")), ("first", load("first-*.json")),
        ("after", load("after-*.json"))]
print("Kernel time, median over 2 alternating runs of each run's median (7 samples), float planar "
      "r16, PoCL on the CPU; 2^16 rays fit in the cache, 2^24 do not. before: d94ebc5 (before "
      "issue #12); first: fbdbbf8 (its stable forms as first landed); after: today's kernels.\n")
print("| method | rays | form | before (µs) | first (µs) | after (µs) | after/first | "
      "stable/textbook before | first | after |")
print("|---|---|---|---|---|---|---|---|---|---|")
after = sets[2][1]
for (m, n, f) in sorted(after):
    t = [s.get((m, n, f)) for _, s in sets]
    q = [s.get((m, n, "stable"), float("nan")) / s.get((m, n, "textbook"), float("nan"))
         for _, s in sets]
    cells = " | ".join(f"{x * 1e6:.1f}" if x else "—" for x in t)
    print(f"| {m} | 2^{n} | {f} | {cells} | {t[2] / t[1]:.3f} | "
          f"{q[0]:.3f} | {q[1]:.3f} | {q[2]:.3f} |")
