// refract-bench: one batch far beyond the device's comfortable size (2^27 .. 2^30 rays), traced
// end-to-end through Engine::trace from host arrays, once as the library splits it and once in
// forced chunks of 2^26 rays, with the peak memory of the process (docs/benchmark.md,
// "One batch of 2^28 rays").
#pragma once

#include "options.hpp"
#include "refract/engine.hpp"
#include "report.hpp"
#include "roofline.hpp"

namespace refract_bench {

/// Runs when options.large_log2 != 0; prints its rows and adds "large_batch" records. Skips, with
/// a printed reason and a record saying so, where MemAvailable cannot hold the arrays.
void measure_large_batch(refract::Engine& engine, const Options& options, const Roofline& roof,
                         Report& report);

}  // namespace refract_bench
