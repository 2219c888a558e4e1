// `refract trace`, the one pipeline (trace_pipeline.hpp) after the door (trace_request.cpp,
// which has checked every flag): its phases are read_inputs (the rays and per-ray arrays),
// the scene (built_scene, file_scene), fit_to_scene (the inputs against it and its effects), the
// trace through a SceneTracer of a DeviceBatch, the checks of its results, and
// write_and_commit (the one output writer and the one summary). The plain --eta1/--eta2 trace is
// a one-interface scene like any other (constant materials, outputs transmitted, reflected and
// status, rays from both sides).
//
// The rays are read in any layout the library traces (src/cli/inputs.hpp) and kept as packed xyz
// in the precision's storage type for every check; the kernel gets them in the layout chosen
// (the files' own, or --layout) as one HostBatch, and its direction outputs are decoded back to
// packed (n,3) arrays, the files' one shape.
//
// Nothing is written unless everything succeeded: the flags, the scene, the rays and every
// per-ray array are checked before DIR is touched; then DIR is locked and the outputs and
// summary.json are written into a fresh temporary directory beside it, made visible in one
// rename (io::OutputTransaction, refract/output_transaction.hpp) before the summary goes to
// stdout.
#include "trace_pipeline.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <span>
#include <sstream>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "common.hpp"
#include "generate.hpp"
#include "inputs.hpp"
#include "refract/device_json.hpp"
#include "refract/effects.hpp"
#include "refract/engine.hpp"
#include "refract/layout.hpp"
#include "refract/materials.hpp"
#include "refract/npy.hpp"
#include "refract/output_transaction.hpp"
#include "refract/outputs.hpp"
#include "refract/scene.hpp"
#include "refract/scene_json.hpp"
#include "refract/scene_tracer.hpp"
#include "refract/vec3.hpp"

namespace refract::cli::tracing {

namespace {

namespace fs = std::filesystem;
using Sides = scene::Scene::Sides;

// ---- Numbers in messages ----

std::string sci(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", v);
  return text;
}

/// %g: six significant digits, for values read from files ("0.45", not "0.44999998807907104").
std::string general(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// ---- The flags that make the scene ----

/// A file scene's constant indices go to a float tier's kernel as float: one that does not
/// survive the conversion (1e-320, 1e39) is named by file and key here, before the device is
/// opened (the library's message can name only eta1/eta2).
void check_float_indices(const TraceRequest& request, const scene::Scene& s) {
  if (needs_fp64(request.precision)) return;
  for (const auto& [name, m] : s.materials) {
    if (!m.is_constant()) continue;
    const double n = m.index(materials::d_line_nm);
    const float f = static_cast<float>(n);
    if (!std::isfinite(f) || !(f > 0))
      throw UsageError("--scene " + printable(*request.scene_file) + ": /materials/" + name +
                       ": index " + format_number(n) + " is outside float's range, which " +
                       "--precision " + request.as_given.precision +
                       " passes the indices in; --precision mixed and double take doubles");
  }
}

/// The outputs of a plain trace: those the table marks default (T, R and the status).
std::vector<std::string> default_outputs() {
  std::vector<std::string> names;
  for (const auto& row : output_table)
    if (row.default_on) names.emplace_back(row.name);
  return names;
}

// ---- The rays and the per-ray arrays ----

/// The rays as packed xyz in the precision's storage type: what the checks and the sanity
/// figures read, and (for the compact layouts, decoded) exactly what the kernel reads.
template <class Real>
struct Rays {
  std::vector<Real> incident, normal;
  std::size_t count() const { return incident.size() / 3; }
};

/// Where the rays came from and how they are traced, for the layout choice and the summary.
struct RaySource {
  bool generated = false;
  std::string incident_form, normal_form;  ///< "(n,4) float64"
  bool normal_broadcast = false;           ///< One normal, given to every ray.
  bool rounded = false;                    ///< float64 values rounded to float32.
  Layout files_layout = Layout::packed;    ///< The layout the files share (packed if not).
  bool float16 = false;                    ///< Both files are float16.
};

/// --incident and --normal in any layout and float type; one normal may stand for every ray.
/// Throws UsageError naming both where their counts differ.
template <class Real>
Rays<Real> read_rays(const TraceRequest::RayFiles& files, RaySource& source) {
  const inputs::VectorFile i = inputs::read_vectors(files.incident, "--incident");
  const inputs::VectorFile n = inputs::read_vectors(files.normal, "--normal");
  source.normal_broadcast = n.count == 1 && i.count != 1;
  if (n.count != i.count && !source.normal_broadcast)
    throw UsageError("--normal " + files.normal + " holds " + std::to_string(n.count) +
                     " vectors but --incident " + files.incident + " holds " +
                     std::to_string(i.count) +
                     ": every ray needs one incident direction and one normal (or give one "
                     "normal, a (1,3) array, for all of them)");
  source.incident_form = i.form();
  source.normal_form = n.form();
  source.rounded = std::is_same_v<Real, float> &&
                   (i.stored == inputs::Stored::float64 || n.stored == inputs::Stored::float64);
  source.files_layout = source.normal_broadcast || i.layout == n.layout ? i.layout : Layout::packed;
  source.float16 = i.stored == inputs::Stored::float16 && n.stored == inputs::Stored::float16;
  return {inputs::packed<Real>(i, i.count), inputs::packed<Real>(n, i.count)};
}

/// --generate N with --seed, rounded to the storage type.
template <class Real>
Rays<Real> generated_rays(std::size_t count, std::uint64_t seed) {
  const GeneratedBatch batch = generate_rays(count, seed);
  Rays<Real> rays;
  rays.incident.assign(batch.incident.begin(), batch.incident.end());
  rays.normal.assign(batch.normal.begin(), batch.normal.end());
  return rays;
}

/// The layout the kernel reads and writes: --layout, else the files' own (half for float16
/// files where the tier stores float), else packed.
Layout choose_layout(const TraceRequest& request, const RaySource& source) {
  if (request.layout) return *request.layout;
  if (source.generated) return Layout::packed;
  if (source.float16 && source.files_layout == Layout::packed && !stores_double(request.precision))
    return Layout::half;
  return source.files_layout;
}

/// Directions in a layout other than packed, in the layout's element type for the precision.
class LayoutArray {
 public:
  LayoutArray() = default;
  LayoutArray(Layout layout, Precision precision, std::size_t rays)
      : layout_(layout), precision_(precision), rays_(rays) {
    const std::size_t size = values_per_ray(layout) * rays;
    switch (vector_element(layout, precision)) {
      case ElementType::u16:
        u16_.resize(size);
        break;
      case ElementType::u32:
        u32_.resize(size);
        break;
      case ElementType::f64:
        f64_.resize(size);
        break;
      default:
        f32_.resize(size);
        break;
    }
  }
  void* data() {
    return !u16_.empty()   ? static_cast<void*>(u16_.data())
           : !u32_.empty() ? static_cast<void*>(u32_.data())
           : !f64_.empty() ? static_cast<void*>(f64_.data())
                           : static_cast<void*>(f32_.data());
  }
  HostArray view() {
    return !u16_.empty()   ? HostArray(u16_)
           : !u32_.empty() ? HostArray(u32_)
           : !f64_.empty() ? HostArray(f64_)
                           : HostArray(f32_);
  }
  ConstHostArray const_view() const {
    return !u16_.empty()   ? ConstHostArray(u16_)
           : !u32_.empty() ? ConstHostArray(u32_)
           : !f64_.empty() ? ConstHostArray(f64_)
                           : ConstHostArray(f32_);
  }

  /// Packed xyz in, the layout's encoding out (the planes of planar rays_ apart).
  template <class Real>
  void encode(const std::vector<Real>& xyz) {
    for (std::size_t k = 0; k < rays_; ++k)
      store_vector(layout_, precision_, data(), rays_, k,
                   {static_cast<double>(xyz[3 * k]), static_cast<double>(xyz[3 * k + 1]),
                    static_cast<double>(xyz[3 * k + 2])});
  }
  /// The layout's values decoded as the kernel loads them, packed xyz out.
  template <class Real>
  void decode(std::vector<Real>& xyz) {
    for (std::size_t k = 0; k < rays_; ++k) {
      const Vec3<double> v = load_vector(layout_, precision_, data(), rays_, k);
      xyz[3 * k] = static_cast<Real>(v.x);
      xyz[3 * k + 1] = static_cast<Real>(v.y);
      xyz[3 * k + 2] = static_cast<Real>(v.z);
    }
  }

 private:
  Layout layout_ = Layout::packed;
  Precision precision_ = Precision::float32;
  std::size_t rays_ = 0;
  std::vector<float> f32_;
  std::vector<double> f64_;
  std::vector<std::uint16_t> u16_;
  std::vector<std::uint32_t> u32_;
};

/// A compact layout encodes the directions with less precision than float: the rays become
/// the directions the encoding holds, so that every check sees what the kernel reads.
template <class Real>
void round_to_layout(Rays<Real>& rays, Layout layout, Precision precision) {
  if (!info(layout).compact) return;
  for (std::vector<Real>* v : {&rays.incident, &rays.normal}) {
    LayoutArray a(layout, precision, rays.count());
    a.encode(*v);
    a.decode(*v);
  }
}

struct Wavelengths {
  std::vector<double> nm;
  bool given = false;
  bool generated = false;  ///< --generate made them, over the scene's range.
};

Wavelengths read_wavelengths(const std::optional<std::string>& file) {
  Wavelengths w;
  if (!file) return w;
  w.given = true;
  w.nm = inputs::read_wavelengths(*file);
  return w;
}

/// Every finite value between 0.2 and 2.5: micrometres, not nanometres, almost certainly (no
/// optical material of the catalogue is defined below 180 nm).
bool look_like_micrometres(const std::vector<double>& nm) {
  bool any = false;
  for (double v : nm) {
    if (!std::isfinite(v)) continue;
    if (v < 0.2 || v > 2.5) return false;
    any = true;
  }
  return any;
}

/// Interface indices as the kernel reads them (int32). An index int32 cannot hold is out of
/// range of any scene: it becomes -1 rather than wrapping round into a valid one.
std::vector<std::int32_t> read_interfaces(const std::optional<std::string>& file) {
  if (!file) return {};
  const std::vector<std::int64_t> wide = inputs::read_interfaces(*file);
  std::vector<std::int32_t> idx(wide.size());
  std::transform(wide.begin(), wide.end(), idx.begin(), [](std::int64_t v) {
    return v < std::numeric_limits<std::int32_t>::min() ||
                   v > std::numeric_limits<std::int32_t>::max()
               ? std::int32_t{-1}
               : static_cast<std::int32_t>(v);
  });
  return idx;
}

// ---- The scene ----

/// "4 values, 450-650 nm" (unit "" for values that are not nanometres).
std::string range_text(const std::vector<double>& nm, double lo, double hi,
                       const char* unit = " nm") {
  return std::to_string(nm.size()) + " values, " + general(lo) + "-" + general(hi) + unit;
}

/// The finite minimum and maximum, if any value is finite.
std::optional<std::pair<double, double>> finite_range(const std::vector<double>& v) {
  std::optional<std::pair<double, double>> range;
  for (double x : v)
    if (std::isfinite(x))
      range = range ? std::pair{std::min(range->first, x), std::max(range->second, x)}
                    : std::pair{x, x};
  return range;
}

/// "--wavelength W.npy (4 values, 0.45-0.65): these look like µm; ...".
UsageError micrometres_error(const std::string& file, const std::vector<double>& nm,
                             std::pair<double, double> range, const std::string& context) {
  return UsageError("--wavelength " + file + " (" + range_text(nm, range.first, range.second, "") +
                    "): these look like µm; wavelengths are in nm (" + general(range.first) +
                    " µm = " + general(range.first * 1000) + " nm)" + context);
}

/// A scene error's message without the scene's name and the JSON pointer: for a scene the flags
/// built, where neither means anything to the user.
std::string bare_message(const scene::SceneError& e) {
  const std::string message = e.what();
  const std::string prefix =
      e.source() + ": " + (e.pointer().empty() ? std::string() : e.pointer() + ": ");
  return message.starts_with(prefix) ? message.substr(prefix.size()) : message;
}

/// "--outputs LIST with --fresnel MODEL", as given: what changed a scene's outputs or model.
std::string override_flags(const TraceRequest& request) {
  std::string flags;
  if (request.outputs) flags += "--outputs " + request.as_given.outputs;
  if (request.fresnel)
    flags += (flags.empty() ? "" : " with ") + ("--fresnel " + request.as_given.fresnel);
  return flags.empty() ? "the default outputs" : flags;
}

/// One interface between medium 1 (outside: N points into it) and medium 2 (inside), rays from
/// both sides, carrying the wavelengths given (the scene's range is their min-max).
scene::Scene built_scene(const TraceRequest& request, const Wavelengths& w) {
  const auto& [m1, m2] = *request.media;
  scene::Builder b(m1.flag + " " + m1.text + " " + m2.flag + " " + m2.text);
  auto name_of = [&](const Medium& m, const char* own_name) {
    if (m.catalogue) return m.catalogue->name;
    b.material(own_name, m.index);
    return std::string(own_name);
  };
  const std::string outside = name_of(m1, "medium1"), inside = name_of(m2, "medium2");
  b.interface("interface", outside, inside);
  b.sides(Sides::both);
  // NaN and Inf are left to the kernel, which reports them as invalid input where the indices
  // depend on them.
  const std::optional<std::pair<double, double>> range = finite_range(w.nm);
  if (range) b.wavelength_nm(range->first, range->second);
  for (const std::string& o : request.outputs.value_or(default_outputs())) b.output(o);
  if (request.fresnel) b.fresnel(*request.fresnel);
  try {
    return b.build();
  } catch (const scene::SceneError& e) {
    // No JSON file was read: the messages name the flags, not a scene's name and pointer.
    if (range && e.pointer().starts_with("/rays/wavelength_nm")) {
      if (look_like_micrometres(w.nm))
        throw micrometres_error(*request.wavelength_file, w.nm, *range, "");
      throw UsageError("--wavelength " + *request.wavelength_file + " (" +
                       range_text(w.nm, range->first, range->second) + "): " + bare_message(e));
    }
    if (e.pointer().starts_with("/outputs") || e.pointer().starts_with("/fresnel"))
      throw UsageError(override_flags(request) + ": " + bare_message(e));
    throw UsageError(e.source() + ": " + bare_message(e));
  }
}

/// The scene file, with --outputs and --fresnel in place of its own where given: the document is
/// changed and read again, so the same checks apply to the result.
scene::Scene file_scene(const TraceRequest& request) {
  const std::string& file = *request.scene_file;
  try {
    scene::Scene s = scene::parse_file(file);
    if (!request.outputs && !request.fresnel) return s;
    std::ifstream in(file, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    nlohmann::json doc = nlohmann::json::parse(text.str());
    if (request.outputs) doc["outputs"] = *request.outputs;
    if (request.fresnel) doc["fresnel"] = to_string(*request.fresnel);
    try {
      return scene::parse(doc, s.source);
    } catch (const scene::SceneError& e) {
      throw UsageError(override_flags(request) + ": " + e.what());
    }
  } catch (const scene::SceneError& e) {
    throw UsageError(std::string("--scene ") + e.what());
  } catch (const nlohmann::json::exception& e) {
    // parse_file read the same bytes: only a file changed in between gets here.
    throw UsageError("--scene " + file + ": " + e.what());
  }
}

// ---- The side the rays arrive from ----

template <class Real>
bool invalid_ray(const Rays<Real>& r, std::size_t k) {
  bool finite = true, i_zero = true, n_zero = true;
  for (int c = 0; c < 3; ++c) {
    finite = finite && std::isfinite(r.incident[3 * k + c]) && std::isfinite(r.normal[3 * k + c]);
    i_zero = i_zero && r.incident[3 * k + c] == 0;
    n_zero = n_zero && r.normal[3 * k + c] == 0;
  }
  return !finite || i_zero || n_zero;
}

/// The exact sign of ray k's I·N (refract::dot_sign), the one the kernels decide its side from.
template <class Real>
int dot_sign_of(const Rays<Real>& r, std::size_t k) {
  const double i[3] = {r.incident[3 * k], r.incident[3 * k + 1], r.incident[3 * k + 2]};
  const double n[3] = {r.normal[3 * k], r.normal[3 * k + 1], r.normal[3 * k + 2]};
  return dot_sign(i, n);
}

/// A kernel specialised for rays from one side has no code for the other (no TIR test, say):
/// such a ray would get a wrong, finite answer. Read rays from the wrong side are refused;
/// generated ones are turned round (I -> -I). The side is refract::leaving()'s: I·N = +0 and -0
/// enter.
template <class Real>
void check_sides(Rays<Real>& rays, const scene::Scene& s, bool generated) {
  if (s.sides == Sides::both) return;
  const bool entering = s.sides == Sides::entering;
  for (std::size_t k = 0; k < rays.count(); ++k) {
    if (invalid_ray(rays, k)) continue;  // status 2 whatever the side
    const int sign = dot_sign_of(rays, k);
    if ((sign > 0) != entering) continue;
    if (generated && sign != 0) {
      for (int c = 0; c < 3; ++c) rays.incident[3 * k + c] = -rays.incident[3 * k + c];
      continue;
    }
    throw UsageError("--incident/--normal: ray " + std::to_string(k) + " has I·N " +
                     (sign > 0   ? "> 0"
                      : sign < 0 ? "< 0"
                                 : "= 0") +
                     " but scene '" + s.source + "' has rays " +
                     (entering ? "entering only (I·N <= 0, outside -> inside)"
                               : "leaving only (I·N > 0, inside -> outside)") +
                     "; its kernel is specialised for that side");
  }
}

/// The textbook forms assume unit I and N, as Heckbert's note does (Whitted's textbook form unit
/// N only): a ray with other lengths gets a finite T that is not its refraction. Says how many
/// such rays there are (|v|^2 more than 32 u of the storage from 1, u = 2^-24 or 2^-53: a unit
/// vector rounded to float or double is within 3 u).
template <class Real>
void warn_non_unit_textbook_inputs(const Rays<Real>& rays, const TraceRequest& request) {
  if (request.form != Form::textbook || request.quiet) return;
  const bool incident_too = request.method != Method::whitted;
  const double tolerance = 32 * std::numeric_limits<Real>::epsilon() / 2;
  std::size_t count = 0, first = 0;
  double worst = 0;
  auto off = [&](const std::vector<Real>& v, std::size_t k) {
    long double l2 = 0;
    for (int c = 0; c < 3; ++c) l2 += static_cast<long double>(v[3 * k + c]) * v[3 * k + c];
    return static_cast<double>(std::fabs(l2 - 1));
  };
  for (std::size_t k = 0; k < rays.count(); ++k) {
    if (invalid_ray(rays, k)) continue;
    const double e = std::max(off(rays.normal, k), incident_too ? off(rays.incident, k) : 0.0);
    if (!(e > tolerance)) continue;
    if (count++ == 0) first = k;
    worst = std::max(worst, e);
  }
  if (count == 0) return;
  std::cerr << "refract: warning: " << count << " of " << rays.count() << " rays have a non-unit "
            << (incident_too ? "I or N" : "N") << " (first: ray " << first
            << ", largest | |v|^2 - 1 | = " << sci(worst) << "); form 'textbook' assumes unit "
            << (incident_too ? "I and N" : "N") << ", as Heckbert's note does, so their T is not "
            << "their refraction: form 'stable' takes any non-zero length\n";
}

// ---- Effects ----

void print_effects(const scene::Scene& s, const effects::Explained& x) {
  std::cerr << "refract: scene: " << s.source << '\n';
  for (const auto& [name, why] : x.reasons) {
    char head[64];
    std::snprintf(head, sizeof head, "refract: effect %-19s %-8s ", name.c_str(),
                  effects::value_of(x.effects, name).c_str());
    std::cerr << head << why << '\n';
  }
}

// ---- Results ----

constexpr std::size_t values_per_ray(ElementKind kind) {
  return kind == ElementKind::vector ? 3 : 1;
}

/// One array per output of refract::output_table, sized where the tracer writes that output and
/// empty where it does not: directions 3n values and scalars n values in the precision's storage
/// type, bytes (the status) n uint8.
template <class Real>
struct Results {
  Outputs wanted;
  std::size_t count = 0;
  PerOutput<std::vector<Real>> reals;          ///< vector and scalar outputs
  PerOutput<std::vector<std::uint8_t>> bytes;  ///< byte outputs

  Results(Outputs o, std::size_t n) : wanted(o), count(n) {
    for (const auto& row : output_table) {
      if (!o.has(row.id)) continue;
      if (row.kind == ElementKind::byte)
        bytes[row.id].resize(n);
      else
        reals[row.id].resize(values_per_ray(row.kind) * n);
    }
  }

  SceneResults<Real> spans() {
    SceneResults<Real> s;
#define REFRACT_SPAN(name, NAME, KIND, DEFAULT) \
  s.name = storage<::refract::detail::KIND>(Output::name);
    REFRACT_OUTPUTS(REFRACT_SPAN)
#undef REFRACT_SPAN
    return s;
  }

  /// The status where it is written, else empty.
  const std::vector<std::uint8_t>& status() const {
    return bytes[Output::status];
  }

 private:
  template <ElementKind Kind>
  auto& storage(Output o) {
    if constexpr (Kind == ElementKind::byte)
      return bytes[o];
    else
      return reals[o];
  }
};

/// "(x, y, z)" or "v": ray k's value of a real-valued output.
template <class Real>
std::string value_text(const std::vector<Real>& v, ElementKind kind, std::size_t k) {
  const std::size_t per_ray = values_per_ray(kind);
  if (per_ray == 1) return sci(v[k]);
  std::string s;
  for (std::size_t c = 0; c < per_ray; ++c) s += (c ? ", " : "(") + sci(v[per_ray * k + c]);
  return s + ")";
}

// A formula evaluated outside its safe range (--form textbook on grazing rays, absurd ratios)
// can return NaN or Inf while the status claims a result. Such numbers must not reach a caller
// who trusts them. Without a status every ray is checked: invalid input gives zeros, never NaN.
template <class Real>
void reject_non_finite(const Results<Real>& r, const TraceRequest& request) {
  const std::vector<std::uint8_t>& status = r.status();
  for (std::size_t k = 0; k < status.size(); ++k)
    if (status[k] > 2)
      throw std::runtime_error("the library returned status " + std::to_string(status[k]) +
                               " for ray " + std::to_string(k) +
                               " (expected 0, 1 or 2): internal error");
  std::size_t bad = 0, first = 0;
  for (std::size_t k = 0; k < r.count; ++k) {
    if (!status.empty() && status[k] == static_cast<std::uint8_t>(Status::invalid_input)) continue;
    bool finite = true;
    for (const auto& row : output_table) {
      if (row.kind == ElementKind::byte || !r.wanted.has(row.id)) continue;
      const std::size_t per_ray = values_per_ray(row.kind);
      for (std::size_t c = 0; c < per_ray; ++c)
        finite = finite && std::isfinite(r.reals[row.id][per_ray * k + c]);
    }
    if (!finite && bad++ == 0) first = k;
  }
  if (bad == 0) return;
  std::string values;
  if (!status.empty()) values += ", status " + std::to_string(status[first]);
  for (const auto& row : output_table)
    if (row.kind != ElementKind::byte && r.wanted.has(row.id))
      values += ", " + std::string(row.name) + " = " + value_text(r.reals[row.id], row.kind, first);
  throw RejectedResults(
      std::to_string(bad) + " of " + std::to_string(r.count) +
      " rays have NaN or Inf in an output" +
      (status.empty() ? ""
                      : " although their status is 0 (refracted) or 1 (total internal "
                        "reflection)") +
      "; first: ray " + std::to_string(first) + values + ". Method '" +
      std::string(to_string(request.method)) + "' with form '" +
      std::string(to_string(request.form)) + "' " +
      (request.form == Form::stable
           ? "promises finite outputs for every input it accepts: this is a defect of refract "
             "(please report it with the inputs)"
           : "cannot handle these inputs (try --form stable)") +
      "; nothing was written");
}

// ---- Sanity figures ----

struct Sanity {
  std::optional<std::size_t> refracted, total_internal_reflection, invalid_input;
  std::optional<double> max_unit_length_error, max_snell_residual;
  std::string why_no_figures, why_no_snell;
};

/// Host-side sanity figures over the refracted rays (status 0), in long double so that they
/// measure the kernel and not this check. The side of each ray is refract::leaving()'s, as in the
/// kernel; eta per ray is the kernel's eta output where written, else from the one pair of
/// indices the kernel received (SceneTracer::fixed_indices()).
template <class Real>
Sanity sanity_figures(const Rays<Real>& rays, const Results<Real>& r,
                      std::optional<std::pair<double, double>> indices) {
  using L = long double;
  using V = Vec3<L>;
  Sanity s;
  const std::vector<std::uint8_t>& status = r.status();
  if (!r.wanted.status) {
    s.why_no_figures = s.why_no_snell = "status not among the outputs";
    return s;
  }
  s.refracted = s.total_internal_reflection = s.invalid_input = 0;
  for (std::uint8_t st : status)
    ++*(st == 0 ? s.refracted : st == 1 ? s.total_internal_reflection : s.invalid_input);
  if (!r.wanted.transmitted) {
    s.why_no_figures = s.why_no_snell = "transmitted not among the outputs";
    return s;
  }
  if (*s.refracted == 0) {
    s.why_no_figures = s.why_no_snell = "no refracted ray";
    return s;
  }
  const std::vector<Real>& transmitted = r.reals[Output::transmitted];
  const std::vector<Real>& eta_out = r.reals[Output::eta];
  const bool snell = r.wanted.eta || indices.has_value();
  if (!snell) s.why_no_snell = "per-ray indices: add eta to --outputs";
  auto at = [](const std::vector<Real>& v, std::size_t k) -> V {
    return {static_cast<L>(v[3 * k]), static_cast<L>(v[3 * k + 1]), static_cast<L>(v[3 * k + 2])};
  };
  double unit = 0, residual_max = 0;
  for (std::size_t k = 0; k < status.size(); ++k) {
    if (status[k] != 0) continue;
    const V t = at(transmitted, k), i = at(rays.incident, k), n = at(rays.normal, k);
    unit = std::max(unit, static_cast<double>(std::fabs(length(t) - 1)));
    if (!snell) continue;
    // N_o = the normal on I's side; eta = incident-side / transmitted-side index. I and N are
    // normalised: Snell's law relates directions, and Whitted's method accepts any |I|.
    const bool entering = dot_sign_of(rays, k) <= 0;
    const V n_o = normalize(entering ? n : -n);
    const L eta = r.wanted.eta ? L(eta_out[k])
                  : entering   ? L(indices->first) / L(indices->second)
                               : L(indices->second) / L(indices->first);
    const V residual = cross(t, n_o) - eta * cross(normalize(i), n_o);
    residual_max = std::max(residual_max, static_cast<double>(length(residual)));
  }
  s.max_unit_length_error = unit;
  if (snell) s.max_snell_residual = residual_max;
  return s;
}

// ---- The output writer ----

/// Every file name refract trace writes in DIR, of any run: what the next run replaces.
std::set<std::string> own_file_names() {
  std::set<std::string> names = {"incident.npy", "normal.npy", "wavelength.npy", "interface.npy",
                                 "summary.json"};
  for (const auto& row : output_table) names.insert(std::string(row.name) + ".npy");
  return names;
}

/// The input files of the run: those inside DIR are carried over into the new DIR (an --incident
/// DIR/incident.npy of an earlier --generate run stays beside the outputs traced from it).
std::vector<fs::path> input_files(const TraceRequest& request) {
  std::vector<fs::path> files;
  if (request.ray_files) {
    files.push_back(fs::absolute(request.ray_files->incident));
    files.push_back(fs::absolute(request.ray_files->normal));
  }
  for (const auto* file : {&request.wavelength_file, &request.interface_file, &request.stokes_file,
                           &request.path_length_file, &request.scene_file})
    if (*file) files.push_back(fs::absolute(**file));
  return files;
}

/// Writes the outputs into the transaction's fresh directory `staging` (not yet visible).
template <class Real>
void write_outputs(const fs::path& staging, const Rays<Real>& rays, const Results<Real>& r,
                   bool generated, const std::vector<Real>* generated_wavelength,
                   const std::vector<std::int32_t>* generated_interfaces) {
  const std::size_t n = rays.count();
  if (generated) {
    npy::write<Real>(staging / "incident.npy", {n, 3}, std::span<const Real>(rays.incident));
    npy::write<Real>(staging / "normal.npy", {n, 3}, std::span<const Real>(rays.normal));
    if (generated_wavelength)
      npy::write<Real>(staging / "wavelength.npy", {n},
                       std::span<const Real>(*generated_wavelength));
    if (generated_interfaces)
      npy::write<std::int32_t>(staging / "interface.npy", {n},
                               std::span<const std::int32_t>(*generated_interfaces));
  }
  for (const auto& row : output_table) {
    if (!r.wanted.has(row.id)) continue;
    const fs::path file = staging / (std::string(row.name) + ".npy");
    if (row.kind == ElementKind::byte)
      npy::write<std::uint8_t>(file, {n}, std::span<const std::uint8_t>(r.bytes[row.id]));
    else if (values_per_ray(row.kind) == 3)
      npy::write<Real>(file, {n, 3}, std::span<const Real>(r.reals[row.id]));
    else
      npy::write<Real>(file, {n}, std::span<const Real>(r.reals[row.id]));
  }
}

/// The names of the outputs written, in table order.
std::vector<std::string> written_names(const Outputs& o) {
  std::vector<std::string> v;
  for (const auto& row : output_table)
    if (o.has(row.id)) v.emplace_back(row.name);
  return v;
}

// ---- The summary ----

template <class T>
nlohmann::json or_null(const std::optional<T>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

/// Batches up to this many rays are traced twice and the second, warm call timed.
constexpr std::size_t steady_state_limit = std::size_t{1} << 24;

struct Timing {
  double build_seconds = 0;  ///< Building (or fetching) the kernel before the trace.
  double first_seconds = 0;  ///< The first trace call: includes PoCL compiling for the size.
  std::optional<double> warm_seconds;  ///< The second, warm call (up to steady_state_limit).
};

nlohmann::json summary_json(const TraceRequest& request, const DeviceInfo& device,
                            const SceneTracer& tracer, std::size_t rays, const Timing& time,
                            const Sanity& s, double unit_roundoff, const RaySource& source,
                            Layout layout, const Wavelengths& w) {
  const std::optional<std::pair<double, double>> indices = tracer.fixed_indices();
  auto rate = [&](double seconds) {
    return seconds > 0 ? nlohmann::json(static_cast<double>(rays) / seconds / 1e6)
                       : nlohmann::json(nullptr);
  };
  nlohmann::json j;
  j["device"] = device.describe();
  j["platform_index"] = device.platform_index;
  j["device_index"] = device.device_index;
  j["device_info"] = device_json(device);  // the library's device-information record
  j["rays"] = rays;
  j["method"] = to_string(request.method);
  j["form"] = to_string(request.form);
  j["precision"] = to_string(request.precision);
  j["layout"] = to_string(layout);
  j["scene"] = tracer.scene().source;
  // As the kernel received them (float for the float tiers); null for per-ray indices.
  j["eta1"] = indices ? nlohmann::json(indices->first) : nlohmann::json(nullptr);
  j["eta2"] = indices ? nlohmann::json(indices->second) : nlohmann::json(nullptr);
  j["outputs"] = written_names(tracer.outputs());
  nlohmann::json fx = nlohmann::json::object();
  for (const auto& [name, why] : tracer.explained().reasons) {
    const std::string v = effects::value_of(tracer.explained().effects, name);
    fx[name] = v == "on"    ? nlohmann::json(true)
               : v == "off" ? nlohmann::json(false)
                            : nlohmann::json(v);
  }
  j["effects"] = fx;
  j["table_max_error"] = tracer.table_max_error();
  j["generated"] = request.generate.has_value();
  if (request.generate) j["seed"] = request.seed;
  j["wavelengths_generated"] = w.generated;
  j["inputs"] = source.generated ? nlohmann::json(nullptr)
                                 : nlohmann::json{{"incident", source.incident_form},
                                                  {"normal", source.normal_form},
                                                  {"normal_broadcast", source.normal_broadcast},
                                                  {"rounded_to_float32", source.rounded}};
  j["out"] = request.out_dir ? nlohmann::json(*request.out_dir) : nlohmann::json(nullptr);
  j["status_counts"] =
      s.refracted ? nlohmann::json{{"refracted", *s.refracted},
                                   {"total_internal_reflection", *s.total_internal_reflection},
                                   {"invalid_input", *s.invalid_input}}
                  : nlohmann::json(nullptr);
  // trace_seconds is the first call's time; the rate is the warm call's where there is one.
  j["trace_seconds"] = time.first_seconds;
  j["warm_trace_seconds"] = time.warm_seconds ? nlohmann::json(*time.warm_seconds) : nullptr;
  j["build_seconds"] = time.build_seconds;
  j["mrays_per_second"] = rate(time.warm_seconds.value_or(time.first_seconds));
  j["mrays_per_second_from"] = time.warm_seconds ? "warm second call" : "first call";
  j["first_call_mrays_per_second"] = rate(time.first_seconds);
  j["unit_roundoff"] = unit_roundoff;
  j["max_unit_length_error"] = or_null(s.max_unit_length_error);
  j["max_snell_residual"] = or_null(s.max_snell_residual);
  return j;
}

/// One line: where the rays came from, the layout they are traced in, what was rounded.
std::string inputs_line(const TraceRequest& request, const RaySource& source, Layout layout,
                        const Wavelengths& w, std::optional<std::pair<double, double>> range) {
  std::string line;
  if (source.generated) {
    line = "generated (--generate " + std::to_string(*request.generate) + " --seed " +
           std::to_string(request.seed) + ")";
  } else {
    line = "--incident " + source.incident_form + ", --normal " + source.normal_form +
           (source.normal_broadcast ? " (one normal for every ray)" : "");
  }
  line += "; traced in layout " + std::string(to_string(layout));
  if (layout == Layout::oct32 || (layout == Layout::half && !source.float16))
    line += " (the directions rounded to its encoding)";
  if (source.rounded)
    line += "; float64 values rounded to float32, the storage of --precision " +
            std::string(to_string(request.precision));
  if (w.generated && range)
    line += "; wavelengths generated uniformly over " + general(range->first) + "-" +
            general(range->second) + " nm";
  return line;
}

/// What status 1 counts in this scene (docs/scenes.md, "Outputs": no transmitted ray), from
/// total internal reflection at a dielectric interface or a conductor's mirror reflection.
std::string no_transmission_words(const scene::Scene& s) {
  bool metal = false, dielectric = false;
  for (const auto& f : s.interfaces)
    (s.material(f.inside).is_conductor() ? metal : dielectric) = true;
  if (!metal) return "total internal reflection";
  if (!dielectric) return "reflected by a conductor (no transmitted ray)";
  return "no transmitted ray (total internal reflection or reflected by a conductor)";
}

void print_summary(std::ostream& out, const nlohmann::json& j, const Sanity& s,
                   const SceneTracer& tracer, double unit_roundoff, const std::string& inputs) {
  auto figure = [&](const char* key, const std::string& why) -> std::string {
    if (j[key].is_null()) return "n/a (" + why + ")";
    const double v = j[key].get<double>();
    return sci(v) + " (" + sci(v / unit_roundoff) + " u)";
  };
  auto mrays = [&](const char* key) {
    return j[key].is_null() ? std::string("n/a") : sci(j[key].get<double>());
  };
  std::string outputs;
  for (const auto& o : j["outputs"])
    outputs += (outputs.empty() ? "" : ", ") + o.get<std::string>();
  std::string indices;
  if (!j["eta1"].is_null()) {
    indices = "eta1 = " + general(j["eta1"].get<double>()) +
              ", eta2 = " + general(j["eta2"].get<double>());
  } else {
    const KernelConfig c = tracer.config();
    indices = c.indices == IndexSource::interfaces ? "per interface"
              : c.indices == IndexSource::formula
                  ? "per ray (dispersion formula)"
                  : "per ray (dispersion table, max error " + sci(tracer.table_max_error()) + ")";
  }
  // The device is named once, on stderr (and in --json).
  out << "rays:       " << j["rays"].get<std::size_t>() << '\n'
      << "inputs:     " << inputs << '\n'
      << "scene:      " << j["scene"].get<std::string>() << '\n'
      << "method:     " << j["method"].get<std::string>()
      << ", form: " << j["form"].get<std::string>()
      << ", precision: " << j["precision"].get<std::string>() << ", indices: " << indices << '\n'
      << "outputs:    " << outputs << '\n';
  if (s.refracted)
    out << "status:     " << *s.refracted << " refracted, " << *s.total_internal_reflection << " "
        << no_transmission_words(tracer.scene()) << ", " << *s.invalid_input << " invalid input\n";
  else
    out << "status:     n/a (" << s.why_no_figures << ")\n";
  const double first = j["trace_seconds"].get<double>();
  out << "trace:      ";
  if (!j["warm_trace_seconds"].is_null())
    out << mrays("mrays_per_second") << " Mrays/s steady state (warm second call, "
        << sci(j["warm_trace_seconds"].get<double>()) << " s); first call "
        << mrays("first_call_mrays_per_second") << " Mrays/s, " << sci(first)
        << " s (includes PoCL compiling the work-group function for this size)";
  else
    out << mrays("mrays_per_second") << " Mrays/s in one call of " << sci(first)
        << " s (first call, which includes PoCL compiling for this size; a batch over "
           "2^24 rays is not traced twice: refract-bench measures steady state)";
  out << "; kernel built before it in " << sci(j["build_seconds"].get<double>()) << " s\n"
      << "max ||T| - 1| over refracted rays:          "
      << figure("max_unit_length_error", s.why_no_figures) << '\n'
      << "max Snell residual |T x N - eta (I x N)|:   "
      << figure("max_snell_residual", s.why_no_snell) << '\n'
      << "(u = " << sci(unit_roundoff) << ", unit roundoff of the stored results)\n";
  if (j["out"].is_null())
    out << "nothing written (no --out)\n";
  else
    out << "written to: " << j["out"].get<std::string>() << '\n';
}

// ---- The run ----

/// "tracing N rays..." on a terminal, for a batch long enough to wait for; nothing in a pipe or
/// with --quiet.
class Progress {
 public:
  Progress(const TraceRequest& request, std::size_t rays)
      : on_(!request.quiet && rays >= (std::size_t{1} << 20) && ::isatty(STDERR_FILENO) == 1) {}
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;
  ~Progress() {
    if (on_) std::cerr << "\r\033[K" << std::flush;  // the line goes once the trace is done
  }
  void say(const std::string& what) {
    if (on_) std::cerr << "\r\033[Krefract: " << what << std::flush;
  }

 private:
  bool on_;
};

/// Bytes per ray that trace_as allocates once the device is open: the outputs, the directions
/// and vector outputs in a layout other than packed, the wavelengths and Stokes inputs.
template <class Real>
std::uint64_t host_bytes_per_ray(Outputs wanted, Layout layout, Precision precision, bool stokes,
                                 bool wavelengths) {
  const bool packed = layout == Layout::packed;
  std::uint64_t bytes = packed ? 0 : 2 * bytes_per_vector(layout, precision);
  for (const auto& row : output_table) {
    if (!wanted.has(row.id)) continue;
    bytes += row.kind == ElementKind::byte ? 1 : values_per_ray(row.kind) * sizeof(Real);
    if (row.kind == ElementKind::vector && !packed) bytes += bytes_per_vector(layout, precision);
  }
  return bytes + (stokes ? 4 * sizeof(Real) : 0) + (wavelengths ? sizeof(Real) : 0);
}

/// The rays and every per-ray array of the run, read (or generated) and checked against each
/// other; what the scene adds (generated wavelengths and interface indices) comes in
/// fit_to_scene.
template <class Real>
struct Inputs {
  RaySource source;
  Rays<Real> rays;
  Layout layout = Layout::packed;
  Wavelengths w;
  std::vector<std::int32_t> interface_index;
  bool interfaces_generated = false;  ///< --generate drew them, over the scene's interfaces.
  std::vector<double> stokes;         ///< S0..S3 per ray.
  std::vector<double> path_length;
  std::size_t count() const { return rays.count(); }
};

/// The first phase: the files (or --generate), each per-ray array holding one value per ray.
template <class Real>
Inputs<Real> read_inputs(const TraceRequest& request) {
  Inputs<Real> in;
  in.source.generated = request.generate.has_value();
  if (request.generate) {
    // Drawn in double, then rounded: both copies live at once.
    require_host_memory(6 * (sizeof(double) + sizeof(Real)), *request.generate,
                        "--generate " + std::to_string(*request.generate) +
                            ": the rays (drawn in double, then rounded)");
    in.rays = generated_rays<Real>(*request.generate, request.seed);
  } else {
    in.rays = read_rays<Real>(*request.ray_files, in.source);
  }
  in.layout = choose_layout(request, in.source);
  const std::size_t n = in.count();
  in.w = read_wavelengths(request.wavelength_file);
  in.interface_index = read_interfaces(request.interface_file);
  auto same_count = [&](std::size_t size, const char* flag, const std::optional<std::string>& f) {
    if (f && size != n)
      throw UsageError(std::string(flag) + " " + *f + " holds " + std::to_string(size) +
                       " values but there are " + std::to_string(n) + " rays: give one per ray");
  };
  same_count(in.w.nm.size(), "--wavelength", request.wavelength_file);
  same_count(in.interface_index.size(), "--interface", request.interface_file);
  if (request.stokes_file) in.stokes = inputs::read_stokes(*request.stokes_file);
  same_count(in.stokes.size() / 4, "--stokes", request.stokes_file);
  if (request.path_length_file)
    in.path_length = inputs::read_path_lengths(*request.path_length_file);
  same_count(in.path_length.size(), "--path-length", request.path_length_file);
  return in;
}

/// The second phase: the inputs against the scene and what its analysis says the rays must
/// carry, all before the device is opened. Rays are rounded to the layout's encoding and turned
/// to the scene's side (generated ones) or refused (read ones); generated rays get generated
/// wavelengths and interface indices where the scene needs them.
template <class Real>
void fit_to_scene(Inputs<Real>& in, const TraceRequest& request, const scene::Scene& s,
                  const effects::Explained& analysis) {
  Wavelengths& w = in.w;
  if (w.given && !s.wavelength_nm)
    throw UsageError("--wavelength " + *request.wavelength_file + ": the rays of scene '" +
                     s.source + "' carry no wavelength (it has no rays.wavelength_nm)");
  if (w.given && !request.media) {
    // A file scene's range is its own: wavelengths outside it are invalid rays (status 2), but
    // micrometres taken for nanometres would make every ray invalid.
    const auto range = finite_range(w.nm);
    const auto [lo, hi] = *s.wavelength_nm;
    if (range && look_like_micrometres(w.nm) && (range->first < lo || range->second > hi))
      throw micrometres_error(
          *request.wavelength_file, w.nm, *range,
          "; the rays of scene '" + s.source + "' span " + general(lo) + "-" + general(hi) + " nm");
  }
  round_to_layout(in.rays, in.layout, request.precision);
  check_sides(in.rays, s, in.source.generated);
  round_to_layout(in.rays, in.layout, request.precision);  // a generated ray turned round
  warn_non_unit_textbook_inputs(in.rays, request);

  const std::size_t n = in.count();
  const bool needs_wavelength = analysis.effects.needs_wavelength();
  const bool needs_interface_index = analysis.effects.per_ray_interfaces;
  if (!w.given && needs_wavelength && request.generate && s.wavelength_nm) {
    // Generated rays get generated wavelengths: uniform over the scene's range.
    w.nm = generate_wavelengths(n, request.seed, s.wavelength_nm->first, s.wavelength_nm->second);
    w.generated = true;
  }
  if (!w.given && !w.generated && needs_wavelength)
    throw UsageError("--wavelength W.npy is required: " + analysis.reason("dispersion"));
  if (request.interface_file && !needs_interface_index)
    throw UsageError("--interface " + *request.interface_file + ": scene '" + s.source +
                     "' has one interface; per-ray interface indices apply to several");
  // Generated rays of a scene with several interfaces get generated indices: uniform over them.
  in.interfaces_generated = !request.interface_file && needs_interface_index && request.generate;
  if (in.interfaces_generated)
    in.interface_index = generate_interfaces(n, request.seed, s.interfaces.size());
  if (!request.interface_file && !in.interfaces_generated && needs_interface_index)
    throw UsageError("--interface IDX.npy is required: scene '" + s.source + "' has " +
                     std::to_string(s.interfaces.size()) +
                     " interfaces and each ray says which it meets (0 to " +
                     std::to_string(s.interfaces.size() - 1) + "; --generate draws them)");
  if (request.stokes_file.has_value() != analysis.effects.polarisation)
    throw UsageError(request.stokes_file
                         ? "--stokes " + *request.stokes_file + ": scene '" + s.source +
                               "' lists no stokes_* output"
                         : "--stokes S.npy is required: " + analysis.reason("polarisation"));
  if (request.path_length_file.has_value() != analysis.effects.absorption)
    throw UsageError(request.path_length_file
                         ? "--path-length " + *request.path_length_file + ": scene '" + s.source +
                               "' lists no transmittance output"
                         : "--path-length D.npy is required: " + analysis.reason("absorption"));
}

/// The batch the kernel reads and writes, in the layout chosen, and the arrays its views point
/// into: packed rays and outputs are the arrays themselves; other layouts get their own
/// direction arrays, decoded into the packed results after the trace (decode_results).
template <class Real>
struct DeviceBatch {
  HostBatch batch;
  LayoutArray incident, normal;
  PerOutput<LayoutArray> vectors;
  std::vector<Real> wavelength, path_length;
  std::array<std::vector<Real>, 4> stokes;  ///< One input per component (the table's four).

  DeviceBatch(const DeviceBatch&) = delete;
  DeviceBatch& operator=(const DeviceBatch&) = delete;
  DeviceBatch(const Inputs<Real>& in, const SceneTracer& tracer, Results<Real>& r,
              Precision precision)
      : wavelength(in.w.nm.begin(), in.w.nm.end()),
        path_length(in.path_length.begin(), in.path_length.end()) {
    const std::size_t n = in.count();
    const Layout layout = in.layout;
    batch.layout = layout;
    batch.count = n;
    if (layout == Layout::packed) {
      batch.incident = in.rays.incident;
      batch.normal = in.rays.normal;
    } else {
      incident = LayoutArray(layout, precision, n);
      normal = LayoutArray(layout, precision, n);
      incident.encode(in.rays.incident);
      normal.encode(in.rays.normal);
      batch.incident = incident.const_view();
      batch.normal = normal.const_view();
    }
    if (tracer.needs_wavelength()) batch.wavelength = wavelength;
    if (tracer.needs_interface_index()) batch.interface_index = in.interface_index;
    if (!in.stokes.empty()) {
      for (std::size_t c = 0; c < 4; ++c) {
        stokes[c].resize(n);
        for (std::size_t k = 0; k < n; ++k) stokes[c][k] = static_cast<Real>(in.stokes[4 * k + c]);
      }
      batch.stokes_s0 = stokes[0];
      batch.stokes_s1 = stokes[1];
      batch.stokes_s2 = stokes[2];
      batch.stokes_s3 = stokes[3];
    }
    if (!in.path_length.empty()) batch.path_length = path_length;
    for (const auto& row : output_table) {
      if (!r.wanted.has(row.id)) continue;
      if (row.kind == ElementKind::byte) {
        batch[row.id] = r.bytes[row.id];
      } else if (row.kind == ElementKind::vector && layout != Layout::packed) {
        vectors[row.id] = LayoutArray(layout, precision, n);
        batch[row.id] = vectors[row.id].view();
      } else {
        batch[row.id] = r.reals[row.id];
      }
    }
  }

  /// The direction outputs of a layout other than packed, decoded into the packed results.
  void decode_results(Results<Real>& r) {
    if (batch.layout == Layout::packed) return;
    for (const auto& row : output_table)
      if (r.wanted.has(row.id) && row.kind == ElementKind::vector)
        vectors[row.id].decode(r.reals[row.id]);
  }
};

/// The last phase: the files and DIR/summary.json into the transaction's fresh directory, then
/// stdout, then the commit. A write that fails (a full disk, a quota) is named by --out and the
/// file, not by the hidden temporary the user never asked for.
template <class Real>
void write_and_commit(const TraceRequest& request, io::OutputTransaction& transaction,
                      const fs::path& staging, const Inputs<Real>& in, const Results<Real>& r,
                      const std::vector<Real>& wavelength, const nlohmann::json& summary,
                      const std::string& text) {
  if (request.out_dir) {
    const std::string& dir = *request.out_dir;
    auto failed = [&](const fs::path& file, std::string_view what) {
      const std::size_t quote = what.rfind("': ");
      const std::string_view reason =
          quote == std::string_view::npos ? what : what.substr(quote + 3);
      return io::OutputError(false, "--out " + dir + ": cannot write " + file.filename().string() +
                                        ": " + std::string(reason) + "; nothing was written (" +
                                        dir + " is as it was)");
    };
    try {
      write_outputs(staging, in.rays, r, in.source.generated,
                    in.w.generated ? &wavelength : nullptr,
                    in.interfaces_generated ? &in.interface_index : nullptr);
    } catch (const npy::Error& e) {
      throw failed(e.file(), e.what());
    }
    try {
      io::OutputTransaction::write_new_file(
          staging / "summary.json",
          summary.dump(1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n");
    } catch (const io::OutputError& e) {
      throw failed("summary.json", e.what());
    }
  }
  // stdout before the commit: a closed pipe or a full disk there is exit 1 with DIR as it was
  // (no file changes unless the exit status is 0). A commit that then fails is exit 1 too, its
  // message after the summary: the exit status is what says whether DIR was written.
  write_stdout(text, request.out_dir ? "--out " + *request.out_dir : std::string());
  if (request.out_dir) transaction.commit();
}

template <class Real>
int trace_as(const TraceRequest& request) {
  // Everything about the inputs is checked before anything is written; what depends only on
  // them, before the device is opened.
  Inputs<Real> in = read_inputs<Real>(request);
  const std::size_t n = in.count();
  const scene::Scene s = request.media ? built_scene(request, in.w) : file_scene(request);
  // The tracer takes this analysis instead of running it again.
  effects::Explained analysis = effects::analyse(s);
  fit_to_scene(in, request, s, analysis);
  // The output directory is locked and its fresh temporary made before the device is opened: a
  // second writer of DIR, or a DIR that cannot be replaced, fails before any work.
  io::OutputTransaction transaction;
  fs::path staging;
  if (request.out_dir)
    staging = transaction.add_directory("--out", *request.out_dir, own_file_names(),
                                        input_files(request));
  if (request.scene_flags && !request.quiet) print_effects(s, analysis);
  if (in.w.given && !analysis.effects.needs_wavelength())
    std::cerr << "refract: warning: --wavelength is not needed: " << analysis.reason("dispersion")
              << '\n';
  if (request.scene_file) check_float_indices(request, s);

  check_opencl_can_start();
  Engine engine;
  explain_aborts();  // again: LLVM's own SIGABRT handler went over it as PoCL started
  if (!request.quiet) std::cerr << "refract: device: " << engine.device().describe() << '\n';
  TraceOptions options;
  options.method = request.method;
  options.form = request.form;
  options.precision = request.precision;
  SceneTracer tracer(engine, s, std::move(analysis), options);
  // The kernel is built (or taken from PoCL's cache) before the outputs are allocated, so that
  // the compiler has the memory they will take (it aborts the process from inside LLVM where it
  // runs out), and before the clock starts, so that the throughput is the trace's; this also
  // refuses a tier the device lacks when n = 0.
  Timing time;
  warn_if_opencl_may_run_out(kPoclBuildBytes, "more to build a kernel its cache does not hold");
  {
    Progress progress(request, n);
    progress.say("building the kernel...");
    const auto build_start = std::chrono::steady_clock::now();
    tracer.warm_up();
    time.build_seconds = seconds_since(build_start);
  }
  // Under a memory limit, what is still to allocate is checked against what the limit leaves
  // now that the device is open and the kernel built, before allocating it.
  const std::uint64_t outputs_per_ray =
      host_bytes_per_ray<Real>(tracer.outputs(), in.layout, request.precision,
                               request.stokes_file.has_value(), !in.w.nm.empty());
  require_host_memory(outputs_per_ray, n, "the outputs of " + std::to_string(n) + " rays");
  Results<Real> r(tracer.outputs(), n);
  DeviceBatch<Real> device(in, tracer, r, request.precision);

  // A batch small enough is traced a second time: the warm call is what a program calling the
  // library in a loop gets.
  {
    Progress progress(request, n);
    progress.say("tracing " + std::to_string(n) + " rays...");
    const auto start = std::chrono::steady_clock::now();
    tracer.trace(device.batch);
    time.first_seconds = seconds_since(start);
    if (n > 0 && n <= steady_state_limit) {
      progress.say("tracing " + std::to_string(n) + " rays again (warm second call)...");
      const auto again = std::chrono::steady_clock::now();
      tracer.trace(device.batch);
      time.warm_seconds = seconds_since(again);
    }
  }
  device.decode_results(r);
  reject_non_finite(r, request);
  const Sanity sanity = sanity_figures(in.rays, r, tracer.fixed_indices());

  // The storage's rounding, or the layout's encoding where that is coarser.
  const double unit_roundoff =
      std::max<double>(std::numeric_limits<Real>::epsilon() / 2, info(in.layout).output_quantum);
  nlohmann::json summary = summary_json(request, engine.device(), tracer, n, time, sanity,
                                        unit_roundoff, in.source, in.layout, in.w);
  summary["interfaces_generated"] = in.interfaces_generated;
  // Everything is produced before anything is made visible: the summary for stdout (whose JSON
  // cannot fail to encode: its strings were checked at the door), the files and DIR's own
  // summary.json (invalid UTF-8 in a path written as U+FFFD there).
  std::ostringstream text;
  if (request.json)
    text << summary.dump() << '\n';
  else
    print_summary(text, summary, sanity, tracer, unit_roundoff,
                  inputs_line(request, in.source, in.layout, in.w, s.wavelength_nm));
  write_and_commit(request, transaction, staging, in, r, device.wavelength, summary, text.str());
  return exit_success;
}

}  // namespace

int run_trace_pipeline(const TraceRequest& request) {
  return stores_double(request.precision) ? trace_as<double>(request) : trace_as<float>(request);
}

}  // namespace refract::cli::tracing
