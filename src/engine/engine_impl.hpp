// refract: the Engine's internals, shared by engine.cpp (context, program cache),
// kernel_config.cpp, launch.cpp (the launcher of kernels/trace.cl) and host_batch.cpp (host arrays
// in chunks).
#pragma once

#include <array>
#include <atomic>
#include <bitset>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <new>
#include <optional>
#include <string>
#include <type_traits>
#include <unordered_map>
#include <utility>
#include <vector>

#include "refract/engine.hpp"
#include "refract/error.hpp"
#include "refract/tuning.hpp"

namespace refract {

/// Runs f, turning the bindings' cl::Error into OpenCLError with the error's name and the call.
template <class F>
decltype(auto) cl_checked(const std::string& context, F&& f) {
  try {
    return f();
  } catch (const cl::BuildError& e) {
    throw;  // handled where the build log is at hand
  } catch (const cl::Error& e) {
    throw OpenCLError(e.err(), e.what(), context);
  }
}

struct Engine::Impl {
  DeviceInfo info;
  cl::Context context;
  cl::Device device;
  cl::CommandQueue queue;

  /// A kernel object with the argument values last set on it: a launch sets only the scalar
  /// arguments that changed (clSetKernelArg is most of the library's per-call cost on PoCL).
  /// Arguments keep their values between launches (OpenCL 1.2, 5.9.2), so skipping an equal
  /// scalar is exact; buffers are always set (below).
  struct PooledKernel {
    // Two per input and output of the table (buffer, offset) and the kernel's other arguments
    // (kernels/trace.cl's refract_batch: the interface and effect tables, count, plane stride,
    // the two indices, the streaming flag, the walk), with room for outputs.h to grow.
    static constexpr cl_uint kMaxArgs =
        2 * static_cast<cl_uint>(input_count + output_count) + 9 + 16;
    cl::Kernel kernel;
    /// Work-group size of every launch: 256, or less where the kernel allows less.
    std::size_t local_size = 256;
    std::array<std::uint64_t, kMaxArgs> value{};  // bit pattern (cl_mem handle for buffers)
    std::bitset<kMaxArgs> known;                  // bit a: value[a] is what the kernel holds

    /// kernel.setArg(index, v) unless the kernel already holds v.
    template <class T>
    void set(cl_uint index, const T& v) {
      std::uint64_t bits = 0;
      if constexpr (std::is_same_v<T, cl::Buffer>) {
        bits = reinterpret_cast<std::uintptr_t>(v());
      } else {
        static_assert(std::is_trivially_copyable_v<T> && sizeof(T) <= sizeof(bits));
        std::memcpy(&bits, &v, sizeof(T));
      }
      if (index >= kMaxArgs) throw Error("PooledKernel: argument index beyond kMaxArgs");
      // Buffers are set every launch: an equal cl_mem handle need not be the same buffer (a
      // released one's handle is reused by the next clCreateBuffer), and a driver that resolves
      // the buffer when the argument is set (Oclgrind; GPU drivers taking its device address)
      // would keep the freed one: Oclgrind read out of bounds and left outputs unwritten.
      if (!std::is_same_v<T, cl::Buffer> && known[index] && value[index] == bits) return;
      known[index] = false;  // unknown if setArg throws
      kernel.setArg(index, v);
      value[index] = bits;
      known[index] = true;
    }
  };
  struct CachedProgram {
    cl::Program program;
    std::vector<PooledKernel> idle_kernels;  // kernels not in use by any thread
  };
  mutable std::mutex mutex;  // guards programs, stats and each CachedProgram's idle_kernels
  std::condition_variable built;
  // Keyed by the configuration itself (the source is fixed): no options string per call.
  // KernelConfig::key() is only the hash; equal keys of unequal configurations (were its packed
  // fields ever to overflow) are told apart by ==, never handed each other's program.
  struct ConfigHash {
    std::size_t operator()(const KernelConfig& c) const noexcept {
      return std::hash<std::uint64_t>{}(c.key());
    }
  };
  std::unordered_map<KernelConfig, CachedProgram, ConfigHash> programs;  // nodes: stable refs
  std::unordered_map<KernelConfig, bool, ConfigHash> building;  // being built by some thread
  BuildStats stats;
  // Settable while other threads trace (tests and tools lower them).
  std::atomic<std::size_t> max_rays_override{0};
  std::atomic<bool> zero_copy_allowed{true};
  // Engine::transfer_stats: counted as host batches enqueue their copies and in-place buffers.
  std::atomic<std::uint64_t> bytes_uploaded{0}, bytes_read_back{0}, buffers_in_place{0};
  // Engine::streaming_calibration: found once, under its own mutex (measuring launches kernels).
  std::mutex calibration_mutex;
  std::optional<StreamingCalibration> calibration;
  // Engine::tuning: found on first use (find_tuning), replaced by Engine::tune; read by every
  // config_for, hence shared and swapped under its own mutex.
  std::mutex tuning_mutex;
  // Every tuning this Engine has used stays until it goes, so that a reference Engine::tuning
  // handed out stays valid after a later tune() replaces the current one.
  std::shared_ptr<const Tuning> tuning;
  std::vector<std::shared_ptr<const Tuning>> every_tuning;
  std::shared_ptr<const Tuning> current_tuning() {
    std::lock_guard lock(tuning_mutex);
    if (!tuning) {
      tuning = std::make_shared<const Tuning>(find_tuning(info));
      every_tuning.push_back(tuning);
    }
    return tuning;
  }
  cl::CommandQueue transfers;  // second queue for overlapped chunk uploads (created on first use)

  /// The queue chunked host traces upload on while the main queue computes.
  cl::CommandQueue& transfer_queue() {
    std::lock_guard lock(mutex);
    if (transfers() == nullptr) transfers = cl::CommandQueue(context, device);
    return transfers;
  }

  CachedProgram& get_program(const KernelConfig& config);
  /// A kernel object of `program` for this thread's exclusive use; give it back with
  /// release_kernel.
  PooledKernel acquire_kernel(CachedProgram& program);
  void release_kernel(CachedProgram& program, PooledKernel kernel);
};

/// v as printf's %g writes it, for messages that name a value ("-1", "nan", "1e+38").
std::string number(double v);

/// Bytes one ray moves in `layout` and `precision`: the per-ray inputs present, read, and the
/// outputs written (host_batch.cpp sizes chunks with it, streaming.cpp launches).
inline std::size_t bytes_per_ray(Layout layout, Precision precision, const PerInput<bool>& present,
                                 Outputs outputs) {
  std::size_t bytes = 0;
  for (const auto& row : input_table)
    if (present[row.id]) bytes += element_bytes(row.kind, layout, precision);
  for (const auto& row : output_table)
    if (outputs.has(row.id)) bytes += element_bytes(row.kind, layout, precision);
  return bytes;
}

/// Whether n is a lane width the kernels are built for (1, 4, 8, 16).
bool valid_rays_per_item(int n);
/// Rays per work-item when TraceOptions::rays_per_item is 0 (kernel_config.cpp).
int automatic_rays_per_item(const DeviceInfo& device, Layout layout, Precision precision,
                            Method method, Form form);
/// The largest KernelConfig::prefetch_rays, and its value when TraceOptions::prefetch_rays is -1
/// (kernel_config.cpp).
inline constexpr int max_prefetch_rays = 4096;
int automatic_prefetch_rays(const DeviceInfo& device, int rays_per_item, Precision precision);
/// KernelConfig::contiguous_walk when TraceOptions::work_split is automatic.
bool automatic_contiguous_walk(const DeviceInfo& device, Precision precision);

/// The per-device cache files' folder: REFRACT_CACHE_DIR, else $XDG_CACHE_HOME/refract, else
/// ~/.cache/refract (empty where none can be named: nothing is cached).
std::filesystem::path cache_directory();
/// The part of a cache file's name that names the device and its driver (a hash).
std::string device_cache_key(const DeviceInfo& d);
/// FNV-1a of text, as 16 hex digits.
std::string fnv1a_hex(std::string_view text);
/// Writes a cache file whole or not at all (beside its name, then renamed); false where it could
/// not be written, which is not an error (the next run measures again).
bool write_cache_file(const std::filesystem::path& file, const std::string& text);
/// Wall-clock seconds f takes; the median of samples.
double seconds_of(const std::function<void()>& f);
double median_of(std::vector<double> samples);

/// Host memory for a zero-copy buffer: 4 KiB aligned, so every output starts on a 64-byte line.
struct AlignedBlock {
  explicit AlignedBlock(std::size_t bytes)
      : size((bytes + 4095) / 4096 * 4096),
        data(static_cast<std::byte*>(std::aligned_alloc(4096, size))) {
    if (data == nullptr) throw std::bad_alloc();
  }
  ~AlignedBlock() { std::free(data); }
  AlignedBlock(const AlignedBlock&) = delete;
  AlignedBlock& operator=(const AlignedBlock&) = delete;
  std::size_t size;
  std::byte* data;
};

/// Gives the kernel back to the cache when the launch is done (or failed).
class KernelLease {
 public:
  KernelLease(Engine::Impl& impl, const KernelConfig& config)
      : impl_(impl), program_(impl.get_program(config)), kernel_(impl.acquire_kernel(program_)) {}
  ~KernelLease() { impl_.release_kernel(program_, std::move(kernel_)); }
  KernelLease(const KernelLease&) = delete;
  KernelLease& operator=(const KernelLease&) = delete;
  Engine::Impl::PooledKernel& get() { return kernel_; }

 private:
  Engine::Impl& impl_;
  Engine::Impl::CachedProgram& program_;  // map entries never move or go away
  Engine::Impl::PooledKernel kernel_;
};

}  // namespace refract
