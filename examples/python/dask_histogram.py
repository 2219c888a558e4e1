"""2^28 rays through an air|N-BK7 interface on a Dask LocalCluster, reduced to a histogram of the
transmitted rays' angles from the normal, chunk by chunk: no process ever holds all the rays.

    build/venv/bin/python3 examples/python/dask_histogram.py [--log2-rays 28] [--workers 2]

Each chunk is generated on the worker that traces it (directions uniform over the hemisphere
facing the surface, I towards the surface; one normal, N = +z into medium 1, the air, for every
ray) and traced there with that worker process's one Engine (refract.dask); only the
histogram's counts come back.
"""

import argparse
import math
import time

import dask.array as da
import distributed
import numpy as np

import refract
import refract.dask


#: One normal for every ray: +z, into medium 1 (the air).
NORMAL = np.float32([0, 0, 1])


def incident_block(block_info=None):
    """Rays of one chunk: unit directions uniform over the hemisphere with I·N < 0 (coming down
    onto the surface). Archimedes: z uniform on (-1, 0] and the azimuth uniform make the
    directions uniform, in float32 throughout (a tenth of the time of normalising Gaussian
    vectors in float64, so that generating a chunk does not outweigh tracing it)."""
    (start, stop), _ = block_info[None]["array-location"]
    rng = np.random.default_rng(start)  # one seed per chunk: the same rays on any cluster
    u = rng.random((2, stop - start), dtype=np.float32)
    v = np.empty((stop - start, 3), np.float32)
    z = v[:, 2]
    np.negative(u[0], out=z)
    r = np.sqrt(np.float32(1) - z * z)
    phi = u[1] * np.float32(2 * np.pi)
    np.multiply(r, np.cos(phi), out=v[:, 0])
    np.multiply(r, np.sin(phi), out=v[:, 1])
    return v


def exit_angle_deg(t):
    # T points into the glass (-z): its angle from -N.
    return np.degrees(np.arccos(np.clip(-t[:, 2], -1, 1)))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--log2-rays", type=int, default=28)
    p.add_argument("--log2-chunk", type=int, default=22)
    p.add_argument("--workers", type=int, default=2)
    a = p.parse_args()
    n, chunk = 1 << a.log2_rays, 1 << a.log2_chunk
    chunks = ((chunk,) * (n // chunk) + ((n % chunk,) if n % chunk else ()), (3,))
    with distributed.LocalCluster(n_workers=a.workers, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        incident = da.map_blocks(incident_block, chunks=chunks, dtype=np.float32)
        r = refract.dask.trace(incident, NORMAL, material1="air", material2="N-BK7",
                               outputs=["transmitted"])
        angles = r["transmitted"].map_blocks(exit_angle_deg, drop_axis=1, dtype=np.float64)
        counts, edges = da.histogram(angles, bins=90, range=(0, 90))
        t0 = time.perf_counter()
        counts = counts.compute()
        seconds = time.perf_counter() - t0
        engines = client.run(lambda: __import__("refract.dask").dask.engines_made)
        # Peak resident memory of each worker process (KiB on Linux): a few chunks, not the batch.
        peak_kib = client.run(lambda: __import__("resource").getrusage(0).ru_maxrss)
    critical = math.degrees(math.asin(refract.material("air").index(587.56)
                                      / refract.material("N-BK7").index(587.56)))
    print(f"{n} rays (2^{a.log2_rays}) in chunks of 2^{a.log2_chunk} on {a.workers} worker "
          f"processes: {seconds:.2f} s, {n / seconds / 1e6:.1f} Mrays/s "
          f"(engines per worker: {sorted(engines.values())})")
    print(f"rays counted: {int(counts.sum())}; largest exit angle bin: "
          f"{edges[np.nonzero(counts)[0].max()]:.0f}-{edges[np.nonzero(counts)[0].max() + 1]:.0f}"
          f" deg (the critical angle of N-BK7 to air at the d line: {critical:.2f} deg)")
    print(f"peak RSS per worker: {[f'{v / 1024:.0f} MiB' for v in peak_kib.values()]} for "
          f"{n * 12 * 2 / 2**30:.1f} GiB of incident and transmitted directions in all")
    peak = int(np.argmax(counts))
    print(f"most rays exit at {edges[peak]:.0f}-{edges[peak + 1]:.0f} deg")
    assert int(counts.sum()) == n


if __name__ == "__main__":
    main()
