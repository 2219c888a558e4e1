// Rays on which the textbook or naive stable forms go wrong (docs/numerics.md, "Stable forms",
// "Orientation"; docs/accuracy.md), each checked against the exact refraction of the rounded
// inputs: they hold only while the stable forms take the tangential part from the cross product
// and the side from the exact sign of I·N.
#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>

#include "refract/exact.hpp"
#include "support.hpp"

namespace refract::test {
namespace {

Engine& engine() {
  static Engine e;
  return e;
}

constexpr Method kMethods[] = {Method::heckbert, Method::whitted, Method::other};
constexpr Precision kFloatTiers[] = {Precision::float_fast, Precision::float32,
                                     Precision::float_correct, Precision::mixed};

double angle(const Vec3<double>& a, const Vec3<double>& b) {
  const Vec3<long double> x{a.x, a.y, a.z}, y{b.x, b.y, b.z};
  return static_cast<double>(std::atan2(length(cross(x, y)), dot(x, y)));
}

Vec3<double> exact_t(const exact::Refraction& r) {
  return {static_cast<double>(r.transmitted.x), static_cast<double>(r.transmitted.y),
          static_cast<double>(r.transmitted.z)};
}

Results trace_one(const Rays& rays, double eta1, double eta2, Method m, Precision p) {
  RunSpec spec;
  spec.options = {m, Form::stable, p, 0};
  return run(engine(), rays, eta1, eta2, spec);
}

// Leaving a medium 1000 times denser near normal incidence (theta_t = 45 degrees): a form that
// builds cos^2 theta_t from c1^2 is 2.6e6 u off in float.
TEST(EdgeCases, LargeRatioNearNormalIncidence) {
  Rays rays;
  rays.push({0x1.ea898ep-1, -0x1.24133cp-2, -0x1.b943d8p-6},
            {0x1.ea8906p-1, -0x1.2427f6p-2, -0x1.adc0acp-6});
  const exact::Refraction ex = exact::refract(rays.i(0), rays.n(0), 1.0, 1000.0);
  ASSERT_EQ(ex.status, Status::refracted);
  ASSERT_TRUE(ex.leaving);
  const double u = 0x1p-24;
  for (Method m : kMethods)
    for (Precision p : kFloatTiers) {
      SCOPED_TRACE(std::string(to_string(m)) + " " + std::string(to_string(p)));
      Results r = trace_one(rays, 1.0, 1000.0, m, p);
      ASSERT_EQ(r.status[0], 0);
      // kappa = eta cos(theta1)/cos(theta2) ~ 1414: the bound of docs/accuracy.md, C u (1 + kappa).
      EXPECT_LE(angle(r.t(0), exact_t(ex)), 8 * u * (1 + ex.kappa));
      EXPECT_LE(std::fabs(length(r.t(0)) - 1), 8 * u);
    }
}

// The exact I·N of this float ray is +2.45e-9 (leaving: total internal reflection into the air),
// but float's rounded dot product is 0: a side taken from it refracts the ray as entering.
TEST(EdgeCases, NearGrazingSideFromTheExactSign) {
  Rays rays;
  rays.push({-0x1.ee5e82p-2, 0x1.b210bap-2, 0x1.885a48p-1},
            {0x1.c04954p-1, 0x1.01751ep-2, 0x1.a66e96p-2});
  const double i[3] = {rays.incident[0], rays.incident[1], rays.incident[2]};
  const double n[3] = {rays.normal[0], rays.normal[1], rays.normal[2]};
  ASSERT_EQ(dot_sign(i, n), 1);  // the host's rule agrees with the exact reference
  ASSERT_EQ(exact::dot_sign(rays.i(0), rays.n(0)), 1);
  const float rounded = static_cast<float>(i[0]) * static_cast<float>(n[0]) +
                        static_cast<float>(i[1]) * static_cast<float>(n[1]) +
                        static_cast<float>(i[2]) * static_cast<float>(n[2]);
  EXPECT_LE(rounded, 0.0f) << "the case no longer shows the rounded sign going wrong";
  for (Method m : kMethods)
    for (Precision p : {Precision::float_fast, Precision::float32, Precision::mixed}) {
      SCOPED_TRACE(std::string(to_string(m)) + " " + std::string(to_string(p)));
      EXPECT_EQ(trace_one(rays, 1.0, 1.5, m, p).status[0], 1);  // leaving glass: TIR
    }
}

TEST(EdgeCases, HostDotSignIsExact) {
  // 1 + 2^-60 - 1 = 2^-60 exactly, 0 in double; 1 - 2^-60 - 1 = -2^-60 likewise.
  const double a[3] = {1, 0x1p-30, -1}, b[3] = {1, 0x1p-30, 1};
  EXPECT_EQ(dot_sign(a, b), 1);
  const double c[3] = {1, 0x1p-30, -1}, d[3] = {1, -0x1p-30, 1};
  EXPECT_EQ(dot_sign(c, d), -1);
  const double e[3] = {0x1p-1074, 0, 0}, f[3] = {0x1p-1074, 0, 0};
  EXPECT_EQ(dot_sign(e, f), 1);  // underflows to 0 in double
  const double z[3] = {1, 1, 0}, w[3] = {1, -1, 5};
  EXPECT_EQ(dot_sign(z, w), 0);
}

// Whitted's form takes I of any length; on a subnormal one an unscaled I·N underflows to 0.
TEST(EdgeCases, WhittedSubnormalIncident) {
  Rays rays;
  rays.push({-0x1p-147, -0x1.8p-148, 0x1.ep-146}, {0, 0, 1});
  rays.push({-0x1p-147, -0x1.8p-148, -0x1.ep-146}, {0, 0, 1});
  // Exactly I·N = 2^-149 (2.4000001 - 2.4000000) for the float values, but each product rounds
  // to 2^-148 in float and their difference is 0: a grazing ray leaving the glass (TIR) that a
  // rounded dot product sends in.
  rays.push({0x1p-147, -0x1.8p-148, 0}, {static_cast<float>(0.6), static_cast<float>(0.8), 0});
  for (Form f : {Form::textbook, Form::stable})
    for (Precision p : {Precision::float32, Precision::mixed}) {
      RunSpec spec;
      spec.options = {Method::whitted, f, p, 0};
      Results r = run(engine(), rays, 1.0, 1.5, spec);
      ASSERT_EQ(exact::refract(rays.i(2), rays.n(2), 1.0, 1.5).status,
                Status::total_internal_reflection);
      for (std::size_t k = 0; k < rays.size(); ++k) {
        const exact::Refraction ex = exact::refract(rays.i(k), rays.n(k), 1.0, 1.5);
        SCOPED_TRACE(std::string(to_string(f)) + " " + std::string(to_string(p)) + " ray " +
                     std::to_string(k));
        ASSERT_EQ(r.status[k], static_cast<int>(ex.status));
        if (ex.status == Status::refracted) {
          EXPECT_LE(angle(r.t(k), exact_t(ex)), 16 * 0x1p-24);
        }
      }
    }
}

// Between equal indices a grazing ray passes unchanged; a radicand > 0 test in Whitted's stable
// form reports it as totally reflected.
TEST(EdgeCases, EqualIndicesGrazingPassesUnchanged) {
  Rays rays;
  rays.push({1, -0.0, 0}, {0, 0, 1});
  for (Method m : kMethods)
    for (Precision p : {Precision::float32, Precision::float64}) {
      Results r = trace_one(rays, 1.5, 1.5, m, p);
      EXPECT_EQ(r.status[0], 0) << to_string(m) << " " << to_string(p);
      EXPECT_EQ(r.t(0), (Vec3<double>{1, 0, 0})) << to_string(m) << " " << to_string(p);
    }
}

// Float-fast may flush subnormal numbers: subnormal indices are refused, not NaN.
TEST(EdgeCases, FloatFastRefusesSubnormalIndices) {
  Rays rays;
  rays.push({0.6, 0, -0.8}, {0, 0, 1});
  RunSpec spec;
  spec.options = {Method::heckbert, Form::stable, Precision::float_fast, 0};
  try {
    run(engine(), rays, 0x1p-149, 0x1.8p-148, spec);
    FAIL() << "subnormal indices accepted by float-fast";
  } catch (const ArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("subnormal"), std::string::npos) << e.what();
  }
  // The other float tiers handle them: ratio 1/3.
  spec.options.precision = Precision::float32;
  Results r = run(engine(), rays, 0x1p-149, 0x1.8p-148, spec);
  EXPECT_EQ(r.status[0], 0);
  EXPECT_NEAR(r.t(0).x, 0.6 / 3, 1e-6);
}

// Absurd ratios give the refraction of the rounded inputs, or total reflection, never a
// zero or non-unit T with status 0.
TEST(EdgeCases, AbsurdRatios) {
  Rays normal_incidence;
  normal_incidence.push({0, 0, -1}, {0, 0, 1});
  normal_incidence.push({-0.6, 0, -0.8}, {0.6, 0, 0.8});  // I = -N, not along an axis
  for (Method m : kMethods) {
    SCOPED_TRACE(to_string(m));
    Results r = trace_one(normal_incidence, FLT_MAX, 1.0, m, Precision::float64);
    for (std::size_t k = 0; k < 2; ++k) {
      ASSERT_EQ(r.status[k], 0);
      EXPECT_EQ(r.t(k), normal_incidence.i(k));  // straight through
    }
    Rays oblique;
    oblique.push({0.6, 0, -0.8}, {0, 0, 1});
    Results o = trace_one(oblique, 1e30, 1.0, m, Precision::mixed);
    EXPECT_EQ(o.status[0], 1);  // eta sin(theta1) = 6e29: total internal reflection
    Results in = trace_one(oblique, 1.0, 1e30, m, Precision::mixed);
    ASSERT_EQ(in.status[0], 0);
    EXPECT_LE(std::fabs(length(in.t(0)) - 1), 4 * 0x1p-24);
    EXPECT_LE(angle(in.t(0), {0, 0, -1}), 4 * 0x1p-24);  // into the dense medium along -N
  }
}

// The stable forms take I and N of any non-zero finite length.
TEST(EdgeCases, StableFormsTakeAnyLength) {
  Rays unit, scaled;
  unit.push({0.6, 0, -0.8}, {0, 0, 1});
  scaled.push({1.2, 0, -1.6}, {0, 0, 3});
  for (Method m : kMethods) {
    Results a = trace_one(unit, 1.0, 1.5, m, Precision::float64);
    Results b = trace_one(scaled, 1.0, 1.5, m, Precision::float64);
    EXPECT_LE(angle(a.t(0), b.t(0)), 4 * 0x1p-53) << to_string(m);
    EXPECT_LE(std::fabs(length(b.t(0)) - 1), 4 * 0x1p-53) << to_string(m);
    EXPECT_LE(std::fabs(length(b.r(0)) - 1), 4 * 0x1p-53) << to_string(m);
  }
}

}  // namespace
}  // namespace refract::test
