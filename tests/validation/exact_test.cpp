// Tests of the exact reference (exact::refract) and of the metrics built on it. Expected values
// come from geometry, from Snell's law with angles in __float128 (an independent derivation), or
// from integer arithmetic (__int128) on the inputs' exact binary values; never from the code under
// test.
#include "refract/exact.hpp"

#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "refract/hard_cases.hpp"
#include "refract/metrics.hpp"
#include "refract/real_math.hpp"
#include "refract/reference.hpp"

namespace {

using refract::Status;
using refract::Vec3;
namespace exact = refract::exact;
namespace metrics = refract::metrics;
namespace math = refract::math;
using Q = __float128;
using I128 = __int128;

Q angle_between(const Vec3<Q>& a, const Vec3<Q>& b) {
  return math::atan2(math::length(cross(a, b)), dot(a, b));
}

class Rand {
 public:
  explicit Rand(std::uint64_t seed) : g_(seed) {}
  double uniform(double lo, double hi) {
    return lo + (hi - lo) * static_cast<double>(g_() >> 11) * 0x1p-53;
  }
  Vec3<double> unit() {
    for (;;) {
      const Vec3<double> v{uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)};
      const double r2 = dot(v, v);
      if (r2 > 1e-2 && r2 <= 1) return v / std::sqrt(r2);
    }
  }
  bool coin() { return (g_() >> 63) != 0; }
  double sign() { return coin() ? -1.0 : 1.0; }

 private:
  std::mt19937_64 g_;
};

/// x * 2^54 as an integer: exact for the test inputs, which are multiples of 2^-54 below 2.
I128 scaled(double x) {
  const double s = std::ldexp(x, 54);
  if (s != std::trunc(s) || std::fabs(s) >= 0x1p62) throw std::logic_error("input not on grid");
  return static_cast<I128>(static_cast<std::int64_t>(s));
}

int sign_of(I128 x) {
  return x > 0 ? 1 : (x < 0 ? -1 : 0);
}

// ------------------------------------------------------------------ exact::refract

TEST(ExactRefract, AgreesWithSnellInQuadPrecision) {
  // Two independent derivations (exact-decided trig-free algebra vs angles in __float128) on
  // random rays: non-unit I and N, both sides, relative indices 0.25 .. 4.
  Rand rng(1);
  const double indices[] = {1.0, 1.0001, 1.333, 1.5, 2.417, 4.0};
  int compared = 0;
  for (int k = 0; k < 3000; ++k) {
    const Vec3<double> incident = rng.unit() * rng.uniform(0.5, 2);
    const Vec3<double> normal = rng.unit() * rng.uniform(0.9, 1.1);
    const double eta1 = indices[k % 6], eta2 = indices[(k / 6) % 6];
    const exact::Refraction ex = exact::refract(incident, normal, eta1, eta2);
    const auto sn = refract::reference::snell(incident.as<Q>(), normal.as<Q>(), Q(eta1), Q(eta2));
    if (std::fabs(ex.cos2_theta_t) < 1e-20) continue;  // TIR flag ill-posed for snell
    ASSERT_EQ(ex.status, sn.status) << "ray " << k << " cos2 " << ex.cos2_theta_t;
    EXPECT_LE(angle_between(ex.reflected, sn.reflected), Q(1e-30)) << "ray " << k;
    EXPECT_LE(math::fabs(math::length(ex.reflected) - 1), Q(1e-32));
    EXPECT_EQ(ex.leaving, dot(incident, normal) > 0);
    if (ex.status != Status::refracted) {
      EXPECT_EQ(ex.transmitted, (Vec3<Q>{}));
      continue;
    }
    ++compared;
    // snell's asin costs it u tan(theta2); the exact reference is at ~1e-34 everywhere.
    const Q tolerance = Q(1e-25) * (1 + Q(ex.tau));
    EXPECT_LE(angle_between(ex.transmitted, sn.transmitted), tolerance) << "ray " << k;
    EXPECT_LE(math::fabs(ex.cos_theta_t - sn.cos_theta_t), tolerance) << "ray " << k;
    EXPECT_LE(math::fabs(math::length(ex.transmitted) - 1), Q(1e-32));
    // T continues to the far side of the surface.
    const Vec3<Q> n_o = ex.leaving ? -normal.as<Q>() : normal.as<Q>();
    EXPECT_LT(dot(ex.transmitted, n_o), 0);
    EXPECT_NEAR(ex.eta, ex.leaving ? eta2 / eta1 : eta1 / eta2, 1e-15);
  }
  EXPECT_GT(compared, 1000);
}

TEST(ExactRefract, AgreesWithSnellOnEveryHardFamily) {
  // The same cross-check on the hard cases (grazing to 0, subnormal, 1e20 ratios, thin air,
  // non-unit I...), where a shared blind spot of the two references would hurt most.
  namespace hc = refract::hard_cases;
  int compared = 0;
  for (const hc::Storage storage : {hc::Storage::float32, hc::Storage::float64}) {
    for (const hc::Family& f : hc::all_families(24, 77, storage)) {
      for (const hc::Batch& b : f.batches) {
        for (std::size_t r = 0; r < b.incident.size(); ++r) {
          const exact::Refraction ex = exact::refract(b.incident[r], b.normal[r], b.eta1, b.eta2);
          const auto sn = refract::reference::snell(b.incident[r].as<Q>(), b.normal[r].as<Q>(),
                                                    Q(b.eta1), Q(b.eta2));
          if (ex.status == Status::invalid_input) {
            EXPECT_EQ(sn.status, Status::invalid_input) << b.label;
            continue;
          }
          if (std::fabs(ex.cos2_theta_t) < 1e-25) continue;
          // Snell's reference orients with the dot product of the NORMALISED vectors in 113
          // bits; on "grazing-rotated"'s off-axis normals (no product exact, I·N = 0 or
          // ~2^-110) that rounding decides the side, so only the exact reference can.
          if (f.name == "grazing-rotated" && ex.cos_theta_i < Q(1e-30)) continue;
          ASSERT_EQ(ex.status, sn.status) << b.label << " ray " << r;
          EXPECT_LE(angle_between(ex.reflected, sn.reflected), Q(1e-30)) << b.label;
          if (ex.status != Status::refracted) continue;
          ++compared;
          EXPECT_LE(angle_between(ex.transmitted, sn.transmitted), Q(1e-25) * (1 + Q(ex.tau)))
              << b.label << " ray " << r;
        }
      }
    }
  }
  EXPECT_GT(compared, 2000);
}

TEST(ExactRefract, CriticalAngleFlaggedOnlyBeyondIt) {
  // eta1 = 1.5 into eta2 = 1.0: theta_c = asin(1/1.5) = 41.8103149 degrees.
  const long double pi = std::numbers::pi_v<long double>;
  const long double theta_c = std::asin(1.0L / 1.5L);
  ASSERT_NEAR(double(theta_c * 180 / pi), 41.8103149, 1e-7);
  Rand rng(2);
  for (int k = 0; k < 20; ++k) {
    const Vec3<double> n = k == 0 ? Vec3<double>{0, 0, 1} : rng.unit();
    Vec3<double> t = rng.unit();
    t = refract::normalize(t - n * dot(t, n));
    for (const long double delta_deg : {-1e-6L, 1e-6L}) {
      const long double theta = theta_c + delta_deg * pi / 180;
      const Status expected = delta_deg < 0 ? Status::refracted : Status::total_internal_reflection;
      for (const bool leaving : {false, true}) {
        const Vec3<double> incident =
            n * double(leaving ? std::cos(theta) : -std::cos(theta)) + t * double(std::sin(theta));
        const exact::Refraction ex =
            leaving ? exact::refract(incident, n, 1.0, 1.5) : exact::refract(incident, n, 1.5, 1.0);
        EXPECT_EQ(ex.status, expected) << "delta " << double(delta_deg) << " leaving " << leaving;
        EXPECT_EQ(ex.leaving, leaving);
        // |cos^2(theta2)| = 2 eta^2 sin cos |delta| to first order: 3.9e-8.
        EXPECT_NEAR(std::fabs(ex.cos2_theta_t), 3.89e-8, 0.05e-8);
        EXPECT_EQ(std::signbit(ex.cos2_theta_t), delta_deg > 0);
      }
    }
  }
}

/// Integer check of the TIR decision for N = (0, 0, 1), eta_i = 2, eta_t = 1:
/// D = eta_t^2 |I|^2 - eta_i^2 |I x N|^2 = z^2 - 3 (x^2 + y^2), times 2^108.
I128 decision_times_2_108(const Vec3<double>& incident) {
  const I128 x = scaled(incident.x), y = scaled(incident.y), z = scaled(incident.z);
  return z * z - 3 * (x * x + y * y);
}

/// Incident rays a few ulp from the critical angle of eta = 2 (30 degrees), components on the
/// 2^-54 grid so that decision_times_2_108() is exact.
std::vector<Vec3<double>> near_critical_rays(int count, std::uint64_t seed) {
  Rand rng(seed);
  std::vector<Vec3<double>> rays;
  while (static_cast<int>(rays.size()) < count) {
    const double x = rng.uniform(0.25, 0.5), y = rng.uniform(0.25, 0.5);
    const double z0 = std::sqrt(3 * (x * x + y * y));
    double z = z0;
    const int steps = static_cast<int>(rays.size() % 9) - 4;  // -4 .. 4 ulp from z0
    for (int s = 0; s < std::abs(steps); ++s) z = std::nextafter(z, steps > 0 ? 2.0 : 0.0);
    rays.push_back({x, y, -z});
  }
  return rays;
}

TEST(ExactRefract, TirDecisionExactWhereDoubleArithmeticFails) {
  // cos^2(theta2) of order 1e-16: the decision polynomial in double rounds its two ~1.5-sized
  // terms and gets the sign wrong or zero for a good fraction of these rays; MPFR must not.
  const Vec3<double> n{0, 0, 1};
  int double_polynomial_wrong = 0, heckbert_double_wrong = 0, checked = 0;
  for (const Vec3<double>& incident : near_critical_rays(900, 3)) {
    const I128 truth = decision_times_2_108(incident);
    ASSERT_NE(truth, 0);  // z^2 = 3 (x^2 + y^2) has no non-zero integer solution
    ++checked;
    const Status expected = truth > 0 ? Status::refracted : Status::total_internal_reflection;

    const exact::Refraction ex = exact::refract(incident, n, 2.0, 1.0);
    ASSERT_EQ(ex.status, expected) << "D*2^108 = " << double(truth);
    ASSERT_EQ(sign_of(truth), ex.cos2_theta_t > 0 ? 1 : -1);
    // The value too: cos^2 = D / |I|^2, both integers exactly convertible to __float128.
    const I128 x = scaled(incident.x), y = scaled(incident.y), z = scaled(incident.z);
    const Q cos2 = Q(truth) / Q(x * x + y * y + z * z);
    EXPECT_LE(std::fabs(ex.cos2_theta_t - double(cos2)), 2 * DBL_EPSILON * std::fabs(double(cos2)));

    // What double arithmetic makes of it.
    const Vec3<double> c = cross(incident, n);
    const double d_double = 1.0 * dot(incident, incident) * dot(n, n) - 4.0 * dot(c, c);
    if ((d_double > 0) != (truth > 0) || d_double == 0) ++double_polynomial_wrong;
    const auto h = refract::reference::heckbert(refract::normalize(incident), n, 2.0, 1.0);
    if (h.status != expected) ++heckbert_double_wrong;
  }
  std::printf(
      "[          ] %d rays within 4 ulp of critical: double decision polynomial wrong %d, "
      "textbook Heckbert in double wrong %d, exact wrong 0\n",
      checked, double_polynomial_wrong, heckbert_double_wrong);
  EXPECT_GT(double_polynomial_wrong, 0);
  EXPECT_GT(heckbert_double_wrong, 0);
}

TEST(ExactRefract, NearCriticalDirectionMatchesIntegerAlgebra) {
  // T = eta (x, y, 0)/|I| - sqrt(cos^2) (0, 0, 1) for N = z, with cos^2 from the integer
  // decision: the exact reference must be accurate to ~1e-33 even where cos(theta2) ~ 1e-8.
  const Vec3<double> n{0, 0, 1};
  for (const Vec3<double>& incident : near_critical_rays(300, 4)) {
    const exact::Refraction ex = exact::refract(incident, n, 2.0, 1.0);
    if (ex.status != Status::refracted) continue;
    const I128 x = scaled(incident.x), y = scaled(incident.y), z = scaled(incident.z);
    const Q len2 = Q(x * x + y * y + z * z);
    const Q cos_t = math::sqrt(Q(decision_times_2_108(incident)) / len2);
    const Q len = math::sqrt(len2);
    const Vec3<Q> expected{2 * Q(x) / len, 2 * Q(y) / len, -cos_t};
    EXPECT_LE(math::fabs(ex.cos_theta_t - cos_t), Q(1e-30) * cos_t);
    EXPECT_LE(math::length(ex.transmitted - expected), Q(1e-33));
    EXPECT_GT(ex.kappa, 1e6);  // ill-conditioned here: that is the point
  }
}

TEST(ExactRefract, OrientationSignExactWhereDoubleFails) {
  // I·N = a few ulp: the rounded double dot product gets its sign wrong for some rays; the exact
  // orientation (and exact::dot_sign) must not.
  Rand rng(5);
  int double_wrong = 0, checked = 0;
  while (checked < 2000) {
    const Vec3<double> n0{rng.sign() * rng.uniform(0.5, 1), rng.sign() * rng.uniform(0.5, 1),
                          rng.sign() * rng.uniform(0.5, 1)};
    const Vec3<double> n = refract::normalize(n0);  // components >= 0.29: on the 2^-54 grid
    const double ix = rng.sign() * rng.uniform(0.25, 1), iy = rng.sign() * rng.uniform(0.25, 1);
    double iz = -(ix * n.x + iy * n.y) / n.z;
    if (std::fabs(iz) < 0.25 || std::fabs(iz) >= 2) continue;
    const int steps = checked % 5 - 2;
    for (int s = 0; s < std::abs(steps); ++s) iz = std::nextafter(iz, steps > 0 ? 4.0 : -4.0);
    const Vec3<double> incident{ix, iy, iz};
    const I128 truth =
        scaled(ix) * scaled(n.x) + scaled(iy) * scaled(n.y) + scaled(iz) * scaled(n.z);
    ++checked;
    ASSERT_EQ(exact::dot_sign(incident, n), sign_of(truth));
    const exact::Refraction ex = exact::refract(incident, n, 1.0, 1.5);
    ASSERT_EQ(ex.leaving, truth > 0);
    if (sign_of(truth) != (dot(incident, n) > 0 ? 1 : (dot(incident, n) < 0 ? -1 : 0)))
      ++double_wrong;
  }
  std::printf("[          ] %d rays with I·N within 2 ulp of 0: double dot sign wrong %d\n",
              checked, double_wrong);
  EXPECT_GT(double_wrong, 0);
}

TEST(ExactRefract, ExponentSpanBeyondFixedPrecision) {
  // a·b = 2^1000 + 2^-600 - 2^1000 = 2^-600: double says 0, a 512-bit sum would too.
  const Vec3<double> a{0x1p500, 1, 0x1p500}, b{0x1p500, 0x1p-600, -0x1p500};
  EXPECT_EQ(dot(a, b), 0.0);
  EXPECT_EQ(exact::dot_sign(a, b), 1);
  EXPECT_EQ(exact::dot_sign(a, -b), -1);
  // A ray grazing by 2^-1000, leaving, with components 2^1000 apart.
  const Vec3<double> incident{1, 0x1p-1000, 0}, normal{0, 1, 0};
  const exact::Refraction ex = exact::refract(incident, normal, 1.0, 1.0);
  EXPECT_TRUE(ex.leaving);
  EXPECT_EQ(ex.status, Status::refracted);
  EXPECT_EQ(ex.cos_theta_i, Q(0x1p-1000));
  EXPECT_LE(angle_between(ex.transmitted, incident.as<Q>()), Q(1e-33));
}

TEST(ExactRefract, EqualIndicesTransmitUnchanged) {
  // eta = 1: T = I_hat exactly in the maths, grazing and exactly tangent rays included.
  Rand rng(6);
  std::vector<Vec3<double>> normals, incidents;
  for (int k = 0; k < 300; ++k) {
    normals.push_back(rng.unit());
    incidents.push_back(rng.unit() * rng.uniform(0.1, 10));
  }
  normals.push_back({0, 0, 1});
  incidents.push_back({1, 0, 0});  // I·N = 0 exactly
  normals.push_back({0, 0, 1});
  incidents.push_back({1, 0, -1e-300});
  normals.push_back({0, 0, 1});
  incidents.push_back({1, 0, 1e-300});
  for (const double eta : {1.0, 1.5, 1e20}) {
    for (std::size_t k = 0; k < normals.size(); ++k) {
      const exact::Refraction ex = exact::refract(incidents[k], normals[k], eta, eta);
      ASSERT_EQ(ex.status, Status::refracted);
      const Vec3<Q> i_hat = math::normalize(incidents[k].as<Q>());
      EXPECT_LE(math::length(ex.transmitted - i_hat), Q(1e-33)) << k;
      EXPECT_EQ(ex.eta, 1.0);
      EXPECT_LE(math::fabs(ex.cos_theta_t - ex.cos_theta_i), Q(1e-33));
    }
  }
  const exact::Refraction tangent = exact::refract({1, 0, 0}, {0, 0, 1}, 1.0, 1.0);
  EXPECT_EQ(tangent.cos2_theta_t, 0.0);  // exactly critical
  EXPECT_FALSE(std::signbit(tangent.cos2_theta_t));
  EXPECT_EQ(tangent.kappa, std::numeric_limits<double>::infinity());
}

TEST(ExactRefract, TangentRayCountsAsEntering) {
  // I·N = 0 exactly: the ray is taken as coming from medium 1 (N_o = N, eta = eta1/eta2).
  const Vec3<double> tangent{1, 0, 0}, n{0, 0, 1};
  const exact::Refraction into_glass = exact::refract(tangent, n, 1.0, 1.5);
  EXPECT_FALSE(into_glass.leaving);
  EXPECT_EQ(into_glass.status, Status::refracted);
  EXPECT_NEAR(double(into_glass.transmitted.x), 1 / 1.5, 1e-16);
  EXPECT_LT(into_glass.transmitted.z, 0);
  const exact::Refraction out_of_glass = exact::refract(tangent, n, 1.5, 1.0);
  EXPECT_FALSE(out_of_glass.leaving);
  EXPECT_EQ(out_of_glass.status, Status::total_internal_reflection);
}

TEST(ExactRefract, KnownAngleValues) {
  // theta1 = 30 degrees, 1.0 -> 1.5: sin(theta2) = 1/3, cos(theta2) = sqrt(8)/3,
  // kappa = (2/3) cos30 / cos(theta2) = sqrt(3/8), tau = 1/sqrt(8).
  const Vec3<double> incident{0.5, 0, -std::sqrt(3.0) / 2}, n{0, 0, 1};
  const exact::Refraction ex = exact::refract(incident, n, 1.0, 1.5);
  ASSERT_EQ(ex.status, Status::refracted);
  EXPECT_FALSE(ex.leaving);
  EXPECT_NEAR(double(ex.transmitted.x), 1.0 / 3, 1e-15);
  EXPECT_EQ(ex.transmitted.y, 0);
  EXPECT_NEAR(double(ex.transmitted.z), -std::sqrt(8.0) / 3, 1e-15);
  EXPECT_NEAR(double(ex.reflected.x), 0.5, 1e-15);
  EXPECT_NEAR(double(ex.reflected.z), std::sqrt(3.0) / 2, 1e-15);
  EXPECT_NEAR(double(ex.cos_theta_i), std::sqrt(3.0) / 2, 1e-15);
  EXPECT_NEAR(double(ex.cos_theta_t), std::sqrt(8.0) / 3, 1e-15);
  EXPECT_NEAR(ex.cos2_theta_t, 8.0 / 9, 1e-15);
  EXPECT_NEAR(ex.kappa, std::sqrt(3.0 / 8), 1e-15);
  EXPECT_NEAR(ex.tau, 1 / std::sqrt(8.0), 1e-15);
  EXPECT_NEAR(ex.eta, 1 / 1.5, 1e-16);
  EXPECT_EQ(ex.eta_incident, 1.0);
  EXPECT_EQ(ex.eta_transmitted, 1.5);

  // Normal incidence: T = -N, kappa = eta, tau = 0.
  const exact::Refraction normal_inc = exact::refract({0, 0, -3}, n, 1.0, 1.5);
  EXPECT_EQ(normal_inc.transmitted, (Vec3<Q>{0, 0, -1}));
  EXPECT_EQ(normal_inc.reflected, (Vec3<Q>{0, 0, 1}));
  EXPECT_EQ(normal_inc.tau, 0.0);
  EXPECT_NEAR(normal_inc.kappa, 1 / 1.5, 1e-16);
  EXPECT_EQ(normal_inc.cos2_theta_t, 1.0);

  // Total internal reflection from inside glass at 60 degrees: T = 0, R valid, kappa = tau = inf.
  const Vec3<double> inside{std::sqrt(3.0) / 2, 0, 0.5};  // I·N > 0: from medium 2 (1.5)
  const exact::Refraction tir = exact::refract(inside, n, 1.0, 1.5);
  EXPECT_TRUE(tir.leaving);
  EXPECT_EQ(tir.status, Status::total_internal_reflection);
  EXPECT_EQ(tir.transmitted, (Vec3<Q>{}));
  EXPECT_NEAR(double(tir.reflected.z), -0.5, 1e-15);
  EXPECT_EQ(tir.cos_theta_t, 0);
  EXPECT_NEAR(tir.cos2_theta_t, 1 - 2.25 * 0.75, 1e-15);
  EXPECT_EQ(tir.kappa, std::numeric_limits<double>::infinity());
  EXPECT_EQ(tir.eta_incident, 1.5);
}

TEST(ExactRefract, InvalidInputAndBadArguments) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const Vec3<double> good_i{0.6, 0, -0.8}, good_n{0, 0, 1};
  for (const auto& [incident, normal] :
       std::vector<std::pair<Vec3<double>, Vec3<double>>>{{{nan, 0, -1}, good_n},
                                                          {{0, -inf, -1}, good_n},
                                                          {{0, 0, 0}, good_n},
                                                          {{-0.0, -0.0, -0.0}, good_n},
                                                          {good_i, {0, 0, inf}},
                                                          {good_i, {nan, nan, nan}},
                                                          {good_i, {0, 0, 0}}}) {
    const exact::Refraction ex = exact::refract(incident, normal, 1.0, 1.5);
    EXPECT_EQ(ex.status, Status::invalid_input);
    EXPECT_EQ(ex.transmitted, (Vec3<Q>{}));
    EXPECT_EQ(ex.reflected, (Vec3<Q>{}));
    EXPECT_TRUE(std::isnan(ex.cos2_theta_t));
  }
  const double tiny = std::numeric_limits<double>::denorm_min();
  EXPECT_EQ(exact::refract({0, 0, -tiny}, {0, 0, tiny}, 1.0, 1.5).status, Status::refracted);
  EXPECT_THROW(exact::refract(good_i, good_n, 0.0, 1.5), std::invalid_argument);
  EXPECT_THROW(exact::refract(good_i, good_n, 1.0, -1.0), std::invalid_argument);
  EXPECT_THROW(exact::refract(good_i, good_n, nan, 1.0), std::invalid_argument);
  EXPECT_THROW(exact::refract(good_i, good_n, 1.0, inf), std::invalid_argument);
  EXPECT_THROW(exact::dot_sign(good_i, {nan, 0, 0}), std::invalid_argument);
  const std::vector<Vec3<double>> two(2, good_i), one(1, good_n);
  EXPECT_THROW(exact::refract_all(two, one, 1.0, 1.5), std::invalid_argument);
  const auto all = exact::refract_all(two, std::vector<Vec3<double>>(2, good_n), 1.0, 1.5);
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[1].transmitted, exact::refract(good_i, good_n, 1.0, 1.5).transmitted);
}

// ------------------------------------------------------------------ metrics

Vec3<double> to_double(const Vec3<Q>& v) {
  return {double(v.x), double(v.y), double(v.z)};
}

TEST(ExactMetrics, AngleErrorOfAKnownRotation) {
  Rand rng(7);
  for (int k = 0; k < 100; ++k) {
    const Vec3<double> n = rng.unit(), incident = rng.unit();
    const exact::Refraction ex = exact::refract(incident, n, 1.0, 1.333);
    if (ex.status != Status::refracted) continue;
    // Rotate the exact T about an axis perpendicular to it, by a known angle.
    const Vec3<Q> t = ex.transmitted;
    const Vec3<Q> axis = math::normalize(cross(t, rng.unit().as<Q>()));
    EXPECT_LE(metrics::angle_error(to_double(t), ex), 2 * DBL_EPSILON);
    for (const double angle : {1e-12, 1e-9, 1e-6, 1e-3, 0.5}) {
      const Vec3<Q> rotated = t * cosq(Q(angle)) + cross(axis, t) * sinq(Q(angle));
      const double got = metrics::angle_error(to_double(rotated), ex);
      EXPECT_NEAR(got, angle, 2 * DBL_EPSILON + 1e-12 * angle);
      // Scale-free: T need not be unit.
      EXPECT_NEAR(metrics::angle_error(to_double(rotated * Q(0x1p40)), ex), got, 1e-20);
    }
  }
  const exact::Refraction tir = exact::refract({0.9, 0, 0.43588989435406733}, {0, 0, 1}, 1.0, 1.5);
  ASSERT_EQ(tir.status, Status::total_internal_reflection);
  EXPECT_TRUE(std::isnan(metrics::angle_error({0, 0, -1}, tir)));
}

TEST(ExactMetrics, SnellResidualOfExactResultIsRoundingOnly) {
  Rand rng(8);
  for (int k = 0; k < 300; ++k) {
    const Vec3<double> n = rng.unit(), incident = rng.unit() * rng.uniform(0.5, 2);
    const double eta1 = k % 2 ? 1.5 : 1.0, eta2 = k % 2 ? 1.0 : 1.5;
    const exact::Refraction ex = exact::refract(incident, n, eta1, eta2);
    if (ex.status != Status::refracted) continue;
    const Vec3<double> t = to_double(ex.transmitted);
    EXPECT_LE(metrics::snell_residual(t, incident, n, ex), 2 * DBL_EPSILON);
    EXPECT_EQ(metrics::snell_residual(t, incident, n, eta1, eta2),
              metrics::snell_residual(t, incident, n, ex));
    EXPECT_LE(metrics::unit_error(t), DBL_EPSILON);
    EXPECT_TRUE(metrics::side_ok(t, incident, n));
    // The exact refraction with a slightly wrong index leaves residual |d eta| sin(theta1).
    const exact::Refraction off = exact::refract(incident, n, eta1 * (1 + 1e-6), eta2);
    if (off.status != Status::refracted) continue;
    const Q d_eta =
        Q(off.eta_incident) / Q(off.eta_transmitted) - Q(ex.eta_incident) / Q(ex.eta_transmitted);
    const Q sin_i = math::sqrt(1 - ex.cos_theta_i * ex.cos_theta_i);
    EXPECT_NEAR(metrics::snell_residual(to_double(off.transmitted), incident, n, ex),
                double(math::fabs(d_eta) * sin_i), 1e-12 * double(sin_i) + 4 * DBL_EPSILON);
  }
}

TEST(ExactMetrics, UnitErrorAndSide) {
  EXPECT_EQ(metrics::unit_error({1, 0, 0}), 0.0);
  EXPECT_EQ(metrics::unit_error({0, 0, -(1 + 0x1p-40)}), 0x1p-40);
  EXPECT_NEAR(metrics::unit_error({0.6, 0.8, 0.0}), 0.0, 1e-16);
  EXPECT_TRUE(std::isnan(metrics::unit_error({NAN, 0, 0})));
  const Vec3<double> n{0, 0, 1}, entering{0.6, 0, -0.8}, leaving{0.6, 0, 0.8};
  EXPECT_TRUE(metrics::side_ok({0.4, 0, -0.9}, entering, n));
  EXPECT_FALSE(metrics::side_ok({0.4, 0, 0.9}, entering, n));
  EXPECT_TRUE(metrics::side_ok({0.9, 0, 0.4}, leaving, n));
  EXPECT_FALSE(metrics::side_ok({0.9, 0, -0.4}, leaving, n));
  EXPECT_TRUE(metrics::side_ok({1, 0, 0}, entering, n));    // along the surface: allowed
  EXPECT_TRUE(metrics::side_ok({0, 0, -1}, {1, 0, 0}, n));  // I·N = 0 counts as entering
  EXPECT_FALSE(metrics::side_ok({0, 0, 1}, {1, 0, 0}, n));
  EXPECT_FALSE(metrics::side_ok({NAN, 0, -1}, entering, n));
  // The side is decided exactly: T·N = 1 + 2^-80 - 1 is 0 in double but positive, the wrong side
  // for a ray with I·N = -1.4.
  const Vec3<double> odd_n{1, 0x1p-80, -1}, odd_t{1, 1, 1}, odd_i{-0.6, 0, 0.8};
  ASSERT_EQ(dot(odd_t, odd_n), 0.0);
  EXPECT_FALSE(metrics::side_ok(odd_t, odd_i, odd_n));
}

TEST(ExactMetrics, BatchStatisticsCountEachKindOfFailure) {
  // A batch near the critical angle (eta = 2, some rays in the band) plus one invalid ray, all
  // "computed" perfectly (exact T rounded to double), then damaged one ray at a time.
  std::vector<Vec3<double>> incident = near_critical_rays(60, 9), normal(60, {0, 0, 1});
  Rand rng(10);
  for (int k = 0; k < 40; ++k) {  // well-conditioned rays too
    Vec3<double> i = rng.unit();
    if (i.z > 0) i.z = -i.z;
    if (i.z > -0.95) {  // keep them far from critical (30 degrees for eta = 2)
      i = Vec3<double>{i.x * 0.1, i.y * 0.1, -1};
    }
    incident.push_back(i);
    normal.push_back({0, 0, 1});
  }
  incident.push_back({NAN, 0, -1});
  normal.push_back({0, 0, 1});
  const std::vector<exact::Refraction> ex = exact::refract_all(incident, normal, 2.0, 1.0);
  const std::size_t n = ex.size();
  std::vector<double> t(3 * n);
  std::vector<std::uint8_t> status(n);
  for (std::size_t k = 0; k < n; ++k) {
    const Vec3<double> d = to_double(ex[k].transmitted);
    t[3 * k] = d.x, t[3 * k + 1] = d.y, t[3 * k + 2] = d.z;
    status[k] = static_cast<std::uint8_t>(ex[k].status);
  }
  metrics::StatsConfig config{0x1p-53, 64 * 0x1p-53};
  const metrics::BatchStats clean =
      metrics::evaluate("near critical", t, status, incident, normal, ex, config);
  EXPECT_TRUE(clean.clean()) << metrics::summary(clean);
  EXPECT_EQ(clean.count, n);
  EXPECT_EQ(clean.invalid_expected, 1u);
  EXPECT_GT(clean.band_rays, 0u);
  EXPECT_GT(clean.tir_expected, 0u);
  EXPECT_GT(clean.refracted, 30u);
  EXPECT_LE(clean.max_angle_error_eps, 2.0);
  EXPECT_LE(clean.max_snell_residual_eps, 2.0);
  EXPECT_LE(clean.max_unit_error_eps, 2.0);
  EXPECT_NE(metrics::summary(clean).find("near critical"), std::string::npos);

  // Pick a well-conditioned refracted ray, a band ray, and the invalid one.
  std::size_t far = n, band = n;
  for (std::size_t k = 0; k < n; ++k) {
    if (ex[k].status == Status::refracted && std::fabs(ex[k].cos2_theta_t) > 0.1) far = k;
    if (ex[k].status == Status::refracted && std::fabs(ex[k].cos2_theta_t) <= config.tir_band)
      band = k;
  }
  ASSERT_LT(far, n);
  ASSERT_LT(band, n);
  const std::size_t invalid = n - 1;

  auto damaged = [&](auto change) {
    std::vector<double> t2 = t;
    std::vector<std::uint8_t> s2 = status;
    change(t2, s2);
    return metrics::evaluate("damaged", t2, s2, incident, normal, ex, config);
  };
  const auto tir_far = damaged([&](auto&, auto& s) { s[far] = 1; });
  EXPECT_EQ(tir_far.tir_misclassified, 1u);
  EXPECT_EQ(tir_far.band_mismatches, 0u);
  const auto tir_band = damaged([&](auto&, auto& s) { s[band] = 1; });
  EXPECT_EQ(tir_band.tir_misclassified, 0u);
  EXPECT_EQ(tir_band.band_mismatches, 1u);
  EXPECT_TRUE(tir_band.clean());
  const auto nan_t = damaged([&](auto& tt, auto&) { tt[3 * far + 1] = NAN; });
  EXPECT_EQ(nan_t.nan_count, 1u);
  const auto inv = damaged([&](auto&, auto& s) { s[invalid] = 0; });
  EXPECT_EQ(inv.invalid_mismatches, 1u);
  const auto inv2 = damaged([&](auto&, auto& s) { s[far] = 2; });
  EXPECT_EQ(inv2.invalid_mismatches, 1u);
  const auto wrong_side = damaged([&](auto& tt, auto&) { tt[3 * far + 2] = -tt[3 * far + 2]; });
  EXPECT_EQ(wrong_side.side_errors, 1u);
  EXPECT_EQ(wrong_side.side_errors_near_tangent, 0u);
  EXPECT_EQ(wrong_side.worst_index, far);
  EXPECT_GT(wrong_side.max_angle_error_eps, 1e10);
  const auto zero_t =
      damaged([&](auto& tt, auto&) { tt[3 * far] = tt[3 * far + 1] = tt[3 * far + 2] = 0; });
  EXPECT_NEAR(zero_t.max_angle_error_eps, std::numbers::pi / 0x1p-53, 1.0);
  const auto bad_status = damaged([&](auto&, auto& s) { s[far] = 7; });
  EXPECT_EQ(bad_status.unknown_status, 1u);
  // A tiny rotation of one ray shows up as that angle, in units of epsilon.
  const auto nudged = damaged([&](auto& tt, auto&) { tt[3 * far] += 1e-12; });
  EXPECT_GT(nudged.max_angle_error_eps, 0.5e-12 / 0x1p-53);
  EXPECT_LT(nudged.max_angle_error_eps, 1.5e-12 / 0x1p-53);

  // A tangent ray (eta = 1, I·N = 0: exact T = I) computed a hair on the wrong side.
  const std::vector<Vec3<double>> tangent_i{{1, 0, 0}}, tangent_n{{0, 0, 1}};
  const auto tangent_ex = exact::refract_all(tangent_i, tangent_n, 1.0, 1.0);
  const std::vector<double> tangent_t{1, 0, 1e-20};
  const std::vector<std::uint8_t> tangent_s{0};
  const auto tangent =
      metrics::evaluate("tangent", tangent_t, tangent_s, tangent_i, tangent_n, tangent_ex, config);
  EXPECT_EQ(tangent.side_errors, 1u);
  EXPECT_EQ(tangent.side_errors_near_tangent, 1u);

  metrics::BatchStats merged;
  metrics::merge(merged, clean);
  metrics::merge(merged, tir_far);
  EXPECT_EQ(merged.count, 2 * n);
  EXPECT_EQ(merged.tir_misclassified, 1u);
  EXPECT_EQ(merged.refracted, clean.refracted + tir_far.refracted);
  metrics::BatchStats other_eps;
  other_eps.epsilon = 0x1p-24;
  other_eps.tir_band = 64 * 0x1p-24;
  other_eps.count = 1;
  EXPECT_THROW(metrics::merge(merged, other_eps), std::invalid_argument);
  EXPECT_THROW(
      metrics::evaluate("short", std::span(t).first(3), status, incident, normal, ex, config),
      std::invalid_argument);
}

}  // namespace
