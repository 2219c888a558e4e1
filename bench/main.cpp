// refract-bench: measures every kernel variant of the library against the memory roofline and
// the C++ loops a user would write instead, all in one run on the same rays. docs/benchmark.md
// explains the method and holds the results.
//
// Rays: unit I pointing towards the surface, unit N pointing into medium 1 (index --eta1, default
// 1.0), medium 2 (--eta2, 1.5) beyond; every ray has I·N < 0 and goes 1 -> 2, eta = eta1/eta2.
#include <omp.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <limits>
#include <map>
#include <memory>
#include <set>

#include "accuracy.hpp"
#include "build_time.hpp"
#include "large_batch.hpp"
#include "launch_cost.hpp"
#include "memory.hpp"
#include "options.hpp"
#include "refract/engine.hpp"
#include "refract/error.hpp"
#include "report.hpp"
#include "roofline.hpp"
#include "stats.hpp"
#include "throughput.hpp"

namespace refract_bench {
namespace {

/// Builds the program of every variant in this process (PoCL's cache as the environment has
/// it), dropping the variants the device cannot run.
std::vector<Variant> build_programs(refract::Engine& engine, const std::vector<Variant>& all,
                                    Report& report) {
  std::vector<Variant> usable;
  double total = 0;
  std::set<std::string> reported;
  for (const Variant& v : all) {
    const refract::KernelConfig config =
        engine.config_for(v.trace_options(), v.layout, refract::Outputs{});
    try {
      double s = time_once([&] { engine.program(config); });
      total += s;
      Record r;
      r["kind"] = "build";
      r["name"] = v.label();
      r["method"] = std::string(refract::to_string(v.method));
      r["form"] = std::string(refract::to_string(v.form));
      r["precision"] = std::string(refract::to_string(v.precision));
      r["layout"] = std::string(refract::to_string(v.layout));
      r["rays_per_item"] = v.rays_per_item;
      r["phase"] = "main_process";
      r["what"] = "Engine::program() in the benchmark process, PoCL cache as in the environment";
      r["seconds"] = s;
      report.add(r);
      usable.push_back(v);
    } catch (const refract::UnsupportedError& e) {
      if (reported.insert(std::string(refract::to_string(v.precision))).second)
        std::printf("  skipping precision %s: %s\n",
                    std::string(refract::to_string(v.precision)).c_str(), e.what());
    }
  }
  const refract::BuildStats stats = engine.build_stats();
  std::printf(
      "built %zu programs in %.1f s (clBuildProgram %.1f s; PoCL cache as in the "
      "environment)\n",
      usable.size(), total, stats.build_seconds);
  std::fflush(stdout);
  return usable;
}

std::map<std::string, AccuracyResult> measure_accuracy(refract::Engine& engine,
                                                       const Options& options,
                                                       const std::vector<Variant>& variants) {
  std::map<std::string, AccuracyResult> out;
  if (!options.accuracy) return out;
  const auto start = Clock::now();
  AccuracyProbe probe(engine, options);
  // Two numbers per variant because they answer different questions: the standard workload is
  // what a typical batch loses (every form within about 2 ulp), the hard cases are where the
  // forms part (docs/accuracy.md); u (1 + kappa) takes out what the problem itself amplifies.
  std::printf(
      "\naccuracy against the exact refraction of the rounded rays: max angle error on 2^%d rays "
      "of hard_cases::standard_workload",
      options.accuracy_log2);
  if (options.hard_case_rays > 0)
    std::printf(
        "; worst angle error / (u (1 + kappa)) over the hard-case families (%d rays per batch; "
        "non-unit for whitted only, absurd-ratio for NaN only), the tests' bound for a stable "
        "form beside it",
        options.hard_case_rays);
  std::printf(":\n");
  for (const Variant& v : variants) {
    try {
      const AccuracyResult r = probe.measure(v);
      out[v.label()] = r;
      std::printf("  %-38s %10.3e rad = %7.2f eps  (mean %.2f eps)%s", v.label().c_str(),
                  r.max_angle_error, r.max_angle_error_eps, r.mean_angle_error_eps,
                  r.clean ? "" : "  NOT CLEAN");
      if (r.hard_measured) {
        std::printf("   hard: %9.3g u(1+k) on %-13s (bound %g)", r.hard_max_conditioned_error,
                    r.hard_worst_family.c_str(), r.hard_conditioned_bound);
        if (r.hard_nan || r.hard_tir_misclassified || r.hard_side_errors)
          std::printf("  NaN %zu, TIR miss %zu, wrong side %zu", r.hard_nan,
                      r.hard_tir_misclassified, r.hard_side_errors);
        if (!r.hard_refused.empty()) std::printf("  refused: %s", r.hard_refused.c_str());
      }
      std::printf("\n");
    } catch (const std::exception& e) {
      std::printf("  %-38s not measured: %s\n", v.label().c_str(), e.what());
    }
  }
  const AccuracyCost& c = probe.cost();
  std::printf(
      "accuracy step %.2f s: exact references %.2f s standard + %.2f s hard cases (%zu rays, once "
      "per storage type), kernels and metrics %.2f s standard + %.2f s hard cases\n",
      seconds_since(start), c.standard_exact_s, c.hard_exact_s, c.hard_rays_per_storage,
      c.standard_s, c.hard_s);
  std::fflush(stdout);
  return out;
}

double num(const Record& r, const char* key) {
  auto it = r.find(key);
  return it != r.end() && it->is_number() ? it->get<double>()
                                          : std::numeric_limits<double>::quiet_NaN();
}

/// The figures issue 4 asks to report (not assert).
void print_targets(const Report& report, const Options& options) {
  std::vector<const Record*> kernels;
  std::set<int> sizes;
  for (const Record& r : report.records())
    if (r["kind"] == "kernel" && r["mrays_per_s"].is_number()) {
      kernels.push_back(&r);
      sizes.insert(r["log2_rays"].get<int>());
    }
  if (kernels.empty()) return;
  const int target = sizes.count(24) ? 24 : *sizes.rbegin();
  std::printf("\n== targets (reported, not asserted) ==\n");
  for (const char* layout : {"packed", "xyzw", "planar"}) {
    const Record* best = nullptr;
    for (const Record* r : kernels)
      if ((*r)["log2_rays"] == target && (*r)["layout"] == layout && (*r)["storage"] == "float" &&
          (!best || num(*r, "mrays_per_s") > num(*best, "mrays_per_s")))
        best = r;
    if (!best) continue;
    std::printf(
        "  2^%d, %-6s input: fastest float variant %-38s %7.0f Mray/s, %5.1f GB/s = %.2f "
        "of the triad roofline; end-to-end/kernel-only %.2f\n",
        target, layout, (*best)["name"].get<std::string>().c_str(), num(*best, "mrays_per_s"),
        num(*best, "gbytes_per_s"), num(*best, "roofline_fraction"),
        num(*best, "end_to_end_over_kernel"));
  }
  std::printf(
      "  our speed over the best C++ peer (peer time / our time), fastest variant at each "
      "size:\n");
  for (int s : sizes) {
    const Record *best_k = nullptr, *best_e = nullptr;
    for (const Record* r : kernels) {
      if ((*r)["log2_rays"] != s) continue;
      if (!best_k || num(*r, "mrays_per_s") > num(*best_k, "mrays_per_s")) best_k = r;
      if (std::isfinite(num(*r, "end_to_end_mrays_per_s")) &&
          (!best_e || num(*r, "end_to_end_mrays_per_s") > num(*best_e, "end_to_end_mrays_per_s")))
        best_e = r;
    }
    std::printf("    2^%-2d kernel-only %6.2fx (%s)", s, num(*best_k, "kernel_over_best_peer"),
                (*best_k)["name"].get<std::string>().c_str());
    if (best_e)
      std::printf("   end-to-end %6.2fx (%s)", num(*best_e, "end_to_end_over_best_peer"),
                  (*best_e)["name"].get<std::string>().c_str());
    if (best_k->contains("best_peer"))
      std::printf("   best peer: %s", (*best_k)["best_peer"].get<std::string>().c_str());
    std::printf("\n");
  }
  (void)options;
}

int run(int argc, char** argv) {
  Options options;
  int exit_code = 0;
  if (!parse_options(argc, argv, options, &exit_code)) return exit_code;
  if (!options.probe_stage.empty()) return run_build_probe(options);
  set_huge_pages(options.huge_pages);

  Report report;
  const auto start = Clock::now();
  refract::Engine engine;
  const refract::DeviceInfo& device = engine.device();
  const std::size_t llc = last_level_cache_bytes();
  std::printf("refract-bench: %s\n", options.command_line.c_str());
  std::printf("device: %s; host: %d OpenMP threads, last-level cache %zu MiB; host arrays %s\n",
              device.describe().c_str(), omp_get_max_threads(), llc >> 20,
              options.huge_pages ? "with MADV_HUGEPAGE" : "without huge-page advice");
  const bool host_ptr = options.device_buffers == "host-ptr" ||
                        (options.device_buffers == "auto" && device.host_unified_memory);
  std::printf("OpenMP: OMP_WAIT_POLICY=%s GOMP_SPINCOUNT=%s\n",
              std::getenv("OMP_WAIT_POLICY") ? std::getenv("OMP_WAIT_POLICY") : "(unset)",
              std::getenv("GOMP_SPINCOUNT") ? std::getenv("GOMP_SPINCOUNT") : "(unset)");
  std::printf("kernel-only buffers: %s; rays: unit I, unit N, I.N < 0, eta1 = %g, eta2 = %g\n",
              host_ptr ? "CL_MEM_USE_HOST_PTR on the host arrays (device shares host memory)"
                       : "device buffers (clCreateBuffer + one write)",
              options.eta1, options.eta2);
  std::printf("bytes per ray (I + N read; T + R + status written):");
  for (const refract::LayoutInfo& l : refract::layout_table)
    for (Storage st : {Storage::f32, Storage::f64}) {
      if (!holds(l.id, st)) continue;
      const std::size_t vb = refract::bytes_per_vector(l.id, storing(st));
      std::printf("%s %s %s %zu+%zu in, %zu+%zu+1 out = %zu",
                  &l == refract::layout_table.data() && st == Storage::f32 ? "" : ";",
                  std::string(l.name).c_str(), std::string(to_string(st)).c_str(), vb, vb, vb, vb,
                  bytes_per_ray(l.id, st));
    }
  std::printf("\n");
  std::fflush(stdout);

  Record& meta = report.meta();
  meta["command_line"] = options.command_line;
  meta["device"] = device.describe();
  meta["device_name"] = device.device_name;
  meta["driver_version"] = device.driver_version;
  meta["host_unified_memory"] = device.host_unified_memory;
  meta["omp_threads"] = omp_get_max_threads();
  meta["last_level_cache_bytes"] = llc;
  meta["huge_pages"] = options.huge_pages;
  meta["kernel_buffers"] = host_ptr ? "host-ptr" : "copy";
  meta["eta1"] = options.eta1;
  meta["eta2"] = options.eta2;
  meta["seed"] = options.seed;
  meta["repeats"] = options.repeats;
  meta["min_sample_s"] = options.min_sample_s;
  meta["quick"] = options.quick;
  meta["omp_wait_policy"] = std::getenv("OMP_WAIT_POLICY") ? std::getenv("OMP_WAIT_POLICY") : "";
  meta["gomp_spincount"] = std::getenv("GOMP_SPINCOUNT") ? std::getenv("GOMP_SPINCOUNT") : "";
  meta["accuracy_available"] = true;  // the exact reference is always built (refract_validation)
  meta["large_log2"] = options.large_log2;

  Roofline roof;
  std::unique_ptr<RooflineProbe> probe;
  if (options.roofline) {
    probe = std::make_unique<RooflineProbe>(engine);
    roof = measure_roofline(*probe, options, report, "start");
  } else {
    roof.triad_gbs = roof.cl_copy_gbs = std::numeric_limits<double>::quiet_NaN();
  }
  meta["roofline_triad_gbytes_per_s"] = roof.triad_gbs;
  meta["roofline_cl_copy_gbytes_per_s"] = roof.cl_copy_gbs;

  std::vector<Variant> variants;
  if (options.kernels) variants = build_programs(engine, options.variants(), report);
  std::map<std::string, AccuracyResult> accuracy = measure_accuracy(engine, options, variants);

  if (options.build && options.build_probe != "none" && !variants.empty()) {
    try {
      std::vector<Variant> probe =
          options.build_probe == "all" ? variants : representative_variants(options);
      std::erase_if(probe, [&](const Variant& p) {
        return std::none_of(variants.begin(), variants.end(),
                            [&](const Variant& v) { return v.label() == p.label(); });
      });
      measure_build_time(options, probe, report);
    } catch (const std::exception& e) {
      std::printf("build time: not measured: %s\n", e.what());
    }
  }
  if (options.launch) measure_launch_cost(engine, options, report);

  run_throughput(engine, options, variants, roof, probe.get(), accuracy, report);
  measure_large_batch(engine, options, roof, report);

  if (options.roofline) {
    Roofline end = measure_roofline(*probe, options, report, "end");
    meta["roofline_triad_end_gbytes_per_s"] = end.triad_gbs;
    std::printf(
        "roofline drift over the run: triad %.1f -> %.1f GB/s (fractions use the triad "
        "measured in the same rounds)\n",
        roof.triad_gbs, end.triad_gbs);
  }
  print_targets(report, options);
  meta["total_seconds"] = seconds_since(start);
  std::printf("\ntotal %.1f s\n", seconds_since(start));
  if (!options.json_path.empty()) report.write_json(options.json_path);
  if (!options.csv_path.empty()) report.write_csv(options.csv_path);
  return 0;
}

}  // namespace
}  // namespace refract_bench

int main(int argc, char** argv) {
  // libgomp reads its environment when it is loaded, so the wait policy must be in place before
  // this process starts. Measured on this shared 2-core machine: with libgomp's default (spin
  // ~1.3 ms after each parallel region) a C++ peer of 2^12 rays took 0.3 ms per call, and with
  // GOMP_SPINCOUNT=300000 11 ms, because a spinning thread holds a core that the thread it waits
  // for (or the next competitor, or another user's compiler) needs; with OMP_WAIT_POLICY=PASSIVE
  // it took 10 us. PASSIVE is therefore the peers' best setting here and it also keeps idle
  // OpenMP workers off the cores PoCL's threads use. A user's own setting is left alone.
  if (std::getenv("OMP_WAIT_POLICY") == nullptr && std::getenv("GOMP_SPINCOUNT") == nullptr &&
      std::getenv("REFRACT_BENCH_WAIT_POLICY_SET") == nullptr) {
    setenv("OMP_WAIT_POLICY", "PASSIVE", 1);
    setenv("REFRACT_BENCH_WAIT_POLICY_SET", "1", 1);
    execv("/proc/self/exe", argv);
    std::perror("refract-bench: re-executing with OMP_WAIT_POLICY=PASSIVE failed; continuing");
  }
  try {
    return refract_bench::run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "refract-bench: %s\n", e.what());
    return 1;
  }
}
