// Kernel-level effects: Fresnel (exact and Schlick), TIR policies, per-ray indices from
// dispersion formulas, tables and interface tables, and specialised builds that must agree bit
// for bit with the everything-on build.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "refract/reference.hpp"
#include "support.hpp"

namespace refract::test {
namespace {

using LD = long double;

Engine& engine() {
  static Engine e;
  return e;
}

/// Every output of one run, as doubles.
struct All {
  std::vector<float> t, r, reflectance, rs, rp, eta, cos_t;
  std::vector<std::uint8_t> status;
};

struct FxRun {
  Outputs outputs{true, true, true, false, false, false, true, true};
  EffectInputs fx;
  std::vector<float> wavelength;
  std::vector<std::int32_t> interface_index;
  std::vector<float> table;  // interface table (float tiers)
  TraceOptions options;
};

All run_fx(const std::vector<float>& i, const std::vector<float>& n, double eta1, double eta2,
           FxRun spec) {
  const std::size_t count = i.size() / 3;
  const cl::Context& ctx = engine().context();
  auto in = [&](const void* p, std::size_t bytes) {
    return bytes == 0 ? cl::Buffer()
                      : cl::Buffer(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, bytes,
                                   const_cast<void*>(p));
  };
  All a;
  DeviceBatch b;
  b.count = count;
  b.incident.buffer = in(i.data(), i.size() * 4);
  b.normal.buffer = in(n.data(), n.size() * 4);
  std::vector<std::pair<BufferView*, std::vector<float>*>> vec_outs, scalar_outs;
  if (spec.outputs.transmitted) vec_outs.push_back({&b.transmitted, &a.t});
  if (spec.outputs.reflected) vec_outs.push_back({&b.reflected, &a.r});
  if (spec.outputs.reflectance) scalar_outs.push_back({&b.reflectance, &a.reflectance});
  if (spec.outputs.reflectance_s) scalar_outs.push_back({&b.reflectance_s, &a.rs});
  if (spec.outputs.reflectance_p) scalar_outs.push_back({&b.reflectance_p, &a.rp});
  if (spec.outputs.eta) scalar_outs.push_back({&b.eta, &a.eta});
  if (spec.outputs.cos_theta_t) scalar_outs.push_back({&b.cos_theta_t, &a.cos_t});
  std::vector<float> poison_vec(3 * count, poison_value<float>()),
      poison_scalar(count, poison_value<float>());
  for (auto& [view, host] : vec_outs)
    view->buffer =
        cl::Buffer(ctx, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, 12 * count, poison_vec.data());
  for (auto& [view, host] : scalar_outs)
    view->buffer =
        cl::Buffer(ctx, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, 4 * count, poison_scalar.data());
  std::vector<std::uint8_t> poison_status(count, kPoisonStatus);
  if (spec.outputs.status)
    b.status.buffer =
        cl::Buffer(ctx, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, count, poison_status.data());
  b.wavelength.buffer = in(spec.wavelength.data(), spec.wavelength.size() * 4);
  b.interface_index.buffer = in(spec.interface_index.data(), spec.interface_index.size() * 4);
  spec.fx.interfaces = in(spec.table.data(), spec.table.size() * 4);
  engine().enqueue_trace(b, spec.fx, eta1, eta2, spec.options).wait();
  const cl::CommandQueue& q = engine().queue();
  for (auto& [view, host] : vec_outs) {
    host->resize(3 * count);
    q.enqueueReadBuffer(view->buffer, CL_TRUE, 0, 12 * count, host->data());
  }
  for (auto& [view, host] : scalar_outs) {
    host->resize(count);
    q.enqueueReadBuffer(view->buffer, CL_TRUE, 0, 4 * count, host->data());
  }
  if (spec.outputs.status) {
    a.status.resize(count);
    q.enqueueReadBuffer(b.status.buffer, CL_TRUE, 0, count, a.status.data());
  }
  for (auto* v : {&a.t, &a.r, &a.reflectance, &a.rs, &a.rp, &a.eta, &a.cos_t})
    for (std::size_t k = 0; k < v->size(); ++k)
      EXPECT_FALSE(is_poison((*v)[k])) << "element " << k << " never written";
  for (std::size_t k = 0; k < a.status.size(); ++k) EXPECT_LE(a.status[k], 2) << "status " << k;
  return a;
}

/// Rays in the x-z plane hitting the surface z = 0 from above at the given angles (degrees).
void fan(const std::vector<double>& degrees, std::vector<float>& i, std::vector<float>& n) {
  for (double d : degrees) {
    double th = d * std::numbers::pi / 180;
    i.insert(i.end(), {float(std::sin(th)), 0.f, float(-std::cos(th))});
    n.insert(n.end(), {0.f, 0.f, 1.f});
  }
}

FxRun exact_fresnel() {
  FxRun s;
  s.fx.fresnel = FresnelModel::exact;
  s.outputs.reflectance = s.outputs.reflectance_s = s.outputs.reflectance_p = true;
  return s;
}

TEST(Fresnel, FourPercentAtNormalIncidenceAirToGlass) {
  std::vector<float> i, n;
  fan({0.0}, i, n);
  All a = run_fx(i, n, 1.0, 1.5, exact_fresnel());
  EXPECT_NEAR(a.reflectance[0], 0.04, 1e-6);
  EXPECT_NEAR(a.rs[0], 0.04, 1e-6);
  EXPECT_NEAR(a.rp[0], 0.04, 1e-6);
}

TEST(Fresnel, ParallelReflectanceVanishesAtBrewstersAngle) {
  for (auto [n1, n2] : {std::pair{1.0, 1.5}, std::pair{1.5, 1.0}, std::pair{1.0, 1.333}}) {
    double brewster = std::atan(n2 / n1) * 180 / std::numbers::pi;
    std::vector<float> i, n;
    fan({brewster - 5, brewster, brewster + 5}, i, n);
    All a = run_fx(i, n, n1, n2, exact_fresnel());
    EXPECT_LT(a.rp[1], 1e-12 + 1e-6) << n1 << " -> " << n2;
    EXPECT_GT(a.rp[0], 1e-4);
    EXPECT_GT(a.rp[2], 1e-4);
    EXPECT_GT(a.rs[1], 0.01);  // s-polarised light is still reflected
  }
}

TEST(Fresnel, TotalInternalReflectionReflectsEverything) {
  std::vector<float> i, n;
  fan({45, 60, 89}, i, n);  // beyond the 41.8 degree critical angle of glass -> air
  All a = run_fx(i, n, 1.5, 1.0, exact_fresnel());
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(a.status[k], 1);
    EXPECT_EQ(a.reflectance[k], 1.0f);
    EXPECT_EQ(a.rs[k], 1.0f);
    EXPECT_EQ(a.rp[k], 1.0f);
    EXPECT_EQ(a.cos_t[k], 0.0f);
  }
}

TEST(Fresnel, ReflectanceAndIndependentTransmittanceSumToOne) {
  std::vector<double> degrees;
  for (int d = 0; d < 90; d += 3) degrees.push_back(d);
  std::vector<float> i, n;
  fan(degrees, i, n);
  for (auto [n1, n2] : {std::pair{1.0, 1.5}, std::pair{1.5, 1.0}, std::pair{1.0, 2.417}}) {
    All a = run_fx(i, n, n1, n2, exact_fresnel());
    for (std::size_t k = 0; k < degrees.size(); ++k) {
      if (a.status[k] != 0) continue;
      double ci = std::cos(degrees[k] * std::numbers::pi / 180), ct = a.cos_t[k];
      // Transmission coefficients t = 2 n1 cos_i / (...), power transmittance scaled by the
      // ratio of beam cross-sections n2 cos_t / (n1 cos_i).
      double ts = 2 * n1 * ci / (n1 * ci + n2 * ct), tp = 2 * n1 * ci / (n2 * ci + n1 * ct);
      double scale = (n2 * ct) / (n1 * ci);
      EXPECT_NEAR(a.rs[k] + scale * ts * ts, 1.0, 2e-6)
          << degrees[k] << " deg " << n1 << "->" << n2;
      EXPECT_NEAR(a.rp[k] + scale * tp * tp, 1.0, 2e-6)
          << degrees[k] << " deg " << n1 << "->" << n2;
      EXPECT_NEAR(a.reflectance[k], 0.5 * (a.rs[k] + a.rp[k]), 1e-7);
    }
  }
}

TEST(Fresnel, EqualIndicesReflectNothing) {
  std::vector<double> degrees = {0, 10, 30, 60, 85};
  std::vector<float> i, n;
  fan(degrees, i, n);
  // And a ray exactly along the surface (I·N = 0): reflectance 1 there before, with T = I.
  i.insert(i.end(), {1, 0, 0});
  n.insert(n.end(), {0, 0, 1});
  degrees.push_back(90);
  All a = run_fx(i, n, 1.333, 1.333, exact_fresnel());
  for (std::size_t k = 0; k < degrees.size(); ++k) {
    EXPECT_EQ(a.reflectance[k], 0.0f) << degrees[k];
    EXPECT_EQ(a.t[3 * k], i[3 * k]);  // and T == I
  }
}

TEST(Fresnel, SchlickStaysWithinItsKnownErrorOfExact) {
  std::vector<double> degrees;
  for (double d = 0; d < 90; d += 0.5) degrees.push_back(d);
  std::vector<float> i, n;
  fan(degrees, i, n);
  // Worst absolute error of Schlick against exact, from docs/numerics.md (n = 1.5: 0.036).
  for (auto [n1, n2, bound] :
       {std::tuple{1.0, 1.5, 0.037}, std::tuple{1.5, 1.0, 0.037}, std::tuple{1.0, 1.333, 0.061}}) {
    All exact = run_fx(i, n, n1, n2, exact_fresnel());
    FxRun s;
    s.fx.fresnel = FresnelModel::schlick;
    s.outputs.reflectance = true;
    All schlick = run_fx(i, n, n1, n2, s);
    double worst = 0;
    for (std::size_t k = 0; k < degrees.size(); ++k)
      worst = std::max(worst, double(std::fabs(exact.reflectance[k] - schlick.reflectance[k])));
    EXPECT_LT(worst, bound) << n1 << " -> " << n2;
    EXPECT_GT(worst, 0.001) << "Schlick is an approximation: some error must show";
    // At normal incidence Schlick is exact: R0.
    double r0 = (n1 - n2) / (n1 + n2);
    EXPECT_NEAR(schlick.reflectance[0], r0 * r0, 1e-6);
  }
}

TEST(TirPolicy, ZeroAndReflect) {
  std::vector<float> i, n;
  fan({10, 30, 45, 70}, i, n);
  FxRun zero, reflect;
  reflect.fx.tir_policy = TirPolicy::reflect;
  All z = run_fx(i, n, 1.5, 1.0, zero), r = run_fx(i, n, 1.5, 1.0, reflect);
  for (int k = 0; k < 4; ++k) {
    bool tir = k >= 2;
    EXPECT_EQ(z.status[k], tir ? 1 : 0);
    EXPECT_EQ(r.status, z.status);
    for (int c = 0; c < 3; ++c) {
      if (tir) {
        EXPECT_EQ(z.t[3 * k + c], 0.0f);
        EXPECT_EQ(r.t[3 * k + c], r.r[3 * k + c]) << "reflect policy: T is R";
      } else {
        EXPECT_EQ(r.t[3 * k + c], z.t[3 * k + c]);
      }
    }
  }
}

TEST(TirPolicy, FlagIsAScenePolicyNotAKernelOne) {
  // flag = T zero with the status among the outputs (the scene's analysis adds the status); a
  // kernel configuration asked for it directly is refused, naming the field.
  std::vector<float> i, n;
  fan({10, 70}, i, n);
  FxRun flag;
  flag.fx.tir_policy = TirPolicy::flag;
  try {
    run_fx(i, n, 1.5, 1.0, flag);
    FAIL() << "TirPolicy::flag was accepted by a kernel configuration";
  } catch (const refract::ArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("tir_policy"), std::string::npos) << e.what();
  }
}

// The same outputs from a specialised build (fewer outputs, no TIR test) as from the
// everything-on build, bit for bit.
TEST(Specialised, BitIdenticalToEverythingOn) {
  std::mt19937_64 rng(test_seed(21));
  std::vector<float> i, n;
  for (int k = 0; k < 2053; ++k) {
    Vec3<double> nn = random_unit(rng), ii = random_unit(rng);
    if (dot(ii, nn) > 0) ii = -ii;  // entering only: air -> glass cannot totally reflect
    i.insert(i.end(), {float(ii.x), float(ii.y), float(ii.z)});
    n.insert(n.end(), {float(nn.x), float(nn.y), float(nn.z)});
  }
  for (Method m : {Method::heckbert, Method::whitted, Method::other}) {
    FxRun full = exact_fresnel();
    full.options.method = m;
    All everything = run_fx(i, n, 1.0, 1.5, full);
    FxRun t_only;
    t_only.options.method = m;
    t_only.outputs = Outputs{true, false, false};
    t_only.fx.tir_handling = false;
    All part = run_fx(i, n, 1.0, 1.5, t_only);
    EXPECT_EQ(part.t, everything.t) << to_string(m);
    FxRun r_cos = exact_fresnel();
    r_cos.options.method = m;
    r_cos.outputs = Outputs{false, true, false, true, false, false, false, true};
    r_cos.fx.tir_handling = false;
    All part2 = run_fx(i, n, 1.0, 1.5, r_cos);
    EXPECT_EQ(part2.r, everything.r);
    EXPECT_EQ(part2.reflectance, everything.reflectance);
    EXPECT_EQ(part2.cos_t, everything.cos_t);
    for (int per_item : {1, 4, 8, 16}) {
      FxRun shape = full;
      shape.options.rays_per_item = per_item;
      All s = run_fx(i, n, 1.0, 1.5, shape);
      EXPECT_EQ(s.t, everything.t) << "rays per item " << per_item;
      EXPECT_EQ(s.reflectance, everything.reflectance);
    }
  }
}

// N-BK7 (Schott Sellmeier) and a constant index, as kernel formula records.
std::vector<float> bk7_interface_formula(float lo, float hi) {
  std::vector<float> t = {lo, hi, 0, 0};
  // outside: constant 1.0 (kind 0)
  std::vector<float> vac = {0, 0, 1.0f, 0, 0, 0, 0, 0, 0, 0, 0};
  std::vector<float> bk7 = {
      2,           3, 0, 1.03961212f, 0.231792344f, 1.01046945f, 0, 0.00600069867f, 0.0200179144f,
      103.560653f, 0};
  t.insert(t.end(), vac.begin(), vac.end());
  t.insert(t.end(), bk7.begin(), bk7.end());
  return t;
}

double bk7_index(double nm) {
  double l2 = nm * nm * 1e-6;
  return std::sqrt(1 + 1.03961212 * l2 / (l2 - 0.00600069867) +
                   0.231792344 * l2 / (l2 - 0.0200179144) + 1.01046945 * l2 / (l2 - 103.560653));
}

TEST(Dispersion, PerRayFormulaAndTable) {
  std::vector<float> i, n, wavelengths;
  std::vector<double> degrees;
  for (int k = 0; k < 64; ++k) {
    degrees.push_back(30);
    wavelengths.push_back(400.0f + 5.0f * k);
  }
  fan(degrees, i, n);
  wavelengths.back() = 1000;  // outside the scene's range: invalid input
  FxRun f;
  f.fx.indices = IndexSource::formula;
  f.fx.interface_count = 1;
  f.wavelength = wavelengths;
  f.table = bk7_interface_formula(380, 780);
  All a = run_fx(i, n, 1, 1, f);
  for (std::size_t k = 0; k + 1 < wavelengths.size(); ++k) {
    EXPECT_EQ(a.status[k], 0);
    EXPECT_NEAR(1.0 / a.eta[k], bk7_index(wavelengths[k]), 2e-6) << wavelengths[k] << " nm";
    // Snell with the dispersed index: sin(theta_t) = sin(30 deg)/n(lambda).
    EXPECT_NEAR(a.t[3 * k], 0.5 / bk7_index(wavelengths[k]), 2e-6);
  }
  EXPECT_EQ(a.status.back(), 2);
  EXPECT_EQ(a.t[a.t.size() - 1], 0.0f);
  // Tabulated: 65 samples over 380..780 nm; linear interpolation error is tiny for glass.
  FxRun tab = f;
  tab.fx.indices = IndexSource::table;
  const int samples = 65;
  tab.table = {380, 780, float((samples - 1) / 400.0), float(samples)};
  for (int s = 0; s < samples; ++s) tab.table.push_back(1.0f);
  for (int s = 0; s < samples; ++s)
    tab.table.push_back(float(bk7_index(380 + 400.0 * s / (samples - 1))));
  All b = run_fx(i, n, 1, 1, tab);
  for (std::size_t k = 0; k + 1 < wavelengths.size(); ++k)
    EXPECT_NEAR(1.0 / b.eta[k], bk7_index(wavelengths[k]), 2e-5) << wavelengths[k] << " nm";
  EXPECT_EQ(b.status.back(), 2);
}

TEST(Interfaces, PerRayInterfaceIndex) {
  std::vector<float> i, n;
  fan({30, 30, 30, 30, 30}, i, n);
  FxRun s;
  s.fx.indices = IndexSource::interfaces;
  s.fx.interface_count = 2;
  s.table = {0, 0, 0, 0, /*interface 0*/ 1.0f, 1.5f, /*interface 1*/ 1.0f, 1.333f};
  s.interface_index = {0, 1, 1, 2, -1};
  All a = run_fx(i, n, 1, 1, s);
  EXPECT_EQ(a.status, (std::vector<std::uint8_t>{0, 0, 0, 2, 2}));
  EXPECT_FLOAT_EQ(a.eta[0], 1.0f / 1.5f);
  EXPECT_FLOAT_EQ(a.eta[1], 1.0f / 1.333f);
  EXPECT_NEAR(a.t[0], 0.5 / 1.5, 1e-6);
  EXPECT_NEAR(a.t[3], 0.5 / 1.333, 1e-6);
}

TEST(EffectErrors, MissingInputsAreNamed) {
  std::vector<float> i, n;
  fan({30}, i, n);
  FxRun s;
  s.outputs = Outputs{true, false, false, true};
  try {
    run_fx(i, n, 1.0, 1.5, s);
    FAIL();
  } catch (const ArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("Fresnel"), std::string::npos) << e.what();
  }
  FxRun d;
  d.fx.indices = IndexSource::formula;
  d.fx.interface_count = 1;
  d.table = bk7_interface_formula(380, 780);
  try {
    run_fx(i, n, 1.0, 1.5, d);
    FAIL();
  } catch (const ArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("wavelength"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace refract::test
