#!/usr/bin/env python3
"""What the stable forms cost in time against the textbook forms, per machine, and the table.

  scripts/stability_cost.py run [--rounds 3] [--repeats 15] [--out DIR]
      runs build/bench/refract-bench --rounds times (every method, both forms, float and mixed,
      planar, 16 rays per work-item, 2^16 rays in cache and 2^24 in DRAM; PoCL's native target)
      and writes each round's JSON and text with the machine (CPU model, ISA flags, PoCL's
      device) and the command to DIR (default docs/results/stability-<date>-<cpu>/). Both forms
      of a variant are measured in the same process, so each round's own stable/textbook ratio
      is the figure; the table gives the median over the rounds and their range.
  scripts/stability_cost.py table DIR
      prints the Markdown table of DIR; scripts/docs_tables.py write puts it into
      docs/benchmark.md for every machine of docs/results/machines.json.

Targets (docs/benchmark.md): stable/textbook at 2^24 <= 1.05 Heckbert and Whitted, <= 1.10 the
third formula, <= 1.15 mixed. Reported, never asserted in a test.
"""
import argparse
import datetime
import glob
import json
import os
import pathlib
import re
import statistics
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
TARGETS = {("heckbert", "float"): 1.05, ("whitted", "float"): 1.05, ("other", "float"): 1.10}
MIXED_TARGET = 1.15
BENCH_ARGS = ["--sizes", "16,24", "--methods", "heckbert,whitted,other", "--forms",
              "textbook,stable", "--precisions", "float,mixed", "--layouts", "planar",
              "--rays-per-item", "16", "--no-build", "--no-launch", "--no-accuracy",
              "--no-end-to-end", "--no-peers", "--no-roofline"]


def machine():
    model, flags = "unknown CPU", set()
    with open("/proc/cpuinfo") as f:
        for line in f:
            if line.startswith("model name") and model == "unknown CPU":
                model = line.split(":", 1)[1].strip()
            elif line.startswith("flags") and not flags:
                flags = set(line.split(":", 1)[1].split())
    isa = ("AVX-512" if "avx512f" in flags else "AVX2" if "avx2" in flags else "SSE2")
    return {"cpu": model, "isa": isa, "cores": os.cpu_count()}


def run(args):
    bench = ROOT / "build" / "bench" / "refract-bench"
    if not bench.exists():
        sys.exit(f"stability_cost: {bench} is missing: run scripts/setup.sh first")
    m = machine()
    date = datetime.date.today().isoformat()
    tag = re.sub(r"[^a-z0-9]+", "-", f"{m['isa']} {m['cpu'].split()[0]}".lower()).strip("-")
    out = pathlib.Path(args.out or ROOT / "docs" / "results" / f"stability-{date}-{tag}")
    out.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ)
    env.setdefault("POCL_CACHE_DIR", str(ROOT / "build" / "pocl-cache"))
    env.setdefault("REFRACT_CACHE_DIR", str(ROOT / "build" / "refract-cache"))
    command = [str(bench.relative_to(ROOT))] + BENCH_ARGS + ["--repeats", str(args.repeats)]
    for r in range(1, args.rounds + 1):
        json_file = out / f"round-{r}.json"
        with open(out / f"round-{r}.txt", "w") as text:
            subprocess.run(command + ["--json", str(json_file)], cwd=ROOT, env=env, check=True,
                           stdout=text, stderr=subprocess.STDOUT)
    device = json.load(open(out / "round-1.json"))["meta"]["device_name"]
    meta = {**m, "pocl_device": device, "date": date, "rounds": args.rounds,
            "command": " ".join(command) + " --json ROUND.json",
            "script": "scripts/stability_cost.py run"}
    (out / "machine.json").write_text(json.dumps(meta, indent=1) + "\n")
    print(f"stability_cost: {args.rounds} rounds in {out.relative_to(ROOT)}")


def ratios(folder):
    """{(method, precision, log2 rays): [stable/textbook of each round]}."""
    found = {}
    for f in sorted(glob.glob(os.path.join(folder, "round-*.json"))):
        times = {}
        for r in json.load(open(f))["records"]:
            if r.get("kind") == "kernel":
                times[(r["method"], r["precision"], r["log2_rays"], r["form"])] = r["kernel_s"]
        for (m, p, n, form), t in times.items():
            if form == "stable" and (m, p, n, "textbook") in times:
                found.setdefault((m, p, n), []).append(t / times[(m, p, n, "textbook")])
    return found


def table(folder):
    meta = json.load(open(os.path.join(folder, "machine.json")))
    found = ratios(folder)
    rel = os.path.relpath(folder, ROOT)
    lines = [f"{meta['cpu']} ({meta['isa']}, {meta['cores']} cores), PoCL device "
             f"`{meta['pocl_device']}`, {meta['date']}; `{rel}/`, {meta['rounds']} rounds of "
             "`scripts/stability_cost.py run`. stable/textbook kernel time, median of the "
             "rounds' own ratios [range]; planar, 16 rays per work-item:", "",
             "| method | precision | 2^16 (in cache) | 2^24 (DRAM) | target at 2^24 |",
             "|---|---|---:|---:|---|"]
    names = {"heckbert": "Heckbert", "whitted": "Whitted", "other": "third formula"}
    for p in ("float", "mixed"):
        for m in ("heckbert", "whitted", "other"):
            cells = []
            for n in (16, 24):
                v = found.get((m, p, n), [])
                cells.append(f"{statistics.median(v):.3f} [{min(v):.2f}–{max(v):.2f}]" if v
                             else "—")
            target = TARGETS.get((m, p), MIXED_TARGET)
            v = found.get((m, p, 24), [])
            verdict = ("—" if not v else
                       f"≤ {target:.2f}: {'met' if statistics.median(v) <= target else 'MISSED'}")
            lines.append(f"| {names[m]} | {p} | {cells[0]} | {cells[1]} | {verdict} |")
    return "\n".join(lines) + "\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run")
    r.add_argument("--rounds", type=int, default=3)
    r.add_argument("--repeats", type=int, default=15)
    r.add_argument("--out")
    t = sub.add_parser("table")
    t.add_argument("folder")
    args = parser.parse_args()
    if args.command == "run":
        run(args)
    else:
        sys.stdout.write(table(args.folder))


if __name__ == "__main__":
    main()
