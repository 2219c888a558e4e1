"""Where one 2^22-ray chunk of examples/python/dask_histogram.py spends its time, in one process
(medians of 5): generating the rays, tracing them, the angles, the histogram.

    build/venv/bin/python3 docs/results/python/chunk_profile.py
"""
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, "examples/python")
import dask_histogram as ex  # noqa: E402
import refract  # noqa: E402

info = {None: {"array-location": [(0, 1 << 22), (0, 3)]}}
steps = {"generate I": lambda: ex.incident_block(info)}
i, n = steps["generate I"](), ex.NORMAL
engine = refract.Engine()
steps["trace (material1/2, T only)"] = lambda: engine.trace(
    i, n, material1="air", material2="N-BK7", outputs=["transmitted"])
t = steps["trace (material1/2, T only)"]()["transmitted"]
steps["exit angles"] = lambda: ex.exit_angle_deg(t)
a = ex.exit_angle_deg(t)
steps["histogram (90 bins)"] = lambda: np.histogram(a, bins=90, range=(0, 90))
for name, f in steps.items():
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    print(f"{name:32s} {statistics.median(times) * 1e3:8.1f} ms")
