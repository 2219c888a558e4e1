// `refract tune`: measures the choices a trace leaves to the library on this device (rays per
// work-item, work split, prefetch distance; and the streaming stores' threshold) and keeps them
// in the device's cache file, where every later Engine on the device finds them
// (include/refract/tuning.hpp). --out-json writes them as an entry of the tuning database
// (data/tuning.json).
#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "common.hpp"
#include "refract/engine.hpp"
#include "refract/error.hpp"
#include "refract/output_transaction.hpp"
#include "refract/tuning.hpp"

namespace refract::cli {

namespace {

struct TuneArgs {
  std::vector<std::string> methods{"heckbert"}, forms{"stable", "textbook"},
      precisions{"float-fast", "float", "float-correct", "mixed", "double"},
      layouts{"planar", "packed"};
  int rounds = 5;
  std::uint64_t cache_rays = std::uint64_t{1} << 16, memory_rays = std::uint64_t{1} << 22;
  bool skip_streaming = false;
  std::string json_file, name, results;
  std::vector<std::string> device_contains;
  bool quiet = false;
};

int run_tune(const TuneArgs& a) {
  TuneOptions o;
  o.methods =
      parse_choices<Method>(a.methods, parse_method, "--methods", "method", names_of(method_names));
  o.forms = parse_choices<Form>(a.forms, parse_form, "--forms", "form", names_of(form_names));
  o.precisions = parse_choices<Precision>(a.precisions, parse_precision_flag, "--precisions",
                                          "precision", precision_spellings());
  o.layouts = parse_choices<Layout>(a.layouts, parse_layout, "--layouts", "layout", layout_names());
  o.rounds = a.rounds;
  o.cache_rays = a.cache_rays;
  o.memory_rays = a.memory_rays;
  if (o.memory_rays < o.cache_rays)
    throw UsageError("--memory-rays (" + std::to_string(a.memory_rays) +
                     ") must be at least --cache-rays (" + std::to_string(a.cache_rays) + ")");
  if (a.json_file.empty() && (!a.name.empty() || !a.results.empty() || !a.device_contains.empty()))
    throw UsageError(
        "--name, --results and --device-contains describe the --out-json entry: "
        "give --out-json FILE");
  // The file is locked and checked before the run (minutes), written whole at the end.
  io::OutputTransaction files;
  std::optional<std::size_t> json_index;
  if (!a.json_file.empty()) json_index = files.add_file("--out-json", a.json_file);
  check_opencl_can_start();
  Engine engine;
  explain_aborts();
  const auto start = std::chrono::steady_clock::now();
  if (!a.quiet) std::cerr << "refract: device: " << engine.device().describe() << "\n";
  std::ostringstream out;
  if (!a.skip_streaming) {
    const StreamingCalibration& c = engine.calibrate_streaming();
    out << "streaming stores: "
        << (c.threshold_bytes == StreamingCalibration::never
                ? std::string("never")
                : "from " + format_bytes(c.threshold_bytes) + " a launch")
        << " (" << c.source << ")\n";
  }
  if (!a.quiet)
    o.progress = [](const std::string& line) { std::cerr << "refract: " << line << "\n"; };
  const Tuning& t = engine.tune(o);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  char line[256];
  std::snprintf(line, sizeof line, "%-38s %-28s %-28s %8s %8s\n", "family", "generic defaults",
                "tuned", "in cache", "memory");
  out << "\nuntuned/tuned time per launch (medians of " << o.rounds << " interleaved rounds; "
      << o.cache_rays << " and " << o.memory_rays << " rays):\n"
      << line;
  for (const TunedChoice& c : t.choices) {
    if (c.tuned_seconds[0] <= 0 || c.tuned_seconds[1] <= 0) continue;
    std::snprintf(line, sizeof line, "%-38s %-28s %-28s %8.2f %8.2f\n", c.family.label().c_str(),
                  generic_choice(engine.device(), c.family).knobs().c_str(), c.knobs().c_str(),
                  c.untuned_seconds[0] / c.tuned_seconds[0],
                  c.untuned_seconds[1] / c.tuned_seconds[1]);
    out << line;
  }
  std::snprintf(line, sizeof line, "%.1f", seconds);
  out << "\ntuning: " << t.source << "; " << line << " s\n";
  if (json_index) {
    Tuning entry = t;
    entry.name = a.name.empty() ? engine.device().device_name : a.name;
    entry.results = a.results;
    nlohmann::json j = nlohmann::json::parse(tuning_to_json(entry, nullptr));
    j.erase("format");
    j["platform_contains"] = engine.device().platform_name;
    j["device_contains"] = a.device_contains.empty()
                               ? std::vector<std::string>{engine.device().device_name}
                               : a.device_contains;
    j["device"] = engine.device().describe();
    files.write_file(*json_index, j.dump(1) + "\n");
  }
  write_stdout(out.str());
  files.commit();
  return exit_success;
}

}  // namespace

void add_tune_command(CLI::App& app) {
  auto args = std::make_shared<TuneArgs>();
  CLI::App* sub = app.add_subcommand(
      "tune",
      "Measure the choices a trace leaves to the library on this device (rays per work-item, "
      "work split, prefetch distance, the streaming stores' threshold) and keep them in the "
      "device's cache file");
  auto list = [&](const char* name, std::vector<std::string>& into, const std::string& help) {
    return sub->add_option(name, into, help + "; comma-separated (or space-separated)")
        ->delimiter(',')
        ->type_name("LIST");
  };
  list("--methods", args->methods, "From: heckbert, whitted, other (default heckbert)");
  list("--forms", args->forms, "From: textbook, stable (default both)");
  list("--precisions", args->precisions, "From: " + precision_help() + " (default all)");
  list("--layouts", args->layouts,
       "From: packed, xyzw, planar, half, oct32 (default planar, packed)");
  sub->add_option("--rounds", args->rounds, "Interleaved rounds per comparison")
      ->capture_default_str()
      ->check(CLI::Range(1, 101));
  sub->add_option("--cache-rays", args->cache_rays, "Rays of the in-cache size")
      ->capture_default_str()
      ->check(count_validator(1, std::uint64_t{1} << 26, "(2^26) rays"));
  sub->add_option("--memory-rays", args->memory_rays, "Rays of the size that streams from memory")
      ->capture_default_str()
      ->check(count_validator(1, std::uint64_t{1} << 26, "(2^26) rays"));
  sub->add_flag("--no-streaming-calibration", args->skip_streaming,
                "Keep the streaming stores' calibration as it is (else measured again)");
  sub->add_option("--out-json", args->json_file,
                  "Also write the tuning as an entry of the tuning database (data/tuning.json) "
                  "to FILE")
      ->type_name("FILE");
  sub->add_option("--name", args->name, "The --out-json entry's name (default: the device's)");
  sub->add_option("--results", args->results,
                  "The results file the --out-json entry names (docs/results/...)");
  list("--device-contains", args->device_contains,
       "Substrings of the device name the --out-json entry matches (default: the whole name)");
  sub->add_flag("--quiet", args->quiet, "No device and progress lines on stderr");
  sub->footer(
      "Every choice gives the same results (the lane count, work split and prefetch change how "
      "rays are scheduled, not what is computed). A candidate is kept only where it beats the "
      "current choice by 3 % on the geometric mean of the two sizes and loses at neither. The "
      "cache file (REFRACT_CACHE_DIR, else $XDG_CACHE_HOME/refract or ~/.cache/refract) is "
      "keyed by device, driver and kernel source; REFRACT_TUNING=generic ignores it.");
  sub->callback([args] { run_subcommand([&] { return run_tune(*args); }); });
}

}  // namespace refract::cli
