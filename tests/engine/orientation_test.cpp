// refract tests: the one orientation rule (include/refract/orientation.h) at I·N = +0 and -0,
// in the kernels (every method, stable and textbook form, tier and lane width) and in the host
// checks (refract::leaving, the reference, the exact reference). A grazing ray with I·N = ±0
// enters medium 2: from glass (eta1 = 1.5) into air it is totally reflected, from air into glass
// it is refracted to the far side (T·N < 0). Taken as leaving, each would get the other outcome,
// so the status tells which rule a path applies. (The command line's summary: tests/cli.)
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "refract/conventions.hpp"
#include "refract/engine.hpp"
#include "refract/exact.hpp"
#include "refract/reference.hpp"
#include "support.hpp"

namespace {

using refract::Vec3;
using namespace refract;

// Unit rays with I·N = +0 or -0 exactly (each product is a signed zero or zero).
std::vector<std::pair<Vec3<double>, Vec3<double>>> grazing_rays() {
  return {
      {{1, 0, 0}, {0, 0, 1}},           // +0
      {{1, -0.0, -0.0}, {-0.0, 0, 1}},  // every product -0: the dot product is -0
      {{0.6, 0.8, 0}, {0, 0, 1}},       // +0, off axis
      {{-0.0, 1, 0}, {1, -0.0, 0}},     // -0 + -0 + 0 = +0
      {{0, 0, -1}, {-1, 0, -0.0}},      // -0 + 0 + +0 = +0
  };
}

TEST(Orientation, ZeroOfEitherSignEnters) {
  EXPECT_FALSE(leaving(0.0));
  EXPECT_FALSE(leaving(-0.0));
  EXPECT_FALSE(leaving(0.0f));
  EXPECT_FALSE(leaving(-0.0f));
  EXPECT_TRUE(leaving(0x1p-1074));
  EXPECT_FALSE(leaving(-0x1p-1074));
  EXPECT_FALSE(leaving(std::nan("")));  // NaN is invalid input whatever the side
}

TEST(Orientation, HostChecksFollowTheRule) {
  for (const auto& [i, n] : grazing_rays()) {
    // The reference (Snell with angles) and the exact reference orient the same way.
    EXPECT_EQ(reference::snell(i, n, 1.5, 1.0).status, Status::total_internal_reflection);
    EXPECT_EQ(reference::snell(i, n, 1.0, 1.5).status, Status::refracted);
    EXPECT_LT(dot(reference::snell(i, n, 1.0, 1.5).transmitted, n), 0);
    EXPECT_FALSE(exact::refract(i, n, 1.5, 1.0).leaving);
  }
}

TEST(Orientation, KernelsEnterAtSignedZeroInEveryMethodTierAndWidth) {
  static Engine engine;
  test::Rays rays;
  // 17 rays: a full 16-lane work-item and one ray for the tail loop.
  for (int copy = 0; rays.size() < 17; ++copy)
    for (const auto& [i, n] : grazing_rays())
      if (rays.size() < 17) rays.push(i, n);
  for (Precision p : {Precision::float_fast, Precision::float32, Precision::float_correct,
                      Precision::mixed, Precision::float64}) {
    if (needs_fp64(p) && !engine.device().fp64) continue;
    if (p == Precision::float_correct && !engine.device().correctly_rounded_sqrt) continue;
    for (Method m : {Method::heckbert, Method::whitted, Method::other})
      for (Form f : {Form::stable, Form::textbook}) {
        // Whitted's textbook form divides by I·N: at grazing incidence it has no answer.
        if (m == Method::whitted && f == Form::textbook) continue;
        for (int lanes : {1, 4, 8, 16}) {
          test::RunSpec spec;
          spec.options = {m, f, p};
          spec.options.rays_per_item = lanes;
          const std::string what = std::string(to_string(m)) + " " + std::string(to_string(f)) +
                                   " " + std::string(to_string(p)) + " x" + std::to_string(lanes);
          const test::Results glass_to_air = test::run(engine, rays, 1.5, 1.0, spec);
          const test::Results air_to_glass = test::run(engine, rays, 1.0, 1.5, spec);
          for (std::size_t k = 0; k < rays.size(); ++k) {
            EXPECT_EQ(glass_to_air.status[k], 1) << what << ", ray " << k;
            EXPECT_EQ(air_to_glass.status[k], 0) << what << ", ray " << k;
            EXPECT_LT(dot(air_to_glass.t(k), rays.n(k)), -0.7) << what << ", ray " << k;
          }
        }
      }
  }
}

// A normal tilted 2^-1020 off an axis: I·N is the sum of two products of about 2^-1022 whose
// exact sum is +2^-1074 (the ray leaves medium 2), and the exact side needs their rounding errors,
// which rescaling N by its largest component alone pushed below the underflow threshold: the ray
// was taken as entering and reported totally reflected (one ray of the `grazing` family, double,
// seed 3 x 1024 rays). Leaving air into glass it refracts, in every method and width.
TEST(Orientation, ProductsNearTheUnderflowThresholdKeepTheirSign) {
  static Engine engine;
  if (!engine.device().fp64) GTEST_SKIP() << "no cl_khr_fp64";
  test::Rays rays;
  for (int k = 0; k < 17; ++k)
    rays.push({0x1.c9f25c5bfedd8p-2, -0x1.c9f25c5bfedd9p-1, 0}, {-0x1p-1020, -0x1p-1021, -1});
  for (Method m : {Method::heckbert, Method::whitted, Method::other})
    for (Form f : {Form::stable, Form::textbook}) {
      if (m == Method::whitted && f == Form::textbook) continue;  // no answer at grazing
      for (int lanes : {1, 8, 16}) {
        test::RunSpec spec;
        spec.options = {m, f, Precision::float64};
        spec.options.rays_per_item = lanes;
        const test::Results r = test::run(engine, rays, 1.5, 1.0, spec);
        for (std::size_t k = 0; k < rays.size(); ++k)
          EXPECT_EQ(r.status[k], 0)
              << to_string(m) << " " << to_string(f) << " x" << lanes << ", ray " << k;
      }
    }
}

}  // namespace
