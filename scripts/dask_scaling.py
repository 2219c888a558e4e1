#!/usr/bin/env python3
"""refract.dask over data already on the workers, against a direct refract.trace of the same
rays, per machine, and the table.

  build/venv/bin/python3 scripts/dask_scaling.py run [--log2-rays 24] [--log2-chunk 22]
      [--rounds 3] [--repeats 3] [--workers 1,2] [--task-threads 1,2] [--compare-commit REV]
      [--out DIR]
      For each round, each worker count W and each count of task threads per worker T
      (alternating): a LocalCluster of W worker processes of T task threads each (each worker's
      PoCL uses cores/W threads, POCL_MAX_PTHREAD_COUNT, so that W workers share the machine as
      W machines would not; with T = 2 a worker's second thread runs the next block's trace, and
      the per-output tasks and Dask's bookkeeping of the last, while its first waits on the
      device), rays made on the workers and
      persisted (unit I and N, I.N < 0, float32, chunks of 2^22 rays), then, each --repeats
      times, with the median kept:
        direct    refract.trace of all the rays in one call, in a worker process (the same
                  threads as each worker has), the inputs already there: the median of calls
                  2-5 (the first, which also allocates and touches the engine's buffers for the
                  size, is kept as "direct, first call");
        direct, all at once
                  with W > 1: every worker traces its own 1/W of the rays in one call, all at
                  the same time (as a persist's W workers run): the slowest worker's median of
                  calls 2-5, the machine's rate per worker process when W share its memory;
        persist   refract.dask.trace(I, N, 1.0, 1.5) with its outputs (T, R, status) persisted
                  on the workers: the trace as a pipeline stage, nothing gathered;
        reduce    the same, reduced to the count of TIR rays and the sum of T (what travels to
                  the client is two numbers per chunk);
        gather    the same, every output computed into the client (25 B a ray travel);
        empty     a task per chunk that returns its chunk's row count: Dask's own cost per
                  chunk, with no trace.
      With --compare-commit REV, refract.dask as it was at REV (python/refract/dask.py of that
      commit, from git) runs beside the installed one in every round ("persist (REV)"),
      shipped to the workers.
      Writes DIR/runs.json (every sample, the machine, the command) and DIR/summary.md
      (default docs/results/dask-<date>-<cpu>/).
  scripts/dask_scaling.py table DIR [DIR ...]
      prints the Markdown table of each DIR; scripts/docs_tables.py write puts them into
      docs/scaling.md for every machine of docs/results/machines.json.

The target (docs/scaling.md): persist at >= 0.7x the direct call's rays per second per worker
process. Reported, never asserted in a test.
"""
import argparse
import datetime
import importlib.util
import json
import os
import pathlib
import re
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
TARGET = 0.7


def machine():
    model, flags = "unknown CPU", set()
    with open("/proc/cpuinfo") as f:
        for line in f:
            if line.startswith("model name") and model == "unknown CPU":
                model = line.split(":", 1)[1].strip()
            elif line.startswith("flags") and not flags:
                flags = set(line.split(":", 1)[1].split())
    isa = ("AVX-512" if "avx512f" in flags else "AVX2" if "avx2" in flags else "SSE2")
    return {"cpu": model, "isa": isa, "cores": os.cpu_count()}


# ---- Run on the workers ----

def make_rays(block_id, rows, seed):
    """One chunk of rays: unit I and N from a generator seeded by the chunk's index, I turned
    against N (entering medium 2)."""
    import numpy as np
    rng = np.random.default_rng([seed, block_id])
    v = rng.standard_normal((2, rows, 3))
    v /= np.linalg.norm(v, axis=2, keepdims=True)
    i, n = v[0], v[1]
    i[np.einsum("ij,ij->i", i, n) > 0] *= -1
    return np.stack([i, n]).astype(np.float32)


def direct_trace(*blocks):
    """The whole batch in one refract.trace call on this worker's Engine, five times: the first
    call's seconds and the median of the other four."""
    import numpy as np
    import refract.dask
    i = np.concatenate([b[0] for b in blocks])
    n = np.concatenate([b[1] for b in blocks])
    engine = refract.dask.worker_engine()
    engine.trace(i[:4096], n[:4096], 1.0, 1.5)  # the batch program built
    seconds = []
    for _ in range(5):
        start = time.perf_counter()
        engine.trace(i, n, 1.0, 1.5)
        seconds.append(time.perf_counter() - start)
    return seconds[0], statistics.median(seconds[1:])


def worker_device():
    import refract.dask
    return refract.dask.worker_engine().device["description"]


def rows_of(block):
    import numpy as np
    return np.array([block.shape[0]])


# ---- The client ----

def median(v):
    return statistics.median(v)


def one_cluster(workers, task_threads, args, compare_path):
    import dask
    import dask.array as da
    import distributed
    import numpy as np

    import refract.dask
    threads = max(1, (os.cpu_count() or 1) // workers)
    env = {"POCL_MAX_PTHREAD_COUNT": str(threads), "OMP_NUM_THREADS": "1",
           "REFRACT_PLATFORM": os.environ.get("REFRACT_PLATFORM", "pocl")}
    if "POCL_CACHE_DIR" in os.environ:
        env["POCL_CACHE_DIR"] = os.environ["POCL_CACHE_DIR"]
    samples = {}
    with distributed.LocalCluster(n_workers=workers, threads_per_worker=task_threads,
                                  processes=True, dashboard_address=None, env=env,
                                  memory_limit=None) as cluster, \
            distributed.Client(cluster) as client:
        compare = None
        if compare_path:
            client.upload_file(str(compare_path))
            spec = importlib.util.spec_from_file_location(compare_path.stem, compare_path)
            compare = importlib.util.module_from_spec(spec)
            sys.modules[compare_path.stem] = compare
            spec.loader.exec_module(compare)
        n, chunk = 1 << args.log2_rays, 1 << args.log2_chunk
        chunks = n // chunk
        # Rays made on the workers and kept there (a worker's share of the chunks each).
        made = [dask.delayed(make_rays)(k, chunk, 11) for k in range(chunks)]
        both = da.concatenate([da.from_delayed(m, (2, chunk, 3), np.float32) for m in made],
                              axis=1).rechunk((2, chunk, 3))
        both = client.persist(both)
        distributed.wait(both)
        incident, normal = both[0], both[1]
        incident, normal = client.persist([incident, normal])
        distributed.wait([incident, normal])
        devices = sorted(set(client.run(worker_device).values()))

        def timed(name, work):
            start = time.perf_counter()
            work()
            samples.setdefault(name, []).append(time.perf_counter() - start)

        def persist(module):
            r = module.trace(incident, normal, 1.0, 1.5)
            done = client.persist(list(r.values()))
            distributed.wait(done)
            del done

        def reduce():
            r = refract.dask.trace(incident, normal, 1.0, 1.5)
            dask.compute((r["status"] == 1).sum(), r["transmitted"].sum(axis=0))

        def gather():
            r = refract.dask.trace(incident, normal, 1.0, 1.5)
            client.compute(list(r.values()), sync=True)

        def empty():
            tasks = [dask.delayed(rows_of)(b) for b in incident.to_delayed().ravel()]
            assert sum(int(c[0]) for c in dask.compute(*tasks)) == n

        # Warm: every worker builds its programs and PoCL's functions for the chunk's size.
        for _ in range(2 * workers):
            persist(refract.dask)
        if compare:
            persist(compare)
        # The direct call on one worker, its inputs moved there before the clock starts.
        parts = [both.blocks[:, k:k + 1].to_delayed().ravel()[0] for k in range(chunks)]
        target = list(client.scheduler_info()["workers"])[0]
        futures = client.compute(parts, workers=[target])
        distributed.wait(futures)
        # Each worker's share of the chunks on it, for the direct calls all at once.
        names = list(client.scheduler_info()["workers"])
        shares = [client.compute(parts[w::workers], workers=[name])
                  for w, name in enumerate(names)]
        distributed.wait([f for share in shares for f in share])
        for _ in range(args.repeats):
            first, second = client.submit(direct_trace, *futures, workers=[target],
                                          pure=False).result()
            samples.setdefault("direct, first call", []).append(first)
            samples.setdefault("direct", []).append(second)
            if workers > 1:
                calls = [client.submit(direct_trace, *share, workers=[name], pure=False)
                         for share, name in zip(shares, names)]
                slowest = max(call.result()[1] for call in calls)
                samples.setdefault("direct, all at once", []).append(slowest)
            timed("persist", lambda: persist(refract.dask))
            if compare:
                timed(f"persist ({args.compare_commit})", lambda: persist(compare))
            timed("reduce", reduce)
            timed("empty", empty)
        for _ in range(max(1, args.repeats // 3)):
            timed("gather", gather)
        # Where a persist's time goes: the trace tasks' own compute time (the engine's trace of
        # each chunk on its worker) against the wall time, and the other tasks Dask runs.
        breakdown = []
        for _ in range(args.repeats):
            with distributed.get_task_stream(client) as stream:
                start = time.perf_counter()
                persist(refract.dask)
                wall = time.perf_counter() - start
            trace_s, other_s, others = 0.0, 0.0, 0
            traces = {}  # worker -> [(start, stop)] of its trace tasks (the task stream's clock)
            for task in stream.data:
                key = task["key"][0] if isinstance(task["key"], tuple) else task["key"]
                spans = [(ss["start"], ss["stop"]) for ss in task["startstops"]
                         if ss["action"] == "compute"]
                busy = sum(b - a for a, b in spans)
                if str(key).startswith("refract-trace-"):
                    trace_s += busy
                    traces.setdefault(task["worker"], []).extend(spans)
                else:
                    other_s, others = other_s + busy, others + 1
            # Where the rest of the wall time goes. The task stream's times are each worker's
            # clock shifted by the scheduler's estimate of its offset, so only differences
            # within one worker are compared: the time a worker spends between the end of one
            # trace and the start of its next (the per-output tasks, the worker's bookkeeping,
            # the scheduler's messages), summed over the workers and divided by their number;
            # and the wall time outside the longest worker's first-to-last trace span (building
            # and submitting the graph, the scheduler's round trip to the workers, the last
            # block's per-output tasks, the reply to the client).
            between = sum(max(0.0, b[0] - a[1]) for spans in traces.values()
                          for a, b in zip(sorted(spans), sorted(spans)[1:])) / len(traces)
            span = max(max(b for _, b in spans) - min(a for a, _ in spans)
                       for spans in traces.values())
            breakdown.append({"wall": wall, "trace_tasks": trace_s, "other_tasks": other_s,
                              "other_task_count": others, "between_traces": between,
                              "outside_traces": wall - span})
        del futures, shares
    return {"workers": workers, "task_threads": task_threads,
            "threads_per_worker_device": threads, "rays": n,
            "chunk": chunk, "devices": devices, "breakdown": breakdown,
            "seconds": {k: median(v) for k, v in samples.items()}, "samples": samples}


def run(args):
    m = machine()
    date = datetime.date.today().isoformat()
    tag = re.sub(r"[^a-z0-9]+", "-", f"{m['isa']} {m['cpu'].split()[0]}".lower()).strip("-")
    out = pathlib.Path(args.out or ROOT / "docs" / "results" / f"dask-{date}-{tag}")
    out.mkdir(parents=True, exist_ok=True)
    compare = None
    if args.compare_commit:
        # In a scratch folder, not DIR: the module is the commit's file, which git keeps.
        compare = pathlib.Path(tempfile.mkdtemp()) / f"dask_at_{args.compare_commit}.py"
        compare.write_bytes(subprocess.run(
            ["git", "-C", str(ROOT), "show", f"{args.compare_commit}:python/refract/dask.py"],
            check=True, capture_output=True).stdout)
    rounds = []
    for r in range(args.rounds):
        for w in args.workers:
            for t in args.task_threads:
                print(f"dask_scaling: round {r + 1}, {w} worker(s) of {t} task thread(s)",
                      file=sys.stderr, flush=True)
                result = one_cluster(w, t, args, compare)
                result["round"] = r + 1
                rounds.append(result)
    record = {"date": date, "machine": m, "command": " ".join([sys.argv[0]] + sys.argv[1:]),
              "load_average": os.getloadavg(), "compare_commit": args.compare_commit,
              "rounds": rounds}
    (out / "runs.json").write_text(json.dumps(record, indent=1) + "\n")
    (out / "summary.md").write_text(table(out) + "\n")
    print(table(out))


def table(folder):
    record = json.loads((pathlib.Path(folder) / "runs.json").read_text())
    m = record["machine"]
    by_workers = {}
    for r in record["rounds"]:
        by_workers.setdefault((r["workers"], r.get("task_threads", 1)), []).append(r)
    first = record["rounds"][0]
    lines = [f"Measured {record['date']} on {m['cpu']} ({m['cores']} cores, {m['isa']}), "
             f"device {', '.join(d.split(' (')[0] for d in first['devices'])}: "
             f"`{record['command']}` "
             f"(2^{first['rays'].bit_length() - 1} rays in chunks of "
             f"2^{first['chunk'].bit_length() - 1}; medians over rounds of per-round medians; "
             f"load average at the end {record['load_average'][0]:.1f}).", ""]
    kinds = ["persist"] + [k for k in first["seconds"] if k.startswith("persist (")]
    kinds += ["reduce", "gather"]
    head = ("| workers | task threads | PoCL threads | direct alone, Mrays/s per process (first "
            "call) | direct, all at once, per process | "
            + " | ".join(f"{k} (per process; of alone / at once)" for k in kinds)
            + " | trace tasks' compute / wall (other tasks) | ms between traces / outside them "
            "| empty task, ms per chunk |")
    lines += [head, "|" + "---:|" * (8 + len(kinds))]
    for (w, t), rs in sorted(by_workers.items()):
        n = rs[0]["rays"]
        direct = median([r["seconds"]["direct"] for r in rs])
        first_call = median([r["seconds"]["direct, first call"] for r in rs])
        # With one worker, "all at once" is the direct call alone; each worker traces n / w.
        at_once = (median([r["seconds"]["direct, all at once"] for r in rs]) if w > 1
                   else direct)
        at_once_rate = n / w / at_once
        cells = [str(w), str(t), str(rs[0]["threads_per_worker_device"]),
                 f"{n / direct / 1e6:.0f} ({n / first_call / 1e6:.0f})",
                 f"{at_once_rate / 1e6:.0f}"]
        for k in kinds:
            s = median([r["seconds"][k] for r in rs])
            per = n / s / w
            cells.append(f"{n / s / 1e6:.0f} ({per / 1e6:.0f}; {per / (n / direct):.2f}x / "
                         f"{per / at_once_rate:.2f}x)")
        b = [x for r in rs for x in r["breakdown"]]
        share = median([x["trace_tasks"] / x["wall"] for x in b])
        cells.append(f"{share:.2f} ({b[0]['other_task_count']} tasks, "
                     f"{1e3 * median([x['other_tasks'] for x in b]):.1f} ms)")
        cells.append(" / ".join(f"{1e3 * median([x[k] for x in b]):.0f}" for k in
                                ("between_traces", "outside_traces"))
                     if "outside_traces" in b[0] else "-")
        empty = median([r["seconds"]["empty"] for r in rs])
        cells.append(f"{1e3 * empty / (n // rs[0]['chunk']):.1f}")
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", f"Target: persist >= {TARGET}x the direct call per worker process."]
    return "\n".join(lines)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run")
    r.add_argument("--log2-rays", type=int, default=24)
    r.add_argument("--log2-chunk", type=int, default=22)
    r.add_argument("--rounds", type=int, default=3)
    r.add_argument("--repeats", type=int, default=3)
    counts = lambda s: [int(x) for x in s.split(",")]  # noqa: E731
    r.add_argument("--workers", type=counts, default=[1, 2])
    r.add_argument("--task-threads", type=counts, default=[1, 2],
                   help="task threads per worker process (Dask's threads_per_worker)")
    r.add_argument("--compare-commit", metavar="REV",
                   help="run refract.dask as it was at this commit beside the installed one")
    r.add_argument("--out")
    t = sub.add_parser("table")
    t.add_argument("folders", nargs="+")
    args = p.parse_args()
    if args.command == "run":
        if args.log2_chunk > args.log2_rays:
            sys.exit("dask_scaling: --log2-chunk is larger than --log2-rays")
        run(args)
    else:
        print("\n\n".join(table(folder) for folder in args.folders))


if __name__ == "__main__":
    main()
