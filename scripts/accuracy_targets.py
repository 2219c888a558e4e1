#!/usr/bin/env python3
"""The stable forms' worst errors per PoCL target and precision tier, and the table made of them.

  scripts/accuracy_targets.py run [--seeds 1-8] [--rays-per-batch 2048] [--out FILE.json]
      runs `build/refract accuracy --forms stable` once per seed on PoCL's native target and,
      through POCL_KERNELLIB_NAME, on every other kernel-library target this CPU executes (as
      tests/run_on_target.sh chooses them), and writes the worst per target and tier, with the
      machine (CPU, ISA, PoCL's device names) and the command, to FILE.json (default
      docs/results/accuracy-targets-<date>.json). The file is written whole or not at all.
  scripts/accuracy_targets.py table FILE.json
      prints the Markdown table of FILE.json; scripts/docs_tables.py write puts it into
      docs/accuracy.md for every machine of docs/results/machines.json.

The table shows what was measured; the bounds asserted from it are docs/accuracy.md's.
"""
import argparse
import concurrent.futures
import datetime
import json
import os
import pathlib
import platform
import re
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parent.parent
TIERS = ["float-fast", "float", "float-correct", "mixed", "double"]
# The CPU flags each PoCL kernel-library target needs (tests/run_on_target.sh).
TARGET_FLAGS = {
    "sse2": ["sse2"],
    "avx2": ["avx", "avx2", "fma"],
    "avx512": ["avx2", "fma", "avx512f", "avx512bw", "avx512dq", "avx512vl"],
}


def cpu():
    flags, model = set(), platform.processor()
    with open("/proc/cpuinfo") as f:
        for line in f:
            if line.startswith("flags") and not flags:
                flags = set(line.split(":", 1)[1].split())
            elif line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
    return model, flags


def targets(flags):
    """(name, environment) per target: 'native' first, then each other one the CPU executes."""
    runnable = [t for t, need in TARGET_FLAGS.items() if all(f in flags for f in need)]
    native = runnable[-1] if runnable else None
    result = [("native", {})]
    for t in reversed(runnable):  # the widest first
        if t != native and any(pathlib.Path("/usr/share/pocl").glob(f"kernel-*-{t}.bc")):
            result.append((t, {"POCL_KERNELLIB_NAME": t}))
    return native, result


def parse_seeds(text):
    a, _, b = text.partition("-")
    return list(range(int(a), int(b or a) + 1))


def run_one(refract, env, seed, rays, cache):
    e = dict(os.environ, POCL_CACHE_DIR=cache, **env)
    cmd = [refract, "accuracy", "--forms", "stable", "--rays-per-batch", str(rays),
           "--seed", str(seed), "--json", "--quiet"]
    out = subprocess.run(cmd, env=e, check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def worst(docs):
    """Per tier: the worst C, |T|-1 and Snell residual (outside absurd-ratio), where, and counts."""
    tiers = {}
    for doc in docs:
        for r in doc["rows"]:
            if not r["supported"]:
                continue
            t = tiers.setdefault(r["precision"], {
                "bound": r["bound_kappa_normalised"], "conditioned": [0, ""], "unit": [0, ""],
                "snell": [0, ""], "nan": 0, "tir_misclassified": 0, "side_errors": 0, "rays": 0})
            where = f'{r["method"]}, {r["family"]}'
            for key, value in (("conditioned", r["max_kappa_normalised_error"]),
                               ("unit", r["max_unit_error_eps"]),
                               ("snell", r["max_snell_residual_eps"])):
                if value is None or (key == "snell" and r["family"] == "absurd-ratio"):
                    continue
                if value > t[key][0]:
                    t[key] = [value, where]
            t["nan"] += r["nan_count"]
            t["tir_misclassified"] += r["tir_misclassified"]
            t["side_errors"] += r["side_errors"]
            t["rays"] += r["rays"]
    return tiers


def run(args):
    refract = str(ROOT / "build" / "refract")
    model, flags = cpu()
    native, chosen = targets(flags)
    seeds = parse_seeds(args.seeds)
    jobs = {}
    with tempfile.TemporaryDirectory() as tmp, \
            concurrent.futures.ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        for name, env in chosen:
            cache = os.path.join(tmp, name)
            os.makedirs(cache)
            # The first seed alone fills the target's kernel cache; the rest share it.
            first = run_one(refract, env, seeds[0], args.rays_per_batch, cache)
            jobs[name] = [first] + [None] * (len(seeds) - 1)
            futures = {pool.submit(run_one, refract, env, s, args.rays_per_batch, cache): i
                       for i, s in enumerate(seeds[1:], 1)}
            for f in concurrent.futures.as_completed(futures):
                jobs[name][futures[f]] = f.result()
    result = {
        "date": datetime.date.today().isoformat(),
        "command": "scripts/accuracy_targets.py run --seeds %s --rays-per-batch %d"
                   % (args.seeds, args.rays_per_batch),
        "cpu": model,
        "isa": [f for f in ("sse2", "avx2", "fma", "avx512f") if f in flags],
        "native_target": native,
        "seeds": seeds,
        "rays_per_batch": args.rays_per_batch,
        "targets": {name: {"device": docs[0]["device"], "tiers": worst(docs)}
                    for name, docs in jobs.items()},
    }
    out = pathlib.Path(args.out or ROOT / "docs" / "results" /
                       f"accuracy-targets-{result['date']}.json")
    tmp = out.with_suffix(".json.partial")
    tmp.write_text(json.dumps(result, indent=1) + "\n")
    tmp.replace(out)
    print(f"accuracy_targets: wrote {out}")


def table(doc):
    """Markdown: per tier, the worst of each target side by side (the bounds are docs' own)."""
    names = list(doc["targets"])
    label = {n: (doc["native_target"] if n == "native" else n).upper().replace("AVX512", "AVX-512")
             for n in names}
    order = " / ".join(label[n] for n in names)
    devices = "; ".join(f"{label[n]} `{doc['targets'][n]['device'].split(': ', 1)[-1].split(' (')[0]}`"
                        for n in names)
    lines = [
        f"Measured {doc['date']} on {doc['cpu']} (ISA: {', '.join(doc['isa'])}), "
        f"{len(doc['seeds'])} seeds x {doc['rays_per_batch']} rays per batch, every hard-case "
        f"family and method, stable forms, PoCL devices {devices}: `{doc['command']}`.",
        "",
        "| tier | " + " | ".join(f"worst u(1+κ), {label[n]}" for n in names) +
        f" | worst \\|T\\|−1 (u), {order} | worst Snell residual (u), {order} "
        "| NaN, TIR missed, side errors |",
        "|---|" + "---:|" * len(names) + "---:|---:|---:|",
    ]
    for tier in TIERS:
        per = [doc["targets"][n]["tiers"].get(tier) for n in names]
        if not any(per):
            continue
        cells = [f"{p['conditioned'][0]:.2f} ({p['conditioned'][1]})" if p else "—" for p in per]
        unit = " / ".join(f"{p['unit'][0]:.2f}" for p in per if p)
        snell = " / ".join(f"{p['snell'][0]:.2f}" for p in per if p)
        bad = sum(p["nan"] + p["tir_misclassified"] + p["side_errors"] for p in per if p)
        lines.append(f"| `{tier}` | " + " | ".join(cells) + f" | {unit} | {snell} | {bad} |")
    return "\n".join(lines) + "\n"


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="verb", required=True)
    r = sub.add_parser("run")
    r.add_argument("--seeds", default="1-8")
    r.add_argument("--rays-per-batch", type=int, default=2048)
    r.add_argument("--out")
    t = sub.add_parser("table")
    t.add_argument("file")
    args = p.parse_args()
    if args.verb == "run":
        return run(args)
    sys.stdout.write(table(json.loads(pathlib.Path(args.file).read_text())))


if __name__ == "__main__":
    main()
