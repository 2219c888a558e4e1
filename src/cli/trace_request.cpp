// `refract trace`'s door (trace_pipeline.hpp, make_trace_request): the flags as given
// (TraceArgs, bound by CLI11 in src/cli/trace.cpp) become one TraceRequest of the library's
// types. Every check the flags alone decide is made here, once, its message naming the flag; the
// pipeline (trace_pipeline.cpp) checks only what depends on the files' contents and the scene.
//
// Conventions (refract/conventions.hpp): I points TOWARDS the surface; N is unit and points INTO
// medium 1 (--eta1, --material1); medium 2 (--eta2, --material2) is on the other side; eta =
// incident-side / transmitted-side index.
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "common.hpp"
#include "refract/engine.hpp"
#include "refract/error.hpp"
#include "refract/materials.hpp"
#include "refract/outputs.hpp"
#include "trace_pipeline.hpp"

namespace refract::cli::tracing {

namespace {

/// Throws UsageError naming `flag` unless eta is finite and positive.
void check_index(double eta, const std::string& flag) {
  if (!std::isfinite(eta) || !(eta > 0))
    throw UsageError(flag + " = " + format_number(eta) +
                     ": a refractive index must be finite and positive");
}

/// --outputs "a,b,c": each an output of refract::output_table, at most once.
std::vector<std::string> parse_outputs(const std::string& list) {
  const std::string known(output_names_list());
  std::vector<std::string> names;
  std::set<std::string> seen;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = list.find(',', start);
    std::string item = list.substr(start, comma == std::string::npos ? comma : comma - start);
    item.erase(0, item.find_first_not_of(" \t"));
    item.erase(item.find_last_not_of(" \t") + 1);
    if (item.empty())
      throw UsageError("--outputs '" + list + "': an empty entry; give a comma-separated list of " +
                       known);
    if (!parse_output(item)) {
      std::vector<std::string> all;
      for (const auto& row : output_table) all.emplace_back(row.name);
      throw UsageError("--outputs '" + list + "': unknown output '" + item +
                       "'; expected some of: " + known + did_you_mean(item, all));
    }
    if (!seen.insert(item).second)
      throw UsageError("--outputs '" + list + "': '" + item + "' is listed twice");
    names.push_back(item);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return names;
}

Medium parse_material(const std::string& flag, const std::string& text) {
  Medium m{flag, text};
  m.catalogue = materials::find_in_catalogue(text);
  if (m.catalogue) return m;
  const char* begin = text.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(begin, &end);
  if (text.empty() || end != begin + text.size()) {
    std::vector<std::string> names;
    for (const materials::Material& c : materials::catalogue()) names.push_back(c.name);
    throw UsageError(flag + " '" + text + "': neither a catalogue material (" +
                     materials::catalogue_names() + ") nor a refractive index" +
                     did_you_mean(text, names));
  }
  check_index(errno == ERANGE && std::fabs(v) > 1 ? std::numeric_limits<double>::infinity() : v,
              flag);
  m.index = v;
  return m;
}

/// Medium 1 (side 1) or medium 2 (side 2) from --material<side> or --eta<side>.
Medium medium_from_flags(const TraceArgs& args, int side) {
  const bool first = side == 1;
  const std::string material_flag = first ? "--material1" : "--material2";
  const std::string eta_flag = first ? "--eta1" : "--eta2";
  if (first ? args.has_material1 : args.has_material2)
    return parse_material(material_flag, first ? args.material1 : args.material2);
  if (!(first ? args.has_eta1 : args.has_eta2))
    throw UsageError(eta_flag + " is required: the index of medium " + std::to_string(side) +
                     (first ? ", the side N points into" : ", the other side") + " (or give " +
                     material_flag + " NAME|INDEX, or --scene FILE)");
  const double eta = first ? args.eta1 : args.eta2;
  check_index(eta, eta_flag);
  Medium m{eta_flag, format_number(eta)};
  m.index = eta;
  return m;
}

/// `text` with the whole word `word` (not part of a longer name) replaced by `by`.
std::string replace_word(std::string text, std::string_view word, const std::string& by) {
  auto part_of_name = [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == '-';
  };
  for (std::size_t at = text.find(word); at != std::string::npos; at = text.find(word, at)) {
    const std::size_t end = at + word.size();
    if ((at > 0 && part_of_name(text[at - 1])) || (end < text.size() && part_of_name(text[end]))) {
      at = end;
      continue;
    }
    text.replace(at, word.size(), by);
    at += by.size();
  }
  return text;
}

/// Indices given as numbers (--eta1, --eta2, --material1 1.5) go through the library's own check
/// here, before the rays are made or the device is opened, its message naming the flags (the
/// library's can name only eta1 and eta2). A catalogue material's index depends on the
/// wavelength and is checked where it is looked up.
void check_flag_indices(const std::pair<Medium, Medium>& media, Precision precision) {
  const Medium &m1 = media.first, &m2 = media.second;
  if (m1.catalogue && m2.catalogue) return;
  // One side from the catalogue: the other is checked alone (as both indices, ratio 1).
  const Medium& a = m1.catalogue ? m2 : m1;
  const Medium& b = m2.catalogue ? m1 : m2;
  try {
    check_indices(a.index, b.index, precision);
  } catch (const ArgumentError& e) {
    throw ArgumentError(replace_word(replace_word(e.what(), "eta1", a.flag), "eta2", b.flag));
  }
}

/// --layout: a compact layout encodes float32 directions, so it needs a float tier.
Layout checked_layout(const TraceArgs& args, Precision precision) {
  const Layout l = *parse_layout(args.layout);  // the validator has accepted the spelling
  if (info(l).compact && stores_double(precision))
    throw UsageError("--layout " + args.layout + " stores " +
                     (l == Layout::half ? "binary16 components" : "32-bit octahedral codes") +
                     " but --precision " + args.precision +
                     " stores float64: use a float tier (float-fast, float, float-correct or "
                     "mixed) or another layout");
  return l;
}

}  // namespace

TraceRequest make_trace_request(const TraceArgs& args) {
  if (!args.has_incident && !args.has_generate)
    throw UsageError("no rays: give --incident I.npy and --normal N.npy, or --generate N");
  if (!args.has_generate && !args.has_out)
    throw UsageError("--out DIR is required (it is optional only with --generate)");
  if (args.has_generate &&
      args.generate > std::vector<double>().max_size() / 3)  // 3n must not wrap
    throw UsageError("--generate " + std::to_string(args.generate) +
                     ": more rays than memory can hold");
  TraceRequest r;
  // The validators have accepted these spellings already.
  r.method = *parse_method(args.method);
  r.form = *parse_form(args.form);
  r.precision = *parse_precision_flag(args.precision);
  r.as_given = {args.precision, args.outputs, args.fresnel};
  if (args.has_incident) r.ray_files = TraceRequest::RayFiles{args.incident_file, args.normal_file};
  if (args.has_generate) r.generate = args.generate;
  r.seed = args.seed;
  if (args.has_outputs) r.outputs = parse_outputs(args.outputs);
  if (args.has_scene) {
    r.scene_file = args.scene_file;
  } else {
    Medium m1 = medium_from_flags(args, 1);  // medium 1 first: its flag is named first
    r.media.emplace(std::move(m1), medium_from_flags(args, 2));
    check_flag_indices(*r.media, r.precision);
  }
  if (args.has_fresnel) r.fresnel = *parse_fresnel(args.fresnel);
  if (args.has_layout) r.layout = checked_layout(args, r.precision);
  auto file = [](bool given, const std::string& path) {
    return given ? std::optional<std::string>(path) : std::nullopt;
  };
  r.wavelength_file = file(args.has_wavelength, args.wavelength_file);
  r.interface_file = file(args.has_interface, args.interface_file);
  r.stokes_file = file(args.has_stokes, args.stokes_file);
  r.path_length_file = file(args.has_path_length, args.path_length_file);
  r.out_dir = file(args.has_out, args.out_dir);
  r.json = args.json;
  r.quiet = args.quiet;
  r.scene_flags = args.scene_flags();
  if (r.json) {
    // The summary's strings must encode as JSON: checked now, not after the trace.
    require_utf8("--out", args.out_dir);
    require_utf8("--scene", args.scene_file);
  }
  return r;
}

}  // namespace refract::cli::tracing
