// refract: launches kernels/trace.cl (the batch kernel) on device buffers: the configuration is
// chosen from a description of the batch (its layout, the outputs and inputs present), every
// buffer is checked against it, and the kernel is enqueued on the caller's queue.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "engine_impl.hpp"

namespace refract {

std::string number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

namespace {

std::size_t buffer_bytes(const cl::Buffer& b) {
  return cl_checked("clGetMemObjectInfo(CL_MEM_SIZE)", [&] { return b.getInfo<CL_MEM_SIZE>(); });
}

/// The kernel's arguments in the order of its parameters (kernels/trace.cl): a buffer and its
/// offset for every input and every output of the table, then the interface table, its size,
/// the effect table, the count, the plane stride, the two indices, the streaming flag and the
/// rays each work-item walks (with a contiguous walk; else unread).
void set_kernel_args(Engine::Impl::PooledKernel& k, const DeviceBatch& b, const EffectInputs& fx,
                     double eta1, double eta2, Precision precision, bool stream, std::size_t walk) {
  cl_uint a = 0;
  auto view_arg = [&](const BufferView& v) {
    k.set(a++, v.buffer);
    // 0 for an absent buffer: the kernel's alignment test ORs every output address.
    k.set(a++, static_cast<cl_ulong>(v.buffer() != nullptr ? v.offset : 0));
  };
  for (const auto& row : input_table) view_arg(b[row.id]);
  for (const auto& row : output_table) view_arg(b[row.id]);
  k.set(a++, fx.interfaces);
  k.set(a++, static_cast<cl_uint>(fx.interface_count));
  k.set(a++, fx.effect_table);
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
  k.set(a++, static_cast<cl_ulong>(walk));
}

}  // namespace

void check_indices(double eta1, double eta2, Precision precision) {
  auto check = [](double v, const char* name) {
    if (!std::isfinite(v) || !(v > 0))
      throw ArgumentError(std::string(name) + " = " + number(v) +
                          ": a refractive index must be finite and positive");
  };
  check(eta1, "eta1");
  check(eta2, "eta2");
  if (!needs_fp64(precision)) {
    // Float tiers take the indices as float: they must survive the conversion.
    auto check_float = [&](double v, const char* name) {
      float f = static_cast<float>(v);
      if (!std::isfinite(f) || !(f > 0))
        throw ArgumentError(std::string(name) + " = " + number(v) +
                            " is outside float's range, which precision '" +
                            std::string(to_string(precision)) +
                            "' passes the indices in; Precision::mixed and float64 take doubles");
    };
    check_float(eta1, "eta1");
    check_float(eta2, "eta2");
  }
  if (precision == Precision::float_fast) {
    // -cl-finite-math-only lets the compiler assume no Inf/NaN ever arises. The stable forms
    // keep every intermediate finite only while the ratio stays inside this range, so the tier
    // refuses what it could not classify.
    // Denormals may be flushed to zero under its options (0/0 in the index terms): the indices
    // must be normal floats.
    for (auto [v, name] : {std::pair{eta1, "eta1"}, std::pair{eta2, "eta2"}})
      if (static_cast<float>(v) < std::numeric_limits<float>::min())
        throw ArgumentError(std::string(name) + " = " + number(v) +
                            " is subnormal in float, which precision 'float-fast' may flush to "
                            "zero: it takes indices from 2^-126 (1.18e-38); Precision::float32 "
                            "handles it");
    double ratio = eta1 / eta2;
    if (!(ratio >= 0x1p-20 && ratio <= 0x1p20))
      throw ArgumentError(
          "precision 'float-fast' handles index ratios eta1/eta2 in [2^-20, 2^20] only "
          "(finite-math-only cannot classify rays beyond it); eta1/eta2 = " +
          number(ratio) + ": Precision::float32 handles it");
  }
}

KernelConfig Engine::config_for(const TraceOptions& options, Layout layout, Outputs outputs,
                                const EffectInputs& fx, const PerInput<bool>& present) const {
  KernelConfig c = config_for(options, layout, outputs);
  c.tir_handling = fx.tir_handling;
  c.tir_policy = fx.tir_policy;
  c.fresnel = fx.fresnel;
  c.indices = fx.indices;
  c.per_ray_interface = present.interface_index;
  copy_effects(c, fx);
  const std::uint32_t effects = effect_mask(fx);
  if (reads_effect_table(effects) && fx.effect_table() == nullptr)
    throw ArgumentError(effect_names(effects & effects_reading_table) +
                        " need the effect table (EffectInputs::effect_table)");
  if ((outputs.transmittance_s || outputs.transmittance_p) &&
      (!fx.film || fx.fresnel != FresnelModel::exact))
    throw ArgumentError(
        "transmittance_s and transmittance_p need EffectInputs::film and FresnelModel::exact");
  for (const auto& row : output_table)
    if (const EffectInfo* e = effect_computing(row.id);
        e && outputs.has(row.id) && !(effects & bit(e->id)))
      throw ArgumentError("the " + std::string(row.name) +
                          " output needs EffectInputs::" + std::string(e->name));
  for (const EffectInfo& row : effect_table_rows)
    if ((effects & bit(row.id)) && row.needs != 0 && !(effects & row.needs))
      throw ArgumentError("EffectInputs::" + std::string(row.name) + " is set but needs " +
                          effect_names(row.needs));
  // The per-ray inputs the effects read (the table's inputs column), given exactly when read.
  const bool dispersive = fx.indices == IndexSource::formula || fx.indices == IndexSource::table;
  for (const auto& row : input_table) {
    if (row.default_on || row.id == Input::interface_index) continue;
    const EffectInfo* reader = effect_reading(effects, row.id);
    const bool read = reader != nullptr || (row.id == Input::wavelength && dispersive);
    if (read && !present[row.id])
      throw ArgumentError(
          reader == nullptr
              ? "dispersion (IndexSource formula or table) needs the batch's wavelength"
              : "EffectInputs::" + std::string(reader->name) + " needs the batch's " +
                    std::string(row.name) + " (one per ray)");
    if (!read && present[row.id])
      throw ArgumentError(
          row.id == Input::wavelength
              ? "the batch has a wavelength but the indices do not depend on it (IndexSource "
                "arguments or interfaces) and no effect reads it"
              : "the batch has a " + std::string(row.name) + " but no effect reads it");
  }
  // What absorption and polarisation compute is all they add: each needs an output of its own.
  if (fx.absorption && !outputs.transmittance)
    throw ArgumentError("EffectInputs::absorption computes the transmittance output: give it");
  if (fx.polarisation && !outputs.any_stokes())
    throw ArgumentError(
        "EffectInputs::polarisation computes the stokes_reflected_*/stokes_transmitted_* "
        "outputs: give at least one");
  if (fx.tir_policy == TirPolicy::flag)
    throw ArgumentError(
        "EffectInputs::tir_policy is flag, a scene's policy: a kernel takes TirPolicy::zero "
        "with the status among its outputs, or reflect");
  if ((outputs.reflectance || outputs.reflectance_s || outputs.reflectance_p) &&
      fx.fresnel == FresnelModel::none)
    throw ArgumentError(
        "a reflectance output needs a Fresnel model (EffectInputs::fresnel schlick or exact)");
  if ((outputs.reflectance_s || outputs.reflectance_p) && fx.fresnel != FresnelModel::exact)
    throw ArgumentError("reflectance_s and reflectance_p need FresnelModel::exact");
  if (fx.indices != IndexSource::arguments &&
      (fx.interfaces() == nullptr || fx.interface_count == 0))
    throw ArgumentError(
        "per-ray indices need the interface table (EffectInputs::interfaces and "
        "interface_count)");
  if (present.interface_index && fx.indices == IndexSource::arguments)
    throw ArgumentError(
        "the batch's interface_index needs an interface table (IndexSource interfaces, formula "
        "or table)");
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
  // The batch's description: which buffers it holds decides the configuration.
  Outputs outs = Outputs::none();
  for (const auto& row : output_table) outs.set(row.id, b[row.id].buffer() != nullptr);
  PerInput<bool> present;
  for (const auto& row : input_table) present[row.id] = b[row.id].buffer() != nullptr;
  if (!outs.any()) throw ArgumentError("enqueue_trace: the batch has no output buffer");
  for (const auto& row : input_table)
    if (row.default_on && !present[row.id])
      throw ArgumentError("enqueue_trace: the batch's " + std::string(row.name) +
                          " buffer is null");
  if (info(b.layout).compact && stores_double(options.precision))
    throw ArgumentError("layout '" + std::string(to_string(b.layout)) +
                        "' stores compact vectors; precision 'double' stores doubles: use float, "
                        "float-correct or mixed");
  KernelConfig config = config_for(options, b.layout, outs, fx, present);
  const std::size_t stride = b.plane_stride != 0 ? b.plane_stride : b.count;
  if (info(b.layout).planar && stride < b.count)
    throw ArgumentError("enqueue_trace: plane_stride " + std::to_string(stride) +
                        " is smaller than count " + std::to_string(b.count));
  auto check_size = [&](const BufferView& v, std::string_view name, ElementKind kind) {
    if (v.buffer() == nullptr) return;
    if (std::max({b.count, v.offset, stride}) > (std::size_t{1} << 56))  // else `need` can wrap
      throw ArgumentError("enqueue_trace: " + std::string(name) + " buffer: count " +
                          std::to_string(b.count) + ", offset " + std::to_string(v.offset) +
                          " or plane_stride " + std::to_string(stride) + " exceeds 2^56 rays");
    if (v.buffer.getInfo<CL_MEM_CONTEXT>()() != impl_->context())  // drivers need not check it
      throw ArgumentError("enqueue_trace: " + std::string(name) + " buffer is of another context");
    const std::size_t need =
        kind == ElementKind::vector && info(b.layout).planar
            ? (2 * stride + v.offset + b.count) * bytes_per_scalar(b.layout, options.precision)
            : (v.offset + b.count) * element_bytes(kind, b.layout, options.precision);
    const std::size_t have = buffer_bytes(v.buffer);
    if (have < need)
      throw ArgumentError("enqueue_trace: " + std::string(name) + " buffer holds " +
                          std::to_string(have) + " bytes; " + std::to_string(b.count) +
                          " rays at offset " + std::to_string(v.offset) + " in layout " +
                          std::string(to_string(b.layout)) + " need " + std::to_string(need));
  };
  for (const auto& row : input_table) check_size(b[row.id], row.name, row.kind);
  for (const auto& row : output_table) check_size(b[row.id], row.name, row.kind);

  cl::Event event;
  if (b.count == 0) {
    // Nothing to compute; the event still follows wait_for on the caller's queue.
    cl_checked("clEnqueueMarkerWithWaitList",
               [&] { return queue.enqueueMarkerWithWaitList(&wait_for, &event); });
    return event;
  }
  KernelLease lease(*impl_, config);
  const std::size_t per_item = static_cast<std::size_t>(config.rays_per_item);
  try {
    const std::size_t local = lease.get().local_size;
    const std::size_t lane_sets = (b.count + per_item - 1) / per_item;
    std::size_t items = lane_sets, walk = per_item;
    if (config.contiguous_walk) {
      // One work-group per compute unit, each work-item a contiguous share of whole lane sets
      // (the last share ends at count; shares past it are empty).
      items = std::max<std::size_t>(1, impl_->info.compute_units) * local;
      walk = (lane_sets + items - 1) / items * per_item;
    }
    set_kernel_args(lease.get(), b, fx, eta1, eta2, options.precision,
                    streams(config, b.count, options.streaming), walk);
    // An explicit work-group size for every build, the grid rounded up to a whole number of
    // work-groups (work-items past the last ray do nothing):
    // - PoCL compiles one work-group function per distinct local size. Left to choose
    //   (NullRange), it takes the whole grid as the work-group of a small or ragged batch (1027
    //   rays at one per item: a work-group of 1027), so every new batch size compiled the kernel
    //   again (~0.2-0.4 s on 2 cores); with a fixed size a program compiles once.
    // - PoCL gives a work-group of up to 4096 work-items one stack frame holding a copy of every
    //   value it cannot keep in registers per work-item, and for 16 double lanes that frame
    //   outgrew its thread's stack (SIGSEGV).
    // 256, or less where the kernel allows less: as fast as PoCL's own choice at 2^12-2^16 rays
    // and faster at 2^24 for 1 and 4 rays per work-item (docs/results/workgroup-size-*.md).
    queue.enqueueNDRangeKernel(lease.get().kernel, cl::NullRange,
                               cl::NDRange((items + local - 1) / local * local), cl::NDRange(local),
                               &wait_for, &event);
  } catch (const cl::Error& e) {
    // The message is built only on failure: this is the per-call hot path.
    throw OpenCLError(e.err(), e.what(),
                      "launching refract_batch (" + config.build_options() + ")");
  }
  return event;
}

}  // namespace refract
