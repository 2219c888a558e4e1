"""Python's refract.trace against the C++ Engine::trace, in one run, plus Dr.Jit on the same NumPy
arrays (what a Python user would write instead). Reported, not a timed test:

    build/venv/bin/python3 bench/python_bench.py [--log2 24] [--rounds 5]

- 2^N rays, Heckbert stable float, packed (n,3) float32, T, R and status: the median seconds of
  a call (REPEATS calls per round, the median of each round; rounds interleaved: C++ (its own
  process, tests/python/engine_reference.cpp), refract.trace with out= given, refract.trace
  allocating its outputs, Dr.Jit).
- 1 ray: the per-call overhead in us, C++ and Python.
- Dr.Jit (LLVM back end, frozen): Heckbert's textbook formula (as bench/peers/drjit_peer.py), from
  the NumPy arrays to NumPy arrays (the conversions each way included: Dr.Jit keeps its own
  memory).
Conventions: I towards the surface, N into medium 1 (eta1 = 1), eta2 = 1.5.
"""

import argparse
import os
import pathlib
import platform
import statistics
import subprocess
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
os.environ.setdefault("REFRACT_PLATFORM", "pocl")
os.environ.setdefault("POCL_CACHE_DIR", str(ROOT / "build" / "pocl-cache"))
import refract  # noqa: E402

REFERENCE = ROOT / "build/tests/python/refract-py-reference"


def rays(n):
    # The same rays as the C++ side's (normal(0,1) directions, N = +z): the figures compare
    # one kernel's time, not the data.
    rng = np.random.default_rng(1)
    i = rng.standard_normal((n, 3), dtype=np.float32)
    i /= np.linalg.norm(i, axis=1, keepdims=True)
    nn = np.zeros((n, 3), np.float32)
    nn[:, 2] = 1
    return i, nn


def median_call(f, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def cpp_median(n, repeats):
    out = subprocess.run([str(REFERENCE), "time", str(n), str(repeats), "1"], check=True,
                         capture_output=True, text=True).stdout
    return float(out.split()[-1])


def drjit_callable(i, nn):
    import drjit as dr
    from drjit.llvm import Array3f, Float

    def refract_textbook(a, b):
        eta = Float(1.0 / 1.5)
        c1 = -dr.dot(a, b)
        cos2 = 1.0 - eta * eta * (1.0 - c1 * c1)
        tir = cos2 < 0.0
        t = dr.select(tir, Array3f(0.0), eta * a + (eta * c1 - dr.sqrt(cos2)) * b)
        return t, a + 2.0 * c1 * b, tir

    frozen = dr.freeze(refract_textbook)

    def call():
        a = Array3f(*(Float(np.ascontiguousarray(i[:, c])) for c in range(3)))
        b = Array3f(*(Float(np.ascontiguousarray(nn[:, c])) for c in range(3)))
        t, r, tir = frozen(a, b)
        dr.eval(t, r, tir)
        # (n,3) C-order arrays as refract returns them: NumPy's (3,n) view of the result,
        # transposed into rows.
        return (np.ascontiguousarray(np.asarray(t).T), np.ascontiguousarray(np.asarray(r).T),
                np.asarray(tir).astype(np.uint8))

    return call, dr.__version__


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--log2", type=int, default=24)
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--small-repeats", type=int, default=2000)
    a = p.parse_args()
    n = 1 << a.log2
    i, nn = rays(n)
    engine = refract.default_engine()
    out = {"transmitted": np.empty_like(i), "reflected": np.empty_like(i),
           "status": np.empty(n, np.uint8)}
    engine.trace(i, nn, 1.0, 1.5, out=out)
    drjit_call, drjit_version = drjit_callable(i, nn)
    for _ in range(2):
        drjit_call()
    i1, n1 = i[:1].copy(), nn[:1].copy()
    out1 = {"transmitted": np.empty_like(i1), "reflected": np.empty_like(i1),
            "status": np.empty(1, np.uint8)}
    engine.trace(i1, n1, 1.0, 1.5, out=out1)
    rows = {k: [] for k in ("cpp", "py_out", "py_alloc", "drjit", "cpp_1", "py_1", "py_1_alloc")}
    for _ in range(a.rounds):
        rows["cpp"].append(cpp_median(n, a.repeats))
        rows["py_out"].append(median_call(lambda: engine.trace(i, nn, 1.0, 1.5, out=out),
                                          a.repeats))
        rows["py_alloc"].append(median_call(lambda: engine.trace(i, nn, 1.0, 1.5), a.repeats))
        rows["drjit"].append(median_call(drjit_call, a.repeats))
        rows["cpp_1"].append(cpp_median(1, a.small_repeats))
        rows["py_1"].append(median_call(lambda: engine.trace(i1, n1, 1.0, 1.5, out=out1),
                                        a.small_repeats))
        rows["py_1_alloc"].append(median_call(lambda: refract.trace(i1, n1, 1.0, 1.5),
                                              a.small_repeats))
    med = {k: statistics.median(v) for k, v in rows.items()}
    rng = {k: (min(v), max(v)) for k, v in rows.items()}
    print(f"refract Python benchmark: {platform.node()}, {os.cpu_count()} CPUs, device "
          f"{engine.device['description']}")
    print(f"2^{a.log2} rays, Heckbert stable float, packed float32, T+R+status; medians of "
          f"{a.rounds} rounds (each the median of {a.repeats} calls), rounds interleaved")
    for key, label in (("cpp", "C++ Engine::trace"), ("py_out", "refract.trace, out= given"),
                       ("py_alloc", "refract.trace, outputs allocated"),
                       ("drjit", f"Dr.Jit {drjit_version} (textbook), NumPy in and out")):
        print(f"  {label:44s} {med[key] * 1e3:9.2f} ms  {n / med[key] / 1e6:7.1f} Mrays/s  "
              f"[{rng[key][0] * 1e3:.2f}-{rng[key][1] * 1e3:.2f} ms]  "
              f"{med[key] / med['cpp']:.3f} x C++")
    print(f"1-ray call (medians of {a.rounds} rounds of {a.small_repeats} calls):")
    for key, label in (("cpp_1", "C++ Engine::trace"), ("py_1", "Python Engine.trace, out= given"),
                       ("py_1_alloc", "refract.trace, outputs allocated")):
        print(f"  {label:44s} {med[key] * 1e6:9.1f} us  [{rng[key][0] * 1e6:.1f}-"
              f"{rng[key][1] * 1e6:.1f}]")
    print(f"Python over C++ per 1-ray call: +{(med['py_1'] - med['cpp_1']) * 1e6:.1f} us (out=), "
          f"+{(med['py_1_alloc'] - med['cpp_1']) * 1e6:.1f} us (allocating)")


if __name__ == "__main__":
    main()
