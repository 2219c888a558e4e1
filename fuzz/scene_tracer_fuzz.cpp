// Fuzz target: the scene tracer's path past the parser: scene -> effect analysis -> the index
// table the kernel reads (refract::scene::index_table, what SceneTracer uploads), all without
// OpenCL.
//
// The contract checked, beyond "no crash, no sanitizer report" and bounded time (libFuzzer's
// -timeout): a scene that parses is analysed without an exception; its table is built or refused
// with ArgumentError naming a material (an index that is not finite and positive somewhere in
// the rays' range); a table that is built has the layout kernels/indices.cl reads (4 header
// values, then per interface its two media), finite positive indices, at most kMaxTableSamples
// samples per medium, and so at most 4 + 2 x max_interfaces x kMaxTableSamples values.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "refract/effects.hpp"
#include "refract/index_table.hpp"
#include "refract/scene.hpp"

namespace {

namespace scene = refract::scene;
using refract::IndexSource;

[[noreturn]] void violated(const char* what) {
  std::fprintf(stderr, "scene tracer fuzz: contract violated: %s\n", what);
  std::abort();
}
#define REFRACT_FUZZ_CHECK(cond) \
  if (!(cond)) violated(#cond)

bool index_ok(double n) {
  return std::isfinite(n) && n > 0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  scene::Scene s;
  try {
    s = scene::parse_text(text, "fuzz.json");
  } catch (const scene::SceneError&) {
    return 0;  // the parser's own contract is fuzz_scene's
  }
  REFRACT_FUZZ_CHECK(s.interfaces.size() <= scene::max_interfaces);
  const refract::effects::Explained x = refract::effects::analyse(s);
  const refract::effects::Effects& fx = x.effects;
  scene::IndexTable t;
  try {
    t = scene::index_table(s, fx.dispersion, fx.per_ray_interfaces);
  } catch (const refract::ArgumentError& e) {
    REFRACT_FUZZ_CHECK(std::string_view(e.what()).find("material '") != std::string_view::npos);
    return 0;
  }
  const std::size_t media = 2 * s.interfaces.size();
  switch (t.source) {
    case IndexSource::arguments:
      REFRACT_FUZZ_CHECK(t.values.empty());
      REFRACT_FUZZ_CHECK(index_ok(t.eta1) && index_ok(t.eta2));
      break;
    case IndexSource::interfaces:
      REFRACT_FUZZ_CHECK(t.values.size() == 4 + media);
      for (std::size_t k = 4; k < t.values.size(); ++k) REFRACT_FUZZ_CHECK(index_ok(t.values[k]));
      break;
    case IndexSource::formula:
      REFRACT_FUZZ_CHECK(t.values.size() > 4 && (t.values.size() - 4) % media == 0);
      break;
    case IndexSource::table: {
      REFRACT_FUZZ_CHECK(t.values.size() >= 4);
      const double samples = t.values[3];
      REFRACT_FUZZ_CHECK(samples >= 2 && samples <= scene::kMaxTableSamples);
      REFRACT_FUZZ_CHECK(t.values.size() == 4 + media * std::size_t(samples));
      REFRACT_FUZZ_CHECK(t.values.size() <=
                         4 + 2 * scene::max_interfaces * scene::kMaxTableSamples);
      REFRACT_FUZZ_CHECK(t.values[0] <= t.values[1]);
      for (std::size_t k = 4; k < t.values.size(); ++k) REFRACT_FUZZ_CHECK(index_ok(t.values[k]));
      REFRACT_FUZZ_CHECK(std::isfinite(t.max_error) && t.max_error >= 0);
      break;
    }
  }
  return 0;
}
