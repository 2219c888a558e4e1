// The effects of an interface beyond two dielectric indices: conductors (metals, the
// exact complex-index Fresnel equations, no transmitted ray) and Beer-Lambert absorption. Closed
// forms and published values, the status and direction conventions of a metal interface, the
// catalogue's tables interpolated on the device, and specialised kernels bit for bit equal to the
// everything-on kernel of the same scene.
//
// Conventions as everywhere: I points towards the surface; N is unit and points into an
// interface's `outside` (the dielectric light meets a conductor from).
#include <gtest/gtest.h>

#include <array>
#include <bit>
#include <cmath>
#include <complex>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "refract/effects.hpp"
#include "refract/kernel_source.hpp"
#include "refract/materials.hpp"
#include "refract/scene.hpp"
#include "refract/scene_tracer.hpp"
#include "support.hpp"

namespace refract::test {
namespace {

namespace mat = refract::materials;
using LD = long double;
using Sides = scene::Scene::Sides;

std::string scientific(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3e", v);
  return text;
}

Engine& engine() {
  static Engine e;
  return e;
}

/// Rays in the x-z plane at the given angles of incidence (degrees) onto z = 0, entering
/// (from +z) or leaving (from -z), with one wavelength, interface index and path length each.
struct Fan {
  std::vector<double> incident, normal, wavelength, path;
  std::vector<std::int32_t> interface_index;
  std::size_t size() const { return incident.size() / 3; }
  void add(double degrees, bool leaving, double nm = 0, std::int32_t interface = 0,
           double path_mm = 0) {
    const double th = degrees * std::numbers::pi / 180;
    incident.insert(incident.end(), {std::sin(th), 0.0, leaving ? std::cos(th) : -std::cos(th)});
    normal.insert(normal.end(), {0.0, 0.0, 1.0});
    wavelength.push_back(nm);
    interface_index.push_back(interface);
    path.push_back(path_mm);
  }
};

template <class Real>
struct Traced {
  std::vector<Real> transmitted, reflected, reflectance, rs, rp, eta, cos_t, transmittance,
      transmittance_s, transmittance_p;
  std::vector<std::uint8_t> status;
};

/// Traces the fan through the tracer's scene, with exactly the inputs and outputs it uses; the
/// outputs are poisoned first and every element is checked to have been written.
template <class Real>
Traced<Real> trace(SceneTracer& tracer, const Fan& f) {
  const std::size_t n = f.size();
  auto real = [](const std::vector<double>& v) { return std::vector<Real>(v.begin(), v.end()); };
  const std::vector<Real> i = real(f.incident), nn = real(f.normal), w = real(f.wavelength),
                          p = real(f.path);
  SceneRays<Real> rays{i, nn, {}, {}, {}};
  if (tracer.needs_wavelength()) rays.wavelength_nm = w;
  if (tracer.needs_interface_index()) rays.interface_index = f.interface_index;
  if (tracer.needs_path_length()) rays.path_length_mm = p;
  Traced<Real> t;
  const Outputs o = tracer.outputs();
  const Real poison = poison_value<Real>();
  auto sized = [&](bool on, std::vector<Real>& v, std::size_t per_ray) {
    if (on) v.assign(per_ray * n, poison);
    return std::span<Real>(v);
  };
  SceneResults<Real> out;
  out.transmitted = sized(o.transmitted, t.transmitted, 3);
  out.reflected = sized(o.reflected, t.reflected, 3);
  out.reflectance = sized(o.reflectance, t.reflectance, 1);
  out.reflectance_s = sized(o.reflectance_s, t.rs, 1);
  out.reflectance_p = sized(o.reflectance_p, t.rp, 1);
  out.eta = sized(o.eta, t.eta, 1);
  out.cos_theta_t = sized(o.cos_theta_t, t.cos_t, 1);
  out.transmittance = sized(o.transmittance, t.transmittance, 1);
  out.transmittance_s = sized(o.transmittance_s, t.transmittance_s, 1);
  out.transmittance_p = sized(o.transmittance_p, t.transmittance_p, 1);
  if (o.status) t.status.assign(n, kPoisonStatus);
  out.status = t.status;
  tracer.trace(rays, out);
  for (const auto* v : {&t.transmitted, &t.reflected, &t.reflectance, &t.rs, &t.rp, &t.eta,
                        &t.cos_t, &t.transmittance, &t.transmittance_s, &t.transmittance_p})
    for (std::size_t k = 0; k < v->size(); ++k)
      EXPECT_FALSE(is_poison((*v)[k])) << "element " << k << " never written";
  for (std::size_t k = 0; k < t.status.size(); ++k) EXPECT_LE(t.status[k], 2) << "ray " << k;
  return t;
}

/// |r_s|^2 and |r_p|^2 of a conductor n + ik under a dielectric eta_i, from the complex Snell
/// law (pbrt-v4's FrComplex), in long double: an independent form of what the kernel computes.
std::pair<LD, LD> complex_fresnel(LD cos_i, LD eta_i, LD n, LD k) {
  using C = std::complex<LD>;
  const C eta = C(n, k) / eta_i;
  const LD sin2_i = 1 - cos_i * cos_i;
  const C sin2_t = sin2_i / (eta * eta);
  const C cos_t = std::sqrt(C(1) - sin2_t);
  const C r_parl = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
  const C r_perp = (C(cos_i) - eta * cos_t) / (C(cos_i) + eta * cos_t);
  return {std::norm(r_perp), std::norm(r_parl)};
}

scene::Scene metal_scene(double outside_n, double n, double k, Sides sides = Sides::both,
                         scene::TirPolicy tir = scene::TirPolicy::zero) {
  return scene::Builder("metal n=" + std::to_string(n) + " k=" + std::to_string(k))
      .material("dielectric", outside_n)
      .material("metal", mat::conductor("metal", {mat::d_line_nm}, {n}, {k}, "test constant"))
      .interface("surface", "dielectric", "metal")
      .sides(sides)
      .tir(tir)
      .output("transmitted")
      .output("reflected")
      .output("status")
      .output("reflectance")
      .output("reflectance_s")
      .output("reflectance_p")
      .output("eta")
      .output("cos_theta_t")
      .build();
}

// ---- Conductors: closed forms ----

struct Tier {
  Precision precision;
  double normal_error, angle_error;  // the largest |R_kernel - R_exact| the tier achieves
};

class ConductorTiers : public ::testing::TestWithParam<Tier> {};

TEST_P(ConductorTiers, NormalIncidenceIsTheClosedForm) {
  const Tier tier = GetParam();
  if (needs_fp64(tier.precision) && !engine().device().fp64) GTEST_SKIP() << "no fp64";
  TraceOptions options;
  options.precision = tier.precision;
  double worst = 0;
  // Gold, silver, aluminium at 550 nm-ish values, a weak absorber and a strong one, in air and
  // under glass: R = ((n - n0)^2 + k^2)/((n + n0)^2 + k^2).
  for (double n0 : {1.0, 1.5})
    for (auto [n, k] : {std::pair{0.43, 2.455}, std::pair{0.06, 3.586}, std::pair{0.96, 6.69},
                        std::pair{2.5, 0.01}, std::pair{1.5, 0.0}, std::pair{0.2, 20.0}}) {
      SceneTracer tracer(engine(), metal_scene(n0, n, k), options);
      Fan f;
      f.add(0, false);
      if (tier.precision == Precision::float64) {
        const Traced<double> t = trace<double>(tracer, f);
        worst = std::max(worst, std::abs(t.reflectance[0] - ((n - n0) * (n - n0) + k * k) /
                                                                ((n + n0) * (n + n0) + k * k)));
        EXPECT_EQ(t.rs[0], t.rp[0]);
      } else {
        const Traced<float> t = trace<float>(tracer, f);
        // The float tiers see n, k and n0 rounded to float: the closed form of those values.
        const double nf = float(n), kf = float(k), n0f = float(n0);
        worst =
            std::max(worst, std::abs(t.reflectance[0] - ((nf - n0f) * (nf - n0f) + kf * kf) /
                                                            ((nf + n0f) * (nf + n0f) + kf * kf)));
        EXPECT_EQ(t.rs[0], t.rp[0]);
      }
    }
  EXPECT_LE(worst, tier.normal_error);
  RecordProperty("max_error", scientific(worst));
}

TEST_P(ConductorTiers, EveryAngleMatchesTheComplexSnellLaw) {
  const Tier tier = GetParam();
  if (needs_fp64(tier.precision) && !engine().device().fp64) GTEST_SKIP() << "no fp64";
  TraceOptions options;
  options.precision = tier.precision;
  double worst = 0;
  for (auto [n, k] : {std::pair{0.43, 2.455}, std::pair{0.06, 3.586}, std::pair{0.96, 6.69},
                      std::pair{2.5, 0.01}, std::pair{1.5, 1e-4}, std::pair{0.2, 20.0}}) {
    SceneTracer tracer(engine(), metal_scene(1.0, n, k), options);
    Fan f;
    for (int d = 0; d <= 900; ++d) f.add(d * 0.1, false);
    f.add(89.999, false);
    auto check = [&](const auto& t) {
      for (std::size_t r = 0; r < f.size(); ++r) {
        const LD cos_i =
            -static_cast<LD>(static_cast<decltype(t.rs[0] + 0)>(f.incident[3 * r + 2]));
        const auto [rs, rp] = complex_fresnel(cos_i, 1, static_cast<decltype(t.rs[0] + 0)>(n),
                                              static_cast<decltype(t.rs[0] + 0)>(k));
        worst = std::max({worst, double(std::abs(t.rs[r] - rs)), double(std::abs(t.rp[r] - rp))});
        EXPECT_NEAR(t.reflectance[r], 0.5 * (t.rs[r] + t.rp[r]), 1e-7) << r;
        EXPECT_LE(t.rp[r], t.rs[r] * (1 + 1e-6)) << "R_p <= R_s for a conductor, ray " << r;
      }
    };
    if (tier.precision == Precision::float64)
      check(trace<double>(tracer, f));
    else
      check(trace<float>(tracer, f));
  }
  EXPECT_LE(worst, tier.angle_error);
  RecordProperty("max_error", scientific(worst));
}

INSTANTIATE_TEST_SUITE_P(Conductor, ConductorTiers,
                         // Measured: float and float-correct 7.1e-8 and 3.2e-7, mixed 3.2e-8
                         // and 4.5e-8 (its float output), double 1.1e-16 and 5.9e-16.
                         ::testing::Values(Tier{Precision::float32, 1e-7, 4e-7},
                                           Tier{Precision::float_correct, 1e-7, 4e-7},
                                           Tier{Precision::mixed, 4e-8, 6e-8},
                                           Tier{Precision::float64, 2e-16, 8e-16}),
                         [](const ::testing::TestParamInfo<Tier>& p) {
                           std::string s(to_string(p.param.precision));
                           for (char& c : s)
                             if (c == '-') c = '_';
                           return s;
                         });

TEST(Conductor, NoTransmittedRayAndRaysFromInsideAreInvalid) {
  for (auto tir : {scene::TirPolicy::zero, scene::TirPolicy::reflect}) {
    SceneTracer tracer(engine(), metal_scene(1.33, 0.43, 2.455, Sides::both, tir));
    Fan f;
    for (double d : {0.0, 30.0, 60.0, 89.0}) f.add(d, false);
    for (double d : {0.0, 45.0}) f.add(d, true);
    const Traced<float> t = trace<float>(tracer, f);
    for (std::size_t r = 0; r < 4; ++r) {
      EXPECT_EQ(t.status[r], 1) << "no transmitted ray: status 1";
      // R mirrors I in the surface: (x, y, -z).
      EXPECT_EQ(t.reflected[3 * r], float(f.incident[3 * r]));
      EXPECT_EQ(t.reflected[3 * r + 1], 0.0f);
      EXPECT_NEAR(t.reflected[3 * r + 2], -float(f.incident[3 * r + 2]), 1e-7);
      for (int c = 0; c < 3; ++c)
        EXPECT_EQ(t.transmitted[3 * r + c],
                  tir == scene::TirPolicy::reflect ? t.reflected[3 * r + c] : 0.0f)
            << "T as the TIR policy says";
      EXPECT_EQ(t.cos_t[r], 0.0f);
      EXPECT_EQ(t.eta[r], 1.33f / 0.43f);
      EXPECT_GT(t.reflectance[r], 0.3f);
      EXPECT_LT(t.reflectance[r], 1.0f);
    }
    for (std::size_t r = 4; r < 6; ++r) {
      EXPECT_EQ(t.status[r], 2) << "light does not arrive from inside a metal";
      for (int c = 0; c < 3; ++c) {
        EXPECT_EQ(t.transmitted[3 * r + c], 0.0f);
        EXPECT_EQ(t.reflected[3 * r + c], 0.0f);
      }
      EXPECT_EQ(t.reflectance[r], 0.0f);
      EXPECT_EQ(t.rs[r], 0.0f);
      EXPECT_EQ(t.eta[r], 0.0f);
    }
  }
}

TEST(Conductor, GrazingIncidenceReflectsEverythingAndNormalIsUnpolarised) {
  SceneTracer tracer(engine(), metal_scene(1.0, 0.2, 3.0));
  Fan f;
  f.add(90, false);
  const Traced<float> t = trace<float>(tracer, f);
  EXPECT_EQ(t.rs[0], 1.0f);
  EXPECT_EQ(t.rp[0], 1.0f);
}

// ---- The catalogue's metals ----

TEST(ConductorCatalogue, PublishedRowsAreReproducedExactly) {
  // Johnson & Christy 1972, Table I, and Rakic 1995: rows of the published tables.
  struct Row {
    const char* metal;
    double nm, n, k;
  };
  for (const Row& r : {Row{"gold", 616.8, 0.21, 3.272}, Row{"gold", 495.9, 1.04, 1.833},
                       Row{"silver", 548.6, 0.06, 3.586}, Row{"copper", 659.5, 0.22, 3.747},
                       Row{"aluminium", 563.57, 1.0728, 6.7839}}) {
    const mat::Material& m = mat::from_catalogue(r.metal);
    std::size_t j = 0;
    while (j + 1 < m.nk_nm.size() && std::abs(m.nk_nm[j] - r.nm) > 1e-9) ++j;
    ASSERT_NEAR(m.nk_nm[j], r.nm, 1e-9) << r.metal << ": a published row";
    EXPECT_EQ(m.nk_n[j], r.n) << r.metal << " " << r.nm;
    EXPECT_EQ(m.nk_k[j], r.k) << r.metal << " " << r.nm;
    // At a row the interpolation is the row itself.
    const mat::ComplexIndex c = m.complex_index(m.nk_nm[j]);
    EXPECT_EQ(c.n, r.n);
    EXPECT_EQ(c.k, r.k);
  }
  // The d-line values docs/scenes.md quotes.
  struct DLine {
    const char* metal;
    double n, k;
  };
  for (const DLine& d : {DLine{"gold", 0.2774, 2.9274}, DLine{"silver", 0.0516, 3.9043},
                         DLine{"copper", 0.6371, 2.7828}, DLine{"aluminium", 1.1976, 7.0484}}) {
    const mat::ComplexIndex c = mat::from_catalogue(d.metal).complex_index(mat::d_line_nm);
    EXPECT_NEAR(c.n, d.n, 5e-5) << d.metal;
    EXPECT_NEAR(c.k, d.k, 5e-5) << d.metal;
  }
  for (const char* m : {"gold", "silver", "copper", "aluminium"}) {
    const mat::Material& metal = mat::from_catalogue(m);
    EXPECT_TRUE(metal.is_conductor());
    EXPECT_LE(metal.min_nm, 380) << m << ": the table covers the visible range";
    EXPECT_GE(metal.max_nm, 780) << m;
    EXPECT_NE(metal.source.find("doi:10."), std::string::npos) << m << " cites its source";
  }
  // Between rows: linear interpolation (gold, halfway between 548.6 and 582.1 nm).
  const mat::ComplexIndex mid = mat::from_catalogue("gold").complex_index(565.35);
  EXPECT_NEAR(mid.n, 0.5 * (0.43 + 0.29), 1e-12);
  EXPECT_NEAR(mid.k, 0.5 * (2.455 + 2.863), 1e-12);
}

TEST(ConductorCatalogue, DeviceInterpolatesTheTablesPerRay) {
  // Gold and aluminium behind air, rays across 400-700 nm: the device's n, k are the host's
  // interpolation, so its reflectance is the closed form of those (double tier).
  if (!engine().device().fp64) GTEST_SKIP() << "no fp64";
  const scene::Scene s = scene::Builder("catalogue metals")
                             .interface("gold", "air", "gold")
                             .interface("aluminium", "vacuum", "aluminium")
                             .sides(Sides::entering)
                             .wavelength_nm(400, 700)
                             .output("reflectance")
                             .output("eta")
                             .build();
  const effects::Explained x = effects::analyse(s);
  EXPECT_TRUE(x.effects.conductor);
  EXPECT_TRUE(x.effects.effect_wavelength);
  EXPECT_EQ(x.effects.dispersion, Dispersion::formula) << "air varies over 400-700 nm";
  TraceOptions options;
  options.precision = Precision::float64;
  SceneTracer tracer(engine(), s, options);
  Fan f;
  for (int j = 0; j <= 300; ++j) f.add(0, false, 400 + j, j % 2);
  const Traced<double> t = trace<double>(tracer, f);
  double worst = 0;
  for (std::size_t r = 0; r < f.size(); ++r) {
    const mat::Material& m = s.material(r % 2 ? "aluminium" : "gold");
    const double n0 = s.material(r % 2 ? "vacuum" : "air").index(f.wavelength[r]);
    const mat::ComplexIndex c = m.complex_index(f.wavelength[r]);
    const double R = ((c.n - n0) * (c.n - n0) + c.k * c.k) / ((c.n + n0) * (c.n + n0) + c.k * c.k);
    worst = std::max(worst, std::abs(t.reflectance[r] - R));
    EXPECT_NEAR(t.eta[r], n0 / c.n, 1e-14 * n0 / c.n) << r;
  }
  EXPECT_LE(worst, 2e-15);
  // Normal-incidence reflectance of gold at the J&C row 616.8 nm (n = 0.21, k = 3.272) in air:
  // ((0.21 - 1)^2 + 3.272^2)/((1.21)^2 + 3.272^2) = 0.93098 in vacuum, 0.93096 in air.
  Fan g;
  g.add(0, false, 616.8, 0);
  const double n_air = mat::from_catalogue("air").index(616.8);
  const double R_gold = ((0.21 - n_air) * (0.21 - n_air) + 3.272 * 3.272) /
                        ((0.21 + n_air) * (0.21 + n_air) + 3.272 * 3.272);
  EXPECT_NEAR(trace<double>(tracer, g).reflectance[0], R_gold, 2e-15);
  EXPECT_NEAR(R_gold, 0.93096, 1e-5);
}

TEST(ConductorCatalogue, WavelengthsOutsideTheScenesRangeAreInvalid) {
  const scene::Scene s = scene::Builder("gold only")
                             .interface("gold", "vacuum", "gold")
                             .wavelength_nm(450, 650)
                             .output("reflectance")
                             .output("status")
                             .build();
  SceneTracer tracer(engine(), s);
  EXPECT_TRUE(tracer.needs_wavelength()) << "gold's n, k vary: the kernel reads the wavelength";
  Fan f;
  f.add(10, false, 449);
  f.add(10, false, 651);
  f.add(10, false, std::nan(""));
  f.add(10, false, 550);
  const Traced<float> t = trace<float>(tracer, f);
  for (int r = 0; r < 3; ++r) {
    EXPECT_EQ(t.status[r], 2) << r;
    EXPECT_EQ(t.reflectance[r], 0.0f) << r;
  }
  EXPECT_EQ(t.status[3], 1);
}

// ---- Scenes: parsing, errors, explain ----

/// The parser's message for a scene text ("bad.json"), or "no error".
std::string error(const std::string& text) {
  try {
    (void)scene::parse_text(text, "bad.json");
  } catch (const scene::SceneError& e) {
    return std::string(e.what());
  }
  return std::string("no error");
}

TEST(ConductorScene, ParsedFormsAndErrors) {
  const scene::Scene s = scene::parse_text(
      R"({"materials": {"m": {"conductor": {"nm": [400, 500, 600], "n": [1, 2, 3],
                                            "k": [4, 5, 6]}}},
          "interfaces": [{"name": "a", "outside": "air", "inside": "m"}],
          "rays": {"wavelength_nm": [450, 550]}, "outputs": ["reflectance"]})",
      "table.json");
  const mat::ComplexIndex c = s.material("m").complex_index(450);
  EXPECT_DOUBLE_EQ(c.n, 1.5);
  EXPECT_DOUBLE_EQ(c.k, 4.5);
  EXPECT_EQ(error(R"({"interfaces": [{"name": "a", "outside": "gold", "inside": "air"}],
                     "outputs": ["status"]})"),
            "bad.json: /interfaces/0/outside: material 'gold' is a conductor (interface 'a'): a "
            "conductor must be an interface's inside, with N pointing into the dielectric the "
            "light arrives from");
  EXPECT_NE(error(R"({"materials": {"m": {"conductor": {"n": 1, "k": -1}}},
                     "interfaces": [{"name": "a", "outside": "air", "inside": "m"}],
                     "outputs": ["status"]})")
                .find("/materials/m: material 'm': row 0: n = 1, k = -1"),
            std::string::npos);
  EXPECT_NE(
      error(R"({"materials": {"m": {"conductor": {"nm": [400, 390], "n": [1, 1], "k": [1, 1]}}},
                     "interfaces": [{"name": "a", "outside": "air", "inside": "m"}],
                     "outputs": ["status"]})")
          .find("increasing"),
      std::string::npos);
  EXPECT_NE(error(R"({"interfaces": [{"name": "a", "outside": "air", "inside": "gold"}],
                     "rays": {"wavelength_nm": [300, 500]}, "outputs": ["status"]})")
                .find("/rays/wavelength_nm: wavelengths 300-500 nm leave the validity of material "
                      "'gold'"),
            std::string::npos);
  EXPECT_NE(
      error(R"({"materials": {"m": {"conductor": {"n": 1, "k": 1}, "absorption": {"per_mm": 1}}},
                     "interfaces": [{"name": "a", "outside": "air", "inside": "m"}],
                     "outputs": ["status"]})")
          .find("/materials/m/absorption: a conductor has no transmitted ray"),
      std::string::npos);
}

TEST(ConductorScene, ExplainSaysWhy) {
  const effects::Explained on = effects::analyse(scene::parse_file(
      std::filesystem::path(REFRACT_TEST_DATA_DIR) / "scenes" / "silvered_prism.json"));
  EXPECT_TRUE(on.effects.conductor);
  EXPECT_TRUE(on.effects.effect_wavelength);
  EXPECT_NE(on.reason("conductor").find("interface 'back': silver inside"), std::string::npos);
  EXPECT_NE(on.reason("tir_handling").find("interface 'bezel' has a conductor inside"),
            std::string::npos);
  EXPECT_EQ(effects::value_of(on.effects, "conductor"), "on");
  const effects::Explained off = effects::analyse(
      scene::Builder("glass").interface("a", "air", "N-BK7").output("status").build());
  EXPECT_FALSE(off.effects.conductor);
  EXPECT_FALSE(off.effects.absorption);
  EXPECT_EQ(off.reason("conductor"), "every interface is between dielectrics");
  EXPECT_EQ(off.reason("absorption"), "transmittance is not listed in outputs");
}

TEST(ConductorScene, NoConductorNoCode) {
  // A scene without a metal builds without the effect files: not a byte of their text.
  SceneTracer plain(
      engine(), scene::Builder("glass").interface("a", "air", "N-BK7").output("status").build());
  const KernelConfig c = plain.config();
  EXPECT_FALSE(c.conductor);
  EXPECT_FALSE(c.absorption);
  const std::string source = batch_program_source(c);
  // (trace.cl names them too, inside #if REFRACT_READS_EFFECT_TABLE, which the preprocessor drops.)
  for (const char* piece : {"#line 1 \"effects.cl\"", "#line 1 \"effect_tables.cl\""})
    EXPECT_EQ(source.find(piece), std::string::npos) << piece;
  KernelConfig metal = c;
  metal.conductor = true;
  EXPECT_NE(batch_program_source(metal).find("#line 1 \"effects.cl\""), std::string::npos);
  EXPECT_NE(metal.key(), c.key());
}

TEST(EffectsTable, TheKernelReadsTheRecordTheHostWrites) {
  // The effect table's header and record are named once (REFRACT_EFFECT_HEADER_FIELDS and
  // REFRACT_EFFECT_RECORD_FIELDS of <refract/effects.h>): the program the kernel is built from
  // sees the sizes and offsets the host writes with.
  const std::string source = kernel_file("outputs.h") + kernel_file("effects.h") + R"(
#define REFRACT_PUT_HEADER(name, NAME) out[k++] = REFRACT_HEADER_##NAME;
#define REFRACT_PUT_RECORD(name, NAME) out[k++] = REFRACT_RECORD_##NAME;
__kernel void layout_of_the_effect_table(__global int* out) {
  int k = 0;
  out[k++] = REFRACT_EFFECT_HEADER;
  out[k++] = REFRACT_EFFECT_RECORD;
  REFRACT_EFFECT_HEADER_FIELDS(REFRACT_PUT_HEADER)
  REFRACT_EFFECT_RECORD_FIELDS(REFRACT_PUT_RECORD)
})";
  std::vector<int> host = {REFRACT_EFFECT_HEADER, REFRACT_EFFECT_RECORD};
#define REFRACT_PUT_HEADER(name, NAME) host.push_back(REFRACT_HEADER_##NAME);
#define REFRACT_PUT_RECORD(name, NAME) host.push_back(REFRACT_RECORD_##NAME);
  REFRACT_EFFECT_HEADER_FIELDS(REFRACT_PUT_HEADER)
  REFRACT_EFFECT_RECORD_FIELDS(REFRACT_PUT_RECORD)
#undef REFRACT_PUT_HEADER
#undef REFRACT_PUT_RECORD
  // Every value named, in order: the counts are the number of names.
  ASSERT_EQ(host.size(), std::size_t(2 + REFRACT_EFFECT_HEADER + REFRACT_EFFECT_RECORD));
  for (int i = 0; i < REFRACT_EFFECT_HEADER; ++i) EXPECT_EQ(host[2 + i], i);
  for (int i = 0; i < REFRACT_EFFECT_RECORD; ++i) EXPECT_EQ(host[2 + REFRACT_EFFECT_HEADER + i], i);

  const cl::Context& ctx = engine().context();
  cl::Program program(ctx, source);
  program.build("-cl-std=CL1.2");
  cl::Buffer out(ctx, CL_MEM_WRITE_ONLY, host.size() * sizeof(int));
  cl::Kernel k(program, "layout_of_the_effect_table");
  k.setArg(0, out);
  engine().queue().enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(1));
  std::vector<int> device(host.size());
  engine().queue().enqueueReadBuffer(out, CL_TRUE, 0, device.size() * sizeof(int), device.data());
  EXPECT_EQ(device, host);
}

// ---- Absorption ----

TEST(Absorption, BeerLambertInTheMediumTEnters) {
  for (Precision p : {Precision::float32, Precision::float64}) {
    if (needs_fp64(p) && !engine().device().fp64) continue;
    const scene::Scene s = scene::parse_file(std::filesystem::path(REFRACT_TEST_DATA_DIR) /
                                             "scenes" / "absorbing_glass.json");
    TraceOptions options;
    options.precision = p;
    SceneTracer tracer(engine(), s, options);
    EXPECT_TRUE(tracer.needs_path_length());
    EXPECT_TRUE(tracer.needs_wavelength()) << "kappa's alpha = 4 pi kappa/lambda varies";
    Fan f;
    const double lengths[] = {0, 0.5, 3, 20, 100};
    for (double d : lengths) f.add(20, false, 500, 0, d);  // into the tinted glass
    for (double d : lengths) f.add(20, true, 600, 0, d);   // back into the dyed water
    f.add(80, true, 600, 0, 5);                            // totally reflected inside the glass
    double worst = 0;
    auto check = [&](const auto& t) {
      for (std::size_t r = 0; r < f.size(); ++r) {
        const bool leaving = f.incident[3 * r + 2] > 0;
        const LD alpha = leaving ? 4 * std::numbers::pi_v<LD> * 2e-6L / (600e-6L) : 0.05L;
        const LD expected = t.status[r] == 0 ? std::exp(-alpha * f.path[r]) : 0;
        worst = std::max(
            worst, double(std::abs(t.transmittance[r] - expected) / std::max(expected, 1e-300L)));
        if (t.status[r] != 0) {
          EXPECT_EQ(t.transmittance[r], 0) << "no T, nothing transmitted";
        }
      }
      EXPECT_EQ(t.status.back(), 1);
      EXPECT_EQ(t.transmittance[0], 1) << "no path, no loss";
    };
    if (p == Precision::float64)
      check(trace<double>(tracer, f));
    else
      check(trace<float>(tracer, f));
    // Measured: 9.8e-8 (float), 4.9e-16 (double) relative.
    EXPECT_LE(worst, p == Precision::float64 ? 8e-16 : 1.5e-7) << to_string(p);
    RecordProperty(std::string("max_relative_error_") + std::string(to_string(p)),
                   scientific(worst));
  }
}

TEST(Absorption, MissingPathLengthIsNamed) {
  SceneTracer tracer(engine(), scene::parse_file(std::filesystem::path(REFRACT_TEST_DATA_DIR) /
                                                 "scenes" / "absorbing_glass.json"));
  std::vector<float> i = {0, 0, -1}, n = {0, 0, 1}, w = {500}, t(3), tau(1);
  std::vector<std::uint8_t> status(1);
  SceneRays<float> rays{i, n, w, {}, {}};
  SceneResults<float> out;
  out.transmitted = t;
  out.transmittance = tau;
  out.status = status;
  try {
    tracer.trace(rays, out);
    FAIL() << "no throw";
  } catch (const ArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("path_length is missing"), std::string::npos) << e.what();
  }
}

// ---- Specialised kernels == everything-on kernel ----

template <class Real>
void expect_same(const std::vector<Real>& a, const std::vector<Real>& b, const char* what) {
  if (a.empty() || b.empty()) return;
  ASSERT_EQ(a.size(), b.size()) << what;
  using Bits = std::conditional_t<sizeof(Real) == 4, std::uint32_t, std::uint64_t>;
  for (std::size_t k = 0; k < a.size(); ++k)
    ASSERT_EQ(std::bit_cast<Bits>(a[k]), std::bit_cast<Bits>(b[k])) << what << " element " << k;
}

TEST(SurfaceEffects, SpecialisedKernelsAreBitIdenticalToEverythingOn) {
  for (const char* file :
       {"silvered_prism.json", "gold_mirror.json", "absorbing_glass.json", "coated_lens.json"})
    for (Precision p : {Precision::float32, Precision::float64})
      for (int lanes : {1, 16}) {
        if (needs_fp64(p) && !engine().device().fp64) continue;
        SCOPED_TRACE(std::string(file) + " " + std::string(to_string(p)) + " x" +
                     std::to_string(lanes));
        const scene::Scene s =
            scene::parse_file(std::filesystem::path(REFRACT_TEST_DATA_DIR) / "scenes" / file);
        TraceOptions options;
        options.precision = p;
        options.rays_per_item = lanes;
        SceneTracer special(engine(), s, options);
        SceneTracer all = SceneTracer::everything_on(engine(), s, options);
        EXPECT_NE(special.config().key(), all.config().key());
        Fan f;
        std::mt19937_64 rng(test_seed(16));
        const double lo = s.wavelength_nm ? s.wavelength_nm->first : 0;
        const double hi = s.wavelength_nm ? s.wavelength_nm->second : 0;
        for (int r = 0; r < 1001; ++r)
          f.add(89.9 * uniform01(rng), uniform01(rng) < 0.3, lo + (hi - lo) * uniform01(rng),
                static_cast<std::int32_t>(r % s.interfaces.size()), 10 * uniform01(rng));
        auto compare = [&](const auto& a, const auto& b) {
          expect_same(a.transmitted, b.transmitted, "transmitted");
          expect_same(a.reflected, b.reflected, "reflected");
          expect_same(a.reflectance, b.reflectance, "reflectance");
          expect_same(a.rs, b.rs, "reflectance_s");
          expect_same(a.rp, b.rp, "reflectance_p");
          expect_same(a.eta, b.eta, "eta");
          expect_same(a.transmittance, b.transmittance, "transmittance");
          expect_same(a.transmittance_s, b.transmittance_s, "transmittance_s");
          expect_same(a.transmittance_p, b.transmittance_p, "transmittance_p");
          if (!a.status.empty()) {
            EXPECT_EQ(a.status, b.status);
          }
          std::size_t statuses[3] = {0, 0, 0};
          for (std::uint8_t v : b.status) ++statuses[v];
          EXPECT_GT(statuses[1], 0u) << "some rays have no T";
        };
        if (p == Precision::float64)
          compare(trace<double>(special, f), trace<double>(all, f));
        else
          compare(trace<float>(special, f), trace<float>(all, f));
      }
}

}  // namespace
}  // namespace refract::test

namespace refract::test {
namespace {

// ---- Thin-film coatings ----

/// The outputs a coating changes: status, the reflectances and transmittance_s/_p.
scene::Builder& with_film_outputs(scene::Builder& b) {
  return b.output("status")
      .output("reflectance")
      .output("reflectance_s")
      .output("reflectance_p")
      .output("transmittance_s")
      .output("transmittance_p");
}

scene::Scene coated(double n0, double ns, std::vector<std::pair<double, double>> layers,
                    std::optional<std::pair<double, double>> nm = std::nullopt) {
  std::vector<scene::Layer> coating;
  scene::Builder b("coated");
  b.material("incident", n0).material("substrate", ns);
  for (std::size_t j = 0; j < layers.size(); ++j) {
    const std::string name = "layer" + std::to_string(j);
    b.material(name, layers[j].first);
    coating.push_back({name, layers[j].second});
  }
  b.interface("coated", "incident", "substrate", coating);
  if (nm) b.wavelength_nm(nm->first, nm->second);
  return with_film_outputs(b).build();
}

TEST(ThinFilm, QuarterWaveLayerAtItsDesignWavelength) {
  // MgF2-like n1 = 1.38 on glass 1.52 in air, a quarter wave at 550 nm, normal incidence:
  // R = ((n0 ns - n1^2)/(n0 ns + n1^2))^2. And the ideal n1 = sqrt(n0 ns) reflects nothing.
  if (!engine().device().fp64) GTEST_SKIP() << "no fp64";
  TraceOptions options;
  options.precision = Precision::float64;
  double worst = 0;
  for (double n1 : {1.38, std::sqrt(1.52), 2.1}) {
    SceneTracer tracer(engine(), coated(1.0, 1.52, {{n1, 550 / (4 * n1)}}, std::pair{550.0, 550.0}),
                       options);
    Fan f;
    f.add(0, false, 550);
    const Traced<double> t = trace<double>(tracer, f);
    const double q = (1.52 - n1 * n1) / (1.52 + n1 * n1);
    worst = std::max({worst, std::abs(t.rs[0] - q * q), std::abs(t.rp[0] - q * q)});
    EXPECT_EQ(t.status[0], 0);
  }
  EXPECT_LE(worst, 2e-16);  // measured 8.3e-17
  RecordProperty("max_error", scientific(worst));
}

TEST(ThinFilm, LosslessFilmsConserveEnergyAtEveryAngle) {
  // A four-layer anti-reflection stack and a soap film, rays from both sides at every angle:
  // R + T = 1 for s and for p where the ray is refracted; R = 1, T = 0 under TIR.
  for (Precision p : {Precision::float32, Precision::float64}) {
    if (needs_fp64(p) && !engine().device().fp64) continue;
    TraceOptions options;
    options.precision = p;
    double worst = 0;
    for (const scene::Scene& s :
         {coated(1.0, 1.52, {{1.38, 99.6}, {2.1, 130.9}, {1.8, 76.4}, {1.38, 99.6}},
                 std::pair{400.0, 700.0}),
          coated(1.0, 1.0, {{1.33, 320.0}}, std::pair{400.0, 700.0})}) {
      SceneTracer tracer(engine(), s, options);
      Fan f;
      for (int d = 0; d <= 180; ++d) f.add(d * 0.5, d % 2 == 1, 400 + 300 * (d / 180.0));
      auto check = [&](const auto& t) {
        for (std::size_t r = 0; r < f.size(); ++r) {
          if (t.status[r] == 1) {
            EXPECT_EQ(t.transmittance_s.empty() ? 0 : t.transmittance_s[r], 0);
            continue;
          }
          worst = std::max({worst, double(std::abs(t.rs[r] + t.transmittance_s[r] - 1)),
                            double(std::abs(t.rp[r] + t.transmittance_p[r] - 1))});
        }
      };
      if (p == Precision::float64)
        check(trace<double>(tracer, f));
      else
        check(trace<float>(tracer, f));
    }
    // Measured: 4.8e-7 (float), 7.8e-16 (double).
    EXPECT_LE(worst, p == Precision::float64 ? 1e-15 : 6e-7) << to_string(p);
    RecordProperty(std::string("max_error_") + std::string(to_string(p)), scientific(worst));
  }
}

TEST(ThinFilm, ThickEvanescentStacksStayFinite) {
  // Frustrated total internal reflection through three thick layers of a rarer medium (n 1.2
  // between glasses of 1.5): at 60 deg the wave is evanescent in every layer (beta = 1.6875 >
  // 1.44), each layer's exponent reaches the cap of 20, and the product of the three matrices
  // (entries ~ cosh(20)^3 ~ 1e25) squared would overflow float. R = 1 and T = 0 to the
  // precision; below 53.13 deg the layers propagate and R + T = 1.
  for (Precision p : {Precision::float32, Precision::float64}) {
    if (needs_fp64(p) && !engine().device().fp64) continue;
    TraceOptions options;
    options.precision = p;
    SceneTracer tracer(engine(), coated(1.5, 1.5, {{1.2, 5000}, {1.2, 5000}, {1.2, 5000}}),
                       options);
    Fan f;
    for (int d = 0; d <= 85; d += 5) f.add(d, d % 10 == 5);
    double worst_r = 0, worst_sum = 0, largest_t = 0;
    auto check = [&](const auto& t) {
      for (std::size_t r = 0; r < f.size(); ++r) {
        ASSERT_EQ(t.status[r], 0) << "ray " << r;
        for (double v : {double(t.rs[r]), double(t.rp[r]), double(t.transmittance_s[r]),
                         double(t.transmittance_p[r])})
          ASSERT_TRUE(std::isfinite(v)) << to_string(p) << ", ray " << r;
        if (5 * r > 53) {  // ray r at 5r deg: evanescent in the layers above 53.13 deg
          worst_r =
              std::max({worst_r, std::abs(double(t.rs[r]) - 1), std::abs(double(t.rp[r]) - 1)});
          largest_t =
              std::max({largest_t, double(t.transmittance_s[r]), double(t.transmittance_p[r])});
        } else {
          worst_sum = std::max({worst_sum, std::abs(double(t.rs[r] + t.transmittance_s[r]) - 1),
                                std::abs(double(t.rp[r] + t.transmittance_p[r]) - 1)});
        }
      }
    };
    if (p == Precision::float64)
      check(trace<double>(tracer, f));
    else
      check(trace<float>(tracer, f));
    const bool dbl = p == Precision::float64;
    // Measured: |R - 1| 2.4e-7 (float), 3.3e-16 (double); T at most 3.84e-37 (at 55 deg, the
    // physics: e^-85), 0 in float from 60 deg on; |R + T - 1| 4.2e-7, 4.4e-16.
    EXPECT_LE(worst_r, dbl ? 5e-16 : 3e-7) << to_string(p);
    EXPECT_LE(largest_t, 4e-37) << to_string(p);
    EXPECT_LE(worst_sum, dbl ? 6e-16 : 5e-7) << to_string(p);
    RecordProperty(std::string("r_error_") + std::string(to_string(p)), scientific(worst_r));
    RecordProperty(std::string("sum_error_") + std::string(to_string(p)), scientific(worst_sum));
  }
}

TEST(ThinFilm, ZeroThicknessEqualsTheBareInterface) {
  if (!engine().device().fp64) GTEST_SKIP() << "no fp64";
  TraceOptions options;
  options.precision = Precision::float64;
  SceneTracer film(engine(), coated(1.0, 1.5, {{2.0, 0.0}, {1.2, 0.0}}), options);
  SceneTracer bare(engine(), coated(1.0, 1.5, {}), options);
  EXPECT_TRUE(film.config().film && bare.config().film);
  Fan f;
  for (int d = 0; d < 90; ++d) f.add(d, d % 3 == 0);
  const Traced<double> a = trace<double>(film, f), b = trace<double>(bare, f);
  double worst = 0;
  for (std::size_t r = 0; r < f.size(); ++r) {
    worst = std::max({worst, std::abs(a.rs[r] - b.rs[r]), std::abs(a.rp[r] - b.rp[r]),
                      std::abs(a.transmittance_s[r] - b.transmittance_s[r]),
                      std::abs(a.transmittance_p[r] - b.transmittance_p[r])});
    EXPECT_EQ(a.status[r], b.status[r]);
  }
  EXPECT_LE(worst, 5e-16);  // measured 3.3e-16: the matrices against the Fresnel equations
  RecordProperty("max_error", scientific(worst));
}

// Bounded inputs: a coating's layers are capped (each ray multiplies one matrix per layer), a
// layer is at most 1 mm thick (1e38 nm gave NaN), and a dispersion formula's pole inside the
// rays' wavelengths is found however narrow (B = 1e-12 passed unnoticed: eta 0, taken as TIR).
TEST(ThinFilm, LayersThicknessesAndPolesAreBounded) {
  auto coated = [](const std::string& layers) {
    return R"({"materials": {"f": 1.38}, "interfaces": [{"name": "a", "outside": "air",
               "inside": "N-BK7", "coating": [)" +
           layers + R"(]}], "outputs": ["reflectance"]})";
  };
  auto layers = [](std::size_t count, const char* nm) {
    std::string s;
    for (std::size_t k = 0; k < count; ++k)
      s += std::string(k ? ", " : "") + R"({"material": "f", "thickness_nm": )" + nm + "}";
    return s;
  };
  EXPECT_EQ(error(coated(layers(scene::max_coating_layers, "100"))), "no error");
  EXPECT_EQ(error(coated(layers(scene::max_coating_layers + 1, "100"))),
            "bad.json: /interfaces/0/coating: 257 coating layers: a coating holds at most 256");
  EXPECT_EQ(error(coated(layers(1, "1e6"))), "no error");
  EXPECT_EQ(error(coated(layers(1, "1e38"))),
            "bad.json: /interfaces/0/coating/0/thickness_nm: thickness 1e+38 nm must be finite, "
            ">= 0 and at most 1000000 nm (1 mm: beyond it no thin film)");
  EXPECT_NE(error(coated(layers(1, "-1"))).find("thickness -1 nm must be finite, >= 0"),
            std::string::npos);
  // A Sellmeier pole at sqrt(0.25) um = 500 nm, inside 400-700 nm, of a term too small to see.
  const std::string pole = R"({"materials": {"m": {"sellmeier": {"B": [1.0, 1e-12],
                                 "C": [0.01, 0.25]}}},
      "interfaces": [{"name": "a", "outside": "air", "inside": "m"}],
      "rays": {"wavelength_nm": [400, 700]}, "outputs": ["transmitted"]})";
  EXPECT_NE(error(pole).find("/rays/wavelength_nm: over the rays' wavelengths: material 'm': "
                             "term 2 of its Sellmeier formula (B = 1e-12, C = 0.25) has a pole "
                             "at 500 nm, inside the wavelengths 400-700 nm"),
            std::string::npos)
      << error(pole);
  // The same material over 510-700 nm has no pole inside: accepted.
  std::string beside = pole;
  beside.replace(beside.find("[400, 700]"), 10, "[510, 700]");
  EXPECT_EQ(error(beside), "no error");
  // A pole in a coating layer's material (sqrt(0.36) um = 600 nm).
  const std::string layer_pole = R"({"materials": {"m": {"sellmeier": {"B": [1.0, 1e-12],
                                       "C": [0.01, 0.36]}}},
      "interfaces": [{"name": "a", "outside": "air", "inside": "N-BK7",
                      "coating": [{"material": "m", "thickness_nm": 100}]}],
      "rays": {"wavelength_nm": [500, 650]}, "outputs": ["reflectance"]})";
  EXPECT_NE(error(layer_pole)
                .find("/interfaces/0/coating/0/material: material 'm': term 2 of "
                      "its Sellmeier formula (B = 1e-12, C = 0.36) has a pole at "
                      "600 nm"),
            std::string::npos)
      << error(layer_pole);
}

// ---- Absorbing layers and coatings on conductors ----

using CL = std::complex<LD>;

/// R_s, R_p, T_s, T_p of one layer of index n1 (n + i kappa, kappa >= 0 absorbs) and thickness d
/// between a dielectric n0 and a substrate n2 (complex: a conductor, T = 0) at cos theta0 = ci,
/// by Airy's sum of the multiple reflections (Born & Wolf sec. 1.6.4), in complex long double:
/// with g_j = sqrt(n_j^2 - n0^2 sin^2 theta0) (the principal root, Im g >= 0: the wave decays as
/// e^{i k0 g z}) and q_j = g_j for s, g_j/n_j^2 for p (the amplitude of E_y, of H_y), the
/// boundary coefficients r_ij = (q_i - q_j)/(q_i + q_j), t_ij = 2 q_i/(q_i + q_j) and
///   r = (r01 + r12 e^{2ib})/(1 + r01 r12 e^{2ib}),  t = t01 t12 e^{ib}/(1 + r01 r12 e^{2ib}),
/// b = k0 d g1; R = |r|^2, T = Re(q2)/q0 |t|^2 (the normal power flux is Re(q) |amplitude|^2).
std::array<LD, 4> airy(LD n0, CL n1, LD d, CL n2, LD ci, LD lambda_nm) {
  const LD beta = n0 * n0 * (1 - ci * ci), k0 = 2 * std::numbers::pi_v<LD> / lambda_nm;
  auto g = [&](CL n) { return std::sqrt(n * n - beta); };
  std::array<LD, 4> out{};
  for (int p = 0; p < 2; ++p) {
    auto q = [&](CL n) { return p ? g(n) / (n * n) : g(n); };
    const CL q0 = q(n0), q1 = q(n1), q2 = q(n2);
    const CL r01 = (q0 - q1) / (q0 + q1), r12 = (q1 - q2) / (q1 + q2);
    const CL t01 = LD(2) * q0 / (q0 + q1), t12 = LD(2) * q1 / (q1 + q2);
    const CL e = std::exp(CL(0, 1) * k0 * d * g(n1));
    const CL den = LD(1) + r01 * r12 * e * e;
    out[p] = std::norm((r01 + r12 * e * e) / den);
    out[2 + p] = n2.imag() == 0 && g(n2).imag() == 0
                     ? (q2.real() / q0.real()) * std::norm(t01 * t12 * e / den)
                     : 0;
  }
  return out;
}

/// The largest |x - x_airy| of R_s, R_p, T_s, T_p (fractions of the incident power) over rays
/// from the outside at 0 .. 89.5 degrees and 450-700 nm, through `in` (outside n0 | layer
/// `layer` of thickness d | the scene's inside, index n2 at each wavelength).
template <class N1, class N2>
double worst_against_airy(const scene::Scene& sc, Precision p, LD n0, N1 n1, LD d, N2 n2,
                          bool metal) {
  TraceOptions options;
  options.precision = p;
  SceneTracer tracer(engine(), sc, options);
  EXPECT_TRUE(tracer.config().film_absorbing);
  Fan f;
  for (int k = 0; k <= 179; ++k) f.add(k * 0.5, false, 450 + 250 * (k / 179.0));
  // From the inside too: through the dielectric back out; out of the metal, invalid input.
  for (int k = 0; k <= 179; k += 7) f.add(k * 0.5, true, 450 + 250 * (k / 179.0));
  double worst = 0;
  auto check = [&](const auto& t) {
    using Real = std::decay_t<decltype(t.rs[0])>;
    for (std::size_t r = 0; r < f.size(); ++r) {
      const bool leaving = f.incident[3 * r + 2] > 0;
      const LD nm = Real(f.wavelength[r]), ci = std::abs(LD(Real(f.incident[3 * r + 2])));
      if (metal && leaving) {
        // From inside a conductor: invalid, as for the bare conductor (status 2, all 0).
        EXPECT_EQ(t.status[r], 2) << "ray " << r;
        EXPECT_EQ(t.rs[r], 0);
        EXPECT_EQ(t.transmittance_s[r], 0);
        continue;
      }
      const CL a = n1(nm), b = n2(nm);
      // Status 1 on a conductor, and under total internal reflection (attenuated by the layer).
      const LD from = leaving ? b.real() : n0, to = leaving ? n0 : b.real();
      const bool tir = from * from * (1 - ci * ci) > to * to;
      EXPECT_EQ(t.status[r], metal || tir ? 1 : 0) << "ray " << r;
      const std::array<LD, 4> x =
          leaving ? airy(b.real(), a, d, CL(n0), ci, nm) : airy(n0, a, d, b, ci, nm);
      const std::array<double, 4> got = {double(t.rs[r]), double(t.rp[r]),
                                         double(t.transmittance_s[r]),
                                         double(t.transmittance_p[r])};
      for (int c = 0; c < 4; ++c) worst = std::max(worst, std::abs(got[c] - double(x[c])));
      worst = std::max(worst, std::abs(double(t.reflectance[r]) - double(x[0] + x[1]) / 2));
    }
  };
  if (stores_double(p))
    check(trace<double>(tracer, f));
  else
    check(trace<float>(tracer, f));
  return worst;
}

scene::Scene absorbing_coated(const std::string& out, const std::string& in,
                              const std::vector<scene::Layer>& coating,
                              std::vector<std::pair<std::string, mat::Material>> materials) {
  scene::Builder b("absorbing coating");
  for (auto& [name, m] : materials) b.material(name, std::move(m));
  b.interface("coated", out, in, coating).wavelength_nm(450, 700);
  return with_film_outputs(b).build();
}

CL catalogue_nk(const char* name, LD nm) {
  const mat::ComplexIndex c = mat::from_catalogue(name).complex_index(double(nm));
  return {c.n, c.k};
}

// A 15 nm silver beam splitter between glasses (the catalogue's n, k interpolated per ray), a
// dielectric layer with kappa = 0.3 on glass, and aluminium under 100 nm of MgF2 (1.38): R and
// T of each polarisation against Airy's closed form, float and double.
TEST(ThinFilm, AbsorbingLayersAndCoatedConductorsMatchAirysFormula) {
  mat::Material kappa = mat::constant("k", 2.0);
  kappa.absorption.kappa = 0.3;
  const scene::Scene splitter = absorbing_coated("glass", "glass", {{"silver", 15}},
                                                 {{"glass", mat::constant("glass", 1.52)}});
  const scene::Scene absorbing = absorbing_coated(
      "vacuum", "glass", {{"k", 80}}, {{"glass", mat::constant("glass", 1.52)}, {"k", kappa}});
  const scene::Scene mirror = absorbing_coated("vacuum", "aluminium", {{"mgf2", 100}},
                                               {{"mgf2", mat::constant("m", 1.38)}});
  auto silver = [](LD nm) { return catalogue_nk("silver", nm); };
  auto aluminium = [](LD nm) { return catalogue_nk("aluminium", nm); };
  auto glass = [](LD) { return CL(1.52); };
  for (Precision p : {Precision::float32, Precision::float64}) {
    if (needs_fp64(p) && !engine().device().fp64) continue;
    const double a = worst_against_airy(splitter, p, 1.52, silver, 15, glass, false);
    const double b = worst_against_airy(
        absorbing, p, 1, [](LD) { return CL(2.0, 0.3); }, 80, glass, false);
    const double c = worst_against_airy(
        mirror, p, 1, [](LD) { return CL(1.38); }, 100, aluminium, true);
    const std::string tier(to_string(p));
    std::printf("Airy, %s: splitter %.3g, kappa layer %.3g, protected aluminium %.3g\n",
                tier.c_str(), a, b, c);
    RecordProperty("splitter_" + tier, scientific(a));
    RecordProperty("kappa_layer_" + tier, scientific(b));
    RecordProperty("protected_aluminium_" + tier, scientific(c));
    // Measured: float 3.6e-6 (the splitter, near grazing incidence, where float's cos theta
    // carries eps/cos of relative error), 2.42e-7, 3.01e-7; double 4.22e-15, 5.55e-16, 4.44e-16.
    const bool dbl = p == Precision::float64;
    EXPECT_LE(a, dbl ? 8.5e-15 : 7.2e-6) << tier;
    EXPECT_LE(b, dbl ? 1.1e-15 : 5e-7) << tier;
    EXPECT_LE(c, dbl ? 9e-16 : 6e-7) << tier;
  }
}

// Twenty 100 nm layers of silver (each decays by e^-4.2 in amplitude, e^-83 in all) reflect as
// bulk silver, the conductor's own closed form, and let nothing through: the matrices' products
// (entries ~e^83, beyond float's range squared) are rescaled by powers of two, and T underflows
// to 0 instead of giving inf/inf (NaN in float without the rescaling). Measured: float 6.6e-7,
// double 1.2e-15.
TEST(ThinFilm, ThickMetalStackReflectsAsTheBulkMetal) {
  std::vector<scene::Layer> stack(20, scene::Layer{"silver", 100});
  const scene::Scene thick =
      absorbing_coated("glass", "glass", stack, {{"glass", mat::constant("glass", 1.52)}});
  const scene::Scene bulk =
      absorbing_coated("glass", "silver", {}, {{"glass", mat::constant("glass", 1.52)}});
  Fan f;
  for (int k = 0; k <= 179; ++k) f.add(k * 0.5, false, 450 + 250 * (k / 179.0));
  for (Precision p : {Precision::float32, Precision::float64}) {
    if (needs_fp64(p) && !engine().device().fp64) continue;
    TraceOptions options;
    options.precision = p;
    SceneTracer a(engine(), thick, options), b(engine(), bulk, options);
    double worst = 0, most_through = 0;
    auto compare = [&](const auto& x, const auto& y) {
      for (std::size_t r = 0; r < f.size(); ++r) {
        EXPECT_EQ(x.status[r], 0) << "ray " << r;
        EXPECT_EQ(y.status[r], 1) << "ray " << r;
        worst = std::max({worst, std::abs(double(x.rs[r]) - double(y.rs[r])),
                          std::abs(double(x.rp[r]) - double(y.rp[r]))});
        most_through =
            std::max({most_through, double(x.transmittance_s[r]), double(x.transmittance_p[r])});
        ASSERT_TRUE(std::isfinite(double(x.rs[r])) && std::isfinite(double(x.rp[r]))) << r;
      }
    };
    if (stores_double(p))
      compare(trace<double>(a, f), trace<double>(b, f));
    else
      compare(trace<float>(a, f), trace<float>(b, f));
    const std::string tier(to_string(p));
    std::printf("thick silver stack, %s: max |R - R_bulk| = %.3g, max T = %.3g\n", tier.c_str(),
                worst, most_through);
    RecordProperty("max_difference_" + tier, scientific(worst));
    EXPECT_LE(worst, p == Precision::float64 ? 2.5e-15 : 1.3e-6) << tier;
    EXPECT_LE(most_through, 1e-30) << tier;
  }
}

// Metals and absorbing dielectrics are layers, and a conductor may be coated; a layer must still
// be valid, with a finite n + i kappa, over the rays' wavelengths, and the error names the layer
// and its interface.
TEST(ThinFilm, AbsorbingLayersAndCoatedConductorsAreAcceptedAndBounded) {
  auto scene = [](const std::string& inside, const std::string& layers,
                  const std::string& nm = "[450, 700]") {
    return R"({"materials": {"glass": 1.5, "k": {"index": 2.0, "absorption": {"kappa": 0.3}},
                             "a": {"index": 1.8, "absorption": {"per_mm": 1e308}},
                             "nk": {"conductor": {"n": 0.2, "k": 3.4}}},
               "interfaces": [{"name": "mirror", "outside": "glass", "inside": ")" +
           inside + R"(", "coating": [)" + layers + R"(]}],
               "rays": {"wavelength_nm": )" +
           nm + R"(}, "outputs": ["reflectance"]})";
  };
  const std::string silver = R"({"material": "silver", "thickness_nm": 15})";
  const std::string mgf2 = R"({"material": "glass", "thickness_nm": 100})";
  EXPECT_EQ(error(scene("glass", silver)), "no error");
  EXPECT_EQ(error(scene("glass", R"({"material": "k", "thickness_nm": 50}, )" + silver)),
            "no error");
  EXPECT_EQ(error(scene("aluminium", mgf2)), "no error");
  EXPECT_EQ(error(scene("nk", R"({"material": "nk", "thickness_nm": 5})")), "no error");
  // The catalogue's silver is tabulated over 354.2-821.1 nm.
  EXPECT_NE(error(scene("glass", mgf2 + ", " + silver, "[300, 700]"))
                .find("bad.json: /interfaces/0/coating/1/material: material 'silver': wavelength "
                      "300 nm is outside its validity range"),
            std::string::npos)
      << error(scene("glass", mgf2 + ", " + silver, "[300, 700]"));
  EXPECT_NE(error(scene("glass", silver, "[300, 700]"))
                .find("(layer 0 of the coating of interface 'mirror')"),
            std::string::npos);
  // alpha = 1e308/mm gives kappa = alpha lambda/(4 pi) beyond double at 1e10 nm.
  EXPECT_EQ(error(scene("glass", R"({"material": "a", "thickness_nm": 5})", "[400, 1e10]")),
            "bad.json: /interfaces/0/coating/0/material: material 'a': its extinction kappa is inf "
            "at 1e+10 nm; a layer's index n + i kappa must be finite (layer 0 of the coating of "
            "interface 'mirror')");
  const effects::Explained x = effects::analyse(scene::parse_text(scene("aluminium", mgf2), "s"));
  EXPECT_TRUE(x.effects.film && x.effects.film_absorbing && x.effects.conductor);
  EXPECT_NE(x.reason("film").find("complex matrices"), std::string::npos) << x.reason("film");
  EXPECT_NE(x.reason("film").find("on the conductor aluminium"), std::string::npos);
  const effects::Explained lossless =
      effects::analyse(scene::parse_text(scene("glass", mgf2), "s"));
  EXPECT_TRUE(lossless.effects.film);
  EXPECT_FALSE(lossless.effects.film_absorbing) << "lossless coatings keep the real form";
}

TEST(ThinFilm, ExplainSaysWhy) {
  const effects::Explained x =
      effects::analyse(coated(1.0, 1.52, {{1.38, 99.6}}, std::pair{400.0, 700.0}));
  EXPECT_TRUE(x.effects.film);
  EXPECT_TRUE(x.effects.effect_wavelength);
  EXPECT_NE(x.reason("film").find("interface 'coated': layer0 99.6 nm"), std::string::npos)
      << x.reason("film");
  const effects::Explained off = effects::analyse(
      scene::Builder("bare").interface("a", "air", "N-BK7").output("reflectance").build());
  EXPECT_FALSE(off.effects.film);
  EXPECT_EQ(off.reason("film"), "no interface is coated");
}

}  // namespace
}  // namespace refract::test
