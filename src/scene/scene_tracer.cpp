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
  needs_wavelength_ = fx.dispersion != Dispersion::none;

  // The indices: one pair as arguments, a constant pair per interface, or per-ray dispersion
  // (src/scene/index_table.cpp, also what fuzz_scene_tracer exercises).
  scene::IndexTable indices = scene::index_table(scene_, fx.dispersion, fx.per_ray_interfaces);
  effects_.indices = indices.source;
  eta1_ = indices.eta1;
  eta2_ = indices.eta2;
  table_error_ = indices.max_error;
  std::vector<double>& table = indices.values;  // cl::Buffer takes a non-const host pointer
  if (!table.empty()) {
    effects_.interface_count = static_cast<std::uint32_t>(scene_.interfaces.size());
    const cl::Context& ctx = engine.context();
    if (needs_fp64(options_.precision)) {
      effects_.interfaces = cl::Buffer(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR,
                                       table.size() * sizeof(double), table.data());
    } else {
      std::vector<float> f(table.begin(), table.end());
      effects_.interfaces = cl::Buffer(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR,
                                       f.size() * sizeof(float), f.data());
    }
  }
}

KernelConfig SceneTracer::config() const {
  PerInput<bool> present{true, true, needs_wavelength_, needs_interface_index_};
  return engine_->config_for(options_, Layout::packed, outputs_, effects_, present);
}

void SceneTracer::warm_up() {
  engine_->program(config());
}

std::optional<std::pair<double, double>> SceneTracer::fixed_indices() const {
  if (effects_.indices != IndexSource::arguments) return std::nullopt;
  if (needs_fp64(options_.precision)) return std::pair{eta1_, eta2_};
  return std::pair<double, double>{static_cast<float>(eta1_), static_cast<float>(eta2_)};
}

void SceneTracer::check_present(const PerInput<bool>& inputs, const Outputs& outputs,
                                std::size_t n) const {
  auto expect = [&](bool wanted, bool given, std::string_view name, const char* why) {
    if (wanted && !given && n > 0)
      throw ArgumentError(std::string(name) + " is missing: scene '" + scene_.source + "' " + why);
    if (!wanted && given)
      throw ArgumentError(std::string(name) + " was given but scene '" + scene_.source + "' " +
                          (std::string(why).find("asks") != std::string::npos
                               ? "does not ask for it"
                               : "does not use it"));
  };
  expect(needs_wavelength_, inputs.wavelength, "wavelength_nm",
         "has dispersive materials and rays that carry a wavelength");
  expect(needs_interface_index_, inputs.interface_index, "interface_index",
         "has several interfaces");
  for (const auto& row : output_table)
    expect(outputs_.has(row.id), outputs.has(row.id), row.name, "asks for it");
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
  auto given = [](const BufferView& v) { return v.buffer() != nullptr; };
  if (needs_wavelength_ != given(batch.wavelength))
    throw ArgumentError(needs_wavelength_
                            ? "wavelength buffer missing: the scene is dispersive"
                            : "wavelength buffer given but the scene does not use it");
  if (needs_interface_index_ != given(batch.interface_index))
    throw ArgumentError(needs_interface_index_
                            ? "interface_index buffer missing: the scene has several interfaces"
                            : "interface_index buffer given but the scene has one interface");
  return engine_->enqueue_trace(batch, effects_, eta1_, eta2_, options_, wait_for);
}

}  // namespace refract
