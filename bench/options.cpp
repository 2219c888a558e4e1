#include "options.hpp"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <sstream>
#include <stdexcept>

namespace refract_bench {

std::string Variant::label() const {
  std::string s =
      std::string(refract::to_string(method)) + " " + std::string(refract::to_string(form)) + " " +
      std::string(refract::to_string(precision)) + " " + std::string(refract::to_string(layout)) +
      (rays_per_item == 0 ? std::string(tuned ? " auto tuned" : " auto untuned")
                          : " r" + std::to_string(rays_per_item));
  if (streaming == refract::TraceOptions::Streaming::always) s += " streamed";
  if (streaming == refract::TraceOptions::Streaming::never) s += " cached";
  if (prefetch_rays >= 0) s += " prefetch " + std::to_string(prefetch_rays);
  if (work_split == refract::TraceOptions::WorkSplit::interleaved) s += " interleaved";
  if (work_split == refract::TraceOptions::WorkSplit::contiguous) s += " contiguous";
  return s;
}

std::vector<Variant> Options::variants() const {
  if (quick) return spread;
  std::vector<Variant> out;
  for (refract::Layout layout : layouts)
    for (refract::Precision precision : precisions) {
      if (!holds(layout, storage_of(precision))) continue;
      for (refract::Method method : methods)
        for (refract::Form form : forms)
          for (int rpi : rays_per_item)
            for (refract::TraceOptions::Streaming st : streaming)
              for (int prefetch : prefetch_rays)
                for (refract::TraceOptions::WorkSplit split : work_splits)
                  out.push_back({method, form, precision, layout, rpi, st, prefetch, split});
    }
  return out;
}

namespace {

// --quick's variants: a spread that shows what accuracy costs, not a product of filters (a
// product of the few filters that fit in two minutes showed only stable float variants, whose
// errors on the standard workload all lie within 5 %). Each dimension is varied around one
// reference variant, heckbert stable float planar r16 with the library's stores:
//  * form x every precision tier, for Heckbert's formula (what each tier and form costs); double
//    with 8 rays per work-item, its fastest width (16 double lanes are two registers per value:
//    docs/results/rays-per-item.txt), so that the plot shows what the tier costs, not the width,
//  * form for Whitted's and the third formula in float (the stability cost of each method),
//  * the layout: packed, and the compact half and oct32 encodings,
//  * the stores: cached instead of the library's choice (streaming at 2^24),
//  * the library's own choices (lane count, split, prefetch) with this device's tuning and with
//    the generic defaults, planar and packed: what `refract tune` (or the database) gains.
// Keep the --quick help text and docs/benchmark.md in step with this list.
std::vector<Variant> quick_spread() {
  using refract::Form;
  using refract::Layout;
  using refract::Method;
  using refract::Precision;
  std::vector<Variant> s;
  for (Precision p : {Precision::float_fast, Precision::float32, Precision::float_correct,
                      Precision::mixed, Precision::float64})
    for (Form f : {Form::textbook, Form::stable})
      s.push_back({Method::heckbert, f, p, Layout::planar, p == Precision::float64 ? 8 : 16});
  for (Method m : {Method::whitted, Method::other})
    for (Form f : {Form::textbook, Form::stable})
      s.push_back({m, f, Precision::float32, Layout::planar, 16});
  for (Layout l : {Layout::packed, Layout::half, Layout::oct32})
    s.push_back({Method::heckbert, Form::stable, Precision::float32, l, 16});
  s.push_back({Method::heckbert, Form::stable, Precision::float32, Layout::planar, 16,
               refract::TraceOptions::Streaming::never});
  for (Layout l : {Layout::planar, Layout::packed})
    for (bool tuned : {true, false}) {
      Variant v{Method::heckbert, Form::stable, Precision::float32, l, 0};
      v.tuned = tuned;
      s.push_back(v);
    }
  return s;
}

template <class T, class Parse>
std::vector<T> parse_list(const std::vector<std::string>& items, Parse parse, const char* what) {
  std::vector<T> out;
  for (const std::string& item : items) {
    auto v = parse(item);
    if (!v) throw CLI::ValidationError(std::string("--") + what, "unknown value '" + item + "'");
    if (std::find(out.begin(), out.end(), *v) == out.end()) out.push_back(*v);
  }
  return out;
}

// "20", "2^20" or "1048576": 2^20 rays.
int parse_size(const std::string& item) {
  std::string s = item.rfind("2^", 0) == 0 ? item.substr(2) : item;
  std::size_t used = 0;
  unsigned long long v = std::stoull(s, &used);
  if (used != s.size()) throw CLI::ValidationError("--sizes", "'" + item + "' is not a number");
  if (item.rfind("2^", 0) == 0 || v <= 40) return static_cast<int>(v);
  if ((v & (v - 1)) != 0)
    throw CLI::ValidationError("--sizes", "'" + item + "' rays is not a power of two");
  int k = 0;
  while ((1ull << k) < v) ++k;
  return k;
}

std::string join(int argc, char** argv) {
  std::ostringstream s;
  for (int i = 0; i < argc; ++i) s << (i ? " " : "") << argv[i];
  return s.str();
}

}  // namespace

bool parse_options(int argc, char** argv, Options& o, int* exit_code) {
  CLI::App app{
      "refract-bench: kernel-only and end-to-end throughput of every refraction kernel variant, "
      "with the memory roofline, C++/glm peers, launch cost, build time and accuracy measured in "
      "the same run. Rays: unit I towards the surface, unit N into medium 1 (eta1), I·N < 0."};
  app.set_version_flag("--version", "refract-bench " REFRACT_VERSION);

  std::vector<std::string> sizes, methods, forms, precisions, layouts;
  std::vector<int> rpi;
  int max_log2 = 26;
  auto* o_sizes = app.add_option("--sizes", sizes,
                                 "Batch sizes: log2 exponents (10..26), 2^k, or ray counts; "
                                 "default 10,12,...,26 (--quick: 16,20,24)")
                      ->delimiter(',');
  app.add_option("--max-log2", max_log2, "Drop sizes above 2^max-log2 rays")
      ->capture_default_str()
      ->check(CLI::Range(0, 30));
  auto* o_methods =
      app.add_option("--methods", methods, "heckbert,whitted,other (default all)")->delimiter(',');
  auto* o_forms =
      app.add_option("--forms", forms, "textbook,stable (default both)")->delimiter(',');
  auto* o_prec = app.add_option("--precisions", precisions,
                                "float-fast,float,float-correct,mixed,double (default all)")
                     ->delimiter(',');
  auto* o_layouts = app.add_option("--layouts", layouts,
                                   layout_names(",") +
                                       " (default all; the compact half and oct32 "
                                       "layouts store float only)")
                        ->delimiter(',');
  auto* o_rpi =
      app.add_option("--rays-per-item", rpi, "1,4,8,16 (default all; --quick: 16, 8 for double)")
          ->delimiter(',');
  std::vector<std::string> streaming{"auto"};
  auto* o_streaming =
      app.add_option(
             "--streaming", streaming,
             "Output stores, one variant each: auto (the library's choice: streaming stores "
             "for 8/16 rays per work-item from the size the device's calibration found), always, "
             "never "
             "(default auto; --quick: auto, and never for one variant)")
          ->delimiter(',')
          ->capture_default_str()
          ->check(CLI::IsMember({"auto", "always", "never"}));
  std::vector<std::string> prefetch{"auto"};
  app.add_option("--prefetch-rays", prefetch,
                 "Software prefetch distance in rays, one variant each: auto (the library's "
                 "choice: 64 on CPUs), or 0 (none) to 4096 (default auto)")
      ->delimiter(',')
      ->capture_default_str();
  std::vector<std::string> split{"auto"};
  app.add_option("--work-split", split,
                 "How a launch shares its rays among work-items, one variant each: auto (the "
                 "library's choice), interleaved (a lane set per work-item, work-groups taken in "
                 "turn), contiguous (a work-group per compute unit, each work-item walking a "
                 "contiguous share) (default auto)")
      ->delimiter(',')
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "interleaved", "contiguous"}));
  auto* o_repeats =
      app.add_option("--repeats", o.repeats, "Timed samples per measurement (--quick: 5)")
          ->capture_default_str()
          ->check(CLI::Range(1, 1000));
  double min_sample_ms = o.min_sample_s * 1000;
  app.add_option("--min-sample-ms", min_sample_ms,
                 "A sample repeats a call until it lasts this long (ms)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 10000.0));
  app.add_option("--eta1", o.eta1, "Index of medium 1 (the side N points into)")
      ->capture_default_str();
  app.add_option("--eta2", o.eta2, "Index of medium 2")->capture_default_str();
  app.add_option("--seed", o.seed, "Seed of the ray generator")->capture_default_str();
  app.add_flag("--quick", o.quick,
               "Under 2 minutes, what accuracy costs: heckbert textbook and stable at every "
               "precision tier, whitted and other textbook and stable in float, all planar with "
               "16 rays per work-item (8 for double); heckbert stable float r16 also "
               "packed, half, oct32 and planar with cached stores; heckbert stable float planar "
               "and packed with the library's choices, tuned and untuned (auto tuned, auto "
               "untuned); 2^16, 2^20 and 2^24 rays, "
               "peers at every size (--methods, --forms, --precisions, --layouts, "
               "--rays-per-item, --streaming narrow this spread)");
  app.add_flag("!--no-kernel", o.kernels, "Skip the kernel variants (peers and roofline only)");
  app.add_flag("!--no-end-to-end", o.end_to_end, "Skip end-to-end (host arrays) timing");
  app.add_flag("!--no-peers", o.peers, "Skip the C++ and glm peers");
  app.add_flag("!--no-highway", o.highway, "Skip the Highway peer (hand-vectorised SoA loop)");
  app.add_flag("!--no-drjit", o.drjit, "Skip the Dr.Jit peer (Python child process)");
  app.add_option("--drjit-python", o.drjit_python,
                 "Python with drjit and numpy for the Dr.Jit peer (default: the build's "
                 "venv/bin/python3)");
  app.add_flag("!--no-roofline", o.roofline, "Skip the memory roofline");
  app.add_flag("!--no-launch", o.launch, "Skip the launch-cost measurement");
  app.add_flag("!--no-build", o.build, "Skip the cold/warm build-time measurement");
  app.add_flag("!--no-accuracy", o.accuracy,
               "Skip the accuracy per variant (standard workload and hard cases)");
  app.add_option("--accuracy-log2", o.accuracy_log2,
                 "Rays of the standard workload for the accuracy sample (log2)")
      ->capture_default_str()
      ->check(CLI::Range(4, 22));
  app.add_option("--hard-case-rays", o.hard_case_rays,
                 "Rays per batch of each hard-case family for the worst error / (u (1 + kappa)) "
                 "per variant (0: standard workload only)")
      ->capture_default_str()
      ->check(CLI::Range(0, 65536));
  app.add_option("--build-probe", o.build_probe,
                 "Configurations of the cold/warm build measurement: representative (one per "
                 "precision), all (every variant) or none")
      ->capture_default_str()
      ->check(CLI::IsMember({"representative", "all", "none"}));
  app.add_option(
         "--device-buffers", o.device_buffers,
         "Kernel-only buffers: copy (clCreateBuffer + write), host-ptr (CL_MEM_USE_HOST_PTR "
         "on the host arrays: no second copy in memory) or auto (host-ptr where the device "
         "shares host memory)")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "copy", "host-ptr"}));
  app.add_option("--memory-budget-gib", o.memory_budget_gib,
                 "Most memory one phase of a size may hold (0: 60% of MemAvailable); phases that "
                 "do not fit are split by layout, then skipped")
      ->capture_default_str();
  app.add_option("--large-log2", o.large_log2,
                 "Also trace one batch of 2^k rays (27..30) from host arrays through "
                 "Engine::trace, as the library splits it and in chunks of 2^26 rays, with the "
                 "peak memory (heckbert stable float packed; T and status out). 0: not run")
      ->capture_default_str()
      ->check(CLI::IsMember({0, 27, 28, 29, 30}));
  app.add_flag("--huge-pages", o.huge_pages,
               "madvise(MADV_HUGEPAGE) on every host array (all competitors alike)");
  app.add_option("--json", o.json_path, "Write every record as JSON to FILE");
  app.add_option("--csv", o.csv_path, "Write every record as CSV to FILE");
  app.add_option("--internal-probe-stage", o.probe_stage)->group("");
  app.add_option("--internal-probe-out", o.probe_out)->group("");
  app.add_option("--internal-probe-configs", o.probe_configs)->group("");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    *exit_code = app.exit(e);
    return false;
  }
  o.command_line = join(argc, argv);
  o.min_sample_s = min_sample_ms / 1000;

  try {
    auto pick = [&](CLI::Option* opt, std::vector<std::string>& v,
                    std::vector<std::string> quick_value, std::vector<std::string> all) {
      if (opt->count() == 0) v = o.quick ? quick_value : all;
    };
    pick(o_sizes, sizes, {"16", "20", "24"},
         {"10", "12", "14", "16", "18", "20", "22", "24", "26"});
    // Under --quick these lists are what the spread holds (they filter it), ordered so that
    // the build probe's representative configuration (first method, form and layout, last
    // rays per item, each precision) is one of its variants.
    pick(o_methods, methods, {"heckbert", "whitted", "other"}, {"heckbert", "whitted", "other"});
    pick(o_forms, forms, {"stable", "textbook"}, {"textbook", "stable"});
    pick(o_prec, precisions, {"float-fast", "float", "float-correct", "mixed", "double"},
         {"float-fast", "float", "float-correct", "mixed", "double"});
    std::vector<std::string> every_layout;
    for (const refract::LayoutInfo& l : refract::layout_table) every_layout.emplace_back(l.name);
    pick(o_layouts, layouts, {"planar", "packed", "half", "oct32"}, every_layout);
    if (o_rpi->count() == 0)
      rpi = o.quick ? std::vector<int>{8, 16} : std::vector<int>{1, 4, 8, 16};
    if (o_repeats->count() == 0 && o.quick) o.repeats = 5;
    if (o_streaming->count() == 0 && o.quick) streaming = {"auto", "never"};

    for (const std::string& s : sizes) {
      int k = parse_size(s);
      if (k < 0 || k > 30) throw CLI::ValidationError("--sizes", "2^" + std::to_string(k));
      if (k <= max_log2 &&
          std::find(o.size_log2.begin(), o.size_log2.end(), k) == o.size_log2.end())
        o.size_log2.push_back(k);
    }
    std::sort(o.size_log2.begin(), o.size_log2.end());
    o.methods = parse_list<refract::Method>(methods, refract::parse_method, "methods");
    o.forms = parse_list<refract::Form>(forms, refract::parse_form, "forms");
    o.precisions =
        parse_list<refract::Precision>(precisions, refract::parse_precision, "precisions");
    for (const std::string& name : layouts) {
      try {
        const refract::Layout l = layout_by_name(name);
        if (std::find(o.layouts.begin(), o.layouts.end(), l) == o.layouts.end())
          o.layouts.push_back(l);
      } catch (const std::invalid_argument& e) {
        throw CLI::ValidationError("--layouts", e.what());
      }
    }
    for (int r : rpi) {
      if (r != 1 && r != 4 && r != 8 && r != 16)
        throw CLI::ValidationError("--rays-per-item", "must be 1, 4, 8 or 16");
      if (std::find(o.rays_per_item.begin(), o.rays_per_item.end(), r) == o.rays_per_item.end())
        o.rays_per_item.push_back(r);
    }
    for (const std::string& st : streaming) {
      auto mode = st == "always"  ? refract::TraceOptions::Streaming::always
                  : st == "never" ? refract::TraceOptions::Streaming::never
                                  : refract::TraceOptions::Streaming::automatic;
      if (std::find(o.streaming.begin(), o.streaming.end(), mode) == o.streaming.end())
        o.streaming.push_back(mode);
    }
    for (const std::string& p : prefetch) {
      int rays = -1;
      if (p != "auto") {
        std::size_t used = 0;
        try {
          rays = std::stoi(p, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (used != p.size() || rays < 0 || rays > 4096)
          throw CLI::ValidationError(
              "--prefetch-rays", "'" + p + "' is neither auto nor a number of rays in [0, 4096]");
      }
      if (std::find(o.prefetch_rays.begin(), o.prefetch_rays.end(), rays) == o.prefetch_rays.end())
        o.prefetch_rays.push_back(rays);
    }
    o.work_splits.clear();
    for (const std::string& w : split) {
      auto mode = w == "interleaved"  ? refract::TraceOptions::WorkSplit::interleaved
                  : w == "contiguous" ? refract::TraceOptions::WorkSplit::contiguous
                                      : refract::TraceOptions::WorkSplit::automatic;
      if (std::find(o.work_splits.begin(), o.work_splits.end(), mode) == o.work_splits.end())
        o.work_splits.push_back(mode);
    }
    if (o.quick) {
      auto has = [](const auto& list, const auto& value) {
        return std::find(list.begin(), list.end(), value) != list.end();
      };
      for (const Variant& v : quick_spread())
        if (has(o.methods, v.method) && has(o.forms, v.form) && has(o.precisions, v.precision) &&
            has(o.layouts, v.layout) &&
            (v.rays_per_item == 0 || has(o.rays_per_item, v.rays_per_item)) &&
            has(o.streaming, v.streaming))
          for (int p : o.prefetch_rays)
            for (refract::TraceOptions::WorkSplit split : o.work_splits) {
              Variant w = v;
              w.prefetch_rays = p;
              w.work_split = split;
              o.spread.push_back(w);
            }
      if (o.spread.empty())
        throw CLI::ValidationError("--quick",
                                   "no variant of the quick spread passes these filters (without "
                                   "--quick they select every combination)");
    }
    if (!(o.eta1 > 0) || !(o.eta2 > 0))
      throw CLI::ValidationError("--eta1/--eta2", "refractive indices must be positive");
  } catch (const CLI::ParseError& e) {
    *exit_code = app.exit(e);
    return false;
  } catch (const std::exception& e) {
    *exit_code = app.exit(CLI::ValidationError("options", e.what()));
    return false;
  }
  return true;
}

}  // namespace refract_bench
