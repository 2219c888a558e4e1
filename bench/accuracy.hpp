// refract-bench: the accuracy side of the accuracy/cost trade-off, per variant, against the exact
// refraction of the same rounded inputs (refract_validation: src/validation/include/refract/
// exact.hpp, hard_cases.hpp, metrics.hpp):
//  * the max angle error on a 2^14-ray sample of hard_cases::standard_workload (random rays, where
//    every form is within 2 ulp), and
//  * the worst angle error / (u (1 + kappa)) over the hard-case families (grazing, eta near 1,
//    critical, ...), where textbook and stable forms part by orders of magnitude. kappa is the
//    conditioning of refraction at each ray, so this number is what the kernel adds beyond what
//    the problem itself amplifies; refract::accuracy::conditioned_bound is what the tests allow.
// Both trace through the variant's own layout, rays per work-item and stores (Engine::trace on
// HostBatch), so half and oct32 include what their encoding loses.
#pragma once

#include <cstddef>
#include <memory>
#include <optional>
#include <string>

#include "options.hpp"
#include "refract/engine.hpp"
#include "report.hpp"

namespace refract_bench {

struct AccuracyResult {
  double max_angle_error = 0;      ///< Radians, over rays refracted by kernel and reference.
  double max_angle_error_eps = 0;  ///< The same in units of the storage's unit roundoff.
  double mean_angle_error_eps = 0;
  double max_conditioned_error = 0;  ///< max angle error / (eps (1 + kappa)).
  bool clean = false;                ///< No NaN, misclassification or wrong side.
  std::size_t rays = 0;
  std::string summary;

  /// The hard-case families (absent when --hard-case-rays is 0). Worst over the families whose
  /// preconditions hold, as docs/accuracy.md's summary counts them: "non-unit" only for Whitted's
  /// formula (the others assume unit I), "absurd-ratio" (1e-20, 1e20) only for NaN.
  bool hard_measured = false;
  double hard_max_conditioned_error = 0;   ///< max angle error / (u (1 + kappa)).
  std::string hard_worst_family;           ///< Where that maximum is.
  double hard_conditioned_bound = 0;       ///< What the tests allow a stable form (same units).
  std::size_t hard_rays = 0;               ///< Rays evaluated (absurd-ratio included).
  std::size_t hard_nan = 0;                ///< NaN/Inf in T, every family.
  std::size_t hard_tir_misclassified = 0;  ///< Outside the band, absurd-ratio excluded.
  std::size_t hard_side_errors = 0;        ///< T on the wrong side, absurd-ratio excluded.
  std::string hard_refused;                ///< Batches the engine refused (float-fast, absurd).
  double hard_seconds = 0;                 ///< Tracing and evaluating (exact references apart).
};

/// What the hard-case step cost over a whole measure_accuracy() run.
struct AccuracyCost {
  double standard_exact_s = 0, hard_exact_s = 0;  ///< Exact references (once per storage).
  double standard_s = 0, hard_s = 0;              ///< Tracing and evaluating, all variants.
  std::size_t hard_rays_per_storage = 0;
};

class AccuracyProbe {
 public:
  AccuracyProbe(refract::Engine& engine, const Options& options);
  ~AccuracyProbe();
  /// Traces the samples with the variant (in its own layout, through Engine::trace) and measures
  /// them. Throws what the engine throws (e.g. UnsupportedError for double on a device without
  /// fp64).
  AccuracyResult measure(const Variant& variant);
  const AccuracyCost& cost() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Fields of an AccuracyResult for a record (nulls where absent).
void add_accuracy_fields(Record& record, const std::optional<AccuracyResult>& result);

}  // namespace refract_bench
