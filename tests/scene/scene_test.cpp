// Tests of the scene file format (docs/scenes.md) and the builder: the sample scenes in
// tests/data/scenes parse to what they say, and every kind of bad scene is rejected with a
// message naming the file, the JSON pointer and the field.
#include "refract/scene.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "refract/scene_json.hpp"

namespace {

namespace fs = std::filesystem;
namespace mat = refract::materials;
using refract::scene::Builder;
using refract::scene::Scene;
using refract::scene::SceneError;
using refract::scene::TirPolicy;
using testing::HasSubstr;

fs::path scene_path(const std::string& name) {
  const char* data = std::getenv("REFRACT_TEST_DATA");
  const fs::path dir =
      data ? fs::path(data) : fs::path(__FILE__).parent_path().parent_path() / "data";
  return dir / "scenes" / name;
}

Scene load(const std::string& name) {
  return refract::scene::parse_file(scene_path(name));
}

// Parses `text` and returns the SceneError it must raise.
SceneError error_of(const std::string& text) {
  try {
    (void)refract::scene::parse_text(text, "inline.json");
  } catch (const SceneError& e) {
    return e;
  }
  ADD_FAILURE() << "no SceneError for: " << text;
  return SceneError("", "", "");
}

SceneError file_error(const std::string& name) {
  try {
    (void)load(name);
  } catch (const SceneError& e) {
    return e;
  }
  ADD_FAILURE() << "no SceneError for " << name;
  return SceneError("", "", "");
}

// ---- Sample scenes ----

TEST(SceneFile, GlassSphereParses) {
  const Scene s = load("glass_sphere.json");
  ASSERT_EQ(s.interfaces.size(), 1u);
  EXPECT_EQ(s.interfaces[0].name, "sphere");
  EXPECT_EQ(s.interfaces[0].outside, "air");
  EXPECT_EQ(s.interfaces[0].inside, "N-BK7");
  EXPECT_EQ(s.sides, Scene::Sides::both);
  EXPECT_FALSE(s.wavelength_nm);
  EXPECT_THAT(s.outputs, testing::ElementsAre("transmitted", "status"));
  EXPECT_EQ(s.tir, TirPolicy::zero);  // the default
  EXPECT_FALSE(s.fresnel);
  EXPECT_FALSE(s.dispersion);
  EXPECT_THAT(s.source, HasSubstr("glass_sphere.json"));
  // Catalogue materials the interfaces use are in the map under their names.
  ASSERT_EQ(s.materials.size(), 2u);
  EXPECT_TRUE(mat::same_formula(s.material("N-BK7").formula, mat::from_catalogue("N-BK7").formula));
  EXPECT_TRUE(s.wants("status"));
  EXPECT_FALSE(s.wants("reflected"));
  EXPECT_THROW((void)s.material("water"), refract::Error);
}

TEST(SceneFile, EveryMaterialFormParses) {
  const Scene s = load("all_material_forms.json");
  EXPECT_EQ(s.material("crown").formula.kind, 0);
  EXPECT_EQ(s.material("crown").index(500), 1.52);
  // A catalogue alias keeps the catalogue's formula and range under the new name.
  const auto& window = s.material("window");
  EXPECT_EQ(window.name, "window");
  EXPECT_TRUE(mat::same_formula(window.formula, mat::from_catalogue("N-BK7").formula));
  EXPECT_EQ(window.min_nm, 300);
  EXPECT_THAT(window.source, HasSubstr("N-BK7"));
  // Cauchy [A, B, C] at 500 nm: 1.6 + 0.012*4 + 0.0001*16 = 1.6496.
  EXPECT_NEAR(s.material("flint").index(500), 1.6496, 1e-15);
  EXPECT_EQ(s.material("flint").max_nm, 1000);
  EXPECT_EQ(s.material("silica").formula.terms, 3);
  EXPECT_EQ(s.material("silica").source, "Malitson 1965");
  EXPECT_EQ(s.material("helium").formula.kind, 3);
  EXPECT_TRUE(s.materials.count("diamond"));  // catalogue entry used by interface c
  ASSERT_TRUE(s.wavelength_nm);
  EXPECT_EQ(s.wavelength_nm->first, 450);
  EXPECT_EQ(s.wavelength_nm->second, 650);
  EXPECT_EQ(s.outputs.size(), 8u);
  EXPECT_EQ(s.fresnel, refract::scene::FresnelModel::exact);
  EXPECT_EQ(s.dispersion, refract::scene::DispersionModel::formula);
}

TEST(SceneFile, EverySampleSceneParses) {
  for (const auto& entry : fs::directory_iterator(scene_path(""))) {
    const std::string name = entry.path().filename().string();
    if (entry.path().extension() != ".json" || name.rfind("bad_", 0) == 0) continue;
    EXPECT_NO_THROW((void)load(name)) << name;
  }
}

TEST(SceneFile, ParsesADocumentWithoutAFile) {
  const nlohmann::json doc = {
      {"interfaces", {{{"name", "w"}, {"outside", "vacuum"}, {"inside", "diamond"}}}},
      {"rays", {{"sides", "leaving"}, {"wavelength_nm", {500, 500}}}},
      {"outputs", {"eta"}}};
  const Scene s = refract::scene::parse(doc, "in memory");
  EXPECT_EQ(s.sides, Scene::Sides::leaving);
  EXPECT_EQ(s.source, "in memory");
}

// ---- Bad scene files: each names the file, the pointer and the field ----

struct BadFile {
  const char* file;
  const char* pointer;
  const char* field;
  std::vector<const char*> words;
};

class SceneBad : public testing::TestWithParam<BadFile> {};

TEST_P(SceneBad, IsRejectedWithFilePointerAndField) {
  const BadFile& c = GetParam();
  const SceneError e = file_error(c.file);
  const std::string what = e.what();
  EXPECT_THAT(what, HasSubstr(c.file));
  EXPECT_EQ(e.pointer(), c.pointer) << what;
  EXPECT_EQ(e.field(), c.field) << what;
  if (*c.pointer) {
    EXPECT_THAT(what, HasSubstr(std::string(c.pointer) + ":"));
  }
  for (const char* w : c.words) EXPECT_THAT(what, HasSubstr(w));
  // It is an ArgumentError: the command line maps it to exit status 2.
  EXPECT_NE(dynamic_cast<const refract::ArgumentError*>(&e), nullptr);
}

INSTANTIATE_TEST_SUITE_P(
    SceneBadFiles, SceneBad,
    testing::Values(
        BadFile{"bad_unknown_material.json",
                "/interfaces/1/inside",
                "inside",
                {"unknown material 'N-BK8'", "interface 'back'", "N-BK7"}},
        BadFile{"bad_negative_index.json",
                "/materials/glass",
                "glass",
                {"index -1.5", "finite and positive"}},
        BadFile{"bad_nonfinite_index.json", "/materials/glass", "glass", {"1e999", "finite"}},
        BadFile{"bad_missing_field.json",
                "/interfaces/0/inside",
                "inside",
                {"missing required field 'inside'"}},
        BadFile{"bad_wrong_type.json",
                "/rays/wavelength_nm",
                "wavelength_nm",
                {"expected an array", "the string \"visible\""}},
        BadFile{"bad_unknown_key.json",
                "/rays/wavelenght_nm",
                "wavelenght_nm",
                {"unknown key 'wavelenght_nm'", "sides, wavelength_nm"}},
        BadFile{"bad_unknown_output.json",
                "/outputs/1",
                "1",
                {"unknown output 'reflection'", "reflected"}},
        BadFile{"bad_wavelength_outside_validity.json",
                "/rays/wavelength_nm",
                "wavelength_nm",
                {"material 'water'", "182-1129 nm", "400-1200 nm", "interface 'pond'"}},
        BadFile{"bad_invalid_json.json", "", "", {"invalid JSON at line 5, column 11", "'}'"}},
        BadFile{"bad_duplicate_key.json", "/tir", "tir", {"key 'tir' appears twice"}},
        BadFile{"bad_schlick_polarised.json", "/fresnel", "fresnel", {"reflectance_s", "exact"}},
        BadFile{"bad_coating_layer_outside_table.json",
                "/interfaces/0/coating/0/material",
                "material",
                {"material 'silver'", "300 nm is outside", "354.2-821.1 nm",
                 "(layer 0 of the coating of interface 'splitter')"}}),
    [](const testing::TestParamInfo<BadFile>& info) {
      std::string n = fs::path(info.param.file).stem().string();
      for (char& ch : n)
        if (ch == '-') ch = '_';
      return n;
    });

TEST(SceneBadFile, EveryBadSampleIsCovered) {
  // A bad_*.json added to tests/data/scenes without a case above would go untested.
  std::set<std::string> listed = {
      "bad_unknown_material.json",  "bad_negative_index.json",
      "bad_nonfinite_index.json",   "bad_missing_field.json",
      "bad_wrong_type.json",        "bad_unknown_key.json",
      "bad_unknown_output.json",    "bad_wavelength_outside_validity.json",
      "bad_invalid_json.json",      "bad_duplicate_key.json",
      "bad_schlick_polarised.json", "bad_coating_layer_outside_table.json"};
  for (const auto& entry : fs::directory_iterator(scene_path(""))) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("bad_", 0) == 0) {
      EXPECT_TRUE(listed.count(name)) << name;
    }
  }
}

TEST(SceneBadFile, MissingFileIsNamed) {
  try {
    (void)refract::scene::parse_file("/nonexistent/scene.json");
    FAIL() << "no throw";
  } catch (const SceneError& e) {
    EXPECT_THAT(e.what(), HasSubstr("/nonexistent/scene.json"));
    EXPECT_THAT(e.what(), HasSubstr("no such file"));
  }
}

TEST(SceneBadFile, TooLargeIsRefusedBeforeItIsRead) {
  // A sparse file of 2 GiB: refused from its size (reading it would take seconds and 2 GiB).
  const std::filesystem::path big = std::filesystem::temp_directory_path() /
                                    ("refract-huge-scene-" + std::to_string(::getpid()) + ".json");
  { std::ofstream(big).put('{'); }
  std::filesystem::resize_file(big, std::uintmax_t{2} << 30);
  try {
    (void)refract::scene::parse_file(big);
    ADD_FAILURE() << "no throw";
  } catch (const SceneError& e) {
    EXPECT_THAT(e.what(), HasSubstr(big.string()));
    EXPECT_THAT(e.what(), HasSubstr("2147483648 bytes; a scene holds at most 16777216 bytes"));
  }
  std::filesystem::remove(big);
  // The same cap for a document given as text (Python's Scene(dict), the C++ parse_text).
  const std::string text(refract::scene::max_scene_bytes + 1, ' ');
  try {
    (void)refract::scene::parse_text(text, "text.json");
    ADD_FAILURE() << "no throw";
  } catch (const SceneError& e) {
    EXPECT_THAT(e.what(), HasSubstr("16777217 bytes; a scene holds at most 16777216 bytes"));
  }
}

// ---- Further checks, inline ----

const char* kGood = R"({"interfaces": [{"name": "w", "outside": "air", "inside": "N-BK7"}],
                        "outputs": ["transmitted"]})";

TEST(SceneCheck, MoreBadDocuments) {
  struct Case {
    std::string text, pointer, words;
  };
  const std::string iface = R"("interfaces": [{"name": "w", "outside": "air", "inside": "N-BK7"}])";
  for (
      const Case& c : std::vector<Case>{
          {R"([1, 2])", "", "must hold a JSON object"},
          {R"({"outputs": ["transmitted"]})", "/interfaces", "missing required field 'interfaces'"},
          {R"({"interfaces": [], "outputs": ["transmitted"]})", "/interfaces", "at least one"},
          {"{" + iface + "}", "/outputs", "missing required field 'outputs'"},
          {"{" + iface + R"(, "outputs": []})", "/outputs", "at least one output"},
          {"{" + iface + R"(, "outputs": ["eta", "eta"]})", "/outputs/1", "listed twice"},
          {"{" + iface + R"(, "outputs": [3]})", "/outputs/0", "expected a string"},
          {"{" + iface + R"(, "outputs": ["eta"], "tir": "clip"})", "/tir", "unknown tir 'clip'"},
          {"{" + iface + R"(, "outputs": ["eta"], "colour": 1})", "/colour",
           "unknown key 'colour'"},
          {"{" + iface + R"(, "outputs": ["eta"], "rays": {"sides": "in"}})", "/rays/sides",
           "entering, leaving, both"},
          {"{" + iface + R"(, "outputs": ["eta"], "rays": {"wavelength_nm": [700, 400]}})",
           "/rays/wavelength_nm", "lo <= hi"},
          {"{" + iface + R"(, "outputs": ["eta"], "rays": {"wavelength_nm": [0, 400]}})",
           "/rays/wavelength_nm", "positive"},
          {"{" + iface + R"(, "outputs": ["eta"], "rays": {"wavelength_nm": [400]}})",
           "/rays/wavelength_nm", "expected 2 numbers"},
          {R"({"interfaces": [{"name": "w", "outside": "air", "inside": "N-BK7"},
                                {"name": "w", "outside": "air", "inside": "water"}],
                "outputs": ["eta"]})",
           "/interfaces/1/name", "used twice"},
          {R"({"interfaces": [{"name": "w", "outside": 1.5, "inside": "N-BK7"}], "outputs": ["eta"]})",
           "/interfaces/0/outside", "expected a string"},
          {R"({"materials": {"water": 1.33}, )" + iface + R"(, "outputs": ["eta"]})",
           "/materials/water", "catalogue material"},
          {R"({"materials": {"g": "BK7"}, )" + iface + R"(, "outputs": ["eta"]})", "/materials/g",
           "unknown catalogue material 'BK7'"},
          {R"({"materials": {"g": [1.5]}, )" + iface + R"(, "outputs": ["eta"]})", "/materials/g",
           "got an array"},
          {R"({"materials": {"g": 0}, )" + iface + R"(, "outputs": ["eta"]})", "/materials/g",
           "finite and positive"},
          {R"({"materials": {"g": {"cauchy": [1.5]}}, )" + iface + R"(, "outputs": ["eta"]})",
           "/materials/g/cauchy", "expected 2 to 3 numbers"},
          {R"({"materials": {"g": {"cauchy": [1.5, 0.01], "sellmeier": {"B": [1], "C": [0]}}}, )" +
               iface + R"(, "outputs": ["eta"]})",
           "/materials/g", "exactly one"},
          {R"({"materials": {"g": {"sellmeier": {"B": [1, 1], "C": [0]}}}, )" + iface +
               R"(, "outputs": ["eta"]})",
           "/materials/g/sellmeier/C", "pair up"},
          {R"({"materials": {"g": {"sellmeier": {"B": [1]}}}, )" + iface +
               R"(, "outputs": ["eta"]})",
           "/materials/g/sellmeier/C", "missing required field 'C'"},
          {R"({"materials": {"g": {"sellmeier": {"B": [1], "C": [-1]}}}, )" + iface +
               R"(, "outputs": ["eta"]})",
           "/materials/g", "'g'"},
          {R"({"materials": {"g": {"cauchy": [1.5, 0.01], "range_nm": [900, 300]}}, )" + iface +
               R"(, "outputs": ["eta"]})",
           "/materials/g/range_nm", "lo < hi"},
          {R"({"materials": {"ir": {"cauchy": [2.4, 0.01], "range_nm": [2000, 5000]}},
                "interfaces": [{"name": "w", "outside": "air", "inside": "ir"}], "outputs": ["eta"]})",
           "/rays/wavelength_nm", "587.56"},
          {R"({"materials": {"s": {"sellmeier": {"B": [1], "C": [0.25]}}},
                "interfaces": [{"name": "w", "outside": "air", "inside": "s"}],
                "rays": {"wavelength_nm": [400, 700]}, "outputs": ["eta"]})",
           "/rays/wavelength_nm", "finite and positive"},
      }) {
    const SceneError e = error_of(c.text);
    EXPECT_EQ(e.pointer(), c.pointer) << e.what();
    EXPECT_THAT(e.what(), HasSubstr(c.words)) << c.text;
    EXPECT_THAT(e.what(), HasSubstr("inline.json")) << c.text;
  }
  EXPECT_NO_THROW((void)refract::scene::parse_text(kGood, "inline.json"));
}

TEST(SceneCheck, DuplicateKeyDeepInsideIsPlaced) {
  const SceneError e =
      error_of(R"({"interfaces": [{"name": "a", "outside": "air", "inside": "water"},
      {"name": "b", "outside": "air", "outside": "N-BK7", "inside": "water"}], "outputs": ["eta"]})");
  EXPECT_EQ(e.pointer(), "/interfaces/1/outside");
}

TEST(SceneCheck, NonFiniteNumberInAnArrayIsPlaced) {
  const SceneError e =
      error_of(R"({"interfaces": [{"name": "a", "outside": "air", "inside": "water"}],
      "rays": {"wavelength_nm": [400, 1e400]}, "outputs": ["eta"]})");
  EXPECT_EQ(e.pointer(), "/rays/wavelength_nm/1");
  EXPECT_THAT(e.what(), HasSubstr("finite"));
}

TEST(SceneCheck, PointerTokensAreEscaped) {
  const SceneError e =
      error_of(R"({"materials": {"a/b~c": -1}, )"
               R"("interfaces": [{"name": "w", "outside": "air", "inside": "a/b~c"}],
                                    "outputs": ["eta"]})");
  EXPECT_EQ(e.pointer(), "/materials/a~1b~0c");
  EXPECT_EQ(e.field(), "a/b~c");
}

// ---- Builder ----

TEST(SceneBuilder, BuildsWhatTheFileSays) {
  const Scene file = load("dispersive_flip.json");
  const Scene built = Builder("dispersive flip in code")
                          .material("oil", mat::cauchy("x", 1.49, 0.01, 0, 380, 780, "t"))
                          .interface("cell", "oil", "N-BK7")
                          .sides(Scene::Sides::entering)
                          .wavelength_nm(400, 700)
                          .output("transmitted")
                          .build();
  ASSERT_EQ(built.interfaces.size(), file.interfaces.size());
  EXPECT_EQ(built.interfaces[0].outside, file.interfaces[0].outside);
  EXPECT_EQ(built.sides, file.sides);
  EXPECT_EQ(built.wavelength_nm, file.wavelength_nm);
  EXPECT_EQ(built.outputs, file.outputs);
  EXPECT_EQ(built.material("oil").name, "oil");
  EXPECT_TRUE(mat::same_formula(built.material("oil").formula, file.material("oil").formula));
  EXPECT_EQ(built.materials.size(), file.materials.size());
  EXPECT_EQ(built.source, "dispersive flip in code");
}

TEST(SceneBuilder, ReportsErrorsWithTheFilesPointers) {
  auto expect_error = [](const Builder& b, const std::string& pointer, const std::string& words) {
    try {
      (void)b.build();
      ADD_FAILURE() << "no throw for " << pointer;
    } catch (const SceneError& e) {
      EXPECT_EQ(e.pointer(), pointer) << e.what();
      EXPECT_THAT(e.what(), HasSubstr(words));
      EXPECT_THAT(e.what(), HasSubstr("my builder"));
    }
  };
  Builder base("my builder");
  base.interface("front", "air", "N-BK7");
  expect_error(Builder(base).interface("back", "N-BK7", "glas").output("eta"),
               "/interfaces/1/inside", "unknown material 'glas'");
  expect_error(Builder(base).output("transmitted").output("refracted"), "/outputs/1",
               "unknown output 'refracted'");
  expect_error(Builder(base), "/outputs", "at least one output");
  expect_error(Builder(base).output("eta").material("g", -2.0), "/materials/g",
               "finite and positive");
  expect_error(Builder(base).output("eta").material("g", std::numeric_limits<double>::infinity()),
               "/materials/g", "finite and positive");
  expect_error(Builder(base).output("eta").material("air", 1.0), "/materials/air", "catalogue");
  expect_error(Builder(base).output("eta").wavelength_nm(100, 700), "/rays/wavelength_nm",
               "material 'air'");
  expect_error(Builder(base).output("reflectance_p").fresnel(refract::scene::FresnelModel::schlick),
               "/fresnel", "exact");
  expect_error(Builder("my builder").output("eta"), "/interfaces", "at least one interface");
}

TEST(SceneSpelling, RoundTrips) {
  using namespace refract::scene;
  for (auto s : {Scene::Sides::entering, Scene::Sides::leaving, Scene::Sides::both})
    EXPECT_EQ(parse_sides(to_string(s)), s);
  for (auto t : {TirPolicy::flag, TirPolicy::zero, TirPolicy::reflect})
    EXPECT_EQ(refract::parse_tir_policy(to_string(t)), t);
  EXPECT_EQ(refract::parse_fresnel("schlick"), FresnelModel::schlick);
  EXPECT_EQ(refract::parse_dispersion("table"), DispersionModel::table);
  EXPECT_FALSE(parse_sides("Both"));
}

}  // namespace

// A small file must not buy unbounded work (docs/robustness.md, "Bounded work"); the caps are
// checked before any material is tabulated.
TEST(SceneLimits, InterfacesAndMaterialsBeyondTheCapsAreRefused) {
  using refract::scene::max_interfaces;
  using refract::scene::max_materials;
  auto interfaces = [](std::size_t count) {
    std::string list;
    for (std::size_t i = 0; i < count; ++i)
      list += std::string(i ? "," : "") + R"({"name": "f)" + std::to_string(i) +
              R"(", "outside": "vacuum", "inside": "N-BK7"})";
    return R"({"interfaces": [)" + list + R"(], "outputs": ["transmitted"]})";
  };
  EXPECT_NO_THROW((void)refract::scene::parse_text(interfaces(max_interfaces), "inline.json"));
  SceneError e = error_of(interfaces(max_interfaces + 1));
  EXPECT_EQ(e.pointer(), "/interfaces");
  EXPECT_NE(std::string(e.what()).find("1025 interfaces: a scene holds at most 1024"),
            std::string::npos)
      << e.what();

  std::string materials;
  for (std::size_t i = 0; i <= max_materials; ++i)
    materials += std::string(i ? "," : "") + "\"m" + std::to_string(i) + "\": 1.5";
  e = error_of(R"({"materials": {)" + materials +
               R"(}, "interfaces": [{"name": "f", "outside": "vacuum", "inside": "m0"}],
                   "outputs": ["transmitted"]})");
  EXPECT_EQ(e.pointer(), "/materials");
  EXPECT_NE(std::string(e.what()).find("257 materials: a scene defines at most 256"),
            std::string::npos)
      << e.what();
}
