"""refract.trace against the C++ Engine (bit for bit, every method, form and tier), the CLI, the
layouts, scenes and materials."""

import itertools
import json
import os
import subprocess
import sys

import numpy as np
import pytest

import refract
from conftest import CLI, batch, poisoned, reference_trace, same_bits

METHODS = ("heckbert", "whitted", "other")
FORMS = ("stable", "textbook")
TIERS = ("float-fast", "float", "float-correct", "mixed", "double")


@pytest.mark.parametrize("method,form,precision", list(itertools.product(METHODS, FORMS, TIERS)))
def test_bit_identical_to_cpp_engine(tmp_path, engine, method, form, precision):
    incident, normal = batch(precision)
    # Air above glass: rays from below leave the glass, and some are totally reflected.
    r = refract.trace(incident, normal, 1.0, 1.5, method=method, form=form, precision=precision)
    t, rr, s = reference_trace(tmp_path, incident, normal, 1.0, 1.5, method, form, precision)
    assert same_bits(r["transmitted"], t)
    assert same_bits(r["reflected"], rr)
    assert same_bits(r["status"], s)
    # The batch has every status.
    assert set(np.unique(r["status"])) == {0, 1, 2}


def test_index_ratio_near_one_bit_identical(tmp_path, engine):
    incident, normal = batch("float", seed=2)
    r = refract.trace(incident, normal, 1.0, 1.0 + 2.0**-20)
    t, rr, s = reference_trace(tmp_path, incident, normal, 1.0, 1.0 + 2.0**-20, "heckbert",
                               "stable", "float")
    assert same_bits(r["transmitted"], t) and same_bits(r["reflected"], rr)
    assert same_bits(r["status"], s)


def test_same_files_as_the_cli(tmp_path, engine):
    incident, normal = batch("float", n=500)
    np.save(tmp_path / "i.npy", incident)
    np.save(tmp_path / "n.npy", normal)
    subprocess.run([str(CLI), "trace", "--incident", str(tmp_path / "i.npy"), "--normal",
                    str(tmp_path / "n.npy"), "--eta1", "1", "--eta2", "1.5", "--method",
                    "whitted", "--out", str(tmp_path / "out"), "--quiet"], check=True)
    r = refract.trace(incident, normal, 1.0, 1.5, method="whitted")
    for name in refract.DEFAULT_OUTPUTS:
        assert same_bits(r[name], np.load(tmp_path / "out" / f"{name}.npy")), name


def test_float64_inputs_under_a_float_tier_are_rounded_as_the_cli_does(engine):
    incident, normal = batch("double", n=200)
    r64 = refract.trace(incident, normal, 1.0, 1.5)
    r32 = refract.trace(incident.astype(np.float32), normal.astype(np.float32), 1.0, 1.5)
    assert r64["transmitted"].dtype == np.float32
    for name in refract.DEFAULT_OUTPUTS:
        assert same_bits(r64[name], r32[name])


@pytest.mark.parametrize("precision", ["float", "double"])
def test_xyzw_and_planar_layouts_match_packed(engine, precision):
    incident, normal = batch(precision, n=1000)
    packed = refract.trace(incident, normal, 1.0, 1.5, precision=precision)
    n = incident.shape[0]
    xyzw_i = np.zeros((n, 4), incident.dtype)
    xyzw_n = np.zeros((n, 4), incident.dtype)
    xyzw_i[:, :3], xyzw_n[:, :3] = incident, normal
    xyzw_i[:, 3] = 7  # ignored
    x = refract.trace(xyzw_i, xyzw_n, 1.0, 1.5, precision=precision)
    assert x["transmitted"].shape == (n, 4)
    assert same_bits(x["transmitted"][:, :3], packed["transmitted"])
    assert same_bits(x["reflected"][:, :3], packed["reflected"])
    assert not x["transmitted"][:, 3].any() and not x["reflected"][:, 3].any()
    p = refract.trace(np.ascontiguousarray(incident.T), np.ascontiguousarray(normal.T), 1.0, 1.5,
                      precision=precision)
    assert p["transmitted"].shape == (3, n)
    assert same_bits(p["transmitted"].T, packed["transmitted"])
    assert same_bits(p["reflected"].T, packed["reflected"])
    assert same_bits(p["status"], packed["status"])


def test_only_the_outputs_asked_for(engine):
    incident, normal = batch("float", n=100)
    r = refract.trace(incident, normal, 1.0, 1.5, outputs=("transmitted",))
    assert list(r) == ["transmitted"]
    full = refract.trace(incident, normal, 1.0, 1.5)
    assert same_bits(r["transmitted"], full["transmitted"])


def test_empty_batch(engine):
    e = np.zeros((0, 3), np.float32)
    r = refract.trace(e, e, 1.0, 1.5)
    assert r["transmitted"].shape == (0, 3) and r["status"].shape == (0,)


def test_output_names_come_from_the_table():
    import refract._refract as native
    assert refract.OUTPUTS == tuple(row[0] for row in native.OUTPUT_TABLE)
    assert refract.DEFAULT_OUTPUTS == ("transmitted", "reflected", "status")


def test_materials_trace_matches_the_cli(tmp_path, engine):
    incident, normal = batch("float", n=400)
    n = incident.shape[0]
    wavelength = np.linspace(400, 700, n, dtype=np.float32)
    for name, a in (("i", incident), ("n", normal), ("w", wavelength)):
        np.save(tmp_path / f"{name}.npy", a)
    outputs = "transmitted,status,reflectance,eta,cos_theta_t"
    subprocess.run([str(CLI), "trace", "--incident", str(tmp_path / "i.npy"), "--normal",
                    str(tmp_path / "n.npy"), "--material1", "air", "--material2", "N-BK7",
                    "--wavelength", str(tmp_path / "w.npy"), "--fresnel", "schlick",
                    "--outputs", outputs, "--out", str(tmp_path / "out"), "--quiet"],
                   check=True)
    r = refract.trace(incident, normal, material1="air", material2="N-BK7",
                      wavelength=wavelength, fresnel="schlick", outputs=outputs.split(","))
    assert sorted(r) == sorted(outputs.split(","))
    for name in r:
        assert same_bits(r[name], np.load(tmp_path / "out" / f"{name}.npy")), name


def test_scene_from_a_dict_and_a_file_with_explain(tmp_path, engine):
    doc = {
        "materials": {"glass": 1.5},
        "interfaces": [{"name": "a", "outside": "air", "inside": "glass"},
                       {"name": "b", "outside": "water", "inside": "glass"}],
        "rays": {"sides": "entering"},
        "outputs": ["transmitted", "reflectance"],
    }
    scene = refract.Scene(doc)
    ex = scene.explain()
    assert ex["tir_handling"]["value"] == "off" and ex["tir_handling"]["reason"]
    assert ex["per_ray_interfaces"]["value"] == "on"
    assert scene.interfaces == [("a", "air", "glass"), ("b", "water", "glass")]
    (tmp_path / "s.json").write_text(json.dumps(doc))
    incident, normal = batch("float", n=100)
    entering = np.einsum("ij,ij->i", incident, normal) < 0
    incident, normal = np.ascontiguousarray(incident[entering]), np.ascontiguousarray(
        normal[entering])
    interface = (np.arange(len(incident)) % 2).astype(np.int32)
    r1 = refract.trace(incident, normal, scene=doc, interface=interface)
    r2 = refract.trace(incident, normal, scene=str(tmp_path / "s.json"), interface=interface)
    assert sorted(r1) == ["reflectance", "transmitted"]
    for name in r1:
        assert same_bits(r1[name], r2[name])
    assert np.all((r1["reflectance"] >= 0) & (r1["reflectance"] <= 1))
    # Each ray sees its own interface: water|glass reflects less than air|glass.
    r0 = refract.trace(incident, normal, scene=doc, interface=np.zeros_like(interface))
    odd = interface == 1
    assert same_bits(r0["reflectance"][~odd], r1["reflectance"][~odd])
    graze = r0["reflectance"][odd] < 0.5
    assert np.all(r1["reflectance"][odd][graze] < r0["reflectance"][odd][graze])


def test_materials_as_objects():
    bk7 = refract.material("N-BK7")
    assert abs(bk7.index(587.56) - 1.5168) < 1e-4
    assert [m.name for m in refract.catalogue()][:2] == ["vacuum", "air"]
    with pytest.raises(refract.ArgumentError, match="N-BK7"):
        refract.material("BK7")
    with pytest.raises(refract.ArgumentError, match="range"):
        bk7.index(100.0)


def test_devices_and_engine_selection():
    ds = refract.devices()
    assert any(d["library_default"] for d in ds)
    e = refract.Engine(platform="pocl")
    assert "Portable" in e.device["platform_name"]
    with pytest.raises(refract.ArgumentError, match="no-such-platform"):
        refract.Engine(platform="no-such-platform")
    with pytest.raises(refract.ArgumentError, match="cpu, gpu"):
        refract.Engine(type="tpu")


def test_device_record_is_the_clis():
    """One device-information record: refract.devices() and Engine.device carry the fields of
    `refract devices --json` under the same names with the same values (the CLI's list adds
    which device is the default, which one is selected and which tuning applies)."""
    cli = json.loads(subprocess.run([str(CLI), "devices", "--json"], check=True,
                                    capture_output=True, text=True).stdout)["devices"]
    py = refract.devices()
    assert len(py) == len(cli)
    for p, c in zip(py, cli):
        record = {k: v for k, v in c.items()
                  if k not in ("library_default", "selected", "tuning")}
        assert {k: v for k, v in p.items() if k != "library_default"} == record
        assert p["library_default"] == c["library_default"]
    e = refract.Engine(platform="pocl")
    chosen = next(c for c in cli if c["platform_index"] == e.device["platform_index"]
                  and c["device_index"] == e.device["device_index"])
    assert e.device == {k: v for k, v in chosen.items()
                        if k not in ("library_default", "selected", "tuning")}


@pytest.mark.parametrize("precision", ["float", "double"])
def test_plain_indices_with_fresnel_outputs_trace_as_the_materials(engine, precision):
    """eta1/eta2 with a reflectance (or eta, or fresnel=) trace the two indices as one interface,
    bit for bit as material1=/material2= and the CLI's --material1 1.0 --material2 1.5."""
    incident, normal = batch(precision, n=500, seed=21)
    outputs = ["transmitted", "status", "reflectance", "reflectance_s", "eta"]
    plain = refract.trace(incident, normal, 1.0, 1.5, outputs=outputs, precision=precision)
    materials = refract.trace(incident, normal, material1=1.0, material2=1.5, outputs=outputs,
                              precision=precision)
    assert sorted(plain) == sorted(outputs)
    for name in outputs:
        assert same_bits(plain[name], materials[name]), name
    # The geometry is the plain trace's, bit for bit.
    geometry = refract.trace(incident, normal, 1.0, 1.5, precision=precision)
    for name in ("transmitted", "status"):
        assert same_bits(plain[name], geometry[name]), name
    # Air to glass at normal incidence: 4 %.
    head_on = np.zeros((1, 3), incident.dtype)
    head_on[0, 2] = -1
    up = np.zeros((1, 3), incident.dtype)
    up[0, 2] = 1
    r = refract.trace(head_on, up, 1.0, 1.5, outputs=["reflectance"], precision=precision)
    assert abs(float(r["reflectance"][0]) - 0.04) < 1e-7
    schlick = refract.trace(incident, normal, 1.0, 1.5, outputs="reflectance,status",
                            fresnel="schlick", precision=precision)
    same = refract.trace(incident, normal, material1=1.0, material2=1.5, fresnel="schlick",
                         outputs=["reflectance", "status"], precision=precision)
    assert sorted(schlick) == ["reflectance", "status"]
    assert same_bits(schlick["reflectance"], same["reflectance"])


def test_outputs_as_one_comma_separated_string(engine):
    incident, normal = batch("float", n=50, seed=22)
    a = refract.trace(incident, normal, 1.0, 1.5, outputs="transmitted, status")
    b = refract.trace(incident, normal, 1.0, 1.5, outputs=["transmitted", "status"])
    assert sorted(a) == ["status", "transmitted"]
    for name in a:
        assert same_bits(a[name], b[name]), name


def test_precision_aliases_float32_and_float64(engine):
    """The dtype names are the tiers float and double, as the docstring and the CLI say."""
    for alias, tier in (("float32", "float"), ("float64", "double")):
        incident, normal = batch(tier, n=100, seed=23)
        a = refract.trace(incident, normal, 1.0, 1.5, precision=alias)
        b = refract.trace(incident, normal, 1.0, 1.5, precision=tier)
        for name in b:
            assert same_bits(a[name], b[name]), (alias, name)


def test_inputs_are_converted_as_numpy_would(engine):
    """Lists, strided views and Fortran-order arrays are read as the arrays they stand for; one
    normal, (3,) or (1,3), serves every ray (the CLI's --normal x,y,z); interface indices of any
    integer dtype within int32 are taken (np.arange gives int64)."""
    incident, normal = batch("float", n=300, seed=24)
    want = refract.trace(incident, normal, 1.0, 1.5)
    strided_i = np.repeat(incident, 2, axis=0)[::2]
    assert not strided_i.flags.c_contiguous
    for i, n in ((incident.tolist(), normal.tolist()), (strided_i, np.asfortranarray(normal))):
        got = refract.trace(i, n, 1.0, 1.5)
        for name in want:
            assert same_bits(got[name], want[name]), name
    one = np.float32([0.0, 0.0, 1.0])
    tiled = refract.trace(incident, np.tile(one, (len(incident), 1)), 1.0, 1.5)
    for n in (one, one.reshape(1, 3)):
        got = refract.trace(incident, n, 1.0, 1.5)
        for name in tiled:
            assert same_bits(got[name], tiled[name]), name
    scene = {"materials": {"glass": 1.5, "flint": 1.7},
             "interfaces": [{"name": "a", "outside": "air", "inside": "glass"},
                            {"name": "b", "outside": "air", "inside": "flint"}],
             "outputs": ["transmitted", "status"]}
    index = np.arange(len(incident)) % 2
    assert index.dtype == np.int64
    got = refract.trace(incident, normal, scene=scene, interface=index)
    ref = refract.trace(incident, normal, scene=scene, interface=index.astype(np.int32))
    for name in ref:
        assert same_bits(got[name], ref[name]), name
    with pytest.raises(refract.ArgumentError, match="interface: element 1 is 4294967296"):
        refract.trace(incident[:2], normal[:2], scene=scene,
                      interface=np.array([0, 2**32], np.int64))


def unaligned(a):
    """A C-contiguous copy of `a` whose data starts one byte past an element boundary (as
    unpickled buffers can be: Dask's transfers between workers)."""
    raw = np.zeros(a.nbytes + 1, np.uint8)
    view = raw[1:].view(a.dtype).reshape(a.shape)
    view[...] = a
    assert view.flags.c_contiguous and not view.flags.aligned
    return view


def test_unaligned_arrays_are_copied_and_counted():
    """Arrays whose data is not aligned to their element size are traced from an aligned copy
    (the kernels read elements whole), counted in transfer_stats, with the same results."""
    engine = refract.Engine()
    incident, normal = batch("float", n=301, seed=25)
    want = engine.trace(incident, normal, 1.0, 1.5)
    before = engine.transfer_stats()["bytes_converted"]
    got = engine.trace(unaligned(incident), unaligned(normal), 1.0, 1.5)
    for name in want:
        assert same_bits(got[name], want[name]), name
    assert engine.transfer_stats()["bytes_converted"] - before == incident.nbytes * 2
    w = np.linspace(450, 650, len(incident)).astype(np.float32)
    options = dict(material1="air", material2="water", outputs=["transmitted", "eta"])
    want = engine.trace(incident, normal, wavelength=w, **options)
    got = engine.trace(incident, normal, wavelength=unaligned(w), **options)
    for name in want:
        assert same_bits(got[name], want[name]), name


def test_cold_kernel_builds_print_nothing_on_stderr(tmp_path):
    """A fresh process with an empty PoCL cache compiles each kernel it traces with: nothing on
    its stderr (PoCL passes the compiler's diagnostics there, "N warnings generated."): a plain
    trace, and a scene with every effect and output in float and double."""
    code = """
import numpy as np, refract
rng = np.random.default_rng(1)
i = rng.normal(size=(64, 3)); i /= np.linalg.norm(i, axis=1, keepdims=True); i[:, 2] = -abs(i[:, 2])
n = np.array([0.0, 0.0, 1.0])
refract.trace(i, n, 1.0, 1.5)
scene = {"materials": {"MgF2": 1.38,
                       "dyed-water": {"index": "water", "absorption": {"kappa": 2e-6}}},
         "interfaces": [{"name": "mirror", "outside": "air", "inside": "gold"},
                        {"name": "lens", "outside": "air", "inside": "N-BK7",
                         "coating": [{"material": "MgF2", "thickness_nm": 99.64}]},
                        {"name": "pane", "outside": "dyed-water", "inside": "N-BK7"}],
         "rays": {"wavelength_nm": [450, 650]}, "dispersion": "formula",
         "outputs": list(refract.OUTPUTS)}
for p in ("float", "double"):
    r = refract.trace(i, n, scene=scene, precision=p, wavelength=np.linspace(450, 650, 64),
                      interface=np.arange(64) % 3, path_length=np.ones(64),
                      stokes=np.tile([1.0, 1.0, 0.0, 0.0], (64, 1)))
    assert set(r) == set(refract.OUTPUTS)
"""
    env = dict(os.environ, POCL_CACHE_DIR=str(tmp_path))
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""
