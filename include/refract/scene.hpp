// refract: a scene description: the materials, the interfaces between them, which rays arrive and
// what is to be computed. Read from a JSON file (docs/scenes.md) or built in code (Builder);
// both paths run the same checks.
//
// Conventions (include/refract/conventions.hpp): an interface's normal N points INTO its
// `outside` medium (medium 1, index eta1); `inside` is medium 2 (eta2). A ray "entering" has
// I·N < 0 and goes outside -> inside with eta = eta1/eta2; a ray "leaving" has I·N > 0 and goes
// inside -> outside with eta = eta2/eta1. Wavelengths are vacuum wavelengths in nm.
#pragma once

#include <array>
#include <cstddef>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "refract/conventions.hpp"
#include "refract/error.hpp"
#include "refract/export.hpp"
#include "refract/materials.hpp"

namespace refract::scene {

/// The project-wide enums (refract/conventions.hpp), under the names scenes use. A scene's
/// fresnel is exact or schlick, its dispersion formula or table (none is implied by leaving it
/// out).
using refract::Dispersion;
using refract::FresnelModel;
using refract::TirPolicy;
using DispersionModel = refract::Dispersion;

/// The most interfaces a scene may hold, and the most materials it may define (its own; the
/// catalogue's are always there). Beyond them parsing fails (SceneError): the tracer's index
/// table grows with interfaces x 2 x samples (docs/scenes.md, "Limits").
inline constexpr std::size_t max_interfaces = 1024;
inline constexpr std::size_t max_materials = 256;
/// The largest scene document, file or text (16 MiB): a scene file's size is checked before a
/// byte of it is read, so a huge or mistaken file is refused at once, naming this cap.
inline constexpr std::size_t max_scene_bytes = std::size_t{16} << 20;
/// The most layers one interface's coating may hold, and the thickest layer (nm). Each ray
/// multiplies one matrix per layer, so the cost grows as rays x layers; and a layer's phase
/// 2 pi d n cos(theta)/lambda, which float resolves to ~1e-3 rad only below ~1e4 rad, makes a
/// layer beyond 1 mm no thin film (coherence is lost long before). Beyond them parsing fails.
inline constexpr std::size_t max_coating_layers = 256;
inline constexpr double max_layer_thickness_nm = 1e6;

/// One layer of a thin-film coating: a material of the scene or the catalogue (a dielectric,
/// lossless or with absorption, or a conductor: index n + i kappa) and its thickness in nm.
struct Layer {
  std::string material;
  double thickness_nm = 0;
  bool operator==(const Layer&) const = default;
};

/// One interface. N points into `outside`; `inside` is on the other side. `coating`: thin-film
/// layers on it, listed from the outside to the inside (none: a bare interface; a conductor
/// inside is the coating's substrate); the refracted direction is that of the bare interface
/// (parallel layers), the reflectance and the transmittance those of the coated one.
struct Interface {
  std::string name, outside, inside;
  std::vector<Layer> coating = {};
};

struct REFRACT_SCENE_API Scene {
  /// Every material the interfaces use (catalogue entries under their catalogue names) and every
  /// material the scene defines, by name.
  std::map<std::string, materials::Material> materials;
  std::vector<Interface> interfaces;
  /// Which side rays arrive from: entering = outside -> inside only (I·N < 0), leaving = inside
  /// -> outside only (I·N > 0), both = either.
  enum class Sides { entering, leaving, both } sides = Sides::both;
  /// Rays carry a vacuum wavelength in [first, second] nm; none: every material is evaluated at
  /// materials::d_line_nm.
  std::optional<std::pair<double, double>> wavelength_nm;
  /// The requested outputs, as listed (names of refract::output_table, each at most once).
  std::vector<std::string> outputs;
  /// nullopt: not given (exact wherever a reflectance is asked for).
  std::optional<FresnelModel> fresnel;
  TirPolicy tir = TirPolicy::zero;
  /// nullopt: not given (formula wherever the index varies).
  std::optional<DispersionModel> dispersion;
  /// The file it came from, or the name the builder was given: every error message starts with it.
  std::string source;

  /// The material of that name; throws refract::Error if the scene has none.
  const materials::Material& material(std::string_view name) const;
  /// Whether `output` is listed in outputs.
  bool wants(std::string_view output) const;
};

/// A scene that cannot be used. what() = "<source>: <pointer>: <what is wrong>", the pointer an
/// RFC 6901 JSON pointer to the offending field (e.g. /interfaces/1/inside); for an error in the
/// document as a whole the pointer is empty and what() = "<source>: <what is wrong>".
class REFRACT_SCENE_API SceneError : public ArgumentError {
 public:
  SceneError(std::string source, std::string pointer, const std::string& message);
  const std::string& source() const { return source_; }
  /// "" for the document itself.
  const std::string& pointer() const { return pointer_; }
  /// The last token of the pointer (the field's name, or an array index), unescaped.
  std::string field() const;

 private:
  std::string source_, pointer_;
};

/// Reads and checks a scene file. Throws SceneError (an unreadable file, invalid JSON with line
/// and column, or any error parse() reports).
REFRACT_SCENE_API Scene parse_file(const std::filesystem::path& path);
/// Parses JSON text; source_name starts every error message. Invalid JSON and duplicate keys
/// are reported with line/column or pointer.
REFRACT_SCENE_API Scene parse_text(std::string_view text, std::string source_name);
/// (A document already parsed with nlohmann-json: refract::scene::parse in the build tree's
/// src/scene/include/refract/scene_json.hpp, so that the installed API needs no JSON library.)

/// Builds a scene in code with the same checks as a file (build() throws SceneError, with the
/// pointer a file of the same content would have).
class REFRACT_SCENE_API Builder {
 public:
  explicit Builder(std::string source_name = "scene built in code");
  /// A constant index (finite, > 0) under a name that is not a catalogue name.
  Builder& material(std::string name, double n);
  /// Any material under a name that is not a catalogue name (m.name is replaced by it).
  Builder& material(std::string name, materials::Material m);
  /// outside and inside name a material defined above or a catalogue material.
  Builder& interface(std::string name, std::string outside, std::string inside);
  /// An interface with a thin-film coating (layers from the outside to the inside).
  Builder& interface(std::string name, std::string outside, std::string inside,
                     std::vector<Layer> coating);
  Builder& sides(Scene::Sides s);
  Builder& wavelength_nm(double lo, double hi);
  Builder& output(std::string name);
  Builder& fresnel(FresnelModel f);
  Builder& tir(TirPolicy t);
  Builder& dispersion(DispersionModel d);
  Scene build() const;

 private:
  Scene draft_;
  std::optional<SceneError> pending_;  // the first error, thrown by build()
};

REFRACT_SCENE_API std::string_view to_string(Scene::Sides s);
REFRACT_SCENE_API std::optional<Scene::Sides> parse_sides(std::string_view s);

}  // namespace refract::scene
