#!/usr/bin/env python3
"""Side by side: refract-bench JSON reports of the same arguments on two OpenCL platforms.

Usage: compare_platforms.py --a A1.json [A2.json ...] --b B1.json [B2.json ...] [--labels pocl intel]

For every kernel variant and size in both platforms' reports: kernel-only and end-to-end Mrays/s
on each platform and their ratio B/A (> 1: B is faster). Each figure is a run's median over its
samples; with several runs per platform (run in alternation), the best run's: a shared machine's
noise only ever slows a run down. Beside them, kernel-only GB/s as a fraction of the host triad
measured in the same rounds (the run's own roofline, best run): where the machine's memory
bandwidth changes between runs (a shared VM's does), that is the figure to compare at sizes
beyond the cache. Written for
scripts/bench_platforms.sh (PoCL against Intel's CPU runtime); compare_runs.py is the
before/after comparison of two builds on one platform (its load() and key() are reused here).
"""
import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from compare_runs import key, load  # noqa: E402


FIELDS = ("mrays_per_s", "end_to_end_mrays_per_s", "roofline_fraction")


def best(runs):
    """Kernel records by key, each field the highest over the runs; check_ok only if all are."""
    out = {}
    for records in runs:
        for r in records:
            if r["kind"] != "kernel":
                continue
            k = key(r)
            if k not in out:
                out[k] = dict(r)
                continue
            for f in FIELDS:
                if r.get(f) is not None and (out[k].get(f) is None or r[f] > out[k][f]):
                    out[k][f] = r[f]
            out[k]["check_ok"] = out[k].get("check_ok", True) and r.get("check_ok", True)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--a", nargs="+", required=True, help="reports of platform A")
    ap.add_argument("--b", nargs="+", required=True, help="reports of platform B")
    ap.add_argument("--labels", nargs=2, default=["A", "B"], metavar=("A", "B"))
    args = ap.parse_args()
    la, lb = args.labels
    for label, paths in ((la, args.a), (lb, args.b)):
        with open(paths[0]) as f:
            print(f"{label}: {json.load(f)['meta'].get('device', '?')} ({len(paths)} runs)")
    a, b = best(load(args.a)), best(load(args.b))
    common = sorted(set(a) & set(b), key=lambda k: (k[2], k[1]))
    if not common:
        print("no kernel variant at a size in both reports", file=sys.stderr)
        return 1
    w = max(len(k[1]) for k in common)

    def cell(x):
        return f"{x:10.1f}" if x is not None else f"{'-':>10}"

    def ratio(x, y):
        return f"{y / x:12.2f}" if x and y else f"{'-':>12}"

    print(f"\nMrays/s (a run's median over its samples, best run); {lb}/{la} > 1: {lb} is faster")
    def frac(x):
        return f"{x:7.2f}" if x is not None else f"{'-':>7}"

    print(f"{'2^k':>4}  {'variant':{w}} | {'kernel-only':^32} | {'end-to-end':^32} | "
          f"{'/triad':^14}")
    head = f"{la:>10}{lb:>10}{lb + '/' + la:>12}"
    print(f"{'':>4}  {'':{w}} | {head} | {head} | {la:>7}{lb:>7}")
    for k in common:
        x, y = a[k], b[k]
        kx, ky = x.get("mrays_per_s"), y.get("mrays_per_s")
        ex, ey = x.get("end_to_end_mrays_per_s"), y.get("end_to_end_mrays_per_s")
        print(f"{k[2]:>4}  {k[1]:{w}} | {cell(kx)}{cell(ky)}{ratio(kx, ky)} | "
              f"{cell(ex)}{cell(ey)}{ratio(ex, ey)} | "
              f"{frac(x.get('roofline_fraction'))}{frac(y.get('roofline_fraction'))}")
    bad = [k for k in common if not (a[k].get("check_ok", True) and b[k].get("check_ok", True))]
    for k in bad:
        print(f"CHECK FAILED: {k[1]} at 2^{k[2]} (results differ from the reference check)")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
