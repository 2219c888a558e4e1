// refract: tracing a scene with only the effects it calls for. The scene (a JSON file or
// scene::Builder) names materials, interfaces, the rays' sides and wavelengths, and the outputs;
// effects::analyse derives the smallest set of effects that reproduces it, and the SceneTracer
// builds a kernel with exactly that code and those buffers.
//
// Conventions as everywhere (<refract/conventions.hpp>): I points towards the surface; N is unit
// and points into the interface's `outside` material (medium 1); `inside` is medium 2. eta is
// incident-side index / transmitted-side index.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <type_traits>
#include <utility>
#include <vector>

#include "refract/effects.hpp"
#include "refract/engine.hpp"
#include "refract/export.hpp"
#include "refract/scene.hpp"

namespace refract {

/// Per-ray inputs, host arrays. Vectors are packed xyz (3n values).
template <class Real>
struct SceneRays {
  std::span<const Real> incident, normal;
  /// Vacuum wavelength in nm, one per ray: required where the scene's rays carry a wavelength.
  std::span<const Real> wavelength_nm;
  /// Index into the scene's interfaces, one per ray: required where it has several.
  std::span<const std::int32_t> interface_index;
  /// mm the transmitted ray travels in the medium it enters, one per ray: required where the
  /// scene asks for transmittance (Beer-Lambert absorption).
  std::span<const Real> path_length_mm;
  /// The incident Stokes vector (S0..S3 in the ray's own frame, <refract/outputs.h>), one of
  /// each per ray: required where the scene asks for a stokes_* output.
  std::span<const Real> stokes_s0 = {}, stokes_s1 = {}, stokes_s2 = {}, stokes_s3 = {};
};

namespace detail {
template <ElementKind Kind, class Real>
using host_span = std::span<std::conditional_t<Kind == ElementKind::byte, std::uint8_t, Real>>;
}  // namespace detail

/// Per-ray outputs, host arrays, one member per output of <refract/outputs.h>: directions 3n
/// values, status n bytes, scalars n values. Exactly the outputs the scene asks for must be
/// non-empty.
template <class Real>
struct SceneResults {
#define REFRACT_MEMBER(name, NAME, KIND, DEFAULT) detail::host_span<detail::KIND, Real> name = {};
  REFRACT_OUTPUTS(REFRACT_MEMBER)
#undef REFRACT_MEMBER
};

class REFRACT_SCENE_API SceneTracer {
 public:
  /// Analyses the scene and prepares its interface table on the engine's device. The program is
  /// built on first use (or by warm_up()).
  SceneTracer(Engine& engine, scene::Scene scene, const TraceOptions& options = {});
  /// The same with the scene's analysis done already (effects::analyse(scene), e.g. to check a
  /// caller's arrays against it before a device is opened): it is not run again.
  SceneTracer(Engine& engine, scene::Scene scene, effects::Explained analysis,
              const TraceOptions& options = {});

  /// The "everything on" tracer for the same scene: every output, TIR handling, exact Fresnel,
  /// per-ray interfaces and the scene's dispersion, whatever the scene needs. For comparisons.
  static SceneTracer everything_on(Engine& engine, scene::Scene scene,
                                   const TraceOptions& options = {});

  const scene::Scene& scene() const { return scene_; }
  const effects::Explained& explained() const { return explained_; }
  /// The outputs this tracer writes.
  Outputs outputs() const { return outputs_; }
  /// The kernel configuration (build options) the effects select.
  KernelConfig config() const;
  /// Largest |n_table - n_formula| of the dispersion tables (0 unless dispersion is "table").
  double table_max_error() const { return table_error_; }
  /// Builds the program now (so a timed trace does not include the build).
  void warm_up();

  /// Whether the scene's rays carry a wavelength the kernel reads (dispersion), and an index
  /// into its interfaces (several interfaces).
  bool needs_wavelength() const { return needs_wavelength_; }
  bool needs_interface_index() const { return needs_interface_index_; }
  /// Whether the rays carry a path length (the scene asks for transmittance).
  bool needs_path_length() const { return effects_.absorption; }
  /// The one pair of indices (eta1 = outside, eta2 = inside) every ray sees where the scene has
  /// one interface and no dispersion, as the kernel receives them (rounded to float for the
  /// float tiers); nullopt where the indices come from a table.
  std::optional<std::pair<double, double>> fixed_indices() const;

  /// Traces packed host arrays. Throws ArgumentError before anything runs where an array the
  /// scene needs is missing, one it does not produce is given, or sizes do not match.
  void trace(const SceneRays<float>& rays, const SceneResults<float>& out);
  void trace(const SceneRays<double>& rays, const SceneResults<double>& out);
  /// Traces a host batch in any layout, with the same checks.
  void trace(const HostBatch& batch);

  /// Enqueues a trace of device-resident rays (batch.layout any supported one) without blocking;
  /// batch.wavelength and batch.interface_index as the scene needs them.
  cl::Event enqueue(const DeviceBatch& batch, const std::vector<cl::Event>& wait_for = {});

 private:
  SceneTracer(Engine& engine, scene::Scene scene, std::optional<effects::Explained> analysis,
              const TraceOptions& options, bool everything);
  /// The effect table of kernels/effect_tables.cl (conductors, absorption, coatings), at fixed_nm
  /// or, where per_wavelength, over the scene's wavelength range.
  std::vector<double> effect_table(double fixed_nm, bool per_wavelength) const;
  /// The per-ray inputs the scene's kernel reads (inputs_read over its effects).
  PerInput<bool> inputs() const;
  /// Checks that exactly the per-ray inputs the scene reads are given (missing ones only where
  /// `rays`: a host batch of no rays needs no arrays).
  void check_inputs(const PerInput<bool>& given, bool rays) const;
  /// The same, and exactly the outputs the scene writes.
  void check_present(const PerInput<bool>& inputs, const Outputs& outputs, std::size_t n) const;

  Engine* engine_;
  scene::Scene scene_;
  effects::Explained explained_;
  TraceOptions options_;
  Outputs outputs_;
  EffectInputs effects_;  // without per-ray buffers
  double eta1_ = 1, eta2_ = 1;
  bool needs_wavelength_ = false, needs_interface_index_ = false;
  double table_error_ = 0;
};

}  // namespace refract
