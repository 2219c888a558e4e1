"""Stokes outputs of coated interfaces against tmm (Byrnes' transfer-matrix package, PyPI, pinned
in scripts/setup.sh), a reference written apart from refract: its r_s, r_p, t_s, t_p put through
Jones calculus in refract's frames (docs/scenes.md, "Polarisation"). Single layers and stacks,
refracted and under total internal reflection, rays from both sides at random orientations,
float and double.

tmm uses phasors exp(i(kz - wt)), refract's convention, and the same amplitude bases: at normal
incidence its r_p = -r_s and both t are the ratio of the electric fields, as refract's r_p =
(cos i - eta cos t)/(cos i + eta cos t) and t_p = 2 eta cos i/(cos i + eta cos t); so its
amplitudes are used as they are, neither conjugated nor negated (test_tmm_shares_the_convention
checks this on a bare interface, against the closed forms).

Absorbing layers and coated metals (the second half): tmm takes complex indices n + ik with
k > 0 absorbing (its is_forward_angle asserts n.real * n.imag >= 0 and takes the wave whose
n cos(theta) has a positive imaginary part as the one going forward, i.e. decaying: phasors
exp(i(kz - wt))), which is refract's n + i kappa, kappa >= 0 absorbs (docs/scenes.md): the indices
go in as they are. Its T into an absorbing substrate is the power entering it; refract reports
T = 0 into a conductor (the metal absorbs it, as for the bare conductor), so there the
absorptance 1 - R - T is compared with tmm's 1 - R.

Conventions: I points towards the surface, N into the interface's outside medium (medium 1);
eta = n_incident/n_transmitted."""

import numpy as np
import pytest

import refract

tmm = pytest.importorskip("tmm")

D_LINE_NM = 587.56  # where a scene without wavelengths evaluates its coatings
STOKES_R = [f"stokes_reflected_s{c}" for c in range(4)]
STOKES_T = [f"stokes_transmitted_s{c}" for c in range(4)]


def reference_x(d):
    """The ray's own x axis (Duff et al.'s basis, as docs/scenes.md gives it)."""
    s = np.copysign(1.0, d[2])
    a = -1.0 / (s + d[2])
    return np.array([1 + s * d[0] * d[0] * a, s * d[0] * d[1] * a, -s * d[0]])


def stokes_of(ex, ey):
    c = np.conj(ex) * ey
    return np.array([abs(ex) ** 2 + abs(ey) ** 2, abs(ex) ** 2 - abs(ey) ** 2, 2 * c.real,
                     2 * c.imag])


def expected(i, n, n_out, n_in, layers, ex, ey, lam=D_LINE_NM):
    """(S of R, S of T) for the field ex x + ey y of the ray I (its frame) by tmm's amplitudes;
    n_in complex: a conductor inside (no T)."""
    d = i / np.linalg.norm(i)
    leaving = float(d @ n) > 0
    nn = -n if leaving else n
    n0, nt = (n_in, n_out) if leaving else (n_out, n_in)
    stack = list(reversed(layers)) if leaving else list(layers)
    ci = -float(d @ nn)
    theta0 = np.arccos(min(ci, 1.0))
    n_list = [n0] + [m for m, _ in stack] + [nt]
    d_list = [np.inf] + [t for _, t in stack] + [np.inf]
    s_amp = tmm.coh_tmm("s", n_list, d_list, theta0, lam)
    p_amp = tmm.coh_tmm("p", n_list, d_list, theta0, lam)
    x_in = reference_x(d)
    e = ex * x_in + ey * np.cross(d, x_in)
    s = np.cross(nn, d)
    s = x_in if s @ s <= 1e-30 else s / np.linalg.norm(s)
    es, ep = e @ s, e @ np.cross(d, s)
    dr = d + 2 * ci * nn
    xr = reference_x(dr)
    er = s_amp["r"] * es * s + p_amp["r"] * ep * np.cross(dr, s)
    r = stokes_of(er @ xr, er @ np.cross(dr, xr))
    if np.iscomplexobj(nt):
        return r, np.zeros(4)
    eta = n0 / nt
    cos_t2 = 1 - eta * eta * (1 - ci * ci)
    if cos_t2 <= 0:
        return r, np.zeros(4)
    ct = np.sqrt(cos_t2)
    dt = eta * d + (eta * ci - ct) * nn
    dt /= np.linalg.norm(dt)
    xt = reference_x(dt)
    et = s_amp["t"] * es * s + p_amp["t"] * ep * np.cross(dt, s)
    power = nt * ct / (n0 * ci)
    return r, power * stokes_of(et @ xt, et @ np.cross(dt, xt))


def coated(n_out, n_in, layers):
    materials = {"outside": n_out, "inside": n_in}
    coating = []
    for k, (index, nm) in enumerate(layers):
        materials[f"layer{k}"] = index
        coating.append({"material": f"layer{k}", "thickness_nm": nm})
    return {"materials": materials,
            "interfaces": [{"name": "c", "outside": "outside", "inside": "inside",
                            "coating": coating}],
            "outputs": ["status"] + STOKES_R + STOKES_T}


def random_rays(rng, count, both_sides=True):
    """Random N, random planes of incidence, angles 0 .. 89.5 degrees from both sides (or from
    the outside only), and a random fully polarised field per ray."""
    n = rng.normal(size=(count, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    t = rng.normal(size=(count, 3))
    t -= (t * n).sum(1, keepdims=True) * n
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    theta = np.radians(np.linspace(0, 89.5, count))
    side = np.where((np.arange(count) % 2 == 0) | (not both_sides), -1.0, 1.0)[:, None]
    i = np.sin(theta)[:, None] * t + side * np.cos(theta)[:, None] * n
    fields = rng.uniform(-1, 1, (count, 4))
    return i, n, fields[:, 0] + 1j * fields[:, 1], fields[:, 2] + 1j * fields[:, 3]


# Outside | layers | inside: a quarter-wave MgF2-like layer on glass; the two-layer stack of
# tests/scene/polarisation_test.cpp (a 1.2 layer that turns evanescent, frustrated TIR); a
# 1000 nm gap of the far side's index (a thick evanescent layer under TIR); a three-layer stack.
STACKS = {
    "quarter-wave": (1.0, 1.52, [(1.38, 99.64)]),
    "two-layer": (1.5, 1.7, [(1.2, 80.0), (2.1, 60.0)]),
    "thick-gap": (1.5, 1.0, [(1.0, 1000.0)]),
    "three-layer": (1.0, 1.6, [(2.3, 55.0), (1.38, 110.0), (2.3, 55.0)]),
}
# The largest |S_refract - S_tmm| / S0 measured over the 400 rays of any stack (float 5.9e-6,
# double 2.5e-13, both on the two-layer stack; float near the critical angles, as for the bare
# interface), with a margin.
BOUND = {"float": 6.5e-6, "double": 2.8e-13}


@pytest.mark.parametrize("precision", ["float", "double"])
@pytest.mark.parametrize("stack", sorted(STACKS))
def test_coated_stokes_match_tmm(engine, stack, precision):
    n_out, n_in, layers = STACKS[stack]
    rng = np.random.default_rng(sum(map(ord, stack)))
    i, n, ex, ey = random_rays(rng, 400)
    dtype = np.float64 if precision == "double" else np.float32
    i, n = i.astype(dtype), n.astype(dtype)
    stokes_in = np.array([stokes_of(a, b) for a, b in zip(ex, ey)])
    got = refract.trace(i, n, scene=coated(n_out, n_in, layers), precision=precision,
                        stokes=stokes_in.astype(dtype))
    worst, tir = 0.0, 0
    for k in range(len(i)):
        r, t = expected(i[k].astype(np.float64), n[k].astype(np.float64), n_out, n_in, layers,
                        ex[k], ey[k])
        tir += int(got["status"][k] == 1)
        r_got = np.array([got[name][k] for name in STOKES_R], np.float64)
        t_got = np.array([got[name][k] for name in STOKES_T], np.float64)
        worst = max(worst, np.max(np.abs(r_got - r)) / stokes_in[k, 0],
                    np.max(np.abs(t_got - t)) / stokes_in[k, 0])
    if n_out > n_in or stack == "two-layer":
        assert tir > 0, "the sample reaches total internal reflection"
    print(f"{stack} {precision}: max |S - S_tmm| / S0 = {worst:.3g} ({tir} rays under TIR)")
    assert worst <= BOUND[precision], (stack, precision, worst)


def test_tmm_shares_the_convention():
    """tmm's bare-interface amplitudes are refract's closed forms (docs/scenes.md): r_s, r_p,
    t_s, t_p refracted, and r_s, r_p under TIR (cos t = i kappa)."""
    for n0, nt, deg in [(1.0, 1.5, 0.0), (1.0, 1.5, 40.0), (1.5, 1.0, 30.0), (1.5, 1.0, 60.0)]:
        ci = np.cos(np.radians(deg))
        eta = n0 / nt
        ct = np.sqrt(complex(1 - eta * eta * (1 - ci * ci)))
        rs = (eta * ci - ct) / (eta * ci + ct)
        rp = (ci - eta * ct) / (ci + eta * ct)
        s = tmm.coh_tmm("s", [n0, nt], [np.inf, np.inf], np.radians(deg), D_LINE_NM)
        p = tmm.coh_tmm("p", [n0, nt], [np.inf, np.inf], np.radians(deg), D_LINE_NM)
        assert abs(s["r"] - rs) < 1e-14 and abs(p["r"] - rp) < 1e-14, (n0, nt, deg)
        if ct.imag == 0:
            assert abs(s["t"] - 2 * eta * ci / (eta * ci + ct)) < 1e-14
            assert abs(p["t"] - 2 * eta * ci / (ci + eta * ct)) < 1e-14


# ---- Absorbing layers and coated metals ----

# Outside | layers | inside over 450-700 nm, each ray at its own wavelength. A layer or the inside
# is a number (a lossless dielectric), a catalogue metal's name (its n + ik table, interpolated per
# ray), a material object with absorption (kappa, or alpha per mm: kappa = alpha lambda/(4 pi))
# or a constant conductor (n + ik). Beam splitters: 15 nm of silver between glasses; 20 nm of
# gold under glass against air (past 41.8 degrees from the glass the light tunnels through the
# metal into the air: attenuated total reflection); 10 nm of a constant metal under 40 nm of
# MgF2 on glass. Absorbing dielectrics: kappa 0.3 and alpha 5000/mm (kappa 0.18-0.28) layers on
# glass. Coated metals: aluminium under 100 nm of MgF2, silver under 90 nm of SiO2, and an
# enhanced aluminium mirror of four quarter-waves at 550 nm (TiO2-like 2.3 outermost, MgF2 1.38).
KAPPA = {"index": 2.0, "absorption": {"kappa": 0.3}}
NK = {"conductor": {"n": 0.2, "k": 3.4}}  # a metal of one n + ik at every wavelength
ALPHA = {"index": 1.8, "absorption": {"per_mm": 5000.0}}
ABSORBING = {
    "silver-splitter": (1.52, 1.52, [("silver", 15.0)]),
    "gold-splitter-atr": (1.5, 1.0, [("gold", 20.0)]),
    "absorbing-dielectrics": (1.0, 1.52, [(KAPPA, 80.0), (1.38, 50.0), (ALPHA, 120.0)]),
    "constant-metal-layer": (1.0, 1.52, [(1.38, 40.0), (NK, 10.0)]),
    "protected-aluminium": (1.0, "aluminium", [(1.38, 100.0)]),
    "protected-silver": (1.0, "silver", [(1.46, 90.0)]),
    "enhanced-aluminium": (1.0, "aluminium",
                           [(2.3, 59.8), (1.38, 99.6), (2.3, 59.8), (1.38, 99.6)]),
}
WAVELENGTHS = (450.0, 700.0)
RT = ["reflectance_s", "reflectance_p", "transmittance_s", "transmittance_p"]


def index_at(m, lam):
    """The complex index n + ik of a layer or medium at lam (nm), from refract's material table
    (its host interpolation, not the kernel's) or the absorption's definition."""
    if isinstance(m, str):
        return refract.material(m).complex_index(lam)
    if isinstance(m, dict) and "conductor" in m:
        return complex(m["conductor"]["n"], m["conductor"]["k"])
    if isinstance(m, dict):
        a = m["absorption"]
        kappa = a.get("kappa", 0.0) + a.get("per_mm", 0.0) * lam * 1e-6 / (4 * np.pi)
        return complex(m["index"], kappa)
    return m


def absorbing_scene(n_out, n_in, layers):
    materials = {"outside": n_out}
    inside = n_in if isinstance(n_in, str) else "inside"
    if not isinstance(n_in, str):
        materials["inside"] = n_in
    coating = []
    for k, (m, nm) in enumerate(layers):
        name = m if isinstance(m, str) else f"layer{k}"
        if not isinstance(m, str):
            materials[name] = m
        coating.append({"material": name, "thickness_nm": nm})
    return {"materials": materials,
            "interfaces": [{"name": "c", "outside": "outside", "inside": inside,
                            "coating": coating}],
            "rays": {"wavelength_nm": list(WAVELENGTHS)},
            "outputs": ["status"] + RT + STOKES_R + STOKES_T}


def tmm_rt(i, n, n_out, n_in, layers, lam):
    """tmm's (R_s, R_p, T_s, T_p) for ray I at lam; T = 0 into a conductor."""
    d = i / np.linalg.norm(i)
    leaving = float(d @ n) > 0
    ci = min(abs(float(d @ n)), 1.0)
    media = [n_out] + [m for m, _ in layers] + [n_in]
    thick = [np.inf] + [t for _, t in layers] + [np.inf]
    if leaving:
        media, thick = media[::-1], thick[::-1]
    n_list = [index_at(m, lam) for m in media]
    s = tmm.coh_tmm("s", n_list, thick, np.arccos(ci), lam)
    p = tmm.coh_tmm("p", n_list, thick, np.arccos(ci), lam)
    into_metal = isinstance(n_in, str)
    return np.array([s["R"], p["R"], 0 if into_metal else s["T"], 0 if into_metal else p["T"]])


# The largest errors measured over the 400 rays of each stack (seeded), asserted with a margin
# of 2x: R, T and the absorptance 1 - R - T as fractions of the incident power (|x - x_tmm|),
# and the Stokes vectors as |S - S_tmm| / S0. Float's largest are near grazing incidence (p,
# 85-89.5 degrees: the float geometry's cos(theta) carries eps / cos of relative error) and at
# the gold splitter's critical angle. Double's largest (absorbing-dielectrics, 1.2e-13, a ray at
# 89.5 degrees) is tmm's own: its cos(arcsin(.)) of the layers' angles loses digits near
# grazing; a characteristic matrix in numpy's long double puts refract 1e-17 from it there.
MEASURED = {  # stack: (float R/T/A, float Stokes, double R/T/A, double Stokes)
    "absorbing-dielectrics": (5.05e-7, 2.67e-7, 1.17e-13, 9.62e-14),
    "constant-metal-layer": (1.09e-6, 9.9e-7, 8.92e-15, 8.93e-15),
    "enhanced-aluminium": (7.31e-7, 2.19e-6, 6.33e-15, 1.18e-14),
    "gold-splitter-atr": (7.83e-7, 1.18e-6, 2.28e-14, 1.72e-14),
    "protected-aluminium": (6.77e-7, 6.72e-7, 3.0e-15, 1.39e-14),
    "protected-silver": (7.04e-7, 5.15e-6, 1.45e-14, 4.6e-14),
    "silver-splitter": (2.63e-6, 1.54e-6, 2.13e-14, 8.25e-14),
}


@pytest.mark.parametrize("precision", ["float", "double"])
@pytest.mark.parametrize("stack", sorted(ABSORBING))
def test_absorbing_coatings_match_tmm(engine, stack, precision):
    n_out, n_in, layers = ABSORBING[stack]
    metal = isinstance(n_in, str)
    rng = np.random.default_rng(sum(map(ord, stack)))
    i, n, ex, ey = random_rays(rng, 400, both_sides=not metal)
    dtype = np.float64 if precision == "double" else np.float32
    i, n = i.astype(dtype), n.astype(dtype)
    lam = rng.uniform(*WAVELENGTHS, len(i)).astype(dtype)
    stokes_in = np.array([stokes_of(a, b) for a, b in zip(ex, ey)])
    got = refract.trace(i, n, scene=absorbing_scene(n_out, n_in, layers), precision=precision,
                        wavelength=lam, stokes=stokes_in.astype(dtype))
    worst_rt = worst_stokes = 0.0
    absorbed, tir = [], 0
    for k in range(len(i)):
        ik, nk, lk = i[k].astype(np.float64), n[k].astype(np.float64), float(lam[k])
        want = tmm_rt(ik, nk, n_out, n_in, layers, lk)
        have = np.array([got[name][k] for name in RT], np.float64)
        # The absorptance of each polarisation, 1 - R - T, besides R and T themselves.
        a_want, a_have = 1 - want[:2] - want[2:], 1 - have[:2] - have[2:]
        absorbed.append(a_have.min())
        worst_rt = max(worst_rt, np.max(np.abs(have - want)), np.max(np.abs(a_have - a_want)))
        stack_seen = [(index_at(m, lk), t) for m, t in layers]
        r, t = expected(ik, nk, n_out, index_at(n_in, lk), stack_seen, ex[k], ey[k], lk)
        r_got = np.array([got[name][k] for name in STOKES_R], np.float64)
        t_got = np.array([got[name][k] for name in STOKES_T], np.float64)
        worst_stokes = max(worst_stokes, np.max(np.abs(r_got - r)) / stokes_in[k, 0],
                           np.max(np.abs(t_got - t)) / stokes_in[k, 0])
        # Into a metal: reflected only (status 1, as the bare conductor); else 0, or 1 under TIR.
        assert got["status"][k] == 1 if metal else got["status"][k] in (0, 1), k
        tir += int(got["status"][k] == 1 and not metal)
    assert min(absorbed) > 0, "every ray loses power in the absorbing layers or the metal"
    print(f"{stack} {precision}: max |R,T,A - tmm| = {worst_rt:.3g}, "
          f"max |S - S_tmm| / S0 = {worst_stokes:.3g}")
    if not metal and n_out > n_in:
        assert tir > 0, "the sample reaches attenuated total reflection"
    bound_rt, bound_stokes = MEASURED[stack][2:] if precision == "double" else MEASURED[stack][:2]
    assert worst_rt <= 2 * bound_rt, (stack, precision, worst_rt)
    assert worst_stokes <= 2 * bound_stokes, (stack, precision, worst_stokes)


def test_a_bad_absorbing_layer_is_an_argument_error():
    """A metal layer outside its table's wavelengths: refract.ArgumentError naming the layer and
    its interface (the CLI exits 2 with the same message)."""
    scene = absorbing_scene(1.0, 1.52, [("silver", 15.0)])
    scene["rays"]["wavelength_nm"] = [300.0, 700.0]
    with pytest.raises(refract.ArgumentError, match=r"/interfaces/0/coating/0/material: material "
                       r"'silver'.*\(layer 0 of the coating of interface 'c'\)"):
        refract.Scene(scene)
