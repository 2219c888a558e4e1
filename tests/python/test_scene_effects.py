"""The newer effects' per-ray inputs through refract.trace(scene=...): path_length (absorption,
the transmittance output) and the incident Stokes vector (the stokes_reflected_* and
stokes_transmitted_* outputs), bit for bit against the C++ SceneTracer, with its errors.

Conventions: I points towards the surface, N into the interface's outside material (medium 1);
status 0 refracted, 1 TIR, 2 invalid input."""

import json
import subprocess

import numpy as np
import pytest

import refract
from conftest import CLI, REFERENCE, batch, poisoned, same_bits

STOKES_OUTPUTS = [f"stokes_{side}_s{c}" for side in ("reflected", "transmitted")
                  for c in range(4)]
# Air above a glass that absorbs 0.8/mm (rays from both sides: those leaving enter the air,
# which does not absorb).
ABSORBING = {
    "materials": {"glass": {"index": 1.5, "absorption": {"per_mm": 0.8}}},
    "interfaces": [{"name": "a", "outside": "air", "inside": "glass"}],
    "outputs": ["transmitted", "status", "transmittance"],
}
POLARISING = {
    "materials": {"glass": 1.5},
    "interfaces": [{"name": "a", "outside": "air", "inside": "glass"}],
    "outputs": ["transmitted", "reflected", "status", "reflectance"] + STOKES_OUTPUTS,
}
BOTH = dict(ABSORBING, outputs=ABSORBING["outputs"] + STOKES_OUTPUTS)


def rays(precision, n=2000, seed=3):
    """Random and hard-case rays, a path length and an incident Stokes vector per ray (partly
    polarised: S0 >= |(S1, S2, S3)|), in the tier's storage."""
    incident, normal = batch(precision, n=n, seed=seed)
    dtype = incident.dtype
    rng = np.random.default_rng(seed)
    count = incident.shape[0]
    path_length = rng.uniform(0.0, 5.0, count).astype(dtype)
    direction = rng.normal(size=(count, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    degree = rng.uniform(0.0, 1.0, (count, 1))
    s0 = rng.uniform(0.5, 2.0, (count, 1))
    stokes = np.ascontiguousarray(np.hstack([s0, s0 * degree * direction]), dtype)
    return incident, normal, path_length, stokes


def scene_reference(tmp_path, doc, precision, incident, normal, path_length=None, stokes=None):
    """SceneTracer::trace(SceneRays, SceneResults) on the same rays: {output name: array}."""
    assert REFERENCE.exists(), f"{REFERENCE} is not built (cmake --build build)"
    (tmp_path / "scene.json").write_text(json.dumps(doc))
    incident.tofile(tmp_path / "incident.bin")
    normal.tofile(tmp_path / "normal.bin")
    if path_length is not None:
        path_length.tofile(tmp_path / "path_length.bin")
    if stokes is not None:
        for c in range(4):
            np.ascontiguousarray(stokes[:, c]).tofile(tmp_path / f"stokes_s{c}.bin")
    n = incident.shape[0]
    subprocess.run([str(REFERENCE), "scene", precision, str(tmp_path / "scene.json"), str(n),
                    str(tmp_path)], check=True)
    out = {}
    for name in refract.Scene(doc).outputs:
        raw = tmp_path / f"out_{name}.bin"
        if name == "status":
            out[name] = np.fromfile(raw, np.uint8)
        elif name in ("transmitted", "reflected"):
            out[name] = np.fromfile(raw, incident.dtype).reshape(n, 3)
        else:
            out[name] = np.fromfile(raw, incident.dtype)
    return out


@pytest.mark.parametrize("precision", ["float", "float-correct", "double"])
def test_absorption_and_polarisation_bit_identical_to_scene_tracer(tmp_path, engine, precision):
    incident, normal, path_length, stokes = rays(precision)
    r = refract.trace(incident, normal, scene=BOTH, path_length=path_length, stokes=stokes,
                      precision=precision)
    want = scene_reference(tmp_path, BOTH, precision, incident, normal, path_length, stokes)
    assert sorted(r) == sorted(want) == sorted(BOTH["outputs"])
    for name in want:
        assert same_bits(r[name], want[name]), name
    # Every status, so every branch of both effects ran.
    assert set(np.unique(r["status"])) == {0, 1, 2}


@pytest.mark.parametrize("precision", ["float", "double"])
def test_transmittance_is_beer_lambert_over_the_path_length(tmp_path, engine, precision):
    incident, normal, path_length, _ = rays(precision)
    out = {name: poisoned(shape, dtype) for name, shape, dtype in (
        ("transmitted", incident.shape, incident.dtype.type), ("status", (len(incident),), np.uint8),
        ("transmittance", (len(incident),), incident.dtype.type))}
    r = refract.trace(incident, normal, scene=ABSORBING, path_length=path_length, out=out,
                      precision=precision)
    assert all(r[name] is out[name] for name in out)
    want = scene_reference(tmp_path, ABSORBING, precision, incident, normal, path_length)
    for name in want:
        assert same_bits(r[name], want[name]), name
    t = r["transmittance"].astype(np.float64)
    entering = (np.einsum("ij,ij->i", incident, normal) < 0) & (r["status"] == 0)
    leaving = (np.einsum("ij,ij->i", incident, normal) > 0) & (r["status"] == 0)
    exact = np.exp(-0.8 * path_length[entering].astype(np.float64))
    assert np.max(np.abs(t[entering] - exact) / exact) <= (
        2.2e-7 if precision == "float" else 2.3e-16)  # measured 2.02e-7 and 2.21e-16
    assert np.all(t[leaving] == 1)  # the air it enters does not absorb
    assert np.all(t[r["status"] != 0] == 0)


def test_stokes_as_n_by_4_or_four_arrays_and_as_the_cli_reads_it(tmp_path, engine):
    incident, normal, _, stokes = rays("float", n=500)
    rows = refract.trace(incident, normal, scene=POLARISING, stokes=stokes)
    planes = [np.ascontiguousarray(stokes[:, c]) for c in range(4)]
    four = refract.trace(incident, normal, scene=POLARISING, stokes=planes)
    as_float64 = refract.trace(incident, normal, scene=POLARISING,
                               stokes=stokes.astype(np.float64))
    (tmp_path / "scene.json").write_text(json.dumps(POLARISING))
    for name, a in (("i", incident), ("n", normal), ("s", stokes)):
        np.save(tmp_path / f"{name}.npy", a)
    subprocess.run([str(CLI), "trace", "--scene", str(tmp_path / "scene.json"), "--incident",
                    str(tmp_path / "i.npy"), "--normal", str(tmp_path / "n.npy"), "--stokes",
                    str(tmp_path / "s.npy"), "--out", str(tmp_path / "out"), "--quiet"],
                   check=True)
    for name in POLARISING["outputs"]:
        cli = np.load(tmp_path / "out" / f"{name}.npy")
        assert same_bits(rows[name], cli), name
        assert same_bits(four[name], cli), name
        assert same_bits(as_float64[name], cli), name
    # Unpolarised light: S0 of R is the reflectance (two formulas: 3.82e-5 apart at most, on rays
    # from the glass just inside the critical angle, cos theta_t ~ 0.02, where R is
    # ill-conditioned); S0 of R plus S0 of T is S0 in where the ray is refracted (1.79e-7).
    unpolarised = np.zeros_like(stokes)
    unpolarised[:, 0] = 1
    u = refract.trace(incident, normal, scene=POLARISING, stokes=unpolarised)
    valid = u["status"] != 2
    assert np.max(np.abs(u["stokes_reflected_s0"][valid] - u["reflectance"][valid])) <= 4.2e-5
    refracted = u["status"] == 0
    total = u["stokes_reflected_s0"][refracted] + u["stokes_transmitted_s0"][refracted]
    assert np.max(np.abs(total - 1)) <= 2.0e-7


def _out(scene, incident, dtype=np.float32):
    """Poisoned out= arrays for every output of `scene`."""
    n = len(incident)
    out = {}
    for name in refract.Scene(scene).outputs:
        if name == "status":
            out[name] = poisoned((n,), np.uint8)
        elif name in ("transmitted", "reflected"):
            out[name] = poisoned((n, 3), dtype)
        else:
            out[name] = poisoned((n,), dtype)
    return out


def _bad_calls():
    incident, normal, path_length, stokes = rays("float", n=50)
    n = len(incident)
    planes = [np.ascontiguousarray(stokes[:, c]) for c in range(4)]
    return incident, normal, [
        # Missing where the scene needs it, given where it does not.
        (ABSORBING, {}, "path_length is missing: scene 'scene given as a dict' asks for "
                        "transmittance (Beer-Lambert over each ray's path length) "
                        "(refract.trace's path_length=)"),
        (POLARISING, {}, "stokes_s0 is missing: scene 'scene given as a dict' asks for Stokes "
                         "vectors (stokes_* outputs from each ray's incident one) "
                         "(refract.trace's stokes=)"),
        (POLARISING, {"path_length": path_length},
         "path_length was given but scene 'scene given as a dict' does not ask for it"),
        (ABSORBING, {"path_length": path_length, "stokes": stokes},
         "stokes_s0 was given but scene 'scene given as a dict' does not ask for it "
         "(refract.trace's stokes=)"),
        # Wrong dtype, shape, count, container.
        (ABSORBING, {"path_length": path_length.astype(np.int32)},
         f"path_length is ({n},) int32; expected float32"),
        (ABSORBING, {"path_length": path_length[:, None]},
         f"path_length is ({n}, 1) float32; expected (n,), one value per ray"),
        (ABSORBING, {"path_length": path_length[:-1]},
         f"path_length is ({n - 1},) float32; {n} rays need {n} values"),
        (ABSORBING, {"path_length": list(path_length)}, "path_length is a list, not a NumPy"),
        (POLARISING, {"stokes": stokes[:, :3]},
         f"stokes is ({n}, 3) float32; expected (n,4) rows S0..S3"),
        (POLARISING, {"stokes": stokes.astype(np.int64)}, "expected float32 or float64"),
        (POLARISING, {"stokes": stokes[:-1]}, f"stokes_s0 is ({n - 1},) float32; {n} rays need"),
        (POLARISING, {"stokes": planes[:3]}, "stokes is a list; expected an (n,4) array or a "
                                             "sequence of four (n,) arrays"),
        (POLARISING, {"stokes": planes[:3] + [planes[3][:-1]]},
         f"stokes_s3 is ({n - 1},) float32; {n} rays need {n} values"),
        # Values no ray can have: the library refuses them, naming the element, as the CLI does.
        (ABSORBING, {"path_length": _with(path_length, 0, -1.0)},
         "path_length: element 0 is -1: path lengths are finite and >= 0 (mm)"),
        (ABSORBING, {"path_length": _with(path_length, 7, np.nan)}, "path_length: element 7 is nan"),
        (ABSORBING, {"path_length": _with(path_length, n - 1, np.inf)},
         f"path_length: element {n - 1} is inf"),
        (POLARISING, {"stokes": _with(stokes, (3, 1), 2 * stokes[3, 0] + 1)},
         "stokes: ray 3 has S = ("),
        (POLARISING, {"stokes": _with(stokes, (5, 0), -1.0)}, "stokes: ray 5 has S = (-1, "),
        (POLARISING, {"stokes": _with(stokes, (9, 2), np.nan)},
         "a Stokes vector is finite with S0 >= |S1, S2, S3|"),
    ]


def _with(a, index, value):
    """A copy of a with a[index] = value."""
    b = a.copy()
    b[index] = value
    return b


@pytest.mark.parametrize("case", range(len(_bad_calls()[2])))
def test_errors_write_nothing_into_out(engine, case):
    incident, normal, calls = _bad_calls()
    scene, options, message = calls[case]
    out = _out(scene, incident)
    before = {name: a.copy() for name, a in out.items()}
    with pytest.raises(refract.ArgumentError) as e:
        refract.trace(incident, normal, scene=scene, out=out, **options)
    assert message in str(e.value)
    for name in out:
        assert same_bits(out[name], before[name]), name


def test_strided_per_ray_inputs_are_read_as_the_arrays_they_stand_for(engine):
    """A strided view of the path lengths is traced from a C-contiguous copy, as NumPy's
    np.ascontiguousarray would make it (as for the directions): the same results."""
    incident, normal, path_length, _ = rays("float", n=300)
    want = refract.trace(incident, normal, scene=ABSORBING, path_length=path_length)
    strided = np.repeat(path_length, 2)[::2]
    assert not strided.flags.c_contiguous
    got = refract.trace(incident, normal, scene=ABSORBING, path_length=strided)
    for name in want:
        assert same_bits(got[name], want[name]), name


def test_double_tier_wants_float64_scalars(engine):
    incident, normal, path_length, _ = rays("double", n=20)
    with pytest.raises(refract.ArgumentError, match=r"path_length is \(\d+,\) float32; expected "
                                                    "float64"):
        refract.trace(incident, normal, scene=ABSORBING, precision="double",
                      path_length=path_length.astype(np.float32))


@pytest.mark.parametrize("name", ["path_length", "stokes"])
def test_effect_inputs_are_for_scene_traces(engine, name):
    incident, normal, path_length, stokes = rays("float", n=20)
    value = path_length if name == "path_length" else stokes
    with pytest.raises(refract.ArgumentError, match=f"{name} is for scene traces"):
        refract.trace(incident, normal, 1.0, 1.5, **{name: value})


def test_materials_trace_with_transmittance_and_stokes(engine):
    """material1=/material2= build the scene; outputs= may list the new outputs."""
    incident, normal, path_length, stokes = rays("float", n=200)
    outputs = ["status", "transmittance", "stokes_reflected_s0"]
    r = refract.trace(incident, normal, material1="air", material2=1.5, outputs=outputs,
                      path_length=path_length, stokes=stokes)
    assert sorted(r) == sorted(outputs)
    # Neither medium absorbs: a refracted ray keeps all its power, the others have none.
    assert np.all(r["transmittance"][r["status"] == 0] == 1)
    assert np.all(r["transmittance"][r["status"] != 0] == 0)
    scene = dict(POLARISING, outputs=outputs, materials={"glass": 1.5})
    s = refract.trace(incident, normal, scene=dict(scene, outputs=outputs[:1] + outputs[2:]),
                      stokes=stokes)
    assert same_bits(r["stokes_reflected_s0"], s["stokes_reflected_s0"])
