// refract._refract: the Python extension. NumPy arrays go to Engine::trace(HostBatch) as they are
// (C-contiguous float32/float64, read in place on devices that share host memory); outputs are
// 64-byte aligned arrays that Python owns, or the caller's out= arrays, written by the kernel. The
// GIL is released while a batch runs. Errors become refract.ArgumentError (a ValueError),
// OpenCLError and BuildError (RuntimeErrors), UnsupportedError and HostMemoryError (a
// MemoryError).
//
// Conventions (include/refract/conventions.hpp): I points towards the surface; N points into
// medium 1 (index eta1); eta = incident-side index / transmitted-side index; a ray with I·N > 0
// leaves medium 2. Status 0 refracted, 1 TIR, 2 invalid input.
#include <pybind11/complex.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <sys/mman.h>

#include <algorithm>
#include <complex>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "refract/accuracy.hpp"
#include "refract/effects.hpp"
#include "refract/engine.hpp"
#include "refract/error.hpp"
#include "refract/hard_cases.hpp"
#include "refract/kernel_source.hpp"
#include "refract/materials.hpp"
#include "refract/scene.hpp"
#include "refract/scene_tracer.hpp"
#include "refract/tuning.hpp"

namespace py = pybind11;
using namespace refract;

namespace {

// ---- Exceptions ----

struct PyErrors {
  py::object error, argument, opencl, build, unsupported, host_memory;
};
PyErrors& errors() {
  static PyErrors* e = new PyErrors;  // lives as long as the interpreter (never destroyed)
  return *e;
}

py::object new_exception(py::module_& m, const char* name, py::tuple bases, const char* doc) {
  PyObject* t = PyErr_NewExceptionWithDoc((std::string("refract.") + name).c_str(), doc,
                                          bases.ptr(), nullptr);
  if (!t) throw py::error_already_set();
  py::object type = py::reinterpret_steal<py::object>(t);
  m.attr(name) = type;
  return type;
}

void raise(const py::object& type, const std::string& message,
           std::initializer_list<std::pair<const char*, py::object>> attributes = {}) {
  py::object instance = type(message);
  for (const auto& [name, value] : attributes) instance.attr(name) = value;
  PyErr_SetObject(type.ptr(), instance.ptr());
}

void register_exceptions(py::module_& m) {
  PyErrors& e = errors();
  py::object builtins = py::module_::import("builtins");
  e.error = new_exception(m, "Error", py::make_tuple(builtins.attr("Exception")),
                          "Base of every error refract raises.");
  e.argument = new_exception(
      m, "ArgumentError", py::make_tuple(e.error, builtins.attr("ValueError")),
      "An argument was rejected before anything ran; the message names it and says why.");
  e.unsupported = new_exception(
      m, "UnsupportedError", py::make_tuple(e.error, builtins.attr("RuntimeError")),
      "The device cannot do what was asked (no fp64 for a double tier, no OpenCL platform).");
  e.host_memory = new_exception(
      m, "HostMemoryError", py::make_tuple(e.error, builtins.attr("MemoryError")),
      "Too little host memory for a batch under a limit of the process (ulimit -v, ulimit -d, a "
      "cgroup's memory.max), found before allocating it; the message gives the figures.");
  e.opencl =
      new_exception(m, "OpenCLError", py::make_tuple(e.error, builtins.attr("RuntimeError")),
                    "An OpenCL call failed: .code (int), .code_name ('CL_INVALID_VALUE'), .call.");
  e.build = new_exception(m, "BuildError", py::make_tuple(e.opencl),
                          "A program failed to build: .log, .options, .device.");
  py::register_exception_translator([](std::exception_ptr p) {
    if (!p) return;
    PyErrors& e = errors();
    try {
      std::rethrow_exception(p);
    } catch (const BuildError& x) {
      raise(e.build, x.what(),
            {{"code", py::int_(x.code())},
             {"code_name", py::str(std::string(x.code_name()))},
             {"call", py::str(x.call())},
             {"log", py::str(x.log())},
             {"options", py::str(x.options())},
             {"device", py::str(x.device())}});
    } catch (const OpenCLError& x) {
      raise(e.opencl, x.what(),
            {{"code", py::int_(x.code())},
             {"code_name", py::str(std::string(x.code_name()))},
             {"call", py::str(x.call())}});
    } catch (const ArgumentError& x) {
      raise(e.argument, x.what());
    } catch (const UnsupportedError& x) {
      raise(e.unsupported, x.what());
    } catch (const HostMemoryError& x) {
      raise(e.host_memory, x.what());
    } catch (const Error& x) {
      raise(e.error, x.what());
    } catch (const cl::Error& x) {
      raise(e.opencl, std::string(x.what()) + ": " + cl_error_name(x.err()),
            {{"code", py::int_(x.err())},
             {"code_name", py::str(cl_error_name(x.err()))},
             {"call", py::str(x.what())}});
    }
  });
}

// ---- Options ----

template <class E, class Parse, class Name>
E parse_option(const std::string& given, const char* argument, Parse parse, Name name,
               std::initializer_list<E> values) {
  if (std::optional<E> v = parse(given)) return *v;
  std::string valid;
  for (E v : values) {
    if (!valid.empty()) valid += ", ";
    valid += name(v);
  }
  throw ArgumentError(std::string(argument) + "='" + given + "': expected one of " + valid);
}

TraceOptions trace_options(const std::string& method, const std::string& form,
                           const std::string& precision, int rays_per_item) {
  TraceOptions o;
  o.method =
      parse_option<Method>(method, "method", parse_method, [](Method m) { return to_string(m); },
                           {Method::heckbert, Method::whitted, Method::other});
  o.form = parse_option<Form>(form, "form", parse_form, [](Form f) { return to_string(f); },
                              {Form::textbook, Form::stable});
  o.precision = parse_option<Precision>(
      precision, "precision", parse_precision, [](Precision p) { return to_string(p); },
      {Precision::float_fast, Precision::float32, Precision::float_correct, Precision::mixed,
       Precision::float64});
  o.rays_per_item = rays_per_item;
  return o;
}

// ---- Arrays ----

/// Dtypes compared by kind and size, not identity: arrays that crossed a pickle (Dask) carry
/// dtype objects of their own.
bool same_dtype(const py::dtype& a, const py::dtype& b) {
  return a.kind() == b.kind() && a.itemsize() == b.itemsize() && a.attr("isnative").cast<bool>();
}

py::dtype dtype_of(ElementType t) {
  switch (t) {
    case ElementType::f32:
      return py::dtype::of<float>();
    case ElementType::f64:
      return py::dtype::of<double>();
    case ElementType::u8:
      return py::dtype::of<std::uint8_t>();
    case ElementType::i32:
      return py::dtype::of<std::int32_t>();
    case ElementType::u16:
      return py::dtype::of<std::uint16_t>();
    case ElementType::u32:
      return py::dtype::of<std::uint32_t>();
  }
  return py::dtype::of<float>();
}

std::string type_name(const py::handle& h) {
  return py::str(py::type::handle_of(h).attr("__name__"));
}

std::string shape_text(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t k = 0; k < a.ndim(); ++k)
    s += (k ? ", " : "") + std::to_string(a.shape(k)) + (a.ndim() == 1 ? "," : "");
  return s + ")";
}
std::string describe(const py::array& a) {
  return shape_text(a) + " " + std::string(py::str(a.dtype()));
}

/// How a direction array lies: packed (n,3), xyzw (n,4), planar (3,n). (3,3) and (3,4) are
/// rows, as the CLI reads them.
struct Directions {
  Layout layout;
  std::size_t count;
};
Directions directions_of(const py::array& a, const char* name) {
  if (a.ndim() == 2 && (a.shape(1) == 3 || a.shape(1) == 4))
    return {a.shape(1) == 3 ? Layout::packed : Layout::xyzw, std::size_t(a.shape(0))};
  if (a.ndim() == 2 && a.shape(0) == 3) return {Layout::planar, std::size_t(a.shape(1))};
  throw ArgumentError(std::string(name) + " is " + describe(a) +
                      ": directions are (n,3) rows (packed), (n,4) rows (xyzw, w ignored) or "
                      "(3,n) planes (planar)");
}

/// The checks every array the kernel reads or writes in place passes: a NumPy array of the
/// expected type, C-contiguous, aligned (and writable for outputs).
py::array checked_array(const py::handle& h, const std::string& name, ElementType want,
                        bool writable) {
  if (!py::isinstance<py::array>(h))
    throw ArgumentError(name + " is a " + type_name(h) + ", not a NumPy array");
  py::array a = py::reinterpret_borrow<py::array>(h);
  const py::dtype d = a.dtype();
  if (!same_dtype(d, dtype_of(want)))
    throw ArgumentError(name + " is " + describe(a) + "; expected " +
                        std::string(py::str(dtype_of(want))));
  if (!(a.flags() & py::array::c_style))
    throw ArgumentError(name + " is " + describe(a) +
                        " but not C-contiguous (a view with strides); pass "
                        "numpy.ascontiguousarray(" +
                        name + ")");
  if (!(a.flags() & py::detail::npy_api::NPY_ARRAY_ALIGNED_))
    throw ArgumentError(name + " is not aligned to its element size");
  if (writable && !a.writeable()) throw ArgumentError(name + " is read-only");
  return a;
}

/// An uninitialised array that Python owns, its data 64-byte aligned (the streaming stores'
/// condition, and whole cache lines per output). Large ones are 2 MiB aligned and advised to use
/// transparent huge pages, as NumPy does for its own large arrays: first touch of fresh memory
/// (the kernel's stores) then takes 1/512 of the page faults.
py::array aligned_array(ElementType type, std::vector<py::ssize_t> shape) {
  std::size_t count = 1;
  for (py::ssize_t s : shape) count *= std::size_t(s);
  constexpr std::size_t huge = std::size_t{2} << 20;
  const std::size_t want = count * size_of(type);
  const std::size_t alignment = want >= 2 * huge ? huge : 64;
  const std::size_t bytes = std::max(alignment, (want + alignment - 1) / alignment * alignment);
  void* data = std::aligned_alloc(alignment, bytes);
  if (!data) throw std::bad_alloc();
#ifdef MADV_HUGEPAGE
  if (alignment == huge) madvise(data, bytes, MADV_HUGEPAGE);  // advice only: errors ignored
#endif
  py::capsule owner(data, [](void* p) { std::free(p); });
  return py::array(dtype_of(type), shape, {}, data, owner);
}

std::vector<py::ssize_t> vector_shape(Layout l, std::size_t n) {
  if (l == Layout::planar) return {3, py::ssize_t(n)};
  return {py::ssize_t(n), py::ssize_t(values_per_ray(l))};
}

/// The arrays of one trace: inputs borrowed, outputs the caller's or new, all kept alive while
/// the kernel uses them.
struct Batch {
  HostBatch host;
  std::vector<py::array> keep;
  py::dict results;
};

/// Reads incident/normal and the per-ray scalar inputs (`per_ray`: input name -> array or None),
/// checks every array against the layout and the tier's storage, and makes the outputs. Nothing
/// is written before every check has passed.
Batch make_batch(const py::handle& incident, const py::handle& normal, const py::dict& per_ray,
                 Precision precision, const Outputs& outputs, const py::handle& out) {
  Batch b;
  if (!py::isinstance<py::array>(incident))
    throw ArgumentError("incident is a " + type_name(incident) + ", not a NumPy array");
  if (!py::isinstance<py::array>(normal))
    throw ArgumentError("normal is a " + type_name(normal) + ", not a NumPy array");
  const Directions di = directions_of(py::reinterpret_borrow<py::array>(incident), "incident");
  const Directions dn = directions_of(py::reinterpret_borrow<py::array>(normal), "normal");
  if (di.layout != dn.layout)
    throw ArgumentError("incident is " + std::string(to_string(di.layout)) + " but normal is " +
                        std::string(to_string(dn.layout)) + ": give both in one layout");
  if (di.count != dn.count)
    throw ArgumentError("incident holds " + std::to_string(di.count) + " rays but normal " +
                        std::to_string(dn.count) +
                        ": every ray needs one incident direction and one normal");
  const Layout layout = di.layout;
  const std::size_t n = di.count;
  const ElementType vec = vector_element(layout, precision),
                    scalar = scalar_element(layout, precision);
  const std::string tier = " (precision '" + std::string(to_string(precision)) + "' stores " +
                           std::string(py::str(dtype_of(vec))) + ")";
  auto set_input = [&](Input id, const py::handle& h, ElementType type, std::size_t values) {
    const char* name = info(id).name.data();
    py::array a;
    try {
      a = checked_array(h, name, type, false);
    } catch (const ArgumentError& e) {
      throw ArgumentError(e.what() + (info(id).kind == ElementKind::vector ? tier : ""));
    }
    if (std::size_t(a.size()) != values)
      throw ArgumentError(std::string(name) + " is " + describe(a) + "; " + std::to_string(n) +
                          " rays need " + std::to_string(values) + " values");
    b.keep.push_back(a);
    ConstHostArray& h_in = b.host[id];
    h_in.data = a.data();
    h_in.size = values;
    h_in.type = type;
  };
  const std::size_t vector_values = values_per_ray(layout) * n;
  set_input(Input::incident, incident, vec, vector_values);
  set_input(Input::normal, normal, vec, vector_values);
  // The per-ray scalars (wavelength, interface_index, path_length, stokes_s0..s3), by their
  // table names: the tracer then says which of them its scene needs.
  for (auto [key, value] : per_ray) {
    if (value.is_none()) continue;
    const std::string name = py::str(key);
    const ElementInfo<Input>* row = nullptr;
    for (const auto& r : input_table)
      if (r.name == name && r.kind != ElementKind::vector) row = &r;
    if (!row) throw ArgumentError("'" + name + "' is no per-ray input");
    if (py::isinstance<py::array>(value) && py::reinterpret_borrow<py::array>(value).ndim() != 1)
      throw ArgumentError(name + " is " + describe(py::reinterpret_borrow<py::array>(value)) +
                          "; expected (n,), one value per ray");
    set_input(row->id, value, row->id == Input::interface_index ? ElementType::i32 : scalar, n);
  }

  py::dict given;
  if (!out.is_none()) {
    if (!py::isinstance<py::dict>(out))
      throw ArgumentError("out must be a dict of output name -> NumPy array");
    given = py::reinterpret_borrow<py::dict>(out);
    for (auto [key, value] : given) {
      const std::string name = py::str(key);
      const std::optional<Output> o = parse_output(name);
      if (!o)
        throw ArgumentError("out['" + name + "']: no such output (the outputs are " +
                            std::string(output_names_list()) + ")");
      if (!outputs.has(*o))
        throw ArgumentError("out['" + name + "'] is given but '" + name +
                            "' is not among the outputs traced");
    }
  }
  // Every check first, then the new arrays: out= arrays are not touched by a rejected call.
  std::vector<std::pair<Output, std::optional<py::array>>> made;
  for (const auto& row : output_table) {
    if (!outputs.has(row.id)) continue;
    const ElementType type = row.kind == ElementKind::vector   ? vec
                             : row.kind == ElementKind::scalar ? scalar
                                                               : ElementType::u8;
    const std::vector<py::ssize_t> shape = row.kind == ElementKind::vector
                                               ? vector_shape(layout, n)
                                               : std::vector<py::ssize_t>{py::ssize_t(n)};
    const std::string key(row.name);
    std::optional<py::array> a;
    if (given.contains(key.c_str())) {
      const std::string name = "out['" + key + "']";
      a = checked_array(given[key.c_str()], name, type, true);
      bool same_shape = a->ndim() == py::ssize_t(shape.size());
      for (std::size_t k = 0; same_shape && k < shape.size(); ++k)
        same_shape = a->shape(k) == shape[k];
      if (!same_shape) {
        std::string want = "(";
        for (std::size_t k = 0; k < shape.size(); ++k)
          want += (k ? ", " : "") + std::to_string(shape[k]) + (shape.size() == 1 ? "," : "");
        throw ArgumentError(name + " is " + describe(*a) + "; " + std::to_string(n) +
                            " rays in layout '" + std::string(to_string(layout)) + "' need " +
                            want + ")");
      }
    }
    made.emplace_back(row.id, a);
  }
  for (auto& [id, given_array] : made) {
    const ElementInfo<Output>& row = info(id);
    const ElementType type = row.kind == ElementKind::vector   ? vec
                             : row.kind == ElementKind::scalar ? scalar
                                                               : ElementType::u8;
    py::array a;
    if (given_array) {
      a = *given_array;
    } else {
      a = aligned_array(type, row.kind == ElementKind::vector
                                  ? vector_shape(layout, n)
                                  : std::vector<py::ssize_t>{py::ssize_t(n)});
    }
    HostArray& h = b.host[id];
    h.data = a.mutable_data();
    h.size = std::size_t(a.size());
    h.type = type;
    b.keep.push_back(a);
    b.results[py::str(std::string(row.name))] = a;
  }
  b.host.layout = layout;
  b.host.count = n;
  b.host.plane_stride = layout == Layout::planar ? n : 0;
  return b;
}

Outputs outputs_from(const std::vector<std::string>& names) {
  Outputs o = Outputs::none();
  for (const std::string& name : names) {
    const std::optional<Output> v = parse_output(name);
    if (!v)
      throw ArgumentError("outputs: '" + name + "' is no output (the outputs are " +
                          std::string(output_names_list()) + ")");
    if (o.has(*v)) throw ArgumentError("outputs: '" + name + "' is listed twice");
    o.set(*v);
  }
  return o;
}

// ---- Engine ----

struct PyEngine {
  std::shared_ptr<Engine> engine;
};

DeviceSelector selector_from(const std::optional<std::string>& platform,
                             const std::optional<std::string>& device,
                             const std::optional<std::string>& type) {
  if (!platform && !device && !type) return DeviceSelector::from_environment();
  DeviceSelector s;
  s.platform = platform;
  s.device = device;
  if (type) s.type = parse_device_type(*type, "type");
  return s;
}

// The library's device-information record (refract::device_record), field for field: the same
// names and values as `refract devices --json` and the "device_info" of the CLI's reports.
py::dict device_dict(const DeviceInfo& d) {
  py::dict r;
  for (const DeviceField& f : device_record(d))
    std::visit([&](const auto& v) { r[py::str(std::string(f.name))] = py::cast(v); }, f.value);
  return r;
}

py::dict trace(PyEngine& self, const py::handle& incident, const py::handle& normal, double eta1,
               double eta2, const std::string& method, const std::string& form,
               const std::string& precision, const std::vector<std::string>& outputs,
               const py::handle& out, int rays_per_item) {
  const TraceOptions o = trace_options(method, form, precision, rays_per_item);
  Batch b = make_batch(incident, normal, py::dict(), o.precision, outputs_from(outputs), out);
  {
    py::gil_scoped_release unlocked;
    self.engine->trace(b.host, eta1, eta2, EffectInputs{}, o);
  }
  return b.results;
}

// ---- Scenes ----

struct PyScene {
  scene::Scene scene;
  effects::Explained explained;
};

py::dict explain(const PyScene& s) {
  py::dict effects;
  for (const auto& [name, reason] : s.explained.reasons) {
    py::dict e;
    e["value"] = effects::value_of(s.explained.effects, name);
    e["reason"] = reason;
    effects[py::str(name)] = e;
  }
  return effects;
}

/// One interface between medium 1 (outside: N points into it) and medium 2 (inside), rays from
/// both sides: the scene the CLI's --material1/--material2 build. A medium is a catalogue name or
/// an index (a number).
PyScene interface_scene(const py::handle& material1, const py::handle& material2,
                        std::optional<std::pair<double, double>> wavelength_range,
                        const std::vector<std::string>& outputs,
                        const std::optional<std::string>& fresnel) {
  auto text = [](const py::handle& m) { return std::string(py::str(m)); };
  scene::Builder b("material1=" + text(material1) + " material2=" + text(material2));
  auto name_of = [&](const py::handle& m, const char* argument, const char* own_name) {
    if (py::isinstance<py::str>(m)) {
      const std::string name = m.cast<std::string>();
      if (materials::find_in_catalogue(name)) return name;
      throw ArgumentError(std::string(argument) + "='" + name + "': not a catalogue material (" +
                          materials::catalogue_names() +
                          "); give a name from the catalogue or a refractive index");
    }
    if (!py::isinstance<py::float_>(m) && !py::isinstance<py::int_>(m))
      throw ArgumentError(std::string(argument) + " must be a catalogue name or an index");
    const double n = m.cast<double>();
    if (!std::isfinite(n) || n <= 0)
      throw ArgumentError(std::string(argument) + "=" + text(m) +
                          ": a refractive index must be finite and positive");
    b.material(own_name, n);
    return std::string(own_name);
  };
  const std::string outside = name_of(material1, "material1", "medium1");
  const std::string inside = name_of(material2, "material2", "medium2");
  b.interface("interface", outside, inside);
  b.sides(scene::Scene::Sides::both);
  if (wavelength_range) b.wavelength_nm(wavelength_range->first, wavelength_range->second);
  for (const std::string& o : outputs) b.output(o);
  if (fresnel) {
    const std::optional<FresnelModel> f = parse_fresnel(*fresnel);
    if (!f || *f == FresnelModel::none)
      throw ArgumentError("fresnel='" + *fresnel + "': expected exact or schlick");
    b.fresnel(*f);
  }
  PyScene s{b.build(), {}};
  s.explained = effects::analyse(s.scene);
  return s;
}

py::dict trace_scene(PyEngine& self, const PyScene& s, const py::handle& incident,
                     const py::handle& normal, const py::dict& per_ray, const std::string& method,
                     const std::string& form, const std::string& precision, const py::handle& out,
                     int rays_per_item) {
  const TraceOptions o = trace_options(method, form, precision, rays_per_item);
  SceneTracer tracer(*self.engine, s.scene, s.explained, o);
  Batch b = make_batch(incident, normal, per_ray, o.precision, tracer.outputs(), out);
  {
    py::gil_scoped_release unlocked;
    tracer.trace(b.host);
  }
  return b.results;
}

// ---- The accuracy report (`refract accuracy`) ----

/// The CLI's largest --rays-per-batch (2^24): beyond it the batch's arrays cannot be allocated.
constexpr std::size_t max_accuracy_rays_per_batch = std::size_t{1} << 24;

/// One row as `refract accuracy --json` writes it: the same keys and the same figures.
py::dict accuracy_row(const accuracy::Row& r) {
  const metrics::BatchStats& s = r.stats;
  py::dict d;
  d["method"] = std::string(to_string(r.variant.method));
  d["form"] = std::string(to_string(r.variant.form));
  d["precision"] = std::string(to_string(r.variant.precision));
  d["family"] = r.family;
  d["supported"] = r.supported;
  d["epsilon"] = s.epsilon;
  d["rays"] = s.count;
  d["refracted"] = s.refracted;
  d["max_angle_error_eps"] = s.max_angle_error_eps;
  d["mean_angle_error_eps"] = s.mean_angle_error_eps();
  d["max_snell_residual_eps"] = s.max_snell_residual_eps;
  d["max_kappa_normalised_error"] = s.max_conditioned_error;
  d["max_unit_error_eps"] = s.max_unit_error_eps;
  d["nan_count"] = s.nan_count;
  d["tir_misclassified"] = s.tir_misclassified;
  d["tir_band_rays"] = s.band_rays;
  d["invalid_mismatches"] = s.invalid_mismatches;
  d["side_errors"] = s.side_errors;
  d["bound_kappa_normalised"] = accuracy::conditioned_bound(r.variant);
  d["note"] = r.note;
  return d;
}

/// accuracy::run over the variants the lists select (empty: all), with the CLI's checks.
/// A tuning for Python: (where it comes from, the tuning as the cache file holds it: JSON text,
/// which Python parses).
py::tuple tuning_for_python(PyEngine& e, const Tuning& t) {
  return py::make_tuple(t.source, tuning_to_json(t, &e.engine->device()));
}

/// Engine.tune: the tuner over the families the names give (empty: TuneOptions' defaults), and
/// the tuning it keeps.
py::tuple run_tune(PyEngine& self, const std::vector<std::string>& methods,
                   const std::vector<std::string>& forms,
                   const std::vector<std::string>& precisions,
                   const std::vector<std::string>& layouts, int rounds, std::size_t cache_rays,
                   std::size_t memory_rays) {
  TuneOptions o;
  if (!methods.empty()) o.methods.clear();
  for (const std::string& m : methods)
    o.methods.push_back(trace_options(m, "stable", "float", 0).method);
  if (!forms.empty()) o.forms.clear();
  for (const std::string& f : forms)
    o.forms.push_back(trace_options("heckbert", f, "float", 0).form);
  if (!precisions.empty()) o.precisions.clear();
  for (const std::string& q : precisions)
    o.precisions.push_back(trace_options("heckbert", "stable", q, 0).precision);
  if (!layouts.empty()) o.layouts.clear();
  for (const std::string& l : layouts) {
    const std::optional<Layout> layout = parse_layout(l);
    if (!layout) {
      std::string valid;
      for (const LayoutInfo& row : layout_table)
        valid += (valid.empty() ? "" : ", ") + std::string(row.name);
      throw ArgumentError("layouts: '" + l + "' is no layout (the layouts are " + valid + ")");
    }
    o.layouts.push_back(*layout);
  }
  o.rounds = rounds;
  o.cache_rays = cache_rays;
  o.memory_rays = memory_rays;
  const Tuning* t = nullptr;
  {
    py::gil_scoped_release unlocked;
    t = &self.engine->tune(o);
  }
  return tuning_for_python(self, *t);
}

py::list run_accuracy(PyEngine& self, const std::vector<std::string>& methods,
                      const std::vector<std::string>& forms,
                      const std::vector<std::string>& precisions,
                      const std::vector<std::string>& families, std::size_t rays_per_batch,
                      std::uint64_t seed) {
  std::vector<std::string> known = hard_cases::family_names();
  known.push_back("standard");
  for (const std::string& f : families)
    if (std::find(known.begin(), known.end(), f) == known.end()) {
      std::string list;
      for (const std::string& k : known) list += (list.empty() ? "" : ", ") + k;
      throw ArgumentError("families: '" + f + "' is no hard-case family (the families are " + list +
                          ")");
    }
  if (rays_per_batch == 0) throw ArgumentError("rays_per_batch must be at least 1");
  if (rays_per_batch > max_accuracy_rays_per_batch)
    throw ArgumentError("rays_per_batch=" + std::to_string(rays_per_batch) +
                        ": at most 16777216 (2^24) rays per batch");
  std::vector<Method> ms;
  std::vector<Form> fs;
  std::vector<Precision> ps;
  for (const std::string& m : methods) ms.push_back(trace_options(m, "stable", "float", 0).method);
  for (const std::string& f : forms) fs.push_back(trace_options("heckbert", f, "float", 0).form);
  for (const std::string& p : precisions)
    ps.push_back(trace_options("heckbert", "stable", p, 0).precision);
  auto in = [](const auto& list, auto x) {
    return list.empty() || std::find(list.begin(), list.end(), x) != list.end();
  };
  std::vector<accuracy::Variant> variants;
  for (const accuracy::Variant& v : accuracy::all_variants())
    if (in(ms, v.method) && in(fs, v.form) && in(ps, v.precision)) variants.push_back(v);
  accuracy::Options o;
  o.rays_per_batch = rays_per_batch;
  o.seed = seed;
  o.families = families;
  std::vector<accuracy::Row> rows;
  {
    py::gil_scoped_release unlocked;
    rows = accuracy::run(*self.engine, variants, o);
  }
  py::list r;
  for (const accuracy::Row& row : rows) r.append(accuracy_row(row));
  return r;
}

// ---- pyopencl interop: device buffers by their cl_mem handles ----

/// Enqueues a trace of device-resident rays. `buffers` maps input and output names to
/// (cl_mem as int, offset in rays); returns the kernel's cl_event (retained once for the caller,
/// who wraps it without retaining again).
std::uintptr_t enqueue_device(PyEngine& self, const std::string& layout_name, std::size_t count,
                              std::size_t plane_stride, const py::dict& buffers, double eta1,
                              double eta2, const std::string& method, const std::string& form,
                              const std::string& precision,
                              const std::vector<std::uintptr_t>& wait_for,
                              std::optional<std::uintptr_t> queue, int rays_per_item) {
  const TraceOptions o = trace_options(method, form, precision, rays_per_item);
  const std::optional<Layout> layout = parse_layout(layout_name);
  if (!layout) throw ArgumentError("layout='" + layout_name + "': no such layout");
  DeviceBatch b;
  b.layout = *layout;
  b.count = count;
  b.plane_stride = plane_stride;
  for (auto [key, value] : buffers) {
    const std::string name = py::str(key);
    const auto pair = value.cast<std::pair<std::uintptr_t, std::size_t>>();
    BufferView view{cl::Buffer(reinterpret_cast<cl_mem>(pair.first), true), pair.second};
    bool found = false;
    for (const auto& row : input_table)
      if (row.name == name) b[row.id] = view, found = true;
    if (const std::optional<Output> out = parse_output(name)) b[*out] = view, found = true;
    if (!found) throw ArgumentError("'" + name + "' is neither an input nor an output");
  }
  std::vector<cl::Event> events;
  for (std::uintptr_t e : wait_for) events.emplace_back(reinterpret_cast<cl_event>(e), true);
  cl::Event done;
  {
    py::gil_scoped_release unlocked;
    if (queue) {
      const cl::CommandQueue q(reinterpret_cast<cl_command_queue>(*queue), true);
      done = self.engine->enqueue_trace_on(q, b, EffectInputs{}, eta1, eta2, o, events);
    } else {
      done = self.engine->enqueue_trace(b, eta1, eta2, o, events);
    }
  }
  clRetainEvent(done());
  return reinterpret_cast<std::uintptr_t>(done());
}

}  // namespace

PYBIND11_MODULE(_refract, m) {
  m.doc() = "refract's C++ engine (use the refract package, not this module).";
  register_exceptions(m);

  py::list outputs;
  for (const auto& row : output_table) {
    const char* kind = row.kind == ElementKind::vector   ? "vector"
                       : row.kind == ElementKind::scalar ? "scalar"
                                                         : "byte";
    outputs.append(py::make_tuple(std::string(row.name), kind, row.default_on));
  }
  m.attr("OUTPUT_TABLE") = py::tuple(outputs);
  py::list inputs;
  for (const auto& row : input_table) inputs.append(std::string(row.name));
  m.attr("INPUT_NAMES") = py::tuple(inputs);

  m.def("device_functions_source", [] { return device_functions_source(); });

  m.def("devices", [] {
    py::list r;
    const std::vector<DeviceInfo> all = list_devices();
    const std::size_t chosen = default_device_index(all);
    for (std::size_t k = 0; k < all.size(); ++k) {
      py::dict d = device_dict(all[k]);
      d["library_default"] = k == chosen;
      r.append(d);
    }
    return r;
  });

  py::class_<PyEngine>(m, "Engine")
      .def(py::init([](std::optional<std::string> platform, std::optional<std::string> device,
                       std::optional<std::string> type) {
             DeviceSelector s = selector_from(platform, device, type);
             std::shared_ptr<Engine> e;
             {
               py::gil_scoped_release unlocked;
               e = std::make_shared<Engine>(s);
             }
             return PyEngine{std::move(e)};
           }),
           py::arg("platform") = py::none(), py::arg("device") = py::none(),
           py::arg("type") = py::none())
      .def_static(
          "_from_cl",
          [](std::uintptr_t context, std::uintptr_t queue) {
            return PyEngine{std::make_shared<Engine>(reinterpret_cast<cl_context>(context),
                                                     reinterpret_cast<cl_command_queue>(queue))};
          },
          py::arg("context"), py::arg("queue"))
      .def_property_readonly("device",
                             [](const PyEngine& e) { return device_dict(e.engine->device()); })
      .def_property_readonly(
          "_context_ptr",
          [](const PyEngine& e) { return reinterpret_cast<std::uintptr_t>(e.engine->context()()); })
      .def_property_readonly(
          "_queue_ptr",
          [](const PyEngine& e) { return reinterpret_cast<std::uintptr_t>(e.engine->queue()()); })
      .def_property(
          "zero_copy", [](const PyEngine& e) { return e.engine->zero_copy(); },
          [](PyEngine& e, bool on) { e.engine->set_zero_copy(on); })
      .def("transfer_stats",
           [](const PyEngine& e) {
             const TransferStats s = e.engine->transfer_stats();
             py::dict d;
             d["bytes_uploaded"] = s.bytes_uploaded;
             d["bytes_read_back"] = s.bytes_read_back;
             d["buffers_in_place"] = s.buffers_in_place;
             return d;
           })
      .def("build_stats",
           [](const PyEngine& e) {
             const BuildStats s = e.engine->build_stats();
             py::dict d;
             d["programs_built"] = s.programs_built;
             d["cache_hits"] = s.cache_hits;
             d["build_seconds"] = s.build_seconds;
             return d;
           })
      .def("_set_max_rays_per_launch",
           [](PyEngine& e, std::size_t rays) { e.engine->set_max_rays_per_launch(rays); })
      .def("_trace", &trace, py::arg("incident"), py::arg("normal"), py::arg("eta1"),
           py::arg("eta2"), py::arg("method"), py::arg("form"), py::arg("precision"),
           py::arg("outputs"), py::arg("out"), py::arg("rays_per_item"))
      .def("_trace_scene", &trace_scene, py::arg("scene"), py::arg("incident"), py::arg("normal"),
           py::arg("per_ray"), py::arg("method"), py::arg("form"), py::arg("precision"),
           py::arg("out"), py::arg("rays_per_item"))
      .def("_enqueue_device", &enqueue_device)
      .def_property_readonly("_tuning",
                             [](PyEngine& e) {
                               const Tuning* t = nullptr;
                               {
                                 py::gil_scoped_release unlocked;
                                 t = &e.engine->tuning();
                               }
                               return tuning_for_python(e, *t);
                             })
      .def("_tune", &run_tune, py::arg("methods"), py::arg("forms"), py::arg("precisions"),
           py::arg("layouts"), py::arg("rounds"), py::arg("cache_rays"), py::arg("memory_rays"))
      .def("_accuracy", &run_accuracy, py::arg("methods"), py::arg("forms"), py::arg("precisions"),
           py::arg("families"), py::arg("rays_per_batch"), py::arg("seed"));

  py::class_<PyScene>(m, "_Scene")
      .def_static("parse_text",
                  [](const std::string& text, const std::string& source) {
                    PyScene s{scene::parse_text(text, source), {}};
                    s.explained = effects::analyse(s.scene);
                    return s;
                  })
      .def_static("parse_file",
                  [](const std::string& path) {
                    PyScene s{scene::parse_file(path), {}};
                    s.explained = effects::analyse(s.scene);
                    return s;
                  })
      .def_static("interface", &interface_scene)
      .def("explain", &explain)
      .def_property_readonly("source", [](const PyScene& s) { return s.scene.source; })
      .def_property_readonly("outputs",
                             [](const PyScene& s) {
                               std::vector<std::string> names;
                               for (const auto& row : output_table)
                                 if (s.explained.effects.outputs.has(row.id))
                                   names.emplace_back(row.name);
                               return names;
                             })
      .def_property_readonly("interfaces",
                             [](const PyScene& s) {
                               py::list r;
                               for (const scene::Interface& i : s.scene.interfaces)
                                 r.append(py::make_tuple(i.name, i.outside, i.inside));
                               return r;
                             })
      .def_property_readonly("wavelength_nm",
                             [](const PyScene& s) { return s.scene.wavelength_nm; })
      .def_property_readonly("materials", [](const PyScene& s) {
        std::vector<std::string> names;
        for (const auto& [name, m] : s.scene.materials) names.push_back(name);
        return names;
      });

  py::class_<materials::Material>(m, "Material")
      .def_readonly("name", &materials::Material::name)
      .def_readonly("min_nm", &materials::Material::min_nm)
      .def_readonly("max_nm", &materials::Material::max_nm)
      .def_readonly("source", &materials::Material::source)
      .def("index", &materials::Material::index, py::arg("wavelength_nm"),
           "The refractive index at a vacuum wavelength in nm (ArgumentError outside the "
           "material's range).")
      .def(
          "complex_index",
          [](const materials::Material& x, double nm) {
            const materials::ComplexIndex c = x.complex_index(nm);
            return std::complex<double>(c.n, c.k);
          },
          py::arg("wavelength_nm"),
          "A conductor's n + ik at a vacuum wavelength in nm, interpolated in its table as the "
          "kernels do (ArgumentError for a dielectric or outside the table).")
      .def("is_constant", &materials::Material::is_constant)
      .def("valid_at", &materials::Material::valid_at, py::arg("wavelength_nm"))
      .def_property_readonly("range", &materials::Material::range_text)
      .def("__repr__", [](const materials::Material& x) {
        return "refract.Material('" + x.name + "', " + x.range_text() + ")";
      });
  m.def("_catalogue", [] { return materials::catalogue(); });
  m.def("_material", [](const std::string& name) { return materials::from_catalogue(name); });
  m.def("_scene_material",
        [](const PyScene& s, const std::string& name) { return s.scene.material(name); });
  m.attr("D_LINE_NM") = materials::d_line_nm;
}
