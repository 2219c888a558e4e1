#!/usr/bin/python3
"""Accuracy against cost of every refract kernel variant, from refract-bench's --json output.

Draws max angle error (radians, log scale) against kernel-only Mrays/s at one batch size
(default 2^24 rays), marks the Pareto front (no other variant is both faster and more accurate),
writes a PNG, and prints the same data as a markdown table.

    /usr/bin/python3 bench/plot_accuracy_cost.py bench.json -o accuracy_cost.png [--log2 24]
        [--end-to-end] [--triad rounds|start]

Variants whose max_angle_error is null (a bench built without the exact reference) are listed in
the table and drawn on a separate strip at the bottom of the plot.
"""
import argparse
import json
import math
import sys


def load(path, log2, speed_key):
    with open(path, encoding="utf-8") as f:
        doc = json.load(f)
    records = doc["records"] if isinstance(doc, dict) else doc
    rows = []
    for r in records:
        if r.get("kind") != "kernel" or r.get("log2_rays") != log2:
            continue
        speed = r.get(speed_key)
        if speed is None:
            continue
        rows.append({
            "name": r["name"],
            "method": r["method"],
            "form": r["form"],
            "precision": r["precision"],
            "layout": r["layout"],
            "rays_per_item": r["rays_per_item"],
            "speed": speed,
            "fraction": r.get("roofline_fraction" if speed_key == "mrays_per_s"
                              else "end_to_end_roofline_fraction"),
            "gbytes_per_s": r.get("gbytes_per_s" if speed_key == "mrays_per_s"
                                  else "end_to_end_gbytes_per_s"),
            "error": r.get("max_angle_error"),
            "error_eps": r.get("max_angle_error_eps"),
        })
    return doc.get("meta", {}) if isinstance(doc, dict) else {}, rows


def pareto(rows):
    """Indices of rows on the front: faster than every row at least as accurate."""
    measured = [i for i, r in enumerate(rows) if r["error"] is not None]
    # Fastest first; a row is on the front if its error is below every faster row's error.
    measured.sort(key=lambda i: (-rows[i]["speed"], rows[i]["error"]))
    front, best_error = set(), math.inf
    for i in measured:
        if rows[i]["error"] < best_error:
            front.add(i)
            best_error = rows[i]["error"]
    return front


def markdown(rows, front, log2, speed_label):
    out = [f"| variant | {speed_label} at 2^{log2} | of triad | max angle error (rad) | (eps) | Pareto |",
           "|---|---:|---:|---:|---:|:-:|"]
    order = sorted(range(len(rows)), key=lambda i: -rows[i]["speed"])
    for i in order:
        r = rows[i]
        err = "n/a" if r["error"] is None else f"{r['error']:.3e}"
        eps = "n/a" if r["error_eps"] is None else f"{r['error_eps']:.2f}"
        frac = "n/a" if r["fraction"] is None else f"{r['fraction']:.2f}"
        out.append(f"| {r['name']} | {r['speed']:.0f} | {frac} | {err} | {eps} | "
                   f"{'yes' if i in front else ''} |")
    return "\n".join(out)


def plot(rows, front, meta, log2, speed_label, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(10, 6.5))
    markers = {"packed": "o", "xyzw": "s", "planar": "^", "half": "D", "oct32": "v"}
    colours = {"float-fast": "tab:red", "float": "tab:blue", "float-correct": "tab:green",
               "mixed": "tab:purple", "double": "tab:brown"}
    measured = [r["error"] for r in rows if r["error"] is not None and r["error"] > 0]
    floor = min(measured) / 10 if measured else 1e-8
    for i, r in enumerate(rows):
        y = r["error"] if r["error"] is not None and r["error"] > 0 else floor
        colour = colours.get(r["precision"], "black")
        ax.scatter(r["speed"], y, marker=markers.get(r["layout"], "P"), edgecolors=colour,
                   facecolors="none" if r["form"] == "textbook" else colour,
                   s=70 if i in front else 35, linewidths=1.2, zorder=3)
    ordered = sorted(front, key=lambda i: rows[i]["speed"])
    if ordered:
        ax.step([rows[i]["speed"] for i in ordered], [rows[i]["error"] for i in ordered],
                where="post", color="gray", linestyle="--", zorder=2, label="Pareto front")
        # Staggered labels: front points often sit close together.
        for j, i in enumerate(ordered):
            ax.annotate(rows[i]["name"], (rows[i]["speed"], rows[i]["error"]),
                        textcoords="offset points", xytext=(-6, 6 + 11 * (j % 3)), fontsize=7,
                        ha="right", arrowprops={"arrowstyle": "-", "color": "gray", "lw": 0.5})
    ax.set_yscale("log")
    ax.set_xlabel(f"{speed_label} at 2^{log2} rays")
    ax.set_ylabel("max angle error, radians (standard workload)")
    device = meta.get("device_name", "")
    ax.set_title(f"refract: accuracy against cost, {device}".strip(", "))
    from matplotlib.lines import Line2D
    handles = [Line2D([], [], marker=m, linestyle="", color="black", label=l)
               for l, m in markers.items()]
    handles += [Line2D([], [], marker="o", linestyle="", color=c, label=p)
                for p, c in colours.items()]
    handles += [Line2D([], [], marker="o", linestyle="", color="black", markerfacecolor="none",
                       label="textbook form (hollow)")]
    if ordered:
        handles.append(Line2D([], [], color="gray", linestyle="--", label="Pareto front"))
    if any(r["error"] is None for r in rows):
        ax.axhline(floor, color="lightgray", linewidth=0.8)
        ax.text(ax.get_xlim()[0], floor, " error not measured", fontsize=7, va="bottom")
    ax.legend(handles=handles, fontsize=7, loc="best")
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("json", help="refract-bench --json output")
    p.add_argument("-o", "--output", default="accuracy_cost.png", help="PNG to write")
    p.add_argument("--log2", type=int, default=24, help="batch size, log2 rays (default 24)")
    p.add_argument("--end-to-end", action="store_true",
                   help="use end-to-end Mrays/s instead of kernel-only")
    p.add_argument("--triad", choices=["rounds", "start"], default="rounds",
                   help="fraction of the triad measured in the same rounds (default) or at the "
                        "start of the run (meta.roofline_triad_gbytes_per_s)")
    args = p.parse_args()
    speed_key = "end_to_end_mrays_per_s" if args.end_to_end else "mrays_per_s"
    speed_label = "end-to-end Mrays/s" if args.end_to_end else "kernel-only Mrays/s"
    meta, rows = load(args.json, args.log2, speed_key)
    if not rows:
        sys.exit(f"{args.json}: no kernel records at 2^{args.log2} rays "
                 "(run refract-bench with that size in --sizes)")
    if args.triad == "start":
        triad = meta.get("roofline_triad_gbytes_per_s")
        for r in rows:
            r["fraction"] = (None if not triad or r["gbytes_per_s"] is None
                             else r["gbytes_per_s"] / triad)
    front = pareto(rows)
    plot(rows, front, meta, args.log2, speed_label, args.output)
    print(markdown(rows, front, args.log2, speed_label))
    print(f"\nwrote {args.output}", file=sys.stderr)


if __name__ == "__main__":
    main()
