#!/usr/bin/env python3
"""summary.md of this folder's rounds (run.sh): per variant and size, the kernel time with the
interleaved and the contiguous work split (medians over the rounds of each round's median), and
contiguous/interleaved per round (median, range). Run: python3 <this folder>/summarise.py"""
import collections
import json
import pathlib
import statistics

here = pathlib.Path(__file__).resolve().parent
lines = []
for title, pattern in (("Float and double, planar and packed, every lane width", "round*.json"),
                       ("The other tiers and layouts", "tiers-round*.json")):
    rounds = sorted(here.glob(pattern))
    if not rounds:
        continue
    t = collections.defaultdict(lambda: collections.defaultdict(list))
    for f in rounds:
        d = json.loads(f.read_text())
        meta = d["meta"]
        for r in d["records"]:
            if r.get("kind") == "kernel":
                key = (r["log2_rays"], r["precision"], r["layout"], r["rays_per_item"])
                t[key][r["work_split"]].append(r["kernel_s"])
    lines += [f"## {title}", "",
              f"{len(rounds)} rounds ({pattern}) of `bash "
              f"{here.relative_to(here.parents[2])}/run.sh` on {meta['device_name']}; Heckbert's "
              "stable form; kernel ms (median of the rounds' medians); contiguous/interleaved: "
              "median [range] of the rounds' ratios, below 1 where the contiguous walk is faster.",
              "", "| 2^k | precision | layout | rays/item | interleaved ms | contiguous ms | "
              "contiguous/interleaved |", "|---:|---|---|---:|---:|---:|---:|"]
    for key in sorted(t):
        v = t[key]
        ratios = [c / i for c, i in zip(v["contiguous"], v["interleaved"])]
        lines.append(f"| {key[0]} | {key[1]} | {key[2]} | {key[3]} | "
                     f"{statistics.median(v['interleaved']) * 1e3:.3f} | "
                     f"{statistics.median(v['contiguous']) * 1e3:.3f} | "
                     f"{statistics.median(ratios):.2f} [{min(ratios):.2f}-{max(ratios):.2f}] |")
    lines.append("")
(here / "summary.md").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
