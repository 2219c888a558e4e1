"""An Engine on a user's pyopencl context and queue, tracing pyopencl arrays in place after the
user's events and returning a pyopencl.Event."""

import numpy as np
import pytest

import refract
from conftest import batch, same_bits

cl = pytest.importorskip("pyopencl")
cla = pytest.importorskip("pyopencl.array")


@pytest.fixture(scope="module")
def user():
    platform = next(p for p in cl.get_platforms() if "Portable" in p.name)
    context = cl.Context(devices=platform.get_devices())
    return context, cl.CommandQueue(context)


def test_traces_the_users_buffers_after_their_events(user):
    context, queue = user
    engine = refract.Engine.from_pyopencl(context, queue)
    incident, normal = batch("float", n=4000, seed=3)
    later_incident, _ = batch("float", n=4000, seed=4)
    d_i = cla.to_device(queue, incident)
    d_n = cla.to_device(queue, normal)
    out = {"transmitted": cla.empty(queue, incident.shape, np.float32)}
    out["transmitted"].fill(np.float32(np.nan))
    gate = cl.UserEvent(context)
    result, event = engine.enqueue_trace(d_i, d_n, 1.0, 1.5, out=out, wait_for=[gate])
    assert isinstance(event, cl.Event)
    assert result["transmitted"] is out["transmitted"]
    # The kernel waits for the user's event; the input buffer is changed in the meantime (from a
    # second queue): the kernel reads the buffer itself, not a copy made at enqueue time.
    other = cl.CommandQueue(context)
    cl.enqueue_copy(other, d_i.data, later_incident, is_blocking=True)
    assert event.command_execution_status != cl.command_execution_status.COMPLETE
    gate.set_status(cl.command_execution_status.COMPLETE)
    event.wait()
    host = refract.trace(later_incident, normal, 1.0, 1.5)
    for name in refract.DEFAULT_OUTPUTS:
        assert same_bits(result[name].get(queue), host[name]), name


def test_offsets_and_planar_arrays(user):
    context, queue = user
    engine = refract.Engine.from_pyopencl(context, queue)
    incident, normal = batch("float", n=1000, seed=5)
    d_i = cla.to_device(queue, np.ascontiguousarray(incident.T))
    d_n = cla.to_device(queue, np.ascontiguousarray(normal.T))
    result, event = engine.enqueue_trace(d_i, d_n, 1.0, 1.5, outputs=("transmitted", "status"))
    event.wait()
    host = refract.trace(incident, normal, 1.0, 1.5)
    assert same_bits(result["transmitted"].get(queue).T, host["transmitted"])
    # An (n,3) array's tail from ray 10 on: an offset in whole rays.
    d_rows = cla.to_device(queue, incident)
    d_norm = cla.to_device(queue, normal)
    tail_i, tail_n = d_rows[10:], d_norm[10:]
    result, event = engine.enqueue_trace(tail_i, tail_n, 1.0, 1.5)
    event.wait()
    assert same_bits(result["status"].get(queue), host["status"][10:])


def test_interop_errors(user):
    context, queue = user
    engine = refract.Engine.from_pyopencl(context, queue)
    d = cla.zeros(queue, (10, 3), np.float32)
    with pytest.raises(refract.ArgumentError, match="pyopencl.array.Array"):
        engine.enqueue_trace(np.zeros((10, 3), np.float32), d, 1.0, 1.5)
    with pytest.raises(refract.ArgumentError, match="eta2"):
        engine.enqueue_trace(d, d, 1.0, -1.0)
    other_context = cl.Context(devices=context.devices)
    foreign = cla.zeros(cl.CommandQueue(other_context), (10, 3), np.float32)
    with pytest.raises(refract.ArgumentError, match="another OpenCL context"):
        engine.enqueue_trace(foreign, d, 1.0, 1.5)
    with pytest.raises(refract.ArgumentError, match="from_pyopencl"):
        refract.Engine().enqueue_trace(d, d, 1.0, 1.5)


def test_float64_arrays_trace_in_double_or_are_refused(user):
    """float64 device arrays without a precision trace in the double tier, bit for bit as the
    host trace does; with a float tier asked for they are refused, naming the dtype (a device
    array is read in place, never converted), and float32 arrays under precision='double' too."""
    context, queue = user
    engine = refract.Engine.from_pyopencl(context, queue)
    incident, normal = batch("double", n=1000, seed=8)
    assert incident.dtype == np.float64
    n = len(incident)
    d_i, d_n = cla.to_device(queue, incident), cla.to_device(queue, normal)
    result, event = engine.enqueue_trace(d_i, d_n, 1.0, 1.5)
    event.wait()
    host = engine.trace(incident, normal, 1.0, 1.5, precision="double")
    for name in ("transmitted", "reflected", "status"):
        got = result[name].get()
        assert got.dtype == host[name].dtype, name
        assert same_bits(got, host[name]), name
    for precision in ("float", "float32", "float-fast", "mixed"):
        with pytest.raises(refract.ArgumentError,
                           match=f"incident is \\({n}, 3\\) float64 but precision '{precision}' "
                                 "reads float32 rays in place"):
            engine.enqueue_trace(d_i, d_n, 1.0, 1.5, precision=precision)
    f_i = cla.to_device(queue, incident.astype(np.float32))
    f_n = cla.to_device(queue, normal.astype(np.float32))
    with pytest.raises(refract.ArgumentError, match=f"incident is \\({n}, 3\\) float32 but "
                                                    "precision 'double' reads float64"):
        engine.enqueue_trace(f_i, f_n, 1.0, 1.5, precision="double")
    with pytest.raises(refract.ArgumentError, match=f"normal is \\({n}, 3\\) float32"):
        engine.enqueue_trace(d_i, f_n, 1.0, 1.5)


USERS_KERNEL = """
__kernel void mine(__global const float* i, __global const float* n, __global float* t,
                   __global int* tir) {
  size_t k = get_global_id(0);
  refract_vec3_x1 a = refract_make_vec3_x1(i[3 * k], i[3 * k + 1], i[3 * k + 2]);
  refract_vec3_x1 b = refract_make_vec3_x1(n[3 * k], n[3 * k + 1], n[3 * k + 2]), out;
  tir[k] = refract_heckbert_stable_x1(a, b, 1.0f, 1.5f, &out);
  t[3 * k] = out.x; t[3 * k + 1] = out.y; t[3 * k + 2] = out.z;
}"""


def test_a_users_kernel_with_the_device_functions(user):
    """refract.device_functions_source() in front of a user's pyopencl kernel: its T and TIR
    mask are the library's bit for bit."""
    context, queue = user
    program = cl.Program(context, refract.device_functions_source() + USERS_KERNEL).build()
    incident, normal = batch("float", n=256, seed=9)
    # Rays entering medium 2 (I.N < 0), as the device functions take them.
    incident[np.einsum("ij,ij->i", incident, normal) > 0] *= -1
    d_i, d_n = cla.to_device(queue, incident), cla.to_device(queue, normal)
    d_t = cla.empty(queue, incident.shape, np.float32)
    d_tir = cla.empty(queue, (len(incident),), np.int32)
    program.mine(queue, (len(incident),), None, d_i.data, d_n.data, d_t.data, d_tir.data)
    host = refract.trace(incident, normal, 1.0, 1.5, outputs=["transmitted", "status"])
    assert same_bits(d_t.get(), host["transmitted"])
    valid = host["status"] != 2  # the batch's last rows are invalid input (zero, NaN)
    assert valid.sum() >= 250
    assert np.array_equal((d_tir.get() != 0)[valid], host["status"][valid] == 1)


def test_a_users_kernel_with_the_device_functions_builds_silently(tmp_path):
    """The same kernel built by pyopencl in a fresh process with an empty PoCL cache: no
    CompilerWarning (pyopencl's warning for a non-empty build log, made an error) and nothing on
    stderr (where PoCL prints "N warnings generated.": for this program it does so with an empty
    build log, so the log alone cannot tell)."""
    import os
    import subprocess
    import sys
    code = f"""
import warnings, pyopencl as cl, refract
warnings.simplefilter("error", cl.CompilerWarning)
platform = next(p for p in cl.get_platforms() if "Portable" in p.name)
context = cl.Context(devices=platform.get_devices())
cl.Program(context, refract.device_functions_source() + {USERS_KERNEL!r}).build()
"""
    env = dict(os.environ, POCL_CACHE_DIR=str(tmp_path / "pocl"),
               PYOPENCL_CACHE_DIR=str(tmp_path / "pyopencl"), PYOPENCL_NO_CACHE="1")
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""
