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
#include <ctime>
#include <exception>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <set>

#include "accuracy.hpp"
#include "build_time.hpp"
#include "host_loops.hpp"
#include "large_batch.hpp"
#include "launch_cost.hpp"
#include "memory.hpp"
#include "options.hpp"
#include "refract/device_json.hpp"
#include "refract/engine.hpp"
#include "refract/error.hpp"
#include "refract/output_transaction.hpp"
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

/// The quick spread's tuned/untuned pair for the family whose tuning gained most in the tuner's
/// own rounds (geometric mean of the in-cache and memory ratios), where that is another family
/// than the spread's own pairs and its tuned choice differs from the generic one: tuned against
/// untuned where the tuning changes something.
void add_most_tuned_family(refract::Engine& engine, std::vector<Variant>& spread) {
  const refract::TunedChoice* best = nullptr;
  double best_gain = 1;
  for (const refract::TunedChoice& c : engine.tuning().choices) {
    if (c.tuned_seconds[0] <= 0 || c.tuned_seconds[1] <= 0) continue;
    const double gain = std::sqrt(c.untuned_seconds[0] / c.tuned_seconds[0] * c.untuned_seconds[1] /
                                  c.tuned_seconds[1]);
    if (gain > best_gain) best = &c, best_gain = gain;
  }
  if (best == nullptr) return;
  const refract::TuningFamily& f = best->family;
  for (const Variant& v : spread)
    if (v.rays_per_item == 0 && v.method == f.method && v.form == f.form &&
        v.precision == f.precision && v.layout == f.layout)
      return;
  for (bool tuned : {true, false}) {
    Variant v{f.method, f.form, f.precision, f.layout, 0};
    v.tuned = tuned;
    spread.push_back(v);
  }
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
        "those within the variant's contract, accuracy::in_contract), the tests' bound for a "
        "stable "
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

/// "met (+0.08)" / "MISSED by 0.16" for value against a lower bound, "not measured" for NaN.
std::string verdict(double value, double target) {
  char buf[64];
  if (!std::isfinite(value)) return "not measured";
  if (value >= target)
    std::snprintf(buf, sizeof buf, "met, +%.2f", value - target);
  else
    std::snprintf(buf, sizeof buf, "MISSED by %.2f", target - value);
  return buf;
}

/// The fastest kernel-only record among `kernels` that satisfies `keep` (null if none).
template <class Keep>
const Record* fastest(const std::vector<const Record*>& kernels, Keep keep,
                      const char* key = "mrays_per_s") {
  const Record* best = nullptr;
  for (const Record* r : kernels)
    if (keep(*r) && std::isfinite(num(*r, key)) && (!best || num(*r, key) > num(*best, key)))
      best = r;
  return best;
}

/// The performance targets (docs/benchmark.md, "Targets"), each with met/missed and by how much:
/// reported, not asserted (a noisy shared machine must not fail a run). Speeds over a peer are
/// peer time / our time, medians measured in the same interleaved rounds.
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
  if (target != 24)
    std::printf("  (2^24 not run: the 2^24 targets are shown at 2^%d, the largest size run)\n",
                target);
  auto name = [](const Record& r) { return r["name"].get<std::string>(); };
  auto peer_of = [](const Record& r) {
    return r.contains("best_peer") ? r["best_peer"].get<std::string>() : std::string("no peer");
  };
  for (const char* layout : {"planar", "packed", "xyzw"}) {
    auto in_layout = [&](const Record& r) {
      return r["log2_rays"] == target && r["layout"] == layout && r["storage"] == "float";
    };
    const Record* best = fastest(kernels, in_layout);
    if (!best) continue;
    const Record* best_e2e = fastest(kernels, in_layout, "end_to_end_mrays_per_s");
    const bool graded = std::string(layout) != "xyzw";  // the targets name planar and packed
    const double stream = num(*best, "streaming_triad_fraction");
    const double over_peer = num(*best, "kernel_over_best_peer");
    std::printf("  2^%d %-6s input: fastest float variant %s, %.0f Mray/s, %.1f GB/s\n", target,
                layout, name(*best).c_str(), num(*best, "mrays_per_s"), num(*best, "gbytes_per_s"));
    std::printf("      %.2f of the streaming-store triad%s; %.2f of the triad\n", stream,
                graded ? (" (target >= 0.95: " + verdict(stream, 0.95) + ")").c_str() : "",
                num(*best, "roofline_fraction"));
    std::printf("      %.2fx the best peer, %s%s\n", over_peer, peer_of(*best).c_str(),
                graded ? (" (target >= 1.00: " + verdict(over_peer, 1.0) + ")").c_str() : "");
    if (best_e2e) {
      const double e2e = num(*best_e2e, "end_to_end_mrays_per_s") / num(*best, "mrays_per_s");
      std::printf(
          "      end-to-end %.0f Mray/s (%s) = %.2f of the fastest kernel-only (target >= 0.95: "
          "%s)\n",
          num(*best_e2e, "end_to_end_mrays_per_s"), name(*best_e2e).c_str(), e2e,
          verdict(e2e, 0.95).c_str());
    }
  }
  for (const char* layout : {"half", "oct32"}) {
    const Record* best = fastest(kernels, [&](const Record& r) {
      return r["log2_rays"] == target && r["layout"] == layout;
    });
    if (!best) continue;
    std::printf("  2^%d %-6s input: fastest variant %s, %.0f Mray/s: %.2fx the best peer, %s\n",
                target, layout, name(*best).c_str(), num(*best, "mrays_per_s"),
                num(*best, "kernel_over_best_peer"), peer_of(*best).c_str());
  }
  // In cache: the working sets of 2^16..2^20 rays (0.8 to 49 MiB) that the targets name.
  for (int s : sizes) {
    if (s != 16 && s != 18 && s != 20) continue;
    const Record* best = fastest(kernels, [&](const Record& r) { return r["log2_rays"] == s; });
    const double drjit = num(*best, "kernel_over_drjit");
    const double highway = num(*best, "kernel_over_highway_soa");
    std::printf(
        "  2^%d in cache: fastest kernel %s: %.2fx Dr.Jit (target >= 1.00: %s), %.2fx the "
        "Highway loop (target >= 0.80: %s)\n",
        s, name(*best).c_str(), drjit, verdict(drjit, 1.0).c_str(), highway,
        verdict(highway, 0.8).c_str());
  }
  // The library's own choices with this device's tuning over the generic defaults (the quick
  // spread's "auto tuned" and "auto untuned" variants, measured in the same rounds).
  for (int s : sizes) {
    std::set<std::string> families;
    for (const Record* r : kernels)
      if ((*r)["log2_rays"] == s && r->contains("tuned")) {
        std::string n = name(*r);
        families.insert(n.substr(0, n.find(" auto ")));
      }
    for (const std::string& family : families) {
      auto auto_variant = [&](const char* which) {
        return fastest(kernels, [&](const Record& r) {
          return r["log2_rays"] == s && name(r) == family + " auto " + which;
        });
      };
      const Record* tuned = auto_variant("tuned");
      const Record* untuned = auto_variant("untuned");
      if (!tuned || !untuned) continue;
      const std::string chosen = tuned->value("chosen", std::string("?"));
      const std::string generic = untuned->value("chosen", std::string("?"));
      std::printf("  2^%d tuned / untuned, %s: %.2f (%s%s)\n", s, family.c_str(),
                  num(*tuned, "mrays_per_s") / num(*untuned, "mrays_per_s"), chosen.c_str(),
                  chosen == generic ? "; the generic choice too: the ratio is the run's noise"
                                    : ("; generic " + generic).c_str());
    }
  }
  std::printf(
      "  our speed over the best peer (peer time / our time), fastest variant at each size:\n");
  for (int s : sizes) {
    const Record* best_k = fastest(kernels, [&](const Record& r) { return r["log2_rays"] == s; });
    const Record* best_e = fastest(
        kernels, [&](const Record& r) { return r["log2_rays"] == s; }, "end_to_end_mrays_per_s");
    std::printf("    2^%-2d kernel-only %6.2fx (%s)", s, num(*best_k, "kernel_over_best_peer"),
                name(*best_k).c_str());
    if (best_e)
      std::printf("   end-to-end %6.2fx (%s)", num(*best_e, "end_to_end_over_best_peer"),
                  name(*best_e).c_str());
    std::printf("   best peer: %s\n", peer_of(*best_k).c_str());
  }
  (void)options;
}

int run(int argc, char** argv) {
  Options options;
  int exit_code = 0;
  if (!parse_options(argc, argv, options, &exit_code)) return exit_code;
  if (!options.probe_stage.empty()) return run_build_probe(options);
  set_huge_pages(options.huge_pages);

  // --json FILE and --csv FILE: locked and checked now, written together at the end (one output
  // transaction: both or neither, never a half-written file).
  refract::io::OutputTransaction files;
  std::optional<std::size_t> json_file, csv_file;
  if (!options.json_path.empty()) json_file = files.add_file("--json", options.json_path);
  if (!options.csv_path.empty()) csv_file = files.add_file("--csv", options.csv_path);
  Report report;
  const auto start = Clock::now();
  refract::Engine engine;
  // After the driver started (LLVM installs its own handlers as PoCL loads it): an interrupted
  // bench leaves no temporary or lock file beside --json and --csv.
  refract::io::remove_temporaries_on_termination_signals();
  const refract::DeviceInfo& device = engine.device();
  const std::size_t llc = last_level_cache_bytes();
  std::printf("refract-bench: %s\n", options.command_line.c_str());
  std::printf("device: %s; host: %d OpenMP threads, last-level cache %zu MiB; host arrays %s\n",
              device.describe().c_str(), omp_get_max_threads(), llc >> 20,
              options.huge_pages ? "with MADV_HUGEPAGE" : "without huge-page advice");
  const bool host_ptr = options.device_buffers == "host-ptr" ||
                        (options.device_buffers == "auto" && device.host_unified_memory);
  // What "auto" store variants do: the library's per-device streaming calibration (measured
  // now if this machine has none cached).
  const refract::StreamingCalibration& calibration = engine.streaming_calibration();
  std::string threshold =
      calibration.threshold_bytes == refract::StreamingCalibration::never
          ? std::string("never")
          : "from " + std::to_string(calibration.threshold_bytes / 1000000.0).substr(0, 5) + " MB";
  std::printf("streaming stores under 'auto': %s a launch (%s", threshold.c_str(),
              calibration.source.c_str());
  for (const auto& p : calibration.points)
    std::printf("; %.1f MB: streaming/ordinary %.2f", p.bytes / 1e6,
                p.streaming_seconds / p.ordinary_seconds);
  std::printf(")\n");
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
  {
    // The run's date (UTC), for the tables docs_tables.py writes per machine.
    const std::time_t now = std::time(nullptr);
    char date[32];
    std::strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
    meta["date_utc"] = date;
  }
  meta["tuning"] = engine.tuning().source;
  meta["device_name"] = device.device_name;
  meta["driver_version"] = device.driver_version;
  meta["host_unified_memory"] = device.host_unified_memory;
  meta["device_info"] = refract::device_json<Record>(device);  // the library's record, whole
  meta["omp_threads"] = omp_get_max_threads();
  meta["last_level_cache_bytes"] = llc;
  meta["huge_pages"] = options.huge_pages;
  meta["streaming_threshold_bytes"] =
      calibration.threshold_bytes == refract::StreamingCalibration::never
          ? Record()
          : Record(calibration.threshold_bytes);
  meta["streaming_calibration_source"] = calibration.source;
  Record points = Record::array();
  for (const auto& p : calibration.points)
    points.push_back({{"bytes", p.bytes},
                      {"ordinary_seconds", p.ordinary_seconds},
                      {"streaming_seconds", p.streaming_seconds}});
  meta["streaming_calibration_points"] = points;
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
    roof.triad_gbs = roof.cl_copy_gbs = roof.streaming_triad_gbs =
        std::numeric_limits<double>::quiet_NaN();
  }
  meta["roofline_triad_gbytes_per_s"] = roof.triad_gbs;
  meta["roofline_streaming_triad_gbytes_per_s"] = roof.streaming_triad_gbs;
  meta["streaming_triad_stores"] = stream_triad_nt_isa();
  meta["highway_target"] = highway_target();
  meta["roofline_cl_copy_gbytes_per_s"] = roof.cl_copy_gbs;

  std::vector<Variant> variants;
  if (options.kernels) {
    std::vector<Variant> spread = options.variants();
    if (options.quick) add_most_tuned_family(engine, spread);
    variants = build_programs(engine, spread, report);
  }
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
    meta["roofline_streaming_triad_end_gbytes_per_s"] = end.streaming_triad_gbs;
    std::printf(
        "roofline drift over the run: triad %.1f -> %.1f GB/s, streaming-store triad %.1f -> "
        "%.1f GB/s (fractions use the triads measured in the same rounds)\n",
        roof.triad_gbs, end.triad_gbs, roof.streaming_triad_gbs, end.streaming_triad_gbs);
  }
  print_targets(report, options);
  meta["total_seconds"] = seconds_since(start);
  std::printf("\ntotal %.1f s\n", seconds_since(start));
  if (json_file) files.write_file(*json_file, report.json_text());
  if (csv_file) files.write_file(*csv_file, report.csv_text());
  files.commit();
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
