#!/usr/bin/env python3
"""Figures of the surface effects (docs/scenes.md), each computed by the refract CLI.

    python3 scripts/effects_figures.py [--refract build/refract] [--out docs/images]

writes metal_reflectance.png: the catalogue's conductors (Johnson & Christy 1972; Rakic 1995)
behind vacuum, their normal-incidence reflectance over 380-780 nm with n, k interpolated per ray
on the device, and gold's R_s and R_p against the angle of incidence at 550 nm; and
thin_film.png: N-BK7 bare and with a quarter-wave MgF2 (n = 1.38) anti-reflection layer at
normal incidence, and a soap film (n = 1.33 in air) reflectance against wavelength and thickness;
and polarisation.png: the degree of polarisation of R and T for unpolarised light from air onto
glass (n = 1.5) against the angle of incidence (the Stokes outputs, --stokes in); and
soap_film_colour.png: the colour a soap film (n = 1.33 in air) reflects against its thickness,
its reflected spectrum (380-780 nm, normal incidence, D65 light) integrated against the CIE 1931
colour-matching functions and converted to sRGB by colour-science.
Needs numpy and matplotlib (python3-numpy, python3-matplotlib from scripts/setup.sh), and
colour-science in build/venv (pinned by scripts/setup.sh; --venv-python names another Python).
"""
import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

METALS = ["gold", "silver", "copper", "aluminium"]
COLOURS = {"gold": "#c9a227", "silver": "#8a8f98", "copper": "#b8733f", "aluminium": "#4a6fa5"}


def trace(refract, work, scene, incident, wavelength=None, interface=None, stokes=None):
    """Runs `refract trace` on the rays (with each per-ray input given); returns the outputs."""
    work.mkdir(parents=True, exist_ok=True)
    (work / "scene.json").write_text(json.dumps(scene))
    normal = np.tile(np.array([0.0, 0.0, 1.0], dtype=np.float32), (len(incident), 1))
    np.save(work / "incident.npy", incident.astype(np.float32))
    np.save(work / "normal.npy", normal)
    args = [refract, "trace", "--scene", str(work / "scene.json"),
            "--incident", str(work / "incident.npy"), "--normal", str(work / "normal.npy")]
    for flag, name, values, dtype in (("--wavelength", "wavelength", wavelength, np.float32),
                                      ("--interface", "interface", interface, np.int32),
                                      ("--stokes", "stokes", stokes, np.float32)):
        if values is not None:
            np.save(work / f"{name}.npy", values.astype(dtype))
            args += [flag, str(work / f"{name}.npy")]
    out = work / "out"
    subprocess.run(args + ["--out", str(out), "--quiet"], check=True)
    return {name: np.load(out / f"{name}.npy") for name in scene["outputs"]}


def at_angle(degrees):
    th = np.radians(degrees)
    return np.stack([np.sin(th), np.zeros_like(th), -np.cos(th)], axis=1)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--refract", default="build/refract")
    p.add_argument("--out", default="docs/images")
    p.add_argument("--venv-python", default="build/venv/bin/python3",
                   help="a Python with colour-science (the CIE 1931 functions, sRGB)")
    a = p.parse_args()
    scene = {
        "description": "The catalogue's metals behind vacuum.",
        "interfaces": [{"name": m, "outside": "vacuum", "inside": m} for m in METALS],
        "rays": {"sides": "entering", "wavelength_nm": [380, 780]},
        "outputs": ["reflectance", "reflectance_s", "reflectance_p", "status"],
    }
    nm = np.arange(380, 781, 2.0)
    angles = np.arange(0, 90, 0.5)
    # Spectra at normal incidence for every metal, then gold against the angle at 550 nm.
    incident = np.concatenate([at_angle(np.zeros(len(nm)))] * len(METALS) + [at_angle(angles)])
    wavelength = np.concatenate([nm] * len(METALS) + [np.full(len(angles), 550.0)])
    interface = np.concatenate([np.full(len(nm), i) for i in range(len(METALS))] +
                               [np.zeros(len(angles))])
    with tempfile.TemporaryDirectory() as tmp:
        r = trace(a.refract, Path(tmp), scene, incident, wavelength, interface)
    if not np.all(r["status"] == 1):
        sys.exit("expected status 1 (reflected by a conductor) for every ray")
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2))
    for i, m in enumerate(METALS):
        left.plot(nm, r["reflectance"][i * len(nm):(i + 1) * len(nm)], color=COLOURS[m], label=m)
    left.set(xlabel="vacuum wavelength (nm)", ylabel="reflectance at normal incidence",
             title="Catalogue metals in vacuum", ylim=(0, 1))
    left.legend(loc="lower right")
    g = slice(len(METALS) * len(nm), None)
    right.plot(angles, r["reflectance_s"][g], label="R_s", color="#1f77b4")
    right.plot(angles, r["reflectance_p"][g], label="R_p", color="#d62728")
    right.plot(angles, r["reflectance"][g], label="(R_s + R_p)/2", color="black", lw=1)
    right.set(xlabel="angle of incidence (degrees)", ylabel="reflectance",
              title="Gold at 550 nm (principal-angle dip of R_p)", ylim=(0, 1))
    right.legend(loc="lower left")
    fig.tight_layout()
    Path(a.out).mkdir(parents=True, exist_ok=True)
    fig.savefig(Path(a.out) / "metal_reflectance.png", dpi=110)
    # The figures quoted in docs/scenes.md beside the picture.
    for i, m in enumerate(METALS):
        s = r["reflectance"][i * len(nm):(i + 1) * len(nm)]
        print(f"{m}: R(450 nm) = {s[np.searchsorted(nm, 450)]:.4f}, "
              f"R(650 nm) = {s[np.searchsorted(nm, 650)]:.4f}")
    rp = r["reflectance_p"][g]
    print(f"gold at 550 nm: R_p minimum {rp.min():.4f} at {angles[rp.argmin()]:.1f} degrees")
    thin_film(a.refract, a.out)
    polarisation(a.refract, a.out)
    soap_film_colour(a.refract, a.out, a.venv_python)


def polarisation(refract, out):
    """Degree of polarisation of R and T for unpolarised light from air onto glass (n = 1.5)."""
    stokes = [f"stokes_{ray}_s{c}" for ray in ("reflected", "transmitted") for c in range(4)]
    scene = {
        "description": "Air onto glass of index 1.5: unpolarised light in.",
        "materials": {"glass": {"index": 1.5}},
        "interfaces": [{"name": "surface", "outside": "air", "inside": "glass"}],
        "rays": {"sides": "entering"},
        "outputs": stokes + ["reflectance"],
    }
    angles = np.arange(0, 90, 0.25)
    unpolarised = np.tile(np.array([1.0, 0, 0, 0]), (len(angles), 1))
    with tempfile.TemporaryDirectory() as tmp:
        r = trace(refract, Path(tmp), scene, at_angle(angles), stokes=unpolarised)

    def degree(ray):
        s0, s1, s2, s3 = (r[f"stokes_{ray}_s{c}"].astype(np.float64) for c in range(4))
        return np.sqrt(s1 ** 2 + s2 ** 2 + s3 ** 2) / s0

    dop_r, dop_t = degree("reflected"), degree("transmitted")
    brewster = np.degrees(np.arctan(1.5 / 1.000277))  # air's index at the d line
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    ax.plot(angles, dop_r, label="reflected", color="#1f77b4")
    ax.plot(angles, dop_t, label="transmitted", color="#d62728")
    ax.axvline(brewster, color="grey", lw=0.8, ls="--")
    ax.text(brewster + 1, 0.5, f"Brewster {brewster:.1f}°", color="grey")
    ax.set(xlabel="angle of incidence (degrees)", ylabel="degree of polarisation",
           title="Unpolarised light, air onto glass (n = 1.5)", ylim=(0, 1.02))
    ax.legend(loc="upper left")
    fig.tight_layout()
    fig.savefig(Path(out) / "polarisation.png", dpi=110)
    i = dop_r.argmax()
    print(f"air -> glass: reflected degree of polarisation peaks at {dop_r[i]:.7f} at "
          f"{angles[i]:.2f} degrees (Brewster {brewster:.2f}); transmitted at 89.75 degrees "
          f"{dop_t[-1]:.4f}; S0 of R + S0 of T - 1 at most "
          f"{np.abs(r['stokes_reflected_s0'] + r['stokes_transmitted_s0'] - 1).max():.2e}")


def thin_film(refract, out):
    nm = np.arange(400, 701, 2.0)
    thick = np.arange(0, 1001, 10.0)
    scene = {
        "description": "Bare and coated N-BK7, and soap films of many thicknesses, in air.",
        "materials": {"MgF2": 1.38, "soap": 1.33},
        "interfaces": [{"name": "bare", "outside": "air", "inside": "N-BK7"},
                       {"name": "coated", "outside": "air", "inside": "N-BK7",
                        "coating": [{"material": "MgF2", "thickness_nm": 550 / (4 * 1.38)}]}] +
                      [{"name": f"soap{d:g}", "outside": "air", "inside": "air",
                        "coating": [{"material": "soap", "thickness_nm": d}]} for d in thick],
        "rays": {"sides": "entering", "wavelength_nm": [400, 700]},
        "outputs": ["reflectance", "transmittance_s", "status"],
    }
    lens = 2 * len(nm)
    incident = at_angle(np.zeros(lens + len(thick) * len(nm)))
    wavelength = np.concatenate([nm, nm] + [nm] * len(thick))
    interface = np.concatenate([np.zeros(len(nm)), np.ones(len(nm))] +
                               [np.full(len(nm), 2 + j) for j in range(len(thick))])
    with tempfile.TemporaryDirectory() as tmp:
        r = trace(refract, Path(tmp), scene, incident, wavelength, interface)
    if not np.all(r["status"] == 0):
        sys.exit("expected every ray refracted")
    R = r["reflectance"]
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2))
    left.plot(nm, 100 * R[:len(nm)], label="bare N-BK7", color="#555555")
    left.plot(nm, 100 * R[len(nm):lens], label="quarter-wave MgF2 (550 nm)", color="#2b7bba")
    left.set(xlabel="vacuum wavelength (nm)", ylabel="reflectance (%) at normal incidence",
             title="Anti-reflection coating on N-BK7", ylim=(0, 5))
    left.legend(loc="upper right")
    soap = R[lens:].reshape(len(thick), len(nm))
    im = right.imshow(soap.T, origin="lower", aspect="auto", cmap="magma",
                      extent=[thick[0], thick[-1], nm[0], nm[-1]])
    right.set(xlabel="soap film thickness (nm)", ylabel="vacuum wavelength (nm)",
              title="Soap film (n = 1.33) in air: reflectance")
    fig.colorbar(im, ax=right, label="reflectance at normal incidence")
    fig.tight_layout()
    fig.savefig(Path(out) / "thin_film.png", dpi=110)
    i550 = np.searchsorted(nm, 550)
    print(f"N-BK7 at 550 nm: bare R = {R[i550]:.5f}, coated R = {R[len(nm) + i550]:.5f}; "
          f"coated R over 400-700 nm {R[len(nm):lens].min():.5f}-{R[len(nm):lens].max():.5f}")
    print(f"soap film: largest R {soap.max():.4f}, at {thick[soap.max(axis=1).argmax()]:g} nm")


# Run by the venv's Python (colour-science is pinned there, not in Debian's): reflectance
# spectra R (films x wavelengths, at the wavelengths nm) lit by D65 -> CIE 1931 XYZ (Y of the
# white, R = 1, is 1) -> sRGB, encoded with the sRGB transfer function.
XYZ_TO_SRGB = """
import sys
import numpy as np
import colour
nm, R = np.load(sys.argv[1]), np.load(sys.argv[2])
shape = colour.SpectralShape(nm[0], nm[-1], nm[1] - nm[0])
cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().align(shape).values
light = colour.SDS_ILLUMINANTS["D65"].copy().align(shape).values
xyz = (R * light) @ cmfs / (light @ cmfs[:, 1])
scale = float(sys.argv[4])
np.save(sys.argv[3], np.clip(colour.XYZ_to_sRGB(xyz * scale), 0, 1))
print(f"{xyz[:, 1].max():.5f}")
"""


def soap_film_colour(refract, out, venv_python):
    nm = np.arange(380, 781, 5.0)
    thick = np.arange(0, 1501, 5.0)
    scene = {
        "description": "Soap films (n = 1.33) in air, one interface per thickness.",
        "materials": {"soap": 1.33},
        "interfaces": [{"name": f"soap{d:g}", "outside": "air", "inside": "air",
                        "coating": [{"material": "soap", "thickness_nm": d}]} for d in thick],
        "rays": {"sides": "entering", "wavelength_nm": [380, 780]},
        "outputs": ["reflectance", "status"],
    }
    incident = at_angle(np.zeros(len(thick) * len(nm)))
    wavelength = np.tile(nm, len(thick))
    interface = np.repeat(np.arange(len(thick)), len(nm))
    with tempfile.TemporaryDirectory() as tmp:
        r = trace(refract, Path(tmp), scene, incident, wavelength, interface)
        if not np.all(r["status"] == 0):
            sys.exit("expected every ray refracted")
        R = r["reflectance"].reshape(len(thick), len(nm)).astype(np.float64)
        np.save(Path(tmp) / "nm.npy", nm)
        np.save(Path(tmp) / "R.npy", R)
        # Shown 1/max(R) brighter than the film reflects (a film reflects at most 7.7 %), so that
        # the colours are visible; the hues and their order are the film's.
        scale = 1 / R.max()
        done = subprocess.run([venv_python, "-W", "ignore", "-c", XYZ_TO_SRGB,
                               str(Path(tmp) / "nm.npy"), str(Path(tmp) / "R.npy"),
                               str(Path(tmp) / "rgb.npy"), f"{scale:.17g}"],
                              check=True, capture_output=True, text=True)
        rgb = np.load(Path(tmp) / "rgb.npy")
    fig, ax = plt.subplots(figsize=(11, 2.6))
    ax.imshow(np.repeat(rgb[np.newaxis], 40, axis=0), aspect="auto",
              extent=[thick[0], thick[-1], 0, 1])
    ax.set(xlabel="soap film thickness (nm)", yticks=[],
           title=f"Soap film (n = 1.33) in air at normal incidence under D65: reflected colour "
                 f"(CIE 1931, sRGB; shown {scale:.1f}x brighter)")
    fig.tight_layout()
    fig.savefig(Path(out) / "soap_film_colour.png", dpi=110)
    print(f"soap film colour: largest Y {float(done.stdout):.5f} (white = 1); "
          f"shown x{scale:.2f}; {len(thick)} thicknesses 0-{thick[-1]:g} nm, "
          f"{len(nm)} wavelengths 380-780 nm")


if __name__ == "__main__":
    main()
