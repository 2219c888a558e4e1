// When the batch kernel streams its stores (Engine::streams, Engine::streaming_calibration): the
// decision rules, the calibration's measurement, its cache file and the environment override.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>

#include "refract/engine.hpp"
#include "refract/error.hpp"
#include "support.hpp"

namespace refract::test {
namespace {

namespace fs = std::filesystem;

/// A fresh, empty cache folder for one test.
fs::path fresh_cache_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() /
                       ("refract-streaming-test-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string read_text(const fs::path& file) {
  std::ifstream in(file);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::size_t files_in(const fs::path& dir) {
  std::size_t n = 0;
  for (const auto& entry : fs::directory_iterator(dir)) n += entry.is_regular_file() ? 1 : 0;
  return n;
}

KernelConfig planar_config(Engine& engine) {
  TraceOptions o;
  o.rays_per_item = 16;
  return engine.config_for(o, Layout::planar, Outputs{});
}

TEST(StreamingCalibration, MeasuresOnceThenReadsItsCacheFile) {
  const fs::path dir = fresh_cache_dir("cache");
  ScopedEnvironment cache("REFRACT_CACHE_DIR", dir.string());
  ScopedEnvironment threshold("REFRACT_STREAMING_THRESHOLD", std::nullopt);
  Engine engine;
  if (!engine.device().is_cpu) GTEST_SKIP() << "only CPU devices are calibrated";
  const StreamingCalibration measured = engine.streaming_calibration();
  EXPECT_EQ(measured.source, "measured");
  // Four working sets, 1.6 MB to 103 MB (49 bytes a ray), each with both timings.
  ASSERT_EQ(measured.points.size(), 4u);
  EXPECT_EQ(measured.points.front().bytes, 49u << 15);
  EXPECT_EQ(measured.points.back().bytes, 49u << 21);
  for (const auto& p : measured.points) {
    EXPECT_GT(p.ordinary_seconds, 0);
    EXPECT_GT(p.streaming_seconds, 0);
  }
  // The threshold is a measured size (or never), and streaming wins at it and above.
  bool seen = measured.threshold_bytes == StreamingCalibration::never;
  for (const auto& p : measured.points) {
    if (p.bytes == measured.threshold_bytes) seen = true;
    if (p.bytes >= measured.threshold_bytes) {
      EXPECT_LT(p.streaming_seconds, 0.95 * p.ordinary_seconds) << p.bytes << " bytes";
    }
  }
  EXPECT_TRUE(seen) << measured.threshold_bytes;
  ASSERT_EQ(files_in(dir), 1u);  // the cache file, no temporary left

  Engine second;
  const StreamingCalibration& cached = second.streaming_calibration();
  EXPECT_EQ(cached.source.rfind("cache ", 0), 0u) << cached.source;
  EXPECT_EQ(cached.threshold_bytes, measured.threshold_bytes);
  ASSERT_EQ(cached.points.size(), measured.points.size());
  for (std::size_t k = 0; k < cached.points.size(); ++k) {
    EXPECT_EQ(cached.points[k].bytes, measured.points[k].bytes);
    EXPECT_DOUBLE_EQ(cached.points[k].ordinary_seconds, measured.points[k].ordinary_seconds);
  }
  fs::remove_all(dir);
}

TEST(StreamingCalibration, ACacheFileCutShortOrOfAnotherDeviceIsMeasuredAgain) {
  const fs::path dir = fresh_cache_dir("corrupt");
  ScopedEnvironment cache("REFRACT_CACHE_DIR", dir.string());
  ScopedEnvironment threshold("REFRACT_STREAMING_THRESHOLD", std::nullopt);
  Engine engine;
  if (!engine.device().is_cpu) GTEST_SKIP() << "only CPU devices are calibrated";
  engine.streaming_calibration();
  ASSERT_EQ(files_in(dir), 1u);
  const fs::path file = fs::directory_iterator(dir)->path();
  const std::string text = read_text(file);
  for (const std::string& broken :
       {text.substr(0, text.size() - 4),  // no "end"
        std::string("refract streaming calibration 1\ndevice another device\nthreshold_bytes 0\n"
                    "end\n"),
        std::string("refract streaming calibration 1\ndevice ") + engine.device().describe() +
            "\nthreshold_bytes twelve\nend\n"}) {
    {
      std::ofstream out(file, std::ios::trunc);
      out << broken;
    }
    Engine again;
    EXPECT_EQ(again.streaming_calibration().source, "measured") << broken;
    EXPECT_NE(read_text(file).find("\nend\n"), std::string::npos) << "rewritten whole";
  }
  fs::remove_all(dir);
}

TEST(StreamingCalibration, TheEnvironmentOverridesTheMeasurement) {
  const fs::path dir = fresh_cache_dir("env");
  ScopedEnvironment cache("REFRACT_CACHE_DIR", dir.string());
  {
    ScopedEnvironment threshold("REFRACT_STREAMING_THRESHOLD", "never");
    Engine engine;
    EXPECT_EQ(engine.streaming_calibration().threshold_bytes, StreamingCalibration::never);
    EXPECT_EQ(engine.streaming_calibration().source, "REFRACT_STREAMING_THRESHOLD");
    EXPECT_FALSE(engine.streams(planar_config(engine), std::size_t{1} << 24,
                                TraceOptions::Streaming::automatic));
  }
  {
    ScopedEnvironment threshold("REFRACT_STREAMING_THRESHOLD", "4000000");
    Engine engine;
    const KernelConfig c = planar_config(engine);
    EXPECT_EQ(engine.streaming_calibration().threshold_bytes, 4000000u);
    if (engine.device().is_cpu) {
      // 49 bytes a ray: 81632 rays move 3999968 bytes, 81633 move 4000017.
      EXPECT_FALSE(engine.streams(c, 81632, TraceOptions::Streaming::automatic));
      EXPECT_TRUE(engine.streams(c, 81633, TraceOptions::Streaming::automatic));
      // The per-ray inputs count too: a dispersive launch also reads a 4-byte wavelength per ray
      // (53 bytes: 75471 rays move 3999963 bytes, 75472 move 4000016).
      KernelConfig dispersive = c;
      dispersive.indices = IndexSource::formula;
      EXPECT_FALSE(engine.streams(dispersive, 75471, TraceOptions::Streaming::automatic));
      EXPECT_TRUE(engine.streams(dispersive, 75472, TraceOptions::Streaming::automatic));
    }
  }
  for (const char* bad : {"twelve", "-5", "12 MB"}) {
    ScopedEnvironment threshold("REFRACT_STREAMING_THRESHOLD", bad);
    Engine engine;
    try {
      engine.streaming_calibration();
      ADD_FAILURE() << bad << " accepted";
    } catch (const ArgumentError& e) {
      EXPECT_NE(std::string(e.what()).find("REFRACT_STREAMING_THRESHOLD"), std::string::npos);
      EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(files_in(dir), 0u) << "an override measures nothing and writes nothing";
  fs::remove_all(dir);
}

TEST(StreamingCalibration, TheRulesBeforeTheThreshold) {
  const fs::path dir = fresh_cache_dir("rules");
  ScopedEnvironment cache("REFRACT_CACHE_DIR", dir.string());
  ScopedEnvironment threshold("REFRACT_STREAMING_THRESHOLD", std::nullopt);
  Engine engine;
  const KernelConfig planar = planar_config(engine);
  const std::size_t big = std::size_t{1} << 24;
  EXPECT_TRUE(engine.streams(planar, 16, TraceOptions::Streaming::always));
  EXPECT_FALSE(engine.streams(planar, big, TraceOptions::Streaming::never));
  // Below 1 MiB a launch keeps ordinary stores without asking for a calibration.
  EXPECT_FALSE(engine.streams(planar, 20000, TraceOptions::Streaming::automatic));
  EXPECT_EQ(files_in(dir), 0u) << "a small launch must not measure";
  fs::remove_all(dir);
}

}  // namespace
}  // namespace refract::test
