// Tests of the `refract` command line (src/cli). The binary named by REFRACT_CLI (ctest sets it)
// runs as a child process; its exit codes, messages and files are checked against the library
// called in this process on the same inputs.
//
// Conventions as everywhere: I points towards the surface, N is unit and points into medium 1
// (index eta1), eta = incident-side / transmitted-side index.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "cli_runner.hpp"
#include "refract/npy.hpp"
#include "refract/refract.hpp"

namespace {

namespace fs = std::filesystem;
using refract::Form;
using refract::Method;
using refract::Precision;
using refract::TraceOptions;
namespace npy = refract::npy;
using namespace refract_cli_test;

void write_bytes(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << "cannot write " << p;
}

/// A .npy file byte by byte (version 1.0), for headers npy::write would never produce.
std::string raw_npy(const std::string& dict, const std::string& data) {
  std::string header = dict;
  const std::size_t unpadded = 10 + header.size() + 1;
  header += std::string((64 - unpadded % 64) % 64, ' ') + "\n";
  std::string s = "\x93NUMPY";
  s.push_back('\x01');
  s.push_back('\x00');
  s.push_back(static_cast<char>(header.size() & 0xff));
  s.push_back(static_cast<char>(header.size() >> 8));
  return s + header + data;
}

/// Rays with everything the status distinguishes: refracted and totally reflected rays from
/// both sides, normal and near-grazing incidence, and invalid inputs (NaN, Inf, zero length).
struct Inputs {
  std::vector<double> incident, normal;
  std::size_t count() const { return incident.size() / 3; }
};

Inputs varied_rays(std::size_t random_rays, std::uint64_t seed) {
  std::mt19937_64 g(seed);
  std::normal_distribution<double> gauss;
  auto unit = [&] {
    double x = gauss(g), y = gauss(g), z = gauss(g), l = std::sqrt(x * x + y * y + z * z);
    return std::vector<double>{x / l, y / l, z / l};
  };
  Inputs in;
  auto add = [&](std::vector<double> i, std::vector<double> n) {
    in.incident.insert(in.incident.end(), i.begin(), i.end());
    in.normal.insert(in.normal.end(), n.begin(), n.end());
  };
  for (std::size_t k = 0; k < random_rays; ++k) add(unit(), unit());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  add({0, 0, -1}, {0, 0, 1});                       // normal incidence, entering
  add({0, 0, 1}, {0, 0, 1});                        // normal incidence, leaving
  add({std::sqrt(1 - 1e-6), 0, -1e-3}, {0, 0, 1});  // near grazing, entering
  add({0.9, 0, std::sqrt(1 - 0.81)}, {0, 0, 1});    // leaving beyond the critical angle
  add({nan, 0, -1}, {0, 0, 1});                     // invalid: NaN in I
  add({0.6, 0, -0.8}, {0, inf, 1});                 // invalid: Inf in N
  add({0, 0, 0}, {0, 0, 1});                        // invalid: zero-length I
  add({0.6, 0, -0.8}, {0, 0, 0});                   // invalid: zero-length N
  return in;
}

template <class Real, class From>
std::vector<Real> as(const std::vector<From>& v) {
  return std::vector<Real>(v.begin(), v.end());
}

template <class Real>
void write_vectors(const fs::path& p, const std::vector<Real>& v) {
  npy::write<Real>(p, {v.size() / 3, 3}, std::span<const Real>(v));
}

template <class Real>
struct Traced {
  std::vector<Real> transmitted, reflected;
  std::vector<std::uint8_t> status;
};

template <class Real>
Traced<Real> library_trace(const std::vector<Real>& incident, const std::vector<Real>& normal,
                           double eta1, double eta2, const TraceOptions& options) {
  Traced<Real> t;
  t.transmitted.resize(incident.size());
  t.reflected.resize(incident.size());
  t.status.resize(incident.size() / 3);
  engine().trace(std::span<const Real>(incident), std::span<const Real>(normal), eta1, eta2,
                 {t.transmitted, t.reflected, t.status}, options);
  return t;
}

bool is_empty_dir(const fs::path& p) {
  return fs::is_directory(p) && fs::is_empty(p);
}

// ---- Good runs ----

class CliTrace : public CliFixture {};

TEST_F(CliTrace, FloatRunMatchesEngineBitForBit) {
  const Inputs in = varied_rays(500, 1);
  const auto incident = as<float>(in.incident), normal = as<float>(in.normal);
  write_vectors(work_ / "I.npy", incident);
  write_vectors(work_ / "N.npy", normal);
  const fs::path out = work_ / "out";
  const CliResult r =
      run({"trace", "--incident", (work_ / "I.npy").string(), "--normal",
           (work_ / "N.npy").string(), "--eta1", "1.0", "--eta2", "1.5", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  EXPECT_NE(r.err.find("refract: device: " + engine().device().describe()), std::string::npos)
      << r.err;

  const auto expected = library_trace(incident, normal, 1.0, 1.5, TraceOptions{});
  const std::size_t n = in.count();
  expect_npy_equals(out / "transmitted.npy", {n, 3}, expected.transmitted);
  expect_npy_equals(out / "reflected.npy", {n, 3}, expected.reflected);
  expect_npy_equals(out / "status.npy", {n}, expected.status);
  // Every status occurs, so the comparison covered all three kinds of output.
  for (std::uint8_t s : {0, 1, 2})
    EXPECT_NE(std::count(expected.status.begin(), expected.status.end(), s), 0) << int(s);
  // Inputs are not copied into the output directory unless generated.
  EXPECT_FALSE(fs::exists(out / "incident.npy"));
  EXPECT_FALSE(fs::exists(out / "normal.npy"));
}

TEST_F(CliTrace, MethodFormAndPrecisionFlagsReachTheKernel) {
  // |I| = 1/2: Whitted's method is scale-free, Heckbert's assumes unit I, so the two give
  // different T here and a CLI that dropped --method would be caught.
  Inputs in = varied_rays(200, 2);
  std::transform(in.incident.begin(), in.incident.end(), in.incident.begin(),
                 [](double v) { return 0.5 * v; });
  const auto incident = as<float>(in.incident), normal = as<float>(in.normal);
  write_vectors(work_ / "I.npy", incident);
  write_vectors(work_ / "N.npy", normal);
  TraceOptions whitted;
  whitted.method = Method::whitted;
  whitted.form = Form::textbook;
  whitted.precision = Precision::float_correct;
  const auto expected = library_trace(incident, normal, 1.33, 1.0, whitted);
  const auto heckbert = library_trace(incident, normal, 1.33, 1.0, TraceOptions{});
  ASSERT_NE(expected.transmitted, heckbert.transmitted) << "the inputs do not tell methods apart";

  const fs::path out = work_ / "out";
  const CliResult r =
      run({"trace", "--incident", (work_ / "I.npy").string(), "--normal",
           (work_ / "N.npy").string(), "--eta1", "1.33", "--eta2", "1", "--method", "whitted",
           "--form", "textbook", "--precision", "float-correct", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  const std::size_t n = in.count();
  expect_npy_equals(out / "transmitted.npy", {n, 3}, expected.transmitted);
  expect_npy_equals(out / "reflected.npy", {n, 3}, expected.reflected);
  expect_npy_equals(out / "status.npy", {n}, expected.status);
}

TEST_F(CliTrace, Float64InputWithFloatPrecisionIsRoundedToFloat) {
  const Inputs in = varied_rays(300, 3);
  write_vectors(work_ / "I.npy", in.incident);  // float64 files
  write_vectors(work_ / "N.npy", in.normal);
  const fs::path out = work_ / "out";
  const CliResult r = run({"trace", "--incident", (work_ / "I.npy").string(), "--normal",
                           (work_ / "N.npy").string(), "--eta1", "1.5", "--eta2", "1.0",
                           "--precision", "float", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  // The float tiers compute from the inputs rounded to nearest float.
  const auto expected =
      library_trace(as<float>(in.incident), as<float>(in.normal), 1.5, 1.0, TraceOptions{});
  const std::size_t n = in.count();
  expect_npy_equals(out / "transmitted.npy", {n, 3}, expected.transmitted);
  expect_npy_equals(out / "reflected.npy", {n, 3}, expected.reflected);
  expect_npy_equals(out / "status.npy", {n}, expected.status);
}

TEST_F(CliTrace, DoublePrecisionWritesFloat64) {
  if (!engine().device().fp64) GTEST_SKIP() << "the default device has no cl_khr_fp64";
  const Inputs in = varied_rays(300, 4);
  TraceOptions options;
  options.precision = Precision::float64;
  const std::size_t n = in.count();
  // float64 input as is, and float32 input widened to double (exactly).
  for (bool float32_input : {false, true}) {
    SCOPED_TRACE(float32_input ? "float32 input" : "float64 input");
    std::vector<double> incident = in.incident, normal = in.normal;
    if (float32_input) {
      incident = as<double>(as<float>(in.incident));
      normal = as<double>(as<float>(in.normal));
      write_vectors(work_ / "I.npy", as<float>(in.incident));
      write_vectors(work_ / "N.npy", as<float>(in.normal));
    } else {
      write_vectors(work_ / "I.npy", in.incident);
      write_vectors(work_ / "N.npy", in.normal);
    }
    const fs::path out = work_ / (float32_input ? "out32" : "out64");
    const CliResult r = run({"trace", "--incident", (work_ / "I.npy").string(), "--normal",
                             (work_ / "N.npy").string(), "--eta1", "1.0", "--eta2", "2.417",
                             "--precision", "double", "--out", out.string()});
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    const auto expected = library_trace(incident, normal, 1.0, 2.417, options);
    expect_npy_equals(out / "transmitted.npy", {n, 3}, expected.transmitted);
    expect_npy_equals(out / "reflected.npy", {n, 3}, expected.reflected);
    expect_npy_equals(out / "status.npy", {n}, expected.status);
  }
}

TEST_F(CliTrace, EmptyBatchWritesEmptyArrays) {
  write_vectors(work_ / "I.npy", std::vector<float>{});
  write_vectors(work_ / "N.npy", std::vector<float>{});
  const fs::path out = work_ / "out";
  const CliResult r =
      run({"trace", "--incident", (work_ / "I.npy").string(), "--normal",
           (work_ / "N.npy").string(), "--eta1", "1", "--eta2", "1.5", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  expect_npy_equals(out / "transmitted.npy", {0, 3}, std::vector<float>{});
  expect_npy_equals(out / "status.npy", {0}, std::vector<std::uint8_t>{});
}

TEST_F(CliTrace, ExistingOutputDirectoryIsReusedAndOtherFilesKept) {
  const Inputs in = varied_rays(50, 5);
  write_vectors(work_ / "I.npy", as<float>(in.incident));
  write_vectors(work_ / "N.npy", as<float>(in.normal));
  const fs::path out = work_ / "out";
  fs::create_directories(out);
  write_bytes(out / "notes.txt", "mine");
  const CliResult r =
      run({"trace", "--incident", (work_ / "I.npy").string(), "--normal",
           (work_ / "N.npy").string(), "--eta1", "1", "--eta2", "1.5", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  EXPECT_TRUE(fs::exists(out / "status.npy"));
  EXPECT_EQ(slurp(out / "notes.txt"), "mine");
}

// ---- --generate ----

TEST_F(CliTrace, GenerateWritesUnitInputsFromBothSidesAndTheirTrace) {
  const fs::path out = work_ / "gen";
  const std::size_t n = 4000;
  const CliResult r = run({"trace", "--generate", std::to_string(n), "--seed", "7", "--eta1", "1",
                           "--eta2", "1.5", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  const auto incident = npy_values<float>(out / "incident.npy");
  const auto normal = npy_values<float>(out / "normal.npy");
  ASSERT_EQ(incident.size(), 3 * n);
  ASSERT_EQ(normal.size(), 3 * n);
  std::size_t entering = 0, leaving = 0;
  double min_normal_z = 1, max_normal_z = -1;
  for (std::size_t k = 0; k < n; ++k) {
    double ii = 0, nn = 0, in_dot = 0;
    for (int c = 0; c < 3; ++c) {
      ii += double(incident[3 * k + c]) * incident[3 * k + c];
      nn += double(normal[3 * k + c]) * normal[3 * k + c];
      in_dot += double(incident[3 * k + c]) * normal[3 * k + c];
    }
    // Unit within float rounding of each component (3 components, |x| <= 1: < 4 u).
    ASSERT_NEAR(std::sqrt(ii), 1.0, 4 * 0x1p-24) << "ray " << k;
    ASSERT_NEAR(std::sqrt(nn), 1.0, 4 * 0x1p-24) << "ray " << k;
    ASSERT_NE(in_dot, 0.0) << "ray " << k << " is tangent to the surface";
    (in_dot < 0 ? entering : leaving)++;
    min_normal_z = std::min(min_normal_z, double(normal[3 * k + 2]));
    max_normal_z = std::max(max_normal_z, double(normal[3 * k + 2]));
  }
  // A fair coin per ray: 4000 tosses stay within 1700..2300 except with probability ~1e-21.
  EXPECT_GT(entering, 1700u);
  EXPECT_GT(leaving, 1700u);
  // Normals cover the sphere, not one hemisphere or one axis.
  EXPECT_LT(min_normal_z, -0.9);
  EXPECT_GT(max_normal_z, 0.9);

  const auto expected = library_trace(incident, normal, 1, 1.5, TraceOptions{});
  expect_npy_equals(out / "transmitted.npy", {n, 3}, expected.transmitted);
  expect_npy_equals(out / "reflected.npy", {n, 3}, expected.reflected);
  expect_npy_equals(out / "status.npy", {n}, expected.status);
  // Rays leaving the denser medium beyond the critical angle are totally reflected.
  EXPECT_NE(std::count(expected.status.begin(), expected.status.end(), 1), 0);
  EXPECT_NE(std::count(expected.status.begin(), expected.status.end(), 0), 0);
}

TEST_F(CliTrace, GenerateIsDeterministicInTheSeed) {
  auto generated = [&](const std::string& seed, const std::string& dir) {
    const CliResult r = run({"trace", "--generate", "100", "--seed", seed, "--eta1", "1", "--eta2",
                             "1.5", "--out", (work_ / dir).string()});
    EXPECT_EQ(r.exit_code, 0) << describe(r);
    return slurp(work_ / dir / "incident.npy") + slurp(work_ / dir / "normal.npy");
  };
  const std::string a = generated("42", "a"), b = generated("42", "b"), c = generated("43", "c");
  EXPECT_FALSE(a.empty());
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
}

TEST_F(CliTrace, GenerateDoubleWritesFloat64Inputs) {
  if (!engine().device().fp64) GTEST_SKIP() << "the default device has no cl_khr_fp64";
  const fs::path out = work_ / "gen";
  const CliResult r = run({"trace", "--generate", "64", "--precision", "double", "--eta1", "1",
                           "--eta2", "1.5", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  for (const char* f : {"incident.npy", "normal.npy", "transmitted.npy", "reflected.npy"}) {
    const npy::Array a = npy::read(out / f);
    EXPECT_EQ(a.dtype, npy::DType::float64) << f;
    EXPECT_EQ(a.shape, (std::vector<std::size_t>{64, 3})) << f;
  }
}

TEST_F(CliTrace, GenerateWithoutOutWritesNothing) {
  const CliResult r =
      run({"trace", "--generate", "100", "--eta1", "1", "--eta2", "1.5"}, {}, work_);
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  EXPECT_NE(r.out.find("rays:       100"), std::string::npos) << r.out;
  EXPECT_TRUE(is_empty_dir(work_)) << "the working directory got files";
}

TEST_F(CliTrace, JsonSummaryMatchesTheFiles) {
  const fs::path out = work_ / "gen";
  const CliResult r = run({"trace", "--generate", "2000", "--seed", "3", "--eta1", "1.5", "--eta2",
                           "1", "--method", "other", "--json", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  nlohmann::json j;
  ASSERT_NO_THROW(j = nlohmann::json::parse(r.out)) << r.out;
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["rays"], 2000);
  EXPECT_EQ(j["method"], "other");
  EXPECT_EQ(j["form"], "stable");
  EXPECT_EQ(j["precision"], "float");
  EXPECT_EQ(j["device"], engine().device().describe());
  // The library's device-information record, whole (`refract devices --json` has the same).
  EXPECT_EQ(j["device_info"]["device_name"], engine().device().device_name);
  EXPECT_EQ(j["device_info"].size(), refract::device_record(engine().device()).size());
  EXPECT_TRUE(j["trace_seconds"].is_number());
  EXPECT_TRUE(j["mrays_per_second"].is_number());

  const auto status = npy_values<std::uint8_t>(out / "status.npy");
  EXPECT_EQ(j["status_counts"]["refracted"], std::count(status.begin(), status.end(), 0));
  EXPECT_EQ(j["status_counts"]["total_internal_reflection"],
            std::count(status.begin(), status.end(), 1));
  EXPECT_EQ(j["status_counts"]["invalid_input"], std::count(status.begin(), status.end(), 2));

  // The sanity figures, recomputed here from the files in double.
  const auto incident = npy_values<float>(out / "incident.npy");
  const auto normal = npy_values<float>(out / "normal.npy");
  const auto transmitted = npy_values<float>(out / "transmitted.npy");
  double max_unit = 0, max_snell = 0;
  for (std::size_t k = 0; k < status.size(); ++k) {
    if (status[k] != 0) continue;
    refract::Vec3<double> i{incident[3 * k], incident[3 * k + 1], incident[3 * k + 2]};
    refract::Vec3<double> n{normal[3 * k], normal[3 * k + 1], normal[3 * k + 2]};
    refract::Vec3<double> t{transmitted[3 * k], transmitted[3 * k + 1], transmitted[3 * k + 2]};
    const bool entering = !refract::leaving(dot(i, n));  // I·N = +0 and -0 enter
    const double eta = entering ? 1.5 / 1.0 : 1.0 / 1.5;
    if (!entering) n = -n;
    max_unit = std::max(max_unit, std::abs(length(t) - 1));
    // As documented for the summary: directions, so I and N are normalised.
    n = normalize(n);
    max_snell = std::max(max_snell, length(cross(t, n) - eta * cross(normalize(i), n)));
  }
  // Double rounding in this recomputation: far below a float ulp.
  EXPECT_NEAR(j["max_unit_length_error"].get<double>(), max_unit, 1e-12);
  EXPECT_NEAR(j["max_snell_residual"].get<double>(), max_snell, 1e-12);
  EXPECT_GT(max_snell, 0.0);
  EXPECT_LT(max_snell, 8 * 1.5 * 0x1p-24);  // numerics.md: 8 u max(1, eta)
}

TEST_F(CliTrace, HumanSummaryNamesTheSetup) {
  const CliResult r = run({"trace", "--generate", "10", "--eta1", "1", "--eta2", "1.5", "--method",
                           "whitted", "--form", "textbook"});
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  for (const char* s : {"whitted", "textbook", "float", "Mrays/s", "Snell residual", "refracted"})
    EXPECT_NE(r.out.find(s), std::string::npos) << s << " missing in:\n" << r.out;
}

// ---- Results that must not pass for results ----

TEST_F(CliTrace, NonFiniteResultsAreWithheldWithExit3) {
  // The third formula's textbook form squares n = eta2/eta1 = 1e20: n^2 overflows float and
  // T becomes Inf/NaN while the status says "refracted".
  const Inputs in = varied_rays(100, 6);
  const auto incident = as<float>(in.incident), normal = as<float>(in.normal);
  write_vectors(work_ / "I.npy", incident);
  write_vectors(work_ / "N.npy", normal);
  TraceOptions options;
  options.method = Method::other;
  options.form = Form::textbook;
  const auto traced = library_trace(incident, normal, 1, 1e20, options);
  std::size_t bad = 0, first = 0;
  for (std::size_t k = 0; k < traced.status.size(); ++k) {
    if (traced.status[k] == 2) continue;
    bool finite = true;
    for (int c = 0; c < 3; ++c)
      finite = finite && std::isfinite(traced.transmitted[3 * k + c]) &&
               std::isfinite(traced.reflected[3 * k + c]);
    if (!finite && bad++ == 0) first = k;
  }
  ASSERT_GT(bad, 0u) << "these inputs no longer produce NaN/Inf: find other hard inputs";

  const fs::path out = work_ / "out";
  const CliResult r = run({"trace", "--incident", (work_ / "I.npy").string(), "--normal",
                           (work_ / "N.npy").string(), "--eta1", "1", "--eta2", "1e20", "--method",
                           "other", "--form", "textbook", "--out", out.string()});
  EXPECT_EQ(r.exit_code, 3) << describe(r);
  EXPECT_NE(r.err.find(std::to_string(bad) + " of " + std::to_string(in.count()) + " rays"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("first: ray " + std::to_string(first) + ","), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("(try --form stable)"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_EQ(r.out, "") << "a summary of withheld results was printed";

  // The stable form handles the same inputs.
  const CliResult stable = run({"trace", "--incident", (work_ / "I.npy").string(), "--normal",
                                (work_ / "N.npy").string(), "--eta1", "1", "--eta2", "1e20",
                                "--method", "other", "--out", out.string()});
  EXPECT_EQ(stable.exit_code, 0) << describe(stable);
}

// ---- Run-time failures: exit 1, nothing written ----

TEST_F(CliTrace, NoOpenCLPlatformIsExit1AndWritesNothing) {
  // ocl-icd reads vendor files from OCL_ICD_VENDORS: an empty directory means no platform.
  fs::create_directories(root_ / "no-vendors");
  const fs::path out = work_ / "out";
  const CliResult r =
      run({"trace", "--generate", "10", "--eta1", "1", "--eta2", "1.5", "--out", out.string()},
          {{"OCL_ICD_VENDORS", (root_ / "no-vendors").string()}});
  EXPECT_EQ(r.exit_code, 1) << describe(r);
  EXPECT_NE(r.err.find("no OpenCL platform"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CliTrace, OutputDirectoryHoldingADirectoryIsRefusedBeforeTracing) {
  // DIR is replaced as a whole (cli_transaction_test.cpp): a sub-directory, which cannot be
  // carried over into the new DIR, is refused before any work, and left alone.
  const fs::path out = work_ / "out";
  fs::create_directories(out / "status.npy" / "occupied");
  const CliResult r =
      run({"trace", "--generate", "10", "--eta1", "1", "--eta2", "1.5", "--out", out.string()});
  EXPECT_EQ(r.exit_code, 2) << describe(r);
  EXPECT_NE(r.err.find("'status.npy', which is not a plain file"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("refract: device"), std::string::npos) << "refused after opening the device";
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(out)) left.push_back(e.path().filename().string());
  EXPECT_EQ(left, std::vector<std::string>{"status.npy"});
  EXPECT_TRUE(fs::is_directory(out / "status.npy" / "occupied"));
}

// ---- Malformed or mismatched input: exit 2, a message naming the file or flag, no output ----

struct BadInput {
  std::string name;
  /// Prepares files in `dir` (which already holds good 4-ray float32 I.npy and N.npy) and
  /// returns the arguments after "trace", without --out.
  std::function<std::vector<std::string>(const fs::path& dir)> make;
  /// Each must occur in stderr.
  std::vector<std::string> message;
  bool add_out = true;
};

// gtest prints a parameter with this (instead of its bytes) when a case fails.
void PrintTo(const BadInput& bad, std::ostream* os) {
  *os << bad.name;
}

std::vector<std::string> good_args(const fs::path& dir) {
  return {"--incident", (dir / "I.npy").string(),
          "--normal",   (dir / "N.npy").string(),
          "--eta1",     "1",
          "--eta2",     "1.5"};
}

/// good_args with `flag`'s value replaced (or the flag removed, for a nullopt value).
std::vector<std::string> with(const fs::path& dir, const std::string& flag,
                              std::optional<std::string> value) {
  std::vector<std::string> a = good_args(dir);
  auto it = std::find(a.begin(), a.end(), flag);
  if (it == a.end()) {
    if (value) a.insert(a.end(), {flag, *value});
  } else if (value) {
    *(it + 1) = *value;
  } else {
    a.erase(it, it + 2);
  }
  return a;
}

/// Overwrites dir/<file> with raw bytes, then returns the good arguments.
std::function<std::vector<std::string>(const fs::path&)> replace_file(std::string file,
                                                                      std::string bytes) {
  return [file, bytes](const fs::path& dir) {
    write_bytes(dir / file, bytes);
    return good_args(dir);
  };
}

const std::string kFloat4x3(4 * 3 * 4, '\0');
const std::string kDict4x3 = "{'descr': '<f4', 'fortran_order': False, 'shape': (4, 3), }";

std::vector<BadInput> bad_inputs() {
  std::vector<BadInput> v;
  v.push_back(
      {"NotNpy", replace_file("I.npy", "this is not a .npy file at all"), {"I.npy", "--incident"}});
  v.push_back({"BadMagic",
               replace_file("N.npy", "\x93NUMPX" + raw_npy(kDict4x3, kFloat4x3).substr(6)),
               {"N.npy", "--normal"}});
  v.push_back({"TruncatedHeader",
               replace_file("I.npy", raw_npy(kDict4x3, "").substr(0, 30)),
               {"I.npy", "--incident"}});
  v.push_back(
      {"MalformedHeaderDict",
       replace_file("N.npy", raw_npy("{'descr': '<f4', 'fortran_order': False, 'shape': (4, 3 }",
                                     kFloat4x3)),
       {"N.npy", "--normal"}});
  v.push_back({"BigEndian",
               replace_file("I.npy", raw_npy("{'descr': '>f4', 'fortran_order': False, "
                                             "'shape': (4, 3), }",
                                             kFloat4x3)),
               {"I.npy", "--incident", "big-endian"}});
  v.push_back({"FortranOrder",
               replace_file("I.npy", raw_npy("{'descr': '<f4', 'fortran_order': True, "
                                             "'shape': (4, 3), }",
                                             kFloat4x3)),
               {"I.npy", "--incident", "fortran_order"}});
  // float16 is read (tests/cli/cli_surface_test.cpp); int16 is not a type directions take.
  v.push_back({"Int16",
               replace_file("N.npy", raw_npy("{'descr': '<i2', 'fortran_order': False, "
                                             "'shape': (4, 3), }",
                                             std::string(24, '\0'))),
               {"N.npy", "--normal", "int16", "float16, float32 or float64"}});
  v.push_back({"TruncatedData",
               replace_file("I.npy", raw_npy(kDict4x3, kFloat4x3.substr(8))),
               {"I.npy", "--incident"}});
  // (n,4) rows and (3,n) planes are read (tests/cli/cli_surface_test.cpp); (n,5) is neither.
  v.push_back(
      {"ShapeNby5",
       [](const fs::path& dir) {
         npy::write<float>(dir / "I.npy", {4, 5}, std::span<const float>(std::vector<float>(20)));
         return good_args(dir);
       },
       {"I.npy", "--incident", "(4, 5)", "(n, 4)", "(3, n)"}});
  v.push_back({"Shape1D",
               [](const fs::path& dir) {
                 npy::write<float>(dir / "N.npy", {12},
                                   std::span<const float>(std::vector<float>(12)));
                 return good_args(dir);
               },
               {"N.npy", "--normal", "(12,)"}});
  v.push_back({"DtypeInt32",
               [](const fs::path& dir) {
                 npy::write<std::int32_t>(
                     dir / "I.npy", {4, 3},
                     std::span<const std::int32_t>(std::vector<std::int32_t>(12)));
                 return good_args(dir);
               },
               {"I.npy", "--incident", "int32"}});
  v.push_back({"CountMismatch",
               [](const fs::path& dir) {
                 write_vectors(dir / "N.npy", std::vector<float>(15));
                 return good_args(dir);
               },
               {"N.npy", "--normal", "I.npy", "--incident", "holds 5 vectors", "holds 12"}});
  v.push_back(
      {"MissingIncidentFile",
       [](const fs::path& dir) { return with(dir, "--incident", (dir / "missing.npy").string()); },
       {"missing.npy", "--incident"}});
  v.push_back(
      {"MissingNormalFile",
       [](const fs::path& dir) { return with(dir, "--normal", (dir / "absent.npy").string()); },
       {"absent.npy", "--normal"}});
  v.push_back({"DirectoryAsInput",
               [](const fs::path& dir) {
                 fs::create_directories(dir / "adir.npy");
                 return with(dir, "--incident", (dir / "adir.npy").string());
               },
               {"adir.npy", "--incident"}});
  v.push_back({"NoEta2",
               [](const fs::path& dir) { return with(dir, "--eta2", std::nullopt); },
               {"--eta2"}});
  v.push_back({"NoEta1",
               [](const fs::path& dir) { return with(dir, "--eta1", std::nullopt); },
               {"--eta1"}});
  v.push_back({"NoNormal",
               [](const fs::path& dir) { return with(dir, "--normal", std::nullopt); },
               {"--normal"}});
  v.push_back({"NoIncident",
               [](const fs::path& dir) { return with(dir, "--incident", std::nullopt); },
               {"--incident"}});
  v.push_back({"NoRays",
               [](const fs::path&) {
                 return std::vector<std::string>{"--eta1", "1", "--eta2", "1.5"};
               },
               {"--incident", "--generate"}});
  v.push_back({"NoOut", [](const fs::path& dir) { return good_args(dir); }, {"--out"}, false});
  v.push_back({"UnknownMethod",
               [](const fs::path& dir) { return with(dir, "--method", "snell"); },
               {"--method", "snell", "heckbert"}});
  v.push_back({"UnknownForm",
               [](const fs::path& dir) { return with(dir, "--form", "fast"); },
               {"--form", "fast"}});
  v.push_back({"UnknownPrecision",
               [](const fs::path& dir) { return with(dir, "--precision", "half"); },
               {"--precision", "half", "float-correct"}});
  v.push_back(
      {"Eta1NaN", [](const fs::path& dir) { return with(dir, "--eta1", "nan"); }, {"--eta1"}});
  v.push_back(
      {"Eta2Inf", [](const fs::path& dir) { return with(dir, "--eta2", "inf"); }, {"--eta2"}});
  v.push_back(
      {"Eta1Zero", [](const fs::path& dir) { return with(dir, "--eta1", "0"); }, {"--eta1"}});
  v.push_back({"Eta2Negative",
               [](const fs::path& dir) { return with(dir, "--eta2", "-1.5"); },
               {"--eta2"}});
  v.push_back({"Eta1NotANumber",
               [](const fs::path& dir) { return with(dir, "--eta1", "glass"); },
               {"--eta1"}});
  v.push_back({"GenerateAndIncident",
               [](const fs::path& dir) { return with(dir, "--generate", "10"); },
               {"--generate"}});
  v.push_back({"SeedWithoutGenerate",
               [](const fs::path& dir) { return with(dir, "--seed", "3"); },
               {"--seed"}});
  v.push_back({"GenerateNegative",
               [](const fs::path&) {
                 return std::vector<std::string>{"--generate", "-5",     "--eta1",
                                                 "1",          "--eta2", "1.5"};
               },
               {"--generate"}});
  v.push_back({"OutUnderAFile",
               [](const fs::path& dir) {
                 write_bytes(dir / "plain", "x");
                 return with(dir, "--out", (dir / "plain" / "sub").string());
               },
               {"--out", "plain"},
               false});
  return v;
}

class CliTraceRejects : public CliFixture, public ::testing::WithParamInterface<BadInput> {};

TEST_P(CliTraceRejects, WithExit2AndNoOutput) {
  const BadInput& bad = GetParam();
  write_vectors(work_ / "I.npy", as<float>(varied_rays(4, 8).incident));
  write_vectors(work_ / "N.npy", as<float>(varied_rays(4, 8).normal));
  std::vector<std::string> args = bad.make(work_);
  args.insert(args.begin(), "trace");
  const fs::path out = work_ / "out";
  if (bad.add_out) args.insert(args.end(), {"--out", out.string()});
  const CliResult r = run(args);
  EXPECT_EQ(r.exit_code, 2) << describe(r);
  for (const std::string& s : bad.message)
    EXPECT_NE(r.err.find(s), std::string::npos) << "'" << s << "' missing in: " << r.err;
  EXPECT_FALSE(fs::exists(out)) << "output directory created";
  EXPECT_FALSE(fs::exists(work_ / "plain" / "sub"));
  EXPECT_EQ(r.out, "");

  // The same failure with an existing, empty output directory leaves it empty.
  if (bad.add_out) {
    fs::create_directories(out);
    const CliResult again = run(args);
    EXPECT_EQ(again.exit_code, 2) << describe(again);
    EXPECT_TRUE(is_empty_dir(out)) << "files left in an existing output directory";
  }
}

INSTANTIATE_TEST_SUITE_P(Cli, CliTraceRejects, ::testing::ValuesIn(bad_inputs()),
                         [](const ::testing::TestParamInfo<BadInput>& p) { return p.param.name; });

TEST_F(CliTrace, OutThatIsAFileIsExit2AndUntouched) {
  const fs::path out = work_ / "out";
  write_bytes(out, "precious");
  const CliResult r =
      run({"trace", "--generate", "10", "--eta1", "1", "--eta2", "1.5", "--out", out.string()});
  EXPECT_EQ(r.exit_code, 2) << describe(r);
  EXPECT_NE(r.err.find("--out"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(out), "precious");
}

// ---- refract devices ----

class CliDevices : public CliFixture {};

TEST_F(CliDevices, ListsEveryDeviceAndMarksTheDefault) {
  const auto devices = refract::list_devices();
  const auto& chosen = devices[refract::default_device_index(devices)];
  const CliResult r = run({"devices"}, {{"REFRACT_DEVICE_TYPE", std::nullopt},
                                        {"REFRACT_PLATFORM", std::nullopt},
                                        {"REFRACT_DEVICE", std::nullopt}});
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  for (const auto& d : devices)
    EXPECT_NE(r.out.find(d.device_name), std::string::npos) << d.device_name;
  EXPECT_NE(
      r.out.find("* device " + std::to_string(chosen.device_index) + ": " + chosen.device_name),
      std::string::npos)
      << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '*'), 2) << "one '*' in the legend, one mark";
  EXPECT_NE(r.out.find(chosen.fp64 ? "fp64: yes" : "fp64: no"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("max allocation"), std::string::npos) << r.out;
}

TEST_F(CliDevices, MarksTheEnvironmentSelection) {
  const auto devices = refract::list_devices();
  const std::size_t default_index = refract::default_device_index(devices);
  if (devices.size() < 2) {
    // With one device the selection is the default: no second mark.
    const CliResult r = run({"devices"}, {{"REFRACT_DEVICE_TYPE", std::nullopt},
                                          {"REFRACT_PLATFORM", "0"},
                                          {"REFRACT_DEVICE", "0"}});
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    EXPECT_EQ(r.out.find('>'), std::string::npos) << r.out;
    GTEST_SKIP() << "only one OpenCL device: cannot select one other than the default";
  }
  const auto& other = devices[default_index == 0 ? 1 : 0];
  const CliResult r = run({"devices"}, {{"REFRACT_DEVICE_TYPE", std::nullopt},
                                        {"REFRACT_PLATFORM", std::to_string(other.platform_index)},
                                        {"REFRACT_DEVICE", std::to_string(other.device_index)}});
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  EXPECT_NE(r.out.find("> device " + std::to_string(other.device_index) + ": " + other.device_name),
            std::string::npos)
      << r.out;
}

TEST_F(CliDevices, SelectionMatchingNothingIsReportedButStillLists) {
  const CliResult r = run({"devices"}, {{"REFRACT_DEVICE_TYPE", std::nullopt},
                                        {"REFRACT_DEVICE", "no-such-device-anywhere"}});
  EXPECT_EQ(r.exit_code, 0) << describe(r);
  EXPECT_NE(r.out.find("* device"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("no-such-device-anywhere"), std::string::npos) << r.err;
}

TEST_F(CliDevices, JsonListsTheDevices) {
  const auto devices = refract::list_devices();
  const CliResult r = run({"devices", "--json"}, {{"REFRACT_DEVICE_TYPE", std::nullopt},
                                                  {"REFRACT_PLATFORM", std::nullopt},
                                                  {"REFRACT_DEVICE", std::nullopt}});
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  nlohmann::json j;
  ASSERT_NO_THROW(j = nlohmann::json::parse(r.out)) << r.out;
  ASSERT_EQ(j["devices"].size(), devices.size());
  const std::size_t default_index = refract::default_device_index(devices);
  for (std::size_t i = 0; i < devices.size(); ++i) {
    const nlohmann::json& d = j["devices"][i];
    // Each entry is the library's device-information record, every field under its name, plus
    // the list's own facts: the default, the selection and which tuning applies.
    std::set<std::string> names = {"library_default", "selected", "tuning"};
    for (const refract::DeviceField& f : refract::device_record(devices[i]))
      names.insert(std::string(f.name));
    std::set<std::string> keys;
    for (const auto& [key, value] : d.items()) keys.insert(key);
    EXPECT_EQ(keys, names);
    EXPECT_EQ(d["device_name"], devices[i].device_name);
    EXPECT_EQ(d["fp64"], devices[i].fp64);
    EXPECT_EQ(d["correctly_rounded_divide_sqrt"], devices[i].correctly_rounded_sqrt);
    EXPECT_EQ(d["max_alloc_bytes"], devices[i].max_alloc_bytes);
    EXPECT_EQ(d["types"].get<std::vector<std::string>>().front(), devices[i].is_cpu   ? "cpu"
                                                                  : devices[i].is_gpu ? "gpu"
                                                                  : devices[i].is_accelerator
                                                                      ? "accelerator"
                                                                      : "custom");
    EXPECT_EQ(d["description"], devices[i].describe());
    EXPECT_EQ(d["library_default"], i == default_index);
    EXPECT_EQ(d["tuning"], refract::find_tuning(devices[i]).source);
  }
}

// ---- refract tune ----

using CliTune = CliFixture;

TEST_F(CliTune, WritesTheCacheFileAndADatabaseEntry) {
  const fs::path cache = root_ / "cache", entry = work_ / "entry.json";
  const EnvChanges env = {{"REFRACT_CACHE_DIR", cache.string()}, {"REFRACT_TUNING", std::nullopt}};
  const CliResult r = run({"tune",
                           "--precisions",
                           "float",
                           "--forms",
                           "stable",
                           "--layouts",
                           "planar",
                           "--cache-rays",
                           "4096",
                           "--memory-rays",
                           "16384",
                           "--rounds",
                           "1",
                           "--no-streaming-calibration",
                           "--out-json",
                           entry.string(),
                           "--name",
                           "test-machine",
                           "--results",
                           "docs/results/x.json",
                           "--device-contains",
                           "pthread,EPYC"},
                          env);
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  EXPECT_NE(r.out.find("heckbert stable float planar"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("tuning: measured (cache " + cache.string()), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("refract: heckbert stable float planar: r"), std::string::npos) << r.err;
  nlohmann::json j;
  ASSERT_NO_THROW(j = nlohmann::json::parse(slurp(entry)));
  EXPECT_EQ(j["name"], "test-machine");
  EXPECT_EQ(j["results"], "docs/results/x.json");
  EXPECT_EQ(j["device_contains"], (std::vector<std::string>{"pthread", "EPYC"}));
  EXPECT_EQ(j["platform_contains"], engine().device().platform_name);
  ASSERT_EQ(j["choices"].size(), 1u);
  EXPECT_EQ(j["choices"][0]["precision"], "float");
  // The cache file is what `refract devices` then reports.
  const CliResult devices = run({"devices", "--json"}, env);
  ASSERT_EQ(devices.exit_code, 0) << describe(devices);
  EXPECT_NE(devices.out.find("\"tuning\": \"cache " + cache.string()), std::string::npos)
      << devices.out;
}

TEST_F(CliTune, RefusesBadListsAndSizesBeforeMeasuring) {
  const fs::path cache = root_ / "cache";
  const EnvChanges env = {{"REFRACT_CACHE_DIR", cache.string()}};
  CliResult r = run({"tune", "--layouts", "planr"}, env);
  EXPECT_EQ(r.exit_code, 2) << describe(r);
  EXPECT_NE(r.err.find("--layouts: unknown layout 'planr'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("did you mean planar"), std::string::npos) << r.err;
  r = run({"tune", "--cache-rays", "100000", "--memory-rays", "1000"}, env);
  EXPECT_EQ(r.exit_code, 2) << describe(r);
  EXPECT_NE(r.err.find("--memory-rays (1000) must be at least --cache-rays (100000)"),
            std::string::npos)
      << r.err;
  r = run({"tune", "--name", "x"}, env);
  EXPECT_EQ(r.exit_code, 2) << describe(r);
  EXPECT_NE(r.err.find("give --out-json FILE"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(cache)) << "nothing measured, nothing written";
}

TEST_F(CliDevices, NoPlatformIsExit1WithInstallationAdvice) {
  fs::create_directories(root_ / "no-vendors");
  const CliResult r = run({"devices"}, {{"REFRACT_DEVICE_TYPE", std::nullopt},
                                        {"OCL_ICD_VENDORS", (root_ / "no-vendors").string()}});
  EXPECT_EQ(r.exit_code, 1) << describe(r);
  EXPECT_NE(r.err.find("no OpenCL platform"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("apt-get install pocl-opencl-icd"), std::string::npos) << r.err;
  EXPECT_EQ(r.out, "");
}

// ---- The command line as a whole ----

class CliGeneral : public CliFixture {};

TEST_F(CliGeneral, NoOrUnknownSubcommandIsExit2) {
  EXPECT_EQ(run({}).exit_code, 2);
  const CliResult r = run({"refrakt"});
  EXPECT_EQ(r.exit_code, 2) << describe(r);
  EXPECT_NE(r.err.find("refrakt"), std::string::npos) << r.err;
}

TEST_F(CliGeneral, HelpIsExit0AndListsTheSubcommands) {
  const CliResult r = run({"--help"});
  EXPECT_EQ(r.exit_code, 0) << describe(r);
  EXPECT_NE(r.out.find("devices"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("trace"), std::string::npos) << r.out;
  const CliResult t = run({"trace", "--help"});
  EXPECT_EQ(t.exit_code, 0) << describe(t);
  EXPECT_NE(t.out.find("--eta1"), std::string::npos) << t.out;
}

}  // namespace
