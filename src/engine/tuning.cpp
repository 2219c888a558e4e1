// refract: per-device tuning of the automatic choices (include/refract/tuning.hpp): where a
// device's choices come from (cache file, database, generic defaults), and the tuner that measures
// them. The tuner compares candidates as the benchmark compares variants: in interleaved rounds,
// by medians, at an in-cache size and a size that streams from memory, and keeps a candidate only
// where it beats the current choice by a margin at both, so that a tie keeps the generic defaults
// and a tuned device is never slower than an untuned one by more than the noise.
#include "refract/tuning.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "engine_impl.hpp"
#include "refract/host_memory.hpp"
#include "refract/kernel_source.hpp"

namespace refract {
namespace detail {
extern const char* const tuning_database_json;  // data/tuning.json (cmake/embed_text.cmake)
}  // namespace detail

namespace {

constexpr const char* kFormat = "refract tuning 1";
constexpr const char* kEnvironment = "REFRACT_TUNING";

template <class T, class Parse>
T parse_named(const nlohmann::json& j, const char* field, Parse parse) {
  const std::string text = j.at(field).get<std::string>();
  auto v = parse(text);
  if (!v) throw Error(std::string("tuning: ") + field + " '" + text + "' is not one");
  return *v;
}

nlohmann::json choice_json(const TunedChoice& c) {
  const TuningFamily& f = c.family;
  return {{"method", to_string(f.method)},
          {"form", to_string(f.form)},
          {"precision", to_string(f.precision)},
          {"layout", to_string(f.layout)},
          {"rays_per_item", c.rays_per_item},
          {"work_split", c.contiguous_walk ? "contiguous" : "interleaved"},
          {"prefetch_rays", c.prefetch_rays},
          {"untuned_seconds", {c.untuned_seconds[0], c.untuned_seconds[1]}},
          {"tuned_seconds", {c.tuned_seconds[0], c.tuned_seconds[1]}}};
}

/// A choice as choice_json writes it; throws refract::Error (nlohmann's errors included) where
/// a field is missing or out of range.
TunedChoice parse_choice(const nlohmann::json& j) {
  TunedChoice c;
  c.family.method = parse_named<Method>(j, "method", parse_method);
  c.family.form = parse_named<Form>(j, "form", parse_form);
  c.family.precision = parse_named<Precision>(j, "precision", parse_precision);
  c.family.layout = parse_named<Layout>(j, "layout", parse_layout);
  c.rays_per_item = j.at("rays_per_item").get<int>();
  if (!valid_rays_per_item(c.rays_per_item))
    throw Error("tuning: rays_per_item " + std::to_string(c.rays_per_item) +
                " is not 1, 4, 8 or 16");
  const std::string split = j.at("work_split").get<std::string>();
  if (split != "contiguous" && split != "interleaved")
    throw Error("tuning: work_split '" + split + "' is not contiguous or interleaved");
  c.contiguous_walk = split == "contiguous";
  c.prefetch_rays = j.at("prefetch_rays").get<int>();
  if (c.prefetch_rays < 0 || c.prefetch_rays > max_prefetch_rays)
    throw Error("tuning: prefetch_rays " + std::to_string(c.prefetch_rays) + " is outside [0, " +
                std::to_string(max_prefetch_rays) + "]");
  for (int i = 0; i < 2; ++i) {
    c.untuned_seconds[i] = j.at("untuned_seconds").at(i).get<double>();
    c.tuned_seconds[i] = j.at("tuned_seconds").at(i).get<double>();
  }
  return c;
}

/// The fields a cache file and a database entry share.
Tuning parse_tuning(const nlohmann::json& j) {
  Tuning t;
  t.name = j.value("name", "");
  t.results = j.value("results", "");
  if (j.contains("sizes"))
    for (int i = 0; i < 2; ++i) t.sizes[i] = j.at("sizes").at(i).get<std::size_t>();
  for (const auto& c : j.at("choices")) {
    TunedChoice choice = parse_choice(c);
    if (t.find(choice.family) != nullptr)
      throw Error("tuning: two choices for " + choice.family.label());
    t.choices.push_back(choice);
  }
  return t;
}

/// This device's cache file, if it is there, whole, of this device and of this kernel source.
bool read_cache(const std::filesystem::path& file, const DeviceInfo& d, Tuning& out) {
  std::error_code ec;
  if (file.empty() || !std::filesystem::is_regular_file(file, ec)) return false;
  std::ifstream in(file);
  if (!in) return false;
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    if (j.at("format") != kFormat || j.at("device") != d.describe() ||
        j.at("kernel_source_hash") != kernel_source_hash())
      return false;
    out = parse_tuning(j);
  } catch (const std::exception&) {
    return false;  // a file cut short or edited by hand: as if there were none
  }
  out.source = "cache " + file.string();
  return true;
}

struct DatabaseEntry {
  TuningDatabaseEntry match;
  Tuning tuning;
};

const std::vector<DatabaseEntry>& database() {
  // The library's own data: an entry that does not parse is a bug, which the tests catch
  // (TuningDatabase.EveryEntryParses); here it is an error, not a silent fallback.
  static const std::vector<DatabaseEntry> entries = [] {
    std::vector<DatabaseEntry> out;
    const nlohmann::json j = nlohmann::json::parse(detail::tuning_database_json);
    for (const auto& e : j.at("entries")) {
      DatabaseEntry entry;
      try {
        entry.match.name = e.at("name").get<std::string>();
        entry.match.results = e.at("results").get<std::string>();
        entry.match.platform_contains = e.at("platform_contains").get<std::string>();
        entry.match.device_contains = e.at("device_contains").get<std::vector<std::string>>();
        entry.tuning = parse_tuning(e);
      } catch (const std::exception& error) {
        throw Error("the tuning database (data/tuning.json), entry '" + entry.match.name +
                    "': " + error.what());
      }
      out.push_back(std::move(entry));
    }
    return out;
  }();
  return entries;
}

bool matches(const TuningDatabaseEntry& e, const DeviceInfo& d) {
  if (d.platform_name.find(e.platform_contains) == std::string::npos) return false;
  for (const std::string& part : e.device_contains)
    if (d.device_name.find(part) == std::string::npos) return false;
  return true;
}

/// Rays in one layout and storage type for the tuner, `capacity` of them: unit normals in every
/// direction and unit incident directions towards the surface (I·N < 0), from a fixed seed, so
/// that the stable forms' branches see what a scene gives them; T, R and status as outputs.
struct TuneRays {
  TuneRays(Engine::Impl& impl, Layout layout, Precision precision, std::size_t capacity)
      : incident(bytes_per_vector(layout, precision) * capacity),
        normal(incident.size),
        transmitted(incident.size),
        reflected(incident.size),
        status(capacity) {
    std::uint64_t state = 0x9e3779b97f4a7c15ull;
    auto uniform = [&] {  // xorshift64*: in [-1, 1)
      state ^= state >> 12, state ^= state << 25, state ^= state >> 27;
      return static_cast<double>((state * 2685821657736338717ull) >> 11) * 0x1p-52 - 1.0;
    };
    auto unit = [&] {
      for (;;) {
        Vec3<double> v{uniform(), uniform(), uniform()};
        const double n2 = dot(v, v);
        if (n2 > 1e-4 && n2 <= 1) return v * (1 / std::sqrt(n2));
      }
    };
    for (std::size_t k = 0; k < capacity; ++k) {
      const Vec3<double> n = unit();
      Vec3<double> i = unit();
      if (dot(i, n) > 0) i = i * -1.0;
      store_vector(layout, precision, incident.data, capacity, k, i);
      store_vector(layout, precision, normal.data, capacity, k, n);
    }
    batch.layout = layout;
    batch.plane_stride = capacity;
    // The caller's memory in place where the device shares it (as the library's host traces do),
    // else device buffers with the rays copied once.
    auto wrap = [&](AlignedBlock& b, bool input) {
      return cl_checked("clCreateBuffer (tuning)", [&] {
        if (impl.info.host_unified_memory)
          return cl::Buffer(impl.context,
                            (input ? CL_MEM_READ_ONLY : CL_MEM_READ_WRITE) | CL_MEM_USE_HOST_PTR,
                            b.size, b.data);
        return input ? cl::Buffer(impl.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, b.size,
                                  b.data)
                     : cl::Buffer(impl.context, CL_MEM_READ_WRITE, b.size);
      });
    };
    batch.incident.buffer = wrap(incident, true);
    batch.normal.buffer = wrap(normal, true);
    batch.transmitted.buffer = wrap(transmitted, false);
    batch.reflected.buffer = wrap(reflected, false);
    batch.status.buffer = wrap(status, false);
  }
  AlignedBlock incident, normal, transmitted, reflected, status;
  DeviceBatch batch;
};

/// The measurement of one family's candidates.
class FamilyTuner {
 public:
  FamilyTuner(Engine& engine, const cl::CommandQueue& queue, TuneRays& rays,
              const TuneOptions& options)
      : engine_(engine), queue_(queue), rays_(rays), options_(options) {}

  /// Medians per candidate and size (index 0 in cache, 1 from memory), from interleaved rounds.
  std::vector<std::array<double, 2>> measure(const std::vector<TunedChoice>& candidates) {
    build(candidates);
    const std::size_t sizes[2] = {options_.cache_rays, options_.memory_rays};
    // Warm-up: PoCL compiles a kernel's work-group function on its first launch.
    for (const TunedChoice& c : candidates)
      for (std::size_t count : sizes) launch(c, count);
    std::vector<std::array<std::vector<double>, 2>> samples(candidates.size());
    for (int round = 0; round < options_.rounds; ++round)
      for (int s = 0; s < 2; ++s)
        for (std::size_t k = 0; k < candidates.size(); ++k)
          samples[k][s].push_back(seconds_per_launch(candidates[k], sizes[s]));
    std::vector<std::array<double, 2>> medians(candidates.size());
    for (std::size_t k = 0; k < candidates.size(); ++k)
      for (int s = 0; s < 2; ++s) medians[k][s] = median_of(samples[k][s]);
    return medians;
  }

  /// Whether times a beat times b: faster by the margin on the geometric mean of the sizes and
  /// not slower by it at either.
  bool beats(const std::array<double, 2>& a, const std::array<double, 2>& b) const {
    const double r0 = a[0] / b[0], r1 = a[1] / b[1];
    return std::sqrt(r0 * r1) < 1 - options_.margin && std::max(r0, r1) < 1 + options_.margin;
  }

 private:
  TraceOptions trace_options(const TunedChoice& c) const {
    TraceOptions o;
    o.method = c.family.method;
    o.form = c.family.form;
    o.precision = c.family.precision;
    o.rays_per_item = c.rays_per_item;
    o.prefetch_rays = c.prefetch_rays;
    o.work_split = c.contiguous_walk ? TraceOptions::WorkSplit::contiguous
                                     : TraceOptions::WorkSplit::interleaved;
    o.tuned = false;
    return o;
  }

  /// Builds the candidates' programs side by side (a program build is most of a candidate's
  /// cost on a cold cache, and builds of different programs run in parallel).
  void build(const std::vector<TunedChoice>& candidates) {
    std::vector<std::thread> threads;
    std::vector<std::exception_ptr> errors(candidates.size());
    const Outputs outputs;  // T, R and status, what TuneRays holds
    for (std::size_t k = 0; k < candidates.size(); ++k)
      threads.emplace_back([&, k] {
        try {
          engine_.program(
              engine_.config_for(trace_options(candidates[k]), rays_.batch.layout, outputs));
        } catch (...) {
          errors[k] = std::current_exception();
        }
      });
    for (auto& t : threads) t.join();
    for (auto& e : errors)
      if (e) std::rethrow_exception(e);
  }

  void launch(const TunedChoice& c, std::size_t count) {
    rays_.batch.count = count;
    engine_.enqueue_trace_on(queue_, rays_.batch, EffectInputs{}, 1.0, 1.5, trace_options(c));
    queue_.finish();
  }

  /// One sample: launches repeated for at least a millisecond (a launch in cache takes tens of
  /// microseconds, of which PoCL's launch cost is a part), per launch.
  double seconds_per_launch(const TunedChoice& c, std::size_t count) {
    int launches = 0;
    double total = 0;
    do {
      total += seconds_of([&] { launch(c, count); });
      ++launches;
    } while (total < 1e-3);
    return total / launches;
  }

  Engine& engine_;
  const cl::CommandQueue& queue_;
  TuneRays& rays_;
  const TuneOptions& options_;
};

/// Tunes one family: the lane count first (4, 8, 16 and the generic default), then the work
/// split and the prefetch distance at the lane count chosen, each against the choice so far;
/// then the result against the generic defaults once more in rounds of their own, so that a
/// choice that won by chance in one comparison does not stay.
TunedChoice tune_family(FamilyTuner& tuner, const TunedChoice& untuned) {
  TunedChoice best = untuned;
  std::array<double, 2> best_times{};
  {
    std::vector<TunedChoice> candidates = {untuned};
    for (int r : {4, 8, 16}) {
      if (r == untuned.rays_per_item) continue;
      TunedChoice c = untuned;
      c.rays_per_item = r;
      c.prefetch_rays = r >= 4 ? untuned.prefetch_rays : 0;
      candidates.push_back(c);
    }
    const auto times = tuner.measure(candidates);
    best_times = times[0];
    for (std::size_t k = 1; k < candidates.size(); ++k)
      if (tuner.beats(times[k], best_times)) best = candidates[k], best_times = times[k];
  }
  auto try_one = [&](TunedChoice candidate) {
    const auto times = tuner.measure({best, candidate});
    if (tuner.beats(times[1], times[0])) best = candidate;
  };
  {
    TunedChoice c = best;
    c.contiguous_walk = !c.contiguous_walk;
    try_one(c);
  }
  if (best.rays_per_item >= 4) {
    TunedChoice c = best;
    c.prefetch_rays = c.prefetch_rays > 0 ? 0 : 64;
    try_one(c);
  }
  TunedChoice result = untuned;
  if (best.same_knobs(untuned)) {
    for (int s = 0; s < 2; ++s) result.untuned_seconds[s] = result.tuned_seconds[s] = best_times[s];
    return result;
  }
  const auto times = tuner.measure({untuned, best});
  if (tuner.beats(times[1], times[0])) result = best;
  for (int s = 0; s < 2; ++s) {
    result.untuned_seconds[s] = times[0][s];
    result.tuned_seconds[s] = result.same_knobs(untuned) ? times[0][s] : times[1][s];
  }
  return result;
}

}  // namespace

std::filesystem::path tuning_cache_file(const DeviceInfo& d) {
  const std::filesystem::path dir = cache_directory();
  if (dir.empty()) return {};
  return dir / ("tuning-" + device_cache_key(d) + ".json");
}

std::string TunedChoice::knobs() const {
  std::string s =
      "r" + std::to_string(rays_per_item) + (contiguous_walk ? " contiguous" : " interleaved");
  if (prefetch_rays > 0) s += " prefetch " + std::to_string(prefetch_rays);
  return s;
}

std::string TuningFamily::label() const {
  return std::string(to_string(method)) + " " + std::string(to_string(form)) + " " +
         std::string(to_string(precision)) + " " + std::string(to_string(layout));
}

const TunedChoice* Tuning::find(const TuningFamily& family) const {
  for (const TunedChoice& c : choices)
    if (c.family == family) return &c;
  return nullptr;
}

TunedChoice generic_choice(const DeviceInfo& device, const TuningFamily& family) {
  TunedChoice c;
  c.family = family;
  c.rays_per_item =
      automatic_rays_per_item(device, family.layout, family.precision, family.method, family.form);
  c.prefetch_rays = automatic_prefetch_rays(device, c.rays_per_item, family.precision);
  c.contiguous_walk = automatic_contiguous_walk(device, family.precision);
  return c;
}

std::string kernel_source_hash() {
  std::string text;
  for (const std::string& name : embedded_kernel_files()) {
    text += name;
    text += '\0';
    text += kernel_file(name);
    text += '\0';
  }
  return fnv1a_hex(text);
}

std::vector<TuningDatabaseEntry> tuning_database() {
  std::vector<TuningDatabaseEntry> out;
  for (const DatabaseEntry& e : database()) out.push_back(e.match);
  return out;
}

Tuning find_tuning(const DeviceInfo& device) {
  if (const char* env = std::getenv(kEnvironment); env != nullptr && *env != '\0') {
    if (std::string_view(env) != "generic")
      throw ArgumentError(std::string(kEnvironment) + "='" + env +
                          "': 'generic' (the generic defaults, no tuning) or unset (this device's "
                          "cache file, else its database entry, else the generic defaults)");
    Tuning t;
    t.source = "generic defaults (REFRACT_TUNING=generic)";
    return t;
  }
  Tuning t;
  if (read_cache(tuning_cache_file(device), device, t)) return t;
  for (const DatabaseEntry& e : database())
    if (matches(e.match, device)) {
      t = e.tuning;
      t.source = "database entry " + e.match.name + " (from " + e.match.results + ")";
      return t;
    }
  t.source = "generic defaults";
  return t;
}

std::string tuning_to_json(const Tuning& t, const DeviceInfo* device) {
  nlohmann::json j;
  j["format"] = kFormat;
  j["name"] = t.name;
  j["results"] = t.results;
  if (device != nullptr) {
    j["device"] = device->describe();
    j["kernel_source_hash"] = kernel_source_hash();
  }
  j["sizes"] = {t.sizes[0], t.sizes[1]};
  j["choices"] = nlohmann::json::array();
  for (const TunedChoice& c : t.choices) j["choices"].push_back(choice_json(c));
  return j.dump(1) + "\n";
}

const Tuning& Engine::tuning() {
  return *impl_->current_tuning();
}

const Tuning& Engine::tune(const TuneOptions& o) {
  if (o.rounds < 1)
    throw ArgumentError("TuneOptions::rounds is " + std::to_string(o.rounds) + "; at least 1");
  if (o.cache_rays < 1 || o.memory_rays < o.cache_rays)
    throw ArgumentError("TuneOptions: cache_rays (" + std::to_string(o.cache_rays) +
                        ") must be at least 1 and at most memory_rays (" +
                        std::to_string(o.memory_rays) + ")");
  if (!(o.margin >= 0 && o.margin < 0.5))
    throw ArgumentError("TuneOptions::margin is " + number(o.margin) + "; it must be in [0, 0.5)");
  if (o.methods.empty() || o.forms.empty() || o.precisions.empty() || o.layouts.empty())
    throw ArgumentError("TuneOptions: methods, forms, precisions and layouts must name one each");
  Tuning t;
  t.source = "measured";
  t.sizes[0] = o.cache_rays;
  t.sizes[1] = o.memory_rays;
  // Choices of the cache file for families not measured now stay.
  Tuning previous;
  if (read_cache(tuning_cache_file(impl_->info), impl_->info, previous)) t.name = previous.name;
  cl::CommandQueue queue = cl_checked("clCreateCommandQueue (tuning)", [&] {
    return cl::CommandQueue(impl_->context, impl_->device);
  });
  std::vector<TuningFamily> measured;
  for (Layout layout : o.layouts)
    for (bool doubles : {false, true}) {
      std::vector<Precision> tiers;
      for (Precision p : o.precisions)
        if (stores_double(p) == doubles && !(doubles && info(layout).compact) &&
            (!needs_fp64(p) || impl_->info.fp64))
          tiers.push_back(p);
      if (tiers.empty()) continue;
      require_host_memory(5 * bytes_per_vector(layout, tiers[0]) * o.memory_rays,
                          "tuning's rays in the " + std::string(to_string(layout)) + " layout");
      TuneRays rays(*impl_, layout, tiers[0], o.memory_rays);
      FamilyTuner tuner(*this, queue, rays, o);
      for (Precision p : tiers)
        for (Method m : o.methods)
          for (Form f : o.forms) {
            const TuningFamily family{m, f, p, layout};
            const TunedChoice untuned = generic_choice(impl_->info, family);
            const TunedChoice choice = tune_family(tuner, untuned);
            t.choices.push_back(choice);
            measured.push_back(family);
            if (o.progress) {
              char ratios[96];
              std::snprintf(ratios, sizeof ratios, "untuned/tuned %.2f in cache, %.2f from memory",
                            choice.untuned_seconds[0] / choice.tuned_seconds[0],
                            choice.untuned_seconds[1] / choice.tuned_seconds[1]);
              o.progress(family.label() + ": " + choice.knobs() + " (generic " + untuned.knobs() +
                         "), " + ratios);
            }
          }
    }
  for (const TunedChoice& c : previous.choices)
    if (std::find(measured.begin(), measured.end(), c.family) == measured.end())
      t.choices.push_back(c);
  const std::filesystem::path file = tuning_cache_file(impl_->info);
  t.source = write_cache_file(file, tuning_to_json(t, &impl_->info))
                 ? "measured (cache " + file.string() + ")"
                 : "measured (not kept: no cache file could be written" +
                       (file.empty() ? std::string() : " at " + file.string()) + ")";
  auto shared = std::make_shared<const Tuning>(std::move(t));
  std::lock_guard lock(impl_->tuning_mutex);
  impl_->tuning = shared;
  impl_->every_tuning.push_back(shared);
  return *shared;
}

}  // namespace refract
