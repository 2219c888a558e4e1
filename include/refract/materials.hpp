// refract: optical materials, the index of refraction n(lambda) of each and a built-in catalogue.
//
// lambda is the wavelength in nanometres, as the scene file gives it. Every dispersion formula is
// evaluated exactly as its source publishes it (coefficients in micrometres):
//   constant   n = a
//   cauchy     n = a + b[0]/l^2 + b[1]/l^4 + ... (terms entries of b)
//   sellmeier  n^2 = 1 + sum_i b[i] l^2 / (l^2 - c[i])            (c[i] in um^2)
//   gas        n - 1 = sum_i b[i] / (c[i] - l^-2)                 (c[i] in um^-2)
// with l = lambda / 1000 in um.
//
// Reference frames differ between sources, and we keep each as published rather than mix
// conversions into the coefficients: Ciddor (air), Daimon & Masumura (water) and IAPWS give the
// absolute index at the vacuum wavelength; Schott (N-BK7) and Malitson (fused silica) give the
// index relative to air at the wavelength in air, as glass catalogues do. Using both frames side by
// side makes an air/glass ratio wrong by n_air - 1 ~ 2.8e-4 relative; keep "air" out of a scene
// with catalogue glass unless that error is acceptable (a glass in vacuum has the same error).
//
// The kernels receive a DispersionFormula as is (it is a POD with a fixed layout) and evaluate it
// the same way; Material adds the name, the range the formula is valid in and its citation.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "refract/export.hpp"

namespace refract::materials {

/// DispersionFormula::kind.
enum class FormulaKind : std::int32_t { constant = 0, cauchy = 1, sellmeier = 2, gas = 3 };

/// The most coefficient pairs a formula holds.
inline constexpr int max_terms = 4;

/// The Fraunhofer/helium d line: where an index is quoted as n_d, and where a scene whose rays
/// carry no wavelength evaluates its materials.
inline constexpr double d_line_nm = 587.56;

/// One dispersion formula, uploaded to the device byte for byte (80 bytes, no padding).
/// kind: 0 constant, 1 cauchy, 2 sellmeier, 3 gas (FormulaKind). terms: how many entries of b
/// (and, for sellmeier and gas, of c) are used; unused entries are 0.
/// constant: n = a, terms = 0. cauchy: a = A, b[0] = B (um^2), b[1] = C (um^4), c unused.
/// sellmeier: b = B_i, c = C_i (um^2), a unused. gas: b = B_i, c = C_i (um^-2), a unused.
struct DispersionFormula {
  std::int32_t kind;
  std::int32_t terms;
  double a;
  double b[max_terms];
  double c[max_terms];
};
static_assert(std::is_standard_layout_v<DispersionFormula> &&
              std::is_trivially_copyable_v<DispersionFormula>);
static_assert(sizeof(DispersionFormula) == 80 && offsetof(DispersionFormula, a) == 8 &&
              offsetof(DispersionFormula, b) == 16 && offsetof(DispersionFormula, c) == 48);

/// Whether two formulas are the same kind with the same coefficients: then every evaluator
/// returns the same index for both, bit for bit, and their ratio is exactly 1.
REFRACT_SCENE_API bool same_formula(const DispersionFormula& x, const DispersionFormula& y);

/// Evaluates the formula at lambda_nm without any range check (what the kernels do). A
/// Sellmeier formula evaluated at a pole or below its resonances may return NaN.
REFRACT_SCENE_API double evaluate(const DispersionFormula& f, double lambda_nm);

/// The complex index n + ik of a conductor at one vacuum wavelength (k >= 0: the wave decays
/// into the metal as exp(-2 pi k z / lambda)).
struct ComplexIndex {
  double n, k;
};

/// How Beer-Lambert absorption in a dielectric is given: alpha = per_mm + 4 pi kappa / lambda
/// (lambda in mm), in 1/mm; a path of d mm transmits exp(-alpha d) of the power.
struct Absorption {
  double per_mm = 0;  ///< The absorption coefficient alpha itself, 1/mm (wavelength-independent).
  double kappa = 0;   ///< The imaginary part of the index (alpha = 4 pi kappa / lambda).
  bool any() const { return per_mm != 0 || kappa != 0; }
  /// alpha in 1/mm at vacuum wavelength lambda_nm.
  double alpha_per_mm(double lambda_nm) const {
    return per_mm + 4 * 3.14159265358979323846 * kappa / (lambda_nm * 1e-6);
  }
  /// The extinction coefficient (imaginary part of the index) that gives alpha at lambda_nm:
  /// kappa + per_mm lambda / (4 pi), lambda in mm; what a coating layer of this material has.
  double kappa_per_nm() const { return per_mm * 1e-6 / (4 * 3.14159265358979323846); }
  double kappa_at(double lambda_nm) const { return kappa + kappa_per_nm() * lambda_nm; }
  bool operator==(const Absorption&) const = default;
};

struct REFRACT_SCENE_API Material {
  std::string name;
  DispersionFormula formula;
  double min_nm, max_nm;  ///< Validity range (inclusive); a constant is valid everywhere.
  std::string source;     ///< Citation of the formula and its coefficients.
  /// A conductor (metal): n + ik tabulated at increasing vacuum wavelengths (nm), linearly
  /// interpolated in between (min_nm, max_nm are the first and last); empty for a dielectric.
  /// A conductor has no transmitted ray: its `formula` (the constant 1) is never evaluated.
  std::vector<double> nk_nm, nk_n, nk_k;
  /// Beer-Lambert absorption of a dielectric (none by default); conductors have none.
  Absorption absorption;

  bool is_conductor() const { return !nk_nm.empty(); }
  /// A conductor's n + ik at lambda_nm, interpolated as the kernels do. Throws ArgumentError
  /// naming the material for a dielectric or a wavelength outside the table.
  ComplexIndex complex_index(double lambda_nm) const;

  /// The index at vacuum wavelength lambda_nm (a conductor's: the real part n). Throws
  /// refract::ArgumentError naming the material and its validity range if lambda_nm is outside it
  /// or not finite, and if the formula gives a non-finite or non-positive index there.
  double index(double lambda_nm) const;
  /// Whether the index (a conductor's n + ik) is the same at every wavelength.
  bool is_constant() const;
  /// Whether lambda_nm lies in [min_nm, max_nm].
  bool valid_at(double lambda_nm) const;
  /// "182-1129 nm", or "all wavelengths".
  std::string range_text() const;
};

// ---- Construction (each checks its coefficients and throws ArgumentError naming the material) --

/// A constant index n > 0, finite.
REFRACT_SCENE_API Material constant(std::string name, double n,
                                    std::string source = "user-defined constant");
/// n = A + B/l^2 + C/l^4, l in um.
REFRACT_SCENE_API Material cauchy(std::string name, double A, double B, double C, double min_nm,
                                  double max_nm, std::string source);
/// n^2 = 1 + sum B_i l^2/(l^2 - C_i), C_i in um^2, 1 to 4 terms.
REFRACT_SCENE_API Material sellmeier(std::string name, std::span<const double> B,
                                     std::span<const double> C, double min_nm, double max_nm,
                                     std::string source);
/// n - 1 = sum B_i/(C_i - l^-2), C_i in um^-2, 1 to 4 terms.
REFRACT_SCENE_API Material gas(std::string name, std::span<const double> B,
                               std::span<const double> C, double min_nm, double max_nm,
                               std::string source);

/// A conductor from a table of n, k at increasing vacuum wavelengths (nm); one row is a constant
/// n + ik valid at every wavelength. n > 0, k >= 0, all finite.
REFRACT_SCENE_API Material conductor(std::string name, std::vector<double> nm,
                                     std::vector<double> n, std::vector<double> k,
                                     std::string source);

// ---- Catalogue ----

/// The built-in materials, in this order: vacuum, air, water, N-BK7, fused-silica, diamond, and
/// the conductors gold, silver, copper (Johnson & Christy 1972) and aluminium (Rakic 1995),
/// tabulated over the visible range (src/scene/metal_tables.cpp cites the tables).
REFRACT_SCENE_API const std::vector<Material>& catalogue();
/// The catalogue material of that exact name, or nullptr.
REFRACT_SCENE_API const Material* find_in_catalogue(std::string_view name);
/// The catalogue material of that exact name; throws ArgumentError listing the names.
REFRACT_SCENE_API const Material& from_catalogue(std::string_view name);
/// "vacuum, air, water, N-BK7, fused-silica, diamond, gold, silver, copper, aluminium".
REFRACT_SCENE_API std::string catalogue_names();

// ---- Index over a wavelength range ----

/// Number of intervals of the grid that range checks sample (plus both endpoints).
inline constexpr int range_check_intervals = 2048;

/// The smallest and largest index over [lo_nm, hi_nm]: sampled on range_check_intervals + 1
/// uniform points, both endpoints included, each sampled local extremum refined by
/// golden-section search. Throws as Material::index does if the range leaves validity.
struct IndexBounds {
  double min_n, min_at_nm;
  double max_n, max_at_nm;
};
REFRACT_SCENE_API IndexBounds index_bounds(const Material& m, double lo_nm, double hi_nm);

/// The smallest value of f over [lo_nm, hi_nm], found the same way (grid, endpoints, refined
/// local minima), with the wavelength where it occurs.
struct RangeMinimum {
  double value, at_nm;
};
template <class F>
RangeMinimum minimum_over(F&& f, double lo_nm, double hi_nm);

// ---- Tables (for the kernels' "table" dispersion mode) ----

/// n sampled uniformly: n[i] = float(index(lo_nm + i (hi_nm - lo_nm)/(samples - 1))).
/// max_error = max |linear interpolation of the float table (in double) - formula| over a check
/// grid of 8 points per interval, nodes included: the error a kernel interpolating the table
/// has before its own rounding.
struct REFRACT_SCENE_API IndexTable {
  std::string material;
  double lo_nm, hi_nm;
  std::vector<float> n;
  double max_error;
  /// Linear interpolation of the table at lambda_nm (clamped to [lo_nm, hi_nm]).
  double interpolate(double lambda_nm) const;
};
/// Throws ArgumentError if samples < 2, if lo_nm > hi_nm, or the range leaves validity.
REFRACT_SCENE_API IndexTable tabulate(const Material& m, double lo_nm, double hi_nm, int samples);
/// The fewest samples (found by doubling then bisection, at most 1 << 20) whose table meets
/// max_error. Throws ArgumentError if no table of that size can: below about 6e-8 (n < 2) or
/// 1.2e-7 (n < 4) float storage alone exceeds the bound.
REFRACT_SCENE_API int choose_table_samples(const Material& m, double lo_nm, double hi_nm,
                                           double max_error);

// ---- Implementation of the template ----

namespace detail {
/// Golden-section search for a minimum of f on [a, b]; returns {f(x), x} of the best point seen.
template <class F>
RangeMinimum golden_minimum(F& f, double a, double b) {
  constexpr double invphi = 0.6180339887498949;
  double x1 = b - invphi * (b - a), x2 = a + invphi * (b - a);
  double f1 = f(x1), f2 = f(x2);
  for (int i = 0; i < 80 && b - a > 1e-9 * (1 + b); ++i) {
    if (f1 <= f2) {
      b = x2, x2 = x1, f2 = f1;
      x1 = b - invphi * (b - a), f1 = f(x1);
    } else {
      a = x1, x1 = x2, f1 = f2;
      x2 = a + invphi * (b - a), f2 = f(x2);
    }
  }
  return f1 <= f2 ? RangeMinimum{f1, x1} : RangeMinimum{f2, x2};
}
}  // namespace detail

template <class F>
RangeMinimum minimum_over(F&& f, double lo_nm, double hi_nm) {
  if (!(hi_nm > lo_nm)) return {f(lo_nm), lo_nm};
  constexpr int n = range_check_intervals;
  const double step = (hi_nm - lo_nm) / n;
  auto at = [&](int i) { return i == n ? hi_nm : lo_nm + step * i; };
  std::vector<double> v(n + 1);
  for (int i = 0; i <= n; ++i) v[i] = f(at(i));
  RangeMinimum best{v[0], lo_nm};
  for (int i = 0; i <= n; ++i) {
    if (v[i] < best.value) best = {v[i], at(i)};
    // A minimum between samples lies next to a sampled local minimum: refine each one over its
    // two neighbouring intervals, so a dip narrower than the grid but wider than one interval
    // is not missed.
    // Flat stretches (a constant index) need no refinement.
    const bool local = (i == 0 || v[i] <= v[i - 1]) && (i == n || v[i] <= v[i + 1]);
    const bool strict = (i > 0 && v[i] < v[i - 1]) || (i < n && v[i] < v[i + 1]);
    if (local && strict) {
      const RangeMinimum r =
          detail::golden_minimum(f, at(i == 0 ? 0 : i - 1), at(i == n ? n : i + 1));
      if (r.value < best.value) best = r;
    }
  }
  return best;
}

}  // namespace refract::materials
