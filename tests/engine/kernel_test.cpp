// The batch kernels (every method x form x precision tier x layout x launch shape) against the
// independent angle-based reference, refract::reference::snell<long double>.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <set>
#include <tuple>
#include <vector>

#include "refract/layout.hpp"
#include "refract/reference.hpp"
#include "support.hpp"

namespace refract::test {
namespace {

using LD = long double;

Engine& shared_engine() {
  static Engine engine;  // programs are cached across tests of this process
  return engine;
}

double unit_roundoff(Precision p) {
  // Results are stored in the tier's storage type: its rounding is the floor of the error.
  return stores_double(p) ? 0x1p-53 : 0x1p-24;
}

/// Error allowance in units of u. Rewritten forms: 16u(1 + kappa); textbook forms:
/// 16u(1 + kappa + tau) (docs/numerics.md); doubled where divide/sqrt are not correctly rounded.
double allowed_angle(Form form, Precision p, double kappa, double tau) {
  double u = unit_roundoff(p);
  bool correctly_rounded = p == Precision::float_correct || needs_fp64(p);
  double c = 16 * (correctly_rounded ? 1 : 2) * (p == Precision::float_fast ? 2 : 1);
  return c * u * (1 + kappa + (form == Form::textbook ? tau : 0));
}

double angle_between(const Vec3<LD>& a, const Vec3<LD>& b) {
  return static_cast<double>(std::atan2(length(cross(a, b)), dot(a, b)));
}

/// Checks every ray of a result against snell<long double> on the same (rounded) inputs.
void expect_matches_reference(const Rays& rays, double eta1, double eta2, const Results& res,
                              Form form, Precision p) {
  const double u = unit_roundoff(p);
  // The tier receives the indices in its arithmetic type.
  const LD e1 = needs_fp64(p) ? LD(eta1) : LD(float(eta1));
  const LD e2 = needs_fp64(p) ? LD(eta2) : LD(float(eta2));
  int failures = 0;
  for (std::size_t k = 0; k < rays.size() && failures < 10; ++k) {
    auto ref = reference::snell<LD>(rays.i(k).as<LD>(), rays.n(k).as<LD>(), e1, e2);
    Vec3<LD> i_hat = normalize(rays.i(k).as<LD>());
    Vec3<LD> n = rays.n(k).as<LD>();
    bool leaving = dot(i_hat, n) > 0;
    LD eta = leaving ? e2 / e1 : e1 / e2;
    LD cos1 = std::fabs(dot(i_hat, n));
    LD sin1 = length(cross(i_hat, n));
    LD cos2_sq = 1 - eta * eta * sin1 * sin1;
    // Within a few tens of ulp of the critical angle the TIR decision may go either way.
    bool near_critical = std::fabs(double(cos2_sq)) < 64 * u;
    auto got = static_cast<Status>(res.status[k]);
    if (!near_critical && got != ref.status) {
      ADD_FAILURE() << "ray " << k << ": status " << to_string(got) << ", reference "
                    << to_string(ref.status) << " (cos^2 theta2 = " << double(cos2_sq) << ")";
      ++failures;
      continue;
    }
    // R is always valid: R = I + 2 c1 N, a well-conditioned sum.
    double r_err = angle_between(res.r(k).as<LD>(), ref.reflected);
    if (!(r_err <= 8 * u * (p == Precision::float_fast ? 2 : 1))) {
      ADD_FAILURE() << "ray " << k << ": reflected direction off by " << r_err / u << " u";
      ++failures;
    }
    if (got == Status::total_internal_reflection) {
      if (!(res.t(k) == Vec3<double>{0, 0, 0})) {
        ADD_FAILURE() << "ray " << k << ": TIR but T is not the zero vector";
        ++failures;
      }
      continue;
    }
    if (ref.status != Status::refracted) continue;  // near-critical, reference says TIR
    double cos2 = double(ref.cos_theta_t);
    double kappa = double(eta * cos1) / std::max(cos2, 1e-300);
    double tau = double(std::sqrt(std::max(LD(0), 1 - ref.cos_theta_t * ref.cos_theta_t)) /
                        std::max(ref.cos_theta_t, LD(1e-300)));
    double allowed = near_critical ? 4 * std::sqrt(u) : allowed_angle(form, p, kappa, tau);
    double err = angle_between(res.t(k).as<LD>(), ref.transmitted);
    double len_err = std::fabs(length(res.t(k)) - 1);
    if (!(err <= allowed) || !(len_err <= 32 * u)) {
      ADD_FAILURE() << "ray " << k << ": T off by " << err / u << " u (allowed " << allowed / u
                    << " u, kappa " << kappa << ", tau " << tau << "), ||T|-1| = " << len_err / u
                    << " u; I = (" << rays.incident[3 * k] << ", " << rays.incident[3 * k + 1]
                    << ", " << rays.incident[3 * k + 2] << ")";
      ++failures;
    }
    // T lies on the far side of the surface from where I came.
    if (!((dot(res.t(k), rays.n(k)) > 0) == leaving)) {
      ADD_FAILURE() << "ray " << k << ": T on the wrong side of the surface";
      ++failures;
    }
  }
}

Rays random_rays(std::size_t n, std::uint64_t seed, Precision p, bool leaving_too) {
  std::mt19937_64 rng(seed);
  Rays rays;
  for (std::size_t k = 0; k < n; ++k) {
    Vec3<double> nrm = random_unit(rng), i = random_unit(rng);
    if (!leaving_too && dot(i, nrm) > 0) i = -i;
    rays.push(i, nrm);
  }
  return stores_double(p) ? rays : rays.rounded_to_float();
}

/// theta1 from 0 to 89.9 degrees, on both sides of the surface, with a tilted normal.
Rays angle_grid(Precision p) {
  Rays rays;
  const Vec3<double> nrm = normalize(Vec3<double>{0.3, -0.2, 0.9});
  const Vec3<double> tangent = normalize(cross(nrm, Vec3<double>{1, 0, 0}));
  for (double deg = 0; deg <= 89.9; deg += 0.1) {
    double th = deg * std::numbers::pi / 180;
    Vec3<double> towards = tangent * std::sin(th) - nrm * std::cos(th);  // I·N < 0
    rays.push(towards, nrm);
    rays.push(-towards, -nrm * -1.0);  // the mirror ray leaving through the surface: I·N > 0
  }
  return stores_double(p) ? rays : rays.rounded_to_float();
}

using KernelParam = std::tuple<Method, Form, Precision>;

class KernelVsReference : public ::testing::TestWithParam<KernelParam> {};

TEST_P(KernelVsReference, RandomRaysEveryLayoutAndLaunchShape) {
  auto [method, form, precision] = GetParam();
  Engine& engine = shared_engine();
  if (needs_fp64(precision) && !engine.device().fp64) GTEST_SKIP() << "no fp64 on this device";
  if (precision == Precision::float_correct && !engine.device().correctly_rounded_sqrt)
    GTEST_SKIP() << "no CL_FP_CORRECTLY_ROUNDED_DIVIDE_SQRT on this device";
  const std::uint64_t seed = test_seed(20261213);
  // 1027 rays: not a multiple of 4, 8 or 16, so the wide kernels run their tail path too.
  Rays rays = random_rays(1027, seed, precision, /*leaving_too=*/true);
  for (auto [eta1, eta2] :
       {std::pair{1.0, 1.5}, std::pair{1.5, 1.0}, std::pair{1.0, 2.417}, std::pair{1.333, 1.5}}) {
    for (Path path : {Path::host_arrays, Path::device_buffers})
      for (Layout layout : {Layout::packed, Layout::xyzw, Layout::planar})
        for (int per_item : {1, 4, 8, 16}) {
          if (path == Path::host_arrays && layout != Layout::packed) continue;
          RunSpec spec;
          spec.options = {method, form, precision, per_item};
          spec.layout = layout;
          spec.path = path;
          SCOPED_TRACE(testing::Message() << "eta1 " << eta1 << " eta2 " << eta2 << " layout "
                                          << to_string(layout) << " rays/item " << per_item
                                          << (path == Path::host_arrays ? " host" : " device"));
          Results res = run(engine, rays, eta1, eta2, spec);
          expect_matches_reference(rays, eta1, eta2, res, form, precision);
        }
  }
}

TEST_P(KernelVsReference, AngleGridBothSides) {
  auto [method, form, precision] = GetParam();
  Engine& engine = shared_engine();
  if (needs_fp64(precision) && !engine.device().fp64) GTEST_SKIP() << "no fp64 on this device";
  if (precision == Precision::float_correct && !engine.device().correctly_rounded_sqrt)
    GTEST_SKIP() << "no CL_FP_CORRECTLY_ROUNDED_DIVIDE_SQRT on this device";
  Rays rays = angle_grid(precision);
  for (auto [eta1, eta2] :
       {std::pair{1.0, 1.5}, std::pair{1.5, 1.0}, std::pair{1.0, 1.333}, std::pair{2.0, 1.0}}) {
    RunSpec spec;
    spec.options = {method, form, precision, 0};
    SCOPED_TRACE(testing::Message() << "eta1 " << eta1 << " eta2 " << eta2);
    Results res = run(engine, rays, eta1, eta2, spec);
    expect_matches_reference(rays, eta1, eta2, res, form, precision);
  }
}

INSTANTIATE_TEST_SUITE_P(
    All, KernelVsReference,
    testing::Combine(testing::Values(Method::heckbert, Method::whitted, Method::other),
                     testing::Values(Form::stable, Form::textbook),
                     testing::Values(Precision::float32, Precision::float_correct,
                                     Precision::float_fast, Precision::mixed, Precision::float64)),
    [](const testing::TestParamInfo<KernelParam>& info) {
      std::string s = std::string(to_string(std::get<0>(info.param))) + "_" +
                      std::string(to_string(std::get<1>(info.param))) + "_" +
                      std::string(to_string(std::get<2>(info.param)));
      for (char& c : s)
        if (c == '-') c = '_';
      return s;
    });

// The three formulas agree with each other, ray by ray.
TEST(Kernels, MethodsAgree) {
  Engine& engine = shared_engine();
  Rays rays = random_rays(4096, test_seed(7), Precision::float64, true);
  for (auto [eta1, eta2] : {std::pair{1.0, 1.5}, std::pair{1.5, 1.0}}) {
    std::vector<Results> all;
    for (Method m : {Method::heckbert, Method::whitted, Method::other}) {
      RunSpec spec;
      spec.options = {m, Form::stable, Precision::float64, 0};
      all.push_back(run(engine, rays, eta1, eta2, spec));
    }
    for (std::size_t k = 0; k < rays.size(); ++k) {
      // Away from the critical angle the statuses agree and the directions agree to ~1e-13 rad.
      if (all[0].status[k] != all[1].status[k] || all[0].status[k] != all[2].status[k]) continue;
      for (int m = 1; m < 3; ++m)
        ASSERT_LT(angle_between(all[0].t(k).as<LD>(), all[m].t(k).as<LD>()), 1e-12)
            << "ray " << k << " method " << m;
    }
    std::size_t disagree = 0;
    for (std::size_t k = 0; k < rays.size(); ++k)
      disagree += all[0].status[k] != all[1].status[k] || all[0].status[k] != all[2].status[k];
    EXPECT_LE(disagree, 2u) << "status disagreements outside the critical band";
  }
}

// Snell's law eta1 sin(theta1) = eta2 sin(theta2), checked on the tangential components.
TEST(Kernels, SnellsLawHolds) {
  Engine& engine = shared_engine();
  Rays rays = random_rays(2048, test_seed(11), Precision::float32, false);
  for (Method m : {Method::heckbert, Method::whitted, Method::other}) {
    RunSpec spec;
    spec.options = {m, Form::stable, Precision::float32, 0};
    Results res = run(engine, rays, 1.0, 1.5, spec);
    for (std::size_t k = 0; k < rays.size(); ++k) {
      Vec3<double> i = rays.i(k), n = rays.n(k), t = res.t(k);
      double residual = length(cross(t, n) - cross(i, n) * (1.0 / 1.5));
      ASSERT_LE(residual, 8 * 0x1p-24) << "ray " << k << " method " << to_string(m);
    }
  }
}

// The critical angle from glass (1.5) into air (1.0) is asin(1/1.5) = 41.8103149 degrees.
TEST(Kernels, CriticalAngleGlassToAir) {
  const double critical = std::asin(1.0 / 1.5) * 180 / std::numbers::pi;
  EXPECT_NEAR(critical, 41.8103149, 1e-7);
  Engine& engine = shared_engine();
  for (Precision p : {Precision::float32, Precision::float64})
    for (Form f : {Form::stable, Form::textbook}) {
      // How close to the critical angle the flag must be right: float's band of ~64 u in
      // cos^2(theta2) is ~0.004 degrees wide; the textbook forms lose more in double.
      const double closest = !stores_double(p) ? 1e-2 : f == Form::stable ? 1e-7 : 1e-3;
      Rays rays;
      std::vector<double> angles;
      for (int j = -20; j <= 20; ++j)
        if (j != 0) angles.push_back(critical + 0.05 * j);
      angles.push_back(critical - closest);
      angles.push_back(critical + closest);
      for (double deg : angles) {
        double th = deg * std::numbers::pi / 180;
        // Inside the glass: N points into medium 1 (glass), the ray travels towards the surface.
        rays.push({std::sin(th), 0, -std::cos(th)}, {0, 0, 1});
      }
      if (!stores_double(p)) rays = rays.rounded_to_float();
      for (Method m : {Method::heckbert, Method::whitted, Method::other}) {
        RunSpec spec;
        spec.options = {m, f, p, 0};
        Results res = run(engine, rays, 1.5, 1.0, spec);
        for (std::size_t k = 0; k < angles.size(); ++k) {
          auto want = angles[k] > critical ? Status::total_internal_reflection : Status::refracted;
          EXPECT_EQ(int(res.status[k]), int(want))
              << to_string(m) << " " << to_string(f) << " " << to_string(p) << " at " << angles[k]
              << " degrees";
        }
      }
    }
}

// Whitted's method is scale-free: I scaled by a power of two gives bit-identical T.
TEST(Kernels, WhittedScaleFree) {
  Engine& engine = shared_engine();
  Rays base = random_rays(256, test_seed(3), Precision::float32, true);
  RunSpec spec;
  spec.options = {Method::whitted, Form::stable, Precision::float32, 0};
  Results ref = run(engine, base, 1.0, 1.5, spec);
  for (double scale : {0x1p-60, 0x1p-3, 2.0, 0x1p40, 0x1p60}) {
    Rays scaled = base;
    for (double& v : scaled.incident) v *= scale;
    Results res = run(engine, scaled, 1.0, 1.5, spec);
    EXPECT_EQ(res.transmitted, ref.transmitted) << "scale " << scale;
    EXPECT_EQ(res.reflected, ref.reflected) << "scale " << scale;
    EXPECT_EQ(res.status, ref.status) << "scale " << scale;
  }
}

// A ray's result does not depend on the rays beside it. The lane-set shortcuts of the 16-lane
// kernel (the series for 1/|v| and no rescaling where every lane's I and N are near unit, the
// side test's rounded filter) must give the bits of the paths they skip: 32 unit rays traced 16
// to a work-item; then with ray 5 changed so that its lane set takes each slow path (a long I and
// a short N: rescaled, divided by their lengths, the other lanes' series after the rescaling; a
// largest component of exactly 1: rescaled by 1/2, the series of 4|v|^2; a near-grazing ray: the
// exact side); then each ray alone (the one-ray tail). Ray 7 has a subnormal component beside
// one of 1, which a rescaling by 1/2 would round. The equal-index select is not a neighbour's
// doing here: with shared indices every lane has the same two.
// float-fast compiles with -cl-unsafe-math-optimizations, which lets the compiler reassociate
// and pick reciprocal sequences per code path: a ray's result may change with the
// layout, the rays per work-item and the lane set (its place in the batch); never its status, and
// within the bounds below (docs/numerics.md, "fma and contraction"). Differences in u = 2^-24 of
// the unit vectors T and R. The other tiers are bit for bit
// (StableResultsDoNotDependOnTheLaneSet, StreamingStores).
TEST(Kernels, FastResultsAcrossLayoutsAndLaneSetsDifferWithinMeasuredBounds) {
  Engine& engine = shared_engine();
  const Rays rays = random_rays(1027, test_seed(31), Precision::float_fast, true);
  double worst[3][2] = {};
  for (Method m : {Method::heckbert, Method::whitted, Method::other})
    for (Form f : {Form::stable, Form::textbook})
      for (auto [eta1, eta2] : {std::pair{1.0, 1.5}, std::pair{1.5, 1.0}}) {
        RunSpec base;
        base.options = {m, f, Precision::float_fast, 1};
        base.path = Path::device_buffers;
        const Results ref = run(engine, rays, eta1, eta2, base);
        std::vector<Results> others;
        for (Layout layout : {Layout::packed, Layout::xyzw, Layout::planar})
          for (int per_item : {1, 4, 8, 16}) {
            RunSpec spec = base;
            spec.layout = layout;
            spec.options.rays_per_item = per_item;
            others.push_back(run(engine, rays, eta1, eta2, spec));
          }
        for (std::size_t k = 0; k < 8; ++k) {  // the first rays alone: a lane set of one
          Rays one;
          one.push(rays.i(k), rays.n(k));
          RunSpec spec = base;
          spec.options.rays_per_item = 16;
          Results alone = run(engine, one, eta1, eta2, spec);
          Results padded = ref;  // ray k alone, the others as in the reference
          for (int c = 0; c < 3; ++c) {
            padded.transmitted[3 * k + c] = alone.transmitted[c];
            padded.reflected[3 * k + c] = alone.reflected[c];
          }
          padded.status[k] = alone.status[0];
          others.push_back(padded);
        }
        for (const Results& o : others)
          for (std::size_t k = 0; k < rays.size(); ++k) {
            ASSERT_EQ(o.status[k], ref.status[k])
                << to_string(m) << " " << to_string(f) << " ray " << k;
            for (int c = 0; c < 3; ++c) {
              double& wt = worst[int(m)][int(f)];
              wt = std::max(
                  wt, std::fabs(o.transmitted[3 * k + c] - ref.transmitted[3 * k + c]) / 0x1p-24);
              wt = std::max(wt,
                            std::fabs(o.reflected[3 * k + c] - ref.reflected[3 * k + c]) / 0x1p-24);
            }
          }
      }
  // The worst differences measured on PoCL's AVX-512 (skylake-avx512), AVX2 (haswell) and SSE2
  // (athlon64) targets, the largest with a margin: {textbook, stable} per method (AVX-512:
  // {33.8, 65.5}, {20.5, 2}, {3, 65.5}; AVX2: {33.8, 65.5}, {20, 0}, {3, 4}; SSE2: {50.8, 65.5},
  // {40.5, 4.25}, {12.3, 4}). They are largest near the critical angle, where the problem's
  // conditioning amplifies a rounding difference.
  const double bound[3][2] = {{56, 72}, {45, 5}, {14, 72}};
  for (Method m : {Method::heckbert, Method::whitted, Method::other})
    for (Form f : {Form::stable, Form::textbook}) {
      std::printf("float-fast %s %s: worst %.3g u across layouts, widths and lane sets\n",
                  std::string(to_string(m)).c_str(), std::string(to_string(f)).c_str(),
                  worst[int(m)][int(f)]);
      EXPECT_LE(worst[int(m)][int(f)], bound[int(m)][int(f)])
          << to_string(m) << " " << to_string(f);
    }
}

// PoCL compiles one work-group function per distinct local size and keeps each in its cache as
// <program>/refract_batch/<local size>-1-1-goffs0[-smallgrid]. Every launch names its local size
// (launch.cpp), so a batch of a size never traced before compiles nothing new: left to PoCL, a
// small or ragged batch became one work-group of the whole grid, a new size a new compile.
TEST(Kernels, NewBatchSizesCompileNoNewWorkGroupFunction) {
  Engine& engine = shared_engine();
  const char* cache = std::getenv("POCL_CACHE_DIR");
  if (engine.device().platform_name.find("Portable Computing Language") == std::string::npos ||
      cache == nullptr || *cache == '\0')
    GTEST_SKIP() << "PoCL with POCL_CACHE_DIR (ctest sets it) shows its work-group functions";
  // Sizes of this run alone (seeded: a warm cache is unlikely to hold them from an earlier run).
  const std::size_t base = 1500 + test_seed(77) % 500 * 3;
  std::vector<std::size_t> grids;  // the launches' grids, in work-items
  for (int per_item : {1, 4, 8, 16})
    for (std::size_t extra = 0; extra < 3; ++extra)
      grids.push_back((base + extra + per_item - 1) / per_item);
  // The work-group functions of those grid sizes in the cache; only those this test adds count.
  auto for_these_sizes = [&] {
    std::set<std::string> found;
    for (const auto& entry : std::filesystem::recursive_directory_iterator(cache)) {
      const std::string name = entry.path().filename().string();
      for (std::size_t items : grids)
        if (entry.is_directory() && name.starts_with(std::to_string(items) + "-1-1-"))
          found.insert(entry.path().string());
    }
    return found;
  };
  const std::set<std::string> before = for_these_sizes();
  for (int per_item : {1, 4, 8, 16})
    for (std::size_t extra = 0; extra < 3; ++extra) {
      const Rays rays = random_rays(base + extra, test_seed(78), Precision::float32, true);
      RunSpec spec;
      spec.options = {Method::heckbert, Form::stable, Precision::float32, per_item};
      (void)run(engine, rays, 1.0, 1.5, spec);
    }
  std::vector<std::string> found;
  for (const std::string& dir : for_these_sizes())
    if (!before.count(dir)) found.push_back(dir);
  EXPECT_TRUE(found.empty()) << found.size() << " work-group functions for these batch sizes, "
                             << "the first " << found.front();
}

TEST(Kernels, StableResultsDoNotDependOnTheLaneSet) {
  Engine& engine = shared_engine();
  const std::uint64_t seed = test_seed(12);
  for (Precision p : {Precision::float32, Precision::mixed, Precision::float64})
    for (Method m : {Method::heckbert, Method::whitted, Method::other}) {
      SCOPED_TRACE(std::string(to_string(m)) + " " + std::string(to_string(p)));
      Rays base = random_rays(32, seed, p, true);
      // Ray 7 near unit with a component of 1 and a subnormal one (three times the smallest):
      // rescaled by 1/2 that component would round, so its lane keeps it as given on every path.
      const double tiny = stores_double(p) ? 0x1.8p-1073 : 0x1.8p-148;
      for (int c = 0; c < 3; ++c) {
        base.incident[3 * 7 + c] = c == 0 ? tiny : c == 1 ? 0.0 : -1.0;
        base.normal[3 * 7 + c] = c == 2 ? 1.0 : 0.0;
      }
      RunSpec spec;
      spec.options = {m, Form::stable, p, 16};
      const Results ref = run(engine, base, 1.0, 1.5, spec);
      const Vec3<double> i5 = base.i(5), n5 = base.n(5);
      // Ray 5 nearly grazing: the tangent of its surface plus 2^-30 of its normal.
      const Vec3<double> grazing = normalize(i5 - n5 * dot(i5, n5)) - n5 * 0x1p-30;
      const std::vector<std::pair<Vec3<double>, Vec3<double>>> neighbours = {
          {i5 * 0x1p40, n5},
          {i5, n5 * 0x1p-30},
          {Vec3<double>{0, 0, -1}, Vec3<double>{0, 0, 1}},
          {grazing, n5}};
      for (std::size_t v = 0; v < neighbours.size(); ++v) {
        const auto& [i, n] = neighbours[v];
        Rays changed = base;
        for (int c = 0; c < 3; ++c) {
          changed.incident[15 + c] = stores_double(p) ? (&i.x)[c] : float((&i.x)[c]);
          changed.normal[15 + c] = stores_double(p) ? (&n.x)[c] : float((&n.x)[c]);
        }
        const Results res = run(engine, changed, 1.0, 1.5, spec);
        for (std::size_t k = 0; k < base.size(); ++k) {
          if (k == 5) continue;
          EXPECT_EQ(res.t(k), ref.t(k)) << "ray " << k << " beside neighbour " << v;
          EXPECT_EQ(res.r(k), ref.r(k)) << "ray " << k << " beside neighbour " << v;
          EXPECT_EQ(res.status[k], ref.status[k]) << "ray " << k << " beside neighbour " << v;
        }
      }
      for (std::size_t k = 0; k < base.size(); ++k) {
        Rays one;
        one.push(base.i(k), base.n(k));
        const Results alone = run(engine, one, 1.0, 1.5, spec);
        EXPECT_EQ(alone.t(0), ref.t(k)) << "ray " << k << " alone";
        EXPECT_EQ(alone.r(0), ref.r(k)) << "ray " << k << " alone";
        EXPECT_EQ(alone.status[0], ref.status[k]) << "ray " << k << " alone";
      }
    }
}

// The prefetch is a hint: every distance gives the same bits, in every layout and lane width, in
// a batch whose last work-items would prefetch past the rays (they skip it). The library's choice
// on a CPU is 64 rays for 16 rays per work-item and for double at 8, none for float at 8.
TEST(Kernels, PrefetchChangesNoResult) {
  Engine& engine = shared_engine();
  if (engine.device().is_cpu &&
      engine.device().platform_name.find("Oclgrind") == std::string::npos) {
    TraceOptions untuned;  // the generic defaults (a tuned device's choices are TuningTest's)
    untuned.tuned = false;
    const KernelConfig automatic = engine.config_for(untuned, Layout::planar, Outputs{});
    EXPECT_EQ(automatic.prefetch_rays, 64);
    // and the kernel is built with it
    EXPECT_NE(automatic.build_options().find("-DREFRACT_PREFETCH_RAYS=64"), std::string::npos)
        << automatic.build_options();
    TraceOptions float8 = untuned, double8 = untuned;
    float8.rays_per_item = 8;
    double8.precision = Precision::float64;
    EXPECT_EQ(engine.config_for(float8, Layout::planar, Outputs{}).prefetch_rays, 0);
    EXPECT_EQ(engine.config_for(double8, Layout::planar, Outputs{}).rays_per_item, 8);
    EXPECT_EQ(engine.config_for(double8, Layout::planar, Outputs{}).prefetch_rays, 64);
  }
  const Rays rays = random_rays(1001, test_seed(14), Precision::float32, true);
  // (half and oct32: CompactLayouts.HalfAndOct32AgreeWithTheReference)
  for (Layout layout : {Layout::packed, Layout::xyzw, Layout::planar})
    for (int lanes : {4, 8, 16}) {
      SCOPED_TRACE(std::string(to_string(layout)) + " r" + std::to_string(lanes));
      RunSpec spec;
      spec.path = Path::device_buffers;
      spec.layout = layout;
      spec.options = {Method::heckbert, Form::stable, Precision::float32, lanes};
      spec.options.prefetch_rays = 0;
      const Results none = run(engine, rays, 1.0, 1.5, spec);
      for (int ahead : {16, 64, 4096}) {
        spec.options.prefetch_rays = ahead;
        const Results r = run(engine, rays, 1.0, 1.5, spec);
        EXPECT_EQ(r.transmitted, none.transmitted) << "prefetch " << ahead;
        EXPECT_EQ(r.reflected, none.reflected) << "prefetch " << ahead;
        EXPECT_EQ(r.status, none.status) << "prefetch " << ahead;
      }
    }
}

// The work split decides which work-item traces which rays, never a result: a contiguous walk
// gives the interleaved launch's bits for one ray and for a lane set of 16 per work-item (the
// kernel's two paths; the layouts differ only in their loads: an interleaved and a planar one),
// at sizes below one lane set, around a work-group's worth and beyond one share per work-item
// (70000 rays on 16 lanes: more than one lane set a work-item on any CPU of up to 17 compute
// units), with a ragged tail.
// (run() poisons every output and checks each element was written.)
TEST(Kernels, WorkSplitChangesNoResult) {
  Engine& engine = shared_engine();
  TraceOptions contiguous;
  contiguous.work_split = TraceOptions::WorkSplit::contiguous;
  EXPECT_TRUE(engine.config_for(contiguous, Layout::planar, Outputs{}).contiguous_walk);
  // The generic default: on PoCL's CPU device contiguous for the float tiers, interleaved for
  // mixed and double; interleaved elsewhere.
  const bool pocl_cpu =
      engine.device().is_cpu &&
      engine.device().platform_name.find("Portable Computing Language") != std::string::npos;
  for (Precision p : {Precision::float_fast, Precision::float32, Precision::float_correct,
                      Precision::mixed, Precision::float64}) {
    TraceOptions automatic;
    automatic.precision = p;
    automatic.tuned = false;  // the generic defaults (a tuned device's choices are TuningTest's)
    const bool float_tier = p != Precision::mixed && p != Precision::float64;
    EXPECT_EQ(engine.config_for(automatic, Layout::planar, Outputs{}).contiguous_walk,
              pocl_cpu && float_tier)
        << to_string(p);
  }
  TraceOptions interleaved;
  interleaved.work_split = TraceOptions::WorkSplit::interleaved;
  EXPECT_FALSE(engine.config_for(interleaved, Layout::planar, Outputs{}).contiguous_walk);
  EXPECT_NE(engine.config_for(contiguous, Layout::planar, Outputs{})
                .build_options()
                .find("-DREFRACT_CONTIGUOUS_WALK=1"),
            std::string::npos);
  for (std::size_t count : {std::size_t{5}, std::size_t{1001}, std::size_t{70003}}) {
    const Rays rays = random_rays(count, test_seed(15), Precision::float32, true);
    for (Layout layout : {Layout::packed, Layout::planar})
      for (int lanes : {1, 16}) {
        SCOPED_TRACE(std::string(to_string(layout)) + " r" + std::to_string(lanes) + ", " +
                     std::to_string(count) + " rays");
        RunSpec spec;
        spec.path = Path::device_buffers;
        spec.layout = layout;
        spec.options = {Method::heckbert, Form::stable, Precision::float32, lanes};
        spec.options.work_split = TraceOptions::WorkSplit::interleaved;
        const Results interleaved = run(engine, rays, 1.0, 1.5, spec);
        spec.options.work_split = TraceOptions::WorkSplit::contiguous;
        const Results walked = run(engine, rays, 1.0, 1.5, spec);
        EXPECT_EQ(walked.transmitted, interleaved.transmitted);
        EXPECT_EQ(walked.reflected, interleaved.reflected);
        EXPECT_EQ(walked.status, interleaved.status);
      }
  }
  TraceOptions bad;
  bad.work_split = static_cast<TraceOptions::WorkSplit>(7);
  EXPECT_THROW(engine.config_for(bad, Layout::planar, Outputs{}), ArgumentError);
}

TEST(Kernels, InvalidInputsGiveStatus2AndZeroVectors) {
  Engine& engine = shared_engine();
  const double inf = INFINITY, nan = NAN;
  Rays rays;
  rays.push({nan, 0, -1}, {0, 0, 1});
  rays.push({0, inf, -1}, {0, 0, 1});
  rays.push({0, 0, 0}, {0, 0, 1});
  rays.push({0.6, 0, -0.8}, {0, 0, 0});
  rays.push({0.6, 0, -0.8}, {0, -inf, 1});
  rays.push({0.6, 0, -0.8}, {nan, 0, 1});
  rays.push({0.6, 0, -0.8}, {0, 0, 1});  // a valid one among them
  for (Precision p : {Precision::float32, Precision::float_fast, Precision::float64})
    for (Method m : {Method::heckbert, Method::whitted, Method::other})
      for (Form f : {Form::stable, Form::textbook}) {
        RunSpec spec;
        spec.options = {m, f, p, 0};
        Results res =
            run(engine, stores_double(p) ? rays : rays.rounded_to_float(), 1.0, 1.5, spec);
        for (std::size_t k = 0; k + 1 < rays.size(); ++k) {
          EXPECT_EQ(res.status[k], 2) << "ray " << k << " " << to_string(m) << " " << to_string(p);
          EXPECT_EQ(res.t(k), (Vec3<double>{0, 0, 0})) << "ray " << k;
          EXPECT_EQ(res.r(k), (Vec3<double>{0, 0, 0})) << "ray " << k;
        }
        EXPECT_EQ(res.status.back(), 0);
      }
}

TEST(Kernels, ChunkedBatchEqualsOneLaunch) {
  Rays rays = random_rays(10007, test_seed(5), Precision::float32, true);
  Engine engine;
  RunSpec spec;
  Results whole = run(engine, rays, 1.0, 1.5, spec);
  engine.set_max_rays_per_launch(1000);
  Results chunked = run(engine, rays, 1.0, 1.5, spec);
  EXPECT_EQ(whole.transmitted, chunked.transmitted);
  EXPECT_EQ(whole.reflected, chunked.reflected);
  EXPECT_EQ(whole.status, chunked.status);
}

TEST(Kernels, UnalignedHostArraysGiveTheSameResults) {
  Engine& engine = shared_engine();
  Rays rays = random_rays(333, test_seed(9), Precision::float32, true);
  std::vector<float> i(rays.incident.begin(), rays.incident.end());
  std::vector<float> n(rays.normal.begin(), rays.normal.end());
  std::vector<float> t(i.size()), r(i.size());
  std::vector<std::uint8_t> s(rays.size());
  engine.trace(i, n, 1.0, 1.5, {t, r, s});
  // Offset every array by one element so none is aligned to more than 4 bytes.
  std::vector<float> i2(i.size() + 1), n2(n.size() + 1), t2(t.size() + 1), r2(r.size() + 1);
  std::vector<std::uint8_t> s2(s.size() + 1);
  std::copy(i.begin(), i.end(), i2.begin() + 1);
  std::copy(n.begin(), n.end(), n2.begin() + 1);
  engine.trace(std::span<const float>(i2).subspan(1), std::span<const float>(n2).subspan(1), 1.0,
               1.5, {std::span(t2).subspan(1), std::span(r2).subspan(1), std::span(s2).subspan(1)});
  EXPECT_TRUE(std::equal(t.begin(), t.end(), t2.begin() + 1));
  EXPECT_TRUE(std::equal(r.begin(), r.end(), r2.begin() + 1));
  EXPECT_TRUE(std::equal(s.begin(), s.end(), s2.begin() + 1));
}

TEST(Kernels, OnlyRequestedOutputsAreWritten) {
  Engine& engine = shared_engine();
  Rays rays = random_rays(101, test_seed(13), Precision::float32, true);
  RunSpec all;
  Results full = run(engine, rays, 1.0, 1.5, all);
  for (Outputs o : {Outputs{true, false, false}, Outputs{false, true, false},
                    Outputs{false, false, true}, Outputs{true, false, true}}) {
    RunSpec spec;
    spec.outputs = o;
    for (Path path : {Path::host_arrays, Path::device_buffers}) {
      spec.path = path;
      Results part = run(engine, rays, 1.0, 1.5, spec);
      if (o.transmitted) {
        EXPECT_EQ(part.transmitted, full.transmitted);
      }
      if (o.reflected) {
        EXPECT_EQ(part.reflected, full.reflected);
      }
      if (o.status) {
        EXPECT_EQ(part.status, full.status);
      }
    }
  }
}

TEST(Kernels, ZeroRaysIsValid) {
  Engine& engine = shared_engine();
  std::vector<float> none;
  std::vector<std::uint8_t> no_status;
  EXPECT_NO_THROW(engine.trace(none, none, 1.0, 1.5, {none, none, no_status}));
}

// ---- Error paths ----

TEST(Errors, ArgumentsAreCheckedBeforeAnythingRuns) {
  Engine& engine = shared_engine();
  std::vector<float> i(6, 0.5f), n(6, 0.5f), t(6), r(6), wrong(5);
  std::vector<std::uint8_t> s(2);
  auto expect_msg = [](auto&& f, const std::string& part) {
    try {
      f();
      ADD_FAILURE() << "no exception; expected one mentioning '" << part << "'";
    } catch (const ArgumentError& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  expect_msg([&] { engine.trace(wrong, wrong, 1.0, 1.5, {}); }, "multiple of 3");
  expect_msg(
      [&] {
        engine.trace(i, std::span<const float>(n).first(3), 1.0, 1.5, {t, r, s});
      },
      "normal holds 3");
  expect_msg(
      [&] {
        engine.trace(i, n, 1.0, 1.5, {std::span(t).first(3), r, s});
      },
      "transmitted holds 3");
  expect_msg(
      [&] {
        engine.trace(i, n, 1.0, 1.5, {t, r, std::span(s).first(1)});
      },
      "status holds 1");
  expect_msg([&] { engine.trace(i, n, -1.0, 1.5, {t, r, s}); }, "eta1");
  expect_msg([&] { engine.trace(i, n, 1.0, NAN, {t, r, s}); }, "eta2");
  expect_msg([&] { engine.trace(i, n, 1.0, INFINITY, {t, r, s}); }, "eta2");
  expect_msg([&] { engine.trace(i, n, 0.0, 1.5, {t, r, s}); }, "eta1");
  expect_msg([&] { engine.trace(i, n, 1.0, 1.5, {}); }, "no output");
  expect_msg([&] { engine.trace(i, n, 1.0, 1.5, {std::span(i), r, s}); }, "overlaps");
  TraceOptions dbl;
  dbl.precision = Precision::float64;
  expect_msg([&] { engine.trace(i, n, 1.0, 1.5, {t, r, s}, dbl); }, "stores rays as double");
  TraceOptions fast;
  fast.precision = Precision::float_fast;
  expect_msg([&] { engine.trace(i, n, 1.0, 1e20, {t, r, s}, fast); }, "float-fast");
  TraceOptions bad_shape;
  bad_shape.rays_per_item = 3;
  expect_msg([&] { engine.trace(i, n, 1.0, 1.5, {t, r, s}, bad_shape); }, "rays_per_item");
  for (int bad : {-2, 4097}) {
    TraceOptions bad_prefetch;
    bad_prefetch.prefetch_rays = bad;
    expect_msg(
        [&] {
          engine.trace(i, n, 1.0, 1.5, {t, r, s}, bad_prefetch);
        },
        "prefetch_rays is " + std::to_string(bad));
  }
  // Nothing ran: the outputs are untouched.
  EXPECT_EQ(t, std::vector<float>(6));
}

TEST(Errors, DeviceBufferTooSmallIsRejected) {
  Engine& engine = shared_engine();
  cl::Buffer small(engine.context(), CL_MEM_READ_WRITE, 12 * sizeof(float));
  DeviceBatch b;
  b.count = 5;
  b.incident.buffer = small;
  b.normal.buffer = small;
  b.transmitted.buffer = small;
  try {
    engine.enqueue_trace(b, 1.0, 1.5);
    FAIL() << "expected ArgumentError";
  } catch (const ArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("incident buffer holds 48 bytes"), std::string::npos)
        << e.what();
  }
}

TEST(Errors, OpenCLErrorsCarryTheirName) {
  EXPECT_EQ(cl_error_name(-30), "CL_INVALID_VALUE");
  EXPECT_EQ(cl_error_name(-5), "CL_OUT_OF_RESOURCES");
  EXPECT_EQ(cl_error_name(-9999), "CL_UNKNOWN_ERROR(-9999)");
  OpenCLError e(-30, "clEnqueueNDRangeKernel", "launching refract_batch");
  EXPECT_EQ(e.code_name(), "CL_INVALID_VALUE");
  EXPECT_NE(std::string(e.what()).find("clEnqueueNDRangeKernel failed with CL_INVALID_VALUE"),
            std::string::npos);
  // A real failing call: a buffer of size 0 is CL_INVALID_BUFFER_SIZE.
  Engine& engine = shared_engine();
  try {
    DeviceBatch b;
    b.count = 1;
    b.incident.buffer = cl::Buffer(engine.context(), CL_MEM_READ_WRITE, 0);
    FAIL() << "creating a zero-size buffer should fail";
  } catch (const cl::Error& e) {
    EXPECT_EQ(cl_error_name(e.err()), "CL_INVALID_BUFFER_SIZE");
  }
}

TEST(Errors, BrokenKernelShowsItsBuildLog) {
  // A kernels folder whose Heckbert file does not compile, loaded through REFRACT_KERNEL_DIR.
  namespace fs = std::filesystem;
  const fs::path dir = broken_kernel_copy(
      fs::temp_directory_path() / ("refract-broken-" + std::to_string(::getpid())),
      "formulas/heckbert.cl", "this_is_not_opencl_c;");
  ::setenv("REFRACT_KERNEL_DIR", dir.c_str(), 1);
  // Unset however the test ends: later tests of this process must get the embedded kernels.
  struct Unset {
    ~Unset() { ::unsetenv("REFRACT_KERNEL_DIR"); }
  } unset;
  try {
    Engine engine;
    std::vector<float> i = {0, 0, -1}, n = {0, 0, 1}, t(3);
    engine.trace(i, n, 1.0, 1.5, {t, {}, {}});
    ADD_FAILURE() << "expected BuildError";
  } catch (const BuildError& e) {
    EXPECT_NE(e.log().find("heckbert.cl"), std::string::npos) << e.log();
    EXPECT_NE(e.log().find("error"), std::string::npos) << e.log();
    EXPECT_NE(e.options().find("-DREFRACT_METHOD_NAME=refract_heckbert_stable"), std::string::npos);
    EXPECT_FALSE(e.device().empty());
    EXPECT_EQ(e.code_name(), "CL_BUILD_PROGRAM_FAILURE");
    EXPECT_NE(std::string(e.what()).find("build log"), std::string::npos);
  }
  ::unsetenv("REFRACT_KERNEL_DIR");
  fs::remove_all(dir);
}

TEST(Errors, UnknownDeviceSelectorListsTheDevices) {
  DeviceSelector sel;
  sel.device = "no-such-device-anywhere";
  try {
    Engine engine(sel);
    FAIL() << "expected ArgumentError";
  } catch (const ArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("no-such-device-anywhere"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("platform 0 device 0"), std::string::npos);
  }
}

}  // namespace
}  // namespace refract::test

namespace refract::test {
namespace {

// Half-precision storage and octahedral 32-bit unit vectors: the kernels decode, refract in the
// tier's arithmetic and encode. Compared with the reference on the decoded inputs, within the
// format's own resolution.
TEST(CompactLayouts, HalfAndOct32AgreeWithTheReference) {
  Engine& engine = shared_engine();
  std::mt19937_64 rng(test_seed(17));
  const std::size_t n = 1001;
  std::vector<float> in_i, in_n;
  for (std::size_t k = 0; k < n; ++k) {
    Vec3<double> nrm = random_unit(rng), i = random_unit(rng);
    in_i.insert(in_i.end(), {float(i.x), float(i.y), float(i.z)});
    in_n.insert(in_n.end(), {float(nrm.x), float(nrm.y), float(nrm.z)});
  }
  for (Layout layout : {Layout::half, Layout::oct32})
    for (int per_item : {1, 4, 8, 16})
      for (Precision p : {Precision::float32, Precision::mixed}) {
        SCOPED_TRACE(testing::Message()
                     << to_string(layout) << " rays/item " << per_item << " " << to_string(p));
        const cl::Context& ctx = engine.context();
        std::vector<std::uint16_t> hi, hn;
        std::vector<std::uint32_t> oi, on;
        cl::Buffer bi, bn, bt, br;
        std::size_t vec_bytes = n * bytes_per_vector(layout, p);
        if (layout == Layout::half) {
          hi = compact::half_encode(in_i);
          hn = compact::half_encode(in_n);
          bi = cl::Buffer(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, vec_bytes, hi.data());
          bn = cl::Buffer(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, vec_bytes, hn.data());
        } else {
          oi = compact::oct32_encode(in_i);
          on = compact::oct32_encode(in_n);
          bi = cl::Buffer(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, vec_bytes, oi.data());
          bn = cl::Buffer(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, vec_bytes, on.data());
        }
        // Poison: 0xffff is a half NaN, 0xffffffff an oct code no kernel writes.
        std::vector<std::uint8_t> poison(vec_bytes, 0xff);
        bt = cl::Buffer(ctx, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, vec_bytes, poison.data());
        br = cl::Buffer(ctx, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, vec_bytes, poison.data());
        std::vector<std::uint8_t> status(n, kPoisonStatus);
        cl::Buffer bs(ctx, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, n, status.data());
        DeviceBatch b;
        b.layout = layout;
        b.count = n;
        b.incident.buffer = bi;
        b.normal.buffer = bn;
        b.transmitted.buffer = bt;
        b.reflected.buffer = br;
        b.status.buffer = bs;
        TraceOptions o;
        o.precision = p;
        o.rays_per_item = per_item;
        engine.enqueue_trace(b, 1.0, 1.5, o).wait();
        std::vector<std::uint8_t> t(vec_bytes), r(vec_bytes);
        engine.queue().enqueueReadBuffer(bt, CL_TRUE, 0, vec_bytes, t.data());
        engine.queue().enqueueReadBuffer(br, CL_TRUE, 0, vec_bytes, r.data());
        engine.queue().enqueueReadBuffer(bs, CL_TRUE, 0, n, status.data());
        // No prefetch, or one reaching past every ray: the same bytes (the library's choice
        // above; Kernels.PrefetchChangesNoResult for the other layouts).
        for (int ahead : {0, 4096}) {
          DeviceBatch again = b;
          std::vector<std::uint8_t> status_poison(n, kPoisonStatus);
          again.transmitted.buffer =
              cl::Buffer(ctx, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, vec_bytes, poison.data());
          again.reflected.buffer =
              cl::Buffer(ctx, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, vec_bytes, poison.data());
          again.status.buffer =
              cl::Buffer(ctx, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, n, status_poison.data());
          TraceOptions prefetched = o;
          prefetched.prefetch_rays = ahead;
          engine.enqueue_trace(again, 1.0, 1.5, prefetched).wait();
          std::vector<std::uint8_t> t2(vec_bytes), r2(vec_bytes), s2(n);
          engine.queue().enqueueReadBuffer(again.transmitted.buffer, CL_TRUE, 0, vec_bytes,
                                           t2.data());
          engine.queue().enqueueReadBuffer(again.reflected.buffer, CL_TRUE, 0, vec_bytes,
                                           r2.data());
          engine.queue().enqueueReadBuffer(again.status.buffer, CL_TRUE, 0, n, s2.data());
          EXPECT_EQ(t2, t) << "prefetch " << ahead;
          EXPECT_EQ(r2, r) << "prefetch " << ahead;
          EXPECT_EQ(s2, status) << "prefetch " << ahead;
        }
        auto decode = [&](const std::vector<std::uint8_t>& bytes, std::size_t k) -> Vec3<double> {
          if (layout == Layout::half) {
            std::uint16_t h[3];
            std::memcpy(h, bytes.data() + 6 * k, 6);
            EXPECT_FALSE(h[0] == 0xffff && h[1] == 0xffff && h[2] == 0xffff)
                << "ray " << k << " never written";
            return {compact::half_to_float(h[0]), compact::half_to_float(h[1]),
                    compact::half_to_float(h[2])};
          }
          std::uint32_t c;
          std::memcpy(&c, bytes.data() + 4 * k, 4);
          EXPECT_NE(c, 0xffffffffu) << "ray " << k << " never written";
          return compact::oct32_decode(c);
        };
        auto input = [&](bool normal, std::size_t k) -> Vec3<double> {
          if (layout == Layout::half) {
            const auto& h = normal ? hn : hi;
            return {compact::half_to_float(h[3 * k]), compact::half_to_float(h[3 * k + 1]),
                    compact::half_to_float(h[3 * k + 2])};
          }
          return compact::oct32_decode(normal ? on[k] : oi[k]);
        };
        // Resolution of the format: half's unit roundoff, or one oct32 code step (~3e-5 rad).
        const double step = layout == Layout::half ? 0x1p-11 : 2.0 / 32767;
        for (std::size_t k = 0; k < n; ++k) {
          ASSERT_LE(status[k], 1) << "ray " << k;
          auto ref =
              reference::snell<LD>(input(false, k).as<LD>(), input(true, k).as<LD>(), 1.0L, 1.5L);
          ASSERT_EQ(int(status[k]), int(ref.status)) << "ray " << k;
          // R is well conditioned everywhere; T here never comes near a critical angle (into
          // the denser medium, or leaving it at < 42 degrees only where not TIR).
          EXPECT_LE(angle_between(decode(r, k).as<LD>(), ref.reflected), 4 * step)
              << "R of ray " << k;
          if (status[k] == 0) {
            double kappa = 1.5;  // bounded amplification away from the critical angle
            double cos_t = double(ref.cos_theta_t);
            if (cos_t < 0.05) continue;  // within 3 degrees of grazing-out: ill-conditioned
            EXPECT_LE(angle_between(decode(t, k).as<LD>(), ref.transmitted),
                      4 * step * (1 + kappa / cos_t))
                << "T of ray " << k;
          } else {
            EXPECT_EQ(decode(t, k), (Vec3<double>{0, 0, 0})) << "TIR T of ray " << k;
          }
        }
      }
}

}  // namespace
}  // namespace refract::test
