// refract: the Engine: opening a device (or adopting the caller's context and queue), the
// program cache (one build per KernelConfig, safe under concurrent first use) and the kernel pool.
#include <chrono>
#include <cstdlib>
#include <new>
#include <string_view>

#include "engine_impl.hpp"
#include "refract/host_memory.hpp"
#include "refract/kernel_source.hpp"

namespace refract {

namespace {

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
  // The device's tuned choice for this family, where the caller leaves a knob to the library.
  std::shared_ptr<const Tuning> tuning;
  const TunedChoice* tuned = nullptr;
  if (options.tuned && (options.rays_per_item == 0 || options.prefetch_rays == -1 ||
                        options.work_split == TraceOptions::WorkSplit::automatic)) {
    tuning = impl_->current_tuning();
    tuned = tuning->find({options.method, options.form, options.precision, layout});
  }
  c.rays_per_item = options.rays_per_item != 0 ? options.rays_per_item
                    : tuned                    ? tuned->rays_per_item
                            : automatic_rays_per_item(impl_->info, layout, options.precision,
                                                      options.method, options.form);
  // The tuned prefetch distance and split were measured with the tuned lane count.
  if (tuned && tuned->rays_per_item != c.rays_per_item) tuned = nullptr;
  if (options.prefetch_rays < -1 || options.prefetch_rays > max_prefetch_rays)
    throw ArgumentError("TraceOptions::prefetch_rays is " + std::to_string(options.prefetch_rays) +
                        "; it must be -1 (automatic) or in [0, " +
                        std::to_string(max_prefetch_rays) + "]");
  c.prefetch_rays = options.prefetch_rays >= 0 ? options.prefetch_rays
                    : tuned                    ? tuned->prefetch_rays
                            : automatic_prefetch_rays(impl_->info, c.rays_per_item, c.precision);
  switch (options.work_split) {
    case TraceOptions::WorkSplit::automatic:
      c.contiguous_walk =
          tuned ? tuned->contiguous_walk : automatic_contiguous_walk(impl_->info, c.precision);
      break;
    case TraceOptions::WorkSplit::interleaved:
      c.contiguous_walk = false;
      break;
    case TraceOptions::WorkSplit::contiguous:
      c.contiguous_walk = true;
      break;
    default:
      throw ArgumentError("TraceOptions::work_split is " +
                          std::to_string(static_cast<int>(options.work_split)) +
                          ": not a WorkSplit");
  }
  return c;
}

Engine::Impl::CachedProgram& Engine::Impl::get_program(const KernelConfig& config) {
  config.check();
  const KernelConfig& key = config;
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
  // However this build ends (a program, an unsupported tier, a build error), the configuration
  // stops being "being built" and every thread waiting for it wakes: under the lock, once.
  class BuildingDone {
   public:
    BuildingDone(Impl& impl, const KernelConfig& key) : impl_(impl), key_(key) {}
    BuildingDone(const BuildingDone&) = delete;
    BuildingDone& operator=(const BuildingDone&) = delete;
    ~BuildingDone() {
      std::lock_guard relock(impl_.mutex);
      impl_.building.erase(key_);
      impl_.built.notify_all();
    }

   private:
    Impl& impl_;
    const KernelConfig& key_;
  };
  const BuildingDone done(*this, key);
  std::string options = config.build_options();
  // Oclgrind 21.10 cannot run the llvm.experimental.noalias.scope.decl calls its clang leaves
  // where it inlines functions marked always_inline (kernels/types/refract_types.h,
  // REFRACT_INLINE): there the kernel functions are plain inline, which changes no result. Nor
  // has it llvm.vector.reduce.*, Clang's lowering of the lane reductions (kernels/types/lanes.h):
  // there the kernels keep OpenCL's any() and all() (the same decisions).
  if (info.platform_name.find("Oclgrind") != std::string::npos)
    options += " -DREFRACT_INLINE=inline -DREFRACT_PORTABLE_REDUCTIONS";

  if (needs_fp64(config.precision) && !info.fp64)
    throw UnsupportedError("precision '" + std::string(to_string(config.precision)) +
                           "' needs double-precision arithmetic (cl_khr_fp64), which " +
                           info.describe() +
                           " does not support; Precision::float32 and float_correct need "
                           "only float");
  if (config.precision == Precision::float_correct && !info.correctly_rounded_sqrt)
    throw UnsupportedError(
        "precision 'float-correct' needs CL_FP_CORRECTLY_ROUNDED_DIVIDE_SQRT, "
        "which " +
        info.describe() + " does not support");

  cl::Program program;
  double seconds = 0;
  program = cl_checked("creating the batch program",
                       [&] { return cl::Program(context, batch_program_source(config)); });
  // Made before the build: where the compiler runs out of memory, little or nothing is left
  // for composing a message (LLVM keeps what it took), and throwing a copy of this one only
  // shares its text.
  const Error compiler_out_of_memory(
      "out of host memory while the OpenCL compiler built the kernel for " + info.device_name +
      " (the compiler needs a few hundred MB; a memory limit such as ulimit -v, or a batch "
      "that takes the memory first, leaves it too little)");
  auto start = std::chrono::steady_clock::now();
  try {
    // REFRACT_FAULT_INJECT=build-bad-alloc: the allocation failure below, on demand (tests).
    const char* fault = std::getenv("REFRACT_FAULT_INJECT");
    if (fault != nullptr && std::string_view(fault) == "build-bad-alloc") throw std::bad_alloc();
    program.build({device}, options.c_str());
  } catch (const std::bad_alloc&) {
    // PoCL compiles in-process with LLVM, whose operator new throws std::bad_alloc through
    // PoCL's C code; the unwinding skips PoCL's unlock, and clReleaseProgram (~cl::Program)
    // then waits on that lock for ever (seen under `ulimit -v`). The program is leaked on
    // purpose so that nothing waits on it, and the failure is reported as what it is.
    program() = nullptr;
    throw compiler_out_of_memory;
  } catch (const cl::Error& e) {
    std::string log;
    try {
      log = program.getBuildInfo<CL_PROGRAM_BUILD_LOG>(device);
    } catch (const cl::Error&) {
      log = "(the build log could not be read)";
    }
    // PoCL's compiler, short of memory, can also just fail ("failed to build the program",
    // no reason): name the limit where it leaves less than the compiler takes.
    std::string note;
    try {
      const AddressSpace memory = address_space();
      if (memory.left() && *memory.left() < kPoclBuildBytes)
        note = "the compiler probably ran out of memory: " + memory.describe() +
               ", and PoCL's compiler takes about " + mebibytes(kPoclBuildBytes) +
               " more to build a kernel (raise the limit)";
    } catch (const std::bad_alloc&) {
      note.clear();  // Too little memory even to say so: the log alone.
    }
    throw BuildError(e.err(), log, options, info.device_name, note);
  }
  seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::lock_guard relock(mutex);
  ++stats.programs_built;
  stats.build_seconds += seconds;
  auto& entry = programs[key];
  entry.program = program;
  return entry;  // then `done` (after the lock is released): the waiters find it in the cache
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

TransferStats Engine::transfer_stats() const {
  return {impl_->bytes_uploaded, impl_->bytes_read_back, impl_->buffers_in_place};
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
