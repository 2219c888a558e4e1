// refract: a scene's indices as the kernel reads them (kernels/indices.cl), computed without
// OpenCL (src/scene/index_table.cpp): the SceneTracer uploads them, fuzz_scene_tracer checks them.
// Not installed.
#pragma once

#include <cstddef>
#include <vector>

#include "refract/effects.hpp"
#include "refract/engine.hpp"
#include "refract/scene.hpp"

namespace refract::scene {

/// The most samples per material of a dispersion table (4 + interfaces x 2 x samples values).
inline constexpr int kMaxTableSamples = 4096;

struct IndexTable {
  IndexSource source = IndexSource::arguments;
  /// IndexSource::arguments: the one interface's outside and inside index.
  double eta1 = 1, eta2 = 1;
  /// The other sources: the kernel's table, starting with lo_nm, hi_nm, inv_step_nm, samples.
  std::vector<double> values;
  /// IndexSource::table: the largest interpolation error of a material's table.
  double max_error = 0;
};

/// The indices of `s` for the effect analysis' `dispersion` and per-ray interfaces. Each
/// material is sized and tabulated once, however many interfaces name it. Throws ArgumentError
/// as materials::Material::index does.
IndexTable index_table(const Scene& s, Dispersion dispersion, bool per_ray_interfaces);

/// Appends a dispersion formula as kernels/indices.cl reads it (kind, terms, a, b[], c[]).
void append_formula(std::vector<double>& t, const materials::DispersionFormula& f);

}  // namespace refract::scene
