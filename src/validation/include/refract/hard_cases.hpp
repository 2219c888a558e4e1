// Named, seeded generators of the rays on which refraction formulas go wrong (see
// docs/numerics.md, "Hard cases"). The tests and the benchmark draw from the same families, so a
// number in a benchmark table and a tolerance in a test refer to the same rays.
//
// Conventions (include/refract/conventions.hpp): I points TOWARDS the surface; N is the surface
// normal, pointing INTO medium 1 (index eta1); medium 2 (index eta2) lies beyond. A ray with
// I·N < 0 goes 1 -> 2 (eta = eta1/eta2); I·N > 0 goes 2 -> 1 (eta = eta2/eta1).
//
// Guarantees of every family:
//  * Every value (components and indices) is exactly representable in the requested Storage:
//    values are generated in __float128 and then rounded to the storage type; the exact
//    reference (exact.hpp) is computed on the rounded values, never on the intended ones.
//  * Normals are unit within the storage rounding (|N| = 1 +- a few ulp) and, unless a property
//    needs otherwise, random directions (not axis-aligned), so every component matters.
//  * Where the family does not aim at grazing incidence, |cos(theta1)| >= 2^12 u (u = 2^-24 or
//    2^-53): a ray whose side of the surface a kernel's rounded dot product could get wrong is
//    never drawn by accident.
//  * Where tiny or zero I·N is the point ("grazing", "subnormal"), the rays are constructed so
//    that the dot product evaluated in the storage type is EXACT in every evaluation order, with
//    or without fused multiply-add: two of N's components are powers of two, I's third
//    component is 0, and the two remaining products cancel by Sterbenz's lemma. The kernels
//    therefore see the intended sign and size of cos(theta1), down to subnormal values and 0.
//  * Deterministic from the seed on every platform: std::mt19937_64, own uniform mapping, and
//    only correctly rounded arithmetic (+ - * / sqrt) in the construction.
//
// What the families at the edges relax (everything not listed holds as above):
//  * "grazing-rotated": aims at grazing incidence (|cos(theta1)| ~ 2^-k down to ~u^2 and 0, so
//    the 2^12 u floor does not hold), and its dot products are deliberately NOT exact in the
//    storage type: only the exact reference knows the rounded pair's side. Normals are off every
//    axis (each component >= 1/8 in magnitude) but two of its three ray kinds draw them from
//    special sets: the cones at 30 and 14.5 deg about the axes (exact levels 2^-k) and the
//    plane-symmetric normals ((1+d)/2, (1-d)/2, c) up to the cube's symmetries (I·N = 0
//    exactly). The equal-indices batch opens with the axis-aligned I = (1, -0, 0), N = (0, 0, 1),
//    and the float 1/1.5 "rounded" batch with a fixed ray of |cos(theta1)| ~ 2e-9 (0 in float).
//  * "large-ratio": relative indices up to 2^20 (and down to 2^-20), far outside 0.25 .. 4.
//    Half of its near-critical rays (and all of those inside the 64 u band of cos^2 theta2 = 0)
//    use signed, permuted AXIS normals: about a random normal, rounding I moves cos^2 theta2 by
//    ~2 eta u, which at eta = 2^20 would erase any target. The float 1 -> 1000 batch opens with
//    a fixed ray at theta2 = 45 deg.
//  * "subnormal-index": the indices themselves are subnormal (or the largest finite values) of
//    the storage type; the rays are the general mixture and keep every guarantee.
//  * "scaled-incident" (unit_incident false): |I| subnormal (I·N and |I|^2 underflow) or huge
//    (|I|^2 overflows); subnormal components carry few significant bits, so the direction of I is
//    that of the rounded vector, but |cos(theta1)| >= 2^12 u is checked on the stored pair. N
//    stays unit and off-axis.
//  * "non-unit-both" (unit_incident and unit_normal false): |I| and |N| independently near 1
//    (1 +- 100 .. 500 u), 0.25 .. 4, or ~2^+-40.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "refract/vec3.hpp"

namespace refract::hard_cases {

/// Rays sharing one pair of indices. eta1: index of medium 1 (the side N points into);
/// eta2: index beyond. incident[k] and normal[k] form ray k.
struct Batch {
  std::string label;  ///< Unique across all families, e.g. "grazing: c1 = 0 exactly (1->1.5)".
  double eta1 = 1, eta2 = 1;
  std::vector<Vec3<double>> incident, normal;
};

/// A named set of batches that stress one numerical weakness.
struct Family {
  std::string name, description;
  /// False where |I| != 1 is the point: "non-unit" (meant for Whitted's formula),
  /// "scaled-incident" and "non-unit-both" (for every method whose contract accepts any length).
  bool unit_incident = true;
  /// False where |N| != 1 is the point: "non-unit-both" only.
  bool unit_normal = true;
  std::vector<Batch> batches;

  std::size_t ray_count() const;
};

/// Type the rays are stored in: every generated value is exactly representable in it.
enum class Storage { float32, float64 };

/// Unit roundoff of the storage type: 2^-24 (float32) or 2^-53 (float64).
double unit_roundoff(Storage storage);

/// x rounded to the storage type (and widened back to double, exactly).
double round_to(Storage storage, double x);

/// The hard families, in a fixed order: "normal", "grazing", "critical", "eta-near-1",
/// "thin-air", "extreme-ratio", "absurd-ratio", "non-unit", "leaving", "subnormal", "invalid",
/// "grazing-rotated", "large-ratio", "subnormal-index", "scaled-incident", "non-unit-both",
/// "huge-index".
std::vector<std::string> family_names();

/// One family by name, rays_per_batch rays in each of its batches (>= 1). Throws
/// std::invalid_argument for an unknown name (listing the known ones) or rays_per_batch == 0.
Family make_family(std::string_view name, std::size_t rays_per_batch, std::uint64_t seed,
                   Storage storage);

/// Every family of family_names(), each as make_family() would make it with the same arguments.
std::vector<Family> all_families(std::size_t rays_per_batch, std::uint64_t seed, Storage storage);

/// The "typical" batch (family "standard", one batch of n rays): random unit N, random unit I
/// over the hemisphere facing N (I·N < 0, |cos(theta1)| >= 2^12 u), eta1 = 1.0, eta2 = 1.5.
Family standard_workload(std::size_t n, std::uint64_t seed, Storage storage);

}  // namespace refract::hard_cases
