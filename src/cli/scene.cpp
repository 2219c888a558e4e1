// `refract scene explain FILE`: the effects a scene needs simulated (refract/effects.hpp), each
// with its reason. Reads nothing but the scene file and writes only to stdout.
#include "scene.hpp"

#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "common.hpp"
#include "refract/effects.hpp"
#include "refract/materials.hpp"
#include "refract/scene.hpp"

namespace refract::cli {

namespace {

struct ExplainOptions {
  std::string file;
  bool json = false;
};

// Each effect's value, in the order of Explained::reasons: on/off as a JSON boolean, a model's or
// policy's name as a string (effects::value_of).
std::vector<std::pair<std::string, nlohmann::ordered_json>> values(const effects::Explained& x) {
  std::vector<std::pair<std::string, nlohmann::ordered_json>> v;
  for (const auto& [name, why] : x.reasons) {
    const std::string value = effects::value_of(x.effects, name);
    v.emplace_back(name, value == "on"    ? nlohmann::ordered_json(true)
                         : value == "off" ? nlohmann::ordered_json(false)
                                          : nlohmann::ordered_json(value));
  }
  return v;
}

std::string text(const nlohmann::ordered_json& v) {
  if (v.is_boolean()) return v.get<bool>() ? "on" : "off";
  return v.get<std::string>();
}

int run_explain(const ExplainOptions& options) {
  // A bad file throws scene::SceneError, an ArgumentError: run_guarded prints it, exit 2.
  // The file name goes into the JSON: one that is not UTF-8 is the command line's fault (exit 2),
  // found before the file is read.
  if (options.json) require_utf8("scene explain", options.file);
  const scene::Scene s = scene::parse_file(options.file);
  const effects::Explained x = effects::analyse(s);
  const auto vals = values(x);

  if (options.json) {
    // ordered_json keeps the effects in the order of the analysis, as the text output does.
    nlohmann::ordered_json effects_json = nlohmann::ordered_json::object();
    nlohmann::ordered_json reasons = nlohmann::ordered_json::object();
    for (const auto& [name, value] : vals) effects_json[name] = value;
    for (const auto& [name, why] : x.reasons) reasons[name] = why;
    effects_json["needs_reflected_direction"] = x.effects.needs_reflected_direction();
    std::cout << nlohmann::ordered_json{{"scene", s.source},
                                        {"effects", effects_json},
                                        {"reasons", reasons}}
                     .dump(2)
              << '\n';
    return exit_success;
  }

  std::cout << "scene: " << s.source << '\n';
  for (const auto& f : s.interfaces)
    std::cout << "  interface '" << f.name << "': outside " << f.outside << ", inside " << f.inside
              << '\n';
  std::cout << "  rays: "
            << (s.sides == scene::Scene::Sides::both       ? "from both sides"
                : s.sides == scene::Scene::Sides::entering ? "entering only (outside -> inside)"
                                                           : "leaving only (inside -> outside)")
            << "; ";
  if (s.wavelength_nm)
    std::cout << "wavelengths " << s.wavelength_nm->first << "-" << s.wavelength_nm->second
              << " nm\n";
  else
    std::cout << "no wavelength (materials at " << materials::d_line_nm << " nm)\n";
  std::cout << "effects:\n";
  for (std::size_t i = 0; i < vals.size(); ++i) {
    char head[64];
    std::snprintf(head, sizeof head, "  %-20s %-8s ", vals[i].first.c_str(),
                  text(vals[i].second).c_str());
    std::cout << head << x.reason(vals[i].first) << '\n';
  }
  if (x.effects.needs_reflected_direction() && !x.effects.outputs.reflected)
    std::cout << "  (the reflected direction is computed for totally reflected rays: tir: "
                 "reflect)\n";
  return exit_success;
}

}  // namespace

void add_scene_command(CLI::App& app) {
  CLI::App* scene = app.add_subcommand(
      "scene", "Scene files (docs/scenes.md): materials, interfaces, rays and outputs.");
  scene->require_subcommand(1);

  auto options = std::make_shared<ExplainOptions>();
  CLI::App* explain = scene->add_subcommand(
      "explain",
      "Print the effects the kernels must simulate for FILE (TIR handling, Fresnel, dispersion, "
      "per-ray interfaces and the outputs), each with the reason it is on or off. A bad scene "
      "file exits 2, naming the file, the JSON pointer and the field.");
  explain->add_option("FILE", options->file, "The scene file (JSON)")->required();
  explain->add_flag("--json", options->json, "Print one JSON object instead of text");
  explain->callback([options] { run_subcommand([&] { return run_explain(*options); }); });
}

}  // namespace refract::cli
