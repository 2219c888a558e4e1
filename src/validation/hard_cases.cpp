// Hard-case generators. See include/refract/hard_cases.hpp for the guarantees.
#include "refract/hard_cases.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <limits>
#include <random>
#include <stdexcept>
#include <utility>

#include "refract/exact.hpp"
#include "refract/real_math.hpp"

namespace refract::hard_cases {
namespace {

using Q = __float128;
using V = Vec3<Q>;

// ---------------------------------------------------------------- storage type facts

struct Traits {
  Storage storage;
  int digits;      ///< Significand bits: 24 or 53.
  int min_exp;     ///< Exponent of the smallest normal number: -126 or -1022.
  int denorm_exp;  ///< Exponent of the smallest subnormal: -149 or -1074.
  double u;        ///< Unit roundoff.
  double min_c1;   ///< 2^12 u: below this a random pair's rounded dot product is unreliable.
};

Traits traits(Storage s) {
  if (s == Storage::float32) return {s, 24, -126, -149, 0x1p-24, 0x1p-12};
  return {s, 53, -1022, -1074, 0x1p-53, 0x1p-41};
}

/// Out of line on purpose: g++ 12.2 at -O2 miscompiles two adjacent double -> float -> double
/// round trips in straight-line code (the SLP vectorizer turns the pair into a vector conversion
/// pair and then folds it away: {double(float(x)), double(float(y))} comes out as {x, y}). A
/// call per value keeps any two roundings from being seen together.
[[gnu::noinline]] double round_through_float(double x) {
  return static_cast<double>(static_cast<float>(x));
}

double store(const Traits& t, double x) {
  return t.storage == Storage::float32 ? round_through_float(x) : x;
}
/// Through double (the double rounding Q -> double -> float can differ from a direct rounding
/// by an ulp in rare ties, which does not matter here: only representability does).
double store(const Traits& t, Q x) {
  return store(t, static_cast<double>(x));
}
Vec3<double> store(const Traits& t, const V& v) {
  return {store(t, v.x), store(t, v.y), store(t, v.z)};
}
V widen(const Vec3<double>& v) {
  return v.as<Q>();
}

// ---------------------------------------------------------------- portable randomness

/// mt19937_64 with its own mappings: the std distributions differ between standard libraries.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}
  /// Uniform in [0, 1), 53 random bits.
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [0, n), n > 0 (multiply-high: unbiased enough, fully portable).
  std::uint64_t below(std::uint64_t n) {
    return static_cast<std::uint64_t>((static_cast<unsigned __int128>(engine_()) * n) >> 64);
  }
  bool coin() { return (engine_() >> 63) != 0; }
  double sign() { return coin() ? -1.0 : 1.0; }
  /// Roughly log-uniform in [lo, hi] (0 < lo <= hi): a uniform binary exponent and a uniform
  /// significand, so no libm function (whose last bit may differ between platforms) is needed.
  double log_uniform(double lo, double hi) {
    int e_lo = 0, e_hi = 0;
    std::frexp(lo, &e_lo);
    std::frexp(hi, &e_hi);
    for (;;) {
      const int e = e_lo + static_cast<int>(below(static_cast<std::uint64_t>(e_hi - e_lo + 1)));
      const double x = std::ldexp(0.5 + 0.5 * uniform(), e);
      if (x >= lo && x <= hi) return x;
    }
  }

 private:
  std::mt19937_64 engine_;
};

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

std::uint64_t fnv1a(std::string_view s) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : s) h = (h ^ c) * 0x100000001b3ULL;
  return h;
}

// ---------------------------------------------------------------- geometry in __float128

/// Uniform on the sphere: rejection from the cube (only correctly rounded operations).
V random_unit(Rng& rng) {
  for (;;) {
    const V v{rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)};
    const Q r2 = dot(v, v);
    if (r2 > Q(1e-4) && r2 <= Q(1)) return v / math::sqrt(r2);
  }
}

/// A random unit vector perpendicular to the unit vector n.
V random_tangent(Rng& rng, const V& n) {
  for (;;) {
    const V v = random_unit(rng);
    const V t = v - n * dot(v, n);
    const Q len2 = dot(t, t);
    if (len2 > Q(1e-4)) return t / math::sqrt(len2);
  }
}

/// Unit incident direction at cos(theta1) = c1 from the (unit) n, towards the surface: entering
/// gives I·n = -c1, leaving I·n = +c1. t is a unit tangent.
V at_cosine(const V& n, const V& t, Q c1, bool leaving) {
  const Q s1 = math::sqrt(Q(1) - c1 * c1);
  return n * (leaving ? c1 : -c1) + t * s1;
}
V at_sine(const V& n, const V& t, Q s1, bool leaving) {
  const Q c1 = math::sqrt(Q(1) - s1 * s1);
  return n * (leaving ? c1 : -c1) + t * s1;
}

/// Uniform over the hemisphere of incident directions on the chosen side, |cos(theta1)| >= min_c1.
V hemisphere(Rng& rng, const V& n, bool leaving, double min_c1) {
  for (;;) {
    V v = random_unit(rng);
    const Q c = dot(v, n);
    if (math::fabs(c) < Q(min_c1)) continue;
    if ((c > 0) != leaving) v = -v;
    return v;
  }
}

/// Same permutation of the axes applied to a vector.
Vec3<double> permute(const Vec3<double>& v, int perm) {
  static constexpr std::array<std::array<int, 3>, 6> kPerms{
      {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}}};
  const std::array<double, 3> c{v.x, v.y, v.z};
  const auto& p = kPerms[static_cast<std::size_t>(perm)];
  return {c[p[0]], c[p[1]], c[p[2]]};
}

// ---------------------------------------------------------------- exact-dot constructions

template <class S>
bool dot_exact_in(const Vec3<double>& i, const Vec3<double>& n) {
  const std::array<S, 3> a{S(i.x), S(i.y), S(i.z)}, b{S(n.x), S(n.y), S(n.z)};
  const Q truth = dot(widen(i), widen(n));  // products and sums exact in 113 bits here
  if (static_cast<Q>(static_cast<S>(truth)) != truth) return false;
  static constexpr std::array<std::array<int, 3>, 6> kOrders{
      {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}}};
  for (const auto& o : kOrders) {
    const S p0 = a[o[0]] * b[o[0]], p1 = a[o[1]] * b[o[1]], p2 = a[o[2]] * b[o[2]];
    const S plain = (p0 + p1) + p2;
    const S fused = std::fma(a[o[2]], b[o[2]], std::fma(a[o[1]], b[o[1]], p0));
    const S mixed = std::fma(a[o[2]], b[o[2]], p0 + p1);
    if (Q(plain) != truth || Q(fused) != truth || Q(mixed) != truth) return false;
  }
  return true;
}

/// The generator's own proof obligation: a construction that promises an exact dot product and
/// does not deliver is a bug here, not a hard case.
void require_exact_dot(const Traits& t, const Vec3<double>& i, const Vec3<double>& n) {
  const bool ok =
      t.storage == Storage::float32 ? dot_exact_in<float>(i, n) : dot_exact_in<double>(i, n);
  if (!ok) throw std::logic_error("hard_cases: exact-dot construction produced an inexact I·N");
}

struct Pair {
  Vec3<double> incident, normal;
};

/// Unit I, N (within rounding) with I·N = -gamma (entering) or +gamma (leaving), gamma >= 0, up
/// to the resolution of the storage type, and I·N computed EXACTLY in the storage type in every
/// evaluation order. N = (a, b, c) with a, b signed powers of two, I = (p, q, 0) with p a and
/// q b cancelling (Sterbenz: exact), axes then permuted. For tiny gamma the powers of two must be
/// small so that the ulp of p a resolves gamma: N then approaches an axis; that is the price of a
/// rounding-free dot product.
Pair exact_dot_pair(Rng& rng, const Traits& t, Q gamma, bool leaving) {
  int r = static_cast<int>(rng.below(3)) - 1;  // b = a 2^-r
  const int j_max = -t.min_exp - 2;  // p a and q b stay normal (|p|, |q| >= 0.44), ulp -> denorm
  int j = 1 + static_cast<int>(rng.below(3));
  if (gamma > 0) {
    int e = 0;
    math::frexp(gamma, &e);  // gamma in [2^(e-1), 2^e)
    // |p a| ~ a/sqrt(2) at about gamma 2^(digits-9): its ulp is then ~gamma/256.
    j = std::max(j, -(e + t.digits - 9));
  }
  j = std::min(j, j_max);
  if (j + r < 1 || j + r > j_max + 1) r = 0;
  const double a = std::ldexp(rng.sign(), -j), b = std::ldexp(rng.sign(), -(j + r));
  const double c = rng.sign() * store(t, math::sqrt(Q(1) - Q(a) * Q(a) - Q(b) * Q(b)));
  const Q len = math::sqrt(Q(a) * Q(a) + Q(b) * Q(b));
  const Q flip = rng.sign();
  const Q wp_x = -flip * Q(b) / len, wp_y = flip * Q(a) / len;  // in-plane, perpendicular to (a, b)
  double p = 0, q = 0;
  if (gamma == 0) {
    p = store(t, wp_x);
    q = -p * (a / b);  // a/b is a power of two: q is exact and p a + q b = 0 exactly
  } else {
    const Q sin_d = (leaving ? gamma : -gamma) / len;
    const Q cos_d = math::sqrt(Q(1) - sin_d * sin_d);
    p = store(t, cos_d * wp_x + sin_d * Q(a) / len);
    q = store(t, cos_d * wp_y + sin_d * Q(b) / len);
  }
  const int perm = static_cast<int>(rng.below(6));
  Pair out{permute({p, q, 0.0}, perm), permute({a, b, c}, perm)};
  require_exact_dot(t, out.incident, out.normal);
  return out;
}

/// A random subnormal number of the storage type (random significand, random sign).
double random_subnormal(Rng& rng, const Traits& t) {
  const auto m = 1 + rng.below((std::uint64_t{1} << (t.digits - 1)) - 1);
  return rng.sign() * std::ldexp(static_cast<double>(m), t.denorm_exp);
}

/// Unit vector (within rounding) with `count` (1 or 2) subnormal components.
Vec3<double> unit_with_subnormals(Rng& rng, const Traits& t, int count) {
  Vec3<double> v;
  if (count == 1) {
    const Q phi_x = rng.uniform(-1, 1), phi_y = rng.uniform(-1, 1);
    Q len = math::sqrt(phi_x * phi_x + phi_y * phi_y);
    if (len < Q(1e-3)) len = 1;  // degenerate draw: fall back to a fixed direction below
    const Q x = len == 1 ? Q(0.6) : phi_x / len, y = len == 1 ? Q(0.8) : phi_y / len;
    v = {store(t, x), store(t, y), random_subnormal(rng, t)};
  } else {
    v = {rng.sign(), random_subnormal(rng, t), random_subnormal(rng, t)};
  }
  return permute(v, static_cast<int>(rng.below(6)));
}

// ---------------------------------------------------------------- batch assembly

struct Maker {
  const Traits& t;
  std::size_t rays;
  std::uint64_t family_seed;
  Family family;

  /// Adds a batch whose rays come from fill(rng, k) for k = 0..rays-1.
  void batch(const std::string& label, double eta1, double eta2,
             const std::function<Pair(Rng&, std::size_t, double, double)>& fill) {
    Batch b;
    b.label = family.name + ": " + label;
    b.eta1 = store(t, eta1);
    b.eta2 = store(t, eta2);
    Rng rng(splitmix64(family_seed ^ splitmix64(family.batches.size() + 1)));
    b.incident.reserve(rays);
    b.normal.reserve(rays);
    for (std::size_t k = 0; k < rays; ++k) {
      const Pair p = fill(rng, k, b.eta1, b.eta2);
      b.incident.push_back(p.incident);
      b.normal.push_back(p.normal);
    }
    family.batches.push_back(std::move(b));
  }
};

std::string pair_label(const char* eta1, const char* eta2) {
  return std::string("(") + eta1 + "->" + eta2 + ")";
}

/// Random unit N (stored) and I built from the stored N by `incident(rng, n)`.
template <class F>
Pair with_random_normal(Rng& rng, const Traits& t, F&& incident) {
  const Vec3<double> n = store(t, random_unit(rng));
  return {store(t, incident(rng, math::normalize(widen(n)))), n};
}

/// Incident direction near the critical angle of the side whose eta = eta_i/eta_t > 1:
/// 1 - eta^2 sin^2(theta1) = cos2 (before rounding to storage).
V near_critical(Rng& rng, const V& n, Q eta, Q cos2, bool leaving) {
  const Q sin2 = (Q(1) - cos2) / (eta * eta);
  return at_sine(n, random_tangent(rng, n), math::sqrt(sin2), leaving);
}

enum class Sides { both, entering, leaving };

/// The general mixture: uniform over the hemisphere, grazing-weighted (c1 log-uniform down to
/// min_c1) and, where the chosen side can reflect totally, near the critical angle.
Pair mixed_ray(Rng& rng, const Traits& t, std::size_t k, double eta1, double eta2, Sides sides) {
  const std::size_t kind = k % 3;
  bool leaving = sides == Sides::leaving || (sides == Sides::both && rng.coin());
  if (kind == 2 && sides == Sides::both && eta1 != eta2) leaving = eta2 > eta1;
  const Q eta = leaving ? Q(eta2) / Q(eta1) : Q(eta1) / Q(eta2);
  return with_random_normal(rng, t, [&](Rng& g, const V& n) -> V {
    if (kind == 0) return hemisphere(g, n, leaving, t.min_c1);
    if (kind == 2 && eta > 1) {
      const Q room = (eta * eta - 1) / 2;
      const double top = static_cast<double>(std::min(Q(1e-2), room));
      if (top > 16 * t.u) {
        const double cos2 = g.sign() * g.log_uniform(16 * t.u, top);
        return near_critical(g, n, eta, cos2, leaving);
      }
    }
    return at_cosine(n, random_tangent(g, n), g.log_uniform(t.min_c1, 1.0), leaving);
  });
}

struct EtaPair {
  const char* eta1;
  const char* eta2;
};
double value(const char* s) {
  return std::strtod(s, nullptr);
}

// ---------------------------------------------------------------- the families

void make_normal(Maker& m) {
  m.family.description =
      "Normal incidence: I = -N exactly (every 4th ray I = +N, from medium 2; the first six "
      "normals of each exact batch are the signed axes), and within 1e-8..1e-3 rad of it.";
  const Traits& t = m.t;
  for (const EtaPair& e : {EtaPair{"1", "1.5"}, {"1.5", "1"}, {"1", "2.417"}, {"1.333", "1"}}) {
    m.batch("I = -N exactly " + pair_label(e.eta1, e.eta2), value(e.eta1), value(e.eta2),
            [&t](Rng& rng, std::size_t k, double, double) {
              Vec3<double> n = store(t, random_unit(rng));
              if (k < 6) {
                const double s = k % 2 ? -1.0 : 1.0;
                n = k / 2 == 0 ? Vec3<double>{s, 0, 0}
                               : (k / 2 == 1 ? Vec3<double>{0, s, 0} : Vec3<double>{0, 0, s});
              }
              return Pair{k % 4 == 3 ? n : -n, n};
            });
    m.batch("theta1 in 1e-8..1e-3 rad " + pair_label(e.eta1, e.eta2), value(e.eta1), value(e.eta2),
            [&t](Rng& rng, std::size_t k, double, double) {
              return with_random_normal(rng, t, [&](Rng& g, const V& n) {
                return at_sine(n, random_tangent(g, n), g.log_uniform(1e-8, 1e-3), k % 4 == 3);
              });
            });
  }
}

void make_grazing(Maker& m) {
  const Traits& t = m.t;
  m.family.description =
      "Grazing incidence, both sides of the surface: cos(theta1) from 1e-1 down to 2^12 u with "
      "random normals; below that down to subnormal values, and exactly 0, with the exact-dot "
      "construction (I·N exact in the storage type in every evaluation order).";
  for (const EtaPair& e : {EtaPair{"1", "1"}, {"1", "1.5"}, {"1.5", "1"}, {"1", "1.0001"}}) {
    const std::string pl = pair_label(e.eta1, e.eta2);
    // Decades 1e-1, 1e-2, ... while >= min_c1.
    std::vector<double> decades;
    for (double c = 1e-1; c >= t.min_c1; c /= 10) decades.push_back(c);
    m.batch("c1 = 1e-1 .. 2^12 u, random normals " + pl, value(e.eta1), value(e.eta2),
            [&t, decades](Rng& rng, std::size_t k, double, double) {
              const double c1 = decades[k % decades.size()];
              const bool leaving = rng.coin();
              return with_random_normal(rng, t, [&](Rng& g, const V& n) {
                return at_cosine(n, random_tangent(g, n), c1, leaving);
              });
            });
    // Binary exponents spread evenly from just below min_c1 to the smallest subnormal.
    m.batch("c1 < 2^12 u down to subnormal, exact dot " + pl, value(e.eta1), value(e.eta2),
            [&t, rays = m.rays](Rng& rng, std::size_t k, double, double) {
              int e_top = 0;
              std::frexp(t.min_c1, &e_top);
              e_top -= 2;
              const int e_bottom = t.denorm_exp + 1;
              const double frac =
                  rays > 1 ? static_cast<double>(k) / static_cast<double>(rays - 1) : 1.0;
              const int e = e_top - static_cast<int>(std::lround(frac * (e_top - e_bottom)));
              const double gamma = std::ldexp(0.5 + 0.5 * rng.uniform(), e);
              return exact_dot_pair(rng, t, gamma, rng.coin());
            });
    m.batch(
        "c1 = 0 exactly, exact dot " + pl, value(e.eta1), value(e.eta2),
        [&t](Rng& rng, std::size_t, double, double) { return exact_dot_pair(rng, t, 0, false); });
  }
}

void make_critical(Maker& m) {
  const Traits& t = m.t;
  m.family.description =
      "Near the critical angle from both sides (cos^2 theta2 = +-1e-2 down to +-u before "
      "rounding; the exact sign is that of the rounded rays), dense -> rare: eta1 = 1.5, 1.333, "
      "2.417 into 1.0 (I·N < 0) and the same media crossed from medium 2 (I·N > 0).";
  // Targets: decades from 1e-2 while >= 16u, then 8u, 4u, 2u, u; alternating sign.
  std::vector<double> targets;
  for (double c = 1e-2; c >= 16 * t.u; c /= 10) targets.push_back(c);
  for (double f : {8.0, 4.0, 2.0, 1.0}) targets.push_back(f * t.u);
  for (const char* dense : {"1.5", "1.333", "2.417"}) {
    for (bool leaving : {false, true}) {
      const char* e1 = leaving ? "1" : dense;
      const char* e2 = leaving ? dense : "1";
      m.batch(std::string(leaving ? "from medium 2 " : "") + pair_label(e1, e2), value(e1),
              value(e2), [&t, targets, leaving](Rng& rng, std::size_t k, double eta1, double eta2) {
                const Q eta = leaving ? Q(eta2) / Q(eta1) : Q(eta1) / Q(eta2);
                const double cos2 = (k % 2 ? -1.0 : 1.0) * targets[(k / 2) % targets.size()];
                return with_random_normal(rng, t, [&](Rng& g, const V& n) {
                  return near_critical(g, n, eta, cos2, leaving);
                });
              });
    }
  }
}

void mixture_batches(Maker& m, std::initializer_list<EtaPair> pairs, Sides sides,
                     const std::string& prefix = "") {
  const Traits& t = m.t;
  for (const EtaPair& e : pairs) {
    m.batch(prefix + pair_label(e.eta1, e.eta2), value(e.eta1), value(e.eta2),
            [&t, sides](Rng& rng, std::size_t k, double eta1, double eta2) {
              return mixed_ray(rng, t, k, eta1, eta2, sides);
            });
  }
}

void make_eta_near_1(Maker& m) {
  m.family.description =
      "eta1 = eta2 exactly, and relative steps 1e-4 and 1e-7 (about one float ulp) in both "
      "directions; rays over both hemispheres, grazing-weighted and near the critical angle.";
  mixture_batches(m,
                  {{"1", "1"},
                   {"1.5", "1.5"},
                   {"1.333", "1.333"},
                   {"1", "1.0001"},
                   {"1.0001", "1"},
                   {"1.5", "1.50015"},
                   {"1.50015", "1.5"},
                   {"1", "1.0000001"},
                   {"1.0000001", "1"},
                   {"1.5", "1.50000015"},
                   {"1.50000015", "1.5"}},
                  Sides::both);
}

void make_thin_air(Maker& m) {
  m.family.description =
      "Layers of air: n - 1 ~ 2.9e-4 with index steps ~2e-5 (and vacuum to air), both "
      "directions; TIR sets in at cos(theta1) ~ 6e-3, so the mixture's grazing and near-critical "
      "rays matter most.";
  mixture_batches(m,
                  {{"1.000290", "1.000270"},
                   {"1.000270", "1.000290"},
                   {"1.000270", "1.000250"},
                   {"1.000250", "1.000270"},
                   {"1", "1.000290"},
                   {"1.000290", "1"}},
                  Sides::both);
}

void make_extreme_ratio(Maker& m) {
  m.family.description =
      "The physical extremes of the relative index, 0.25 .. 4, both orders (vacuum/diamond, "
      "vacuum/index 4).";
  mixture_batches(m, {{"1", "4"}, {"4", "1"}, {"1", "2.417"}, {"2.417", "1"}}, Sides::both);
}

/// The largest finite value of the storage type.
double largest_finite(const Traits& t) {
  return t.storage == Storage::float32 ? double(std::numeric_limits<float>::max())
                                       : std::numeric_limits<double>::max();
}

std::string hex_pair_label(double eta1, double eta2);

void make_absurd_ratio(Maker& m) {
  const Traits& t = m.t;
  m.family.description =
      "Relative index 1e-20 and 1e20 (n^2 overflows float), 1e-10 and 1e10, and the largest "
      "finite value of the storage type against 1 (a ratio's reciprocal subnormal): exact normal "
      "incidence, sin(theta1) in 1e-22..1e-19 about an axis normal (the only refracting rays when "
      "eta = 1e20), and the general mixture.";
  auto ray = [&t](Rng& rng, std::size_t k, double eta1, double eta2) -> Pair {
    const bool leaving = rng.coin();
    switch (k % 4) {
      case 0: {
        const Vec3<double> n = store(t, random_unit(rng));
        return {leaving ? n : -n, n};
      }
      case 1: {
        const double s = rng.sign(), tiny = store(t, rng.sign() * rng.log_uniform(1e-22, 1e-19));
        const int perm = static_cast<int>(rng.below(6));
        return {permute({tiny, 0.0, leaving ? s : -s}, perm), permute({0.0, 0.0, s}, perm)};
      }
      default:
        return mixed_ray(rng, t, k, eta1, eta2, Sides::both);
    }
  };
  for (const EtaPair& e :
       {EtaPair{"1", "1e20"}, {"1e20", "1"}, {"1e-10", "1e10"}, {"1e10", "1e-10"}})
    m.batch(pair_label(e.eta1, e.eta2), value(e.eta1), value(e.eta2), ray);
  const double max = largest_finite(t);
  m.batch(hex_pair_label(max, 1.0), max, 1.0, ray);
  m.batch(hex_pair_label(1.0, max), 1.0, max, ray);
}

void make_non_unit(Maker& m) {
  const Traits& t = m.t;
  m.family.unit_incident = false;
  m.family.description =
      "Non-unit incident vectors for Whitted's formula: |I| = 2^k, k in -60..60 (exact scalings "
      "of unit directions; the first two rays of each batch are 2^-60 and 2^60), and arbitrary "
      "lengths 1e-3..1e3.";
  for (const EtaPair& e : {EtaPair{"1", "1.5"}, {"1.5", "1"}}) {
    m.batch("|I| = 2^-60..2^60 " + pair_label(e.eta1, e.eta2), value(e.eta1), value(e.eta2),
            [&t](Rng& rng, std::size_t k, double, double) {
              const bool leaving = rng.coin();
              Pair p = with_random_normal(
                  rng, t, [&](Rng& g, const V& n) { return hemisphere(g, n, leaving, t.min_c1); });
              const int e = k == 0 ? -60 : k == 1 ? 60 : static_cast<int>(rng.below(121)) - 60;
              // Exact in practice; store() only matters for a component below 2^-66.
              p.incident = store(t, V{std::ldexp(p.incident.x, e), std::ldexp(p.incident.y, e),
                                      std::ldexp(p.incident.z, e)});
              return p;
            });
    m.batch("|I| = 1e-3..1e3 " + pair_label(e.eta1, e.eta2), value(e.eta1), value(e.eta2),
            [&t](Rng& rng, std::size_t, double, double) {
              const bool leaving = rng.coin();
              const double len = rng.log_uniform(1e-3, 1e3);
              return with_random_normal(rng, t, [&](Rng& g, const V& n) {
                return hemisphere(g, n, leaving, t.min_c1) * Q(len);
              });
            });
  }
}

void make_leaving(Maker& m) {
  m.family.description =
      "Rays leaving medium 2 (I·N > 0: the formulas must use -N and eta2/eta1), over the "
      "hemisphere, grazing-weighted and near the critical angle.";
  mixture_batches(m, {{"1", "1.5"}, {"1.5", "1"}, {"1", "1.333"}, {"1", "1"}}, Sides::leaving);
}

void make_subnormal(Maker& m) {
  const Traits& t = m.t;
  m.family.description =
      "Subnormal components of the storage type in N, in I, in both (one or two per vector), "
      "and I along an axis with I·N a subnormal number (exact product); N unit within rounding.";
  const double eta1 = 1.0, eta2 = 1.5;
  const std::string pl = pair_label("1", "1.5");
  m.batch("subnormal component in N " + pl, eta1, eta2,
          [&t](Rng& rng, std::size_t, double, double) {
            const Vec3<double> n = unit_with_subnormals(rng, t, 1);
            const bool leaving = rng.coin();
            return Pair{store(t, hemisphere(rng, math::normalize(widen(n)), leaving, t.min_c1)), n};
          });
  m.batch("subnormal component in I " + pl, eta1, eta2,
          [&t](Rng& rng, std::size_t, double, double) {
            const Vec3<double> n = store(t, random_unit(rng));
            for (;;) {
              const Vec3<double> i = unit_with_subnormals(rng, t, 1);
              const Q c = dot(widen(i), math::normalize(widen(n)));
              if (math::fabs(c) >= Q(t.min_c1)) return Pair{i, n};
            }
          });
  m.batch("subnormal components in I and N " + pl, eta1, eta2,
          [&t](Rng& rng, std::size_t k, double, double) {
            for (;;) {
              const Vec3<double> n = unit_with_subnormals(rng, t, 1 + static_cast<int>(k % 2));
              const Vec3<double> i =
                  unit_with_subnormals(rng, t, 1 + static_cast<int>((k / 2) % 2));
              const Q c = dot(widen(i), math::normalize(widen(n)));
              if (math::fabs(c) >= Q(t.min_c1)) return Pair{i, n};
            }
          });
  m.batch("I along an axis, I·N subnormal " + pl, eta1, eta2,
          [&t](Rng& rng, std::size_t, double, double) {
            const Q x = rng.uniform(0.2, 1.0) * rng.sign();
            const double y = store(t, x);
            const double z = rng.sign() * store(t, math::sqrt(Q(1) - Q(y) * Q(y)));
            const int perm = static_cast<int>(rng.below(6));
            Pair p{permute({rng.sign(), 0.0, 0.0}, perm),
                   permute({random_subnormal(rng, t), y, z}, perm)};
            require_exact_dot(t, p.incident, p.normal);
            return p;
          });
}

void make_invalid(Maker& m) {
  const Traits& t = m.t;
  m.family.description =
      "Invalid input, cycling every 5 rays through NaN, +Inf, -Inf in one component and the zero "
      "vector (+0 components, then -0 components): in I, in N, and in both; every other value a "
      "valid unit vector.";
  enum class Where { incident, normal, both };
  for (const auto& [where, what] :
       {std::pair{Where::incident, "in I"}, std::pair{Where::normal, "in N"},
        std::pair{Where::both, "in I and N"}}) {
    m.batch(std::string(what) + " " + pair_label("1", "1.5"), 1.0, 1.5,
            [&t, where](Rng& rng, std::size_t k, double, double) {
              const double nan = std::numeric_limits<double>::quiet_NaN();
              const double inf = std::numeric_limits<double>::infinity();
              Pair p = with_random_normal(
                  rng, t, [&](Rng& g, const V& n) { return hemisphere(g, n, false, t.min_c1); });
              const auto spoil = [&](Vec3<double>& v, std::size_t kind) {
                double* c[3] = {&v.x, &v.y, &v.z};
                const std::size_t at = rng.below(3);
                switch (kind) {
                  case 0:
                    *c[at] = nan;
                    break;
                  case 1:
                    *c[at] = inf;
                    break;
                  case 2:
                    *c[at] = -inf;
                    break;
                  case 3:
                    v = {0.0, 0.0, 0.0};
                    break;
                  default:
                    v = {-0.0, -0.0, -0.0};
                    break;
                }
              };
              if (where != Where::normal) spoil(p.incident, k % 5);
              if (where != Where::incident) spoil(p.normal, (k + 2) % 5);
              return p;
            });
  }
}

// ---------------------------------------------------------------- rotated normals

/// A stored unit vector off every axis: each component at least 1/8 in magnitude, so that all
/// three products of a dot product matter and none is exact by accident.
Vec3<double> rotated_unit(Rng& rng, const Traits& t) {
  for (;;) {
    const Vec3<double> n = store(t, random_unit(rng));
    if (std::min({std::fabs(n.x), std::fabs(n.y), std::fabs(n.z)}) >= 0.125) return n;
  }
}

/// The same random permutation of the axes and the same random sign flips applied to I and N:
/// every product I_j N_j, hence I·N, is unchanged, and the special directions of a construction
/// are spread over the 48 symmetries of the cube.
Pair shuffle_axes(Rng& rng, const Pair& p) {
  const int perm = static_cast<int>(rng.below(6));
  const Vec3<double> s{rng.sign(), rng.sign(), rng.sign()};
  const auto flip = [&s](const Vec3<double>& v) {
    return Vec3<double>{s.x * v.x, s.y * v.y, s.z * v.z};
  };
  return {permute(flip(p.incident), perm), permute(flip(p.normal), perm)};
}

/// The deepest grazing level 2^-k of "grazing-rotated": about u^2 (k = 50 in float, 110 in
/// double), far below what a storage-type dot product can resolve.
int deepest_grazing_exponent(const Traits& t) {
  return t.storage == Storage::float32 ? 50 : 110;
}

/// Exponent k of ray `k_ray` of `rays`: evenly from 4 (cos(theta1) ~ 2^-4) to the deepest level.
int grazing_exponent(const Traits& t, std::size_t k_ray, std::size_t rays) {
  const int deepest = deepest_grazing_exponent(t);
  const double frac = rays > 1 ? static_cast<double>(k_ray) / static_cast<double>(rays - 1) : 1.0;
  return 4 + static_cast<int>(std::lround(frac * (deepest - 4)));
}

/// Random off-axis N, I at the intended cos(theta1) in [2^-e, 2^(1-e)), then both rounded to the
/// storage type: below about u the rounding of I decides the exact I·N of the stored pair, whose
/// sign a storage-type dot product gets wrong for a good share of the rays.
Pair rounded_grazing(Rng& rng, const Traits& t, int e, bool leaving) {
  const Vec3<double> n = rotated_unit(rng, t);
  const V nq = math::normalize(widen(n));
  const Q c1 = std::ldexp(1.0 + rng.uniform(), -e);
  return {store(t, at_cosine(nq, random_tangent(rng, nq), c1, leaving)), n};
}

/// Exact grazing level on an off-axis normal: N = (a, b, c), I = (2^i c, y, -2^i a), so that
/// I·N = 2^i ca + yb - 2^i ac = yb EXACTLY in the reals, with y = +-[2^-e, 2^(1-e)) (the sign
/// picks the side). (a, c) lie on the circle of radius sqrt(1 - y^2)/2^i, so |I| = |N| = 1 within
/// rounding, and N is on the cone at 30 deg (i = 1) or 14.5 deg (i = 2) about an axis, with
/// |a|, |c| >= 1/8. The storage-type dot product is NOT exact: summed in an order that adds yb to
/// one of the two cancelling products first, or with fma, the rounding of 2^i ca (~u) swamps yb.
Pair cone_grazing(Rng& rng, const Traits& t, int e, bool leaving) {
  const int i = 1 + static_cast<int>(rng.below(2));
  const double y = (leaving ? 1.0 : -1.0) * store(t, std::ldexp(1.0 + rng.uniform(), -e));
  const Q radius = math::ldexp(math::sqrt(Q(1) - Q(y) * Q(y)), -i);
  for (;;) {
    const Q px = rng.uniform(-1, 1), pz = rng.uniform(-1, 1);
    const Q len = math::sqrt(px * px + pz * pz);
    if (len > 1 || len < Q(0.1)) continue;
    const double a = store(t, radius * px / len), c = store(t, radius * pz / len);
    if (std::min(std::fabs(a), std::fabs(c)) < 0.125) continue;  // off-axis, as everywhere here
    const double b = store(t, math::sqrt(Q(1) - Q(a) * Q(a) - Q(c) * Q(c)));
    const Pair p = shuffle_axes(rng, {{std::ldexp(c, i), y, -std::ldexp(a, i)}, {a, b, c}});
    if (exact::dot_sign(p.incident, p.normal) != (leaving ? 1 : -1))
      throw std::logic_error("hard_cases: cone construction produced the wrong side");
    return p;
  }
}

/// I·N = 0 exactly on an off-axis normal, with no component of I zero: N = ((1 + d)/2,
/// (1 - d)/2, c) rounded, I = (-c, c, a - b) (a - b exact by Sterbenz's lemma), so that
/// I·N = c(b - a) + c(a - b) = 0 while the rounded products of a storage-type dot product leave
/// a residue of either sign. |I|^2 = 2 - (a + b)^2 = 1 within rounding.
Pair zero_dot_rotated(Rng& rng, const Traits& t) {
  const double d = rng.sign() * rng.uniform(1.0 / 64, 1.0 / 3);
  const double a = store(t, (Q(1) + Q(d)) / 2), b = store(t, (Q(1) - Q(d)) / 2);
  const double c = store(t, math::sqrt(Q(1) - Q(a) * Q(a) - Q(b) * Q(b)));
  Pair p{{-c, c, a - b}, {a, b, c}};
  if (rng.coin()) p.incident = -p.incident;
  p = shuffle_axes(rng, p);
  if (exact::dot_sign(p.incident, p.normal) != 0)
    throw std::logic_error("hard_cases: zero-dot construction produced I·N != 0");
  return p;
}

void make_grazing_rotated(Maker& m) {
  const Traits& t = m.t;
  m.family.description =
      "Grazing incidence on off-axis normals (no component of N below 1/8; the dot product is "
      "NOT exact in the storage type): cos(theta1) ~ 2^-k, k = 4 .. 50 (float) or 110 (double), "
      "on both sides: intended then rounded (the exact sign is the rounded pair's), exactly "
      "reached on normals about the axes' 30 and 14.5 deg cones, and I·N = 0 exactly with every "
      "component non-zero; eta pairs 1/1.5, 1.5/1, 1/1, and an equal-indices batch (1.5/1.5) "
      "opening with I = (1, -0, 0), N = (0, 0, 1). The float 1/1.5 rounded batch opens with a "
      "ray whose exact I·N is +2.45e-9 (leaving, TIR) and whose float dot product is 0.";
  for (const EtaPair& e : {EtaPair{"1", "1.5"}, {"1.5", "1"}, {"1", "1"}}) {
    const std::string pl = pair_label(e.eta1, e.eta2);
    const bool literal = t.storage == Storage::float32 && std::string(e.eta2) == "1.5";
    m.batch("c1 ~ 2^-k intended, random off-axis normals, rounded " + pl, value(e.eta1),
            value(e.eta2), [&t, literal, rays = m.rays](Rng& rng, std::size_t k, double, double) {
              if (literal && k == 0)  // float's dot product is 0 here: the side is the exact sign
                return Pair{{-0x1.ee5e82p-2, 0x1.b210bap-2, 0x1.885a48p-1},
                            {0x1.c04954p-1, 0x1.01751ep-2, 0x1.a66e96p-2}};
              return rounded_grazing(rng, t, grazing_exponent(t, k, rays), k % 2 == 1);
            });
    m.batch("c1 = 2^-k exactly, normals on cones about the axes " + pl, value(e.eta1),
            value(e.eta2), [&t, rays = m.rays](Rng& rng, std::size_t k, double, double) {
              return cone_grazing(rng, t, grazing_exponent(t, k, rays), k % 2 == 1);
            });
    m.batch("c1 = 0 exactly, off-axis normals " + pl, value(e.eta1), value(e.eta2),
            [&t](Rng& rng, std::size_t, double, double) { return zero_dot_rotated(rng, t); });
  }
  m.batch("equal indices " + pair_label("1.5", "1.5"), 1.5, 1.5,
          [&t, rays = m.rays](Rng& rng, std::size_t k, double, double) {
            // Equal indices pass the ray unchanged (T = I); a radicand > 0 test calls it TIR.
            if (k == 0) return Pair{{1.0, -0.0, 0.0}, {0.0, 0.0, 1.0}};
            const int level = grazing_exponent(t, k, rays);
            switch (k % 3) {
              case 0:
                return zero_dot_rotated(rng, t);
              case 1:
                return rounded_grazing(rng, t, level, (k / 3) % 2 == 1);
              default:
                return cone_grazing(rng, t, level, (k / 3) % 2 == 1);
            }
          });
}

/// I from the side whose eta = eta_i/eta_t > 1 with cos^2(theta2) = cos2 EXACTLY up to a few u
/// even for eta = 2^20: N is a (signed, permuted) axis, so |I x N|^2 = I_x^2 + I_y^2 is carried by
/// the two small components of I, whose rounding is relative. (About a random normal, rounding I
/// moves cos^2(theta2) by ~2 eta u: 1/8 at eta = 2^20 in float.)
Pair axis_critical(Rng& rng, const Traits& t, Q eta, Q cos2, bool leaving) {
  const Q s = math::sqrt((Q(1) - cos2) / (eta * eta));
  const V dir = random_tangent(rng, V{0, 0, 1});
  const double x = store(t, s * dir.x), y = store(t, s * dir.y);
  const double z = store(t, math::sqrt(Q(1) - Q(x) * Q(x) - Q(y) * Q(y)));
  return shuffle_axes(rng, {{x, y, leaving ? z : -z}, {0.0, 0.0, 1.0}});
}

void make_large_ratio(Maker& m) {
  const Traits& t = m.t;
  m.family.description =
      "Relative index 4, 10, 16, 256, 1000, 1e4, 2^16, 2^20 and the inverses (1 -> R and R -> 1): "
      "from the dense side theta2 over (0, 90 deg) (sin or cos of theta2 uniform), i.e. near "
      "normal "
      "incidence (sin(theta1) = sin(theta2)/eta); near the critical angle on both sides (|cos^2 "
      "theta2| >= 128 u, half "
      "on axis normals where the target survives rounding, and every 4th ray inside the 64 u "
      "band); from the rare side the general mixture; at eta = 10, cos^2 theta2 = 150 .. 600 u. "
      "The float 1 -> 1000 dense batch opens with a ray at theta2 = 45 deg.";
  for (const char* ratio : {"4", "10", "16", "256", "1000", "1e4", "65536", "1048576"}) {
    for (const bool dense_first : {false, true}) {
      const char* e1 = dense_first ? ratio : "1";
      const char* e2 = dense_first ? "1" : ratio;
      const std::string pl = pair_label(e1, e2);
      // The dense side is medium 1 (entering, I·N < 0) for R -> 1 and medium 2 otherwise.
      const bool dense_leaving = !dense_first;
      const bool literal =
          t.storage == Storage::float32 && !dense_first && std::string(ratio) == "1000";
      m.batch("dense side, theta2 over (0, 90 deg) " + pl, value(e1), value(e2),
              [&t, dense_leaving, literal](Rng& rng, std::size_t k, double eta1, double eta2) {
                if (literal && k == 0)  // theta2 = 45 deg, leaving eta = 1000 near normal
                  return Pair{{0x1.ea898ep-1, -0x1.24133cp-2, -0x1.b943d8p-6},
                              {0x1.ea8906p-1, -0x1.2427f6p-2, -0x1.adc0acp-6}};
                const Q eta = dense_leaving ? Q(eta2) / Q(eta1) : Q(eta1) / Q(eta2);
                // Alternately sin(theta2) and cos(theta2) uniform: theta2 spread over the
                // whole quadrant without a libm sine.
                const Q w = rng.uniform(1e-6, 1.0 - 1e-6);
                const Q sin_t = k % 2 ? w : math::sqrt(Q(1) - w * w);
                return with_random_normal(rng, t, [&](Rng& g, const V& n) {
                  return at_sine(n, random_tangent(g, n), sin_t / eta, dense_leaving);
                });
              });
      m.batch("dense side near the critical angle " + pl, value(e1), value(e2),
              [&t, dense_leaving](Rng& rng, std::size_t k, double eta1, double eta2) {
                const Q eta = dense_leaving ? Q(eta2) / Q(eta1) : Q(eta1) / Q(eta2);
                const double sign = (k / 4) % 2 ? -1.0 : 1.0;
                switch (k % 4) {
                  case 3:  // inside the 64 u band, where either status is accepted
                    return axis_critical(rng, t, eta, sign * rng.log_uniform(2 * t.u, 32 * t.u),
                                         dense_leaving);
                  case 1:
                    return axis_critical(rng, t, eta, sign * rng.log_uniform(128 * t.u, 1e-2),
                                         dense_leaving);
                  default: {
                    const double cos2 = sign * rng.log_uniform(128 * t.u, 1e-2);
                    return with_random_normal(rng, t, [&](Rng& g, const V& n) {
                      return near_critical(g, n, eta, cos2, dense_leaving);
                    });
                  }
                }
              });
      m.batch("rare side " + pl, value(e1), value(e2),
              [&t, dense_leaving](Rng& rng, std::size_t k, double eta1, double eta2) {
                return mixed_ray(rng, t, k, eta1, eta2,
                                 dense_leaving ? Sides::entering : Sides::leaving);
              });
      if (std::string(ratio) == "10") {
        // Near the critical angle at eta = 10, c1^2 carries an absolute error ~u, amplified by
        // eta^2 = 100: cos^2 theta2 = +186 u is refraction, which no float form may call TIR.
        m.batch("dense side, cos^2 theta2 = 150 .. 600 u " + pl, value(e1), value(e2),
                [&t, dense_leaving](Rng& rng, std::size_t, double eta1, double eta2) {
                  const Q eta = dense_leaving ? Q(eta2) / Q(eta1) : Q(eta1) / Q(eta2);
                  const double cos2 = rng.log_uniform(150 * t.u, 600 * t.u);
                  return with_random_normal(rng, t, [&](Rng& g, const V& n) {
                    return near_critical(g, n, eta, cos2, dense_leaving);
                  });
                });
      }
    }
  }
}

std::string hex_pair_label(double eta1, double eta2) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%a->%a)", eta1, eta2);
  return buf;
}

void make_subnormal_index(Maker& m) {
  const Traits& t = m.t;
  m.family.description =
      "Indices subnormal in the storage type (both, or one of them with a normal partner), "
      "ratios 1/3 .. 2^20 inside the accepted [2^-20, 2^20], and indices at the largest finite "
      "value of the storage type with ratios near 1; the general mixture of rays on both sides.";
  const bool f = t.storage == Storage::float32;
  const double max = largest_finite(t);
  const double below_max = f ? 0x1.fffffcp127 : 0x1.ffffffffffffep1023;
  const std::array<std::pair<double, double>, 10> pairs{{
      {f ? 0x1p-149 : 0x1p-1074, f ? 0x1.8p-148 : 0x1.8p-1073},  // float-fast refuses it
      {f ? 0x1.8p-148 : 0x1.8p-1073, f ? 0x1p-149 : 0x1p-1074},
      {f ? 0x1.4p-135 : 0x1.4p-1060, f ? 0x1.4p-135 : 0x1.4p-1060},
      {f ? 0x1p-126 : 0x1p-1022, f ? 0x1p-140 : 0x1p-1036},  // normal / subnormal, 2^14
      {f ? 0x1p-140 : 0x1p-1036, f ? 0x1p-126 : 0x1p-1022},
      {f ? 0x1p-129 : 0x1p-1054, f ? 0x1.8p-149 : 0x1.8p-1074},  // ratio 2^20 / 1.5
      {max, max},
      {max, 0.75 * max},
      {0.75 * max, max},
      {below_max, max},
  }};
  for (const auto& [eta1, eta2] : pairs) {
    m.batch(hex_pair_label(eta1, eta2), eta1, eta2,
            [&t](Rng& rng, std::size_t k, double e1, double e2) {
              return mixed_ray(rng, t, k, e1, e2, Sides::both);
            });
  }
}

void make_huge_index(Maker& m) {
  const Traits& t = m.t;
  m.family.description =
      "Indices from 2^126 (2^1022 in double) to the largest finite value of the storage type: "
      "ratios 1.5, 1 + 2^-10 and 2^20 (both ways) at the bottom and the top of that range (the "
      "largest value against 1 is in absurd-ratio); exact normal incidence (every 4th ray) and "
      "the general mixture of rays on both sides. A relaxed division's reciprocal of such an "
      "index is subnormal (SSE/AVX rcpps flushes it to 0).";
  const double max = largest_finite(t);
  const double bottom = t.storage == Storage::float32 ? 0x1p126 : 0x1p1022;
  const double near_one = 1 + 0x1p-10;
  const std::array<std::pair<double, double>, 8> pairs{{
      {bottom, 1.5 * bottom},
      {1.5 * bottom, bottom},
      {bottom, near_one * bottom},
      {max, max / near_one},
      {max / 1.5, max},
      {max, max * 0x1p-20},
      {max * 0x1p-20, max},
      {bottom * 0x1p-20, bottom},
  }};
  for (const auto& [eta1, eta2] : pairs) {
    m.batch(hex_pair_label(eta1, eta2), eta1, eta2,
            [&t](Rng& rng, std::size_t k, double e1, double e2) -> Pair {
              if (k % 4 == 0) {
                const Vec3<double> n = store(t, random_unit(rng));
                return {rng.coin() ? n : -n, n};
              }
              return mixed_ray(rng, t, k, e1, e2, Sides::both);
            });
  }
}

/// Random off-axis unit N and I over the chosen hemisphere, I then scaled by 2^e and rounded
/// (subnormal components lose bits); redrawn until the STORED pair keeps |cos(theta1)| >=
/// 2^12 u, so that coarse subnormal components cannot make a grazing ray by accident.
/// I_hat·N_hat of a stored I (any non-zero length) and a unit n_hat, in __float128: products of
/// stored values are exact there, so the sign and size are right far below 2^12 u.
Q stored_cosine(const Vec3<double>& i, const V& n_hat) {
  const V iq = widen(i);
  return dot(iq, n_hat) / math::sqrt(dot(iq, iq));
}

Pair scaled_incident(Rng& rng, const Traits& t, int e, bool leaving) {
  for (;;) {
    const Vec3<double> n = rotated_unit(rng, t);
    const V nq = math::normalize(widen(n));
    const Vec3<double> i = store(t, hemisphere(rng, nq, leaving, t.min_c1) * math::ldexp(Q(1), e));
    if (math::is_zero(i)) continue;
    const Q c1 = stored_cosine(i, nq);
    if (math::fabs(c1) >= Q(t.min_c1) && (c1 > 0) == leaving) return {i, n};
  }
}

void make_scaled_incident(Maker& m) {
  const Traits& t = m.t;
  m.family.unit_incident = false;
  const bool f = t.storage == Storage::float32;
  m.family.description =
      "Incident vectors of subnormal length (2^-147 .. 2^-127 in float, 2^-1072 .. 2^-1023 in "
      "double: I·N and |I|^2 underflow) and of huge length (2^100 .. 2^126 in float, 2^990 .. "
      "2^1022 in double: |I|^2 overflows), unit off-axis N, both sides, for every method; the "
      "float 1/1.5 subnormal batch opens with I = (-0x1p-147, -0x1.8p-148, 0x1.ep-146).";
  const int tiny_lo = f ? -147 : -1072, tiny_hi = f ? -127 : -1023;
  const int huge_lo = f ? 100 : 990, huge_hi = f ? 126 : 1022;
  for (const EtaPair& e : {EtaPair{"1", "1.5"}, {"1.5", "1"}}) {
    const std::string pl = pair_label(e.eta1, e.eta2);
    const bool literal = f && std::string(e.eta2) == "1.5";
    m.batch("|I| subnormal " + pl, value(e.eta1), value(e.eta2),
            [&t, literal, tiny_lo, tiny_hi](Rng& rng, std::size_t k, double, double) {
              if (literal && k == 0) {
                // On the unscaled I, a side test underflows to I·N = 0: the side must survive it.
                const Vec3<double> i{-0x1p-147, -0x1.8p-148, 0x1.ep-146};
                for (;;) {
                  const Vec3<double> n = rotated_unit(rng, t);
                  if (math::fabs(stored_cosine(i, math::normalize(widen(n)))) >= Q(t.min_c1))
                    return Pair{i, n};
                }
              }
              const int ex =
                  tiny_lo +
                  static_cast<int>(rng.below(static_cast<std::uint64_t>(tiny_hi - tiny_lo + 1)));
              return scaled_incident(rng, t, ex, k % 2 == 1);
            });
    m.batch("|I| huge " + pl, value(e.eta1), value(e.eta2),
            [&t, huge_lo, huge_hi](Rng& rng, std::size_t k, double, double) {
              const int ex =
                  huge_lo +
                  static_cast<int>(rng.below(static_cast<std::uint64_t>(huge_hi - huge_lo + 1)));
              return scaled_incident(rng, t, ex, k % 2 == 1);
            });
  }
}

void make_non_unit_both(Maker& m) {
  const Traits& t = m.t;
  m.family.unit_incident = false;
  m.family.unit_normal = false;
  m.family.description =
      "I and N both of non-unit length, drawn independently: near 1 (1 +- 100 .. 500 u), "
      "moderate (0.25 .. 4, log-uniform) and far (2^-40 .. 2^-39 or 2^40 .. 2^41, so |I|^2 |N|^2 "
      "overflows float); random directions, both sides, |cos(theta1)| >= 2^12 u.";
  using Length = double (*)(Rng&, const Traits&);
  const std::array<std::pair<const char*, Length>, 3> kinds{{
      {"|I|, |N| = 1 +- 100..500 u ",
       [](Rng& rng, const Traits& tr) {
         return 1 + rng.sign() * tr.u * static_cast<double>(100 + rng.below(401));
       }},
      {"|I|, |N| in 0.25..4 ", [](Rng& rng, const Traits&) { return rng.log_uniform(0.25, 4); }},
      {"|I|, |N| ~ 2^-40 or 2^40 ",
       [](Rng& rng, const Traits&) {
         return std::ldexp(1 + rng.uniform(), rng.coin() ? 40 : -40);
       }},
  }};
  for (const EtaPair& e : {EtaPair{"1", "1.5"}, {"1.5", "1"}}) {
    for (const auto& [label, length] : kinds) {
      m.batch(label + pair_label(e.eta1, e.eta2), value(e.eta1), value(e.eta2),
              [&t, length](Rng& rng, std::size_t k, double, double) {
                const V n = random_unit(rng);
                const V i = hemisphere(rng, n, k % 2 == 1, t.min_c1);
                const Q len_i = length(rng, t), len_n = length(rng, t);
                return Pair{store(t, i * len_i), store(t, n * len_n)};
              });
    }
  }
}

using MakeFn = void (*)(Maker&);
struct Entry {
  const char* name;
  MakeFn make;
};
constexpr std::array<Entry, 17> kFamilies{{{"normal", make_normal},
                                           {"grazing", make_grazing},
                                           {"critical", make_critical},
                                           {"eta-near-1", make_eta_near_1},
                                           {"thin-air", make_thin_air},
                                           {"extreme-ratio", make_extreme_ratio},
                                           {"absurd-ratio", make_absurd_ratio},
                                           {"non-unit", make_non_unit},
                                           {"leaving", make_leaving},
                                           {"subnormal", make_subnormal},
                                           {"invalid", make_invalid},
                                           {"grazing-rotated", make_grazing_rotated},
                                           {"large-ratio", make_large_ratio},
                                           {"subnormal-index", make_subnormal_index},
                                           {"scaled-incident", make_scaled_incident},
                                           {"non-unit-both", make_non_unit_both},
                                           {"huge-index", make_huge_index}}};

std::uint64_t family_seed(std::uint64_t seed, std::string_view name) {
  return splitmix64(seed ^ fnv1a(name));
}

}  // namespace

std::size_t Family::ray_count() const {
  std::size_t n = 0;
  for (const Batch& b : batches) n += b.incident.size();
  return n;
}

double unit_roundoff(Storage storage) {
  return traits(storage).u;
}

double round_to(Storage storage, double x) {
  return store(traits(storage), Q(x));
}

std::vector<std::string> family_names() {
  std::vector<std::string> names;
  for (const Entry& e : kFamilies) names.emplace_back(e.name);
  return names;
}

Family make_family(std::string_view name, std::size_t rays_per_batch, std::uint64_t seed,
                   Storage storage) {
  if (rays_per_batch == 0) {
    throw std::invalid_argument("hard_cases::make_family: rays_per_batch must be >= 1");
  }
  for (const Entry& e : kFamilies) {
    if (name != e.name) continue;
    const Traits t = traits(storage);
    Maker m{t, rays_per_batch, family_seed(seed, name), Family{}};
    m.family.name = e.name;
    e.make(m);
    return std::move(m.family);
  }
  std::string known;
  for (const Entry& e : kFamilies) known += std::string(known.empty() ? "" : ", ") + e.name;
  throw std::invalid_argument("hard_cases::make_family: unknown family '" + std::string(name) +
                              "' (known: " + known + ")");
}

std::vector<Family> all_families(std::size_t rays_per_batch, std::uint64_t seed, Storage storage) {
  std::vector<Family> out;
  for (const Entry& e : kFamilies)
    out.push_back(make_family(e.name, rays_per_batch, seed, storage));
  return out;
}

Family standard_workload(std::size_t n, std::uint64_t seed, Storage storage) {
  const Traits t = traits(storage);
  Maker m{t, n, family_seed(seed, "standard"), Family{}};
  m.family.name = "standard";
  m.family.description =
      "The typical batch: random unit N, random unit I over the hemisphere facing N (I·N < 0, "
      "|cos(theta1)| >= 2^12 u), eta1 = 1.0, eta2 = 1.5.";
  m.batch("random rays " + pair_label("1", "1.5"), 1.0, 1.5,
          [&t](Rng& rng, std::size_t, double, double) {
            return with_random_normal(
                rng, t, [&](Rng& g, const V& nq) { return hemisphere(g, nq, false, t.min_c1); });
          });
  return std::move(m.family);
}

}  // namespace refract::hard_cases
