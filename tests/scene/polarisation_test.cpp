// Polarisation (issue 16): the Stokes vectors of R and T from each ray's incident Stokes vector,
// by the Mueller matrices of a bare dielectric interface (kernels/polarisation.cl). Checked
// against Jones calculus in long double (the field itself carried through the s/p split and the
// exact complex Fresnel amplitudes, then projected on the outgoing ray's frame), and against the
// physics every Mueller matrix must keep: degree of polarisation <= 1, reflection at Brewster's
// angle fully s-polarised, energy (S0 of R + S0 of T = S0 in, for a lossless interface).
//
// Conventions as everywhere: I points towards the surface; N is unit and points into medium 1
// (the interface's outside); the Stokes frame is that of <refract/outputs.h>.
#include <gtest/gtest.h>

#include <array>
#include <bit>
#include <cmath>
#include <complex>
#include <cstdint>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "refract/effects.hpp"
#include "refract/kernel_source.hpp"
#include "refract/scene.hpp"
#include "refract/scene_tracer.hpp"
#include "support.hpp"

namespace refract::test {
namespace {

using LD = long double;
using C = std::complex<LD>;

std::string scientific(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3e", v);
  return text;
}

Engine& engine() {
  static Engine e;
  return e;
}

constexpr double kGlass = 1.5;

/// Vacuum over glass (index 1.5): the textbook air -> glass interface, both sides traced.
scene::Scene glass_scene(bool with_reflectance) {
  scene::Builder b("vacuum-glass");
  b.material("glass", kGlass)
      .interface("surface", "vacuum", "glass");  // the catalogue's vacuum: n = 1
  if (with_reflectance) b.output("status").output("reflectance");
  for (const auto& row : output_table)
    if (std::string_view(row.name).starts_with("stokes_")) b.output(std::string(row.name));
  return b.build();
}

struct Rays {
  std::vector<double> incident, normal;
  std::array<std::vector<double>, 4> stokes;
  std::size_t size() const { return incident.size() / 3; }
  void add(const Vec3<double>& i, const Vec3<double>& n, const std::array<double, 4>& s) {
    incident.insert(incident.end(), {i.x, i.y, i.z});
    normal.insert(normal.end(), {n.x, n.y, n.z});
    for (int c = 0; c < 4; ++c) stokes[c].push_back(s[c]);
  }
};

/// Every output the tracer writes, by output; poisoned first, checked written.
template <class Real>
struct Traced {
  PerOutput<std::vector<Real>> values;
  std::vector<std::uint8_t> status;
  const std::vector<Real>& r(int c) const {
    return values[static_cast<Output>(static_cast<int>(Output::stokes_reflected_s0) + c)];
  }
  const std::vector<Real>& t(int c) const {
    return values[static_cast<Output>(static_cast<int>(Output::stokes_transmitted_s0) + c)];
  }
};

template <class Real>
Traced<Real> trace(SceneTracer& tracer, const Rays& rays) {
  const std::size_t n = rays.size();
  auto real = [](const std::vector<double>& v) { return std::vector<Real>(v.begin(), v.end()); };
  const std::vector<Real> i = real(rays.incident), nn = real(rays.normal),
                          s0 = real(rays.stokes[0]), s1 = real(rays.stokes[1]),
                          s2 = real(rays.stokes[2]), s3 = real(rays.stokes[3]);
  SceneRays<Real> in;
  in.incident = i;
  in.normal = nn;
  in.stokes_s0 = s0;
  in.stokes_s1 = s1;
  in.stokes_s2 = s2;
  in.stokes_s3 = s3;
  const Outputs o = tracer.outputs();
  Traced<Real> t;
  SceneResults<Real> out;
#define REFRACT_SIZE(name, NAME, KIND, DEFAULT)                                                    \
  if (o.name && detail::KIND != ElementKind::byte)                                                 \
    t.values.name.assign((detail::KIND == ElementKind::vector ? 3 : 1) * n, poison_value<Real>()); \
  if constexpr (detail::KIND != ElementKind::byte) out.name = t.values.name;
  REFRACT_OUTPUTS(REFRACT_SIZE)
#undef REFRACT_SIZE
  if (o.status) t.status.assign(n, kPoisonStatus);
  out.status = t.status;
  tracer.trace(in, out);
  for (const auto& row : output_table)
    for (std::size_t k = 0; k < t.values[row.id].size(); ++k)
      EXPECT_FALSE(is_poison(t.values[row.id][k]))
          << row.name << " element " << k << " never written";
  for (std::size_t k = 0; k < t.status.size(); ++k) EXPECT_LE(t.status[k], 2) << "ray " << k;
  return t;
}

// ---- The reference: Jones calculus in long double ----

struct V {
  LD x, y, z;
};
V operator*(LD a, V v) {
  return {a * v.x, a * v.y, a * v.z};
}
V operator+(V a, V b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
LD dot(V a, V b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
V cross(V a, V b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
V unit(V a) {
  return (1 / std::sqrt(dot(a, a))) * a;
}
/// Duff et al. 2017: the first tangent of the orthonormal basis of d (outputs.h's frame).
V reference_x(V d) {
  const LD sign = std::copysign(LD(1), d.z), a = -1 / (sign + d.z), b = d.x * d.y * a;
  return {1 + sign * d.x * d.x * a, sign * b, -sign * d.x};
}
struct Field {
  C x, y, z;
};
Field operator*(C a, V v) {
  return {a * v.x, a * v.y, a * v.z};
}
Field operator+(Field a, Field b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
C dot(Field e, V v) {
  return e.x * v.x + e.y * v.y + e.z * v.z;
}
std::array<LD, 4> stokes(C ex, C ey) {
  const C c = std::conj(ex) * ey;
  return {std::norm(ex) + std::norm(ey), std::norm(ex) - std::norm(ey), 2 * c.real(), 2 * c.imag()};
}
struct Expected {
  std::array<LD, 4> r, t;
};
/// The field Ex x + Ey y of the incident ray (its frame), split into s and p, each multiplied by
/// its Fresnel amplitude (ct = i kappa under TIR, the root std::sqrt gives), recombined in the
/// outgoing rays' s/p axes and projected on their frames; T's power weighted by ct/(eta ci).
Expected jones(V i, V n, LD eta1, LD eta2, C ex, C ey) {
  const V d = unit(i);
  const bool leaving = dot(d, n) > 0;
  const V nn = leaving ? LD(-1) * n : n;
  const LD eta = leaving ? eta2 / eta1 : eta1 / eta2;
  const LD ci = -dot(d, nn);
  const V x_in = reference_x(d), y_in = cross(d, x_in);
  const Field e = ex * x_in + ey * y_in;
  V s = cross(nn, d);
  s = dot(s, s) <= 1e-30L ? x_in : unit(s);
  const C es = dot(e, s), ep = dot(e, cross(d, s));
  const C ct = std::sqrt(C(1 - eta * eta * (1 - ci * ci)));
  const C rs = (eta * ci - ct) / (eta * ci + ct), rp = (ci - eta * ct) / (ci + eta * ct);
  const C ts = 2 * eta * ci / (eta * ci + ct), tp = 2 * eta * ci / (ci + eta * ct);
  Expected x{};
  const V dr = d + (2 * ci) * nn, xr = reference_x(dr);
  const Field er = (rs * es) * s + (rp * ep) * cross(dr, s);
  x.r = stokes(dot(er, xr), dot(er, cross(dr, xr)));
  if (ct.imag() == 0) {
    const V dt = unit(eta * d + (eta * ci - ct.real()) * nn), xt = reference_x(dt);
    const Field et = (ts * es) * s + (tp * ep) * cross(dt, s);
    x.t = stokes(dot(et, xt), dot(et, cross(dt, xt)));
    for (LD& v : x.t) v *= ct.real() / (eta * ci);
  }
  return x;
}

/// Rays at random orientations (random N, random azimuth of the plane of incidence), at angles
/// of incidence 0 .. 89.9 degrees from both sides (from the glass: TIR past 41.8 degrees), each
/// with a random fully polarised state Ex, Ey, and a set of unpolarised ones.
struct Sample {
  Rays rays;
  std::vector<std::pair<C, C>> fields;  // empty pair for the unpolarised rays
  std::vector<bool> unpolarised;
};
Sample sample(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  Sample s;
  for (int k = 0; k <= 1800; ++k) {
    const double th = (k % 900) * 0.1 * std::numbers::pi / 180;
    const bool leaving = k >= 900 || k == 1800;
    const Vec3<double> n = random_unit(rng);
    Vec3<double> t = random_unit(rng);
    const double tn = t.x * n.x + t.y * n.y + t.z * n.z;
    t = {t.x - tn * n.x, t.y - tn * n.y, t.z - tn * n.z};
    const double tl = std::sqrt(t.x * t.x + t.y * t.y + t.z * t.z);
    const double c = leaving ? std::cos(th) : -std::cos(th);
    const Vec3<double> i{std::sin(th) * t.x / tl + c * n.x, std::sin(th) * t.y / tl + c * n.y,
                         std::sin(th) * t.z / tl + c * n.z};
    for (int polarised = 0; polarised < 2; ++polarised) {
      const C ex(2 * uniform01(rng) - 1, 2 * uniform01(rng) - 1),
          ey(2 * uniform01(rng) - 1, 2 * uniform01(rng) - 1);
      const std::array<LD, 4> st = polarised ? stokes(ex, ey) : std::array<LD, 4>{1, 0, 0, 0};
      s.rays.add(i, n, {double(st[0]), double(st[1]), double(st[2]), double(st[3])});
      s.fields.push_back({ex, ey});
      s.unpolarised.push_back(!polarised);
    }
  }
  return s;
}

template <class Real>
V as_v(const std::vector<double>& v, std::size_t k) {
  return {LD(Real(v[3 * k])), LD(Real(v[3 * k + 1])), LD(Real(v[3 * k + 2]))};
}

struct Tier {
  Precision precision;
  double jones_error;  // the largest |S_kernel - S_jones| / S0_in the tier achieves
  double dop_excess;   // the largest degree of polarisation - 1
};
class PolarisationTiers : public ::testing::TestWithParam<Tier> {};

TEST_P(PolarisationTiers, MuellerMatricesMatchJonesCalculusAndKeepThePhysics) {
  const Tier tier = GetParam();
  if (needs_fp64(tier.precision) && !engine().device().fp64) GTEST_SKIP() << "no fp64";
  TraceOptions options;
  options.precision = tier.precision;
  SceneTracer tracer(engine(), glass_scene(true), options);
  const Sample s = sample(test_seed(1616));
  double worst = 0, excess = -1, energy = 0;
  int tir = 0;
  auto check = [&](const auto& t, auto zero) {
    using Real = decltype(zero);
    for (std::size_t k = 0; k < s.rays.size(); ++k) {
      const V i = as_v<Real>(s.rays.incident, k), n = as_v<Real>(s.rays.normal, k);
      Expected x;
      if (s.unpolarised[k]) {
        // Unpolarised: the mean of two orthogonal states.
        const Expected a = jones(i, n, 1, kGlass, 1, 0), b = jones(i, n, 1, kGlass, 0, 1);
        for (int c = 0; c < 4; ++c) {
          x.r[c] = (a.r[c] + b.r[c]) / 2;
          x.t[c] = (a.t[c] + b.t[c]) / 2;
        }
      } else {
        x = jones(i, n, 1, kGlass, s.fields[k].first, s.fields[k].second);
      }
      const double s0 = s.rays.stokes[0][k];
      for (int c = 0; c < 4; ++c) {
        worst = std::max({worst, double(std::abs(t.r(c)[k] - x.r[c]) / s0),
                          double(std::abs(t.t(c)[k] - x.t[c]) / s0)});
      }
      auto dop_excess = [&](auto get) {
        const double q = get(1), u = get(2), v = get(3), i0 = get(0);
        return i0 > 0 ? std::sqrt(q * q + u * u + v * v) / i0 - 1 : -1;
      };
      excess = std::max({excess, dop_excess([&](int c) { return double(t.r(c)[k]); }),
                         dop_excess([&](int c) { return double(t.t(c)[k]); })});
      // A lossless interface: S0 of R and of T add up to S0 in; R's S0 is the unpolarised
      // reflectance for unpolarised light.
      energy = std::max(energy, std::abs(double(t.r(0)[k]) + double(t.t(0)[k]) - s0) / s0);
      if (s.unpolarised[k])
        energy = std::max(energy, std::abs(double(t.r(0)[k]) - double(t.values.reflectance[k])));
      if (t.status[k] == 1) {
        ++tir;
        for (int c = 0; c < 4; ++c) EXPECT_EQ(t.t(c)[k], 0) << "no T under TIR, ray " << k;
      }
    }
  };
  if (stores_double(tier.precision))
    check(trace<double>(tracer, s.rays), 0.0);
  else
    check(trace<float>(tracer, s.rays), 0.0f);
  EXPECT_GT(tir, 800) << "the sample must reach past the critical angle";
  EXPECT_LE(worst, tier.jones_error);
  EXPECT_LE(excess, tier.dop_excess);
  EXPECT_LE(energy, tier.jones_error);
  RecordProperty("max_error", scientific(worst));
  RecordProperty("dop_excess", scientific(excess));
  RecordProperty("energy_error", scientific(energy));
}

INSTANTIATE_TEST_SUITE_P(Polarisation, PolarisationTiers,
                         // Measured (seed 1616): float 1.34e-5 against Jones calculus (near
                         // the critical angle, where cos(theta_t) = sqrt(k) turns rounding of k
                         // into sqrt(eps)-sized errors), 8.6e-6 energy, degree of polarisation
                         // 1 + 3.5e-6; double 1.23e-14, 1.92e-14 energy, 1 + 1.11e-14.
                         ::testing::Values(Tier{Precision::float32, 1.5e-5, 4e-6},
                                           Tier{Precision::float64, 2.5e-14, 1.5e-14}),
                         [](const ::testing::TestParamInfo<Tier>& p) {
                           std::string s(to_string(p.param.precision));
                           for (char& c : s)
                             if (c == '-') c = '_';
                           return s;
                         });

TEST(Polarisation, BrewsterReflectionIsFullySPolarised) {
  // Unpolarised light from vacuum onto glass at tan(theta_B) = 1.5: R_p = 0, so the reflected
  // light is linearly polarised along s = N x d (here +y), whatever the frame.
  const double tb = std::atan(kGlass);
  for (Precision p : {Precision::float32, Precision::float64}) {
    if (needs_fp64(p) && !engine().device().fp64) continue;
    TraceOptions options;
    options.precision = p;
    SceneTracer tracer(engine(), glass_scene(false), options);
    Rays rays;
    rays.add({std::sin(tb), 0, -std::cos(tb)}, {0, 0, 1}, {1, 0, 0, 0});
    auto check = [&](const auto& t) {
      const double s0 = t.r(0)[0], q = t.r(1)[0], u = t.r(2)[0], v = t.r(3)[0];
      const double dop = std::sqrt(q * q + u * u + v * v) / s0;
      // The direction of the linear polarisation in R's frame, against s = +y.
      const V dr = {LD(std::sin(tb)), 0, LD(std::cos(tb))};
      const V xr = reference_x(dr), yr = cross(dr, xr);
      const double psi = std::atan2(u, q) / 2;
      const V e = LD(std::cos(psi)) * xr + LD(std::sin(psi)) * yr;
      RecordProperty(std::string("dop_") + std::string(to_string(p)), scientific(dop - 1));
      const double tol = p == Precision::float64 ? 1e-15 : 3e-7;
      EXPECT_NEAR(dop, 1, tol) << to_string(p);
      EXPECT_NEAR(std::abs(double(e.y)), 1, tol) << to_string(p);
      EXPECT_NEAR(v, 0, tol * s0) << "no circular part";
      // S0 = R_s / 2 of unpolarised light (R_p = 0).
      const double rs =
          std::pow((std::cos(tb) - kGlass * std::sqrt(1 - std::pow(std::sin(tb) / kGlass, 2))) /
                       (std::cos(tb) + kGlass * std::sqrt(1 - std::pow(std::sin(tb) / kGlass, 2))),
                   2);
      EXPECT_NEAR(s0, rs / 2, tol) << to_string(p);
    };
    if (p == Precision::float64)
      check(trace<double>(tracer, rays));
    else
      check(trace<float>(tracer, rays));
  }
}

template <class Real>
void expect_same(const std::vector<Real>& a, const std::vector<Real>& b, const char* what) {
  if (a.empty() || b.empty()) return;
  ASSERT_EQ(a.size(), b.size()) << what;
  using Bits = std::conditional_t<sizeof(Real) == 4, std::uint32_t, std::uint64_t>;
  for (std::size_t k = 0; k < a.size(); ++k)
    ASSERT_EQ(std::bit_cast<Bits>(a[k]), std::bit_cast<Bits>(b[k])) << what << " element " << k;
}

TEST(Polarisation, SpecialisedKernelIsBitIdenticalToEverythingOn) {
  const Sample s = sample(test_seed(16));
  for (Precision p : {Precision::float32, Precision::float64})
    for (int lanes : {1, 16}) {
      if (needs_fp64(p) && !engine().device().fp64) continue;
      SCOPED_TRACE(std::string(to_string(p)) + " x" + std::to_string(lanes));
      TraceOptions options;
      options.precision = p;
      options.rays_per_item = lanes;
      SceneTracer special(engine(), glass_scene(false), options);
      SceneTracer all = SceneTracer::everything_on(engine(), glass_scene(false), options);
      EXPECT_TRUE(all.config().polarisation);
      EXPECT_NE(special.config().key(), all.config().key());
      auto compare = [&](const auto& a, const auto& b) {
        for (int c = 0; c < 4; ++c) {
          expect_same(a.r(c), b.r(c), "stokes_reflected");
          expect_same(a.t(c), b.t(c), "stokes_transmitted");
        }
      };
      if (p == Precision::float64)
        compare(trace<double>(special, s.rays), trace<double>(all, s.rays));
      else
        compare(trace<float>(special, s.rays), trace<float>(all, s.rays));
    }
}

TEST(Polarisation, NoPolarisationNoCode) {
  SceneTracer plain(
      engine(), scene::Builder("glass").interface("a", "air", "N-BK7").output("status").build());
  const KernelConfig c = plain.config();
  EXPECT_FALSE(c.polarisation);
  const std::string source = batch_program_source(c);
  // (trace.cl calls it too, inside #if REFRACT_POLARISATION, which the preprocessor drops.)
  EXPECT_EQ(source.find("#line 1 \"polarisation.cl\""), std::string::npos);
  SceneTracer polarised(engine(), glass_scene(false));
  EXPECT_TRUE(polarised.config().polarisation);
  EXPECT_NE(batch_program_source(polarised.config()).find("#line 1 \"polarisation.cl\""),
            std::string::npos);
}

TEST(Polarisation, ExplainSaysWhyAndErrorsNameWhatIsMissing) {
  const effects::Explained x = effects::analyse(glass_scene(false));
  EXPECT_TRUE(x.effects.polarisation);
  EXPECT_NE(x.reason("polarisation").find("Mueller"), std::string::npos);
  EXPECT_EQ(effects::value_of(x.effects, "polarisation"), "on");
  const effects::Explained none = effects::analyse(
      scene::Builder("glass").interface("a", "air", "N-BK7").output("status").build());
  EXPECT_FALSE(none.effects.polarisation);
  // Conductors and coatings have complex amplitudes the Mueller matrices here do not carry.
  try {
    (void)scene::Builder("gold")
        .interface("mirror", "vacuum", "gold")
        .output("stokes_reflected_s0")
        .build();
    ADD_FAILURE() << "a conductor with a Stokes output was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bare dielectric interfaces; this one is a conductor"),
              std::string::npos)
        << e.what();
  }
  // Missing Stokes inputs are named.
  SceneTracer tracer(engine(), glass_scene(false));
  Rays rays;
  rays.add({0, 0, -1}, {0, 0, 1}, {1, 0, 0, 0});
  const std::vector<float> i(rays.incident.begin(), rays.incident.end()),
      n(rays.normal.begin(), rays.normal.end());
  std::vector<float> r0(1), r1(1), r2(1), r3(1), t0(1), t1(1), t2(1), t3(1);
  SceneRays<float> in;
  in.incident = i;
  in.normal = n;
  SceneResults<float> out;
  out.stokes_reflected_s0 = r0;
  out.stokes_reflected_s1 = r1;
  out.stokes_reflected_s2 = r2;
  out.stokes_reflected_s3 = r3;
  out.stokes_transmitted_s0 = t0;
  out.stokes_transmitted_s1 = t1;
  out.stokes_transmitted_s2 = t2;
  out.stokes_transmitted_s3 = t3;
  try {
    tracer.trace(in, out);
    ADD_FAILURE() << "no error for missing Stokes inputs";
  } catch (const ArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("stokes_s0 is missing"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace refract::test
