// Scene files: parsing with nlohmann-json and the checks shared with Builder. The file format is
// docs/scenes.md; every error names the source, a JSON pointer and the field.
#include "refract/scene.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <initializer_list>
#include <iterator>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>

#include "refract/outputs.hpp"
#include "refract/scene_json.hpp"

namespace refract::scene {

namespace {

// A scene names a Fresnel model or a dispersion model only to choose one: "none" is what
// leaving the field out means.
std::optional<FresnelModel> scene_fresnel(std::string_view s) {
  auto f = parse_fresnel(s);
  return f == FresnelModel::none ? std::nullopt : f;
}
std::optional<Dispersion> scene_dispersion(std::string_view s) {
  auto d = parse_dispersion(s);
  return d == Dispersion::none ? std::nullopt : d;
}

using json = nlohmann::json;
namespace mat = refract::materials;

constexpr double inf = std::numeric_limits<double>::infinity();

std::string number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.10g", v);
  return text;
}

// RFC 6901: '~' and '/' inside a token are written ~0 and ~1.
std::string escape_token(std::string_view token) {
  std::string s;
  for (char c : token) {
    if (c == '~')
      s += "~0";
    else if (c == '/')
      s += "~1";
    else
      s += c;
  }
  return s;
}

std::string child(const std::string& pointer, std::string_view key) {
  return pointer + "/" + escape_token(key);
}
std::string child(const std::string& pointer, std::size_t index) {
  return pointer + "/" + std::to_string(index);
}

std::string join(const auto& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + std::string(n);
  return s;
}

std::string describe(const json& v) {
  switch (v.type()) {
    case json::value_t::null:
      return "null";
    case json::value_t::boolean:
      return v.get<bool>() ? "true" : "false";
    case json::value_t::string:
      return "the string " + v.dump();
    case json::value_t::array:
      return "an array";
    case json::value_t::object:
      return "an object";
    default:
      return v.is_number() ? "the number " + v.dump() : "a " + std::string(v.type_name());
  }
}

// ---- Reading the document: shapes and types ----

class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void fail(const std::string& pointer, const std::string& message) const {
    throw SceneError(source_, pointer, message);
  }

  void only_keys(const json& object, const std::string& pointer,
                 std::initializer_list<std::string_view> allowed) const {
    for (const auto& [key, value] : object.items()) {
      if (std::find(allowed.begin(), allowed.end(), key) == allowed.end())
        fail(child(pointer, key), "unknown key '" + key + "'; expected one of: " + join(allowed));
    }
  }

  const json* optional(const json& object, std::string_view key) const {
    const auto it = object.find(key);
    return it == object.end() ? nullptr : &*it;
  }

  const json& required(const json& object, const std::string& pointer, std::string_view key,
                       std::string_view what) const {
    const json* v = optional(object, key);
    if (!v)
      fail(child(pointer, key),
           "missing required field '" + std::string(key) + "' (" + std::string(what) + ")");
    return *v;
  }

  const json& object(const json& v, const std::string& pointer, std::string_view what) const {
    if (!v.is_object()) wrong_type(v, pointer, "an object (" + std::string(what) + ")");
    return v;
  }
  const json& array(const json& v, const std::string& pointer, std::string_view what) const {
    if (!v.is_array()) wrong_type(v, pointer, "an array (" + std::string(what) + ")");
    return v;
  }
  std::string string(const json& v, const std::string& pointer, std::string_view what) const {
    if (!v.is_string()) wrong_type(v, pointer, "a string (" + std::string(what) + ")");
    return v.get<std::string>();
  }
  double number(const json& v, const std::string& pointer, std::string_view what) const {
    if (!v.is_number()) wrong_type(v, pointer, "a number (" + std::string(what) + ")");
    return v.get<double>();
  }
  std::vector<double> numbers(const json& v, const std::string& pointer, std::string_view what,
                              std::size_t min_count, std::size_t max_count) const {
    array(v, pointer, what);
    if (v.size() < min_count || v.size() > max_count)
      fail(pointer, "expected " +
                        (min_count == max_count
                             ? std::to_string(min_count)
                             : std::to_string(min_count) + " to " + std::to_string(max_count)) +
                        " numbers (" + std::string(what) + "), got " + std::to_string(v.size()));
    std::vector<double> out;
    for (std::size_t i = 0; i < v.size(); ++i) out.push_back(number(v[i], child(pointer, i), what));
    return out;
  }

  template <class T, class Parse>
  T choice(const json& v, const std::string& pointer, std::string_view what, Parse parse,
           std::string_view choices) const {
    const std::string s = string(v, pointer, what);
    const auto value = parse(s);
    if (!value)
      fail(pointer, "unknown " + std::string(what) + " '" + s +
                        "'; expected one of: " + std::string(choices));
    return *value;
  }

 private:
  [[noreturn]] void wrong_type(const json& v, const std::string& pointer,
                               const std::string& expected) const {
    fail(pointer, "expected " + expected + ", got " + describe(v));
  }

  std::string source_;
};

mat::Material parse_material(const Reader& r, const std::string& name, const json& v,
                             const std::string& pointer);

// {"nm": [...], "n": [...], "k": [...]} (a table) or {"n": N, "k": K} (one constant n + ik).
mat::Material parse_conductor(const Reader& r, const std::string& name, const json& v,
                              const std::string& pointer, std::string source) {
  const json& c = r.object(v, pointer, "a conductor's n and k");
  r.only_keys(c, pointer, {"nm", "n", "k"});
  const json& n = r.required(c, pointer, "n", "the real part of the index");
  const json& k = r.required(c, pointer, "k", "the extinction coefficient");
  std::vector<double> nm, nv, kv;
  if (const json* w = r.optional(c, "nm")) {
    nm = r.numbers(*w, child(pointer, "nm"), "vacuum wavelengths in nm", 2, 4096);
    nv = r.numbers(n, child(pointer, "n"), "n at each wavelength", nm.size(), nm.size());
    kv = r.numbers(k, child(pointer, "k"), "k at each wavelength", nm.size(), nm.size());
  } else {
    nm = {mat::d_line_nm};
    nv = {r.number(n, child(pointer, "n"), "the real part of the index")};
    kv = {r.number(k, child(pointer, "k"), "the extinction coefficient")};
  }
  return mat::conductor(name, nm, nv, kv, std::move(source));
}

mat::Absorption parse_absorption(const Reader& r, const json& v, const std::string& pointer) {
  r.object(v, pointer, "per_mm or kappa");
  r.only_keys(v, pointer, {"per_mm", "kappa"});
  if (v.size() != 1) r.fail(pointer, "give exactly one of per_mm (1/mm) and kappa");
  mat::Absorption a;
  const bool per_mm = v.contains("per_mm");
  const std::string p = child(pointer, per_mm ? "per_mm" : "kappa");
  const double x =
      r.number(v[per_mm ? "per_mm" : "kappa"], p,
               per_mm ? "absorption coefficient in 1/mm" : "imaginary part of the index");
  if (!std::isfinite(x) || !(x >= 0))
    r.fail(p, number(x) + ": an absorption must be finite and >= 0");
  (per_mm ? a.per_mm : a.kappa) = x;
  return a;
}

mat::Material parse_material(const Reader& r, const std::string& name, const json& v,
                             const std::string& pointer) {
  if (v.is_number()) {
    const double n = v.get<double>();
    if (!std::isfinite(n) || !(n > 0))
      r.fail(pointer, "index " + number(n) + ": a refractive index must be finite and positive");
    return mat::constant(name, n, "constant index given in the scene");
  }
  if (v.is_string()) {
    const std::string ref = v.get<std::string>();
    const mat::Material* m = mat::find_in_catalogue(ref);
    if (!m)
      r.fail(pointer, "unknown catalogue material '" + ref +
                          "'; the catalogue has: " + mat::catalogue_names());
    mat::Material copy = *m;
    copy.name = name;
    copy.source = "catalogue '" + ref + "': " + m->source;
    return copy;
  }
  if (!v.is_object())
    r.fail(pointer,
           "expected a number (a constant index), a catalogue name or an object with one of "
           "cauchy, sellmeier, gas; got " +
               describe(v));

  r.only_keys(
      v, pointer,
      {"cauchy", "sellmeier", "gas", "index", "conductor", "range_nm", "source", "absorption"});
  const char* models[] = {"cauchy", "sellmeier", "gas", "index", "conductor"};
  int given = 0;
  for (const char* m : models) given += v.contains(m) ? 1 : 0;
  if (given != 1)
    r.fail(pointer,
           "give exactly one of the formulas cauchy, sellmeier, gas, an index (a number or a "
           "catalogue name) or a conductor (got " +
               std::to_string(given) + ")");
  if (v.contains("conductor") && v.contains("absorption"))
    r.fail(child(pointer, "absorption"),
           "a conductor has no transmitted ray to absorb; absorption is for dielectrics");
  if ((v.contains("conductor") || v.contains("index")) && v.contains("range_nm"))
    r.fail(child(pointer, "range_nm"),
           "range_nm is for formulas; a conductor's range is its table's, an index's its own");
  if (const json* a = r.optional(v, "absorption")) {
    // The same material without it, then its absorption.
    json plain = v;
    plain.erase("absorption");
    const json& inner = v.contains("index") ? v["index"] : plain;
    mat::Material m =
        parse_material(r, name, inner, v.contains("index") ? child(pointer, "index") : pointer);
    m.absorption = parse_absorption(r, *a, child(pointer, "absorption"));
    if (const json* s = r.optional(v, "source"))
      m.source = r.string(*s, child(pointer, "source"), "a citation");
    return m;
  }
  if (const json* i = r.optional(v, "index")) {
    mat::Material m = parse_material(r, name, *i, child(pointer, "index"));
    if (m.is_conductor())
      r.fail(child(pointer, "index"),
             "'index' takes a dielectric; give a conductor as "
             "{\"conductor\": ...} or by its catalogue name");
    if (const json* s = r.optional(v, "source"))
      m.source = r.string(*s, child(pointer, "source"), "a citation");
    return m;
  }

  double lo = 0, hi = inf;
  if (const json* range = r.optional(v, "range_nm")) {
    const std::string p = child(pointer, "range_nm");
    const std::vector<double> b = r.numbers(*range, p, "validity range [lo, hi] in nm", 2, 2);
    if (!std::isfinite(b[0]) || !std::isfinite(b[1]) || !(b[0] > 0) || !(b[0] < b[1]))
      r.fail(p, "validity range [" + number(b[0]) + ", " + number(b[1]) +
                    "] nm must be finite positive wavelengths with lo < hi");
    lo = b[0], hi = b[1];
  }
  std::string source = "formula given in the scene";
  if (const json* s = r.optional(v, "source"))
    source = r.string(*s, child(pointer, "source"), "a citation");

  try {
    if (const json* c = r.optional(v, "conductor"))
      return parse_conductor(r, name, *c, child(pointer, "conductor"),
                             r.optional(v, "source") ? source : "n, k given in the scene");
    if (const json* c = r.optional(v, "cauchy")) {
      const std::string p = child(pointer, "cauchy");
      const std::vector<double> k = r.numbers(*c, p, "Cauchy [A, B] or [A, B, C], um", 2, 3);
      return mat::cauchy(name, k[0], k[1], k.size() > 2 ? k[2] : 0.0, lo, hi, source);
    }
    const bool is_gas = v.contains("gas");
    const char* model = is_gas ? "gas" : "sellmeier";
    const std::string p = child(pointer, model);
    const json& terms = r.object(v[model], p, "with arrays B and C");
    r.only_keys(terms, p, {"B", "C"});
    const std::vector<double> B = r.numbers(r.required(terms, p, "B", "coefficients B_i"),
                                            child(p, "B"), "coefficients B_i", 1, mat::max_terms);
    const std::vector<double> C = r.numbers(r.required(terms, p, "C", "coefficients C_i"),
                                            child(p, "C"), "coefficients C_i", 1, mat::max_terms);
    if (B.size() != C.size())
      r.fail(child(p, "C"), "has " + std::to_string(C.size()) + " entries but B has " +
                                std::to_string(B.size()) + "; they pair up");
    return is_gas ? mat::gas(name, B, C, lo, hi, source)
                  : mat::sellmeier(name, B, C, lo, hi, source);
  } catch (const SceneError&) {
    throw;
  } catch (const ArgumentError& e) {
    r.fail(pointer, e.what());
  }
}

Scene read_document(const json& doc, const Reader& r) {
  Scene s;
  if (!doc.is_object()) r.fail("", "a scene file must hold a JSON object, got " + describe(doc));
  r.only_keys(doc, "",
              {"description", "materials", "interfaces", "rays", "outputs", "fresnel", "tir",
               "dispersion"});
  if (const json* d = r.optional(doc, "description")) r.string(*d, "/description", "free text");

  if (const json* m = r.optional(doc, "materials")) {
    r.object(*m, "/materials", "material name -> definition");
    if (m->size() > max_materials)
      r.fail("/materials", std::to_string(m->size()) + " materials: a scene defines at most " +
                               std::to_string(max_materials));
    for (const auto& [name, value] : m->items()) {
      const std::string p = child("/materials", name);
      if (name.empty()) r.fail(p, "a material needs a non-empty name");
      if (mat::find_in_catalogue(name))
        r.fail(p, "'" + name +
                      "' is a catalogue material and always available; give a material "
                      "defined here another name");
      s.materials.emplace(name, parse_material(r, name, value, p));
    }
  }

  const json& list = r.array(r.required(doc, "", "interfaces", "the list of interfaces"),
                             "/interfaces", "the list of interfaces");
  // Bounded work: the tracer's index table holds every interface's two media (up to 4096
  // samples each under dispersion "table"), so the count is capped before anything is built.
  if (list.size() > max_interfaces)
    r.fail("/interfaces", std::to_string(list.size()) + " interfaces: a scene holds at most " +
                              std::to_string(max_interfaces));
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string p = child("/interfaces", i);
    const json& in = r.object(list[i], p, "an interface with name, outside and inside");
    r.only_keys(in, p, {"name", "outside", "inside", "coating"});
    Interface f;
    f.name = r.string(r.required(in, p, "name", "the interface's name"), child(p, "name"),
                      "the interface's name");
    f.outside = r.string(r.required(in, p, "outside", "the material N points into"),
                         child(p, "outside"), "a material name");
    f.inside = r.string(r.required(in, p, "inside", "the material behind the surface"),
                        child(p, "inside"), "a material name");
    if (const json* c = r.optional(in, "coating")) {
      const std::string cp = child(p, "coating");
      r.array(*c, cp, "layers from the outside to the inside");
      if (c->size() > max_coating_layers)
        r.fail(cp, std::to_string(c->size()) + " coating layers: a coating holds at most " +
                       std::to_string(max_coating_layers));
      for (std::size_t j = 0; j < c->size(); ++j) {
        const std::string lp = child(cp, j);
        const json& layer = r.object((*c)[j], lp, "a layer with material and thickness_nm");
        r.only_keys(layer, lp, {"material", "thickness_nm"});
        Layer l;
        l.material = r.string(r.required(layer, lp, "material", "the layer's material"),
                              child(lp, "material"), "a material name");
        l.thickness_nm =
            r.number(r.required(layer, lp, "thickness_nm", "the layer's thickness in nm"),
                     child(lp, "thickness_nm"), "a thickness in nm");
        f.coating.push_back(std::move(l));
      }
    }
    s.interfaces.push_back(std::move(f));
  }

  if (const json* rays = r.optional(doc, "rays")) {
    r.object(*rays, "/rays", "sides and wavelength_nm");
    r.only_keys(*rays, "/rays", {"sides", "wavelength_nm"});
    if (const json* v = r.optional(*rays, "sides"))
      s.sides = r.choice<Scene::Sides>(*v, "/rays/sides", "sides", parse_sides,
                                       "entering, leaving, both");
    if (const json* v = r.optional(*rays, "wavelength_nm")) {
      const std::vector<double> w =
          r.numbers(*v, "/rays/wavelength_nm", "the range [lo, hi] in nm", 2, 2);
      s.wavelength_nm = std::pair{w[0], w[1]};
    }
  }

  const json& outputs =
      r.array(r.required(doc, "", "outputs", "what to compute"), "/outputs", "output names");
  for (std::size_t i = 0; i < outputs.size(); ++i)
    s.outputs.push_back(r.string(outputs[i], child("/outputs", i), "an output name"));

  if (const json* v = r.optional(doc, "fresnel"))
    s.fresnel = r.choice<FresnelModel>(*v, "/fresnel", "fresnel", scene_fresnel, "exact, schlick");
  if (const json* v = r.optional(doc, "tir"))
    s.tir = r.choice<TirPolicy>(*v, "/tir", "tir", parse_tir_policy, "flag, zero, reflect");
  if (const json* v = r.optional(doc, "dispersion"))
    s.dispersion = r.choice<DispersionModel>(*v, "/dispersion", "dispersion", scene_dispersion,
                                             "formula, table");
  return s;
}

// ---- Checks shared by files and Builder: the pointers are those a file would have ----

std::array<std::pair<const char*, const std::string*>, 2> sides_of(const Interface& f) {
  return {{{"outside", &f.outside}, {"inside", &f.inside}}};
}

Scene finish(Scene s) {
  const Reader r(s.source);
  if (s.interfaces.empty()) r.fail("/interfaces", "a scene needs at least one interface");

  std::set<std::string> names;
  for (std::size_t i = 0; i < s.interfaces.size(); ++i) {
    const Interface& f = s.interfaces[i];
    const std::string p = child("/interfaces", i);
    if (f.name.empty()) r.fail(child(p, "name"), "an interface needs a non-empty name");
    if (!names.insert(f.name).second)
      r.fail(child(p, "name"), "interface name '" + f.name + "' is used twice");
  }

  // Resolve material names: the scene's own first, then the catalogue.
  std::map<std::string, mat::Material> used;
  for (std::size_t i = 0; i < s.interfaces.size(); ++i) {
    const Interface& f = s.interfaces[i];
    for (const auto& [field, ref] : sides_of(f)) {
      if (s.materials.count(*ref)) continue;
      if (const mat::Material* m = mat::find_in_catalogue(*ref)) {
        used.emplace(*ref, *m);
        continue;
      }
      std::vector<std::string> defined;
      for (const auto& [name, m] : s.materials) defined.push_back(name);
      r.fail(child(child("/interfaces", i), field),
             "unknown material '" + *ref + "' (interface '" + f.name + "', field '" + field +
                 "'); the scene defines: " + (defined.empty() ? "none" : join(defined)) +
                 "; the catalogue has: " + mat::catalogue_names());
    }
  }
  // Coating layers: scene or catalogue materials (dielectrics, absorbing ones, metals) of finite
  // thickness >= 0.
  for (std::size_t i = 0; i < s.interfaces.size(); ++i) {
    const Interface& f = s.interfaces[i];
    for (std::size_t j = 0; j < f.coating.size(); ++j) {
      const std::string lp = child(child(child("/interfaces", i), "coating"), j);
      const Layer& l = f.coating[j];
      if (!std::isfinite(l.thickness_nm) || !(l.thickness_nm >= 0) ||
          l.thickness_nm > max_layer_thickness_nm)
        r.fail(child(lp, "thickness_nm"),
               "thickness " + number(l.thickness_nm) + " nm must be finite, >= 0 and at most " +
                   number(max_layer_thickness_nm) + " nm (1 mm: beyond it no thin film)");
      const mat::Material* m = nullptr;
      if (auto it = s.materials.find(l.material); it != s.materials.end())
        m = &it->second;
      else if (auto u = used.find(l.material); u != used.end())
        m = &u->second;
      else if ((m = mat::find_in_catalogue(l.material)))
        used.emplace(l.material, *m);
      if (!m)
        r.fail(child(lp, "material"), "unknown material '" + l.material +
                                          "' (coating of interface '" + f.name +
                                          "'); the catalogue has: " + mat::catalogue_names());
    }
  }
  s.materials.merge(used);
  // Light arrives at a metal from the dielectric N points into: a conductor is an inside (a
  // coated one the coating's substrate).
  for (std::size_t i = 0; i < s.interfaces.size(); ++i) {
    const Interface& f = s.interfaces[i];
    if (s.materials.at(f.outside).is_conductor())
      r.fail(child(child("/interfaces", i), "outside"),
             "material '" + f.outside + "' is a conductor (interface '" + f.name +
                 "'): a conductor must be an interface's inside, with N pointing into the "
                 "dielectric the light arrives from");
  }

  if (s.outputs.empty())
    r.fail("/outputs", "list at least one output; one of: " + std::string(output_names_list()));
  for (std::size_t i = 0; i < s.outputs.size(); ++i) {
    const std::string& o = s.outputs[i];
    if (!parse_output(o))
      r.fail(child("/outputs", i),
             "unknown output '" + o + "'; expected one of: " + std::string(output_names_list()));
    for (std::size_t j = 0; j < i; ++j)
      if (s.outputs[j] == o)
        r.fail(child("/outputs", i),
               "output '" + o + "' is listed twice (also at /outputs/" + std::to_string(j) + ")");
  }
  if (s.fresnel == FresnelModel::none)
    r.fail("/fresnel", "'none' is no Fresnel model; expected one of: exact, schlick");
  if (s.dispersion == Dispersion::none)
    r.fail("/dispersion", "'none' is no dispersion model; expected one of: formula, table");
  if (s.fresnel == FresnelModel::schlick &&
      (s.wants("reflectance_s") || s.wants("reflectance_p") || s.wants("transmittance_s") ||
       s.wants("transmittance_p")))
    r.fail("/fresnel",
           "schlick gives only the unpolarised reflectance; reflectance_s and reflectance_p "
           "need fresnel 'exact'");

  const std::string wp = "/rays/wavelength_nm";
  if (s.wavelength_nm) {
    const auto [lo, hi] = *s.wavelength_nm;
    if (!std::isfinite(lo) || !std::isfinite(hi) || !(lo > 0) || !(lo <= hi))
      r.fail(wp, "wavelength range [" + number(lo) + ", " + number(hi) +
                     "] nm must be finite, positive and have lo <= hi");
  }
  for (std::size_t i = 0; i < s.interfaces.size(); ++i) {
    const Interface& f = s.interfaces[i];
    for (std::size_t j = 0; j < f.coating.size(); ++j) {
      const mat::Material& m = s.materials.at(f.coating[j].material);
      const double lo = s.wavelength_nm ? s.wavelength_nm->first : mat::d_line_nm;
      const double hi = s.wavelength_nm ? s.wavelength_nm->second : mat::d_line_nm;
      const std::string where =
          " (layer " + std::to_string(j) + " of the coating of interface '" + f.name + "')";
      const std::string lp = child(child(child(child("/interfaces", i), "coating"), j), "material");
      try {
        (void)mat::index_bounds(m, lo, hi);
      } catch (const ArgumentError& e) {
        r.fail(lp, e.what() + where);
      }
      // An absorbing layer's extinction grows with the wavelength (alpha lambda / (4 pi)).
      if (const double kappa = m.absorption.kappa_at(hi); !std::isfinite(kappa))
        r.fail(lp, "material '" + m.name + "': its extinction kappa is " + number(kappa) + " at " +
                       number(hi) + " nm; a layer's index n + i kappa must be finite" + where);
    }
    for (const auto& [field, ref] : sides_of(f)) {
      const mat::Material& m = s.materials.at(*ref);
      const std::string use = "material '" + m.name + "' (" + field + " of interface '" + f.name +
                              "', valid " + m.range_text() + ")";
      if (!s.wavelength_nm) {
        if (!m.valid_at(mat::d_line_nm))
          r.fail(wp, "missing: the rays carry no wavelength, so " + use +
                         " would be evaluated at " + number(mat::d_line_nm) +
                         " nm, outside its range; give rays.wavelength_nm");
        try {
          (void)m.index(mat::d_line_nm);
        } catch (const ArgumentError& e) {
          r.fail(child(child("/interfaces", i), field), e.what());
        }
        continue;
      }
      const auto [lo, hi] = *s.wavelength_nm;
      if (!m.valid_at(lo) || !m.valid_at(hi))
        r.fail(wp, "wavelengths " + number(lo) + "-" + number(hi) + " nm leave the validity of " +
                       use + "; source: " + m.source);
      try {
        (void)mat::index_bounds(m, lo, hi);
      } catch (const ArgumentError& e) {
        r.fail(wp, std::string("over the rays' wavelengths: ") + e.what());
      }
    }
  }
  return s;
}

// ---- JSON text: duplicate keys and the place of a lexer error ----

// Follows the parser through nlohmann-json's callback: knows the pointer of the value being read
// (for errors the lexer reports without one) and rejects duplicate keys, which nlohmann-json
// would otherwise resolve silently by keeping the last.
class Tracker {
 public:
  explicit Tracker(std::string source) : source_(std::move(source)) {}

  bool operator()(int, json::parse_event_t event, json& parsed) {
    using E = json::parse_event_t;
    switch (event) {
      case E::object_start:
      case E::array_start: {
        // Every level keeps its JSON pointer: memory grows with depth^2 beyond any real scene.
        if (frames_.size() >= 256)
          throw SceneError(source_, current(), "nested more than 256 levels deep");
        const std::string p = current();
        if (!frames_.empty() && !frames_.back().object) ++frames_.back().count;
        frames_.push_back({event == E::object_start, p, {}, {}, 0});
        break;
      }
      case E::object_end:
      case E::array_end:
        frames_.pop_back();
        break;
      case E::key: {
        Frame& f = frames_.back();
        std::string key = parsed.get<std::string>();
        if (!f.keys.insert(key).second)
          throw SceneError(source_, child(f.pointer, key),
                           "key '" + key + "' appears twice in the same object");
        f.key = std::move(key);
        break;
      }
      case E::value:
        if (!frames_.empty() && !frames_.back().object) ++frames_.back().count;
        break;
    }
    return true;
  }

  /// The pointer of the value being read now (best effort after a syntax error).
  std::string current() const {
    if (frames_.empty()) return "";
    const Frame& f = frames_.back();
    if (f.object) return f.key.empty() ? f.pointer : child(f.pointer, f.key);
    return child(f.pointer, f.count);
  }

 private:
  struct Frame {
    bool object;
    std::string pointer;
    std::set<std::string> keys;
    std::string key;
    std::size_t count;
  };
  std::string source_;
  std::vector<Frame> frames_;
};

// nlohmann-json reports the offset of the last byte it read; lines and columns count from 1.
std::pair<std::size_t, std::size_t> line_column(std::string_view text, std::size_t byte) {
  const std::size_t end = std::min(byte == 0 ? 0 : byte - 1, text.size());
  std::size_t line = 1, column = 1;
  for (std::size_t i = 0; i < end; ++i) {
    if (text[i] == '\n')
      ++line, column = 1;
    else
      ++column;
  }
  return {line, column};
}

// "[json.exception.parse_error.101] parse error at line 3, column 7: syntax error ..." -> the
// part after the position.
std::string reason(const char* what) {
  const std::string_view w = what;
  const auto at = w.find("column ");
  const auto colon = at == std::string_view::npos ? at : w.find(": ", at);
  return std::string(colon == std::string_view::npos ? w : w.substr(colon + 2));
}

}  // namespace

// ---- Public API ----

SceneError::SceneError(std::string source, std::string pointer, const std::string& message)
    // The source (a path), keys in the pointer and names in the message are the user's bytes:
    // escaped here, kept as given in source() and pointer().
    : ArgumentError(printable(source) + ": " + (pointer.empty() ? "" : printable(pointer) + ": ") +
                    printable(message, true)),
      source_(std::move(source)),
      pointer_(std::move(pointer)) {}

std::string SceneError::field() const {
  const auto slash = pointer_.rfind('/');
  std::string token = slash == std::string::npos ? pointer_ : pointer_.substr(slash + 1);
  std::string out;
  for (std::size_t i = 0; i < token.size(); ++i) {
    if (token[i] == '~' && i + 1 < token.size()) {
      out += token[i + 1] == '1' ? '/' : '~';
      ++i;
    } else {
      out += token[i];
    }
  }
  return out;
}

const materials::Material& Scene::material(std::string_view name) const {
  const auto it = materials.find(std::string(name));
  if (it == materials.end())
    throw Error(source + ": the scene has no material '" + std::string(name) + "'");
  return it->second;
}

bool Scene::wants(std::string_view output) const {
  return std::find(outputs.begin(), outputs.end(), output) != outputs.end();
}

Scene parse(const nlohmann::json& document, std::string source_name) {
  const Reader r(source_name);
  Scene s = read_document(document, r);
  s.source = std::move(source_name);
  return finish(std::move(s));
}

namespace {
std::string too_large(std::uintmax_t bytes) {
  return "the scene is " + std::to_string(bytes) + " bytes; a scene holds at most " +
         std::to_string(max_scene_bytes) + " bytes (16 MiB)";
}
}  // namespace

Scene parse_text(std::string_view text, std::string source_name) {
  if (text.size() > max_scene_bytes) throw SceneError(source_name, "", too_large(text.size()));
  Tracker tracker(source_name);
  json doc;
  try {
    doc = json::parse(text.begin(), text.end(), std::ref(tracker));
  } catch (const json::parse_error& e) {
    const auto [line, column] = line_column(text, e.byte);
    const std::string where = tracker.current();
    throw SceneError(source_name, "",
                     "invalid JSON at line " + std::to_string(line) + ", column " +
                         std::to_string(column) + (where.empty() ? "" : " (in " + where + ")") +
                         ": " + reason(e.what()));
  } catch (const json::out_of_range& e) {
    // The lexer's "number overflow" (e.g. 1e999) carries no position; the tracker knows where.
    throw SceneError(source_name, tracker.current(),
                     std::string("number out of double's range (an index or wavelength must be "
                                 "finite): ") +
                         reason(e.what()));
  }
  return parse(doc, std::move(source_name));
}

Scene parse_file(const std::filesystem::path& path) {
  const std::string source = path.string();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw SceneError(source, "",
                     std::filesystem::exists(path, ec)
                         ? "not a regular file"
                         : "cannot read the scene file: no such file");
  // The size before the contents: a 2 GB file is refused without reading it.
  const std::uintmax_t bytes = std::filesystem::file_size(path, ec);
  if (!ec && bytes > max_scene_bytes) throw SceneError(source, "", too_large(bytes));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw SceneError(source, "", std::string("cannot open: ") + std::strerror(errno));
  // At most one byte past the cap, should the file have grown since.
  std::string text(max_scene_bytes + 1, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  if (in.bad()) throw SceneError(source, "", "read error");
  text.resize(static_cast<std::size_t>(in.gcount()));
  return parse_text(text, source);
}

// ---- Builder ----

Builder::Builder(std::string source_name) {
  draft_.source = std::move(source_name);
}

Builder& Builder::material(std::string name, double n) {
  if (!std::isfinite(n) || !(n > 0)) {
    if (!pending_)
      pending_.emplace(draft_.source, child("/materials", name),
                       "index " + number(n) + ": a refractive index must be finite and positive");
    return *this;
  }
  return material(name, mat::constant(name, n, "constant index given in code"));
}

Builder& Builder::material(std::string name, materials::Material m) {
  const std::string p = child("/materials", name);
  if (pending_) return *this;
  if (name.empty())
    pending_.emplace(draft_.source, p, "a material needs a non-empty name");
  else if (mat::find_in_catalogue(name))
    pending_.emplace(draft_.source, p,
                     "'" + name +
                         "' is a catalogue material and always available; give a "
                         "material defined here another name");
  else if (draft_.materials.count(name))
    pending_.emplace(draft_.source, p, "material '" + name + "' is defined twice");
  else {
    m.name = name;
    draft_.materials.emplace(std::move(name), std::move(m));
  }
  return *this;
}

Builder& Builder::interface(std::string name, std::string outside, std::string inside) {
  draft_.interfaces.push_back({std::move(name), std::move(outside), std::move(inside), {}});
  return *this;
}

Builder& Builder::interface(std::string name, std::string outside, std::string inside,
                            std::vector<Layer> coating) {
  draft_.interfaces.push_back(
      {std::move(name), std::move(outside), std::move(inside), std::move(coating)});
  return *this;
}

Builder& Builder::sides(Scene::Sides s) {
  draft_.sides = s;
  return *this;
}

Builder& Builder::wavelength_nm(double lo, double hi) {
  draft_.wavelength_nm = std::pair{lo, hi};
  return *this;
}

Builder& Builder::output(std::string name) {
  draft_.outputs.push_back(std::move(name));
  return *this;
}

Builder& Builder::fresnel(FresnelModel f) {
  draft_.fresnel = f;
  return *this;
}

Builder& Builder::tir(TirPolicy t) {
  draft_.tir = t;
  return *this;
}

Builder& Builder::dispersion(DispersionModel d) {
  draft_.dispersion = d;
  return *this;
}

Scene Builder::build() const {
  if (pending_) throw *pending_;
  return finish(draft_);
}

// ---- Spellings ----

std::string_view to_string(Scene::Sides s) {
  switch (s) {
    case Scene::Sides::entering:
      return "entering";
    case Scene::Sides::leaving:
      return "leaving";
    case Scene::Sides::both:
      return "both";
  }
  return "?";
}

std::optional<Scene::Sides> parse_sides(std::string_view s) {
  for (auto v : {Scene::Sides::entering, Scene::Sides::leaving, Scene::Sides::both})
    if (to_string(v) == s) return v;
  return std::nullopt;
}

}  // namespace refract::scene
