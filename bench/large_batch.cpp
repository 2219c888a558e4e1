#include "large_batch.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "memory.hpp"
#include "stats.hpp"
#include "workload.hpp"

namespace refract_bench {

namespace {

/// Peak resident set of this process (VmHWM), bytes; 0 where /proc does not say.
std::uint64_t peak_rss_bytes() {
  std::ifstream status("/proc/self/status");
  std::string key;
  while (status >> key) {
    if (key == "VmHWM:") {
      std::uint64_t kib = 0;
      status >> kib;
      return kib * 1024;
    }
    status.ignore(std::numeric_limits<std::streamsize>::max(), '\n');
  }
  return 0;
}

constexpr std::uint8_t kPoisonStatus = 0xee;

}  // namespace

void measure_large_batch(refract::Engine& engine, const Options& options, const Roofline& roof,
                         Report& report) {
  if (options.large_log2 == 0) return;
  const std::size_t n = std::size_t{1} << options.large_log2;
  // The fastest float variant for interleaved host arrays: T and status out, no R (the row is
  // about going through in chunks within memory; R would add another 12 bytes per ray).
  refract::TraceOptions trace;
  trace.method = refract::Method::heckbert;
  trace.form = refract::Form::stable;
  trace.precision = refract::Precision::float32;
  const refract::Outputs outputs{true, false, true};
  const int per_item = engine.config_for(trace, refract::Layout::packed, outputs).rays_per_item;
  // I, N read; T, status written.
  const std::size_t ray_bytes = bytes_per_ray(refract::Layout::packed, Storage::f32, outputs);
  const std::uint64_t need = static_cast<std::uint64_t>(n) * ray_bytes;
  const std::uint64_t available = available_memory_bytes();
  const std::string name = "heckbert stable float packed r" + std::to_string(per_item);

  Record base = throughput_record_skeleton("large_batch");
  base["name"] = name;
  base["method"] = "heckbert";
  base["form"] = "stable";
  base["precision"] = "float";
  base["layout"] = "packed";
  base["rays_per_item"] = per_item;
  base["n_rays"] = n;
  base["log2_rays"] = options.large_log2;
  base["bytes_per_ray"] = ray_bytes;
  base["outputs"] = "transmitted,status";
  base["host_bytes_needed"] = need;
  base["mem_available_bytes"] = available;

  std::printf(
      "\n== one batch of 2^%d = %zu rays through Engine::trace (host arrays: I, N in; T, "
      "status out; %.1f GiB) ==\n",
      options.large_log2, n, static_cast<double>(need) / (1u << 30));
  if (available < need + need / 8) {
    std::printf("  skipped: needs %.1f GiB with 1/8 headroom, MemAvailable is %.1f GiB\n",
                static_cast<double>(need + need / 8) / (1u << 30),
                static_cast<double>(available) / (1u << 30));
    base["skipped"] = "not enough memory";
    report.add(base);
    return;
  }

  HostBuffer incident(3 * sizeof(float) * n), normal(3 * sizeof(float) * n);
  HostBuffer transmitted(3 * sizeof(float) * n), status(n);
  const RayGenerator generator(options.seed);
  const double fill_s = time_once([&] {
    fill_rays(generator, refract::Layout::packed, Storage::f32, n, incident.data(), normal.data());
  });
  std::span<const float> in_i(reinterpret_cast<const float*>(incident.data()), 3 * n);
  std::span<const float> in_n(reinterpret_cast<const float*>(normal.data()), 3 * n);
  std::span<float> out_t(reinterpret_cast<float*>(transmitted.data()), 3 * n);
  std::span<std::uint8_t> out_s(reinterpret_cast<std::uint8_t*>(status.data()), n);

  // A sample of rays traced alone: the big batch must reproduce them bit for bit.
  const std::size_t stride = 1009;  // prime: the sample meets every chunk and lane phase
  std::vector<float> si, sn;
  for (std::size_t k = 0; k < n; k += stride) {
    si.insert(si.end(), in_i.begin() + 3 * k, in_i.begin() + 3 * k + 3);
    sn.insert(sn.end(), in_n.begin() + 3 * k, in_n.begin() + 3 * k + 3);
  }
  std::vector<float> st(si.size());
  std::vector<std::uint8_t> ss(si.size() / 3);
  engine.trace(si, sn, options.eta1, options.eta2, {st, {}, ss}, trace);

  const std::size_t library_chunk =
      engine.max_rays_per_launch(refract::Layout::packed, refract::Precision::float32);
  const std::size_t forced_chunk = std::size_t{1} << 26;
  const int samples = std::max(1, std::min(options.repeats, 3));
  for (std::size_t chunk : {std::size_t{0}, forced_chunk}) {
    engine.set_max_rays_per_launch(chunk);
    const std::size_t per_launch = chunk != 0 ? chunk : library_chunk;
    const std::size_t launches = (n + per_launch - 1) / per_launch;
    std::vector<double> times;
    std::string check = "ok";
    for (int s = 0; s < samples; ++s) {
      // Poison: NaN in T and a status no kernel writes, so an unwritten ray cannot pass.
      std::fill(out_t.begin(), out_t.end(), std::numeric_limits<float>::quiet_NaN());
      std::memset(out_s.data(), kPoisonStatus, n);
      times.push_back(time_once([&] {
        engine.trace(in_i, in_n, options.eta1, options.eta2, {out_t, {}, out_s}, trace);
      }));
      std::size_t unwritten = 0, mismatched = 0;
#pragma omp parallel for reduction(+ : unwritten) schedule(static)
      for (std::ptrdiff_t k = 0; k < static_cast<std::ptrdiff_t>(n); ++k)
        unwritten += out_s[k] > 2 || std::isnan(out_t[3 * k]);
      for (std::size_t j = 0, k = 0; k < n; ++j, k += stride)
        mismatched += std::memcmp(&out_t[3 * k], &st[3 * j], 12) != 0 || out_s[k] != ss[j];
      if (unwritten != 0 || mismatched != 0)
        check = std::to_string(unwritten) + " unwritten, " + std::to_string(mismatched) +
                " of the sample differ from the rays traced alone";
    }
    const Summary t = summarize(times);
    const double mrays = static_cast<double>(n) / t.median / 1e6;
    const double gbs = static_cast<double>(need) / t.median / 1e9;
    const std::uint64_t rss = peak_rss_bytes();
    std::printf(
        "  %-34s %s: %zu launch%s of <= %zu rays: %.3f s [%.3f-%.3f] %7.1f Mray/s %5.1f "
        "GB/s = %.2f of the triad, %.2f of the streaming-store triad; peak RSS %.1f GiB (arrays "
        "%.1f GiB); check %s\n",
        name.c_str(), chunk != 0 ? "forced chunks" : "library split", launches,
        launches == 1 ? "" : "es", per_launch, t.median, t.min, t.max, mrays, gbs,
        gbs / roof.triad_gbs, gbs / roof.streaming_triad_gbs, static_cast<double>(rss) / (1u << 30),
        static_cast<double>(need) / (1u << 30), check.c_str());
    Record r = base;
    r["chunking"] = chunk != 0 ? "forced" : "library";
    r["rays_per_launch"] = per_launch;
    r["launches"] = launches;
    put_summary(r, "end_to_end", t);
    r["samples"] = t.samples;
    r["mrays_per_s"] = mrays;
    r["gbytes_per_s"] = gbs;
    r["roofline_fraction"] = gbs / roof.triad_gbs;
    r["streaming_triad_fraction"] = gbs / roof.streaming_triad_gbs;
    r["peak_rss_bytes"] = rss;
    r["fill_s"] = fill_s;
    r["check"] = check;
    report.add(r);
  }
  engine.set_max_rays_per_launch(0);
  std::fflush(stdout);
}

}  // namespace refract_bench
