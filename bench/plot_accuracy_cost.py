#!/usr/bin/python3
"""What accuracy costs in time, per refract kernel variant, from refract-bench's --json output.

Two panels share the speed axis (kernel-only Mrays/s at the largest batch size run, default; a
horizontal bar spans the fastest and slowest sample):
  top:    max angle error on the standard workload (random rays; every form within ~2 ulp),
  bottom: worst angle error / (u (1 + kappa)) over the hard-case families (grazing, eta near 1,
          critical angle, ...: where textbook and stable forms part; kappa is the conditioning of
          refraction at each ray, u the storage's unit roundoff).
Marker = method, colour = precision tier, filled = stable form, hollow = textbook form; the tag
beside each point is its layout, rays per work-item and stores (above 40 variants: one column per
layout, marker size = rays per work-item, a letter for forced stores). Points no other variant
beats in both speed and that panel's error (the Pareto front) are labelled by name.

Writes the PNG and, next to it (same name, .md), a markdown table of the same data with the cost
of stability per method: stable over textbook kernel time for the same method, precision, layout,
rays per work-item and stores, in cache (the smallest size run >= 2^16) and at the largest size.
The table is printed too.

    /usr/bin/python3 bench/plot_accuracy_cost.py bench.json -o accuracy_cost.png [--log2 24]
        [--cache-log2 16] [--end-to-end]
"""
import argparse
import json
import math
import os
import sys
import tempfile

METHOD_MARKERS = {"heckbert": "o", "whitted": "s", "other": "^"}
PRECISION_COLOURS = {"float-fast": "tab:red", "float": "tab:blue", "float-correct": "tab:green",
                     "mixed": "tab:purple", "double": "tab:brown"}
LAYOUT_TAGS = {"planar": "pl", "packed": "pk", "xyzw": "xw", "half": "h", "oct32": "oct"}
STORE_TAGS = {"auto": "", "always": "s", "never": "c"}
STORE_WORDS = {"auto": "the library's stores", "always": "streamed stores",
               "never": "cached stores"}


class InputError(Exception):
    """The JSON lacks something the plot needs; the message says what."""


def fail(message):
    sys.exit(f"plot_accuracy_cost.py: {message}")


def load(path):
    try:
        with open(path, encoding="utf-8") as f:
            doc = json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        raise InputError(f"cannot read {path}: {e}") from e
    if not isinstance(doc, dict) or not isinstance(doc.get("records"), list):
        raise InputError(f"{path} is not refract-bench --json output (no \"records\" list)")
    kernels = [r for r in doc["records"]
               if isinstance(r, dict) and r.get("kind") == "kernel"
               and isinstance(r.get("log2_rays"), int)]
    if not kernels:
        raise InputError(f"{path} has no kernel records (was it run with --no-kernel?)")
    return doc.get("meta", {}), kernels, doc["records"]


def number(r, key):
    v = r.get(key)
    return v if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) \
        else None


def rows_at(kernels, log2, speed_prefix):
    """One row per variant measured at 2^log2 rays."""
    rows = []
    time_key = "kernel" if speed_prefix == "" else "end_to_end"
    for r in kernels:
        if r["log2_rays"] != log2:
            continue
        speed = number(r, speed_prefix + "mrays_per_s")
        if speed is None:
            continue
        n = r.get("n_rays") or 2 ** log2
        t_min, t_max = number(r, time_key + "_min_s"), number(r, time_key + "_max_s")
        rows.append({
            "name": r["name"], "method": r.get("method"), "form": r.get("form"),
            "precision": r.get("precision"), "layout": r.get("layout"),
            "rays_per_item": r.get("rays_per_item"), "streaming": r.get("streaming") or "auto",
            "speed": speed,
            "speed_lo": n / t_max / 1e6 if t_max else speed,
            "speed_hi": n / t_min / 1e6 if t_min else speed,
            "standard": number(r, "max_angle_error"),
            "standard_eps": number(r, "max_angle_error_eps"),
            "hard": number(r, "hard_max_conditioned_error"),
            "hard_family": r.get("hard_worst_family") or "",
            "bound": number(r, "hard_conditioned_bound"),
            "hard_bad": sum(r.get(k) or 0 for k in
                            ("hard_nan_count", "hard_tir_misclassified", "hard_side_errors")),
            "hard_nan": r.get("hard_nan_count") or 0,
            "hard_tir": r.get("hard_tir_misclassified") or 0,
            "hard_side": r.get("hard_side_errors") or 0,
            "kernel_s": number(r, "kernel_s"),
        })
    return rows


def check_accuracy_fields(kernels, path):
    missing = [k for k in ("max_angle_error", "hard_max_conditioned_error")
               if not any(k in r for r in kernels)]
    if missing:
        raise InputError(
            f"{path}: the kernel records have no {' or '.join(missing)} field: the plot needs a "
            "refract-bench built from this tree (hard-case accuracy per variant), run without "
            "--no-accuracy and with --hard-case-rays > 0")
    for k, why in (("max_angle_error", "run with --no-accuracy?"),
                   ("hard_max_conditioned_error", "run with --no-accuracy or --hard-case-rays 0?")):
        if not any(number(r, k) is not None for r in kernels):
            raise InputError(f"{path}: every kernel record has {k} = null ({why}): that panel "
                             "would be empty")


def pareto(rows, key):
    """Indices of rows on the front of (speed up, rows[key] down): no row is at least as fast and
    at least as accurate and strictly better in one of them."""
    measured = [i for i, r in enumerate(rows) if r[key] is not None]
    front = set()
    for i in measured:
        a = rows[i]
        dominated = any(
            rows[j]["speed"] >= a["speed"] and rows[j][key] <= a[key]
            and (rows[j]["speed"] > a["speed"] or rows[j][key] < a[key])
            for j in measured if j != i)
        if not dominated:
            front.add(i)
    return front


def tag(r):
    """Layout, rays per work-item and stores, short: 'pl16', 'pk16', 'h16', 'pl16c'."""
    return (LAYOUT_TAGS.get(r["layout"], r["layout"] or "?") + str(r["rays_per_item"])
            + STORE_TAGS.get(r["streaming"], "?"))


def fmt_speed(r):
    return f"{r['speed']:.0f} [{r['speed_lo']:.0f}–{r['speed_hi']:.0f}]"


def fmt(v, spec):
    return "n/a" if v is None else format(v, spec)


def stability_cost(kernels, sizes, speed_prefix):
    """Stable/textbook time ratio per (method, precision, layout, r, stores) at each size."""
    time_key = "kernel" if speed_prefix == "" else "end_to_end"
    by = {}
    for r in kernels:
        t = number(r, time_key + "_s")
        if t is None or r["log2_rays"] not in sizes:
            continue
        key = (r.get("method"), r.get("precision"), r.get("layout"), r.get("rays_per_item"),
               r.get("streaming") or "auto")
        by.setdefault(key, {}).setdefault(r["log2_rays"], {})[r.get("form")] = (
            t, number(r, time_key + "_min_s") or t, number(r, time_key + "_max_s") or t)
    out = []
    for key, per_size in by.items():
        cells = {}
        for s in sizes:
            forms = per_size.get(s, {})
            if "stable" in forms and "textbook" in forms:
                st, tb = forms["stable"], forms["textbook"]
                # The range pairs the extremes: the fastest stable sample against the slowest
                # textbook one and the other way round, so noise shows as a wide range.
                cells[s] = (st[0] / tb[0], st[1] / tb[2], st[2] / tb[1])
        if cells:
            out.append((key, cells))
    out.sort(key=lambda kc: (list(METHOD_MARKERS).index(kc[0][0])
                             if kc[0][0] in METHOD_MARKERS else 9,
                             list(PRECISION_COLOURS).index(kc[0][1])
                             if kc[0][1] in PRECISION_COLOURS else 9, str(kc[0][2:])))
    return out


def markdown(rows, fronts, log2, speed_label, costs, cost_sizes, meta, command):
    lines = [f"# What accuracy costs: refract kernel variants at 2^{log2} rays", ""]
    if meta.get("device_name") or meta.get("command_line"):
        lines.append(f"Device: {meta.get('device', meta.get('device_name', '?'))}.  ")
        lines.append(f"Bench: `{meta.get('command_line', '?')}`.  ")
    lines.append(f"Plot and table: `{command}`.")
    lines.append("")
    lines.append(
        "Standard error: max angle error (radians) on the standard workload. Hard cases: worst "
        "angle error / (u (1 + kappa)) over the hard-case families (family in brackets; "
        "those within the variant's contract: every family for a stable form, unit I and N for a "
        "textbook one); the tests' bound for a "
        "stable form of that tier beside it. Pareto: not beaten in both speed and that error by "
        "another variant (std = standard workload panel, hard = hard-case panel). "
        f"{speed_label}: median [slowest–fastest sample].")
    lines.append("")
    lines.append(f"| variant | {speed_label} at 2^{log2} | standard error (rad) | "
                 "hard cases / (u(1+κ)) | bound | NaN / TIR miss / wrong side | Pareto front |")
    lines.append("|---|---:|---:|---:|---:|---:|:-:|")
    for i in sorted(range(len(rows)), key=lambda i: -rows[i]["speed"]):
        r = rows[i]
        hard = "n/a" if r["hard"] is None else f"{r['hard']:.3g} ({r['hard_family']})"
        bad = f"{r['hard_nan']} / {r['hard_tir']} / {r['hard_side']}" if r["hard"] is not None \
            else "n/a"
        on = ", ".join(n for n, f in (("std", fronts["standard"]), ("hard", fronts["hard"]))
                       if i in f)
        lines.append(f"| {r['name']} | {fmt_speed(r)} | {fmt(r['standard'], '.3e')} | {hard} | "
                     f"{fmt(r['bound'], 'g')} | {bad} | {on} |")
    lines.append("")
    lines.append("## Cost of stability per method")
    lines.append("")
    if not costs:
        lines.append("No variant was run in both forms with everything else equal: no ratio.")
    else:
        lines.append(
            "Stable over textbook kernel time (above 1: stability costs time), same method, "
            "precision, layout, rays per work-item and stores; median ratio [range pairing the "
            "extreme samples].")
        lines.append("")
        head = " | ".join(f"stable/textbook at 2^{s}" + (" (in cache)" if s == cost_sizes[0]
                                                         and len(cost_sizes) > 1 else "")
                          for s in cost_sizes)
        lines.append(f"| method | precision | layout, r, stores | {head} |")
        lines.append("|---|---|---|" + "---:|" * len(cost_sizes))
        for (m, p, l, rpi, st), cells in costs:
            vals = " | ".join(
                f"{cells[s][0]:.2f} [{cells[s][1]:.2f}–{cells[s][2]:.2f}]" if s in cells
                else "n/a" for s in cost_sizes)
            lines.append(f"| {m} | {p} | {l} r{rpi}, {STORE_WORDS.get(st, st)} | {vals} |")
    return "\n".join(lines) + "\n"


def use_log(values):
    """Log scale where the values span more than a factor of 20 (else it only squeezes them)."""
    v = [x for x in values if x is not None and x > 0]
    return len(v) > 1 and max(v) / min(v) > 20


def place_labels(ax, renderer, items, taken, fontsize):
    """Greedy placement: each (x, y, text, colour, leader) goes to the nearest of many offsets around its
    point whose text box overlaps no box placed before (the points' own boxes included) and stays
    inside the axes; the last resort is the nearest offset. Far labels, and those asking for one
    (names: a name must point at its point unambiguously), get a leader line."""
    offsets = sorted(((dx, dy) for dx in (8, -8, 30, -30, 60, -60)
                      for dy in range(-150, 151, 12)),
                     key=lambda o: abs(o[0]) / 2 + abs(o[1] - 2))
    frame = ax.get_window_extent(renderer)
    for x, y, text, colour, wants_leader in items:
        chosen = offsets[0]
        for dx, dy in offsets:
            a = ax.annotate(text, (x, y), textcoords="offset points", xytext=(dx, dy),
                            fontsize=fontsize, ha="left" if dx > 0 else "right", va="bottom")
            a.draw(renderer)  # an annotation has no extent before it is drawn once
            box = a.get_window_extent(renderer).expanded(1.04, 1.15)
            a.remove()
            if frame.contains(box.x0, box.y0) and frame.contains(box.x1, box.y1) and \
                    not any(box.overlaps(t) for t in taken):
                chosen = (dx, dy)
                break
        dx, dy = chosen
        leader = wants_leader or abs(dy) > 14 or abs(dx) > 8
        a = ax.annotate(text, (x, y), textcoords="offset points", xytext=(dx, dy),
                        fontsize=fontsize, color=colour, ha="left" if dx > 0 else "right",
                        va="bottom", zorder=5,
                        arrowprops={"arrowstyle": "-", "color": "0.6", "lw": 0.4, "shrinkA": 0,
                                    "shrinkB": 3} if leader else None)
        a.draw(renderer)
        t = ax.annotate(text, (x, y), textcoords="offset points", xytext=(dx, dy),
                        fontsize=fontsize, ha="left" if dx > 0 else "right", va="bottom")
        t.draw(renderer)
        taken.append(t.get_window_extent(renderer).expanded(1.04, 1.15))
        t.remove()


def plot(rows, fronts, meta, log2, speed_label, path, peers):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    from matplotlib.transforms import Bbox

    panels = [("standard", "max angle error, radians\n(standard workload: random rays)"),
              ("hard", "worst angle error / (u (1 + κ))\n(hard-case families)")]
    # Up to 40 variants: one column, a tag beside each point for its layout, rays per work-item
    # and stores. Beyond, tags would bury the points: one column per layout instead, marker size
    # for the rays per work-item, a letter only for forced stores.
    many = len(rows) > 40
    facets = [None]
    if many:
        facets = [l for l in LAYOUT_TAGS if any(r["layout"] == l for r in rows)]
        facets += sorted({r["layout"] for r in rows} - set(facets))
    width = 11.5 if len(facets) == 1 else 3.6 * len(facets) + 3.2
    fig, axes = plt.subplots(2, len(facets), figsize=(width, 10), sharex=True, sharey="row",
                             squeeze=False)
    legend_x = 1 - 2.6 / width
    sizes = {1: 22, 4: 40, 8: 62, 16: 90}
    # The most common layout/rays/stores goes untagged (the legend says which): a spread varies
    # one thing at a time, so most points share it and their tags would only crowd the others.
    tags = [tag(r) for r in rows]
    common = max(set(tags), key=tags.count)
    common_row = rows[tags.index(common)]
    members = [[i for i, r in enumerate(rows) if f is None or r["layout"] == f] for f in facets]
    speeds = [v for r in rows for v in (r["speed_lo"], r["speed_hi"])]
    for row, (key, ylabel) in enumerate(panels):
        all_vals = [r[key] for r in rows if r[key] is not None and r[key] > 0]
        log_y = use_log(all_vals)
        for col, facet in enumerate(facets):
            ax = axes[row][col]
            drawn = [rows[i] for i in members[col] if rows[i][key] is not None and rows[i][key] > 0]
            for r in drawn:
                colour = PRECISION_COLOURS.get(r["precision"], "black")
                ax.errorbar(r["speed"], r[key],
                            xerr=[[r["speed"] - r["speed_lo"]], [r["speed_hi"] - r["speed"]]],
                            fmt="none", ecolor=colour, elinewidth=0.8, alpha=0.5, capsize=2,
                            zorder=2)
                ax.scatter(r["speed"], r[key], marker=METHOD_MARKERS.get(r["method"], "P"),
                           edgecolors=colour, linewidths=1.4, zorder=3,
                           s=sizes.get(r["rays_per_item"], 60) if many else 60,
                           facecolors="none" if r["form"] == "textbook" else colour)
                if key == "hard" and r["hard_bad"]:
                    ax.scatter(r["speed"], r[key], marker="x", color="black", s=18,
                               linewidths=0.9, zorder=4)
            front = sorted((i for i in fronts[key] if i in members[col]
                            and rows[i][key] is not None and rows[i][key] > 0),
                           key=lambda i: rows[i]["speed"])
            if len(front) > 1 and not many:
                ax.step([rows[i]["speed"] for i in front], [rows[i][key] for i in front],
                        where="pre", color="0.5", linestyle="--", linewidth=0.9, zorder=1)
            if many:  # the front spans the columns: ring its points instead of a staircase
                ax.scatter([rows[i]["speed"] for i in front], [rows[i][key] for i in front],
                           marker="o", s=260, facecolors="none", edgecolors="0.4",
                           linewidths=0.8, zorder=2)
            if log_y:
                ax.set_yscale("log")
            if key == "hard":
                bounds = sorted({r["bound"] for r in rows if r["bound"]})
                if bounds:
                    ax.axhspan(min(all_vals) / 10 if log_y else 0, bounds[-1], color="tab:green",
                               alpha=0.07, zorder=0)
            ax.grid(True, which="major", alpha=0.3)
            if peers:
                ax.axvline(peers[1], color="0.3", linestyle=":", linewidth=1, zorder=1)
            if facet is not None and row == 0:
                ax.set_title(facet, fontsize=10, fontweight="bold")
        axes[row][0].set_ylabel(ylabel)
        if log_y and all_vals:
            axes[row][0].set_ylim(min(all_vals) / 4, max(all_vals) * 6)
    for ax in axes[1]:
        if use_log(speeds):
            ax.set_xscale("log")
        else:
            span = max(speeds) - min(speeds)
            ax.set_xlim(max(0, min(speeds) - 0.08 * span), max(speeds) + 0.22 * span)
        ax.set_xlabel(f"{speed_label} at 2^{log2} rays" if many else
                      f"{speed_label} at 2^{log2} rays (bar: slowest to fastest sample)")
    device = meta.get("device_name", "")
    fig.suptitle(f"refract: what accuracy costs in time — {len(rows)} variants, {device}".strip(),
                 fontsize=12)
    if not many:
        axes[0][0].set_title("standard workload: random rays, where textbook and stable forms "
                             "coincide", fontsize=9, loc="left")
        axes[1][0].set_title("hard-case families (grazing, η ≈ 1, critical angle, …): where the "
                             "forms part; κ: conditioning at the ray, u: unit roundoff",
                             fontsize=9, loc="left")

    # Labels after the scales are final: names on the Pareto front, tags elsewhere.
    fig.tight_layout(rect=(0, 0, legend_x, 0.97), h_pad=1.5)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for row, (key, _) in enumerate(panels):
        for col in range(len(facets)):
            ax = axes[row][col]
            taken = []
            for i in members[col]:
                r = rows[i]
                if r[key] is not None and r[key] > 0:
                    x, y = ax.transData.transform((r["speed"], r[key]))
                    taken.append(Bbox([[x - 5, y - 5], [x + 5, y + 5]]))
            front = sorted((i for i in fronts[key] if i in members[col]),
                           key=lambda i: -rows[i]["speed"])
            items = [(rows[i]["speed"], rows[i][key], rows[i]["name"], "black", True)
                     for i in front if rows[i][key] is not None and rows[i][key] > 0]
            for i in members[col]:
                r = rows[i]
                if i in fronts[key] or r[key] is None or r[key] <= 0:
                    continue
                text = STORE_TAGS.get(r["streaming"], "?") if many else tag(r)
                if text and (many or text != common):
                    items.append((r["speed"], r[key], text, "0.35", False))
            place_labels(ax, renderer, items, taken, 6 if many else 7)
        # Which way is better: towards the lower right.
        axes[row][-1].annotate("better:\nfaster, more accurate", xy=(0.985, 0.04),
                               xytext=(0.87, 0.2), xycoords="axes fraction", fontsize=8,
                               color="0.3", ha="center",
                               arrowprops={"arrowstyle": "->", "color": "0.3", "lw": 1.2})

    # The legend lists only what is drawn.
    present = {k: {r[k] for r in rows} for k in ("method", "precision", "form", "layout",
                                                  "streaming", "rays_per_item")}
    handles = [Line2D([], [], linestyle="", label="marker: method")]
    handles += [Line2D([], [], marker=m, linestyle="", color="black", label=f"  {name}")
                for name, m in METHOD_MARKERS.items() if name in present["method"]]
    handles += [Line2D([], [], linestyle="", label="colour: precision tier")]
    handles += [Line2D([], [], marker="o", linestyle="", color=c, label=f"  {p}")
                for p, c in PRECISION_COLOURS.items() if p in present["precision"]]
    handles += [Line2D([], [], linestyle="", label="fill: form")]
    if "stable" in present["form"]:
        handles.append(Line2D([], [], marker="o", linestyle="", color="0.3", label="  stable"))
    if "textbook" in present["form"]:
        handles.append(Line2D([], [], marker="o", linestyle="", color="0.3",
                              markerfacecolor="none", label="  textbook (hollow)"))
    layouts = [f"{LAYOUT_TAGS.get(l, l)} {l}" for l in LAYOUT_TAGS if l in present["layout"]]
    stores = [f"{STORE_TAGS[s]} {STORE_WORDS[s]}" for s in ("always", "never")
              if s in present["streaming"]]
    rpis = sorted(present["rays_per_item"])
    tag_lines = ["tag: layout, rays/item, stores"] + [f"  {x}" for x in layouts] + \
        [f"  digits: rays/work-item ({', '.join(map(str, rpis))})"] + \
        [f"  {x}" for x in stores] + \
        (["  no letter: the library's stores"] if len(present["streaming"]) > 1 else []) + \
        [f"  no tag: {common} = {common_row['layout']}, r{common_row['rays_per_item']},",
         f"    {STORE_WORDS.get(common_row['streaming'], common_row['streaming'])}"]
    if many:
        handles += [Line2D([], [], linestyle="", label="column: layout")]
        handles += [Line2D([], [], linestyle="", label="size: rays per work-item")]
        handles += [Line2D([], [], marker="o", linestyle="", color="0.3",
                           markersize=math.sqrt(sizes.get(n, 60)), label=f"  {n}") for n in rpis]
        if stores:
            handles += [Line2D([], [], linestyle="", label="letter: stores")]
            handles += [Line2D([], [], linestyle="", label=f"  {x}") for x in stores]
            handles += [Line2D([], [], linestyle="", label="  none: the library's stores")]
        handles.append(Line2D([], [], marker="o", linestyle="", color="0.4", markersize=15,
                              markerfacecolor="none", label="Pareto front over all\nlayouts "
                                                             "(named)"))
    else:
        handles += [Line2D([], [], linestyle="", label=t) for t in tag_lines]
        handles.append(Line2D([], [], color="0.5", linestyle="--",
                              label="Pareto front (labelled)"))
    handles.append(Line2D([], [], color="0.5", marker="|", markersize=8, linestyle="-",
                          linewidth=0.8, label="slowest–fastest sample"))
    if any(r["hard_bad"] for r in rows if r["hard"] is not None):
        handles.append(Line2D([], [], marker="x", linestyle="", color="black",
                              label="NaN, TIR miss or wrong side\non the hard cases"))
    bounds = sorted({r["bound"] for r in rows if r["bound"]})
    if bounds:
        b = f"{bounds[0]:g}" if len(bounds) == 1 else f"{bounds[0]:g}–{bounds[-1]:g}"
        handles.append(Patch(color="tab:green", alpha=0.15,
                             label=f"tests' bound for stable forms\n(≤ {b} u(1+κ) by tier)"))
    if peers:
        handles.append(Line2D([], [], color="0.3", linestyle=":",
                              label=f"fastest C++ peer: {peers[0]},\n{peers[1]:.0f} Mrays/s "
                                    "(host loop)"))
    leg = fig.legend(handles=handles, loc="upper left", bbox_to_anchor=(legend_x, 0.93),
                     fontsize=8, frameon=False, handlelength=1.5)
    for text, h in zip(leg.get_texts(), handles):
        if isinstance(h, Line2D) and h.get_marker() in ("None", None, "") and \
                h.get_linestyle() in ("None", "", " ") and not text.get_text().startswith("  "):
            text.set_fontweight("bold")

    # A half-written PNG must never replace a good one: write beside it, then rename.
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(suffix=".png", prefix=".accuracy_cost.", dir=directory)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=110)
        publish(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    plt.close(fig)


def publish(tmp, path):
    """Gives the finished temporary file the mode a plain open() would and renames it into place
    (mkstemp makes it private)."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    os.replace(tmp, path)


def write_text(path, text):
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(suffix=".md", prefix=".accuracy_cost.", dir=directory)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        publish(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def fastest_peer(doc_records, log2):
    best = None
    for r in doc_records:
        if isinstance(r, dict) and r.get("kind") == "peer" and r.get("log2_rays") == log2 \
                and number(r, "mrays_per_s"):
            if best is None or r["mrays_per_s"] > best[1]:
                best = (r["name"], r["mrays_per_s"])
    return best


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("json", help="refract-bench --json output")
    p.add_argument("-o", "--output", default="accuracy_cost.png",
                   help="PNG to write; the table goes next to it with .md")
    p.add_argument("--log2", type=int, help="batch size of the speed axis, log2 rays "
                   "(default: the largest size run)")
    p.add_argument("--cache-log2", type=int, help="in-cache size of the stability cost "
                   "(default: the smallest size run >= 2^16)")
    p.add_argument("--end-to-end", action="store_true",
                   help="use end-to-end Mrays/s (host arrays) instead of kernel-only")
    p.add_argument("--no-peer", action="store_true", help="do not draw the fastest C++ peer")
    args = p.parse_args()
    speed_prefix = "end_to_end_" if args.end_to_end else ""
    speed_label = "end-to-end Mrays/s" if args.end_to_end else "kernel-only Mrays/s"
    try:
        meta, kernels, records = load(args.json)
        check_accuracy_fields(kernels, args.json)
        sizes = sorted({r["log2_rays"] for r in kernels})
        log2 = args.log2 if args.log2 is not None else sizes[-1]
        rows = rows_at(kernels, log2, speed_prefix)
        if not rows:
            raise InputError(f"{args.json}: no kernel record at 2^{log2} rays has "
                             f"{speed_prefix}mrays_per_s (sizes run: "
                             f"{', '.join(f'2^{s}' for s in sizes)})")
        if not any(r["standard"] is not None for r in rows) or \
                not any(r["hard"] is not None for r in rows):
            raise InputError(f"{args.json}: no variant at 2^{log2} rays has both accuracy "
                             "figures (max_angle_error, hard_max_conditioned_error)")
        out_dir = os.path.dirname(os.path.abspath(args.output))
        if not os.path.isdir(out_dir):
            raise InputError(f"the output folder {out_dir} does not exist")
    except InputError as e:
        fail(str(e))
    cache = args.cache_log2 if args.cache_log2 is not None else \
        next((s for s in sizes if s >= 16), sizes[0])
    cost_sizes = sorted({cache, log2})
    fronts = {"standard": pareto(rows, "standard"), "hard": pareto(rows, "hard")}
    costs = stability_cost(kernels, cost_sizes, speed_prefix)
    peers = None if args.no_peer or args.end_to_end else fastest_peer(records, log2)
    table_path = os.path.splitext(args.output)[0] + ".md"
    command = "/usr/bin/python3 bench/plot_accuracy_cost.py " + " ".join(sys.argv[1:])
    text = markdown(rows, fronts, log2, speed_label, costs, cost_sizes, meta, command)
    plot(rows, fronts, meta, log2, speed_label, args.output, peers)
    write_text(table_path, text)
    print(text)
    print(f"wrote {args.output} and {table_path}", file=sys.stderr)


if __name__ == "__main__":
    main()
