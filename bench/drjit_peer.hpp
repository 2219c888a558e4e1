// refract-bench: the Dr.Jit peer, a Python child process (bench/peers/drjit_peer.py) that runs
// the refraction as one fused kernel of Dr.Jit's LLVM back end, on the bench's own rays.
//
// Conventions, as in every peer: I points towards the surface, N is unit and points into medium 1
// (the side I comes from, so I·N < 0 for the bench rays), eta = eta1/eta2. Outputs per ray:
// T (zero vector under total internal reflection), R = I + 2 c1 N, status (1 = TIR, 0 =
// refracted), planar float SoA: 49 bytes per ray.
#pragma once

#include <sys/types.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>

#include "report.hpp"

namespace refract_bench {

/// Why the Dr.Jit peer cannot run (no python, no drjit, the driver missing): the bench prints it
/// once and goes on without the peer.
struct DrJitUnavailable : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class DrJitPeer {
 public:
  /// Copies n rays (planar float: x, y, z planes of I, then of N) into a memfd, starts
  /// `python driver` on it and waits until the driver has loaded them and JIT-compiled its kernel
  /// (warm-up, outside every timing). python empty: the build's venv (REFRACT_BENCH_DRJIT_PYTHON).
  /// Throws DrJitUnavailable if the peer cannot start, std::runtime_error if it fails later.
  DrJitPeer(std::string python, const float* incident, const float* normal, std::size_t n,
            float eta);
  ~DrJitPeer();
  DrJitPeer(const DrJitPeer&) = delete;
  DrJitPeer& operator=(const DrJitPeer&) = delete;

  /// Seconds for `calls` calls, measured in the child around the calls and their dr.eval +
  /// dr.sync_thread; the pipe round trip is not included (the harness's cost, not Dr.Jit's).
  double run(int calls);
  /// One call whose T, R and status the child copies into transmitted(), reflected(), status().
  void store();

  std::byte* transmitted() const { return base_ + 24 * n_; }
  std::byte* reflected() const { return base_ + 36 * n_; }
  std::uint8_t* status() const { return reinterpret_cast<std::uint8_t*>(base_ + 48 * n_); }
  /// What the driver reported when ready: Dr.Jit and LLVM versions, threads, vector width,
  /// target CPU, whether the function is frozen, warm-up seconds.
  const Record& info() const { return info_; }

  /// The python used when --drjit-python is not given (the build's venv).
  static std::string default_python();
  /// The driver script (bench/peers/drjit_peer.py in the source tree).
  static std::string driver_path();

 private:
  std::string request(const std::string& line);
  std::string read_line(double timeout_s);
  void stop() noexcept;

  std::size_t n_ = 0;
  int memfd_ = -1, to_child_ = -1, from_child_ = -1;
  pid_t pid_ = -1;
  std::byte* base_ = nullptr;
  std::string buffered_;
  Record info_;
};

}  // namespace refract_bench
