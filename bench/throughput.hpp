// refract-bench: throughput of every kernel variant at every batch size, kernel-only and
// end-to-end, with the C++ and glm peers on the same rays, measured interleaved.
//
//  * Kernel-only: device buffers created once per size (and filled outside the timing); a call is
//    Engine::enqueue_trace + queue.finish().
//  * End-to-end: host arrays in, host arrays out, in every layout through Engine::trace(HostBatch)
//    (the library's path: CL_MEM_USE_HOST_PTR buffers + map/unmap on devices that share host
//    memory, write + read copies elsewhere).
//  * Peers: plain C++ loops (SoA and AoS), glm::refract and a Highway loop with streaming stores
//    (SoA), on the same rays in host memory; Dr.Jit's LLVM back end in a child process
//    (bench/peers/drjit_peer.py) on a copy of the same SoA rays, timed by the child.
//  * Roofline: the host STREAM triad, the same with streaming stores, and the OpenCL float4 copy
//    run in the same rounds, so every fraction compares figures measured under the same load.
//  * Interleaving: every competitor at a size runs once per round, rounds repeated; the order
//    rotates each round. Medians are compared, so a burst of load from the other users of the
//    machine lands on all competitors alike.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "accuracy.hpp"
#include "options.hpp"
#include "refract/engine.hpp"
#include "report.hpp"
#include "roofline.hpp"

namespace refract_bench {

/// Runs every size of options.size_log2; adds "kernel", "peer" and interleaved "roofline"
/// records and prints a table per size. probe (may be null): the host triads (ordinary and
/// streaming stores) and the OpenCL copy join every size's rounds, and the fractions of that size
/// (roofline_fraction, streaming_triad_fraction) refer to the triads measured there;
/// without it they refer to `roofline` (measured at the start). accuracy: max angle error by
/// Variant::label() (absent entries stay null).
void run_throughput(refract::Engine& engine, const Options& options,
                    const std::vector<Variant>& variants, const Roofline& roofline,
                    RooflineProbe* probe, const std::map<std::string, AccuracyResult>& accuracy,
                    Report& report);

/// Size of the last-level cache in bytes (0 if unknown): batches whose working set fits are not
/// bound by DRAM bandwidth, and their roofline fractions can exceed 1.
std::size_t last_level_cache_bytes();

}  // namespace refract_bench
