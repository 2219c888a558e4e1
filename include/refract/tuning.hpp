// refract: per-device tuning of the choices a trace leaves to the library (rays per work-item,
// work split, prefetch distance), as CLBlast and FFTW tune theirs: `refract tune` (Engine::tune)
// measures them on the device and keeps them in a cache file; a small database compiled into the
// library (data/tuning.json, one entry per measured kind of machine, each naming the results it
// came from) gives known devices good choices without a run; any other device gets the generic
// defaults (the rules in src/engine/kernel_config.cpp).
//
// Tuning changes speed only: every choice it makes gives the same bits (the kernels' lane count,
// work split and prefetch change how rays are scheduled, never what is computed for one).
#pragma once

#include <cstddef>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "refract/conventions.hpp"
#include "refract/device.hpp"
#include "refract/export.hpp"
#include "refract/layout.hpp"

namespace refract {

/// The configurations one tuned choice applies to: a method, form, precision tier and layout
/// (with any outputs and effects).
struct REFRACT_ENGINE_API TuningFamily {
  Method method = Method::heckbert;
  Form form = Form::stable;
  Precision precision = Precision::float32;
  Layout layout = Layout::planar;
  bool operator==(const TuningFamily&) const = default;
  /// "heckbert stable float planar".
  std::string label() const;
};

/// What a family's automatic choices are, and the measurement that chose them.
struct REFRACT_ENGINE_API TunedChoice {
  TuningFamily family;
  int rays_per_item = 16;        ///< 1, 4, 8 or 16.
  bool contiguous_walk = false;  ///< TraceOptions::WorkSplit::contiguous (else interleaved).
  int prefetch_rays = 0;         ///< 0 .. 4096.
  /// Medians, from the same interleaved rounds, of one launch with the generic defaults
  /// (untuned) and with this choice (tuned), at the in-cache size (index 0) and the size that
  /// streams from memory (index 1), in seconds; 0 where the choice carries no measurement.
  double untuned_seconds[2] = {0, 0};
  double tuned_seconds[2] = {0, 0};
  bool operator==(const TunedChoice&) const = default;
  /// The knobs as the tuner, `refract tune` and the benchmark print them: "r16 contiguous
  /// prefetch 64" (no "prefetch" where it is 0).
  std::string knobs() const;
  /// The same knobs as `other` (whatever the family and the measurements).
  bool same_knobs(const TunedChoice& other) const {
    return rays_per_item == other.rays_per_item && contiguous_walk == other.contiguous_walk &&
           prefetch_rays == other.prefetch_rays;
  }
};

/// The tuning a device's automatic choices follow.
struct REFRACT_ENGINE_API Tuning {
  /// Where it comes from: "generic defaults", "database entry NAME (from RESULTS)", "cache FILE"
  /// or "measured" (Engine::tune in this process).
  std::string source;
  /// The database entry's name, or the name `refract tune --database-entry` gave; empty for the
  /// generic defaults.
  std::string name;
  /// The results file a database entry came from (docs/results/...).
  std::string results;
  /// Rays of the in-cache and the memory size measured.
  std::size_t sizes[2] = {0, 0};
  std::vector<TunedChoice> choices;
  /// The choice for `family`, or nullptr: the generic defaults apply.
  const TunedChoice* find(const TuningFamily& family) const;
};

/// What Engine::tune measures.
struct TuneOptions {
  std::vector<Method> methods = {Method::heckbert};
  std::vector<Form> forms = {Form::stable, Form::textbook};
  /// Tiers the device cannot run (no fp64) are left out.
  std::vector<Precision> precisions = {Precision::float_fast, Precision::float32,
                                       Precision::float_correct, Precision::mixed,
                                       Precision::float64};
  std::vector<Layout> layouts = {Layout::planar, Layout::packed};
  /// The in-cache size and the size that streams from memory (rays).
  std::size_t cache_rays = std::size_t{1} << 16;
  std::size_t memory_rays = std::size_t{1} << 22;
  /// Interleaved rounds per comparison (the median of each candidate's rounds counts).
  int rounds = 5;
  /// A candidate replaces the current choice only where it is faster by this fraction on the
  /// geometric mean of the two sizes and not slower than this fraction at either: ties keep the
  /// generic defaults.
  double margin = 0.03;
  /// Called with one line per family measured (for a progress display); may be empty.
  std::function<void(const std::string&)> progress;
};

/// The generic defaults for a family on a device: the choice an untuned device gets (the rules
/// of src/engine/kernel_config.cpp).
REFRACT_ENGINE_API TunedChoice generic_choice(const DeviceInfo& device, const TuningFamily& family);

/// The tuning that applies to a device without measuring: REFRACT_TUNING=generic gives the
/// generic defaults; else this device's cache file (REFRACT_CACHE_DIR, else
/// $XDG_CACHE_HOME/refract or ~/.cache/refract: tuning-KEY.json, for this device, driver and
/// kernel source), else the database entry that matches the device, else the generic defaults.
REFRACT_ENGINE_API Tuning find_tuning(const DeviceInfo& device);

/// This device's tuning cache file (empty where no cache folder can be named).
REFRACT_ENGINE_API std::filesystem::path tuning_cache_file(const DeviceInfo& device);

/// The database entries compiled into the library (data/tuning.json): name, results file, and
/// the platform and device-name substrings an entry matches.
struct TuningDatabaseEntry {
  std::string name, results, platform_contains;
  std::vector<std::string> device_contains;
};
REFRACT_ENGINE_API std::vector<TuningDatabaseEntry> tuning_database();

/// A tuning as the cache file and the database hold it (JSON): with `device` the cache file's
/// identification of the device and kernel source.
REFRACT_ENGINE_API std::string tuning_to_json(const Tuning& tuning, const DeviceInfo* device);

/// A hash of the kernel source the library compiles (the embedded files, or REFRACT_KERNEL_DIR's):
/// a cache file made for other kernels is not used.
REFRACT_ENGINE_API std::string kernel_source_hash();

}  // namespace refract
