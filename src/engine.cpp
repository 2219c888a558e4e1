#include <chrono>

#include "engine_impl.hpp"
#include "refract/kernel_source.hpp"

namespace refract {

std::string_view to_string(Layout l) {
  switch (l) {
    case Layout::packed:
      return "packed";
    case Layout::xyzw:
      return "xyzw";
    case Layout::planar:
      return "planar";
    case Layout::half:
      return "half";
    case Layout::oct32:
      return "oct32";
  }
  return "unknown";
}

std::optional<Layout> parse_layout(std::string_view s) {
  for (Layout l : {Layout::packed, Layout::xyzw, Layout::planar, Layout::half, Layout::oct32})
    if (to_string(l) == s) return l;
  return std::nullopt;
}

std::size_t values_per_ray(Layout l) {
  return l == Layout::xyzw ? 4 : l == Layout::oct32 ? 1 : 3;
}

std::size_t bytes_per_scalar(Layout l, Precision p) {
  if (l == Layout::half || l == Layout::oct32) return 4;
  return stores_double(p) ? 8 : 4;
}

std::size_t bytes_per_vector(Layout l, Precision p) {
  switch (l) {
    case Layout::half:
      return 6;
    case Layout::oct32:
      return 4;
    case Layout::xyzw:
      return 4 * bytes_per_scalar(l, p);
    default:
      return 3 * bytes_per_scalar(l, p);
  }
}

namespace {
bool valid_rays_per_item(int n) {
  return n == 1 || n == 4 || n == 8 || n == 16;
}
}  // namespace

void KernelConfig::check() const {
  auto in_range = [](auto value, auto last, const char* field) {
    const int v = static_cast<int>(value);
    if (v < 0 || v > static_cast<int>(last))
      throw ArgumentError(std::string("KernelConfig::") + field + " is " + std::to_string(v) +
                          ", not one of its enumerators");
  };
  in_range(method, Method::other, "method");
  in_range(form, Form::stable, "form");
  in_range(precision, Precision::float64, "precision");
  in_range(layout, Layout::oct32, "layout");
  in_range(tir_policy, TirPolicy::reflect, "tir_policy");
  in_range(fresnel, FresnelModel::exact, "fresnel");
  in_range(indices, IndexSource::table, "indices");
  if (!valid_rays_per_item(rays_per_item))
    throw ArgumentError("KernelConfig::rays_per_item is " + std::to_string(rays_per_item) +
                        "; it must be 1, 4, 8 or 16");
  if (!outputs.any()) throw ArgumentError("KernelConfig::outputs selects no output");
  if ((layout == Layout::half || layout == Layout::oct32) && stores_double(precision))
    throw ArgumentError("KernelConfig: the " + std::string(to_string(layout)) +
                        " layout stores float; precision double stores double");
  if (per_ray_interface && indices == IndexSource::arguments)
    throw ArgumentError(
        "KernelConfig::per_ray_interface needs indices from an interface or dispersion table, "
        "not IndexSource::arguments");
}

std::uint64_t KernelConfig::key() const {
  // Bit fields wide enough for every enumerator (check() keeps values in range).
  std::uint64_t k = 0;
  auto put = [&k](std::uint64_t value, int bits) { k = (k << bits) | value; };
  put(static_cast<std::uint64_t>(method), 2);
  put(static_cast<std::uint64_t>(form), 1);
  put(static_cast<std::uint64_t>(precision), 3);
  put(static_cast<std::uint64_t>(layout), 3);
  put(static_cast<std::uint64_t>(rays_per_item), 5);
  for (bool b : {outputs.transmitted, outputs.reflected, outputs.status, outputs.reflectance,
                 outputs.reflectance_s, outputs.reflectance_p, outputs.eta, outputs.cos_theta_t})
    put(b ? 1 : 0, 1);
  put(tir_handling ? 1 : 0, 1);
  put(static_cast<std::uint64_t>(tir_policy), 2);
  put(static_cast<std::uint64_t>(fresnel), 2);
  put(static_cast<std::uint64_t>(indices), 2);
  put(per_ray_interface ? 1 : 0, 1);
  return k;
}

std::string KernelConfig::build_options() const {
  std::string o = "-cl-std=CL1.2";
  o += " -DREFRACT_METHOD_NAME=refract_" + std::string(to_string(method)) + "_" +
       std::string(to_string(form));
  if (method == Method::whitted) o += " -DREFRACT_METHOD_WHITTED";
  o += " -DREFRACT_LAYOUT=" + std::to_string(static_cast<int>(layout));
  o += " -DREFRACT_RAYS_PER_ITEM=" + std::to_string(rays_per_item);
  if (outputs.transmitted) o += " -DREFRACT_WRITE_TRANSMITTED";
  if (outputs.reflected) o += " -DREFRACT_WRITE_REFLECTED";
  if (outputs.status) o += " -DREFRACT_WRITE_STATUS";
  if (outputs.reflectance) o += " -DREFRACT_WRITE_REFLECTANCE";
  if (outputs.reflectance_s) o += " -DREFRACT_WRITE_REFLECTANCE_S";
  if (outputs.reflectance_p) o += " -DREFRACT_WRITE_REFLECTANCE_P";
  if (outputs.eta) o += " -DREFRACT_WRITE_ETA";
  if (outputs.cos_theta_t) o += " -DREFRACT_WRITE_COS_THETA_T";
  if (!tir_handling) o += " -DREFRACT_NO_TIR";
  if (tir_policy != TirPolicy::zero)
    o += " -DREFRACT_TIR_POLICY=" + std::to_string(static_cast<int>(tir_policy));
  if (fresnel != FresnelModel::none)
    o += " -DREFRACT_FRESNEL=" + std::to_string(static_cast<int>(fresnel));
  if (indices != IndexSource::arguments)
    o += " -DREFRACT_INDICES=" + std::to_string(static_cast<int>(indices));
  if (per_ray_interface) o += " -DREFRACT_PER_RAY_INTERFACE";
  switch (precision) {
    case Precision::float_fast:
      o += " -DREFRACT_FAST -cl-fast-relaxed-math";
      break;
    case Precision::float32:
      break;
    case Precision::float_correct:
      o += " -cl-fp32-correctly-rounded-divide-sqrt";
      break;
    case Precision::mixed:
      o += " -DREFRACT_COMPUTE_DOUBLE";
      break;
    case Precision::float64:
      o += " -DREFRACT_COMPUTE_DOUBLE -DREFRACT_STORAGE_DOUBLE";
      break;
  }
  return o;
}

namespace {

/// Rays per work-item when the caller leaves it to the library. On CPUs (PoCL leaves one-ray
/// kernels scalar) the fastest lane count measured side by side at 2^20 and 2^24 rays
/// (docs/benchmark.md, "Rays per work-item"): 16 float lanes (one AVX-512 register), but 8 for
/// xyzw (its 16-lane transpose compiled to slower code) and 8 where the arithmetic is double
/// (16 double lanes are two registers per value and spilled). Other devices: 4, not measured (no
/// GPU was available).
int automatic_rays_per_item(const DeviceInfo& device, Layout layout, Precision precision) {
  if (!device.is_cpu) return 4;
  return layout == Layout::xyzw || needs_fp64(precision) ? 8 : 16;
}

DeviceInfo info_for(const cl::Device& device) {
  // Find the device in list_devices()'s order so indices mean the same everywhere.
  std::vector<cl::Platform> platforms;
  cl::Platform::get(&platforms);
  for (const DeviceInfo& d : list_devices()) {
    std::vector<cl::Device> devices;
    platforms.at(d.platform_index).getDevices(CL_DEVICE_TYPE_ALL, &devices);
    if (devices.at(d.device_index)() == device()) return d;
  }
  throw ArgumentError("the command queue's device is not among the installed OpenCL devices");
}

}  // namespace

Engine::Engine(const DeviceSelector& selector) : impl_(std::make_unique<Impl>()) {
  std::vector<DeviceInfo> devices = list_devices();
  impl_->info = select_device(devices, selector);
  cl_checked("opening " + impl_->info.describe(), [&] {
    std::vector<cl::Platform> platforms;
    cl::Platform::get(&platforms);
    std::vector<cl::Device> devs;
    platforms.at(impl_->info.platform_index).getDevices(CL_DEVICE_TYPE_ALL, &devs);
    impl_->device = devs.at(impl_->info.device_index);
    impl_->context = cl::Context(impl_->device);
    impl_->queue = cl::CommandQueue(impl_->context, impl_->device);
    return 0;
  });
}

Engine::Engine(cl_context context, cl_command_queue queue) : impl_(std::make_unique<Impl>()) {
  if (context == nullptr) throw ArgumentError("Engine(context, queue): context is null");
  if (queue == nullptr) throw ArgumentError("Engine(context, queue): queue is null");
  cl_checked("adopting the caller's context and queue", [&] {
    impl_->context = cl::Context(context, /*retainObject=*/true);
    impl_->queue = cl::CommandQueue(queue, /*retainObject=*/true);
    if (impl_->queue.getInfo<CL_QUEUE_CONTEXT>()() != context)
      throw ArgumentError("Engine(context, queue): the queue belongs to another context");
    impl_->device = impl_->queue.getInfo<CL_QUEUE_DEVICE>();
    return 0;
  });
  impl_->info = info_for(impl_->device);
}

Engine::~Engine() = default;
Engine::Engine(Engine&&) noexcept = default;
Engine& Engine::operator=(Engine&&) noexcept = default;

const DeviceInfo& Engine::device() const {
  return impl_->info;
}
const cl::Context& Engine::context() const {
  return impl_->context;
}
const cl::CommandQueue& Engine::queue() const {
  return impl_->queue;
}

KernelConfig Engine::config_for(const TraceOptions& options, Layout layout, Outputs outputs) const {
  KernelConfig c;
  c.method = options.method;
  c.form = options.form;
  c.precision = options.precision;
  c.layout = layout;
  c.outputs = outputs;
  if (options.rays_per_item != 0 && !valid_rays_per_item(options.rays_per_item))
    throw ArgumentError("TraceOptions::rays_per_item is " + std::to_string(options.rays_per_item) +
                        "; it must be 0 (automatic), 1, 4, 8 or 16");
  c.rays_per_item = options.rays_per_item != 0
                        ? options.rays_per_item
                        : automatic_rays_per_item(impl_->info, layout, options.precision);
  return c;
}

Engine::Impl::CachedProgram& Engine::Impl::get_program(const KernelConfig& config) {
  config.check();
  const std::uint64_t key = config.key();
  std::unique_lock lock(mutex);
  for (;;) {
    if (auto it = programs.find(key); it != programs.end()) {
      ++stats.cache_hits;
      return it->second;
    }
    if (!building[key]) break;
    built.wait(lock);  // another thread is building this configuration: use its result
  }
  building[key] = true;
  lock.unlock();
  const std::string options = config.build_options();

  if (needs_fp64(config.precision) && !info.fp64) {
    std::lock_guard relock(mutex);
    building.erase(key);
    built.notify_all();
    throw UnsupportedError("precision '" + std::string(to_string(config.precision)) +
                           "' needs double-precision arithmetic (cl_khr_fp64), which " +
                           info.describe() +
                           " does not support; use --precision float or "
                           "float-correct");
  }
  if (config.precision == Precision::float_correct && !info.correctly_rounded_sqrt) {
    std::lock_guard relock(mutex);
    building.erase(key);
    built.notify_all();
    throw UnsupportedError(
        "precision 'float-correct' needs CL_FP_CORRECTLY_ROUNDED_DIVIDE_SQRT, "
        "which " +
        info.describe() + " does not support");
  }

  cl::Program program;
  double seconds = 0;
  try {
    program = cl_checked("creating the batch program",
                         [&] { return cl::Program(context, batch_program_source()); });
    auto start = std::chrono::steady_clock::now();
    try {
      program.build({device}, options.c_str());
    } catch (const cl::Error& e) {
      std::string log;
      try {
        log = program.getBuildInfo<CL_PROGRAM_BUILD_LOG>(device);
      } catch (const cl::Error&) {
        log = "(the build log could not be read)";
      }
      throw BuildError(e.err(), log, options, info.device_name);
    }
    seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  } catch (...) {
    std::lock_guard relock(mutex);
    building.erase(key);
    built.notify_all();
    throw;
  }
  std::lock_guard relock(mutex);
  building.erase(key);
  ++stats.programs_built;
  stats.build_seconds += seconds;
  auto& entry = programs[key];
  entry.program = program;
  built.notify_all();
  return entry;
}

Engine::Impl::PooledKernel Engine::Impl::acquire_kernel(CachedProgram& p) {
  {
    std::lock_guard lock(mutex);
    if (!p.idle_kernels.empty()) {
      PooledKernel k = std::move(p.idle_kernels.back());
      p.idle_kernels.pop_back();
      return k;
    }
  }
  PooledKernel k;
  k.kernel = cl_checked("creating kernel refract_batch",
                        [&] { return cl::Kernel(p.program, "refract_batch"); });
  const std::size_t most = cl_checked("CL_KERNEL_WORK_GROUP_SIZE", [&] {
    return k.kernel.getWorkGroupInfo<CL_KERNEL_WORK_GROUP_SIZE>(device);
  });
  while (k.local_size > 1 && k.local_size > most) k.local_size /= 2;
  return k;
}

void Engine::Impl::release_kernel(CachedProgram& p, PooledKernel kernel) {
  if (kernel.kernel() == nullptr) return;
  std::lock_guard lock(mutex);
  p.idle_kernels.push_back(std::move(kernel));
}

cl::Program Engine::program(const KernelConfig& config) {
  return impl_->get_program(config).program;
}

BuildStats Engine::build_stats() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->stats;
}

void Engine::set_max_rays_per_launch(std::size_t rays) {
  impl_->max_rays_override = rays;
}

void Engine::set_zero_copy(bool enabled) {
  impl_->zero_copy_allowed = enabled;
}

bool Engine::zero_copy() const {
  return impl_->zero_copy_allowed && impl_->info.host_unified_memory;
}

std::size_t Engine::max_rays_per_launch(Layout layout, Precision precision) const {
  std::size_t bytes_per_ray = bytes_per_vector(layout, precision);
  std::size_t by_alloc = static_cast<std::size_t>(impl_->info.max_alloc_bytes / bytes_per_ray);
  const std::size_t override_rays = impl_->max_rays_override;
  if (override_rays != 0) return std::min(by_alloc, override_rays);
  return by_alloc;
}

}  // namespace refract
