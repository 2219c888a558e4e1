// `refract trace` through scenes (src/cli/trace_pipeline.cpp): --scene with the sample scenes,
// --material1/--material2, --outputs subsets, --wavelength and --interface arrays, --fresnel, and
// every error path. The binary (REFRACT_CLI, or REFRACT_CLI_PATH from the build) runs as a child
// process; its files are checked against a SceneTracer run in this process on the same inputs.
//
// Conventions as everywhere: I points towards the surface, N is unit and points into medium 1
// (an interface's outside, --material1); eta = incident-side / transmitted-side index. A ray
// with I·N < 0 enters (outside -> inside), one with I·N > 0 leaves.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/stat.h>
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
#include <numbers>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "cli_runner.hpp"
#include "refract/effects.hpp"
#include "refract/materials.hpp"
#include "refract/npy.hpp"
#include "refract/refract.hpp"
#include "refract/scene.hpp"
#include "refract/scene_tracer.hpp"

namespace {

namespace fs = std::filesystem;
namespace npy = refract::npy;
namespace scene = refract::scene;
using refract::Outputs;
using refract::Precision;
using refract::SceneTracer;
using refract::TraceOptions;
using Sides = scene::Scene::Sides;
using namespace refract_cli_test;

/// Runs the CLI in a fresh temporary directory per test (tests/cli_runner.hpp).
class CliSceneFixture : public CliFixture {};

fs::path sample_path(const std::string& file) {
  return fs::path(REFRACT_TEST_DATA_DIR) / "scenes" / file;
}

// ---- Inputs and expected results ----

/// Rays for a scene: random unit directions turned to the scene's side, normal incidence, a
/// grazing-ish ray and invalid input; each with a wavelength in the scene's range and an
/// interface index in turn. Values are floats (kept as float: the files are float32).
struct SceneInputs {
  std::vector<float> incident, normal, wavelength;
  std::vector<std::int32_t> interface_index;
  std::size_t count() const { return incident.size() / 3; }
};

SceneInputs scene_inputs(const scene::Scene& s, std::size_t random_rays, std::uint64_t seed) {
  std::mt19937_64 g(seed);
  std::normal_distribution<double> gauss;
  auto unit = [&] {
    double x = gauss(g), y = gauss(g), z = gauss(g), l = std::sqrt(x * x + y * y + z * z);
    return std::vector<float>{float(x / l), float(y / l), float(z / l)};
  };
  SceneInputs in;
  const auto [lo, hi] = s.wavelength_nm.value_or(std::pair{587.56, 587.56});
  std::size_t k = 0;
  auto add = [&](std::vector<float> i, std::vector<float> n) {
    const double d = double(i[0]) * n[0] + double(i[1]) * n[1] + double(i[2]) * n[2];
    if ((s.sides == Sides::entering && d > 0) || (s.sides == Sides::leaving && d < 0))
      for (float& c : i) c = -c;
    in.incident.insert(in.incident.end(), i.begin(), i.end());
    in.normal.insert(in.normal.end(), n.begin(), n.end());
    in.wavelength.push_back(float(lo + (hi - lo) * double(k % 64) / 63));
    in.interface_index.push_back(static_cast<std::int32_t>(k % s.interfaces.size()));
    ++k;
  };
  for (std::size_t r = 0; r < random_rays; ++r) add(unit(), unit());
  const bool leaving = s.sides == Sides::leaving;
  add({0, 0, leaving ? 1.f : -1.f}, {0, 0, 1});  // normal incidence
  add({0.9999995f, 0, leaving ? 1e-3f : -1e-3f}, {0, 0, 1});
  add({std::numeric_limits<float>::quiet_NaN(), 0, -1}, {0, 0, 1});  // invalid input
  add({0, 0, 0}, {0, 0, 1});                                         // invalid: zero I
  return in;
}

template <class T>
void write_npy(const fs::path& p, std::vector<std::size_t> shape, const std::vector<T>& v) {
  npy::write<T>(p, std::span<const std::size_t>(shape), std::span<const T>(v));
}

/// Every output of a SceneTracer run on float rays, as the CLI would write them.
struct Expected {
  Outputs outputs;
  std::vector<float> transmitted, reflected, reflectance, reflectance_s, reflectance_p, eta,
      cos_theta_t;
  std::vector<std::uint8_t> status;
};

Expected library_trace(const scene::Scene& s, const SceneInputs& in, const TraceOptions& o = {}) {
  SceneTracer tracer(engine(), s, o);
  Expected e;
  e.outputs = tracer.outputs();
  const std::size_t n = in.count();
  auto size = [&](std::vector<float>& v, bool on, std::size_t per_ray) {
    if (on) v.resize(per_ray * n);
  };
  size(e.transmitted, e.outputs.transmitted, 3);
  size(e.reflected, e.outputs.reflected, 3);
  size(e.reflectance, e.outputs.reflectance, 1);
  size(e.reflectance_s, e.outputs.reflectance_s, 1);
  size(e.reflectance_p, e.outputs.reflectance_p, 1);
  size(e.eta, e.outputs.eta, 1);
  size(e.cos_theta_t, e.outputs.cos_theta_t, 1);
  if (e.outputs.status) e.status.resize(n);
  refract::SceneRays<float> rays;
  rays.incident = in.incident;
  rays.normal = in.normal;
  const refract::IndexSource src = tracer.config().indices;
  if (src == refract::IndexSource::formula || src == refract::IndexSource::table)
    rays.wavelength_nm = in.wavelength;
  if (tracer.config().per_ray_interface) rays.interface_index = in.interface_index;
  refract::SceneResults<float> out;
  out.transmitted = e.transmitted;
  out.reflected = e.reflected;
  out.status = e.status;
  out.reflectance = e.reflectance;
  out.reflectance_s = e.reflectance_s;
  out.reflectance_p = e.reflectance_p;
  out.eta = e.eta;
  out.cos_theta_t = e.cos_theta_t;
  tracer.trace(rays, out);
  return e;
}

/// The .npy files in `dir` (beside them every DIR holds summary.json, tested in
/// cli_transaction_test.cpp).
std::set<std::string> files_in(const fs::path& dir) {
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".npy") names.insert(e.path().filename().string());
  return names;
}

/// The files the expected outputs name.
std::set<std::string> output_files(const Outputs& o) {
  std::set<std::string> f;
  for (const auto& row : refract::output_table)
    if (o.has(row.id)) f.insert(std::string(row.name) + ".npy");
  return f;
}

void expect_files_match(const fs::path& out, const Expected& e, std::size_t n) {
  EXPECT_EQ(files_in(out), output_files(e.outputs)) << "exactly the scene's outputs are written";
  if (e.outputs.transmitted) expect_npy_equals(out / "transmitted.npy", {n, 3}, e.transmitted);
  if (e.outputs.reflected) expect_npy_equals(out / "reflected.npy", {n, 3}, e.reflected);
  if (e.outputs.status) expect_npy_equals(out / "status.npy", {n}, e.status);
  if (e.outputs.reflectance) expect_npy_equals(out / "reflectance.npy", {n}, e.reflectance);
  if (e.outputs.reflectance_s) expect_npy_equals(out / "reflectance_s.npy", {n}, e.reflectance_s);
  if (e.outputs.reflectance_p) expect_npy_equals(out / "reflectance_p.npy", {n}, e.reflectance_p);
  if (e.outputs.eta) expect_npy_equals(out / "eta.npy", {n}, e.eta);
  if (e.outputs.cos_theta_t) expect_npy_equals(out / "cos_theta_t.npy", {n}, e.cos_theta_t);
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// ---- --scene with every sample scene ----

class CliSceneSamples : public CliSceneFixture,
                        public ::testing::WithParamInterface<std::string> {};

TEST_P(CliSceneSamples, WritesExactlyTheScenesOutputsAsTheSceneTracerComputesThem) {
  const fs::path file = sample_path(GetParam());
  const scene::Scene s = scene::parse_file(file);
  const SceneInputs in = scene_inputs(s, 300, 11);
  const std::size_t n = in.count();
  write_npy(work_ / "I.npy", {n, 3}, in.incident);
  write_npy(work_ / "N.npy", {n, 3}, in.normal);
  std::vector<std::string> args = {"trace",
                                   "--scene",
                                   file.string(),
                                   "--incident",
                                   (work_ / "I.npy").string(),
                                   "--normal",
                                   (work_ / "N.npy").string()};
  if (s.wavelength_nm) {
    write_npy(work_ / "W.npy", {n}, in.wavelength);
    args.insert(args.end(), {"--wavelength", (work_ / "W.npy").string()});
  }
  if (s.interfaces.size() > 1) {
    write_npy(work_ / "IDX.npy", {n}, in.interface_index);
    args.insert(args.end(), {"--interface", (work_ / "IDX.npy").string()});
  }
  const fs::path out = work_ / "out";
  args.insert(args.end(), {"--out", out.string()});
  const CliResult r = run(args);
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  // One stderr line per effect, from the analysis.
  const refract::effects::Explained x = refract::effects::analyse(s);
  for (const auto& [name, why] : x.reasons)
    EXPECT_TRUE(contains(r.err, "refract: effect " + name) && contains(r.err, why))
        << name << " missing in:\n"
        << r.err;
  expect_files_match(out, library_trace(s, in), n);
}

INSTANTIATE_TEST_SUITE_P(CliScene, CliSceneSamples,
                         ::testing::Values("air_water_entering.json", "all_material_forms.json",
                                           "aquarium.json", "constant_glass_visible.json",
                                           "dispersive_flip.json", "glass_sphere.json",
                                           "pond_schlick.json", "prism_table.json",
                                           "sphere_tir_reflect.json"),
                         [](const ::testing::TestParamInfo<std::string>& p) {
                           return p.param.substr(0, p.param.find('.'));
                         });

// ---- --material1 / --material2 ----

class CliSceneTrace : public CliSceneFixture {
 protected:
  /// Writes I.npy and N.npy of `in` and returns the arguments naming them.
  std::vector<std::string> ray_args(const SceneInputs& in) {
    write_npy(work_ / "I.npy", {in.count(), 3}, in.incident);
    write_npy(work_ / "N.npy", {in.count(), 3}, in.normal);
    return {"--incident", (work_ / "I.npy").string(), "--normal", (work_ / "N.npy").string()};
  }
  CliResult trace(std::vector<std::string> args, const SceneInputs& in, const fs::path& out) {
    std::vector<std::string> a = {"trace"};
    const auto rays = ray_args(in);
    a.insert(a.end(), rays.begin(), rays.end());
    a.insert(a.end(), args.begin(), args.end());
    a.insert(a.end(), {"--out", out.string()});
    return run(a);
  }
};

scene::Scene one_interface() {
  return scene::Builder("one interface")
      .interface("i", "air", "water")
      .output("transmitted")
      .build();
}

TEST_F(CliSceneTrace, CatalogueMaterialsAreTheirIndicesAtTheDLine) {
  // Without wavelengths: the materials' indices at 587.56 nm through the plain trace, bit for bit.
  const SceneInputs in = scene_inputs(one_interface(), 400, 12);
  const fs::path out = work_ / "out";
  const CliResult r = trace({"--material1", "N-BK7", "--material2", "air"}, in, out);
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  const double n1 = refract::materials::from_catalogue("N-BK7").index(587.56);
  const double n2 = refract::materials::from_catalogue("air").index(587.56);
  const std::size_t n = in.count();
  std::vector<float> t(3 * n), rr(3 * n);
  std::vector<std::uint8_t> st(n);
  engine().trace(std::span<const float>(in.incident), std::span<const float>(in.normal), n1, n2,
                 {t, rr, st});
  // The foundation's outputs, and only those.
  EXPECT_EQ(files_in(out),
            (std::set<std::string>{"transmitted.npy", "reflected.npy", "status.npy"}));
  expect_npy_equals(out / "transmitted.npy", {n, 3}, t);
  expect_npy_equals(out / "reflected.npy", {n, 3}, rr);
  expect_npy_equals(out / "status.npy", {n}, st);
  for (std::uint8_t s : {0, 1, 2}) EXPECT_NE(std::count(st.begin(), st.end(), s), 0) << int(s);
  EXPECT_TRUE(contains(r.err, "refract: effect tir_handling")) << r.err;
  EXPECT_TRUE(contains(r.err, "refract: effect dispersion")) << r.err;
  EXPECT_TRUE(contains(r.out, "N-BK7")) << r.out;
}

TEST_F(CliSceneTrace, NumbersAndEtaFlagsMakeConstantMedia) {
  const SceneInputs in = scene_inputs(one_interface(), 200, 13);
  const std::size_t n = in.count();
  std::vector<float> t(3 * n), rr(3 * n);
  std::vector<std::uint8_t> st(n);
  engine().trace(std::span<const float>(in.incident), std::span<const float>(in.normal), 1.33, 1.0,
                 {t, rr, st});
  // --material1 as a number, and --eta2 beside it (a scene flag puts the run in scene mode).
  for (const auto& flags : {std::vector<std::string>{"--material1", "1.33", "--material2", "1"},
                            std::vector<std::string>{"--material1", "1.33", "--eta2", "1"},
                            std::vector<std::string>{"--eta1", "1.33", "--eta2", "1", "--outputs",
                                                     "transmitted,status"}}) {
    const fs::path out = work_ / ("out" + std::to_string(runs_));
    const CliResult r = trace(flags, in, out);
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    expect_npy_equals(out / "transmitted.npy", {n, 3}, t);
    expect_npy_equals(out / "status.npy", {n}, st);
  }
}

TEST_F(CliSceneTrace, WavelengthsMakeTheRaysDisperse) {
  const scene::Scene probe = one_interface();
  SceneInputs in = scene_inputs(probe, 200, 14);
  const std::size_t n = in.count();
  // 400-700 nm over the rays: the scene's range is their min-max.
  for (std::size_t k = 0; k < n; ++k) in.wavelength[k] = float(400 + 300.0 * k / (n - 1));
  write_npy(work_ / "W32.npy", {n}, in.wavelength);
  write_npy(work_ / "W64.npy", {n},
            std::vector<double>(in.wavelength.begin(), in.wavelength.end()));
  const scene::Scene expected_scene = scene::Builder("expected")
                                          .interface("i", "air", "N-BK7")
                                          .wavelength_nm(400, 700)
                                          .output("transmitted")
                                          .output("eta")
                                          .build();
  const Expected e = library_trace(expected_scene, in);
  for (const char* w : {"W32.npy", "W64.npy"}) {
    SCOPED_TRACE(w);
    const fs::path out = work_ / (std::string("out-") + w);
    const CliResult r = trace({"--material1", "air", "--material2", "N-BK7", "--wavelength",
                               (work_ / w).string(), "--outputs", "transmitted,eta"},
                              in, out);
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    EXPECT_TRUE(contains(r.err, "formula")) << r.err;
    expect_files_match(out, e, n);
  }
  // And the indices are those of each ray's wavelength (an independent check of the above).
  const auto& air = refract::materials::from_catalogue("air");
  const auto& glass = refract::materials::from_catalogue("N-BK7");
  for (std::size_t k = 0; k < n; ++k) {
    if (std::isnan(in.incident[3 * k]) || in.incident[3 * k + 2] == 0) continue;  // invalid
    const double d = double(in.incident[3 * k]) * in.normal[3 * k] +
                     double(in.incident[3 * k + 1]) * in.normal[3 * k + 1] +
                     double(in.incident[3 * k + 2]) * in.normal[3 * k + 2];
    const double na = air.index(in.wavelength[k]), ng = glass.index(in.wavelength[k]);
    const double eta = d > 0 ? ng / na : na / ng;
    EXPECT_NEAR(e.eta[k], eta, 16 * 0x1p-24 * eta) << "ray " << k;
  }
}

TEST_F(CliSceneTrace, OutputsSubsetWritesOnlyThoseFilesInThePrecisionsType) {
  const SceneInputs in = scene_inputs(one_interface(), 100, 15);
  const std::size_t n = in.count();
  const fs::path out = work_ / "out";
  const CliResult r =
      trace({"--eta1", "1", "--eta2", "1.5", "--outputs", "cos_theta_t,reflectance_p"}, in, out);
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  EXPECT_EQ(files_in(out), (std::set<std::string>{"cos_theta_t.npy", "reflectance_p.npy"}));
  const scene::Scene s = scene::Builder("expected")
                             .material("one", 1.0)
                             .material("glass", 1.5)
                             .interface("i", "one", "glass")
                             .output("cos_theta_t")
                             .output("reflectance_p")
                             .build();
  expect_files_match(out, library_trace(s, in), n);

  if (engine().device().fp64) {
    const fs::path out64 = work_ / "out64";
    const CliResult d = trace(
        {"--eta1", "1", "--eta2", "1.5", "--outputs", "eta, reflected", "--precision", "double"},
        in, out64);
    ASSERT_EQ(d.exit_code, 0) << describe(d);
    EXPECT_EQ(files_in(out64), (std::set<std::string>{"eta.npy", "reflected.npy"}));
    EXPECT_EQ(npy::read(out64 / "eta.npy").dtype, npy::DType::float64);
    EXPECT_EQ(npy::read(out64 / "eta.npy").shape, (std::vector<std::size_t>{n}));
    EXPECT_EQ(npy::read(out64 / "reflected.npy").dtype, npy::DType::float64);
    EXPECT_EQ(npy::read(out64 / "reflected.npy").shape, (std::vector<std::size_t>{n, 3}));
  }
}

TEST_F(CliSceneTrace, OutputsAndFresnelOverrideTheScenes) {
  const fs::path file = sample_path("glass_sphere.json");  // outputs: transmitted, status
  const scene::Scene s = scene::parse_file(file);
  const SceneInputs in = scene_inputs(s, 200, 16);
  const std::size_t n = in.count();
  scene::Scene wanted = s;
  wanted.outputs = {"reflectance", "eta"};
  wanted.fresnel = scene::FresnelModel::schlick;
  const Expected schlick = library_trace(wanted, in);
  wanted.fresnel = scene::FresnelModel::exact;
  const Expected exact = library_trace(wanted, in);
  ASSERT_NE(schlick.reflectance, exact.reflectance) << "the inputs do not tell the models apart";
  for (const char* model : {"schlick", "exact"}) {
    const fs::path out = work_ / model;
    const CliResult r = trace(
        {"--scene", file.string(), "--outputs", "reflectance,eta", "--fresnel", model}, in, out);
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    EXPECT_TRUE(contains(r.err, std::string("refract: effect fresnel"))) << r.err;
    expect_files_match(out, std::string(model) == "schlick" ? schlick : exact, n);
  }
}

TEST_F(CliSceneTrace, InterfaceIndicesOfAnyIntegerTypeAndOutOfRangeOnesAreInvalidRays) {
  const fs::path file = sample_path("aquarium.json");
  const scene::Scene s = scene::parse_file(file);
  SceneInputs in = scene_inputs(s, 200, 17);
  const std::size_t n = in.count();
  // The last three valid random rays get indices no interface has: -1, 2, and 2^32 (which a
  // careless conversion to int32 would turn into 0).
  std::vector<std::int64_t> wide(in.interface_index.begin(), in.interface_index.end());
  wide[0] = -1, wide[1] = 2, wide[2] = std::int64_t{1} << 32;
  in.interface_index[0] = in.interface_index[1] = in.interface_index[2] = -1;
  write_npy(work_ / "W.npy", {n}, in.wavelength);
  write_npy(work_ / "IDX64.npy", {n}, wide);
  std::vector<std::int32_t> narrow(wide.begin(), wide.end());
  narrow[2] = 7;
  write_npy(work_ / "IDX32.npy", {n}, narrow);
  std::vector<std::uint8_t> small(in.interface_index.begin(), in.interface_index.end());
  small[0] = small[1] = small[2] = 200;
  write_npy(work_ / "IDX8.npy", {n}, small);
  const Expected e = library_trace(s, in);
  for (std::size_t k = 0; k < 3; ++k)
    for (int c = 0; c < 3; ++c) ASSERT_EQ(e.transmitted[3 * k + c], 0.0f) << "ray " << k;
  for (const char* idx : {"IDX64.npy", "IDX32.npy", "IDX8.npy"}) {
    SCOPED_TRACE(idx);
    const fs::path out = work_ / (std::string("out-") + idx);
    const CliResult r = trace({"--scene", file.string(), "--wavelength", (work_ / "W.npy").string(),
                               "--interface", (work_ / idx).string()},
                              in, out);
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    expect_files_match(out, e, n);
  }
}

TEST_F(CliSceneTrace, WavelengthOutsideTheScenesRangeIsAnInvalidRay) {
  const fs::path file = sample_path("prism_table.json");  // 400-700 nm, outputs T and eta
  const scene::Scene s = scene::parse_file(file);
  SceneInputs in = scene_inputs(s, 50, 18);
  in.wavelength[0] = 350, in.wavelength[1] = std::numeric_limits<float>::infinity();
  const std::size_t n = in.count();
  write_npy(work_ / "W.npy", {n}, in.wavelength);
  const fs::path out = work_ / "out";
  const CliResult r =
      trace({"--scene", file.string(), "--wavelength", (work_ / "W.npy").string()}, in, out);
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  const auto eta = npy_values<float>(out / "eta.npy");
  const auto t = npy_values<float>(out / "transmitted.npy");
  ASSERT_EQ(eta.size(), n);
  EXPECT_EQ(eta[0], 0.0f);
  EXPECT_EQ(eta[1], 0.0f);
  EXPECT_EQ(t[2], 0.0f);
  EXPECT_GT(eta[2], 0.0f);
  expect_files_match(out, library_trace(s, in), n);
}

TEST_F(CliSceneTrace, WavelengthsAScenesIndicesDoNotDependOnAreAcceptedAndSaidSo) {
  const fs::path file = sample_path("constant_glass_visible.json");
  const scene::Scene s = scene::parse_file(file);
  const SceneInputs in = scene_inputs(s, 50, 19);
  write_npy(work_ / "W.npy", {in.count()}, in.wavelength);
  const fs::path out = work_ / "out";
  const CliResult r =
      trace({"--scene", file.string(), "--wavelength", (work_ / "W.npy").string()}, in, out);
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  EXPECT_TRUE(contains(r.err, "--wavelength is not needed")) << r.err;
  expect_files_match(out, library_trace(s, in), in.count());
}

TEST_F(CliSceneTrace, GenerateTurnsRaysToTheScenesSide) {
  const fs::path file = sample_path("air_water_entering.json");
  const fs::path out = work_ / "gen";
  const CliResult r =
      run({"trace", "--scene", file.string(), "--generate", "1000", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  const auto i = npy_values<float>(out / "incident.npy");
  const auto nn = npy_values<float>(out / "normal.npy");
  ASSERT_EQ(i.size(), 3000u);
  for (std::size_t k = 0; k < 1000; ++k)
    ASSERT_LT(double(i[3 * k]) * nn[3 * k] + double(i[3 * k + 1]) * nn[3 * k + 1] +
                  double(i[3 * k + 2]) * nn[3 * k + 2],
              0.0)
        << "ray " << k << " does not enter";
  EXPECT_EQ(files_in(out), (std::set<std::string>{"incident.npy", "normal.npy", "transmitted.npy",
                                                  "cos_theta_t.npy"}));
  SceneInputs in;
  in.incident = i;
  in.normal = nn;
  const Expected e = library_trace(scene::parse_file(file), in);
  expect_npy_equals(out / "transmitted.npy", {1000, 3}, e.transmitted);
  expect_npy_equals(out / "cos_theta_t.npy", {1000}, e.cos_theta_t);
}

TEST_F(CliSceneTrace, EmptyBatchThroughADispersiveScene) {
  const fs::path file = sample_path("aquarium.json");
  SceneInputs none;
  write_npy(work_ / "W.npy", {0}, std::vector<float>{});
  write_npy(work_ / "IDX.npy", {0}, std::vector<std::int32_t>{});
  const fs::path out = work_ / "out";
  const CliResult r = trace({"--scene", file.string(), "--wavelength", (work_ / "W.npy").string(),
                             "--interface", (work_ / "IDX.npy").string()},
                            none, out);
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  expect_npy_equals(out / "transmitted.npy", {0, 3}, std::vector<float>{});
  expect_npy_equals(out / "reflectance.npy", {0}, std::vector<float>{});
}

TEST_F(CliSceneTrace, JsonSummaryNamesTheSceneItsEffectsAndOutputs) {
  const fs::path file = sample_path("pond_schlick.json");  // tir: flag adds the status
  const fs::path out = work_ / "gen";
  const CliResult r = run(
      {"trace", "--scene", file.string(), "--generate", "2000", "--json", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  nlohmann::json j;
  ASSERT_NO_THROW(j = nlohmann::json::parse(r.out)) << r.out;
  EXPECT_EQ(j["scene"], file.string());
  EXPECT_EQ(j["rays"], 2000);
  EXPECT_EQ(j["outputs"], (nlohmann::json{"transmitted", "status", "reflectance"}));
  EXPECT_EQ(j["effects"]["tir_handling"], true);
  EXPECT_EQ(j["effects"]["fresnel"], "schlick");
  EXPECT_EQ(j["effects"]["dispersion"], "none");
  // The status is written (tir: flag produces it) and the counts are those of the file.
  const auto status = npy_values<std::uint8_t>(out / "status.npy");
  ASSERT_EQ(status.size(), 2000u);
  EXPECT_EQ(j["status_counts"]["refracted"], std::count(status.begin(), status.end(), 0));
  EXPECT_EQ(j["status_counts"]["total_internal_reflection"],
            std::count(status.begin(), status.end(), 1));
  EXPECT_GT(std::count(status.begin(), status.end(), 1), 0);
  // air 1.000277 / water 1.3334: the indices at the d line.
  EXPECT_NEAR(j["eta1"].get<double>(), 1.000277, 1e-6);
  EXPECT_NEAR(j["eta2"].get<double>(), 1.3334, 1e-4);
  EXPECT_TRUE(j["max_snell_residual"].is_number());
  EXPECT_LT(j["max_snell_residual"].get<double>(), 8 * 1.34 * 0x1p-24);
  const auto t = npy_values<float>(out / "transmitted.npy");
  for (std::size_t k = 0; k < 2000; ++k)
    if (status[k] == 1) {
      for (int c = 0; c < 3; ++c) ASSERT_EQ(t[3 * k + c], 0.0f) << "tir: flag gives T = 0";
    }
}

TEST_F(CliSceneTrace, NonFiniteResultsWithoutAStatusAreWithheldWithExit3) {
  // The third formula's textbook form squares n = 1e20: n^2 overflows float.
  const scene::Scene s = scene::Builder("absurd")
                             .material("one", 1.0)
                             .material("dense", 1e20)
                             .interface("i", "one", "dense")
                             .output("transmitted")
                             .build();
  const SceneInputs in = scene_inputs(s, 100, 20);
  TraceOptions o;
  o.method = refract::Method::other;
  o.form = refract::Form::textbook;
  const Expected e = library_trace(s, in, o);
  ASSERT_TRUE(std::any_of(e.transmitted.begin(), e.transmitted.end(), [](float v) {
    return !std::isfinite(v);
  })) << "these inputs no longer produce NaN/Inf: find other hard inputs";
  const fs::path out = work_ / "out";
  const CliResult r = trace({"--eta1", "1", "--eta2", "1e20", "--outputs", "transmitted",
                             "--method", "other", "--form", "textbook"},
                            in, out);
  EXPECT_EQ(r.exit_code, 3) << describe(r);
  EXPECT_TRUE(contains(r.err, "NaN or Inf")) << r.err;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_EQ(r.out, "");
}

TEST_F(CliSceneTrace, FailedCommitLeavesNoOutputs) {
  // The rename that makes DIR visible fails (injected: EBUSY, as under a bind mount): no DIR,
  // no temporary beside it (tests/cli/cli_transaction_test.cpp has the other cases).
  const fs::path out = work_ / "out";
  const CliResult r = run({"trace", "--scene", sample_path("glass_sphere.json").string(),
                           "--generate", "10", "--out", out.string()},
                          {{"REFRACT_FAULT_INJECT", "fail-rename:1"}});
  EXPECT_EQ(r.exit_code, 1) << describe(r);
  EXPECT_TRUE(contains(r.err, "cannot move the new directory into place")) << r.err;
  EXPECT_FALSE(fs::exists(out));
  for (const auto& e : fs::directory_iterator(work_))
    EXPECT_EQ(e.path().filename().string().find(".refract-new-"), std::string::npos) << e.path();
}

// ---- Effects' inputs and the summary's words ----

TEST_F(CliSceneTrace, PathLengthsGiveAnAbsorbingScenesTransmittance) {
  // The sample's tinted glass in dyed water: each ray's path length (mm) through the medium it
  // enters, the same transmittance as the SceneTracer's on the same inputs, bit for bit.
  const fs::path file = sample_path("absorbing_glass.json");
  const scene::Scene s = scene::parse_file(file);
  const SceneInputs in = scene_inputs(s, 60, 31);
  const std::size_t n = in.count();
  std::vector<float> d(n);
  for (std::size_t k = 0; k < n; ++k) d[k] = 2.5f * float(k % 7);
  write_npy(work_ / "W.npy", {n}, in.wavelength);
  write_npy(work_ / "D.npy", {n}, d);
  const fs::path out = work_ / "out";
  const CliResult r = trace({"--scene", file.string(), "--wavelength", (work_ / "W.npy").string(),
                             "--path-length", (work_ / "D.npy").string()},
                            in, out);
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  SceneTracer tracer(engine(), s);
  std::vector<float> t(3 * n), tau(n, -1);
  std::vector<std::uint8_t> st(n);
  refract::SceneRays<float> rays;
  rays.incident = in.incident;
  rays.normal = in.normal;
  rays.wavelength_nm = in.wavelength;
  rays.path_length_mm = d;
  refract::SceneResults<float> res;
  res.transmitted = t;
  res.transmittance = tau;
  res.status = st;
  tracer.trace(rays, res);
  expect_npy_equals(out / "transmittance.npy", {n}, tau);
  expect_npy_equals(out / "status.npy", {n}, st);
  // The glass absorbs 0.05/mm: a 15 mm path into it keeps exp(-0.75).
  bool seen = false;
  for (std::size_t k = 0; k < n; ++k)
    if (st[k] == 0 && d[k] == 15.0f &&
        in.incident[3 * k] * in.normal[3 * k] + in.incident[3 * k + 1] * in.normal[3 * k + 1] +
                in.incident[3 * k + 2] * in.normal[3 * k + 2] <
            0) {
      EXPECT_NEAR(tau[k], std::exp(-0.75), 1e-6) << "ray " << k;
      seen = true;
    }
  EXPECT_TRUE(seen);
}

TEST_F(CliSceneTrace, PathLengthsAreCheckedLikeTheOtherPerRayInputs) {
  const fs::path file = sample_path("absorbing_glass.json");
  const SceneInputs in = scene_inputs(scene::parse_file(file), 10, 32);
  const std::size_t n = in.count();
  write_npy(work_ / "W.npy", {n}, in.wavelength);
  const std::vector<std::string> scene_args = {"--scene", file.string(), "--wavelength",
                                               (work_ / "W.npy").string()};
  auto refused = [&](const std::vector<std::string>& extra, const std::string& message,
                     const std::vector<std::string>& scene = {}) {
    std::vector<std::string> a = scene.empty() ? scene_args : scene;
    a.insert(a.end(), extra.begin(), extra.end());
    const fs::path out = work_ / ("out" + std::to_string(runs_));
    const CliResult r = trace(a, in, out);
    EXPECT_EQ(r.exit_code, 2) << describe(r);
    EXPECT_TRUE(contains(r.err, message)) << r.err;
    EXPECT_FALSE(fs::exists(out)) << "nothing written";
  };
  const std::string d = (work_ / "D.npy").string();
  refused({}, "--path-length D.npy is required: ");
  write_npy(work_ / "D.npy", {n}, std::vector<std::int32_t>(n, 1));
  refused({"--path-length", d}, d + " (--path-length): dtype int32; --path-length reads float32");
  write_npy(work_ / "D.npy", {n / 2, 2}, std::vector<float>(n, 1));
  refused({"--path-length", d},
          d + " (--path-length): shape (" + std::to_string(n / 2) + ", 2) is not (n,)");
  write_npy(work_ / "D.npy", {n - 1}, std::vector<float>(n - 1, 1));
  refused({"--path-length", d}, "--path-length " + d + " holds " + std::to_string(n - 1) +
                                    " values but there are " + std::to_string(n) + " rays");
  std::vector<double> bad(n, 1);
  bad[3] = -0.5;
  write_npy(work_ / "D.npy", {n}, bad);
  refused({"--path-length", d}, d + " (--path-length): element 3 is -0.5: path lengths are finite "
                                    "and >= 0 (mm)");
  bad[3] = 1, bad[5] = std::numeric_limits<double>::quiet_NaN();
  write_npy(work_ / "D.npy", {n}, bad);
  refused({"--path-length", d}, "element 5 is nan");
  bad[5] = std::numeric_limits<double>::infinity();
  write_npy(work_ / "D.npy", {n}, bad);
  refused({"--path-length", d}, "element 5 is inf");
  ASSERT_EQ(::mkfifo((work_ / "fifo").c_str(), 0644), 0);
  refused({"--path-length", (work_ / "fifo").string()},
          (work_ / "fifo").string() + " (--path-length): is a named pipe");
  // Given to a scene without transmittance.
  write_npy(work_ / "D.npy", {n}, std::vector<float>(n, 1));
  refused({"--path-length", d}, "lists no transmittance output",
          {"--scene", sample_path("glass_sphere.json").string()});
}

TEST_F(CliSceneTrace, SummarySaysConductorRaysAreReflectedByTheConductor) {
  // Status 1 is "no transmitted ray": total internal reflection at a dielectric, the mirror
  // reflection of a conductor (docs/scenes.md); the summary says which the scene can have.
  auto status_line = [&](const std::string& scene_text, std::vector<std::string> extra = {}) {
    const fs::path file = work_ / ("scene" + std::to_string(runs_) + ".json");
    std::ofstream(file) << scene_text;
    std::vector<std::string> a = {"trace", "--scene", file.string(), "--generate", "40"};
    a.insert(a.end(), extra.begin(), extra.end());
    const CliResult r = run(a);
    EXPECT_EQ(r.exit_code, 0) << describe(r);
    const std::size_t at = r.out.find("status:");
    return at == std::string::npos ? r.out : r.out.substr(at, r.out.find('\n', at) - at);
  };
  EXPECT_EQ(status_line(R"({"interfaces": [{"name": "m", "outside": "air", "inside": "gold"}],
                           "rays": {"sides": "entering"}, "outputs": ["reflected", "status"]})"),
            "status:     0 refracted, 40 reflected by a conductor (no transmitted ray), 0 invalid "
            "input");
  std::vector<std::int32_t> idx(40);
  for (std::size_t k = 0; k < idx.size(); ++k) idx[k] = std::int32_t(k % 2);
  write_npy(work_ / "IDX.npy", {idx.size()}, idx);
  const std::string mixed = status_line(
      R"({"interfaces": [{"name": "m", "outside": "air", "inside": "gold"},
                         {"name": "w", "outside": "air", "inside": "water"}],
          "outputs": ["reflected", "status"]})",
      {"--interface", (work_ / "IDX.npy").string()});
  EXPECT_TRUE(contains(mixed,
                       " no transmitted ray (total internal reflection or reflected by a "
                       "conductor), "))
      << mixed;
  EXPECT_TRUE(contains(status_line(R"({"interfaces": [{"name": "w", "outside": "air",
                                       "inside": "water"}], "outputs": ["transmitted", "status"]})"),
                       " total internal reflection, "));
}

TEST_F(CliSceneTrace, HelpNamesTheSceneFlags) {
  const CliResult r = run({"trace", "--help"});
  EXPECT_EQ(r.exit_code, 0) << describe(r);
  for (const char* s : {"--scene", "--material1", "--material2", "--wavelength", "--interface",
                        "--fresnel", "--outputs", "status 2", "N-BK7", "cos_theta_t"})
    EXPECT_TRUE(contains(r.out, s)) << s << " missing in:\n" << r.out;
}

// ---- Errors: exit 2, the flag or file named, nothing written ----

struct BadScene {
  std::string name;
  /// Prepares files in `dir` (which holds good 4-ray float32 I.npy, N.npy, W.npy (450-650 nm) and
  /// IDX.npy (0, 1, 0, 1)) and returns the arguments after "trace", without --out.
  std::function<std::vector<std::string>(const fs::path& dir)> make;
  std::vector<std::string> message;  ///< Each must occur in stderr.
};

void PrintTo(const BadScene& bad, std::ostream* os) {
  *os << bad.name;
}

std::vector<std::string> rays(const fs::path& dir) {
  return {"--incident", (dir / "I.npy").string(), "--normal", (dir / "N.npy").string()};
}

std::vector<std::string> plus(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

std::vector<std::string> scene_args(const fs::path& dir, const std::string& file) {
  return plus(rays(dir), {"--scene", sample_path(file).string()});
}

std::vector<std::string> materials(const fs::path& dir, const std::string& m1,
                                   const std::string& m2) {
  return plus(rays(dir), {"--material1", m1, "--material2", m2});
}

std::vector<BadScene> bad_scenes() {
  std::vector<BadScene> v;
  auto add = [&](std::string name, std::function<std::vector<std::string>(const fs::path&)> make,
                 std::vector<std::string> message) {
    v.push_back({std::move(name), std::move(make), std::move(message)});
  };
  // The scene file.
  add("SceneFileMissing",
      [](auto& d) {
        return plus(rays(d), {"--scene", (d / "none.json").string()});
      },
      {"--scene", "none.json"});
  for (const char* bad :
       {"bad_duplicate_key", "bad_invalid_json", "bad_missing_field", "bad_negative_index",
        "bad_nonfinite_index", "bad_schlick_polarised", "bad_unknown_key", "bad_unknown_material",
        "bad_unknown_output", "bad_wavelength_outside_validity", "bad_wrong_type",
        "bad_coating_layer_outside_table"}) {
    add(std::string("Scene_") + bad,
        [bad](auto& d) { return scene_args(d, std::string(bad) + ".json"); },
        {"--scene", std::string(bad) + ".json"});
  }
  add("SceneWithEta1",
      [](auto& d) {
        return plus(scene_args(d, "glass_sphere.json"), {"--eta1", "1"});
      },
      {"--eta1", "--scene"});
  add("SceneWithMaterial2",
      [](auto& d) {
        return plus(scene_args(d, "glass_sphere.json"), {"--material2", "air"});
      },
      {"--material2", "--scene"});
  // The media.
  add("Material1WithEta1",
      [](auto& d) {
        return plus(materials(d, "air", "water"), {"--eta1", "1"});
      },
      {"--material1", "--eta1"});
  add("UnknownMaterial", [](auto& d) { return materials(d, "N-BK8", "air"); },
      {"--material1", "N-BK8", "N-BK7", "fused-silica"});
  add("MaterialNotANumber", [](auto& d) { return materials(d, "air", "1.5x"); },
      {"--material2", "1.5x"});
  add("MaterialNegative", [](auto& d) { return materials(d, "-1.5", "air"); }, {"--material1"});
  add("MaterialZero", [](auto& d) { return materials(d, "air", "0"); }, {"--material2"});
  add("MaterialNaN", [](auto& d) { return materials(d, "nan", "air"); }, {"--material1"});
  add("MaterialInf", [](auto& d) { return materials(d, "air", "1e999"); }, {"--material2"});
  add("Material2Missing",
      [](auto& d) {
        return plus(rays(d), {"--material1", "air"});
      },
      {"--material2"});
  add("NoMediumWithOutputs",
      [](auto& d) {
        return plus(rays(d), {"--outputs", "transmitted"});
      },
      {"--material1", "--eta1"});
  add("EtaNaNWithOutputs",
      [](auto& d) {
        return plus(rays(d), {"--eta1", "nan", "--eta2", "1", "--outputs", "eta"});
      },
      {"--eta1"});
  // --outputs and --fresnel.
  add("UnknownOutput",
      [](auto& d) {
        return plus(materials(d, "air", "water"), {"--outputs", "transmitted,bogus"});
      },
      {"--outputs", "bogus", "cos_theta_t"});
  add("DuplicateOutput",
      [](auto& d) {
        return plus(materials(d, "air", "water"), {"--outputs", "eta,eta"});
      },
      {"--outputs", "twice"});
  add("EmptyOutputEntry",
      [](auto& d) {
        return plus(materials(d, "air", "water"), {"--outputs", "eta,"});
      },
      {"--outputs", "empty"});
  add("SchlickWithPolarisedOutput",
      [](auto& d) {
        return plus(materials(d, "air", "water"),
                    {"--fresnel", "schlick", "--outputs", "reflectance_s"});
      },
      {"reflectance_s", "schlick"});
  add("SchlickSceneWithPolarisedOutput",
      [](auto& d) {
        return plus(scene_args(d, "pond_schlick.json"), {"--outputs", "reflectance_p"});
      },
      {"--outputs", "reflectance_p", "pond_schlick.json"});
  add("UnknownFresnel",
      [](auto& d) {
        return plus(materials(d, "air", "water"), {"--fresnel", "fast"});
      },
      {"--fresnel", "fast", "schlick"});
  // --wavelength.
  add("WavelengthRequired",
      [](auto& d) {
        return plus(scene_args(d, "aquarium.json"), {"--interface", (d / "IDX.npy").string()});
      },
      {"--wavelength", "required"});
  add("WavelengthForASceneWithout",
      [](auto& d) {
        return plus(scene_args(d, "glass_sphere.json"), {"--wavelength", (d / "W.npy").string()});
      },
      {"--wavelength", "W.npy", "no wavelength"});
  add("WavelengthCountMismatch",
      [](auto& d) {
        write_npy(d / "W5.npy", {5}, std::vector<float>(5, 500.f));
        return plus(scene_args(d, "aquarium.json"), {"--wavelength", (d / "W5.npy").string(),
                                                     "--interface", (d / "IDX.npy").string()});
      },
      {"--wavelength", "W5.npy", "5", "4 rays"});
  add("WavelengthIntegerDtype",
      [](auto& d) {
        write_npy(d / "Wi.npy", {4}, std::vector<std::int32_t>(4, 500));
        return plus(materials(d, "air", "water"), {"--wavelength", (d / "Wi.npy").string()});
      },
      {"--wavelength", "Wi.npy", "int32"});
  add("WavelengthTwoDimensional",
      [](auto& d) {
        write_npy(d / "W2.npy", {4, 1}, std::vector<float>(4, 500.f));
        return plus(materials(d, "air", "water"), {"--wavelength", (d / "W2.npy").string()});
      },
      {"--wavelength", "W2.npy"});
  add("WavelengthFileMissing",
      [](auto& d) {
        return plus(materials(d, "air", "water"), {"--wavelength", (d / "absent.npy").string()});
      },
      {"--wavelength", "absent.npy"});
  add("WavelengthOutsideAMaterialsValidity",
      [](auto& d) {
        write_npy(d / "Wuv.npy", {4}, std::vector<float>{100, 150, 500, 600});
        return plus(materials(d, "air", "water"), {"--wavelength", (d / "Wuv.npy").string()});
      },
      {"--wavelength", "Wuv.npy", "100"});
  add("WavelengthNotPositive",
      [](auto& d) {
        write_npy(d / "Wneg.npy", {4}, std::vector<float>{-5, 500, 500, 500});
        return plus(materials(d, "1", "1.5"), {"--wavelength", (d / "Wneg.npy").string()});
      },
      {"--wavelength", "Wneg.npy"});
  // --interface.
  add("InterfaceRequired",
      [](auto& d) {
        return plus(scene_args(d, "aquarium.json"), {"--wavelength", (d / "W.npy").string()});
      },
      {"--interface", "required", "2 interfaces"});
  add("InterfaceForOneInterface",
      [](auto& d) {
        return plus(scene_args(d, "glass_sphere.json"), {"--interface", (d / "IDX.npy").string()});
      },
      {"--interface", "IDX.npy", "one interface"});
  add("InterfaceWithoutScene",
      [](auto& d) {
        return plus(materials(d, "air", "water"), {"--interface", (d / "IDX.npy").string()});
      },
      {"--interface", "one interface"});
  add("InterfaceCountMismatch",
      [](auto& d) {
        write_npy(d / "IDX3.npy", {3}, std::vector<std::int32_t>{0, 1, 0});
        return plus(scene_args(d, "aquarium.json"), {"--wavelength", (d / "W.npy").string(),
                                                     "--interface", (d / "IDX3.npy").string()});
      },
      {"--interface", "IDX3.npy", "3", "4 rays"});
  add("InterfaceFloatDtype",
      [](auto& d) {
        write_npy(d / "IDXf.npy", {4}, std::vector<float>{0, 1, 0, 1});
        return plus(scene_args(d, "aquarium.json"), {"--wavelength", (d / "W.npy").string(),
                                                     "--interface", (d / "IDXf.npy").string()});
      },
      {"--interface", "IDXf.npy", "float"});
  add("InterfaceFileMissing",
      [](auto& d) {
        return plus(scene_args(d, "aquarium.json"), {"--wavelength", (d / "W.npy").string(),
                                                     "--interface", (d / "gone.npy").string()});
      },
      {"--interface", "gone.npy"});
  // The rays.
  add("RayFromTheWrongSide",
      [](auto& d) {
        // Ray 2 leaves (I·N > 0) but the scene's rays only enter.
        write_npy(d / "I.npy", {4, 3},
                  std::vector<float>{0, 0, -1, 0.6f, 0, -0.8f, 0.6f, 0, 0.8f, 0, 0, -1});
        return scene_args(d, "air_water_entering.json");
      },
      {"--incident", "ray 2", "entering only"});
  add("RaysMismatchInAScene",
      [](auto& d) {
        write_npy(d / "N.npy", {5, 3}, std::vector<float>(15, 0.f));
        return scene_args(d, "glass_sphere.json");
      },
      {"--normal", "--incident", "5", "4"});
  add("NoOutWithScene", [](auto& d) { return scene_args(d, "glass_sphere.json"); }, {"--out"});
  return v;
}

class CliSceneRejects : public CliSceneFixture, public ::testing::WithParamInterface<BadScene> {};

TEST_P(CliSceneRejects, WithExit2AndNoOutput) {
  const BadScene& bad = GetParam();
  // Four entering rays, two wavelengths per interface.
  write_npy(work_ / "I.npy", {4, 3},
            std::vector<float>{0, 0, -1, 0.6f, 0, -0.8f, 0.8f, 0, -0.6f, 0, 0.6f, -0.8f});
  write_npy(work_ / "N.npy", {4, 3}, std::vector<float>{0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1});
  write_npy(work_ / "W.npy", {4}, std::vector<float>{450, 500, 600, 650});
  write_npy(work_ / "IDX.npy", {4}, std::vector<std::int32_t>{0, 1, 0, 1});
  std::vector<std::string> args = bad.make(work_);
  args.insert(args.begin(), "trace");
  const fs::path out = work_ / "out";
  const bool add_out = bad.name != "NoOutWithScene";
  if (add_out) args.insert(args.end(), {"--out", out.string()});
  const CliResult r = run(args);
  EXPECT_EQ(r.exit_code, 2) << describe(r);
  for (const std::string& s : bad.message)
    EXPECT_TRUE(contains(r.err, s)) << "'" << s << "' missing in: " << r.err;
  EXPECT_FALSE(fs::exists(out)) << "output directory created";
  EXPECT_EQ(r.out, "");
  if (add_out) {
    // The same failure with an existing, empty output directory leaves it empty.
    fs::create_directories(out);
    const CliResult again = run(args);
    EXPECT_EQ(again.exit_code, 2) << describe(again);
    EXPECT_TRUE(fs::is_empty(out)) << "files left in an existing output directory";
  }
}

// The first build of each kernel prints nothing on stderr under --quiet: PoCL passes the
// compiler's diagnostics there (a kernel with warnings printed "239 warnings generated." on every
// cold build). A PoCL cache of the test's own starts empty, so every program is compiled here: a
// plain float trace, and a scene with every effect (a conductor, a coating, absorption,
// dispersion, polarisation) and every output in float and double. (DeviceHeader.BuildsWithout-
// Warnings reads the build logs of every tier; this checks the channel the user sees.)
TEST_F(CliSceneFixture, ColdKernelBuildsPrintNothingUnderQuiet) {
  const EnvChanges cold = {{"POCL_CACHE_DIR", (work_ / "pocl-cache").string()}};
  fs::create_directories(work_ / "pocl-cache");
  const CliResult plain =
      run({"trace", "--generate", "100", "--eta1", "1", "--eta2", "1.5", "--quiet"}, cold);
  ASSERT_EQ(plain.exit_code, 0) << describe(plain);
  EXPECT_EQ(plain.err, "");
  std::string every;
  for (const auto& row : refract::output_table) {
    if (!every.empty()) every += ',';
    every += '"' + std::string(row.name) + '"';
  }
  std::ofstream(work_ / "scene.json") << R"({
    "materials": {"MgF2": 1.38, "dyed-water": {"index": "water", "absorption": {"kappa": 2e-6}}},
    "interfaces": [
      {"name": "mirror", "outside": "air", "inside": "gold"},
      {"name": "lens", "outside": "air", "inside": "N-BK7",
       "coating": [{"material": "MgF2", "thickness_nm": 99.64}]},
      {"name": "pane", "outside": "dyed-water", "inside": "N-BK7"}],
    "rays": {"wavelength_nm": [450, 650]},
    "dispersion": "formula",
    "outputs": [)" << every << "]}";
  write_npy(work_ / "I.npy", {3, 3}, std::vector<float>{0, 0, -1, 0.6f, 0, -0.8f, 0.8f, 0, -0.6f});
  write_npy(work_ / "N.npy", {1, 3}, std::vector<float>{0, 0, 1});
  write_npy(work_ / "W.npy", {3}, std::vector<float>{450, 550, 650});
  write_npy(work_ / "IDX.npy", {3}, std::vector<std::int32_t>{0, 1, 2});
  write_npy(work_ / "S.npy", {3, 4}, std::vector<float>{1, 1, 0, 0, 1, 0, 1, 0, 1, 0, 0, 1});
  write_npy(work_ / "D.npy", {3}, std::vector<float>{1, 2, 3});
  for (const char* precision : {"float", "double"}) {
    const CliResult r = run({"trace",
                             "--scene",
                             (work_ / "scene.json").string(),
                             "--incident",
                             (work_ / "I.npy").string(),
                             "--normal",
                             (work_ / "N.npy").string(),
                             "--wavelength",
                             (work_ / "W.npy").string(),
                             "--interface",
                             (work_ / "IDX.npy").string(),
                             "--stokes",
                             (work_ / "S.npy").string(),
                             "--path-length",
                             (work_ / "D.npy").string(),
                             "--precision",
                             precision,
                             "--quiet",
                             "--out",
                             (work_ / precision).string()},
                            cold);
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    EXPECT_EQ(r.err, "") << precision;
  }
}

INSTANTIATE_TEST_SUITE_P(CliScene, CliSceneRejects, ::testing::ValuesIn(bad_scenes()),
                         [](const ::testing::TestParamInfo<BadScene>& p) { return p.param.name; });

}  // namespace
