// refract: when the batch kernel writes with streaming (non-temporal) stores. Streaming stores skip
// the read of each output line into the cache (a third less traffic for a batch larger than the
// cache) but leave the outputs out of the cache for the next reader. Where the two balance depends
// on the machine, and a cache size reported by the device does not tell: on a shared 2-vCPU VM
// reporting a 480 MiB last-level cache a hand-written loop ran 3x faster at 49 MB with streaming
// stores. So the choice follows a measurement, made once per device and kept in a cache file.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

#include "engine_impl.hpp"

namespace refract {

std::string device_cache_key(const DeviceInfo& d) {
  // FNV-1a of the device's description: one cache file per device and driver.
  const std::string text = d.platform_name + "|" + d.platform_version + "|" + d.device_name + "|" +
                           d.device_version + "|" + d.driver_version + "|" +
                           std::to_string(d.compute_units);
  return fnv1a_hex(text);
}

std::string fnv1a_hex(std::string_view text) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : text) h = (h ^ c) * 1099511628211ull;
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return hex;
}

std::filesystem::path cache_directory() {
  if (const char* d = std::getenv("REFRACT_CACHE_DIR"); d != nullptr && *d != '\0') return d;
  if (const char* d = std::getenv("XDG_CACHE_HOME"); d != nullptr && *d != '\0')
    return std::filesystem::path(d) / "refract";
  if (const char* d = std::getenv("HOME"); d != nullptr && *d != '\0')
    return std::filesystem::path(d) / ".cache" / "refract";
  return {};
}

bool write_cache_file(const std::filesystem::path& file, const std::string& text) {
  // Written beside its final name, then renamed into place: a reader sees the old file or the
  // new one, never half of one. A cache that cannot be written is not an error.
  if (file.empty()) return false;
  std::error_code ec;
  std::filesystem::create_directories(file.parent_path(), ec);
  if (ec) return false;
  const std::filesystem::path temp =
      file.string() + ".tmp" +
      std::to_string(
          static_cast<unsigned long>(std::chrono::steady_clock::now().time_since_epoch().count()));
  {
    std::ofstream out(temp);
    if (!out) return false;
    out << text;
    if (!out.flush()) {
      out.close();
      std::filesystem::remove(temp, ec);
      return false;
    }
  }
  std::filesystem::rename(temp, file, ec);
  if (!ec) return true;
  std::filesystem::remove(temp, ec);
  return false;
}

double seconds_of(const std::function<void()>& f) {
  const auto start = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

double median_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

namespace {

/// Launches below this never stream (their time is the launch's, not memory's) and need no
/// calibration.
constexpr std::uint64_t kSmallestStreamedBytes = std::uint64_t{1} << 20;
/// The working sets measured: 2^15 .. 2^21 rays of 49 bytes (1.6 MB .. 103 MB). Above the
/// largest the largest's verdict holds.
constexpr int kCalibrationLog2[] = {15, 17, 19, 21};
constexpr int kCalibrationRounds = 5;
/// Streaming counts as faster where its median is below this fraction of the ordinary one: a tie
/// keeps ordinary stores, which leave the outputs in the cache.
constexpr double kStreamingWins = 0.95;
constexpr const char* kCacheHeader = "refract streaming calibration 1";

std::uint64_t launch_bytes(const KernelConfig& c, std::size_t count) {
  // The inputs such a launch reads: the rays, and the per-ray inputs its effects take.
  const PerInput<bool> present = inputs_read(c.indices, c.per_ray_interface, effect_mask(c));
  return static_cast<std::uint64_t>(bytes_per_ray(c.layout, c.precision, present, c.outputs)) *
         count;
}

std::filesystem::path cache_file(const DeviceInfo& d) {
  const std::filesystem::path dir = cache_directory();
  if (dir.empty()) return {};
  return dir / ("streaming-" + device_cache_key(d) + ".txt");
}

/// The calibration in the cache file, if the file is there, whole and of this device.
bool read_cache(const std::filesystem::path& file, const DeviceInfo& d, StreamingCalibration& out) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) return false;  // a FIFO would block open()
  std::ifstream in(file);
  if (!in) return false;
  std::string line;
  if (!std::getline(in, line) || line != kCacheHeader) return false;
  if (!std::getline(in, line) || line != "device " + d.describe()) return false;
  StreamingCalibration c;
  bool have_threshold = false;
  while (std::getline(in, line)) {
    std::istringstream words(line);
    std::string key;
    words >> key;
    if (key == "threshold_bytes") {
      std::string value;
      words >> value;
      if (value == "never") {
        c.threshold_bytes = StreamingCalibration::never;
      } else {
        try {
          std::size_t used = 0;
          c.threshold_bytes = std::stoull(value, &used);
          if (used != value.size()) return false;
        } catch (const std::exception&) {
          return false;
        }
      }
      have_threshold = true;
    } else if (key == "point") {
      StreamingCalibration::Point p;
      if (!(words >> p.bytes >> p.ordinary_seconds >> p.streaming_seconds)) return false;
      c.points.push_back(p);
    } else if (key == "end") {
      if (!have_threshold) return false;
      c.source = "cache " + file.string();
      out = c;
      return true;
    }
  }
  return false;  // no "end": a file cut short
}

/// Writes the calibration to its cache file (write_cache_file: whole or not at all).
void write_cache(const std::filesystem::path& file, const DeviceInfo& d,
                 const StreamingCalibration& c) {
  std::ostringstream out;
  out << kCacheHeader << "\n"
      << "device " << d.describe() << "\n";
  out << "threshold_bytes "
      << (c.threshold_bytes == StreamingCalibration::never ? std::string("never")
                                                           : std::to_string(c.threshold_bytes))
      << "\n";
  char row[128];
  for (const auto& p : c.points) {
    std::snprintf(row, sizeof row, "point %llu %.9g %.9g\n",
                  static_cast<unsigned long long>(p.bytes), p.ordinary_seconds,
                  p.streaming_seconds);
    out << row;
  }
  out << "end\n";
  write_cache_file(file, out.str());
}

StreamingCalibration measure_streaming(Engine& engine, Engine::Impl& impl);

}  // namespace

bool Engine::streams(const KernelConfig& c, std::size_t count, TraceOptions::Streaming mode) {
  if (mode == TraceOptions::Streaming::always) return true;
  if (mode == TraceOptions::Streaming::never || !impl_->info.is_cpu) return false;
  // Every layout alike: oct32, bound by its encoding, runs the same streamed and ordinary with
  // whole-vector stores (docs/results/oct32-streaming.txt; 0.67x streamed with narrower ones).
  // Any number of outputs: with every store one aligned 64-byte vector the effects ladder's
  // polarised step (six output arrays) runs 1.6x faster with streaming stores than with ordinary
  // ones (docs/benchmark.md, "What each effect costs"); with each store split in three, streaming
  // it is 3.8x slower, so the stores must stay whole vectors.
  const std::uint64_t bytes = launch_bytes(c, count);
  if (bytes < kSmallestStreamedBytes) return false;
  return bytes >= streaming_calibration().threshold_bytes;
}

const StreamingCalibration& Engine::streaming_calibration() {
  std::lock_guard lock(impl_->calibration_mutex);
  if (impl_->calibration) return *impl_->calibration;
  StreamingCalibration c;
  if (const char* env = std::getenv("REFRACT_STREAMING_THRESHOLD"); env != nullptr && *env) {
    const std::string value = env;
    c.source = "REFRACT_STREAMING_THRESHOLD";
    if (value == "never") {
      c.threshold_bytes = StreamingCalibration::never;
    } else {
      std::size_t used = 0;
      try {
        c.threshold_bytes = std::stoull(value, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != value.size() || value.empty() || value[0] == '-')
        throw ArgumentError("REFRACT_STREAMING_THRESHOLD='" + value +
                            "': a number of bytes (launches moving at least that many stream) "
                            "or 'never'");
    }
  } else if (!impl_->info.is_cpu) {
    c.source = "not a CPU device: never streams automatically";
  } else if (!read_cache(cache_file(impl_->info), impl_->info, c)) {
    c = measure_streaming(*this, *impl_);
  }
  impl_->calibration = c;
  return *impl_->calibration;
}

const StreamingCalibration& Engine::calibrate_streaming() {
  std::lock_guard lock(impl_->calibration_mutex);
  impl_->calibration = measure_streaming(*this, *impl_);
  return *impl_->calibration;
}

namespace {

/// The measurement itself (the caller holds the calibration mutex), through the public launch on
/// a queue of its own.
StreamingCalibration measure_streaming(Engine& engine, Engine::Impl& impl) {
  StreamingCalibration c;
  const std::size_t largest = std::size_t{1} << kCalibrationLog2[std::size(kCalibrationLog2) - 1];
  // One set of arrays for the largest size; smaller launches use their beginning.
  const std::size_t plane_bytes = largest * sizeof(float);
  AlignedBlock incident(3 * plane_bytes), normal(3 * plane_bytes), transmitted(3 * plane_bytes),
      reflected(3 * plane_bytes), status(largest);
  // Every ray 37 degrees from the normal, entering glass: no total internal reflection, so both
  // kinds of store write every output.
  float* i = reinterpret_cast<float*>(incident.data);
  float* n = reinterpret_cast<float*>(normal.data);
  for (std::size_t k = 0; k < largest; ++k) {
    i[k] = 0.6f, i[largest + k] = 0.0f, i[2 * largest + k] = -0.8f;
    n[k] = 0.0f, n[largest + k] = 0.0f, n[2 * largest + k] = 1.0f;
  }
  std::fill_n(transmitted.data, transmitted.size, std::byte{0});
  std::fill_n(reflected.data, reflected.size, std::byte{0});
  std::fill_n(status.data, status.size, std::byte{0});
  const cl::Context& context = impl.context;
  auto wrap = [&](AlignedBlock& b, cl_mem_flags access) {
    return cl_checked("clCreateBuffer (streaming calibration)", [&] {
      return cl::Buffer(context, access | CL_MEM_USE_HOST_PTR, b.size, b.data);
    });
  };
  DeviceBatch batch;
  batch.layout = Layout::planar;
  batch.plane_stride = largest;
  batch.incident.buffer = wrap(incident, CL_MEM_READ_ONLY);
  batch.normal.buffer = wrap(normal, CL_MEM_READ_ONLY);
  batch.transmitted.buffer = wrap(transmitted, CL_MEM_READ_WRITE);
  batch.reflected.buffer = wrap(reflected, CL_MEM_READ_WRITE);
  batch.status.buffer = wrap(status, CL_MEM_READ_WRITE);
  // A queue of its own: nothing the caller enqueued waits behind the measurement.
  cl::CommandQueue queue = cl_checked("clCreateCommandQueue (streaming calibration)",
                                      [&] { return cl::CommandQueue(context, impl.device); });
  TraceOptions ordinary, streaming;
  ordinary.streaming = TraceOptions::Streaming::never;
  streaming.streaming = TraceOptions::Streaming::always;
  volatile std::uint64_t sink = 0;
  for (int log2 : kCalibrationLog2) {
    const std::size_t count = std::size_t{1} << log2;
    // The planes are `largest` apart: a launch of `count` rays reads and writes its share of
    // each plane, and the reader reads that share too.
    auto run = [&](const TraceOptions& options) {
      batch.count = count;
      engine.enqueue_trace_on(queue, batch, EffectInputs{}, 1.0, 1.5, options);
      // The reader: every output byte, as 64-bit words into four sums (as fast as one core
      // reads, so that where the outputs are matters, not the arithmetic).
      std::uint64_t sum[4] = {0, 0, 0, 0};
      auto read_words = [&](const std::byte* p, std::size_t bytes) {
        const auto* w = reinterpret_cast<const std::uint64_t*>(p);
        std::size_t k = 0, words = bytes / 8;
        for (; k + 4 <= words; k += 4)
          sum[0] += w[k], sum[1] += w[k + 1], sum[2] += w[k + 2], sum[3] += w[k + 3];
        for (; k < words; ++k) sum[0] += w[k];
      };
      auto read_planes = [&](const cl::Buffer& b) {
        void* p = queue.enqueueMapBuffer(b, CL_TRUE, CL_MAP_READ, 0, 3 * plane_bytes);
        for (std::size_t axis = 0; axis < 3; ++axis)
          read_words(static_cast<const std::byte*>(p) + axis * plane_bytes, count * sizeof(float));
        queue.enqueueUnmapMemObject(b, p);
      };
      read_planes(batch.transmitted.buffer);
      read_planes(batch.reflected.buffer);
      void* p = queue.enqueueMapBuffer(batch.status.buffer, CL_TRUE, CL_MAP_READ, 0, count);
      read_words(static_cast<const std::byte*>(p), count);
      queue.enqueueUnmapMemObject(batch.status.buffer, p);
      queue.finish();
      sink = sink + sum[0] + sum[1] + sum[2] + sum[3];
    };
    run(ordinary);  // warm-up: PoCL compiles the work-group function for a new size
    run(streaming);
    std::vector<double> t_ordinary, t_streaming;
    for (int round = 0; round < kCalibrationRounds; ++round) {
      t_ordinary.push_back(seconds_of([&] { run(ordinary); }));
      t_streaming.push_back(seconds_of([&] { run(streaming); }));
    }
    StreamingCalibration::Point point;
    point.bytes = 49 * static_cast<std::uint64_t>(count);
    point.ordinary_seconds = median_of(t_ordinary);
    point.streaming_seconds = median_of(t_streaming);
    c.points.push_back(point);
  }
  // The smallest size from which streaming wins at every size measured.
  c.threshold_bytes = StreamingCalibration::never;
  for (auto it = c.points.rbegin(); it != c.points.rend(); ++it) {
    if (!(it->streaming_seconds < kStreamingWins * it->ordinary_seconds)) break;
    c.threshold_bytes = it->bytes;
  }
  c.source = "measured";
  write_cache(cache_file(impl.info), impl.info, c);
  return c;
}

}  // namespace

}  // namespace refract
