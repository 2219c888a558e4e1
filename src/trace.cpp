// refract: launches kernels/trace.cl (the batch kernel) for host arrays and device buffers.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "engine_impl.hpp"

namespace refract {

namespace {

void check_indices(double eta1, double eta2, Precision precision) {
  auto check = [](double v, const char* name) {
    if (!std::isfinite(v) || !(v > 0))
      throw ArgumentError(std::string(name) + " = " + std::to_string(v) +
                          ": a refractive index must be finite and positive");
  };
  check(eta1, "eta1");
  check(eta2, "eta2");
  if (precision != Precision::float64 && precision != Precision::mixed) {
    // Float tiers take the indices as float: they must survive the conversion.
    auto check_float = [](double v, const char* name) {
      float f = static_cast<float>(v);
      if (!std::isfinite(f) || !(f > 0))
        throw ArgumentError(std::string(name) + " = " + std::to_string(v) +
                            " is outside float's range; use --precision double");
    };
    check_float(eta1, "eta1");
    check_float(eta2, "eta2");
  }
  if (precision == Precision::float_fast) {
    // -cl-fast-relaxed-math lets the compiler assume no Inf/NaN ever arises. The stable forms
    // keep every intermediate finite only while the ratio stays inside this range, so the tier
    // refuses what it could not classify.
    double ratio = eta1 / eta2;
    if (!(ratio >= 0x1p-20 && ratio <= 0x1p20))
      throw ArgumentError(
          "precision 'float-fast' handles index ratios eta1/eta2 in [2^-20, 2^20] "
          "only (finite-math-only cannot classify rays beyond it); eta1/eta2 = " +
          std::to_string(ratio) + ": use --precision float");
  }
}

template <class Real>
bool overlaps(std::span<const Real> a, std::span<const Real> b) {
  if (a.empty() || b.empty()) return false;
  auto a0 = reinterpret_cast<std::uintptr_t>(a.data()), a1 = a0 + a.size_bytes();
  auto b0 = reinterpret_cast<std::uintptr_t>(b.data()), b1 = b0 + b.size_bytes();
  return a0 < b1 && b0 < a1;
}

std::size_t buffer_bytes(const cl::Buffer& b) {
  return cl_checked("clGetMemObjectInfo(CL_MEM_SIZE)", [&] { return b.getInfo<CL_MEM_SIZE>(); });
}

// Fills outputs with values no successful trace produces, so a failed call cannot pass for a
// result: NaN directions and status 255.
template <class Real>
void poison(const HostBatch<Real>& h) {
  for (std::span<Real> o : {h.transmitted, h.reflected, h.reflectance, h.reflectance_s,
                            h.reflectance_p, h.eta, h.cos_theta_t})
    std::fill(o.begin(), o.end(), std::numeric_limits<Real>::quiet_NaN());
  std::fill(h.status.begin(), h.status.end(), std::uint8_t{255});
}

/// Whether this launch asks the kernel for streaming stores (TraceOptions::streaming).
bool streaming_stores(const DeviceInfo& device, const KernelConfig& c, const DeviceBatch& b,
                      TraceOptions::Streaming mode) {
  if (mode == TraceOptions::Streaming::always) return true;
  if (mode == TraceOptions::Streaming::never || !device.is_cpu) return false;
  // oct32 is bound by its encoding, not by memory: streaming stores measured 0.67x there.
  if (c.layout == Layout::oct32) return false;
  // With more than four output arrays streaming stores collapsed (the effects ladder's
  // polarised step: 3.8x slower than ordinary stores), presumably out of write-combining
  // buffers; up to four (T, R, status, reflectance) they gained 10-32 % there
  // (docs/benchmark.md).
  const Outputs& o = c.outputs;
  const int arrays = o.transmitted + o.reflected + o.status + o.reflectance + o.reflectance_s +
                     o.reflectance_p + o.eta + o.cos_theta_t;
  if (arrays > 4) return false;
  // Bytes one launch reads and writes: past the cache, written lines are evicted before anyone
  // reads them, so reading them in first (write-allocate) is wasted traffic.
  const std::size_t vec = bytes_per_vector(c.layout, c.precision);
  const std::size_t scalar = bytes_per_scalar(c.layout, c.precision);
  const std::size_t per_ray =
      vec * (2 + o.transmitted + o.reflected) + o.status +
      scalar * (o.reflectance + o.reflectance_s + o.reflectance_p + o.eta + o.cos_theta_t);
  // A quarter of the cache: at 2^21 rays (103 MB, 0.4 of this machine's 260 MiB L3) streaming
  // stores already measured 1.44x faster (planar float), while a batch of a few tens of MB
  // keeps its outputs in the cache for whoever reads them next.
  return static_cast<double>(b.count) * static_cast<double>(per_ray) >
         static_cast<double>(device.global_cache_bytes) / 4;
}

void set_kernel_args(Engine::Impl::PooledKernel& k, const DeviceBatch& b, const EffectInputs& fx,
                     double eta1, double eta2, Precision precision, bool stream) {
  cl_uint a = 0;
  auto view_arg = [&](const BufferView& v) {
    k.set(a++, v.buffer);
    // 0 for an absent buffer: the kernel's alignment test ORs every output address.
    k.set(a++, static_cast<cl_ulong>(v.buffer() != nullptr ? v.offset : 0));
  };
  for (const BufferView* v : {&b.incident, &b.normal, &b.transmitted, &b.reflected, &b.status,
                              &b.reflectance, &b.reflectance_s, &b.reflectance_p, &b.eta,
                              &b.cos_theta_t, &fx.wavelength, &fx.interface_index})
    view_arg(*v);
  k.set(a++, fx.interfaces);
  k.set(a++, static_cast<cl_uint>(fx.interface_count));
  k.set(a++, static_cast<cl_ulong>(b.count));
  k.set(a++, static_cast<cl_ulong>(b.plane_stride != 0 ? b.plane_stride : b.count));
  if (needs_fp64(precision)) {
    k.set(a++, static_cast<cl_double>(eta1));
    k.set(a++, static_cast<cl_double>(eta2));
  } else {
    k.set(a++, static_cast<cl_float>(eta1));
    k.set(a++, static_cast<cl_float>(eta2));
  }
  k.set(a++, static_cast<cl_uint>(stream ? 1 : 0));
}

Outputs outputs_of(const DeviceBatch& b) {
  auto has = [](const BufferView& v) { return v.buffer() != nullptr; };
  Outputs o;
  o.transmitted = has(b.transmitted);
  o.reflected = has(b.reflected);
  o.status = has(b.status);
  o.reflectance = has(b.reflectance);
  o.reflectance_s = has(b.reflectance_s);
  o.reflectance_p = has(b.reflectance_p);
  o.eta = has(b.eta);
  o.cos_theta_t = has(b.cos_theta_t);
  return o;
}

}  // namespace

KernelConfig Engine::config_for(const TraceOptions& options, Layout layout, Outputs outputs,
                                const EffectInputs& fx) const {
  KernelConfig c = config_for(options, layout, outputs);
  c.tir_handling = fx.tir_handling;
  c.tir_policy = fx.tir_policy;
  c.fresnel = fx.fresnel;
  c.indices = fx.indices;
  c.per_ray_interface = fx.interface_index.buffer() != nullptr;
  if ((outputs.reflectance || outputs.reflectance_s || outputs.reflectance_p) &&
      fx.fresnel == FresnelModel::none)
    throw ArgumentError("a reflectance output needs a Fresnel model (schlick or exact)");
  if ((outputs.reflectance_s || outputs.reflectance_p) && fx.fresnel != FresnelModel::exact)
    throw ArgumentError("reflectance_s and reflectance_p need the exact Fresnel model");
  if (fx.indices != IndexSource::arguments &&
      (fx.interfaces() == nullptr || fx.interface_count == 0))
    throw ArgumentError("per-ray indices need the interface table and its interface_count");
  if ((fx.indices == IndexSource::formula || fx.indices == IndexSource::table) &&
      fx.wavelength.buffer() == nullptr)
    throw ArgumentError("dispersion (formula or table) needs the per-ray wavelength buffer");
  if (c.per_ray_interface && fx.indices == IndexSource::arguments)
    throw ArgumentError(
        "per-ray interface indices need an interface table (IndexSource::interfaces, "
        "formula or table)");
  return c;
}

cl::Event Engine::enqueue_trace(const DeviceBatch& b, double eta1, double eta2,
                                const TraceOptions& options,
                                const std::vector<cl::Event>& wait_for) {
  return enqueue_trace(b, EffectInputs{}, eta1, eta2, options, wait_for);
}

cl::Event Engine::enqueue_trace(const DeviceBatch& b, const EffectInputs& fx, double eta1,
                                double eta2, const TraceOptions& options,
                                const std::vector<cl::Event>& wait_for) {
  return enqueue_trace_on(impl_->queue, b, fx, eta1, eta2, options, wait_for);
}

cl::Event Engine::enqueue_trace_on(const cl::CommandQueue& queue, const DeviceBatch& b,
                                   const EffectInputs& fx, double eta1, double eta2,
                                   const TraceOptions& options,
                                   const std::vector<cl::Event>& wait_for) {
  if (fx.indices == IndexSource::arguments) check_indices(eta1, eta2, options.precision);
  Outputs outs = outputs_of(b);
  if (!outs.any()) throw ArgumentError("enqueue_trace: no output buffer given");
  if (b.incident.buffer() == nullptr) throw ArgumentError("enqueue_trace: incident buffer is null");
  if (b.normal.buffer() == nullptr) throw ArgumentError("enqueue_trace: normal buffer is null");
  if ((b.layout == Layout::half || b.layout == Layout::oct32) && stores_double(options.precision))
    throw ArgumentError("layout '" + std::string(to_string(b.layout)) +
                        "' stores compact vectors; precision 'double' stores doubles: use float, "
                        "float-correct or mixed");
  KernelConfig config = config_for(options, b.layout, outs, fx);
  const std::size_t scalar_bytes = bytes_per_scalar(b.layout, options.precision);
  const std::size_t stride = b.plane_stride != 0 ? b.plane_stride : b.count;
  if (b.layout == Layout::planar && stride < b.count)
    throw ArgumentError("enqueue_trace: plane_stride " + std::to_string(stride) +
                        " is smaller than count " + std::to_string(b.count));
  enum class Kind { vector, scalar, byte, index };
  auto check_size = [&](const BufferView& v, const char* name, Kind kind) {
    if (v.buffer() == nullptr) return;
    if (std::max({b.count, v.offset, stride}) > (std::size_t{1} << 56))  // else `need` can wrap
      throw ArgumentError("enqueue_trace: " + std::string(name) + " buffer: count " +
                          std::to_string(b.count) + ", offset " + std::to_string(v.offset) +
                          " or plane_stride " + std::to_string(stride) + " exceeds 2^56 rays");
    if (v.buffer.getInfo<CL_MEM_CONTEXT>()() != impl_->context())  // drivers need not check it
      throw ArgumentError("enqueue_trace: " + std::string(name) + " buffer is of another context");
    std::size_t need = 0;
    switch (kind) {
      case Kind::byte:
        need = v.offset + b.count;
        break;
      case Kind::index:
        need = (v.offset + b.count) * 4;
        break;
      case Kind::scalar:
        need = (v.offset + b.count) * scalar_bytes;
        break;
      case Kind::vector:
        need = b.layout == Layout::planar
                   ? (2 * stride + v.offset + b.count) * scalar_bytes
                   : (v.offset + b.count) * bytes_per_vector(b.layout, options.precision);
        break;
    }
    std::size_t have = buffer_bytes(v.buffer);
    if (have < need)
      throw ArgumentError("enqueue_trace: " + std::string(name) + " buffer holds " +
                          std::to_string(have) + " bytes; " + std::to_string(b.count) +
                          " rays at offset " + std::to_string(v.offset) + " in layout " +
                          std::string(to_string(b.layout)) + " need " + std::to_string(need));
  };
  check_size(b.incident, "incident", Kind::vector);
  check_size(b.normal, "normal", Kind::vector);
  check_size(b.transmitted, "transmitted", Kind::vector);
  check_size(b.reflected, "reflected", Kind::vector);
  check_size(b.status, "status", Kind::byte);
  check_size(b.reflectance, "reflectance", Kind::scalar);
  check_size(b.reflectance_s, "reflectance_s", Kind::scalar);
  check_size(b.reflectance_p, "reflectance_p", Kind::scalar);
  check_size(b.eta, "eta", Kind::scalar);
  check_size(b.cos_theta_t, "cos_theta_t", Kind::scalar);
  check_size(fx.wavelength, "wavelength", Kind::scalar);
  check_size(fx.interface_index, "interface_index", Kind::index);

  cl::Event event;
  if (b.count == 0) {
    cl_checked("clEnqueueMarkerWithWaitList",
               [&] { return impl_->queue.enqueueMarkerWithWaitList(&wait_for, &event); });
    return event;
  }
  KernelLease lease(*impl_, config);
  const std::size_t per_item = static_cast<std::size_t>(config.rays_per_item);
  try {
    set_kernel_args(lease.get(), b, fx, eta1, eta2, options.precision,
                    streaming_stores(impl_->info, config, b, options.streaming));
    const std::size_t items = (b.count + per_item - 1) / per_item;
    if (per_item >= 8) {
      // An explicit work-group size for the wide builds: PoCL gives a work-group of up to 4096
      // work-items one stack frame holding a copy of every value it cannot keep in registers
      // per work-item, and for 16 double lanes that frame outgrew its thread's stack
      // (SIGSEGV). 256 measured as fast as PoCL's choice (docs/benchmark.md). Work-items past
      // the last ray do nothing.
      const std::size_t local = lease.get().local_size;
      queue.enqueueNDRangeKernel(lease.get().kernel, cl::NullRange,
                                 cl::NDRange((items + local - 1) / local * local),
                                 cl::NDRange(local), &wait_for, &event);
    } else {
      queue.enqueueNDRangeKernel(lease.get().kernel, cl::NullRange, cl::NDRange(items),
                                 cl::NullRange, &wait_for, &event);
    }
  } catch (const cl::Error& e) {
    // The message is built only on failure: this is the per-call hot path.
    throw OpenCLError(e.err(), e.what(),
                      "launching refract_batch (" + config.build_options() + ")");
  }
  return event;
}

template <class Real>
void trace_host_batch(Engine& engine, Engine::Impl& impl, const HostBatch<Real>& h,
                      const EffectInputs& fx_in, double eta1, double eta2,
                      const TraceOptions& options) {
  constexpr bool is_double = std::is_same_v<Real, double>;
  if (stores_double(options.precision) != is_double)
    throw ArgumentError("precision '" + std::string(to_string(options.precision)) +
                        "' stores rays as " +
                        (stores_double(options.precision) ? "double" : "float") +
                        " but the arrays are " + (is_double ? "double" : "float"));
  if (fx_in.indices == IndexSource::arguments) check_indices(eta1, eta2, options.precision);
  if (h.incident.size() % 3 != 0)
    throw ArgumentError("incident holds " + std::to_string(h.incident.size()) +
                        " values; packed xyz rays need a multiple of 3");
  if (h.normal.size() != h.incident.size())
    throw ArgumentError("normal holds " + std::to_string(h.normal.size()) +
                        " values but incident " + std::to_string(h.incident.size()) +
                        "; they must describe the same rays");
  const std::size_t n = h.incident.size() / 3;
  auto check_size = [&](std::size_t size, std::size_t want, const char* name) {
    if (size != 0 && size != want)
      throw ArgumentError(std::string(name) + " holds " + std::to_string(size) + " values; " +
                          std::to_string(n) + " rays need " + std::to_string(want) +
                          " (or none, for an output not wanted)");
  };
  check_size(h.transmitted.size(), 3 * n, "transmitted");
  check_size(h.reflected.size(), 3 * n, "reflected");
  check_size(h.status.size(), n, "status");
  check_size(h.reflectance.size(), n, "reflectance");
  check_size(h.reflectance_s.size(), n, "reflectance_s");
  check_size(h.reflectance_p.size(), n, "reflectance_p");
  check_size(h.eta.size(), n, "eta");
  check_size(h.cos_theta_t.size(), n, "cos_theta_t");
  check_size(h.wavelength.size(), n, "wavelength");
  check_size(h.interface_index.size(), n, "interface_index");
  Outputs outs;
  outs.transmitted = !h.transmitted.empty();
  outs.reflected = !h.reflected.empty();
  outs.status = !h.status.empty();
  outs.reflectance = !h.reflectance.empty();
  outs.reflectance_s = !h.reflectance_s.empty();
  outs.reflectance_p = !h.reflectance_p.empty();
  outs.eta = !h.eta.empty();
  outs.cos_theta_t = !h.cos_theta_t.empty();
  if (n > 0 && !outs.any()) throw ArgumentError("trace: no output wanted (every output is empty)");
  const std::pair<std::span<const Real>, const char*> outputs[] = {
      {h.transmitted, "transmitted"},     {h.reflected, "reflected"},
      {h.reflectance, "reflectance"},     {h.reflectance_s, "reflectance_s"},
      {h.reflectance_p, "reflectance_p"}, {h.eta, "eta"},
      {h.cos_theta_t, "cos_theta_t"}};
  for (std::size_t a = 0; a < std::size(outputs); ++a) {
    auto [o, name] = outputs[a];
    if (overlaps(o, h.incident) || overlaps(o, h.normal) || overlaps(o, h.wavelength))
      throw ArgumentError(std::string(name) + " overlaps an input array; use separate memory");
    for (std::size_t b = a + 1; b < std::size(outputs); ++b)
      if (overlaps(o, outputs[b].first))
        throw ArgumentError(std::string(name) + " and " + outputs[b].second +
                            " overlap; use separate memory");
  }
  // Rejects inconsistent effects and bad options before anything runs.
  EffectInputs probe = fx_in;
  if (!h.wavelength.empty())
    probe.wavelength.buffer = cl::Buffer(impl.context, CL_MEM_READ_ONLY, 4);
  if (!h.interface_index.empty())
    probe.interface_index.buffer = cl::Buffer(impl.context, CL_MEM_READ_ONLY, 4);
  engine.config_for(options, Layout::packed, outs, probe);
  if (n == 0) return;

  const bool zero_copy = engine.zero_copy();
  std::size_t chunk = engine.max_rays_per_launch(Layout::packed, options.precision);
  if (!zero_copy) {
    // Device memory of its own: every buffer of the two chunks in flight must fit in it at once,
    // with a quarter left for everything else (the per-buffer allocation limit alone can be a
    // quarter of the memory on GPUs).
    std::size_t bytes_per_ray = 0;
    for (std::size_t size :
         {h.incident.size(), h.normal.size(), h.transmitted.size(), h.reflected.size(),
          h.reflectance.size(), h.reflectance_s.size(), h.reflectance_p.size(), h.eta.size(),
          h.cos_theta_t.size(), h.wavelength.size()})
      bytes_per_ray += size / std::max<std::size_t>(n, 1) * sizeof(Real);
    bytes_per_ray += h.status.size() / std::max<std::size_t>(n, 1) +
                     4 * (h.interface_index.size() / std::max<std::size_t>(n, 1));
    const std::uint64_t budget = impl.info.global_memory_bytes / 4 * 3 / 2;  // per slot
    chunk = std::max<std::size_t>(1, std::min<std::size_t>(chunk, budget / bytes_per_ray));
  }
  try {
    // Two slots of device buffers: on devices with memory of their own, chunk k+1 is uploaded on
    // the second queue while chunk k computes on the first; zero-copy devices need no transfers.
    struct Slot {
      cl::CommandQueue queue;
      cl::Event done;
    };
    Slot slots[2] = {{impl.queue, {}}, {zero_copy ? impl.queue : impl.transfer_queue(), {}}};
    std::size_t index = 0;
    for (std::size_t first = 0; first < n; first += chunk, ++index) {
      Slot& slot = slots[index % 2];
      if (slot.done() != nullptr) slot.done.wait();  // at most two chunks in flight
      cl::CommandQueue& q = slot.queue;
      const std::size_t count = std::min(chunk, n - first);
      DeviceBatch b;
      b.layout = Layout::packed;
      b.count = count;
      EffectInputs fx = fx_in;
      std::vector<std::pair<cl::Buffer, std::pair<void*, std::size_t>>> readbacks;
      std::vector<cl::Event> uploads;
      cl_checked("preparing buffers for " + std::to_string(count) + " rays", [&] {
        auto input = [&](const void* data, std::size_t bytes) {
          if (zero_copy)
            return cl::Buffer(impl.context, CL_MEM_READ_ONLY | CL_MEM_USE_HOST_PTR, bytes,
                              const_cast<void*>(data));
          cl::Buffer buf(impl.context, CL_MEM_READ_ONLY, bytes);
          cl::Event e;
          q.enqueueWriteBuffer(buf, CL_FALSE, 0, bytes, data, nullptr, &e);
          uploads.push_back(e);
          return buf;
        };
        auto output = [&](void* data, std::size_t bytes) {
          cl::Buffer buf =
              zero_copy
                  ? cl::Buffer(impl.context, CL_MEM_WRITE_ONLY | CL_MEM_USE_HOST_PTR, bytes, data)
                  : cl::Buffer(impl.context, CL_MEM_WRITE_ONLY, bytes);
          readbacks.push_back({buf, {data, bytes}});
          return buf;
        };
        // Zero-copy: PoCL's host<->device copies are single-threaded and cost several times the
        // kernel (docs/benchmark.md); on shared memory the kernel works in place.
        const std::size_t vec_bytes = 3 * count * sizeof(Real), scalar_bytes = count * sizeof(Real);
        b.incident.buffer = input(h.incident.data() + 3 * first, vec_bytes);
        b.normal.buffer = input(h.normal.data() + 3 * first, vec_bytes);
        if (!h.wavelength.empty())
          fx.wavelength.buffer = input(h.wavelength.data() + first, scalar_bytes);
        if (!h.interface_index.empty())
          fx.interface_index.buffer = input(h.interface_index.data() + first, 4 * count);
        if (outs.transmitted)
          b.transmitted.buffer = output(h.transmitted.data() + 3 * first, vec_bytes);
        if (outs.reflected) b.reflected.buffer = output(h.reflected.data() + 3 * first, vec_bytes);
        if (outs.status) b.status.buffer = output(h.status.data() + first, count);
        if (outs.reflectance)
          b.reflectance.buffer = output(h.reflectance.data() + first, scalar_bytes);
        if (outs.reflectance_s)
          b.reflectance_s.buffer = output(h.reflectance_s.data() + first, scalar_bytes);
        if (outs.reflectance_p)
          b.reflectance_p.buffer = output(h.reflectance_p.data() + first, scalar_bytes);
        if (outs.eta) b.eta.buffer = output(h.eta.data() + first, scalar_bytes);
        if (outs.cos_theta_t)
          b.cos_theta_t.buffer = output(h.cos_theta_t.data() + first, scalar_bytes);
        return 0;
      });
      cl::Event kernel = engine.enqueue_trace_on(q, b, fx, eta1, eta2, options, uploads);
      cl_checked("reading back the results", [&] {
        std::vector<cl::Event> after{kernel};
        cl::Event last = kernel;
        for (auto& [buf, host] : readbacks) {
          if (zero_copy) {
            // Mapping is what makes the host pointer's contents defined after the kernel.
            void* p = q.enqueueMapBuffer(buf, CL_FALSE, CL_MAP_READ, 0, host.second, &after);
            q.enqueueUnmapMemObject(buf, p, nullptr, &last);
          } else {
            q.enqueueReadBuffer(buf, CL_FALSE, 0, host.second, host.first, &after, &last);
          }
        }
        slot.done = last;
        return 0;
      });
    }
    cl_checked("clFinish", [&] {
      for (Slot& slot : slots) slot.queue.finish();
      return 0;
    });
  } catch (...) {
    // Wait for whatever was enqueued before touching the outputs, then make them unmistakably
    // invalid.
    try {
      impl.queue.finish();
      if (!zero_copy) impl.transfer_queue().finish();
    } catch (...) {
    }
    poison(h);
    throw;
  }
}

template void trace_host_batch<float>(Engine&, Engine::Impl&, const HostBatch<float>&,
                                      const EffectInputs&, double, double, const TraceOptions&);
template void trace_host_batch<double>(Engine&, Engine::Impl&, const HostBatch<double>&,
                                       const EffectInputs&, double, double, const TraceOptions&);

namespace {
template <class Real>
HostBatch<Real> basic_batch(std::span<const Real> incident, std::span<const Real> normal,
                            HostResults<Real> out) {
  HostBatch<Real> h;
  h.incident = incident;
  h.normal = normal;
  h.transmitted = out.transmitted;
  h.reflected = out.reflected;
  h.status = out.status;
  return h;
}
}  // namespace

void Engine::trace(std::span<const float> incident, std::span<const float> normal, double eta1,
                   double eta2, HostResults<float> out, const TraceOptions& options) {
  trace_host_batch<float>(*this, *impl_, basic_batch(incident, normal, out), EffectInputs{}, eta1,
                          eta2, options);
}

void Engine::trace(std::span<const double> incident, std::span<const double> normal, double eta1,
                   double eta2, HostResults<double> out, const TraceOptions& options) {
  trace_host_batch<double>(*this, *impl_, basic_batch(incident, normal, out), EffectInputs{}, eta1,
                           eta2, options);
}

}  // namespace refract
