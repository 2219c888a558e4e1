#!/usr/bin/env python3
"""The docs' tables and figures, generated from the results in docs/results/.

  scripts/docs_tables.py write
      rewrites every generated block of README.md and docs/*.md (the text between
      <!-- NAME:begin --> and <!-- NAME:end -->) and every picture in docs/images/ that comes
      from results (accuracy_cost.png and its table, accuracy_cost.md).
  scripts/docs_tables.py check
      exits 1, naming the file and the block, where a generated block differs from what `write`
      would produce, or where a document has a block no generator knows. Pictures are not
      compared.

Which machine's results go where is data: docs/results/machines.json lists the machines, each
with its quick-run JSON and other results. A new machine's entry adds its tables; an entry whose
file is missing is skipped with a note on stderr. The other pictures in docs/images/ come from
runs of the renderer and of scripts/effects_figures.py; the docs give each one's command.
"""
import argparse
import glob
import importlib.util
import json
import os
import pathlib
import re
import statistics
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
MANIFEST = ROOT / "docs" / "results" / "machines.json"
TIERS = ["float-fast", "float", "float-correct", "mixed", "double"]
METHOD_NAMES = {"heckbert": "Heckbert", "whitted": "Whitted", "other": "third formula"}
AVX512_TARGETS = ("avx512", "znver4", "znver5", "icelake", "cascadelake", "cooperlake",
                  "tigerlake", "sapphirerapids", "x86-64-v4")
AVX2_TARGETS = ("haswell", "broadwell", "skylake", "znver", "x86-64-v3", "alderlake")


def load_script(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_NOTED = set()


def note(text):
    if text not in _NOTED:
        _NOTED.add(text)
        print(f"docs_tables: {text}", file=sys.stderr)


def existing(path, what):
    """The path if it exists, else None with a note (a machine's results may come later)."""
    if path and (ROOT / path).exists():
        return path
    if path:
        note(f"skipped {what}: {path} is missing")
    return None


def read_json(path):
    with open(ROOT / path) as f:
        return json.load(f)


# ---- A machine, from a bench JSON's meta ----

def bench_files(source):
    """The bench JSON files of a source: the file itself, or a folder's round-*.json."""
    if (ROOT / source).is_dir():
        return sorted(os.path.relpath(p, ROOT)
                      for p in glob.glob(str(ROOT / source / "round-*.json")))
    return [source]


def pocl_target(meta):
    m = re.search(r"HSTR: pthread-x86_64-[^-]+-[^-]+-[^-]+-([^)\s]+)", meta.get("device", ""))
    if m:
        return m.group(1)
    m = re.match(r"pthread-(.+?)-(Intel|AMD|Genuine|Authentic)", meta.get("device_name", ""))
    return m.group(1) if m else "unknown"


def isa_of(target):
    if any(t in target for t in AVX512_TARGETS):
        return "AVX-512"
    if any(target.startswith(t) for t in AVX2_TARGETS):
        return "AVX2"
    return "SSE2"


def cpu_of(meta, target):
    name = meta.get("device_name", "")
    name = name.split(f"pthread-{target}-", 1)[-1]
    name = re.sub(r"\((R|TM)\)", "", name).replace(" Processor", "")
    return re.sub(r"\s+", " ", name).strip() or "unknown CPU"


def date_of(meta, path):
    if meta.get("date_utc"):
        return str(meta["date_utc"])[:10]
    m = re.search(r"\d{4}-\d{2}-\d{2}", path)
    if m:
        return m.group(0)
    out = subprocess.run(["git", "log", "-1", "--format=%cs", "--", path], cwd=ROOT,
                         capture_output=True, text=True).stdout.strip()
    return out or "undated"


def machine_line(path):
    """CPU (ISA, PoCL's target), date: the heading of a machine's speed table."""
    meta = read_json(bench_files(path)[0])["meta"]
    target = pocl_target(meta)
    return (f"{cpu_of(meta, target)} ({isa_of(target)}, PoCL target `{target}`), "
            f"{date_of(meta, path)}")


# ---- Speed ----

def kernel_speeds(source):
    """{(method, form, log2 rays): median Mrays/s over the source's files}, planar float r16."""
    found = {}
    for f in bench_files(source):
        for r in read_json(f)["records"]:
            if (r.get("kind") == "kernel" and r.get("precision") == "float"
                    and r.get("layout") == "planar" and r.get("rays_per_item") == 16
                    and r.get("streaming", "auto") == "auto"
                    and r.get("prefetch_rays", "auto") == "auto" and r.get("mrays_per_s")):
                key = (r["method"], r["form"], r["log2_rays"])
                found.setdefault(key, []).append(r["mrays_per_s"])
    return {k: statistics.median(v) for k, v in found.items()}, len(bench_files(source))


def methods_rows(source):
    speeds, files = kernel_speeds(source)
    rows = []
    for n in sorted({k[2] for k in speeds}):
        cells = [speeds.get((m, f, n)) for m in ("heckbert", "other")
                 for f in ("textbook", "stable")]
        if None in cells:
            continue
        verdicts = []
        for h, o in ((cells[0], cells[2]), (cells[1], cells[3])):
            verdicts.append(f"Heckbert {h / o:.2f}×" if h >= o else f"third {o / h:.2f}×")
        where = f"`{os.path.basename(source.rstrip('/'))}`"
        if files > 1:
            where += f", median of {files} runs"
        rows.append(f"| 2^{n} | {where} | " + " | ".join(f"{c:.0f}" for c in cells) +
                    f" | {verdicts[0]} | {verdicts[1]} |")
    return rows


def mrays_range(r):
    lo, hi = (("kernel_max_s", "kernel_min_s") if r["kind"] == "kernel"
              else ("end_to_end_max_s", "end_to_end_min_s"))
    if r.get(lo) and r.get(hi):
        return f" [{r['n_rays'] / r[lo] / 1e6:.0f}–{r['n_rays'] / r[hi] / 1e6:.0f}]"
    return ""


def dram_rows(quick):
    """The 2^24 figures of a quick run: the kernels against the triads and the peers."""
    records = read_json(quick)["records"]
    top = max(r["log2_rays"] for r in records if r.get("kind") == "kernel")
    at = [r for r in records if r.get("log2_rays") == top]
    triads = {r["name"]: r["gbytes_per_s"] for r in records if r.get("kind") == "roofline"
              and r.get("when") == "interleaved" and r.get("log2_rays") == top}
    wanted = [("kernel", "heckbert stable float planar r16", "Heckbert stable float, planar"),
              ("kernel", "heckbert textbook float planar r16", "Heckbert textbook float, planar"),
              ("kernel", "other stable float planar r16", "third formula stable float, planar"),
              ("kernel", "heckbert stable float packed r16", "Heckbert stable float, packed"),
              ("peer", "highway_soa", "Highway SoA loop, streaming stores (`highway_soa`)"),
              ("peer", "drjit", "Dr.Jit, LLVM back end (`drjit`)"),
              ("peer", "cpp_soa", "C++ SoA loop, OpenMP, -O3 -march=native (`cpp_soa`)")]
    by_name = {(r["kind"], r["name"]): r for r in at}
    base = by_name.get(("kernel", wanted[0][1]))
    lines = [f"At 2^{top} rays (host triad {triads.get('host_triad', 0):.1f} GB/s, "
             f"streaming-store triad {triads.get('host_triad_streaming', 0):.1f} GB/s in the "
             f"same rounds; medians of {base['repeats'] if base else '?'} [slowest–fastest "
             "sample]):", "",
             "| 2^%d rays | Mrays/s | of the streaming triad | Heckbert stable planar over it |"
             % top, "|---|---:|---:|---:|"]
    for kind, name, label in wanted:
        r = by_name.get((kind, name))
        if not r:
            continue
        ratio = (f"{base['mrays_per_s'] / r['mrays_per_s']:.2f}×"
                 if base and r is not base else "—")
        lines.append(f"| {label} | {r['mrays_per_s']:.0f}{mrays_range(r)} | "
                     f"{r.get('streaming_triad_fraction', 0):.2f} | {ratio} |")
    return lines


def speed_sources(manifest):
    """(quick run or None, [its files and the methods runs]) of every machine with results."""
    for m in manifest["machines"]:
        quick = existing(m.get("quick"), f"{m['name']}'s quick run")
        methods = [s for s in m.get("methods", []) if existing(s, f"{m['name']}'s methods")]
        sources = ([quick] if quick else []) + methods
        if sources:
            yield quick, sources


def speed_tables(manifest):
    out = []
    for quick, sources in speed_sources(manifest):
        out += [f"### {machine_line(sources[0])}", ""]
        out += ["Heckbert's formula against the third, kernel-only Mrays/s, planar float, 16 rays "
                "per work-item (the note: either is fastest, depending on the relative speed of "
                "division):", "",
                "| rays | run | Heckbert textbook | Heckbert stable | third textbook | third "
                "stable | faster, textbook | faster, stable |",
                "|---|---|---:|---:|---:|---:|---|---|"]
        for s in sources:
            out += methods_rows(s)
        if quick:
            out += [""] + dram_rows(quick)
        out.append("")
    return "\n".join(out)


def speed_glance(manifest):
    lines = ["| machine | date | Heckbert stable float planar, 2^24 rays: Mrays/s (of the "
             "streaming triad) | over Highway / Dr.Jit / C++ loop | in cache (2^16): faster of "
             "Heckbert and the third formula, stable |", "|---|---|---:|---|---|"]
    for quick, sources in speed_sources(manifest):
        heading, _, date = machine_line(sources[0]).rpartition(", ")
        speeds, _ = kernel_speeds(sources[0])
        dram, peers = "—", "—"
        if quick:
            recs = [r for r in read_json(quick)["records"] if r.get("log2_rays") == 24]
            k = [r for r in recs if r.get("name") == "heckbert stable float planar r16"]
            p = {r["name"]: r["mrays_per_s"] for r in recs if r.get("kind") == "peer"}
            if k:
                dram = f"{k[0]['mrays_per_s']:.0f} ({k[0]['streaming_triad_fraction']:.2f})"
                peers = " / ".join(f"{k[0]['mrays_per_s'] / p[n]:.2f}×" if n in p else "—"
                                   for n in ("highway_soa", "drjit", "cpp_soa"))
        elif ("heckbert", "stable", 24) in speeds:
            dram = f"{speeds[('heckbert', 'stable', 24)]:.0f} (—)"
        h, o = speeds.get(("heckbert", "stable", 16)), speeds.get(("other", "stable", 16))
        cache = "—" if not (h and o) else (f"Heckbert, {h / o:.2f}×" if h >= o
                                           else f"third formula, {o / h:.2f}×")
        lines.append(f"| {heading} | {date} | {dram} | {peers} | {cache} |")
    return "\n".join(lines)


# ---- Accuracy, stability, Dask ----

def accuracy_summary(manifest):
    path = manifest["accuracy"]
    return (f"`{path}` (`build/refract accuracy --out-json FILE`):\n\n" +
            load_script("accuracy_summary").table(read_json(path)).rstrip("\n"))


def accuracy_glance(manifest):
    path = manifest["accuracy"]
    rows = load_script("accuracy_summary").summarise(read_json(path))
    lines = ["| tier | stable forms: worst angle error / (u (1 + κ)) | C asserted | NaN, TIR "
             "misclassified, side errors | textbook forms: worst | NaN, TIR misclassified, side "
             "errors |", "|---|---|---:|---:|---|---:|"]
    for tier in TIERS:
        cells = []
        for form in ("stable", "textbook"):
            got = {m: s for (m, f, p), s in rows.items() if f == form and p == tier}
            if not got:
                cells += ["—", "—"]
                continue
            m, s = max(got.items(), key=lambda kv: kv[1]["kappa"])
            bad = sum(x["nan"] + x["tir"] + x["side"] for x in got.values())
            cells += [f"{s['kappa']:.3g} ({METHOD_NAMES[m]}, `{s['worst']}`)", str(bad)]
            if form == "stable":
                bound = max((x["bound"] for x in got.values() if x["bound"]), default=None)
                cells.insert(1, "—" if bound is None else f"{bound:.3g}")
        lines.append(f"| `{tier}` | " + " | ".join(cells) + " |")
    return f"From `{path}`:\n\n" + "\n".join(lines)


def per_machine(manifest, key, what):
    """The paths under `key` of every machine's entry (a path or a list of them) that exist."""
    for m in manifest["machines"]:
        paths = m.get(key) or []
        for path in [paths] if isinstance(paths, str) else paths:
            if existing(path, f"{m['name']}'s {what}"):
                yield path


def accuracy_targets(manifest):
    table = load_script("accuracy_targets").table
    return "\n\n".join(f"`{path}`: " + table(read_json(path)).rstrip("\n")
                        for path in per_machine(manifest, "accuracy_targets", "accuracy targets"))


def stability_cost(manifest):
    table = load_script("stability_cost").table
    return "\n\n".join(table(str(ROOT / path)).rstrip("\n")
                        for path in per_machine(manifest, "stability", "stability cost"))


def dask_scaling(manifest):
    table = load_script("dask_scaling").table
    return "\n\n".join(table(str(ROOT / path)) for path in per_machine(manifest, "dask", "Dask run"))


def knobs(c):
    s = f"r{c['rays_per_item']} {c['work_split']}"
    return s + (f" prefetch {c['prefetch_rays']}" if c["prefetch_rays"] else "")


def tuning(manifest):
    """Each machine's `refract tune --out-json` entries (one per platform): the choice per family
    against the generic defaults, with the untuned/tuned time ratio of the tuner's own confirming
    rounds."""
    out = []
    for path in per_machine(manifest, "tuning", "tuning"):
        entry = read_json(path)
        device = entry.get("device", "")
        if "Portable Computing Language" in device:
            target = pocl_target({"device": device})
            where = f"PoCL target `{target}`, {isa_of(target)}"
        else:
            where = f"platform {entry['platform_contains']}, device {entry['device_contains'][0]}"
        out += [f"`{path}` (`{entry['name']}`: {where}, {date_of({}, path)}; "
                f"{entry['sizes'][0]} and {entry['sizes'][1]} rays):", "",
                "| family | tuned choice | untuned / tuned, in cache | from memory |",
                "|---|---|---:|---:|"]
        for c in entry["choices"]:
            family = f"{c['method']} {c['form']} {c['precision']} {c['layout']}"
            u, t = c["untuned_seconds"], c["tuned_seconds"]
            same = u == t
            out.append(f"| {family} | {knobs(c)}{' (generic)' if same else ''} | "
                       f"{u[0] / t[0]:.2f} | {u[1] / t[1]:.2f} |")
        out.append("")
    return "\n".join(out) if out else "No machine has a tuning run yet."


# (document, block name) -> the function of the manifest that makes the block's text.
BLOCKS = {
    ("docs/accuracy.md", "accuracy-targets"): accuracy_targets,
    ("docs/accuracy.md", "accuracy-summary"): accuracy_summary,
    ("docs/overview.md", "accuracy-glance"): accuracy_glance,
    ("docs/overview.md", "speed-glance"): speed_glance,
    ("docs/benchmark.md", "speed-per-machine"): speed_tables,
    ("docs/benchmark.md", "stability-cost"): stability_cost,
    ("docs/benchmark.md", "tuning"): tuning,
    ("docs/scaling.md", "dask-scaling"): dask_scaling,
}
MARKER = re.compile(r"<!-- ([a-z0-9-]+):begin -->\n(.*?)<!-- \1:end -->", re.S)


def rendered(manifest):
    return {key: (f"<!-- generated by scripts/docs_tables.py write: do not edit by hand -->\n"
                  f"{make(manifest).rstrip()}\n")
            for key, make in BLOCKS.items()}


def documents():
    return [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))


def blocks_of(text):
    return {m.group(1): m.group(2) for m in MARKER.finditer(text)}


def replace(text, name, body):
    begin, end = f"<!-- {name}:begin -->\n", f"<!-- {name}:end -->"
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    return head + begin + body + end + tail


def problems(manifest, fix):
    """What differs from the generated text; with fix, the documents are rewritten instead."""
    found = []
    want = rendered(manifest)
    for doc in documents():
        rel = doc.relative_to(ROOT).as_posix()
        text = doc.read_text()
        have = blocks_of(text)
        for name in sorted(have):
            if (rel, name) not in want:
                found.append(f"{rel}: block `{name}` has no generator in scripts/docs_tables.py")
        new = text
        for (path, name), body in want.items():
            if path != rel:
                continue
            if name not in have:
                found.append(f"{rel}: block `{name}` is missing (its markers are not there)")
            elif have[name] != body:
                found.append(f"{rel}: block `{name}` differs from what `write` produces")
                new = replace(new, name, body)
        if fix and new != text:
            doc.write_text(new)
    return found


def plotting_python():
    """A Python with matplotlib: this one, Debian's, or build/venv's."""
    for python in (sys.executable, "/usr/bin/python3", str(ROOT / "build" / "venv" / "bin" / "python3")):
        if os.path.exists(python) and subprocess.run(
                [python, "-c", "import matplotlib"], capture_output=True).returncode == 0:
            return python
    sys.exit("docs_tables: no Python with matplotlib for the pictures (--no-pictures skips them)")


def pictures(manifest):
    cost = manifest.get("accuracy_cost")
    if cost and existing(cost["bench"], "the accuracy-cost plot"):
        subprocess.run([plotting_python(), str(ROOT / "bench" / "plot_accuracy_cost.py"),
                        cost["bench"], "-o", cost["png"]], cwd=ROOT, check=True,
                       stdout=subprocess.DEVNULL)
        print(f"docs_tables: wrote {cost['png']} and its table from {cost['bench']}")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("verb", choices=["write", "check"])
    p.add_argument("--no-pictures", action="store_true", help="write: leave docs/images alone")
    args = p.parse_args()
    manifest = read_json(MANIFEST.relative_to(ROOT))
    found = problems(manifest, fix=args.verb == "write")
    if args.verb == "check":
        for line in found:
            print(f"docs_tables: {line}", file=sys.stderr)
        if found:
            print("docs_tables: run `scripts/docs_tables.py write`", file=sys.stderr)
        return 1 if found else 0
    for line in found:
        if "differs" not in line:
            print(f"docs_tables: {line}", file=sys.stderr)
    if not args.no_pictures:
        pictures(manifest)
    return 1 if any("differs" not in line for line in found) else 0


if __name__ == "__main__":
    sys.exit(main())
