// Per-device tuning (include/refract/tuning.hpp): where a device's choices come from (the
// environment, its cache file, the database, the generic defaults), that the automatic choices
// follow them and only them, that a tuned choice changes no result, and the tuner itself.
#include "refract/tuning.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "refract/engine.hpp"
#include "refract/error.hpp"
#include "support.hpp"

namespace refract::test {
namespace {

namespace fs = std::filesystem;

fs::path fresh_cache_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() /
                       ("refract-tuning-test-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void write_text(const fs::path& file, const std::string& text) {
  std::ofstream out(file);
  out << text;
}

std::string read_text(const fs::path& file) {
  std::ifstream in(file);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

const TuningFamily kPlanarFloat{Method::heckbert, Form::stable, Precision::float32, Layout::planar};

/// A tuning whose one choice differs from the generic defaults in every knob a CPU has.
Tuning unusual_tuning(const DeviceInfo& device) {
  Tuning t;
  TunedChoice c = generic_choice(device, kPlanarFloat);
  c.rays_per_item = c.rays_per_item == 4 ? 8 : 4;
  c.contiguous_walk = !c.contiguous_walk;
  c.prefetch_rays = c.prefetch_rays == 32 ? 16 : 32;
  c.untuned_seconds[0] = 2e-4, c.untuned_seconds[1] = 9e-3;
  c.tuned_seconds[0] = 1e-4, c.tuned_seconds[1] = 8e-3;
  t.choices.push_back(c);
  t.sizes[0] = 1 << 16, t.sizes[1] = 1 << 22;
  return t;
}

TEST(TuningDatabase, EveryEntryParsesAndNamesItsResults) {
  const std::vector<TuningDatabaseEntry> entries = tuning_database();
  ASSERT_FALSE(entries.empty()) << "data/tuning.json has no entry";
  for (const TuningDatabaseEntry& e : entries) {
    SCOPED_TRACE(e.name);
    EXPECT_FALSE(e.name.empty());
    EXPECT_FALSE(e.platform_contains.empty());
    EXPECT_FALSE(e.device_contains.empty());
    // Each entry is a copy of a committed run (`refract tune --out-json`): the same choices.
    const fs::path results = fs::path(REFRACT_SOURCE_DIR) / e.results;
    ASSERT_TRUE(fs::is_regular_file(results)) << e.results;
    const nlohmann::json run = nlohmann::json::parse(read_text(results));
    DeviceInfo d;
    d.platform_name = e.platform_contains;
    for (const std::string& part : e.device_contains) d.device_name += part + " ";
    ScopedEnvironment tuning("REFRACT_TUNING", std::nullopt);
    ScopedEnvironment cache("REFRACT_CACHE_DIR", fresh_cache_dir("entries").string());
    const Tuning t = find_tuning(d);
    ASSERT_EQ(t.choices.size(), run.at("choices").size());
    nlohmann::json ours = nlohmann::json::parse(tuning_to_json(t, nullptr));
    EXPECT_EQ(ours.at("choices"), run.at("choices"))
        << "data/tuning.json's entry differs from " << e.results;
    EXPECT_EQ(run.at("name"), e.name);
  }
}

TEST(TuningDatabase, AMatchingEntryApplies) {
  ScopedEnvironment cache("REFRACT_CACHE_DIR", fresh_cache_dir("database").string());
  ScopedEnvironment tuning("REFRACT_TUNING", std::nullopt);
  for (const TuningDatabaseEntry& e : tuning_database()) {
    DeviceInfo d;
    d.platform_name = "x " + e.platform_contains + " y";
    for (const std::string& part : e.device_contains) d.device_name += part + " ";
    const Tuning t = find_tuning(d);
    EXPECT_EQ(t.source, "database entry " + e.name + " (from " + e.results + ")");
    EXPECT_FALSE(t.choices.empty()) << e.name;
    d.device_name = "another device";
    EXPECT_EQ(find_tuning(d).source, "generic defaults") << e.name;
  }
}

TEST(Tuning, TheEnvironmentChoosesTheGenericDefaults) {
  ScopedEnvironment tuning("REFRACT_TUNING", "generic");
  Engine engine;
  EXPECT_EQ(engine.tuning().source, "generic defaults (REFRACT_TUNING=generic)");
  EXPECT_TRUE(engine.tuning().choices.empty());
  ScopedEnvironment wrong("REFRACT_TUNING", "fast");
  try {
    find_tuning(engine.device());
    FAIL() << "REFRACT_TUNING=fast was taken";
  } catch (const ArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("REFRACT_TUNING='fast'"), std::string::npos) << e.what();
  }
}

TEST(Tuning, TheAutomaticChoicesFollowTheCacheFileAndChangeNoResult) {
  const fs::path dir = fresh_cache_dir("follow");
  ScopedEnvironment cache("REFRACT_CACHE_DIR", dir.string());
  ScopedEnvironment tuning("REFRACT_TUNING", std::nullopt);
  DeviceInfo device = Engine().device();
  const Tuning written = unusual_tuning(device);
  const TunedChoice& choice = written.choices[0];
  write_text(tuning_cache_file(device), tuning_to_json(written, &device));

  Engine engine;
  EXPECT_EQ(engine.tuning().source, "cache " + tuning_cache_file(device).string());
  ASSERT_EQ(engine.tuning().choices.size(), 1u);
  EXPECT_EQ(engine.tuning().choices[0], choice);

  const Outputs outputs;
  const KernelConfig tuned = engine.config_for(TraceOptions{}, Layout::planar, outputs);
  EXPECT_EQ(tuned.rays_per_item, choice.rays_per_item);
  EXPECT_EQ(tuned.contiguous_walk, choice.contiguous_walk);
  EXPECT_EQ(tuned.prefetch_rays, choice.prefetch_rays);
  // Not tuned on request, for another family, or where the caller fixes the lane count (the
  // tuned split and prefetch were measured with the tuned one): the generic defaults.
  const TunedChoice generic = generic_choice(engine.device(), kPlanarFloat);
  TraceOptions untuned;
  untuned.tuned = false;
  const KernelConfig g = engine.config_for(untuned, Layout::planar, outputs);
  EXPECT_EQ(g.rays_per_item, generic.rays_per_item);
  EXPECT_EQ(g.contiguous_walk, generic.contiguous_walk);
  EXPECT_EQ(g.prefetch_rays, generic.prefetch_rays);
  TraceOptions textbook;
  textbook.form = Form::textbook;
  EXPECT_EQ(engine.config_for(textbook, Layout::planar, outputs).rays_per_item,
            generic_choice(engine.device(),
                           {Method::heckbert, Form::textbook, Precision::float32, Layout::planar})
                .rays_per_item);
  TraceOptions fixed;
  fixed.rays_per_item = generic.rays_per_item;
  const KernelConfig f = engine.config_for(fixed, Layout::planar, outputs);
  EXPECT_EQ(f.contiguous_walk, generic.contiguous_walk);
  EXPECT_EQ(f.prefetch_rays, generic.prefetch_rays);
  // Explicit knobs win over the tuning.
  TraceOptions all_fixed = fixed;
  all_fixed.prefetch_rays = 0;
  all_fixed.work_split = TraceOptions::WorkSplit::interleaved;
  EXPECT_EQ(engine.config_for(all_fixed, Layout::planar, outputs).prefetch_rays, 0);
  EXPECT_FALSE(engine.config_for(all_fixed, Layout::planar, outputs).contiguous_walk);

  // The same bits either way (run() poisons the outputs and checks every element written).
  const Rays rays = random_entering_rays(5000, test_seed(31));
  RunSpec spec;
  spec.path = Path::device_buffers;
  spec.layout = Layout::planar;
  const Results with_tuning = run(engine, rays, 1.0, 1.5, spec);
  spec.options.tuned = false;
  const Results without = run(engine, rays, 1.0, 1.5, spec);
  EXPECT_EQ(with_tuning.transmitted, without.transmitted);
  EXPECT_EQ(with_tuning.reflected, without.reflected);
  EXPECT_EQ(with_tuning.status, without.status);
}

TEST(Tuning, ACacheFileOfOtherKernelsOrCutShortIsNotUsed) {
  const fs::path dir = fresh_cache_dir("stale");
  ScopedEnvironment cache("REFRACT_CACHE_DIR", dir.string());
  ScopedEnvironment tuning("REFRACT_TUNING", std::nullopt);
  const DeviceInfo device = Engine().device();
  const std::string text = tuning_to_json(unusual_tuning(device), &device);
  const fs::path file = tuning_cache_file(device);
  write_text(file, text);
  ASSERT_EQ(find_tuning(device).source, "cache " + file.string());
  // Other kernel source (an edited kernel, another version of the library).
  nlohmann::json j = nlohmann::json::parse(text);
  j["kernel_source_hash"] = "0000000000000000";
  write_text(file, j.dump());
  EXPECT_EQ(find_tuning(device).source.rfind("cache", 0), std::string::npos);
  // Another device's file under this name, a file cut short, a choice out of range.
  j = nlohmann::json::parse(text);
  j["device"] = "another device";
  write_text(file, j.dump());
  EXPECT_EQ(find_tuning(device).source.rfind("cache", 0), std::string::npos);
  write_text(file, text.substr(0, text.size() / 2));
  EXPECT_EQ(find_tuning(device).source.rfind("cache", 0), std::string::npos);
  j = nlohmann::json::parse(text);
  j["choices"][0]["rays_per_item"] = 5;
  write_text(file, j.dump());
  EXPECT_EQ(find_tuning(device).source.rfind("cache", 0), std::string::npos);
}

TEST(Tuning, TuneMeasuresWritesTheCacheAndKeepsOtherFamilies) {
  const fs::path dir = fresh_cache_dir("tune");
  ScopedEnvironment cache("REFRACT_CACHE_DIR", dir.string());
  ScopedEnvironment tuning("REFRACT_TUNING", std::nullopt);
  Engine engine;
  TuneOptions o;
  o.forms = {Form::stable};
  o.precisions = {Precision::float32};
  o.layouts = {Layout::planar};
  o.cache_rays = 4096;
  o.memory_rays = 16384;
  o.rounds = 1;
  std::vector<std::string> lines;
  o.progress = [&](const std::string& line) { lines.push_back(line); };
  const Tuning& first = engine.tune(o);
  ASSERT_EQ(first.choices.size(), 1u);
  const TunedChoice& c = first.choices[0];
  EXPECT_EQ(c.family, kPlanarFloat);
  EXPECT_TRUE(c.rays_per_item == 4 || c.rays_per_item == 8 || c.rays_per_item == 16 ||
              c.rays_per_item == generic_choice(engine.device(), kPlanarFloat).rays_per_item);
  for (int s = 0; s < 2; ++s) {
    EXPECT_GT(c.tuned_seconds[s], 0);
    EXPECT_GT(c.untuned_seconds[s], 0);
  }
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0].rfind("heckbert stable float planar: ", 0), 0u) << lines[0];
  EXPECT_EQ(first.source, "measured (cache " + tuning_cache_file(engine.device()).string() + ")");
  EXPECT_EQ(&engine.tuning(), &first);
  EXPECT_EQ(find_tuning(engine.device()).choices, first.choices);

  // A second family: the first stays in the cache file, and the first tuning's reference too.
  const TunedChoice kept = c;
  o.precisions = {Precision::float_fast};
  const Tuning& second = engine.tune(o);
  ASSERT_EQ(second.choices.size(), 2u);
  EXPECT_EQ(second.choices[1], kept);
  EXPECT_EQ(second.choices[0].family.precision, Precision::float_fast);
  EXPECT_EQ(first.choices[0], kept);
  const nlohmann::json j = nlohmann::json::parse(read_text(tuning_cache_file(engine.device())));
  EXPECT_EQ(j.at("choices").size(), 2u);

  TuneOptions bad = o;
  bad.rounds = 0;
  EXPECT_THROW(engine.tune(bad), ArgumentError);
  bad = o;
  bad.memory_rays = 100, bad.cache_rays = 1000;
  EXPECT_THROW(engine.tune(bad), ArgumentError);
  bad = o;
  bad.layouts.clear();
  EXPECT_THROW(engine.tune(bad), ArgumentError);
}

}  // namespace
}  // namespace refract::test
