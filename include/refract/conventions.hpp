// refract: project-wide conventions. Every public function in this library follows them exactly;
// external tools rely on them.
//
//  * I is the incident direction and points TOWARDS the surface (GLSL / Heckbert convention,
//    not pbrt's or Mitsuba's "away from the surface").
//  * N is the surface normal. It points INTO medium 1 ("outside", refractive index eta1);
//    medium 2 (index eta2) lies on the other side.
//  * Two-sided: a ray with I·N < 0 travels from medium 1 into medium 2 and is refracted with the
//    relative index eta = eta1/eta2. A ray with I·N > 0 travels from medium 2 into medium 1:
//    the formulas use -N and eta = eta2/eta1. The transmitted direction T always lies on the far
//    side of the surface from where I came; the reflected direction R on the same side.
//  * eta (Heckbert's "relative index") is always incident-side index / transmitted-side index;
//    n = 1/eta is the ratio Whitted's and the third ("other") formula use internally.
//    The API never takes the ratio alone: it takes eta1 and eta2 separately, so that index
//    differences (thin layers of air, n - 1 ~ 3e-4) are formed from the indices themselves.
//  * The stable forms (the default) take I and N of any non-zero finite length. The textbook
//    forms assume unit I and N, as the source document does (Whitted's: unit N, any non-zero
//    length of I). T and R are returned as unit vectors.
//  * The side (I·N < 0 or > 0) is the exact sign of I·N for the values given (refract::dot_sign),
//    in the kernels and on the host alike; I·N = +0 and -0 enter.
//  * Status per ray: 0 refracted; 1 total internal reflection (T is the zero vector, as GLSL
//    does; R is valid); 2 invalid input (a NaN or infinite component, or a zero-length I or N):
//    T and R are zero vectors.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "refract/export.hpp"
#include "refract/orientation.h"

namespace refract {

/// Per-ray outcome, stored as one byte per ray (numpy dtype uint8).
enum class Status : std::uint8_t {
  refracted = 0,                  ///< T is the unit transmitted direction, R the reflected one.
  total_internal_reflection = 1,  ///< T = (0,0,0); R is valid.
  invalid_input = 2,              ///< NaN/Inf component or zero-length I or N: T = R = (0,0,0).
};

/// The three refraction formulas of Heckbert's note "Derivation of Refraction Formulas".
enum class Method {
  heckbert,  ///< T = eta I + (eta c1 - c2) N, c2 = sqrt(1 - eta^2 (1 - c1^2)). Textbook: unit I.
  whitted,   ///< I' = I/(-I·N), T' = alpha (I' + N) - N, T = T'/|T'|. Any non-zero |I|.
  other,     ///< T = (I + beta N)/n, beta = c1 - sqrt(n^2 - 1 + c1^2), n = 1/eta. Textbook: unit I.
};

/// Which algebraic form of a formula is evaluated.
enum class Form {
  textbook,  ///< Exactly the note's algebra: fragile at grazing, at eta ~ 1 and near TIR.
  stable,    ///< Rewritten to avoid cancellation and overflow; any non-zero |I|, |N| (the default).
};

/// Precision tier: storage type of the rays in memory and arithmetic type of the kernel.
enum class Precision {
  float_fast,  ///< float, native_sqrt, finite and unsafe math (-cl-fast-relaxed-math spelled out).
  float32,     ///< float, default OpenCL float accuracy (sqrt <= 3 ulp, divide <= 2.5 ulp).
  float_correct,  ///< float, -cl-fp32-correctly-rounded-divide-sqrt.
  mixed,          ///< float in memory, double arithmetic (needs cl_khr_fp64).
  float64,        ///< double in memory and arithmetic (needs cl_khr_fp64).
};

/// True where rays are stored as double in memory (only Precision::float64).
constexpr bool stores_double(Precision p) {
  return p == Precision::float64;
}
/// True where the kernel needs double-precision arithmetic on the device.
constexpr bool needs_fp64(Precision p) {
  return p == Precision::mixed || p == Precision::float64;
}

/// What T holds for a totally internally reflected ray (status 1 in every case): one enum for
/// scenes, effects and kernels.
enum class TirPolicy {
  flag,     ///< T = (0,0,0) and the status is produced even where not asked for (scenes only:
            ///< a kernel configuration takes zero with the status among its outputs).
  zero,     ///< T = (0,0,0), as GLSL (the default).
  reflect,  ///< T = R: the ray carries on, reflected.
};
/// Which Fresnel equations give the reflectances (none: no reflectance computed).
enum class FresnelModel { none, schlick, exact };
/// How a wavelength-dependent index is evaluated on the device (none: the indices do not vary
/// per ray).
enum class Dispersion { none, formula, table };

/// The orientation rule (<refract/orientation.h>): true where a ray with this I·N leaves medium 2
/// (I·N > 0); I·N = +0 and -0 enter, as in every kernel.
template <class T>
constexpr bool leaving(T i_dot_n) {
  return REFRACT_LEAVING(i_dot_n);
}

/// The exact sign (-1, 0 or +1) of a·b for finite 3-vectors of float or double values, with no
/// rounded dot product: the sign the kernels decide a ray's side from (kernels/types/vec3.cl,
/// refract_dot3_positive). A rounded I·N of a near-grazing ray (|I·N| < ~u |I||N|) has the wrong
/// sign, or 0, for many such rays (docs/results/stable-forms-before-after.md). NaN and infinite
/// components give 0 (such rays are invalid input whatever their side).
REFRACT_ENGINE_API int dot_sign(const double (&a)[3], const double (&b)[3]);

/// The orientation rule on the exact sign: true where the ray with incident direction I
/// (towards the surface) and normal N (into medium 1) leaves medium 2, I·N > 0 exactly.
inline bool leaving(const double (&incident)[3], const double (&normal)[3]) {
  return dot_sign(incident, normal) > 0;
}

// ---- Names: one table per enumeration, for printing and parsing alike ----

/// A value of an enumeration and its name (the CLI's, the scene format's and Python's spelling).
template <class E>
struct NamedValue {
  E value;
  std::string_view name;
};

inline constexpr NamedValue<Status> status_names[] = {
    {Status::refracted, "refracted"},
    {Status::total_internal_reflection, "total_internal_reflection"},
    {Status::invalid_input, "invalid_input"}};
inline constexpr NamedValue<Method> method_names[] = {
    {Method::heckbert, "heckbert"}, {Method::whitted, "whitted"}, {Method::other, "other"}};
inline constexpr NamedValue<Form> form_names[] = {{Form::textbook, "textbook"},
                                                  {Form::stable, "stable"}};
/// The tiers' command-line spellings; parse_precision takes NumPy's "float32" and "float64" too.
inline constexpr NamedValue<Precision> precision_names[] = {
    {Precision::float_fast, "float-fast"},
    {Precision::float32, "float"},
    {Precision::float_correct, "float-correct"},
    {Precision::mixed, "mixed"},
    {Precision::float64, "double"}};
inline constexpr NamedValue<TirPolicy> tir_policy_names[] = {
    {TirPolicy::flag, "flag"}, {TirPolicy::zero, "zero"}, {TirPolicy::reflect, "reflect"}};
inline constexpr NamedValue<FresnelModel> fresnel_names[] = {{FresnelModel::none, "none"},
                                                             {FresnelModel::schlick, "schlick"},
                                                             {FresnelModel::exact, "exact"}};
inline constexpr NamedValue<Dispersion> dispersion_names[] = {
    {Dispersion::none, "none"}, {Dispersion::formula, "formula"}, {Dispersion::table, "table"}};

/// The value named s in `table`.
template <class E, std::size_t N>
constexpr std::optional<E> value_in(const NamedValue<E> (&table)[N], std::string_view s) {
  for (const NamedValue<E>& e : table)
    if (e.name == s) return e.value;
  return std::nullopt;
}

/// The table of names of each enumeration above, by type (empty for other types).
template <class E>
inline constexpr std::span<const NamedValue<E>> names_of_type{};
template <>
inline constexpr std::span<const NamedValue<Status>> names_of_type<Status> = status_names;
template <>
inline constexpr std::span<const NamedValue<Method>> names_of_type<Method> = method_names;
template <>
inline constexpr std::span<const NamedValue<Form>> names_of_type<Form> = form_names;
template <>
inline constexpr std::span<const NamedValue<Precision>> names_of_type<Precision> = precision_names;
template <>
inline constexpr std::span<const NamedValue<TirPolicy>> names_of_type<TirPolicy> = tir_policy_names;
template <>
inline constexpr std::span<const NamedValue<FresnelModel>> names_of_type<FresnelModel> =
    fresnel_names;
template <>
inline constexpr std::span<const NamedValue<Dispersion>> names_of_type<Dispersion> =
    dispersion_names;

/// The name of a Status, Method, Form, Precision (the command-line spelling: "float-fast",
/// "float", "float-correct", "mixed", "double"), TirPolicy, FresnelModel or Dispersion.
template <class E>
requires(!names_of_type<E>.empty()) constexpr std::string_view to_string(E v) {
  for (const NamedValue<E>& e : names_of_type<E>)
    if (e.value == v) return e.name;
  return "unknown";
}

inline std::optional<TirPolicy> parse_tir_policy(std::string_view s) {
  return value_in(tir_policy_names, s);
}
inline std::optional<FresnelModel> parse_fresnel(std::string_view s) {
  return value_in(fresnel_names, s);
}
inline std::optional<Dispersion> parse_dispersion(std::string_view s) {
  return value_in(dispersion_names, s);
}
inline std::optional<Method> parse_method(std::string_view s) {
  return value_in(method_names, s);
}
inline std::optional<Form> parse_form(std::string_view s) {
  return value_in(form_names, s);
}
/// A tier's name as to_string gives it, or "float32" / "float64" (the storage types' names, as
/// NumPy spells the dtypes) for float and double.
inline std::optional<Precision> parse_precision(std::string_view s) {
  if (s == "float32") return Precision::float32;
  if (s == "float64") return Precision::float64;
  return value_in(precision_names, s);
}

}  // namespace refract
