// refract-bench: what to measure, from the command line.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "layouts.hpp"
#include "refract/conventions.hpp"

namespace refract_bench {

/// One kernel variant: everything that selects generated code, plus the layout of the data.
struct Variant {
  refract::Method method;
  refract::Form form;
  refract::Precision precision;
  refract::Layout layout;
  int rays_per_item;
  /// Output stores: automatic (the library's choice), always streaming, or never.
  refract::TraceOptions::Streaming streaming = refract::TraceOptions::Streaming::automatic;
  /// Software prefetch distance in rays (TraceOptions::prefetch_rays): -1 the library's choice.
  int prefetch_rays = -1;
  /// How the launch shares the rays among work-items (TraceOptions::work_split).
  refract::TraceOptions::WorkSplit work_split = refract::TraceOptions::WorkSplit::automatic;
  /// The library's choices (rays_per_item 0, prefetch -1, split automatic) with the device's
  /// tuning (TraceOptions::tuned) or, false, with the generic defaults.
  bool tuned = true;

  refract::TraceOptions trace_options() const {
    refract::TraceOptions o;
    o.method = method;
    o.form = form;
    o.precision = precision;
    o.rays_per_item = rays_per_item;
    o.streaming = streaming;
    o.prefetch_rays = prefetch_rays;
    o.work_split = work_split;
    o.tuned = tuned;
    return o;
  }
  Storage storage() const { return storage_of(precision); }
  /// "heckbert stable float packed r4", plus " streamed" / " cached" where streaming is forced
  /// and " prefetch N" where the prefetch distance is, " interleaved" / " contiguous" where the
  /// work split is; "auto tuned" / "auto untuned" instead of "rN" for the library's lane count
  std::string label() const;
};

struct Options {
  std::vector<int> size_log2;  ///< Batch sizes as powers of two, ascending.
  std::vector<refract::Method> methods;
  std::vector<refract::Form> forms;
  std::vector<refract::Precision> precisions;
  std::vector<refract::Layout> layouts;
  std::vector<int> rays_per_item;
  std::vector<refract::TraceOptions::Streaming> streaming;
  std::vector<int> prefetch_rays;  ///< -1: the library's choice.
  std::vector<refract::TraceOptions::WorkSplit> work_splits{
      refract::TraceOptions::WorkSplit::automatic};

  int repeats = 7;              ///< Timed samples per competitor (after the warm-up round).
  double min_sample_s = 0.005;  ///< A sample repeats a call until it lasts this long.
  double eta1 = 1.0, eta2 = 1.5;
  std::uint64_t seed = 20261213;

  bool quick = false;
  bool kernels = true, end_to_end = true, peers = true, roofline = true, launch = true,
       build = true, accuracy = true;
  bool highway = true, drjit = true;  ///< The Highway and Dr.Jit peers (with `peers`).
  std::string drjit_python;           ///< Empty: the build's venv (REFRACT_BENCH_DRJIT_PYTHON).
  std::string build_probe = "representative";  ///< "representative", "all" or "none".
  std::string device_buffers = "auto";         ///< "auto", "copy" or "host-ptr".
  double memory_budget_gib = 0;                ///< 0: 60 % of MemAvailable.
  bool huge_pages = false;
  int accuracy_log2 = 14;
  /// Rays per batch of each hard-case family in the accuracy step (0: standard workload only).
  int hard_case_rays = 256;
  int large_log2 = 0;  ///< 27..30: also one batch of 2^large_log2 rays in chunks (0: none).

  std::string json_path, csv_path;
  std::string command_line;

  // Internal: the child process of the cold/warm build-time measurement (build_time.cpp).
  std::string probe_stage, probe_out, probe_configs;

  /// --quick: the representative spread of variants (filtered by any explicit --methods, ...);
  /// empty otherwise.
  std::vector<Variant> spread;

  /// The spread under --quick, else every combination of the filters, in a fixed order.
  std::vector<Variant> variants() const;
};

/// Parses argv. Returns false (after CLI11 printed help or an error) when the program should
/// exit with *exit_code.
bool parse_options(int argc, char** argv, Options& options, int* exit_code);

}  // namespace refract_bench
