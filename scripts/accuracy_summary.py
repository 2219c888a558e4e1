#!/usr/bin/env python3
"""Summarises `refract accuracy --out-json FILE` (or `refract accuracy --json > FILE`) as
markdown: one row per method x form x precision, worst figures over the hard-case families within
the variant's contract (accuracy::in_contract: the stable forms take I and N of any non-zero
length, so every family counts for them; the textbook forms assume unit I and N, Whitted's unit N
only, so "non-unit", "scaled-incident" and "non-unit-both" count only where that holds). The Snell
residual leaves out "absurd-ratio" (eta (I x N) is a product of 1e20 and 1e-20 there).

    /usr/bin/python3 scripts/accuracy_summary.py FILE.json
"""
import json
import sys

NON_UNIT_INCIDENT = {"non-unit", "scaled-incident", "non-unit-both"}
NON_UNIT_NORMAL = {"non-unit-both"}


def in_contract(method, form, family):
    if form == "stable":
        return True
    if family in NON_UNIT_NORMAL:
        return False
    return family not in NON_UNIT_INCIDENT or method == "whitted"


def summarise(doc):
    """{(method, form, precision): worst figures over the families in the variant's contract}."""
    rows = {}
    for r in doc["rows"]:
        if not r["supported"]:
            continue
        key = (r["method"], r["form"], r["precision"])
        s = rows.setdefault(key, {"kappa": 0.0, "snell": 0.0, "unit": 0.0, "nan": 0, "tir": 0,
                                  "side": 0, "std": None, "worst": "", "bound": None})
        if r["family"] == "standard":
            s["std"] = r["max_angle_error_eps"]
        if not in_contract(r["method"], r["form"], r["family"]):
            continue
        if r["form"] == "stable":
            s["bound"] = r["bound_kappa_normalised"]
        k = r["max_kappa_normalised_error"]
        if k > s["kappa"]:
            s["kappa"], s["worst"] = k, r["family"]
        if r["family"] != "absurd-ratio":
            s["snell"] = max(s["snell"], r["max_snell_residual_eps"])
        s["unit"] = max(s["unit"], r["max_unit_error_eps"])
        s["nan"] += r["nan_count"]
        s["tir"] += r["tir_misclassified"]
        s["side"] += r["side_errors"]
    return rows


def table(doc):
    lines = [f"Device: {doc['device']}; {doc['rays_per_batch']} rays per batch, seed {doc['seed']}.",
             "",
             "| method | form | precision | standard: max angle error (eps) | worst angle error / "
             "(eps (1+kappa)) | on family | C asserted | worst Snell residual (eps) | worst "
             "\\|\\|T\\|-1\\| (eps) | NaN | TIR misclassified | side errors |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for (m, f, p), s in summarise(doc).items():
        std = "—" if s["std"] is None else f"{s['std']:.3g}"
        bound = "—" if s["bound"] is None else f"{s['bound']:.3g}"
        lines.append(f"| {m} | {f} | {p} | {std} | {s['kappa']:.3g} | {s['worst']} | {bound} | "
                     f"{s['snell']:.3g} | {s['unit']:.3g} | {s['nan']} | {s['tir']} | {s['side']} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    with open(sys.argv[1]) as f:
        sys.stdout.write(table(json.load(f)))
