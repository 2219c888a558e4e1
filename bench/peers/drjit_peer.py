#!/usr/bin/env python3
"""The Dr.Jit peer of refract-bench: a child process the bench starts and talks to over pipes.

Conventions, as in every peer: I points towards the surface, N is unit and points into medium 1
(the side I comes from, so I.N < 0 for the bench rays), eta = eta1/eta2 (incident over
transmitted index). Outputs per ray: T (zero vector under total internal reflection),
R = I + 2 c1 N, status (1 = TIR, 0 = refracted), float32 SoA, Heckbert's textbook formula.

Shared memory (a memfd of the bench, opened through /proc/<bench pid>/fd/<fd>), planar float32:
  I x, y, z planes (3 n floats) | N (3 n) | T (3 n) | R (3 n) | status (n bytes)
The bench writes I and N before starting this driver and reads T, R and status after `store`.

Protocol: one line per request on stdin, one line per reply on stdout.
  (start)   -> "ready {json}"  after the inputs were loaded and the kernel JIT-compiled
                               (warm-up), or "error <why>" and exit 1
  run K     -> "time <seconds>" for K calls, measured here (see run())
  store     -> "ok"            one call whose outputs are copied into T, R, status above
  quit / EOF -> exit
Anything else this process prints goes to stderr, so stray output cannot break the protocol.
"""

import argparse
import json
import mmap
import os
import re
import sys
import time


def reply(channel, text):
    channel.write(text + "\n")
    channel.flush()


def ir_text(ir):
    """The LLVM IR of a kernel_history() entry: a string or a StringIO, by version."""
    return ir.getvalue() if hasattr(ir, "getvalue") else str(ir)


def main():
    # The protocol keeps the real stdout; fd 1 becomes stderr for everything else (Dr.Jit's
    # own messages, warnings from numpy).
    channel = os.fdopen(os.dup(1), "w")
    os.dup2(2, 1)
    sys.stdout = sys.stderr

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shm", required=True, help="path of the shared memory")
    parser.add_argument("--n", type=int, required=True, help="number of rays")
    parser.add_argument("--eta", type=float, required=True, help="eta1/eta2")
    parser.add_argument("--no-freeze", action="store_true", help="trace every call (no dr.freeze)")
    args = parser.parse_args()

    try:
        import numpy as np
        import drjit as dr
        from drjit.llvm import Array3f, Float
    except Exception as e:  # noqa: BLE001 -- any import failure means the peer is unavailable
        reply(channel, f"error cannot import drjit/numpy with {sys.executable}: {e}")
        return 1

    n = args.n
    size = 49 * n
    fd = os.open(args.shm, os.O_RDWR)
    memory = mmap.mmap(fd, size)
    os.close(fd)
    floats = np.frombuffer(memory, dtype=np.float32, count=12 * n).reshape(4, 3, n)
    status_out = np.frombuffer(memory, dtype=np.uint8, count=n, offset=48 * n)

    # The bench's rays, copied into Dr.Jit's own memory once (Float(numpy) copies): the
    # timed calls read them there, as a Dr.Jit program keeps its data in Dr.Jit arrays.
    incident = Array3f(*(Float(floats[0, c]) for c in range(3)))
    normal = Array3f(*(Float(floats[1, c]) for c in range(3)))
    dr.eval(incident, normal)
    dr.sync_thread()
    eta_value = np.float32(args.eta)

    def refract(i, nn):
        # Heckbert's textbook formula as cpp_heckbert_soa has it. dr.select, not dr.maximum:
        # dr.maximum aborts in LLVM 15's code generation on this machine.
        eta = Float(eta_value)
        c1 = -dr.dot(i, nn)
        cos2_theta_t = 1.0 - eta * eta * (1.0 - c1 * c1)
        tir = cos2_theta_t < 0.0
        a = eta * c1 - dr.sqrt(cos2_theta_t)  # NaN under TIR: not selected there
        transmitted = dr.select(tir, Array3f(0.0), eta * i + a * nn)
        reflected = i + 2.0 * c1 * nn
        return transmitted, reflected, tir  # tir: Dr.Jit's Bool, one byte per ray

    frozen = not args.no_freeze and hasattr(dr, "freeze")
    # dr.freeze records the traced kernel once and replays it: a call then costs the launch
    # alone, without re-tracing the Python (what a Dr.Jit user does for a hot loop).
    compute = dr.freeze(refract) if frozen else refract

    def call():
        out = compute(incident, normal)
        dr.eval(out)
        dr.sync_thread()
        return out

    # Warm-up: the first calls trace and JIT-compile (or load from Dr.Jit's kernel cache) and,
    # frozen, record; none of this is in any timed call.
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    start = time.perf_counter()
    for _ in range(3):
        out = call()
    warmup_s = time.perf_counter() - start
    history = dr.kernel_history()
    dr.set_flag(dr.JitFlag.KernelHistory, False)
    ir = "\n".join(ir_text(h.get("ir", "")) for h in history)
    widths = [int(w) for w in re.findall(r"<(\d+) x float>", ir)]
    cpu = re.findall(r'"target-cpu"="([^"]*)"', ir)
    first = history[0] if history else {}
    info = {
        "drjit_version": dr.__version__,
        "llvm_version": ".".join(str(v) for v in dr.detail.llvm_version()),
        "threads": dr.thread_count(),
        "frozen": frozen,
        "vector_width_floats": max(widths) if widths else 1,
        "target_cpu": cpu[0] if cpu else "",
        "kernels_per_call": len(history) // 3 if history else None,
        "warmup_s": warmup_s,
        "first_call_codegen_s": (first.get("codegen_time", 0) + first.get("backend_time", 0))
        / 1e3
        if first
        else None,
        "first_call_cache_hit": bool(first.get("cache_hit")) if first else None,
        "python": sys.executable,
    }
    reply(channel, "ready " + json.dumps(info))

    for line in sys.stdin:
        words = line.split()
        if not words or words[0] == "quit":
            break
        if words[0] == "run":
            # Timed here, around the calls and their dr.eval + dr.sync_thread (Dr.Jit's LLVM
            # back end launches asynchronously: the sync waits for the kernel's end). The pipe
            # round trip to the bench is not in the figure: it is this harness's cost, not
            # Dr.Jit's, and no other peer pays one.
            k = int(words[1])
            del out  # the previous outputs' memory goes back to Dr.Jit's allocator, reused
            start = time.perf_counter()
            for _ in range(k - 1):
                call()  # outputs dropped at once: the next call reuses their memory
            out = call()
            reply(channel, f"time {time.perf_counter() - start!r}")
        elif words[0] == "store":
            del out
            out = call()
            transmitted, reflected, tir = out
            for c in range(3):
                floats[2, c] = transmitted[c].numpy()
                floats[3, c] = reflected[c].numpy()
            status_out[:] = tir.numpy().astype(np.uint8)
            reply(channel, "ok")
        else:
            reply(channel, f"error unknown request {line.strip()!r}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
