#!/usr/bin/env python3
"""Summarises docs/results/stability/run.sh: per method, size and form, the median kernel time
before and after issue #12 (the kernels of d94ebc5 against the final ones, medians of each run's
median over the alternating runs), after/before, and stable/textbook on each side."""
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


before = load("before-*.json")
after = load("after-*.json")
print("Kernel time, median over 2 alternating runs of each run's median (7 samples), float planar "
      "r16, PoCL on the CPU; 2^16 rays fit in the cache, 2^24 do not.\n")
print("| method | rays | form | before (µs) | after (µs) | after/before | stable/textbook before | "
      "stable/textbook after |")
print("|---|---|---|---|---|---|---|---|")
for (m, n, f) in sorted(after):
    b, a = before.get((m, n, f)), after[(m, n, f)]
    sb = before.get((m, n, "stable"), float("nan")) / before.get((m, n, "textbook"), float("nan"))
    sa = after[(m, n, "stable")] / after[(m, n, "textbook")]
    ratio = f"{a / b:.3f}" if b else "—"
    bt = f"{b * 1e6:.1f}" if b else "—"
    print(f"| {m} | 2^{n} | {f} | {bt} | {a * 1e6:.1f} | {ratio} | "
          f"{sb:.3f} | {sa:.3f} |")
