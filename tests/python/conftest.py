"""Shared fixtures of the Python package's tests: rays (random and hard cases), the C++ reference
(tests/python/engine_reference.cpp: Engine::trace on raw files) and the CLI.

Conventions: I points towards the surface, N into medium 1 (eta1); status 0 refracted, 1 TIR,
2 invalid input."""

import os
import pathlib
import subprocess

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
os.environ.setdefault("REFRACT_PLATFORM", "pocl")
os.environ.setdefault("POCL_CACHE_DIR", str(ROOT / "build" / "pocl-cache"))
REFERENCE = pathlib.Path(os.environ.get("REFRACT_PY_REFERENCE",
                                        ROOT / "build/tests/python/refract-py-reference"))
CLI = pathlib.Path(os.environ.get("REFRACT_CLI", ROOT / "build" / "refract"))

import refract  # noqa: E402  (after the environment is set)

POISON = {np.float32: np.float32(np.nan), np.float64: np.nan, np.uint8: 255}


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def random_rays(n, seed=1):
    rng = np.random.default_rng(seed)
    return unit(rng.normal(size=(n, 3))), unit(rng.normal(size=(n, 3)))


def hard_rays():
    """Grazing rays from both sides, normal incidence, rays around glass's critical angle from
    inside (TIR and not), I·N = +0 and -0, and invalid inputs (NaN, Inf, zero-length I and N)."""
    inc, nor = [], []
    z = np.array([0.0, 0.0, 1.0])
    for e in [1e-1, 1e-3, 1e-5, 1e-7, 1e-9, 0.0]:
        for sign in (-1, 1):
            inc.append([np.sqrt(1 - e * e), 0.0, sign * e])
            nor.append(z)
    critical = np.arcsin(1 / 1.5)
    for d in [-1e-3, -1e-6, -1e-7, 0.0, 1e-7, 1e-6, 1e-3]:
        a = critical + d
        inc.append([np.sin(a), 0.0, np.cos(a)])  # leaving the glass (I·N > 0)
        nor.append(z)
    inc += [[0, 0, -1], [0, 0, 1], [1, 0, -0.0], [1, 0, 0.0]]
    nor += [z, z, z, z]
    inc += [[np.nan, 0, -1], [np.inf, 0, -1], [0, 0, 0], [0.6, 0, -0.8]]
    nor += [z, z, z, [0, 0, 0]]
    return np.array(inc, dtype=np.float64), np.array(nor, dtype=np.float64)


def batch(precision, n=3000, seed=1):
    dtype = np.float64 if precision == "double" else np.float32
    i, nn = random_rays(n, seed)
    hi, hn = hard_rays()
    return (np.ascontiguousarray(np.vstack([i, hi]), dtype),
            np.ascontiguousarray(np.vstack([nn, hn]), dtype))


def reference_trace(tmp_path, incident, normal, eta1, eta2, method, form, precision):
    """Engine::trace (the C++ API) on the same rays: (T, R, status)."""
    assert REFERENCE.exists(), f"{REFERENCE} is not built (cmake --build build)"
    files = {k: tmp_path / f"{k}.bin" for k in ("i", "n", "t", "r", "s")}
    incident.tofile(files["i"])
    normal.tofile(files["n"])
    n = incident.shape[0]
    subprocess.run([str(REFERENCE), "trace", method, form, precision, repr(eta1), repr(eta2),
                    str(n)] + [str(files[k]) for k in "intrs"], check=True)
    t = np.fromfile(files["t"], incident.dtype).reshape(n, 3)
    r = np.fromfile(files["r"], incident.dtype).reshape(n, 3)
    s = np.fromfile(files["s"], np.uint8)
    return t, r, s


def same_bits(a, b):
    """Bit for bit (NaN payloads and the sign of zero included)."""
    a, b = np.ascontiguousarray(a), np.ascontiguousarray(b)
    if a.dtype != b.dtype or a.shape != b.shape:
        return False
    width = {1: np.uint8, 4: np.uint32, 8: np.uint64}[a.dtype.itemsize]
    return np.array_equal(a.view(width), b.view(width))


def poisoned(shape, dtype):
    return np.full(shape, POISON[dtype], dtype)


@pytest.fixture(scope="session")
def engine():
    return refract.default_engine()
