// Polarisation: the Stokes vectors of R and T from each ray's incident Stokes vector,
// by the Mueller matrices of the interface's complex amplitudes: a bare dielectric's, a
// conductor's, a coated interface's (kernels/polarisation.cl). Checked
// against Jones calculus in long double (the field itself carried through the s/p split and the
// exact complex Fresnel amplitudes, then projected on the outgoing ray's frame), and against the
// physics every Mueller matrix must keep: degree of polarisation <= 1, reflection at Brewster's
// angle fully s-polarised, energy (S0 of R + S0 of T = S0 in, for a lossless interface).
//
// Conventions as everywhere: I points towards the surface; N is unit and points into medium 1
// (the interface's outside); the Stokes frame is that of <refract/outputs.h>.
#include <gtest/gtest.h>

#include <array>
#include <bit>
#include <cmath>
#include <complex>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "refract/effects.hpp"
#include "refract/kernel_source.hpp"
#include "refract/scene.hpp"
#include "refract/scene_tracer.hpp"
#include "support.hpp"

namespace refract::test {
namespace {

using LD = long double;
using C = std::complex<LD>;

std::string scientific(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3e", v);
  return text;
}

Engine& engine() {
  static Engine e;
  return e;
}

constexpr double kGlass = 1.5;

/// Vacuum over glass (index 1.5): the textbook air -> glass interface, both sides traced.
scene::Scene glass_scene(bool with_reflectance) {
  scene::Builder b("vacuum-glass");
  b.material("glass", kGlass)
      .interface("surface", "vacuum", "glass");  // the catalogue's vacuum: n = 1
  if (with_reflectance) b.output("status").output("reflectance");
  for (const auto& row : output_table)
    if (std::string_view(row.name).starts_with("stokes_")) b.output(std::string(row.name));
  return b.build();
}

struct Rays {
  std::vector<double> incident, normal;
  std::array<std::vector<double>, 4> stokes;
  std::size_t size() const { return incident.size() / 3; }
  void add(const Vec3<double>& i, const Vec3<double>& n, const std::array<double, 4>& s) {
    incident.insert(incident.end(), {i.x, i.y, i.z});
    normal.insert(normal.end(), {n.x, n.y, n.z});
    for (int c = 0; c < 4; ++c) stokes[c].push_back(s[c]);
  }
};

/// Every output the tracer writes, by output; poisoned first, checked written.
template <class Real>
struct Traced {
  PerOutput<std::vector<Real>> values;
  std::vector<std::uint8_t> status;
  const std::vector<Real>& r(int c) const {
    return values[static_cast<Output>(static_cast<int>(Output::stokes_reflected_s0) + c)];
  }
  const std::vector<Real>& t(int c) const {
    return values[static_cast<Output>(static_cast<int>(Output::stokes_transmitted_s0) + c)];
  }
};

template <class Real>
Traced<Real> trace(SceneTracer& tracer, const Rays& rays) {
  const std::size_t n = rays.size();
  auto real = [](const std::vector<double>& v) { return std::vector<Real>(v.begin(), v.end()); };
  const std::vector<Real> i = real(rays.incident), nn = real(rays.normal),
                          s0 = real(rays.stokes[0]), s1 = real(rays.stokes[1]),
                          s2 = real(rays.stokes[2]), s3 = real(rays.stokes[3]);
  SceneRays<Real> in;
  in.incident = i;
  in.normal = nn;
  in.stokes_s0 = s0;
  in.stokes_s1 = s1;
  in.stokes_s2 = s2;
  in.stokes_s3 = s3;
  const Outputs o = tracer.outputs();
  Traced<Real> t;
  SceneResults<Real> out;
#define REFRACT_SIZE(name, NAME, KIND, DEFAULT)                                                    \
  if (o.name && detail::KIND != ElementKind::byte)                                                 \
    t.values.name.assign((detail::KIND == ElementKind::vector ? 3 : 1) * n, poison_value<Real>()); \
  if constexpr (detail::KIND != ElementKind::byte) out.name = t.values.name;
  REFRACT_OUTPUTS(REFRACT_SIZE)
#undef REFRACT_SIZE
  if (o.status) t.status.assign(n, kPoisonStatus);
  out.status = t.status;
  tracer.trace(in, out);
  for (const auto& row : output_table)
    for (std::size_t k = 0; k < t.values[row.id].size(); ++k)
      EXPECT_FALSE(is_poison(t.values[row.id][k]))
          << row.name << " element " << k << " never written";
  for (std::size_t k = 0; k < t.status.size(); ++k) EXPECT_LE(t.status[k], 2) << "ray " << k;
  return t;
}

// ---- The reference: Jones calculus in long double ----

struct V {
  LD x, y, z;
};
V operator*(LD a, V v) {
  return {a * v.x, a * v.y, a * v.z};
}
V operator+(V a, V b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
LD dot(V a, V b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
V cross(V a, V b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
V unit(V a) {
  return (1 / std::sqrt(dot(a, a))) * a;
}
/// Duff et al. 2017: the first tangent of the orthonormal basis of d (outputs.h's frame).
V reference_x(V d) {
  const LD sign = std::copysign(LD(1), d.z), a = -1 / (sign + d.z), b = d.x * d.y * a;
  return {1 + sign * d.x * d.x * a, sign * b, -sign * d.x};
}
struct Field {
  C x, y, z;
};
Field operator*(C a, V v) {
  return {a * v.x, a * v.y, a * v.z};
}
Field operator+(Field a, Field b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
C dot(Field e, V v) {
  return e.x * v.x + e.y * v.y + e.z * v.z;
}
std::array<LD, 4> stokes(C ex, C ey) {
  const C c = std::conj(ex) * ey;
  return {std::norm(ex) + std::norm(ey), std::norm(ex) - std::norm(ey), 2 * c.real(), 2 * c.imag()};
}
struct Expected {
  std::array<LD, 4> r, t;
};
/// An interface's amplitudes for one ray in the s/p basis of polarisation.cl: r_s, r_p, and
/// t_s, t_p (total fields) with `power` the weight of T's Stokes vector (0: no T).
struct Amplitudes {
  C rs, rp, ts, tp;
  LD power = 0;
};
/// The amplitudes from ci = cos(theta_i), eta = n_i/n_t of the bare interface, ct its complex
/// cos(theta_t), and the side the ray comes from.
using AmplitudesOf = std::function<Amplitudes(LD ci, LD eta, C ct, bool leaving)>;

/// A bare dielectric's exact Fresnel amplitudes (ct = i kappa under TIR, the root std::sqrt
/// gives); T's power weighted by ct/(eta ci).
Amplitudes dielectric(LD ci, LD eta, C ct, bool) {
  Amplitudes a{(eta * ci - ct) / (eta * ci + ct), (ci - eta * ct) / (ci + eta * ct),
               2 * eta * ci / (eta * ci + ct), 2 * eta * ci / (ci + eta * ct)};
  if (ct.imag() == 0) a.power = ct.real() / (eta * ci);
  return a;
}

/// The field Ex x + Ey y of the incident ray (its frame), split into s and p, each multiplied by
/// its amplitude, recombined in the outgoing rays' s/p axes and projected on their frames; T
/// leaves in the bare interface's direction.
Expected jones(V i, V n, LD eta1, LD eta2, C ex, C ey,
               const AmplitudesOf& amplitudes = dielectric) {
  const V d = unit(i);
  const bool leaving = dot(d, n) > 0;
  const V nn = leaving ? LD(-1) * n : n;
  const LD eta = leaving ? eta2 / eta1 : eta1 / eta2;
  const LD ci = -dot(d, nn);
  const V x_in = reference_x(d), y_in = cross(d, x_in);
  const Field e = ex * x_in + ey * y_in;
  V s = cross(nn, d);
  s = dot(s, s) <= 1e-30L ? x_in : unit(s);
  const C es = dot(e, s), ep = dot(e, cross(d, s));
  const C ct = std::sqrt(C(1 - eta * eta * (1 - ci * ci)));
  const Amplitudes a = amplitudes(ci, eta, ct, leaving);
  Expected x{};
  const V dr = d + (2 * ci) * nn, xr = reference_x(dr);
  const Field er = (a.rs * es) * s + (a.rp * ep) * cross(dr, s);
  x.r = stokes(dot(er, xr), dot(er, cross(dr, xr)));
  if (a.power > 0) {
    const V dt = unit(eta * d + (eta * ci - ct.real()) * nn), xt = reference_x(dt);
    const Field et = (a.ts * es) * s + (a.tp * ep) * cross(dt, s);
    x.t = stokes(dot(et, xt), dot(et, cross(dt, xt)));
    for (LD& v : x.t) v *= a.power;
  }
  return x;
}

/// Rays at random orientations (random N, random azimuth of the plane of incidence), at angles
/// of incidence 0 .. 89.9 degrees from both sides (from the glass: TIR past 41.8 degrees), each
/// with a random fully polarised state Ex, Ey, and a set of unpolarised ones.
struct Sample {
  Rays rays;
  std::vector<std::pair<C, C>> fields;  // empty pair for the unpolarised rays
  std::vector<bool> unpolarised;
};
Sample sample(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  Sample s;
  for (int k = 0; k <= 1800; ++k) {
    const double th = (k % 900) * 0.1 * std::numbers::pi / 180;
    const bool leaving = k >= 900 || k == 1800;
    const Vec3<double> n = random_unit(rng);
    Vec3<double> t = random_unit(rng);
    const double tn = t.x * n.x + t.y * n.y + t.z * n.z;
    t = {t.x - tn * n.x, t.y - tn * n.y, t.z - tn * n.z};
    const double tl = std::sqrt(t.x * t.x + t.y * t.y + t.z * t.z);
    const double c = leaving ? std::cos(th) : -std::cos(th);
    const Vec3<double> i{std::sin(th) * t.x / tl + c * n.x, std::sin(th) * t.y / tl + c * n.y,
                         std::sin(th) * t.z / tl + c * n.z};
    for (int polarised = 0; polarised < 2; ++polarised) {
      const C ex(2 * uniform01(rng) - 1, 2 * uniform01(rng) - 1),
          ey(2 * uniform01(rng) - 1, 2 * uniform01(rng) - 1);
      const std::array<LD, 4> st = polarised ? stokes(ex, ey) : std::array<LD, 4>{1, 0, 0, 0};
      s.rays.add(i, n, {double(st[0]), double(st[1]), double(st[2]), double(st[3])});
      s.fields.push_back({ex, ey});
      s.unpolarised.push_back(!polarised);
    }
  }
  return s;
}

template <class Real>
V as_v(const std::vector<double>& v, std::size_t k) {
  return {LD(Real(v[3 * k])), LD(Real(v[3 * k + 1])), LD(Real(v[3 * k + 2]))};
}

// ---- Conductors and coatings: their complex amplitudes ----

constexpr LD kPi = std::numbers::pi_v<LD>;

/// Glass (1.5) over the catalogue's gold, evaluated at the d line (the scene has no wavelength).
scene::Scene gold_scene() {
  return scene::Builder("glass-gold")
      .material("glass", kGlass)
      .interface("mirror", "glass", "gold")
      .output("status")
      .output("reflectance")
      .output("stokes_reflected_s0")
      .output("stokes_reflected_s1")
      .output("stokes_reflected_s2")
      .output("stokes_reflected_s3")
      .output("stokes_transmitted_s0")
      .output("stokes_transmitted_s1")
      .output("stokes_transmitted_s2")
      .output("stokes_transmitted_s3")
      .build();
}
materials::ComplexIndex gold_index() {
  return gold_scene().material("gold").complex_index(materials::d_line_nm);
}

/// A conductor n + ik under a dielectric n1: the dielectric's formulas with the complex ratio
/// eta = n1/(n + ik) and cos(theta_t) = eta u, u = sqrt(((n + ik)/n1)^2 - sin^2) with Im u >= 0
/// (the wave decays into the metal; the principal root). No T.
AmplitudesOf conductor(LD n1, LD n, LD k) {
  return [=](LD ci, LD, C, bool) {
    const C rel = C(n, k) / n1, eta = LD(1) / rel;
    const C ct = eta * std::sqrt(rel * rel - C(1 - ci * ci));
    return Amplitudes{(eta * ci - ct) / (eta * ci + ct), (ci - eta * ct) / (ci + eta * ct), 0, 0,
                      0};
  };
}

struct FilmLayer {
  LD n, nm;
  LD kappa = 0;  // the library's n + i kappa: kappa > 0 absorbs
};
/// Outside (index 1.5) | a 1.2 layer (80 nm) | a 2.1 layer (60 nm) | inside 1.7: from outside,
/// past 53.1 degrees (arcsin 1.2/1.5) the 1.2 layer is evanescent and the light tunnels through it
/// (frustrated TIR); from inside, past 61.9 degrees the outside is evanescent (TIR).
constexpr double kFilmOut = 1.5, kFilmIn = 1.7;
const std::vector<FilmLayer> kThick = {{1.2, 80}, {2.1, 60}};
const std::vector<FilmLayer> kZero = {{1.2, 0}, {2.1, 0}};

scene::Scene coated_scene(const std::vector<FilmLayer>& layers, bool with_reflectance = true) {
  scene::Builder b(layers[0].nm > 0 ? "coated" : "coated, zero thickness");
  b.material("outside", kFilmOut).material("inside", kFilmIn);
  std::vector<scene::Layer> coating;
  for (std::size_t j = 0; j < layers.size(); ++j) {
    b.material("layer" + std::to_string(j), double(layers[j].n));
    coating.push_back({"layer" + std::to_string(j), double(layers[j].nm)});
  }
  b.interface("coated", "outside", "inside", coating).output("status");
  if (with_reflectance) b.output("reflectance");
  for (const auto& row : output_table)
    if (std::string_view(row.name).starts_with("stokes_")) b.output(std::string(row.name));
  return b.build();
}

/// The coated interface from the boundary conditions, in complex long double, in the library's
/// phasor convention exp(i(k.r - omega t)) (docs/scenes.md), sharing nothing with the kernel's
/// characteristic matrices. In medium j (incident 0, the layers, the substrate) the wave's
/// normal component is k0 g_j, g_j = sqrt(n_j^2 - beta), beta = (n0 sin theta0)^2, the root with
/// Im g >= 0 (a decaying wave where it is imaginary). s: E_y = A e^{i k0 g z} + B e^{-i k0 g z}
/// and the tangential H proportional to g (A e^{..} - B e^{..}); p: the same with H_y for E_y and
/// g/n^2 for g. Both are continuous at every boundary: from the substrate (A = 1, B = 0) back to
/// the incident medium, A_j = (F + G/q_j)/(2 P_j), B_j = P_j (F - G/q_j)/2 with F, G the next
/// medium's field and its q-weighted difference at the boundary and P_j = e^{i k0 g_j d_j}; then
/// r = B_0/A_0 and t = 1/A_0. The H amplitude's r and t are polarisation.cl's r_p and, times
/// n0/nt, its t_p (a bare interface gives the Fresnel amplitudes of `dielectric`). At the d line,
/// where the scene is evaluated. Layers and the inside may have a complex index n + i kappa
/// (kappa >= 0: then n^2 - beta has a positive imaginary part and the principal root g has
/// Im g > 0, the wave decaying as e^{i k0 g z}); a complex inside is a conductor: no T.
AmplitudesOf film(const std::vector<FilmLayer>& layers, LD n_out = kFilmOut, C n_in = kFilmIn) {
  return [=](LD ci, LD, C, bool leaving) {
    const C n0 = leaving ? n_in : C(n_out), nt = leaving ? C(n_out) : n_in;
    const LD beta = (n0 * n0).real() * (1 - ci * ci), k0 = 2 * kPi / LD(materials::d_line_nm);
    const C i1(0, 1);
    auto g_of = [&](C n) { return std::sqrt(n * n - beta); };  // Im >= 0
    C r[2], t[2];
    for (int p = 0; p < 2; ++p) {
      auto q_of = [&](C n) { return p ? g_of(n) / (n * n) : g_of(n); };
      C a = 1, b = 0, q_next = q_of(nt);  // the substrate: the transmitted wave alone
      for (std::size_t k = layers.size(); k-- > 0;) {
        // From the inside out in the order the ray meets the layers.
        const FilmLayer& l = layers[leaving ? layers.size() - 1 - k : k];
        const C f = a + b, g = q_next * (a - b), q = q_of(C(l.n, l.kappa));
        const C phase = std::exp(i1 * k0 * g_of(C(l.n, l.kappa)) * LD(l.nm));
        a = (f + g / q) / (LD(2) * phase);
        b = phase * (f - g / q) / LD(2);
        q_next = q;
      }
      const C f = a + b, g = q_next * (a - b), q0 = q_of(n0);
      const C a0 = (f + g / q0) / LD(2), b0 = (f - g / q0) / LD(2);
      r[p] = b0 / a0;
      t[p] = LD(1) / a0;
    }
    Amplitudes amp{r[0], r[1], 0, 0};
    const C gt = g_of(nt);
    if (nt.imag() == 0 && gt.imag() == 0 && gt.real() > 0) {
      amp.ts = t[0];
      amp.tp = t[1] * (n0 / nt);
      amp.power = gt.real() / (n0.real() * ci);
    }
    return amp;
  };
}

/// The catalogue's metals at the d line, where scenes without wavelengths evaluate them.
materials::ComplexIndex catalogue_index(const char* name) {
  return materials::from_catalogue(name).complex_index(materials::d_line_nm);
}

scene::Builder& with_stokes(scene::Builder& b) {
  for (const auto& row : output_table)
    if (std::string_view(row.name).starts_with("stokes_")) b.output(std::string(row.name));
  return b;
}

/// Outside 1.5 | 1.2 (80 nm) | the catalogue's silver (15 nm) | 2.1 + 0.2i (60 nm, a dielectric
/// with kappa) | inside 1.7: a metal beam splitter with an absorbing dielectric, whose 1.2 layer
/// turns evanescent from the outside past 53.1 degrees (frustrated TIR through the metal);
/// from inside, past 61.9 degrees, the outside is evanescent (attenuated total reflection).
std::vector<FilmLayer> lossy_layers() {
  const materials::ComplexIndex ag = catalogue_index("silver");
  return {{1.2, 80}, {ag.n, 15, ag.k}, {2.1, 60, 0.2}};
}
scene::Scene lossy_scene() {
  materials::Material absorbing = materials::constant("absorbing", 2.1);
  absorbing.absorption.kappa = 0.2;
  scene::Builder b("coated, absorbing");
  b.material("outside", kFilmOut)
      .material("inside", kFilmIn)
      .material("low", 1.2)
      .material("absorbing", absorbing)
      .interface(
          "coated", "outside", "inside",
          {scene::Layer{"low", 80}, scene::Layer{"silver", 15}, scene::Layer{"absorbing", 60}})
      .output("status")
      .output("reflectance");
  return with_stokes(b).build();
}

/// Vacuum | 1.38 (100 nm, MgF2-like) | the catalogue's aluminium: a protected mirror.
const std::vector<FilmLayer> kProtection = {{1.38, 100}};
scene::Scene protected_mirror_scene() {
  scene::Builder b("protected aluminium");
  b.material("mgf2", 1.38)
      .interface("mirror", "vacuum", "aluminium", {scene::Layer{"mgf2", 100}})
      .output("status")
      .output("reflectance");
  return with_stokes(b).build();
}

/// A test name from the tier's name (float-fast -> float_fast).
template <class T>
std::string tier_name(const ::testing::TestParamInfo<T>& p) {
  std::string s(to_string(p.param.precision));
  for (char& c : s)
    if (c == '-') c = '_';
  return s;
}

struct Tier {
  Precision precision;
  double jones_error;  // the largest |S_kernel - S_jones| / S0_in the tier achieves
  double dop_excess;   // the largest degree of polarisation - 1
};
class PolarisationTiers : public ::testing::TestWithParam<Tier> {};

/// The largest deviations of a traced sample from Jones calculus, and of the physics.
struct Deviations {
  double jones = 0;                    // max |S_kernel - S_jones| / S0_in
  double dop = -1;                     // max degree of polarisation - 1
  double energy = 0;                   // max |S0(R) + S0(T) - S0_in| / S0_in (lossless interfaces)
  double gain = -1;                    // max (S0(R) + S0(T) - S0_in) / S0_in (every interface)
  double absorbed = 1;                 // min 1 - (S0(R) + S0(T)) / S0_in (every interface)
  double unpolarised_reflectance = 0;  // max |S0(R) - reflectance| for unpolarised light
  int no_t = 0, invalid = 0;           // rays of status 1, of status 2
};

/// Compares every ray of `s` traced by `t` (eta1 outside, eta2 inside) with Jones calculus by
/// `amplitudes`; rays of status 2 must have both vectors 0, rays of status 1 no T.
template <class Traced>
Deviations compare_with_jones(const Traced& t, const Sample& s, LD eta1, LD eta2,
                              const AmplitudesOf& amplitudes, bool lossless) {
  using Real = std::decay_t<decltype(t.r(0)[0])>;
  Deviations w;
  for (std::size_t k = 0; k < s.rays.size(); ++k) {
    const V i = as_v<Real>(s.rays.incident, k), n = as_v<Real>(s.rays.normal, k);
    Expected x{};
    if (t.status[k] == 2) {
      ++w.invalid;
    } else if (s.unpolarised[k]) {
      // Unpolarised: the mean of two orthogonal states.
      const Expected a = jones(i, n, eta1, eta2, 1, 0, amplitudes),
                     b = jones(i, n, eta1, eta2, 0, 1, amplitudes);
      for (int c = 0; c < 4; ++c) {
        x.r[c] = (a.r[c] + b.r[c]) / 2;
        x.t[c] = (a.t[c] + b.t[c]) / 2;
      }
    } else {
      x = jones(i, n, eta1, eta2, s.fields[k].first, s.fields[k].second, amplitudes);
    }
    const double s0 = s.rays.stokes[0][k];
    for (int c = 0; c < 4; ++c)
      w.jones = std::max({w.jones, double(std::abs(t.r(c)[k] - x.r[c]) / s0),
                          double(std::abs(t.t(c)[k] - x.t[c]) / s0)});
    if (t.status[k] == 2) continue;
    auto dop_excess = [&](auto get) {
      const double q = get(1), u = get(2), v = get(3), i0 = get(0);
      return i0 > 0 ? std::sqrt(q * q + u * u + v * v) / i0 - 1 : -1;
    };
    w.dop = std::max({w.dop, dop_excess([&](int c) { return double(t.r(c)[k]); }),
                      dop_excess([&](int c) { return double(t.t(c)[k]); })});
    // A lossless interface: S0 of R and of T add up to S0 in; R's S0 is the unpolarised
    // reflectance for unpolarised light.
    const double out = double(t.r(0)[k]) + double(t.t(0)[k]);
    if (lossless) w.energy = std::max(w.energy, std::abs(out - s0) / s0);
    w.gain = std::max(w.gain, (out - s0) / s0);
    w.absorbed = std::min(w.absorbed, 1 - out / s0);
    if (s.unpolarised[k] && !t.values.reflectance.empty())
      w.unpolarised_reflectance = std::max(
          w.unpolarised_reflectance, std::abs(double(t.r(0)[k]) - double(t.values.reflectance[k])));
    if (t.status[k] == 1) {
      ++w.no_t;
      for (int c = 0; c < 4; ++c) EXPECT_EQ(t.t(c)[k], 0) << "no T under status 1, ray " << k;
    }
  }
  return w;
}

/// Traces `s` through scene `sc` in tier p (its storage type) and compares it
/// (compare_with_jones).
SceneTracer tracer_in(const scene::Scene& sc, Precision p) {
  TraceOptions options;
  options.precision = p;
  return SceneTracer(engine(), sc, options);
}

Deviations trace_and_compare(const scene::Scene& sc, Precision p, const Sample& s, LD eta1, LD eta2,
                             const AmplitudesOf& amplitudes, bool lossless) {
  SceneTracer tracer = tracer_in(sc, p);
  if (stores_double(p))
    return compare_with_jones(trace<double>(tracer, s.rays), s, eta1, eta2, amplitudes, lossless);
  return compare_with_jones(trace<float>(tracer, s.rays), s, eta1, eta2, amplitudes, lossless);
}

void record(const Deviations& w) {
  ::testing::Test::RecordProperty("max_error", scientific(w.jones));
  ::testing::Test::RecordProperty("dop_excess", scientific(w.dop));
  ::testing::Test::RecordProperty("energy_error", scientific(w.energy));
}

TEST_P(PolarisationTiers, MuellerMatricesMatchJonesCalculusAndKeepThePhysics) {
  const Tier tier = GetParam();
  if (needs_fp64(tier.precision) && !engine().device().fp64) GTEST_SKIP() << "no fp64";
  const Deviations w = trace_and_compare(glass_scene(true), tier.precision, sample(test_seed(1616)),
                                         1, kGlass, dielectric, true);
  EXPECT_GT(w.no_t, 800) << "the sample must reach past the critical angle";
  EXPECT_LE(w.jones, tier.jones_error);
  EXPECT_LE(w.dop, tier.dop_excess);
  EXPECT_LE(std::max(w.energy, w.unpolarised_reflectance), tier.jones_error);
  record(w);
}

INSTANTIATE_TEST_SUITE_P(Polarisation, PolarisationTiers,
                         // Measured (seed 1616): float 1.34e-5 against Jones calculus (near
                         // the critical angle, where cos(theta_t) = sqrt(k) turns rounding of k
                         // into sqrt(eps)-sized errors), 8.6e-6 energy, degree of polarisation
                         // 1 + 3.5e-6; double 1.23e-14, 1.92e-14 energy, 1 + 1.11e-14.
                         ::testing::Values(Tier{Precision::float32, 1.5e-5, 4e-6},
                                           Tier{Precision::float64, 2.5e-14, 1.5e-14}),
                         tier_name<Tier>);

TEST(Polarisation, BrewsterReflectionIsFullySPolarised) {
  // Unpolarised light from vacuum onto glass at tan(theta_B) = 1.5: R_p = 0, so the reflected
  // light is linearly polarised along s = N x d (here +y), whatever the frame.
  const double tb = std::atan(kGlass);
  for (Precision p : {Precision::float32, Precision::float64}) {
    if (needs_fp64(p) && !engine().device().fp64) continue;
    TraceOptions options;
    options.precision = p;
    SceneTracer tracer(engine(), glass_scene(false), options);
    Rays rays;
    rays.add({std::sin(tb), 0, -std::cos(tb)}, {0, 0, 1}, {1, 0, 0, 0});
    auto check = [&](const auto& t) {
      const double s0 = t.r(0)[0], q = t.r(1)[0], u = t.r(2)[0], v = t.r(3)[0];
      const double dop = std::sqrt(q * q + u * u + v * v) / s0;
      // The direction of the linear polarisation in R's frame, against s = +y.
      const V dr = {LD(std::sin(tb)), 0, LD(std::cos(tb))};
      const V xr = reference_x(dr), yr = cross(dr, xr);
      const double psi = std::atan2(u, q) / 2;
      const V e = LD(std::cos(psi)) * xr + LD(std::sin(psi)) * yr;
      RecordProperty(std::string("dop_") + std::string(to_string(p)), scientific(dop - 1));
      const double tol = p == Precision::float64 ? 1e-15 : 3e-7;
      EXPECT_NEAR(dop, 1, tol) << to_string(p);
      EXPECT_NEAR(std::abs(double(e.y)), 1, tol) << to_string(p);
      EXPECT_NEAR(v, 0, tol * s0) << "no circular part";
      // S0 = R_s / 2 of unpolarised light (R_p = 0).
      const double rs =
          std::pow((std::cos(tb) - kGlass * std::sqrt(1 - std::pow(std::sin(tb) / kGlass, 2))) /
                       (std::cos(tb) + kGlass * std::sqrt(1 - std::pow(std::sin(tb) / kGlass, 2))),
                   2);
      EXPECT_NEAR(s0, rs / 2, tol) << to_string(p);
    };
    if (p == Precision::float64)
      check(trace<double>(tracer, rays));
    else
      check(trace<float>(tracer, rays));
  }
}

template <class Real>
void expect_same(const std::vector<Real>& a, const std::vector<Real>& b, const char* what) {
  if (a.empty() || b.empty()) return;
  ASSERT_EQ(a.size(), b.size()) << what;
  using Bits = std::conditional_t<sizeof(Real) == 4, std::uint32_t, std::uint64_t>;
  for (std::size_t k = 0; k < a.size(); ++k)
    ASSERT_EQ(std::bit_cast<Bits>(a[k]), std::bit_cast<Bits>(b[k])) << what << " element " << k;
}

TEST(Polarisation, SpecialisedKernelIsBitIdenticalToEverythingOn) {
  const Sample s = sample(test_seed(16));
  // A bare dielectric (whose arithmetic the everything-on kernel must keep bit for bit), a
  // conductor and coated interfaces, lossless, absorbing and on a conductor (whose amplitudes
  // replace the dielectric's lane by lane).
  // The dielectric in every tier and width; the others in float x16 (its tail is one-ray
  // code: 3602 rays) and double x1, which between them run every path.
  for (const scene::Scene& sc : {glass_scene(false), gold_scene(), coated_scene(kThick),
                                 lossy_scene(), protected_mirror_scene()})
    for (Precision p : {Precision::float32, Precision::float64})
      for (int lanes : {1, 16}) {
        if (needs_fp64(p) && !engine().device().fp64) continue;
        if (sc.source != "vacuum-glass" && (p == Precision::float32) != (lanes == 16)) continue;
        SCOPED_TRACE(sc.source + " " + std::string(to_string(p)) + " x" + std::to_string(lanes));
        TraceOptions options;
        options.precision = p;
        options.rays_per_item = lanes;
        SceneTracer special(engine(), sc, options);
        SceneTracer all = SceneTracer::everything_on(engine(), sc, options);
        EXPECT_TRUE(all.config().polarisation);
        EXPECT_NE(special.config().key(), all.config().key());
        auto compare = [&](const auto& a, const auto& b) {
          for (int c = 0; c < 4; ++c) {
            expect_same(a.r(c), b.r(c), "stokes_reflected");
            expect_same(a.t(c), b.t(c), "stokes_transmitted");
          }
        };
        if (p == Precision::float64)
          compare(trace<double>(special, s.rays), trace<double>(all, s.rays));
        else
          compare(trace<float>(special, s.rays), trace<float>(all, s.rays));
      }
}

TEST(Polarisation, NoPolarisationNoCode) {
  SceneTracer plain(
      engine(), scene::Builder("glass").interface("a", "air", "N-BK7").output("status").build());
  const KernelConfig c = plain.config();
  EXPECT_FALSE(c.polarisation);
  const std::string source = batch_program_source(c);
  // (trace.cl calls it too, inside #if REFRACT_POLARISATION, which the preprocessor drops.)
  EXPECT_EQ(source.find("#line 1 \"polarisation.cl\""), std::string::npos);
  SceneTracer polarised(engine(), glass_scene(false));
  EXPECT_TRUE(polarised.config().polarisation);
  EXPECT_NE(batch_program_source(polarised.config()).find("#line 1 \"polarisation.cl\""),
            std::string::npos);
}

struct EffectTier {
  Precision precision;
  double conductor_error, coated_error;  // max |S_kernel - S_jones| / S0_in achieved
  double dop_excess, energy_error;
  double absorbing_error, coated_metal_error;  // the same for the absorbing coatings
};
class PolarisationEffectTiers : public ::testing::TestWithParam<EffectTier> {};

TEST_P(PolarisationEffectTiers, ConductorMatchesJonesCalculus) {
  const EffectTier tier = GetParam();
  if (needs_fp64(tier.precision) && !engine().device().fp64) GTEST_SKIP() << "no fp64";
  const materials::ComplexIndex gold = gold_index();
  const Deviations w = trace_and_compare(gold_scene(), tier.precision, sample(test_seed(1617)),
                                         kGlass, 1, conductor(kGlass, gold.n, gold.k), false);
  // From the glass every ray is reflected (status 1); from inside the metal it is invalid.
  EXPECT_EQ(w.no_t, 1800);
  EXPECT_EQ(w.invalid, 1802);
  EXPECT_LE(w.jones, tier.conductor_error);
  EXPECT_LE(w.dop, tier.dop_excess);
  EXPECT_LE(w.unpolarised_reflectance, tier.conductor_error);
  record(w);
}

TEST_P(PolarisationEffectTiers, CoatingMatchesJonesCalculusAndIsLossless) {
  const EffectTier tier = GetParam();
  if (needs_fp64(tier.precision) && !engine().device().fp64) GTEST_SKIP() << "no fp64";
  const Deviations w =
      trace_and_compare(coated_scene(kThick), tier.precision, sample(test_seed(1618)), kFilmOut,
                        kFilmIn, film(kThick), true);
  EXPECT_GT(w.no_t, 500) << "the sample must reach past the critical angle from inside";
  EXPECT_EQ(w.invalid, 0);
  EXPECT_LE(w.jones, tier.coated_error);
  EXPECT_LE(w.dop, tier.dop_excess);
  EXPECT_LE(w.energy, tier.energy_error);
  EXPECT_LE(w.unpolarised_reflectance, tier.energy_error);
  record(w);
}

// Complex indices: the silver beam splitter with an absorbing dielectric (rays from both sides)
// and a protected aluminium mirror (rays from the outside reflected, status 1, no T; from inside
// the metal invalid), against the boundary conditions with complex g. Light is only lost: S0(R)
// + S0(T) < S0(in) for every ray (near grazing incidence by as little as 0.1 %).
void expect_absorbing(const Deviations& w, double bound, Precision p, const char* what) {
  EXPECT_LE(w.jones, bound);
  EXPECT_LE(w.dop, bound);
  EXPECT_GT(w.absorbed, 0) << what << " only loses light";
  EXPECT_LE(w.unpolarised_reflectance, bound);
  record(w);
  std::printf("%s, %s: jones %.3g, dop - 1 %.3g, least absorbed %.3g\n", what,
              std::string(to_string(p)).c_str(), w.jones, w.dop, w.absorbed);
}

TEST_P(PolarisationEffectTiers, AbsorbingCoatingMatchesJonesCalculus) {
  const EffectTier tier = GetParam();
  if (needs_fp64(tier.precision) && !engine().device().fp64) GTEST_SKIP() << "no fp64";
  const Deviations w = trace_and_compare(lossy_scene(), tier.precision, sample(test_seed(1620)),
                                         kFilmOut, kFilmIn, film(lossy_layers()), false);
  EXPECT_GT(w.no_t, 500) << "the sample must reach past the critical angle from inside";
  EXPECT_EQ(w.invalid, 0);
  expect_absorbing(w, tier.absorbing_error, tier.precision, "absorbing coating");
}

TEST_P(PolarisationEffectTiers, CoatedConductorMatchesJonesCalculus) {
  const EffectTier tier = GetParam();
  if (needs_fp64(tier.precision) && !engine().device().fp64) GTEST_SKIP() << "no fp64";
  const materials::ComplexIndex al = catalogue_index("aluminium");
  const Deviations w =
      trace_and_compare(protected_mirror_scene(), tier.precision, sample(test_seed(1621)), 1, 1,
                        film(kProtection, 1, C(al.n, al.k)), false);
  EXPECT_EQ(w.no_t, 1800);
  EXPECT_EQ(w.invalid, 1802);
  expect_absorbing(w, tier.coated_metal_error, tier.precision, "coated conductor");
}

// The coating acts on the Stokes outputs whether or not a reflectance is listed beside them: the
// film's amplitudes are switched on by any output a coating changes.
TEST(Polarisation, CoatedStokesDoNotDependOnWhetherAReflectanceIsListed) {
  const scene::Scene with = coated_scene(kThick, true), without = coated_scene(kThick, false);
  const effects::Explained x = effects::analyse(without);
  EXPECT_TRUE(x.effects.film) << "stokes_* outputs of a coated interface need the film";
  SceneTracer a = tracer_in(with, Precision::float64), b = tracer_in(without, Precision::float64);
  if (!engine().device().fp64) GTEST_SKIP() << "no fp64";
  const Sample smp = sample(test_seed(1619));
  const auto ta = trace<double>(a, smp.rays), tb = trace<double>(b, smp.rays);
  for (int c = 0; c < 4; ++c) {
    expect_same(ta.r(c), tb.r(c), "stokes_reflected");
    expect_same(ta.t(c), tb.t(c), "stokes_transmitted");
  }
  // Unpolarised light: S0 of R is the coated reflectance (R_s + R_p)/2, not the bare one.
  const auto& reflectance = ta.values[Output::reflectance];
  std::size_t checked = 0;
  for (std::size_t k = 0; k < smp.rays.size(); ++k)
    if (smp.rays.stokes[1][k] == 0 && smp.rays.stokes[2][k] == 0 && smp.rays.stokes[3][k] == 0) {
      EXPECT_NEAR(tb.r(0)[k], smp.rays.stokes[0][k] * reflectance[k], 1e-12) << "ray " << k;
      ++checked;
    }
  EXPECT_GT(checked, 0u) << "the sample holds unpolarised rays";
}

INSTANTIATE_TEST_SUITE_P(
    Polarisation, PolarisationEffectTiers,
    // Measured (seeds 1617, 1618): float 6.7e-7 (gold) and 7.95e-6 (the
    // coating, against the boundary-condition reference `film`; near the
    // critical angles, as for the bare interface) against Jones calculus,
    // degree of polarisation 1 + 7.5e-7, energy 3.7e-7; double 2.2e-15 and
    // 1.29e-14, 1 + 1.1e-15, 6.8e-16.
    // Absorbing (seeds 1620, 1621): float 1.83e-6 (the splitter, degree of
    // polarisation 1 + 1.11e-6) and 1.01e-6 (protected aluminium); double
    // 7.23e-15 (1 + 3.8e-15) and 1.44e-15.
    ::testing::Values(EffectTier{Precision::float32, 1e-6, 8.8e-6, 1e-6, 5e-7, 3.7e-6, 2e-6},
                      EffectTier{Precision::float64, 3e-15, 2e-14, 2e-15, 1e-15, 1.5e-14, 3e-15}),
    tier_name<EffectTier>);

TEST(Polarisation, ConductorAtNormalIncidence) {
  // R = ((n - n1)^2 + k^2)/((n + n1)^2 + k^2) for every state; r_p = -r_s in this basis, so a
  // polarised state stays fully polarised and its circular part changes hand (S3 -> -R S3).
  const materials::ComplexIndex gold = gold_index();
  const double r = (std::pow(gold.n - kGlass, 2) + gold.k * gold.k) /
                   (std::pow(gold.n + kGlass, 2) + gold.k * gold.k);
  for (Precision p : {Precision::float32, Precision::float64}) {
    if (needs_fp64(p) && !engine().device().fp64) continue;
    SceneTracer tracer = tracer_in(gold_scene(), p);
    Rays rays;
    rays.add({0, 0, -1}, {0, 0, 1}, {1, 0, 0, 0});
    rays.add({0, 0, -1}, {0, 0, 1}, {1, 0.6, 0, 0.8});
    const double tol = p == Precision::float64 ? 1e-15 : 3e-7;
    auto check = [&](const auto& t) {
      for (int k = 0; k < 2; ++k) {
        EXPECT_NEAR(t.r(0)[k], r, tol) << to_string(p);
        for (int c = 0; c < 4; ++c) EXPECT_EQ(t.t(c)[k], 0);
      }
      EXPECT_NEAR(t.r(1)[0], 0, tol);
      EXPECT_NEAR(t.r(3)[1], -0.8 * r, tol);
      const double dop = std::hypot(t.r(1)[1], t.r(2)[1], t.r(3)[1]) / t.r(0)[1];
      EXPECT_NEAR(dop, 1, tol);
      EXPECT_NEAR(std::hypot(t.r(1)[1], t.r(2)[1]), 0.6 * r, tol);
    };
    if (p == Precision::float64)
      check(trace<double>(tracer, rays));
    else
      check(trace<float>(tracer, rays));
  }
}

TEST(Polarisation, ConductorAtItsPrincipalAngleMakesLinearLightCircular) {
  // At the principal angle the phase of r_p/r_s is 90 degrees: Re(r_s* r_p) = 0, so linear
  // light at 45 degrees to the plane of incidence (S2 = 1: in the plane N = z, d in x-z, the
  // ray's x axis lies in the plane of incidence) comes back with S2 = 0, all of its polarised part
  // in S1 and S3. Found here by bisection in long double on the same amplitudes.
  const materials::ComplexIndex gold = gold_index();
  const AmplitudesOf a = conductor(kGlass, gold.n, gold.k);
  auto cross_re = [&](LD th) {
    const Amplitudes x = a(std::cos(th), 0, 0, false);
    return (std::conj(x.rs) * x.rp).real();
  };
  LD lo = 0, hi = kPi / 2;
  for (int k = 0; k < 200; ++k) {
    const LD mid = (lo + hi) / 2;
    (cross_re(mid) < 0 ? lo : hi) = mid;
  }
  const double principal = double(lo);
  RecordProperty("principal_angle_deg", scientific(principal * 180 / std::numbers::pi));
  for (Precision p : {Precision::float32, Precision::float64}) {
    if (needs_fp64(p) && !engine().device().fp64) continue;
    SceneTracer tracer = tracer_in(gold_scene(), p);
    Rays rays;
    for (double th : {principal, principal - 0.05, principal + 0.05})
      rays.add({std::sin(th), 0, -std::cos(th)}, {0, 0, 1}, {1, 0, 1, 0});
    const double tol = p == Precision::float64 ? 1e-15 : 3e-7;
    auto check = [&](const auto& t) {
      EXPECT_NEAR(t.r(2)[0] / t.r(0)[0], 0, tol) << to_string(p);
      // 0.05 rad away the phase is off 90 degrees by enough to show in S2.
      EXPECT_GT(std::abs(t.r(2)[1] / t.r(0)[1]), 1e-3);
      EXPECT_GT(std::abs(t.r(2)[2] / t.r(0)[2]), 1e-3);
      EXPECT_NEAR(std::hypot(t.r(1)[0], t.r(3)[0]) / t.r(0)[0], 1, tol) << "fully polarised";
    };
    if (p == Precision::float64)
      check(trace<double>(tracer, rays));
    else
      check(trace<float>(tracer, rays));
  }
}

TEST(Polarisation, ThickEvanescentCoatingStaysFiniteInFloat) {
  // Frustrated total internal reflection through three thick layers of index 1.2, from both
  // sides at 55-85 deg, where the wave is evanescent in every layer: the matrix product's
  // entries reach ~1e25, whose squares overflow float unless the product is rescaled. Float's
  // Stokes vectors equal double's to float's rounding (T's ~0).
  if (!engine().device().fp64) GTEST_SKIP() << "no fp64";
  const scene::Scene sc = coated_scene({{1.2, 5000}, {1.2, 5000}, {1.2, 5000}});
  Rays rays;
  const Vec3<double> n{0, 0, 1};
  for (int d = 55; d <= 85; d += 5)
    for (double side : {-1.0, 1.0})
      for (const std::array<double, 4>& st :
           {std::array<double, 4>{1, 0, 0, 0}, {1, 1, 0, 0}, {1, 0, 1, 0}, {1, 0, 0, -1}}) {
        const double a = d * std::numbers::pi / 180;
        rays.add({std::sin(a), 0, side * std::cos(a)}, n, st);
      }
  SceneTracer f = tracer_in(sc, Precision::float32), g = tracer_in(sc, Precision::float64);
  const auto tf = trace<float>(f, rays);
  const auto tg = trace<double>(g, rays);
  double worst = 0;
  for (int c = 0; c < 4; ++c)
    for (std::size_t k = 0; k < rays.size(); ++k) {
      for (const auto& [a, b] : {std::pair{tf.r(c)[k], tg.r(c)[k]}, {tf.t(c)[k], tg.t(c)[k]}}) {
        ASSERT_TRUE(std::isfinite(a)) << "component " << c << ", ray " << k;
        worst = std::max(worst, std::abs(double(a) - b));
      }
    }
  // |r_s| = |r_p| = 1: R's S0 is the incident S0 (its S2, S3 turn by the s-p phase of TIR).
  for (std::size_t k = 0; k < rays.size(); ++k)
    EXPECT_NEAR(tg.r(0)[k], rays.stokes[0][k], 1e-15) << "ray " << k;
  EXPECT_LE(worst, 3e-7);  // measured 2.4e-7
  RecordProperty("max_error", scientific(worst));
}

TEST(Polarisation, ZeroThicknessFilmEqualsTheBareInterface) {
  const Sample s = sample(test_seed(1619));
  scene::Builder b("bare");
  b.material("outside", kFilmOut)
      .material("inside", kFilmIn)
      .interface("bare", "outside", "inside");
  b.output("status");
  for (const auto& row : output_table)
    if (std::string_view(row.name).starts_with("stokes_")) b.output(std::string(row.name));
  const scene::Scene bare = b.build();
  for (Precision p : {Precision::float32, Precision::float64}) {
    if (needs_fp64(p) && !engine().device().fp64) continue;
    TraceOptions options;
    options.precision = p;
    SceneTracer coated(engine(), coated_scene(kZero), options), plain(engine(), bare, options);
    double worst = 0;
    auto compare = [&](const auto& a, const auto& b) {
      for (std::size_t k = 0; k < s.rays.size(); ++k) {
        ASSERT_EQ(a.status[k], b.status[k]) << "ray " << k;
        for (int c = 0; c < 4; ++c)
          worst = std::max({worst, double(std::abs(a.r(c)[k] - b.r(c)[k])),
                            double(std::abs(a.t(c)[k] - b.t(c)[k]))});
      }
    };
    if (p == Precision::float64)
      compare(trace<double>(coated, s.rays), trace<double>(plain, s.rays));
    else
      compare(trace<float>(coated, s.rays), trace<float>(plain, s.rays));
    RecordProperty(std::string("max_difference_") + std::string(to_string(p)), scientific(worst));
    // Measured: float 1.43e-5, double 3.2e-14 (1.2e-14 before near-unit I and N were normalised
    // by a series): the bare interface's own rounding near the critical angle
    // (PolarisationTiers), not a difference of the physics.
    EXPECT_LE(worst, p == Precision::float64 ? 3.5e-14 : 2e-5) << to_string(p);
  }
}

// A thick evanescent layer of the far medium's own index (1.5 | 1000 nm vacuum gap | vacuum,
// under total reflection from the glass) changes nothing: R's Stokes vector is the bare
// interface's, in float as in double. The layer's growing and decaying terms (cosh, sinh of
// phases up to the cap of 20) must not cancel: they gave NaN at 60 degrees and S = (1, 0, -1, 0)
// for (1, 0, 0.967, -0.255) at 80 degrees in float. Measured: float 3.6e-7, double 2.2e-16.
TEST(Polarisation, ThickEvanescentLayerReflectsAsTheBareInterface) {
  auto scene_with = [](bool coated) {
    scene::Builder b(coated ? "gap" : "bare");
    b.material("glass", 1.5).material("gap", 1.0).material("beyond", 1.0);
    if (coated)
      b.interface("surface", "glass", "beyond", {scene::Layer{"gap", 1000.0}});
    else
      b.interface("surface", "glass", "beyond");
    b.output("status");
    for (const auto& row : output_table)
      if (std::string_view(row.name).starts_with("stokes_")) b.output(std::string(row.name));
    return b.build();
  };
  Rays rays;
  const Vec3<double> n{0, 0, 1};
  for (double deg : {50.0, 60.0, 70.0, 80.0, 89.0}) {
    const double th = deg * std::numbers::pi / 180;
    // From the glass (outside, N's side) towards the air: entering, I.N < 0.
    for (const std::array<double, 4>& st :
         {std::array<double, 4>{1, 0, 1, 0}, {1, 1, 0, 0}, {1, 0, 0, 1}, {2, 0.6, -0.8, 1}})
      rays.add({std::sin(th), 0, -std::cos(th)}, n, st);
  }
  for (Precision p : {Precision::float32, Precision::float64}) {
    if (needs_fp64(p) && !engine().device().fp64) continue;
    SceneTracer coated = tracer_in(scene_with(true), p), bare = tracer_in(scene_with(false), p);
    double worst = 0;
    auto compare = [&](const auto& a, const auto& b) {
      for (std::size_t k = 0; k < rays.size(); ++k) {
        ASSERT_EQ(a.status[k], 1) << "ray " << k << ": total reflection";
        ASSERT_EQ(b.status[k], 1) << "ray " << k;
        for (int c = 0; c < 4; ++c) {
          ASSERT_TRUE(std::isfinite(double(a.r(c)[k]))) << "ray " << k << " S" << c;
          worst =
              std::max(worst, std::abs(double(a.r(c)[k]) - double(b.r(c)[k])) / rays.stokes[0][k]);
        }
      }
    };
    if (p == Precision::float64)
      compare(trace<double>(coated, rays), trace<double>(bare, rays));
    else
      compare(trace<float>(coated, rays), trace<float>(bare, rays));
    RecordProperty(std::string("max_difference_") + std::string(to_string(p)), scientific(worst));
    std::printf("thick evanescent layer, %s: max |S(coated) - S(bare)| / S0 = %.3g\n",
                std::string(to_string(p)).c_str(), worst);
    EXPECT_LE(worst, p == Precision::float64 ? 4.5e-16 : 4e-7) << to_string(p);
  }
}

TEST(Polarisation, ExplainSaysWhyAndErrorsNameWhatIsMissing) {
  const effects::Explained x = effects::analyse(glass_scene(false));
  EXPECT_TRUE(x.effects.polarisation);
  EXPECT_NE(x.reason("polarisation").find("Mueller"), std::string::npos);
  EXPECT_EQ(effects::value_of(x.effects, "polarisation"), "on");
  const effects::Explained none = effects::analyse(
      scene::Builder("glass").interface("a", "air", "N-BK7").output("status").build());
  EXPECT_FALSE(none.effects.polarisation);
  // Conductors and coatings carry their complex amplitudes: explained, not refused.
  const effects::Explained gold = effects::analyse(gold_scene());
  EXPECT_TRUE(gold.effects.polarisation && gold.effects.conductor);
  EXPECT_NE(gold.reason("polarisation").find("a conductor's for n + ik"), std::string::npos);
  EXPECT_NE(gold.reason("polarisation").find("; interface 'mirror': a conductor's"),
            std::string::npos)
      << gold.reason("polarisation");
  EXPECT_NE(effects::analyse(coated_scene(kThick))
                .reason("polarisation")
                .find("interface 'coated': its coating's"),
            std::string::npos);
  EXPECT_NE(x.reason("polarisation").find("interface 'surface': a bare dielectric's"),
            std::string::npos);
  EXPECT_TRUE(effects::analyse(coated_scene(kThick)).effects.film);
  // Missing Stokes inputs are named.
  SceneTracer tracer(engine(), glass_scene(false));
  Rays rays;
  rays.add({0, 0, -1}, {0, 0, 1}, {1, 0, 0, 0});
  const std::vector<float> i(rays.incident.begin(), rays.incident.end()),
      n(rays.normal.begin(), rays.normal.end());
  std::vector<float> r0(1), r1(1), r2(1), r3(1), t0(1), t1(1), t2(1), t3(1);
  SceneRays<float> in;
  in.incident = i;
  in.normal = n;
  SceneResults<float> out;
  out.stokes_reflected_s0 = r0;
  out.stokes_reflected_s1 = r1;
  out.stokes_reflected_s2 = r2;
  out.stokes_reflected_s3 = r3;
  out.stokes_transmitted_s0 = t0;
  out.stokes_transmitted_s1 = t1;
  out.stokes_transmitted_s2 = t2;
  out.stokes_transmitted_s3 = t3;
  try {
    tracer.trace(in, out);
    ADD_FAILURE() << "no error for missing Stokes inputs";
  } catch (const ArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("stokes_s0 is missing"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace refract::test
