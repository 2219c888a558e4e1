// refract-bench: the memory roofline, measured in the same run as the kernels it bounds.
//  * Host STREAM triad a[i] = b[i] + s c[i], double, 256 MiB per array, OpenMP on all cores (and
//    on one), counting bytes read + written (3 x 256 MiB per pass, no write-allocate traffic).
//  * The same triad with non-temporal (streaming) stores of a, all cores: a streamed store skips
//    the read of the line it overwrites (write-allocate), so this is the bound of a kernel that
//    streams its outputs, as the ordinary triad is that of one whose stores go through the cache.
//  * OpenCL float4 copy (and triad) kernels of bench/kernels/roofline.cl on the engine's device.
// Every throughput figure of the bench is printed as a fraction of both all-core triads.
#pragma once

#include <string>

#include "memory.hpp"
#include "options.hpp"
#include "refract/engine.hpp"
#include "report.hpp"
#include "stats.hpp"

namespace refract_bench {

struct Roofline {
  double triad_gbs = 0;     ///< Host triad, all OpenMP threads: what fractions refer to.
  double triad_1t_gbs = 0;  ///< Host triad on one thread.
  /// Host triad with streaming stores, all OpenMP threads: the `/stream` fractions.
  double streaming_triad_gbs = 0;
  double cl_copy_gbs = 0;   ///< OpenCL float4 copy kernel.
  double cl_triad_gbs = 0;  ///< OpenCL float4 triad kernel.
};

/// The roofline's two main passes with their arrays allocated (and touched) once, so that they
/// can run interleaved with the kernels they bound, under the same load (throughput.cpp).
class RooflineProbe {
 public:
  explicit RooflineProbe(refract::Engine& engine);
  /// One host triad pass on `threads` OpenMP threads (0: all).
  void host_triad(int threads = 0);
  /// One host triad pass with streaming (non-temporal) stores, all OpenMP threads.
  void host_triad_streaming();
  /// One OpenCL float4 copy pass, waited for.
  void cl_copy();
  /// One OpenCL float4 triad pass, waited for.
  void cl_triad();
  static constexpr std::size_t array_bytes = std::size_t{256} << 20;
  /// Bytes read + written per pass.
  static constexpr double triad_bytes = 3.0 * static_cast<double>(array_bytes);
  static constexpr double copy_bytes = 2.0 * static_cast<double>(array_bytes);

 private:
  refract::Engine& engine_;
  HostBuffer a_, b_, c_;
  cl::Buffer da_, db_, dc_;
  cl::Kernel copy_, triad_;
};

/// The record of one roofline pass (`kind` "roofline"): `threads` 0 for the OpenCL kernels,
/// `bytes` read + written per pass, the pass times in `s`.
Record roofline_record(const std::string& name, const char* when, int threads, double bytes,
                       const Summary& s);

/// Measures the roofline (`when` labels the records: "start" or "end").
Roofline measure_roofline(RooflineProbe& probe, const Options& options, Report& report,
                          const char* when);

}  // namespace refract_bench
