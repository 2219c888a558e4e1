// refract: the accuracy report. Every method x form x precision tier over every hard-case family,
// against the exact refraction of the rounded inputs (refract::exact), with error metrics that
// respect the problem's conditioning (refract::metrics). Used by `refract accuracy`, by the tests
// that assert the bounds, and by the benchmark's accuracy-versus-time plot.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "refract/engine.hpp"
#include "refract/metrics.hpp"

namespace refract::accuracy {

struct Variant {
  Method method = Method::heckbert;
  Form form = Form::stable;
  Precision precision = Precision::float32;
};

/// Every method x form x tier, in report order.
std::vector<Variant> all_variants();

struct Row {
  Variant variant;
  std::string family;
  bool supported =
      true;  ///< false: the device cannot run this tier (no fp64, ...): `note` says why
  std::string note;
  metrics::BatchStats stats;  ///< Over every batch of the family; epsilon = the storage's u
};

struct Options {
  std::size_t rays_per_batch = 256;
  std::uint64_t seed = 20261213;
  std::vector<std::string> families;  ///< empty: every hard-case family plus "standard"
};

/// Runs the variants over the families. The exact references are computed once per input
/// storage and index rounding, and shared by the variants that see the same inputs.
std::vector<Row> run(Engine& engine, const std::vector<Variant>& variants, const Options& options);

/// The constant C a stable variant's tier is held to, in its epsilon: angle error <= C (1 + kappa)
/// over every hard-case family, every index ratio the API accepts included (docs/accuracy.md,
/// "The bound per tier": the worst measured, with a margin of about 10 %).
double conditioned_bound(const Variant& v);

/// Whether a family's rays are within a variant's contract: the stable forms take I and N of
/// any non-zero finite length; the textbook forms assume unit I and N, as Heckbert's note does
/// (Whitted's textbook form: unit N, any length of I).
bool in_contract(const Variant& v, std::string_view family);

}  // namespace refract::accuracy
