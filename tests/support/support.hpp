// refract tests: shared helpers. Random rays, poisoned outputs, and a runner that traces a batch
// through any layout and launch shape and hands the results back as packed xyz.
#pragma once

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <optional>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "refract/refract.hpp"

namespace refract::test {

// Sets (or, with nullopt, unsets) an environment variable for one scope, restoring it after.
class ScopedEnvironment {
 public:
  ScopedEnvironment(const char* name, const std::optional<std::string>& value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    if (value)
      ::setenv(name, value->c_str(), 1);
    else
      ::unsetenv(name);
  }
  ~ScopedEnvironment() {
    if (old_)
      ::setenv(name_, old_->c_str(), 1);
    else
      ::unsetenv(name_);
  }
  ScopedEnvironment(const ScopedEnvironment&) = delete;
  ScopedEnvironment& operator=(const ScopedEnvironment&) = delete;

 private:
  const char* name_;
  std::optional<std::string> old_;
};

/// Deterministic uniform in [0, 1): our own mapping, since std distributions are not portable.
inline double uniform01(std::mt19937_64& rng) {
  return (rng() >> 11) * 0x1p-53;
}

inline Vec3<double> random_unit(std::mt19937_64& rng) {
  // Uniform on the sphere (Archimedes): z uniform in [-1, 1], azimuth uniform.
  double z = 2 * uniform01(rng) - 1, phi = 2 * M_PI * uniform01(rng);
  double r = std::sqrt(std::max(0.0, 1 - z * z));
  return {r * std::cos(phi), r * std::sin(phi), z};
}

/// The seed a test uses, printed so a failure can be replayed (REFRACT_TEST_SEED overrides).
inline std::uint64_t test_seed(std::uint64_t fallback) {
  if (const char* s = std::getenv("REFRACT_TEST_SEED")) fallback = std::strtoull(s, nullptr, 10);
  std::cout << "[ seed     ] " << fallback << " (set REFRACT_TEST_SEED to replay)\n";
  return fallback;
}

/// Rays as the kernels see them: values rounded to the storage type, kept as double.
struct Rays {
  std::vector<double> incident, normal;  // packed xyz
  std::size_t size() const { return incident.size() / 3; }
  void push(Vec3<double> i, Vec3<double> n) {
    // One element at a time: GCC 12 warns (-Wstringop-overflow, a false positive) about
    // insert() of an initializer list into a vector that was empty.
    for (double v : {i.x, i.y, i.z}) incident.push_back(v);
    for (double v : {n.x, n.y, n.z}) normal.push_back(v);
  }
  Vec3<double> i(std::size_t k) const {
    return {incident[3 * k], incident[3 * k + 1], incident[3 * k + 2]};
  }
  Vec3<double> n(std::size_t k) const {
    return {normal[3 * k], normal[3 * k + 1], normal[3 * k + 2]};
  }
  /// Rounds every value to float (what float-storage tiers receive).
  Rays rounded_to_float() const {
    Rays r = *this;
    for (double& v : r.incident) v = static_cast<float>(v);
    for (double& v : r.normal) v = static_cast<float>(v);
    return r;
  }
};

/// n rays with unit normals in every direction and unit incident directions towards the surface
/// (I·N < 0: entering medium 2), rounded to float (what the float-storage tiers receive).
inline Rays random_entering_rays(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  Rays rays;
  for (std::size_t k = 0; k < n; ++k) {
    const Vec3<double> normal = random_unit(rng);
    Vec3<double> incident = random_unit(rng);
    if (dot(incident, normal) > 0) incident = -incident;
    rays.push(incident, normal);
  }
  return rays.rounded_to_float();
}

/// Results as packed xyz doubles (converted from the storage type) and status bytes.
struct Results {
  std::vector<double> transmitted, reflected;
  std::vector<std::uint8_t> status;
  Vec3<double> t(std::size_t k) const {
    return {transmitted[3 * k], transmitted[3 * k + 1], transmitted[3 * k + 2]};
  }
  Vec3<double> r(std::size_t k) const {
    return {reflected[3 * k], reflected[3 * k + 1], reflected[3 * k + 2]};
  }
};

// A quiet-NaN bit pattern no kernel produces (kernels write zeros or finite values).
constexpr std::uint32_t kPoison32 = 0x7fc0deadu;
constexpr std::uint64_t kPoison64 = 0x7ff8deaddeadbeefull;
constexpr std::uint8_t kPoisonStatus = 0xee;

template <class Real>
Real poison_value() {
  if constexpr (sizeof(Real) == 4)
    return std::bit_cast<float>(kPoison32);
  else
    return std::bit_cast<double>(kPoison64);
}
template <class Real>
bool is_poison(Real v) {
  if constexpr (sizeof(Real) == 4)
    return std::bit_cast<std::uint32_t>(v) == kPoison32;
  else
    return std::bit_cast<std::uint64_t>(v) == kPoison64;
}

enum class Path { host_arrays, device_buffers };

struct RunSpec {
  TraceOptions options;
  Layout layout = Layout::packed;  // device_buffers path only
  Path path = Path::host_arrays;
  Outputs outputs;
};

/// Traces `rays` with eta1/eta2 and returns the results. Outputs are poisoned before the kernel
/// runs, and every element of every wanted output is checked to have been written.
Results run(Engine& engine, const Rays& rays, double eta1, double eta2, const RunSpec& spec);

/// Writes every embedded kernel file into dir (created, with the subfolders the names have), then
/// appends `appended` to the file `broken` (e.g. "formulas/heckbert.cl"): a kernels folder for
/// REFRACT_KERNEL_DIR in which that file does not compile. Returns dir.
std::filesystem::path broken_kernel_copy(const std::filesystem::path& dir, std::string_view broken,
                                         std::string_view appended);

}  // namespace refract::test
