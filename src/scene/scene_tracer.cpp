// refract: scenes -> effect sets -> specialised kernels (the kernel is kernels/trace.cl, launched
// by src/engine/launch.cpp; this file only chooses its configuration and prepares its tables,
// through the Engine's public API).
#include "refract/scene_tracer.hpp"

#include <algorithm>
#include <map>
#include <set>
#include <string>
#include <type_traits>

#include "refract/error.hpp"
#include "refract/index_table.hpp"

namespace refract {

SceneTracer::SceneTracer(Engine& engine, scene::Scene scene, const TraceOptions& options)
    : SceneTracer(engine, std::move(scene), std::nullopt, options, false) {}

SceneTracer::SceneTracer(Engine& engine, scene::Scene scene, effects::Explained analysis,
                         const TraceOptions& options)
    : SceneTracer(engine, std::move(scene), std::move(analysis), options, false) {}

SceneTracer SceneTracer::everything_on(Engine& engine, scene::Scene scene,
                                       const TraceOptions& options) {
  return SceneTracer(engine, std::move(scene), std::nullopt, options, true);
}

SceneTracer::SceneTracer(Engine& engine, scene::Scene scene,
                         std::optional<effects::Explained> analysis, const TraceOptions& options,
                         bool everything)
    : engine_(&engine), scene_(std::move(scene)), options_(options) {
  explained_ = analysis ? std::move(*analysis) : effects::analyse(scene_);
  effects::Effects fx = explained_.effects;
  if (everything) {
    fx.outputs = Outputs::all();
    // An output only an effect computes is on with that effect only: the effect's per-ray inputs
    // (a path length, a Stokes vector) are there only where the scene asks for it.
    for (const auto& row : output_table)
      if (const EffectInfo* e = effect_computing(row.id))
        fx.outputs.set(row.id, (effect_mask(fx) & bit(e->id)) != 0);
    fx.tir_handling = true;
    fx.fresnel = FresnelModel::exact;
    fx.per_ray_interfaces = fx.per_ray_interfaces || scene_.interfaces.size() > 1;
  }
  outputs_ = fx.outputs;

  effects_.tir_handling = fx.tir_handling;
  // A scene's "flag" is T = (0,0,0) with the status, which the analysis has put among the
  // outputs: for the kernel that is the zero policy.
  effects_.tir_policy = fx.tir_policy == TirPolicy::reflect ? TirPolicy::reflect : TirPolicy::zero;
  effects_.fresnel = fx.fresnel;
  needs_interface_index_ = fx.per_ray_interfaces;
  needs_wavelength_ = fx.needs_wavelength();
  copy_effects(effects_, fx);

  // The indices: one pair as arguments, a constant pair per interface, or per-ray dispersion
  // (src/scene/index_table.cpp, also what fuzz_scene_tracer exercises).
  scene::IndexTable indices = scene::index_table(scene_, fx.dispersion, fx.per_ray_interfaces);
  effects_.indices = indices.source;
  eta1_ = indices.eta1;
  eta2_ = indices.eta2;
  table_error_ = indices.max_error;
  std::vector<double>& table = indices.values;  // cl::Buffer takes a non-const host pointer
  const double fixed_nm = effects::fixed_wavelength_nm(scene_);
  const cl::Context& ctx = engine.context();
  auto upload = [&](const std::vector<double>& values) {
    if (needs_fp64(options_.precision))
      return cl::Buffer(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR,
                        values.size() * sizeof(double), const_cast<double*>(values.data()));
    std::vector<float> f(values.begin(), values.end());
    return cl::Buffer(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, f.size() * sizeof(float),
                      f.data());
  };
  if (!table.empty()) {
    effects_.interface_count = static_cast<std::uint32_t>(scene_.interfaces.size());
    effects_.interfaces = upload(table);
  }
  if (reads_effect_table(fx)) {
    effects_.effect_table = upload(effect_table(fixed_nm, fx.effect_wavelength));
    // The kernel bounds per-ray interface indices by interface_count.
    effects_.interface_count = static_cast<std::uint32_t>(scene_.interfaces.size());
  }
}

std::vector<double> SceneTracer::effect_table(double fixed_nm, bool per_wavelength) const {
  // The layout of kernels/effect_tables.cl: a header, one record per interface, then the rows
  // the records point at; the values of the header and of a record are named in
  // <refract/effects.h>, for the kernel too.
  constexpr std::size_t kEffectHeader = REFRACT_EFFECT_HEADER,
                        kEffectRecord = REFRACT_EFFECT_RECORD;
  const double lo = per_wavelength ? scene_.wavelength_nm->first : fixed_nm;
  const double hi = per_wavelength ? scene_.wavelength_nm->second : fixed_nm;
  std::vector<double> t(kEffectHeader + kEffectRecord * scene_.interfaces.size(), 0.0);
  t[REFRACT_HEADER_LO_NM] = lo;
  t[REFRACT_HEADER_HI_NM] = hi;
  // The record of interface k, value `field`: an index, since rows appended move the table.
  auto at = [&](std::size_t k, refract_effect_record field) -> double& {
    return t[kEffectHeader + kEffectRecord * k + field];
  };
  for (std::size_t k = 0; k < scene_.interfaces.size(); ++k) {
    const scene::Interface& i = scene_.interfaces[k];
    auto absorption = [&](const materials::Material& m, refract_effect_record alpha,
                          refract_effect_record kappa) {
      // At one wavelength kappa's share is folded into alpha: no wavelength is read.
      at(k, alpha) = per_wavelength ? m.absorption.per_mm : m.absorption.alpha_per_mm(fixed_nm);
      at(k, kappa) = per_wavelength ? m.absorption.kappa : 0.0;
    };
    absorption(scene_.material(i.outside), REFRACT_RECORD_ALPHA_OUTSIDE,
               REFRACT_RECORD_KAPPA_OUTSIDE);
    if (!i.coating.empty()) {
      // Layers from the outside in, as kernels/effect_tables.cl reads them: thickness; n as a
      // formula; kappa = kappa_0 + kappa_per_nm lambda (alpha lambda / (4 pi), lambda in mm, is
      // the extinction that gives alpha); a metal's rows (where and how many). At one
      // wavelength: a constant n and kappa.
      at(k, REFRACT_RECORD_FILM_LAYERS) = static_cast<double>(i.coating.size());
      at(k, REFRACT_RECORD_FILM_AT) = static_cast<double>(t.size());
      std::vector<std::pair<std::size_t, const materials::Material*>> rows;  // metals' row slots
      for (const scene::Layer& l : i.coating) {
        const materials::Material& m = scene_.material(l.material);
        t.push_back(l.thickness_nm);
        const bool tabulated = m.is_conductor() && per_wavelength && !m.is_constant();
        materials::DispersionFormula formula = materials::constant("", 1.0).formula;
        double kappa = 0, kappa_per_nm = 0;
        if (m.is_conductor()) {
          if (!tabulated) {
            const materials::ComplexIndex c = m.complex_index(fixed_nm);
            formula = materials::constant("", c.n).formula;
            kappa = c.k;
          }
        } else {
          formula = per_wavelength ? m.formula : materials::constant("", m.index(fixed_nm)).formula;
          kappa = per_wavelength ? m.absorption.kappa : m.absorption.kappa_at(fixed_nm);
          kappa_per_nm = per_wavelength ? m.absorption.kappa_per_nm() : 0;
        }
        scene::append_formula(t, formula);
        t.insert(t.end(), {kappa, kappa_per_nm, 0.0, 0.0});
        if (tabulated) rows.emplace_back(t.size() - 2, &m);
      }
      for (const auto& [slot, m] : rows) {
        t[slot] = static_cast<double>(m->nk_nm.size());
        t[slot + 1] = static_cast<double>(t.size());
        for (const std::vector<double>* column : {&m->nk_nm, &m->nk_n, &m->nk_k})
          t.insert(t.end(), column->begin(), column->end());
      }
    }
    const materials::Material& in = scene_.material(i.inside);
    if (!in.is_conductor()) {
      absorption(in, REFRACT_RECORD_ALPHA_INSIDE, REFRACT_RECORD_KAPPA_INSIDE);
      continue;
    }
    std::vector<double> nm = in.nk_nm, n = in.nk_n, kk = in.nk_k;
    if (!per_wavelength || in.is_constant()) {
      const materials::ComplexIndex c = in.complex_index(fixed_nm);
      nm = {fixed_nm}, n = {c.n}, kk = {c.k};
    }
    at(k, REFRACT_RECORD_CONDUCTOR_ROWS) = static_cast<double>(nm.size());
    at(k, REFRACT_RECORD_CONDUCTOR_AT) = static_cast<double>(t.size());
    for (const std::vector<double>* column : {&nm, &n, &kk})
      t.insert(t.end(), column->begin(), column->end());
  }
  return t;
}

KernelConfig SceneTracer::config() const {
  return engine_->config_for(options_, Layout::packed, outputs_, effects_, inputs());
}

void SceneTracer::warm_up() {
  engine_->program(config());
}

std::optional<std::pair<double, double>> SceneTracer::fixed_indices() const {
  if (effects_.indices != IndexSource::arguments) return std::nullopt;
  if (needs_fp64(options_.precision)) return std::pair{eta1_, eta2_};
  return std::pair<double, double>{static_cast<float>(eta1_), static_cast<float>(eta2_)};
}

PerInput<bool> SceneTracer::inputs() const {
  PerInput<bool> read =
      inputs_read(effects_.indices, needs_interface_index_, effect_mask(effects_));
  read.wavelength = read.wavelength || needs_wavelength_;
  return read;
}

void SceneTracer::check_inputs(const PerInput<bool>& given, bool rays) const {
  const PerInput<bool> wanted = inputs();
  for (const auto& row : input_table) {
    if (row.default_on) continue;
    // Why the scene reads it: dispersion or several interfaces, else the effect that reads it.
    std::string name(row.name), why;
    if (row.id == Input::wavelength) {
      name = "wavelength_nm";
      why = "has dispersive materials and rays that carry a wavelength";
    } else if (row.id == Input::interface_index) {
      why = "has several interfaces";
    } else if (const EffectInfo* e = effect_reading(~std::uint32_t{0}, row.id)) {
      why = e->why;
    }
    if (wanted[row.id] && !given[row.id] && rays)
      throw ArgumentError(name + " is missing: scene '" + scene_.source + "' " + why);
    if (!wanted[row.id] && given[row.id])
      throw ArgumentError(
          name + " was given but scene '" + scene_.source + "' " +
          (why.find("asks") != std::string::npos ? "does not ask for it" : "does not use it"));
  }
}

void SceneTracer::check_present(const PerInput<bool>& inputs, const Outputs& outputs,
                                std::size_t n) const {
  check_inputs(inputs, n > 0);
  for (const auto& row : output_table) {
    if (outputs_.has(row.id) && !outputs.has(row.id) && n > 0)
      throw ArgumentError(std::string(row.name) + " is missing: scene '" + scene_.source +
                          "' asks for it");
    if (!outputs_.has(row.id) && outputs.has(row.id))
      throw ArgumentError(std::string(row.name) + " was given but scene '" + scene_.source +
                          "' does not ask for it");
  }
}

void SceneTracer::trace(const HostBatch& batch) {
  PerInput<bool> inputs;
  for (const auto& row : input_table) inputs[row.id] = !batch[row.id].empty();
  Outputs outputs = Outputs::none();
  for (const auto& row : output_table) outputs.set(row.id, !batch[row.id].empty());
  check_present(inputs, outputs, batch.count);
  if (batch.count == 0) {
    (void)config();  // refuses what a batch would refuse (options, a tier the device lacks)
    return;
  }
  engine_->trace(batch, eta1_, eta2_, effects_, options_);
}

namespace {
template <class Real>
HostBatch packed_scene_batch(const SceneRays<Real>& rays, const SceneResults<Real>& out,
                             std::size_t n, const scene::Scene& scene) {
  if (rays.incident.size() % 3 != 0)
    throw ArgumentError("incident holds " + std::to_string(rays.incident.size()) +
                        " values; packed xyz rays need a multiple of 3");
  auto one_per_ray = [&](std::size_t size, const char* name) {
    if (size != 0 && size != n)
      throw ArgumentError(std::string(name) + " holds " + std::to_string(size) + " values but " +
                          std::to_string(n) + " rays are traced through scene '" + scene.source +
                          "': it needs one per ray");
  };
  one_per_ray(rays.wavelength_nm.size(), "wavelength_nm");
  one_per_ray(rays.interface_index.size(), "interface_index");
  one_per_ray(rays.path_length_mm.size(), "path_length_mm");
  one_per_ray(rays.stokes_s0.size(), "stokes_s0");
  one_per_ray(rays.stokes_s1.size(), "stokes_s1");
  one_per_ray(rays.stokes_s2.size(), "stokes_s2");
  one_per_ray(rays.stokes_s3.size(), "stokes_s3");
  if (rays.normal.size() != rays.incident.size())
    throw ArgumentError("normal holds " + std::to_string(rays.normal.size()) +
                        " values but incident " + std::to_string(rays.incident.size()) +
                        "; they must describe the same rays");
  HostBatch h;
  h.count = n;
  h.incident = rays.incident;
  h.normal = rays.normal;
  h.wavelength = rays.wavelength_nm;
  h.interface_index = rays.interface_index;
  h.path_length = rays.path_length_mm;
  h.stokes_s0 = rays.stokes_s0;
  h.stokes_s1 = rays.stokes_s1;
  h.stokes_s2 = rays.stokes_s2;
  h.stokes_s3 = rays.stokes_s3;
#define REFRACT_COPY(name, NAME, KIND, DEFAULT) h.name = out.name;
  REFRACT_OUTPUTS(REFRACT_COPY)
#undef REFRACT_COPY
  return h;
}

}  // namespace

void SceneTracer::trace(const SceneRays<float>& rays, const SceneResults<float>& out) {
  check_storage(options_.precision, false);
  trace(packed_scene_batch(rays, out, rays.incident.size() / 3, scene_));
}
void SceneTracer::trace(const SceneRays<double>& rays, const SceneResults<double>& out) {
  check_storage(options_.precision, true);
  trace(packed_scene_batch(rays, out, rays.incident.size() / 3, scene_));
}

cl::Event SceneTracer::enqueue(const DeviceBatch& batch, const std::vector<cl::Event>& wait_for) {
  PerInput<bool> given;
  for (const auto& row : input_table) given[row.id] = batch[row.id].buffer() != nullptr;
  // A device batch names its buffers whatever its count.
  check_inputs(given, true);
  return engine_->enqueue_trace(batch, effects_, eta1_, eta2_, options_, wait_for);
}

}  // namespace refract
