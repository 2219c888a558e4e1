"""refract.dask on a 2-process LocalCluster: bit-identical to a direct call, one Engine per
worker process, built once and reused."""

import numpy as np
import pytest

import refract
from conftest import batch, same_bits

da = pytest.importorskip("dask.array")
distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def client():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        with distributed.Client(cluster) as c:
            yield c


def test_dask_trace_bit_identical_to_a_direct_call(client):
    incident, normal = batch("float", n=40000, seed=7)
    direct = refract.trace(incident, normal, 1.0, 1.5, method="other")
    r = refract.dask.trace(da.from_array(incident, chunks=(5000, 3)),
                           da.from_array(normal, chunks=(5000, 3)), 1.0, 1.5, method="other")
    assert isinstance(r["transmitted"], da.Array)
    computed = dict(zip(r, client.compute(list(r.values()), sync=True)))
    for name in refract.DEFAULT_OUTPUTS:
        assert same_bits(computed[name], direct[name]), name
    engines = client.run(lambda: __import__("refract.dask").dask.engines_made)
    assert len(engines) == 2 and all(v <= 1 for v in engines.values())
    assert sum(engines.values()) >= 1


def test_dask_scene_trace(client):
    incident, normal = batch("double", n=6000, seed=8)
    w = np.linspace(400, 700, incident.shape[0])
    options = dict(material1="air", material2="water", outputs=["transmitted", "reflectance"],
                   precision="double")
    direct = refract.trace(incident, normal, wavelength=w, **options)
    r = refract.dask.trace(da.from_array(incident, chunks=(1000, 3)),
                           da.from_array(normal, chunks=(1000, 3)),
                           wavelength=da.from_array(w, chunks=1000), **options)
    computed = dict(zip(r, client.compute(list(r.values()), sync=True)))
    for name in r:
        assert same_bits(computed[name], direct[name]), name


def test_dask_absorption_and_polarisation(client):
    """path_length (n,) and stokes (n,4) chunked along the rays, as refract.trace takes them."""
    from test_scene_effects import BOTH, rays

    incident, normal, path_length, stokes = rays("float", n=6000, seed=9)
    direct = refract.trace(incident, normal, scene=BOTH, path_length=path_length, stokes=stokes)
    r = refract.dask.trace(da.from_array(incident, chunks=(1000, 3)),
                           da.from_array(normal, chunks=(1000, 3)), scene=BOTH,
                           path_length=da.from_array(path_length, chunks=1000),
                           stokes=da.from_array(stokes, chunks=(1000, 4)))
    assert sorted(r) == sorted(BOTH["outputs"])
    computed = dict(zip(r, client.compute(list(r.values()), sync=True)))
    for name in r:
        if name != "transmittance":
            assert same_bits(computed[name], direct[name]), name
    # On PoCL a ray's float transmittance (Beer-Lambert's exp) can differ by an ulp with its
    # place in the batch, through the C++ SceneTracer as well (ray 2996 here: 0.33551326 within
    # this batch or rays 2988-3003, 0.33551323 alone or within 2000-2999; likely the vectorised
    # work-group body against its remainder). Chunks of 1000 move rays: 1 of 6027 rays, 1 ulp.
    ulps = np.abs(computed["transmittance"].view(np.int32).astype(np.int64)
                  - direct["transmittance"].view(np.int32))
    assert ulps.max() <= 1 and np.count_nonzero(ulps) <= 3


@pytest.mark.parametrize("shape", [(3,), (1, 3)])
def test_dask_one_normal_and_outputs_as_a_comma_string(client, shape):
    """One normal serves every ray and outputs may be one comma-separated string, as in
    refract.trace and the CLI (--normal x,y,z, --outputs LIST)."""
    incident, _ = batch("float", n=3000, seed=10)
    one = np.array([0.0, 0.6, 0.8], np.float32).reshape(shape)
    direct = refract.trace(incident, one, 1.0, 1.5, outputs="transmitted,status")
    r = refract.dask.trace(da.from_array(incident, chunks=(1000, 3)), one, 1.0, 1.5,
                           outputs="transmitted,status")
    assert list(r) == ["transmitted", "status"]
    computed = dict(zip(r, client.compute(list(r.values()), sync=True)))
    for name in r:
        assert same_bits(computed[name], direct[name]), name


def test_dask_blocks_are_the_engines_arrays():
    """A block of each output is the array the engine wrote: one trace task per block and one
    getitem per output and block (no record array the outputs are copied through, no
    concatenation layer), and the blocks are the engine's arrays (64-byte aligned, their memory
    owned by the engine's capsule), not copies NumPy made.
    Run in this process (the synchronous scheduler), so the blocks can be looked at."""
    import dask

    incident, normal = batch("float", n=4000, seed=11)
    inputs = da.from_array(incident, chunks=(1000, 3)), da.from_array(normal, chunks=(1000, 3))
    r = refract.dask.trace(*inputs, 1.0, 1.5)
    graph = {}
    for a in r.values():
        graph.update(dict(a.__dask_graph__()))
    input_keys = set(dict(inputs[0].__dask_graph__())) | set(dict(inputs[1].__dask_graph__()))
    own = [k for k in graph if k not in input_keys]
    blocks, outputs = len(inputs[0].chunks[0]), len(r)
    assert len(own) == blocks * (1 + outputs), sorted(map(str, own))
    def owner(block):
        return type(block.base).__name__, block.ctypes.data % 64

    for name, a in r.items():
        looks = dask.compute(*[dask.delayed(owner)(b) for b in a.to_delayed().ravel()],
                             scheduler="sync")
        assert looks == (("PyCapsule", 0),) * blocks, name
