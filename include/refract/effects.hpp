// refract: which effects a scene needs simulated. analyse() derives the smallest set of effects
// that reproduces the scene exactly, so that the kernels compute nothing the scene cannot use:
// no TIR branch where no ray can be totally reflected, no dispersion where every ray sees the same
// indices, no Fresnel equations where no reflectance is asked for.
//
// Conventions (include/refract/conventions.hpp, include/refract/scene.hpp): N points into an
// interface's `outside` medium; a ray entering goes outside -> inside (I·N < 0, eta =
// n_outside/n_inside), a ray leaving goes inside -> outside (I·N > 0, eta = n_inside/n_outside).
// Total internal reflection needs eta > 1 somewhere.
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "refract/effect_flags.hpp"
#include "refract/export.hpp"
#include "refract/outputs.hpp"
#include "refract/scene.hpp"

namespace refract::effects {

/// A ray from index n_from into n_to is taken to be safe from TIR only where n_to >=
/// n_from (1 + index_order_margin) at every wavelength, or where both sides have the same formula
/// (eta = 1 exactly). The margin covers a device's rounding of the two indices (a few float ulp,
/// 1.2e-7 each below n = 2) and tables built to max_error <= 1e-6 (materials::tabulate):
/// without it a pair that is equal or nearly so could give a computed eta just above 1, and a
/// kernel without TIR handling would take the square root of a negative number at grazing
/// incidence.
inline constexpr double index_order_margin = 4e-6;

struct Effects {
  /// Outputs the kernels write (the scene's "outputs", plus "status" under tir: flag).
  Outputs outputs = Outputs::none();
  /// Some ray can be totally internally reflected: the kernels must test for it.
  bool tir_handling = false;
  /// What a totally reflected ray's T holds; matters only with tir_handling.
  TirPolicy tir_policy = TirPolicy::zero;
  FresnelModel fresnel = FresnelModel::none;
  /// none: every ray sees the same indices per interface (see fixed_wavelength_nm).
  Dispersion dispersion = Dispersion::none;
  /// More than one interface: each ray carries the index of its interface.
  bool per_ray_interfaces = false;
  /// The effects of the table in <refract/effects.h> (conductor, absorption, effect_wavelength,
  /// film, film_absorbing, polarisation), one bool each named as its row, in table order: what
  /// each does is said there, why a scene needs it in Explained::reasons.
  REFRACT_EFFECT_MEMBERS

  /// Whether the rays carry a wavelength the kernel reads (dispersion, or the effects above).
  bool needs_wavelength() const { return dispersion != Dispersion::none || effect_wavelength; }

  /// The reflected direction R is computed: as an output, or for totally reflected rays under
  /// tir: reflect (T = R) even when R is not an output.
  bool needs_reflected_direction() const {
    return outputs.reflected || (tir_handling && tir_policy == TirPolicy::reflect);
  }
  bool operator==(const Effects&) const = default;
};

struct REFRACT_SCENE_API Explained {
  Effects effects;
  /// One entry per effect: each output of the table ("transmitted", ..., "cos_theta_t"), then
  /// "tir_handling", "tir_policy", "fresnel", "dispersion", "per_ray_interfaces", "conductor",
  /// "absorption", "film", "effect_wavelength", "polarisation": why it is on or off.
  std::vector<std::pair<std::string, std::string>> reasons;

  /// The reason given for `effect`; throws refract::Error for a name not in reasons.
  const std::string& reason(std::string_view effect) const;
};

/// Derives the effects a (parsed or built, hence checked) scene needs, with the reason for each.
/// TIR: each interface and each side the scene's rays arrive from is checked at every wavelength
/// the rays may carry (materials::minimum_over: a grid of range_check_intervals + 1 points with
/// both ends, local minima refined), or at fixed_wavelength_nm() where the indices do not vary.
REFRACT_SCENE_API Explained analyse(const scene::Scene& s);

/// Where materials are evaluated when Effects::dispersion is none: the rays' (first) wavelength
/// if they carry one, otherwise materials::d_line_nm.
REFRACT_SCENE_API double fixed_wavelength_nm(const scene::Scene& s);

/// The value of the effect `name` (as in Explained::reasons): "on"/"off", or the policy's,
/// model's or dispersion's name.
REFRACT_SCENE_API std::string value_of(const Effects& e, std::string_view name);

}  // namespace refract::effects
