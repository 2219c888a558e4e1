// refract tests: the engine's per-call shortcuts. Programs are cached by KernelConfig::key(), hand-
// built configurations are checked before anything is built, and a pooled kernel object sets only
// the arguments that changed since its last launch: every change must still reach the kernel.
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <set>
#include <vector>

#include "refract/refract.hpp"
#include "support.hpp"

namespace refract::test {
namespace {

template <class F>
void expect_argument_error(F&& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no ArgumentError; expected one mentioning '" << needle << "'";
  } catch (const ArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(ProgramCache, HandBuiltConfigurationsAreCheckedBeforeBuilding) {
  Engine engine;
  const std::size_t built_before = engine.build_stats().programs_built;
  KernelConfig c;
  c.rays_per_item = 3;
  expect_argument_error([&] { engine.program(c); }, "rays_per_item is 3");
  c = KernelConfig{};
  c.method = static_cast<Method>(17);
  expect_argument_error([&] { engine.program(c); }, "method is 17");
  c = KernelConfig{};
  c.precision = static_cast<Precision>(-1);
  expect_argument_error([&] { engine.program(c); }, "precision is -1");
  c = KernelConfig{};
  c.outputs = Outputs{false, false, false};
  expect_argument_error([&] { engine.program(c); }, "no output");
  c = KernelConfig{};
  c.layout = Layout::oct32;
  c.precision = Precision::float64;
  expect_argument_error([&] { engine.program(c); }, "oct32 layout stores float");
  c = KernelConfig{};
  c.per_ray_interface = true;
  expect_argument_error([&] { engine.program(c); }, "per_ray_interface");
  c = KernelConfig{};
  c.prefetch_rays = 5000;
  expect_argument_error([&] { engine.program(c); }, "prefetch_rays is 5000");
  EXPECT_EQ(engine.build_stats().programs_built, built_before) << "a refused config was built";
}

TEST(ProgramCache, KeysTellEveryFieldApart) {
  // Every single-field change of a valid configuration gives a different key.
  KernelConfig base;
  std::vector<KernelConfig> variants;
  for (Method m : {Method::heckbert, Method::whitted, Method::other}) {
    KernelConfig c = base;
    c.method = m;
    variants.push_back(c);
  }
  for (Form f : {Form::textbook, Form::stable}) {
    KernelConfig c = base;
    c.form = f;
    variants.push_back(c);
  }
  for (Precision p : {Precision::float_fast, Precision::float32, Precision::float_correct,
                      Precision::mixed, Precision::float64}) {
    KernelConfig c = base;
    c.precision = p;
    variants.push_back(c);
  }
  for (Layout l : {Layout::packed, Layout::xyzw, Layout::planar, Layout::half, Layout::oct32}) {
    KernelConfig c = base;
    c.layout = l;
    variants.push_back(c);
  }
  for (int r : {1, 4, 8, 16}) {
    KernelConfig c = base;
    c.rays_per_item = r;
    variants.push_back(c);
  }
  for (int ahead : {64, 4096}) {
    KernelConfig c = base;
    c.prefetch_rays = ahead;
    variants.push_back(c);
  }
  // Every output of the table, and every switch of the configuration, flipped alone.
  for (const auto& row : output_table) {
    KernelConfig c = base;
    c.outputs.set(row.id, !c.outputs.has(row.id));
    variants.push_back(c);
  }
  for (bool KernelConfig::*flag :
       {&KernelConfig::contiguous_walk, &KernelConfig::per_ray_interface, &KernelConfig::conductor,
        &KernelConfig::absorption, &KernelConfig::effect_wavelength, &KernelConfig::film,
        &KernelConfig::film_absorbing, &KernelConfig::polarisation}) {
    KernelConfig c = base;
    c.*flag = !(c.*flag);
    variants.push_back(c);
  }
  {
    KernelConfig c = base;
    c.tir_handling = !c.tir_handling;
    variants.push_back(c);
  }
  for (TirPolicy t : {TirPolicy::flag, TirPolicy::zero, TirPolicy::reflect}) {
    KernelConfig c = base;
    c.tir_policy = t;
    variants.push_back(c);
  }
  for (FresnelModel f : {FresnelModel::none, FresnelModel::schlick, FresnelModel::exact}) {
    KernelConfig c = base;
    c.fresnel = f;
    variants.push_back(c);
  }
  for (IndexSource s : {IndexSource::arguments, IndexSource::interfaces, IndexSource::formula,
                        IndexSource::table}) {
    KernelConfig c = base;
    c.indices = s;
    variants.push_back(c);
    c.per_ray_interface = s != IndexSource::arguments;
    variants.push_back(c);
  }
  // Distinct configurations must have distinct keys; equal ones (the repeated base) equal keys.
  for (std::size_t a = 0; a < variants.size(); ++a)
    for (std::size_t b = 0; b < variants.size(); ++b)
      EXPECT_EQ(variants[a] == variants[b], variants[a].key() == variants[b].key())
          << variants[a].build_options() << " vs " << variants[b].build_options();
}

TEST(ProgramCache, AutomaticRaysPerItemFollowsTheLayoutOnCpus) {
  Engine engine;
  if (!engine.device().is_cpu) GTEST_SKIP() << "the measured table is for CPU devices";
  const Outputs all;
  // The generic defaults (a tuned device's choices are TuningTest's).
  TraceOptions untuned;
  untuned.tuned = false;
  if (engine.device().platform_name.find("Intel") != std::string::npos) {
    // Intel's runtime: one ray per work-item but for the textbook forms of Heckbert's and the
    // third formula (docs/results/intel-rays-per-item-2026-12-25/).
    TraceOptions o = untuned;
    for (const Method m : {Method::heckbert, Method::whitted, Method::other})
      for (const Form f : {Form::textbook, Form::stable})
        for (const Precision p : {Precision::float32, Precision::float64}) {
          o.method = m, o.form = f, o.precision = p;
          EXPECT_EQ(engine.config_for(o, Layout::planar, all).rays_per_item,
                    f == Form::textbook && m != Method::whitted ? 16 : 1);
        }
    return;
  }
  EXPECT_EQ(engine.config_for(untuned, Layout::planar, all).rays_per_item, 16);
  EXPECT_EQ(engine.config_for(untuned, Layout::oct32, all).rays_per_item, 16);
  EXPECT_EQ(engine.config_for(untuned, Layout::packed, all).rays_per_item, 16);
  EXPECT_EQ(engine.config_for(untuned, Layout::xyzw, all).rays_per_item, 8);
  EXPECT_EQ(engine.config_for(untuned, Layout::half, all).rays_per_item, 16);
  TraceOptions dbl = untuned;
  dbl.precision = Precision::float64;
  EXPECT_EQ(engine.config_for(dbl, Layout::planar, all).rays_per_item, 8);
  // Double arithmetic on float storage measured faster at 16 lanes (docs/benchmark.md).
  dbl.precision = Precision::mixed;
  EXPECT_EQ(engine.config_for(dbl, Layout::packed, all).rays_per_item, 16);
  EXPECT_EQ(engine.config_for(dbl, Layout::xyzw, all).rays_per_item, 8);
  TraceOptions one;
  one.rays_per_item = 1;
  EXPECT_EQ(engine.config_for(one, Layout::planar, all).rays_per_item, 1);
}

// ---- Kernel arguments set only when they change ----

struct Batch {
  std::vector<float> incident, normal;
  std::size_t size() const { return incident.size() / 3; }
};

Batch random_batch(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  Batch b;
  for (std::size_t k = 0; k < n; ++k) {
    Vec3<double> nn = random_unit(rng), ii = random_unit(rng);
    b.incident.insert(b.incident.end(), {float(ii.x), float(ii.y), float(ii.z)});
    b.normal.insert(b.normal.end(), {float(nn.x), float(nn.y), float(nn.z)});
  }
  return b;
}

struct Out {
  std::vector<float> t, r;
  std::vector<std::uint8_t> s;
  bool operator==(const Out&) const = default;
};

/// One device-buffer trace of rays [offset, offset + count) of `b`, outputs read back; output
/// buffers are fresh and poisoned, so a stale argument shows as a mismatch or as poison.
Out device_trace(Engine& engine, const Batch& b, std::size_t offset, std::size_t count, double eta1,
                 double eta2, const TraceOptions& options = {}, std::size_t out_offset = 0) {
  const cl::Context& ctx = engine.context();
  const std::size_t n = b.size();
  cl::Buffer bi(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, 12 * n,
                const_cast<float*>(b.incident.data()));
  cl::Buffer bn(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, 12 * n,
                const_cast<float*>(b.normal.data()));
  const std::size_t slots = out_offset + count;
  std::vector<float> poison(3 * slots, std::nanf(""));
  std::vector<std::uint8_t> status_poison(slots, kPoisonStatus);
  cl::Buffer bt(ctx, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, 12 * slots, poison.data());
  cl::Buffer br(ctx, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, 12 * slots, poison.data());
  cl::Buffer bs(ctx, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, slots, status_poison.data());
  DeviceBatch d;
  d.count = count;
  d.incident = {bi, offset};
  d.normal = {bn, offset};
  d.transmitted = {bt, out_offset};
  d.reflected = {br, out_offset};
  d.status = {bs, out_offset};
  engine.enqueue_trace(d, eta1, eta2, options).wait();
  Out o{std::vector<float>(3 * count), std::vector<float>(3 * count),
        std::vector<std::uint8_t>(count)};
  engine.queue().enqueueReadBuffer(bt, CL_TRUE, 12 * out_offset, 12 * count, o.t.data());
  engine.queue().enqueueReadBuffer(br, CL_TRUE, 12 * out_offset, 12 * count, o.r.data());
  engine.queue().enqueueReadBuffer(bs, CL_TRUE, out_offset, count, o.s.data());
  for (std::size_t k = 0; k < count; ++k) EXPECT_LE(o.s[k], 2) << "ray " << k << " never written";
  return o;
}

/// The same trace from a fresh engine: its kernel objects have never been launched.
Out fresh_trace(const Batch& b, std::size_t offset, std::size_t count, double eta1, double eta2) {
  Engine fresh;
  return device_trace(fresh, b, offset, count, eta1, eta2);
}

TEST(KernelArguments, EveryChangeBetweenLaunchesReachesTheKernel) {
  Engine engine;  // its own: one pooled kernel object serves every call below
  const Batch a = random_batch(1000, test_seed(71)), b = random_batch(1000, test_seed(72));
  struct Call {
    const Batch* rays;
    std::size_t offset, count;
    double eta1, eta2;
    const char* what;
  };
  const Call calls[] = {
      {&a, 0, 1000, 1.0, 1.5, "first launch"},
      {&a, 0, 1000, 1.0, 1.5, "the same again (no argument changes)"},
      {&a, 0, 1000, 1.0, 1.333, "eta2 only"},
      {&a, 0, 1000, 1.2, 1.333, "eta1 only"},
      {&a, 17, 983, 1.2, 1.333, "offsets and count"},
      {&b, 17, 983, 1.2, 1.333, "other input buffers"},
      {&b, 0, 1000, 1.0, 1.5, "back to the first arguments"},
  };
  for (const Call& c : calls) {
    SCOPED_TRACE(c.what);
    EXPECT_EQ(device_trace(engine, *c.rays, c.offset, c.count, c.eta1, c.eta2),
              fresh_trace(*c.rays, c.offset, c.count, c.eta1, c.eta2));
  }
  EXPECT_EQ(engine.build_stats().programs_built, 1u);
}

TEST(KernelArguments, HostTracesThroughOneKernelFollowEveryArrayAndIndex) {
  // Host arrays are wrapped in new buffers each call (zero-copy): handles may repeat once a call's
  // buffers are released, and must still be the right ones.
  Engine engine;
  const Batch a = random_batch(777, test_seed(73)), b = random_batch(777, test_seed(74));
  for (int round = 0; round < 3; ++round)
    for (const Batch* rays : {&a, &b})
      for (double eta2 : {1.5, 1.1}) {
        std::vector<float> t(rays->incident.size(), std::nanf("")), r = t, t0 = t, r0 = t;
        std::vector<std::uint8_t> s(rays->size(), kPoisonStatus), s0 = s;
        engine.trace(rays->incident, rays->normal, 1.0, eta2, {t, r, s});
        Engine fresh;
        fresh.trace(rays->incident, rays->normal, 1.0, eta2, {t0, r0, s0});
        ASSERT_EQ(0, std::memcmp(t.data(), t0.data(), 4 * t.size())) << "round " << round;
        ASSERT_EQ(0, std::memcmp(r.data(), r0.data(), 4 * r.size())) << "round " << round;
        ASSERT_EQ(s, s0) << "round " << round;
      }
}

// ---- Streaming (non-temporal) stores ----

TEST(StreamingStores, SameResultsAsCachedStoresInEveryLayoutAndWidth) {
  Engine engine;
  // 1027 rays (a ragged end for 8 and 16 lanes), entering and leaving: some totally reflect.
  std::mt19937_64 rng(test_seed(75));
  Rays rays;
  for (int k = 0; k < 1027; ++k) rays.push(random_unit(rng), random_unit(rng));
  for (Precision p : {Precision::float32, Precision::float64}) {
    if (p == Precision::float64 && !engine.device().fp64) continue;
    for (Layout layout : {Layout::packed, Layout::xyzw, Layout::planar})
      for (int per_item : {8, 16})
        for (Path path : {Path::device_buffers, Path::host_arrays}) {
          if (path == Path::host_arrays && layout != Layout::packed) continue;
          SCOPED_TRACE(testing::Message()
                       << to_string(p) << " " << to_string(layout) << " r" << per_item
                       << (path == Path::host_arrays ? " host arrays" : " device buffers"));
          RunSpec spec;
          spec.options.precision = p;
          spec.options.rays_per_item = per_item;
          spec.layout = layout;
          spec.path = path;
          spec.options.streaming = TraceOptions::Streaming::never;
          const Results cached = run(engine, rays, 1.0, 1.5, spec);
          spec.options.streaming = TraceOptions::Streaming::always;
          const Results streamed = run(engine, rays, 1.0, 1.5, spec);
          EXPECT_EQ(streamed.transmitted, cached.transmitted);
          EXPECT_EQ(streamed.reflected, cached.reflected);
          EXPECT_EQ(streamed.status, cached.status);
        }
  }
}

TEST(StreamingStores, MisalignedOutputsFallBackToOrdinaryStores) {
  // Outputs one ray (12 bytes) into their buffers: not 64-byte aligned, so the kernel must not
  // issue aligned streaming stores (they would fault) and must still write every ray.
  Engine engine;
  const Batch a = random_batch(1000, test_seed(76));
  for (int per_item : {8, 16})
    for (std::size_t out_offset : {std::size_t{0}, std::size_t{1}, std::size_t{5}}) {
      SCOPED_TRACE(testing::Message() << "r" << per_item << ", outputs at ray " << out_offset);
      TraceOptions streamed, cached;
      streamed.rays_per_item = cached.rays_per_item = per_item;
      streamed.streaming = TraceOptions::Streaming::always;
      cached.streaming = TraceOptions::Streaming::never;
      EXPECT_EQ(device_trace(engine, a, 0, 1000, 1.0, 1.5, streamed, out_offset),
                device_trace(engine, a, 0, 1000, 1.0, 1.5, cached, 0));
    }
}

}  // namespace
}  // namespace refract::test
