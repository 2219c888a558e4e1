// Embedding: an Engine built from the caller's own cl_context and cl_command_queue, traces on the
// caller's cl_mem buffers with offsets and events, the device-function source in a user's own
// kernel, and chunked (streamed) host batches through the copy path.
#include <gtest/gtest.h>

#include "support.hpp"

namespace refract::test {
namespace {

Rays random_rays(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  Rays rays;
  for (std::size_t k = 0; k < n; ++k) rays.push(random_unit(rng), random_unit(rng));
  return rays.rounded_to_float();
}

std::vector<float> as_float(const std::vector<double>& v) {
  return {v.begin(), v.end()};
}

struct UserObjects {
  cl_context context = nullptr;
  cl_command_queue queue = nullptr;
  cl_device_id device = nullptr;
  UserObjects() {
    cl_platform_id platform;
    EXPECT_EQ(clGetPlatformIDs(1, &platform, nullptr), CL_SUCCESS);
    EXPECT_EQ(clGetDeviceIDs(platform, CL_DEVICE_TYPE_ALL, 1, &device, nullptr), CL_SUCCESS);
    cl_int err;
    context = clCreateContext(nullptr, 1, &device, nullptr, nullptr, &err);
    EXPECT_EQ(err, CL_SUCCESS);
    queue = clCreateCommandQueue(context, device, 0, &err);
    EXPECT_EQ(err, CL_SUCCESS);
  }
  cl_uint refcount(cl_context c) {
    cl_uint n = 0;
    clGetContextInfo(c, CL_CONTEXT_REFERENCE_COUNT, sizeof n, &n, nullptr);
    return n;
  }
};

TEST(Interop, EngineOnTheCallersContextAndQueueRetainsThem) {
  UserObjects u;
  const cl_uint before = u.refcount(u.context);  // the queue holds one too
  {
    Engine engine(u.context, u.queue);
    EXPECT_GT(u.refcount(u.context), before) << "the engine retains the caller's context";
    // The caller may drop its own references: the engine's keep the objects alive.
    clReleaseCommandQueue(u.queue);
    clReleaseContext(u.context);
    Rays rays = random_rays(100, 1);
    std::vector<float> i = as_float(rays.incident), n = as_float(rays.normal), t(i.size());
    engine.trace(i, n, 1.0, 1.5, {t, {}, {}});
    Engine reference;
    std::vector<float> t2(i.size());
    reference.trace(i, n, 1.0, 1.5, {t2, {}, {}});
    EXPECT_EQ(t, t2);
  }
}

TEST(Interop, CallersObjectsOutliveTheEngine) {
  UserObjects u;
  const cl_uint before = u.refcount(u.context);
  { Engine engine(u.context, u.queue); }
  EXPECT_EQ(u.refcount(u.context), before) << "the engine released what it retained";
  cl_int err;
  cl_mem m = clCreateBuffer(u.context, CL_MEM_READ_WRITE, 64, nullptr, &err);
  EXPECT_EQ(err, CL_SUCCESS);
  clReleaseMemObject(m);
  clReleaseCommandQueue(u.queue);
  clReleaseContext(u.context);
}

TEST(Interop, RejectsAQueueOfAnotherContext) {
  UserObjects a, b;
  EXPECT_THROW(Engine(a.context, b.queue), ArgumentError);
  EXPECT_THROW(Engine(nullptr, a.queue), ArgumentError);
  for (UserObjects* u : {&a, &b}) {
    clReleaseCommandQueue(u->queue);
    clReleaseContext(u->context);
  }
}

// The caller's cl_mem buffers, with offsets, in every layout; chained by events, nothing blocks
// until the caller waits.
TEST(Interop, TracesTheCallersBuffersWithOffsetsAndEvents) {
  UserObjects u;
  Engine engine(u.context, u.queue);
  const std::size_t n = 257, pad = 5;
  Rays rays = random_rays(n, 2);
  RunSpec plain;
  Results want = run(engine, rays, 1.0, 1.33, plain);
  for (Layout layout : {Layout::packed, Layout::xyzw, Layout::planar}) {
    SCOPED_TRACE(to_string(layout));
    const std::size_t vpr = values_per_ray(layout), total = n + 2 * pad;
    // Inputs placed `pad` rays into larger buffers; outputs at another offset.
    std::vector<float> hi(total * vpr, 9.0f), hn(total * vpr, 9.0f);
    for (std::size_t k = 0; k < n; ++k)
      for (std::size_t c = 0; c < 3; ++c) {
        std::size_t at = layout == Layout::planar ? c * total + pad + k : (pad + k) * vpr + c;
        hi[at] = float(rays.incident[3 * k + c]);
        hn[at] = float(rays.normal[3 * k + c]);
      }
    cl_int err;
    cl_mem bi = clCreateBuffer(u.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, hi.size() * 4,
                               hi.data(), &err);
    cl_mem bn = clCreateBuffer(u.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, hn.size() * 4,
                               hn.data(), &err);
    cl_mem bt = clCreateBuffer(u.context, CL_MEM_READ_WRITE, hi.size() * 4, nullptr, &err);
    cl_mem bs = clCreateBuffer(u.context, CL_MEM_READ_WRITE, total, nullptr, &err);
    // A user's event the trace must wait for: a fill of the output that runs first.
    float poison = poison_value<float>();
    cl_event filled;
    clEnqueueFillBuffer(u.queue, bt, &poison, sizeof poison, 0, hi.size() * 4, 0, nullptr, &filled);
    DeviceBatch b;
    b.layout = layout;
    b.count = n;
    b.plane_stride = layout == Layout::planar ? total : 0;
    b.incident = {cl::Buffer(bi, true), pad};
    b.normal = {cl::Buffer(bn, true), pad};
    b.transmitted = {cl::Buffer(bt, true), 2 * pad};
    b.status = {cl::Buffer(bs, true), 1};
    if (layout == Layout::planar) b.transmitted.offset = pad;  // planes share the stride
    std::vector<cl::Event> wait{cl::Event(filled, true)};
    cl::Event done = engine.enqueue_trace(b, 1.0, 1.33, {}, wait);
    std::vector<float> t(hi.size());
    std::vector<std::uint8_t> s(total);
    cl_event ev = done();
    clEnqueueReadBuffer(u.queue, bt, CL_TRUE, 0, t.size() * 4, t.data(), 1, &ev, nullptr);
    clEnqueueReadBuffer(u.queue, bs, CL_TRUE, 0, total, s.data(), 0, nullptr, nullptr);
    const std::size_t t_off = b.transmitted.offset;
    for (std::size_t k = 0; k < n; ++k) {
      for (std::size_t c = 0; c < 3; ++c) {
        std::size_t at = layout == Layout::planar ? c * total + t_off + k : (t_off + k) * vpr + c;
        ASSERT_EQ(double(t[at]), want.transmitted[3 * k + c]) << "ray " << k;
      }
      ASSERT_EQ(s[1 + k], want.status[k]) << "ray " << k;
    }
    // Nothing outside [offset, offset + n) was written.
    for (std::size_t k = 0; k < t_off * (layout == Layout::planar ? 1 : vpr); ++k)
      ASSERT_TRUE(is_poison(t[k])) << "value " << k << " before the offset was overwritten";
    for (cl_mem m : {bi, bn, bt, bs}) clReleaseMemObject(m);
    clReleaseEvent(filled);
  }
  clReleaseCommandQueue(u.queue);
  clReleaseContext(u.context);
}

// The device functions, as the library hands them out, in a kernel of the user's own.
TEST(Interop, AnEmptyBatchWaitsOnTheCallersQueue) {
  // Zero rays still give an event that follows wait_for, on the queue the caller named (not the
  // engine's own): a caller chaining work on its queue must not find it elsewhere.
  Engine engine;
  cl::CommandQueue mine(engine.context(), engine.context().getInfo<CL_CONTEXT_DEVICES>().at(0));
  DeviceBatch b;
  b.count = 0;
  b.incident.buffer = cl::Buffer(engine.context(), CL_MEM_READ_ONLY, 12);
  b.normal.buffer = cl::Buffer(engine.context(), CL_MEM_READ_ONLY, 12);
  b.transmitted.buffer = cl::Buffer(engine.context(), CL_MEM_WRITE_ONLY, 12);
  cl::UserEvent gate(engine.context());
  cl::Event done = engine.enqueue_trace_on(mine, b, EffectInputs{}, 1.0, 1.5, {}, {gate});
  EXPECT_EQ(done.getInfo<CL_EVENT_COMMAND_QUEUE>()(), mine());
  EXPECT_NE(done.getInfo<CL_EVENT_COMMAND_EXECUTION_STATUS>(), CL_COMPLETE)
      << "ran before wait_for";
  gate.setStatus(CL_COMPLETE);
  done.wait();
}

TEST(Interop, DeviceFunctionsInAUsersKernel) {
  Engine engine;
  std::string source = device_functions_source() + R"(
__kernel void user(__global const float* i, __global const float* n, __global float* t,
                   __global int* tir, int method, float eta_i, float eta_t) {
  size_t k = get_global_id(0);
  refract_vec3_x1 vi = refract_make_vec3_x1(i[3 * k], i[3 * k + 1], i[3 * k + 2]);
  refract_vec3_x1 vn = refract_make_vec3_x1(n[3 * k], n[3 * k + 1], n[3 * k + 2]);
  // The functions take N oriented against I (I·N <= 0): the user's rays all enter.
  refract_vec3_x1 out;
  int m = method == 0 ? refract_heckbert_stable_x1(vi, vn, eta_i, eta_t, &out)
        : method == 1 ? refract_whitted_stable_x1(vi, vn, eta_i, eta_t, &out)
                      : refract_other_stable_x1(vi, vn, eta_i, eta_t, &out);
  tir[k] = m;
  t[3 * k] = out.x; t[3 * k + 1] = out.y; t[3 * k + 2] = out.z;
})";
  cl::Program program(engine.context(), source);
  program.build("-cl-std=CL1.2");
  const Rays rays = random_entering_rays(512, test_seed(43));
  std::vector<float> hi = as_float(rays.incident), hn = as_float(rays.normal);
  const cl::Context& ctx = engine.context();
  cl::Buffer bi(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, hi.size() * 4, hi.data());
  cl::Buffer bn(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, hn.size() * 4, hn.data());
  cl::Buffer bt(ctx, CL_MEM_WRITE_ONLY, hi.size() * 4), btir(ctx, CL_MEM_WRITE_ONLY, 512 * 4);
  for (int method = 0; method < 3; ++method) {
    cl::Kernel k(program, "user");
    k.setArg(0, bi);
    k.setArg(1, bn);
    k.setArg(2, bt);
    k.setArg(3, btir);
    k.setArg(4, method);
    k.setArg(5, 1.0f);
    k.setArg(6, 1.5f);
    engine.queue().enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(512));
    std::vector<float> t(hi.size());
    engine.queue().enqueueReadBuffer(bt, CL_TRUE, 0, t.size() * 4, t.data());
    RunSpec spec;
    spec.options.method = method == 0   ? Method::heckbert
                          : method == 1 ? Method::whitted
                                        : Method::other;
    spec.options.rays_per_item = 1;
    Results lib = run(engine, rays, 1.0, 1.5, spec);
    for (std::size_t v = 0; v < t.size(); ++v)
      ASSERT_EQ(double(t[v]), lib.transmitted[v]) << "value " << v << " method " << method;
  }
}

// The wide lane sets are part of the embeddable text too: a user's kernel refracting 16 rays per
// work-item in float16 lanes (planar arrays) matches the library's 16-lane batch kernel bit for
// bit.
TEST(Interop, SixteenLaneDeviceFunctionsInAUsersKernel) {
  Engine engine;
  std::string source = device_functions_source() + R"(
__kernel void user16(__global const float* i, __global const float* n, __global float* t,
                     __global int* tir, uint count, float eta_i, float eta_t) {
  size_t k = 16 * get_global_id(0);
  refract_vec3_x16 vi = refract_make_vec3_x16(vload16(0, i + k), vload16(0, i + count + k),
                                              vload16(0, i + 2 * count + k));
  refract_vec3_x16 vn = refract_make_vec3_x16(vload16(0, n + k), vload16(0, n + count + k),
                                              vload16(0, n + 2 * count + k));
  refract_vec3_x16 out;
  int16 m = refract_heckbert_stable_x16(vi, vn, (float16)(eta_i), (float16)(eta_t), &out);
  vstore16(m, 0, tir + k);
  vstore16(out.x, 0, t + k);
  vstore16(out.y, 0, t + count + k);
  vstore16(out.z, 0, t + 2 * count + k);
})";
  cl::Program program(engine.context(), source);
  program.build("-cl-std=CL1.2");
  const std::size_t count = 512;
  std::mt19937_64 rng(test_seed(47));
  Rays rays;
  for (std::size_t k = 0; k < count; ++k) {
    Vec3<double> nn = random_unit(rng), ii = random_unit(rng);
    if (dot(ii, nn) > 0) ii = -ii;  // entering: N oriented against I, as the functions want
    rays.push(ii, nn);
  }
  rays = rays.rounded_to_float();
  std::vector<float> pi(3 * count), pn(3 * count);  // planar: x plane, y plane, z plane
  for (std::size_t k = 0; k < count; ++k)
    for (int c = 0; c < 3; ++c) {
      pi[c * count + k] = static_cast<float>(rays.incident[3 * k + c]);
      pn[c * count + k] = static_cast<float>(rays.normal[3 * k + c]);
    }
  const cl::Context& ctx = engine.context();
  cl::Buffer bi(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, pi.size() * 4, pi.data());
  cl::Buffer bn(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, pn.size() * 4, pn.data());
  std::vector<float> poison(3 * count, std::nanf(""));
  cl::Buffer bt(ctx, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, poison.size() * 4, poison.data());
  cl::Buffer btir(ctx, CL_MEM_WRITE_ONLY, count * 4);
  cl::Kernel k(program, "user16");
  k.setArg(0, bi);
  k.setArg(1, bn);
  k.setArg(2, bt);
  k.setArg(3, btir);
  k.setArg(4, static_cast<cl_uint>(count));
  k.setArg(5, 1.0f);
  k.setArg(6, 1.5f);
  engine.queue().enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(count / 16));
  std::vector<float> t(3 * count);
  std::vector<int> tir(count);
  engine.queue().enqueueReadBuffer(bt, CL_TRUE, 0, t.size() * 4, t.data());
  engine.queue().enqueueReadBuffer(btir, CL_TRUE, 0, tir.size() * 4, tir.data());
  RunSpec spec;
  spec.options.rays_per_item = 16;
  spec.layout = Layout::planar;
  spec.path = Path::device_buffers;
  Results lib = run(engine, rays, 1.0, 1.5, spec);
  for (std::size_t r = 0; r < count; ++r) {
    ASSERT_EQ(tir[r], 0) << "ray " << r << ": air -> glass cannot totally reflect";
    for (int c = 0; c < 3; ++c)
      ASSERT_EQ(double(t[c * count + r]), lib.transmitted[3 * r + c])
          << "ray " << r << " component " << c;
  }
}

// Host batches larger than one launch stream through in chunks; through the copy path (device
// memory of its own) the next chunk uploads while the current one computes. Identical results.
TEST(Streaming, ChunkedCopyPathEqualsOneBigBatch) {
  Rays rays = random_rays(20011, 5);
  std::vector<float> i = as_float(rays.incident), n = as_float(rays.normal);
  Engine engine;
  std::vector<float> t1(i.size()), r1(i.size());
  std::vector<std::uint8_t> s1(rays.size());
  engine.trace(i, n, 1.0, 1.5, {t1, r1, s1});
  engine.set_zero_copy(false);
  engine.set_max_rays_per_launch(1024);
  std::vector<float> t2(i.size(), poison_value<float>()), r2(i.size(), poison_value<float>());
  std::vector<std::uint8_t> s2(rays.size(), kPoisonStatus);
  engine.trace(i, n, 1.0, 1.5, {t2, r2, s2});
  EXPECT_EQ(t1, t2);
  EXPECT_EQ(r1, r2);
  EXPECT_EQ(s1, s2);
  EXPECT_FALSE(engine.zero_copy());
}

// The transfer counters: zero-copy traces copy nothing and use every array in place; the copy
// path moves exactly the bytes of the inputs one way and of the outputs the other.
TEST(TransferStats, CountInPlaceBuffersAndCopiedBytes) {
  Rays rays = random_rays(1000, 6);
  std::vector<float> i = as_float(rays.incident), n = as_float(rays.normal), t(i.size()),
                     r(i.size());
  std::vector<std::uint8_t> s(rays.size());
  Engine engine;
  if (!engine.device().host_unified_memory) GTEST_SKIP() << "device without host memory";
  engine.trace(i, n, 1.0, 1.5, {t, r, s});
  TransferStats z = engine.transfer_stats();
  EXPECT_EQ(z.bytes_uploaded, 0u);
  EXPECT_EQ(z.bytes_read_back, 0u);
  EXPECT_EQ(z.buffers_in_place, 5u);  // I, N, T, R, status
  engine.set_zero_copy(false);
  engine.trace(i, n, 1.0, 1.5, {t, r, s});
  TransferStats c = engine.transfer_stats();
  EXPECT_EQ(c.bytes_uploaded, 2 * i.size() * sizeof(float));
  EXPECT_EQ(c.bytes_read_back, 2 * i.size() * sizeof(float) + s.size());
  EXPECT_EQ(c.buffers_in_place, 5u);
}

}  // namespace
}  // namespace refract::test
