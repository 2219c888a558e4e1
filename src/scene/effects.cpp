// The effect analysis of a scene. See include/refract/effects.hpp for the rules.
#include "refract/effects.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <set>

#include "refract/error.hpp"

namespace refract::effects {

namespace {

namespace mat = refract::materials;
using scene::Scene;
using scene::TirPolicy;

std::string fmt(double v, int digits = 7) {
  char text[32];
  std::snprintf(text, sizeof text, "%.*g", digits, v);
  return text;
}

std::string listed(bool on) {
  return on ? "listed in outputs" : "not listed in outputs";
}

// The wavelengths the rays may carry, for the indices: a range, or one wavelength.
struct Wavelengths {
  double lo, hi;
  bool varies() const { return hi > lo; }
  std::string text() const {
    if (!varies()) return "at " + fmt(lo) + " nm";
    return "over " + fmt(lo) + "-" + fmt(hi) + " nm (" +
           std::to_string(mat::range_check_intervals + 1) +
           " grid points with both ends, local minima refined)";
  }
};

// Whether a ray going from `from` into `to` can be totally reflected, and why (not).
std::pair<bool, std::string> tir_possible(const mat::Material& from, const mat::Material& to,
                                          const Wavelengths& w, const std::string& way) {
  if (mat::same_formula(from.formula, to.formula))
    return {false, way + ": the same index on both sides, eta = 1 exactly"};
  // Smallest margin of safety n_to - n_from (1 + margin): >= 0 everywhere means no TIR.
  const mat::RangeMinimum m = mat::minimum_over(
      [&](double x) { return to.index(x) - from.index(x) * (1 + index_order_margin); }, w.lo, w.hi);
  const double n_from = from.index(m.at_nm), n_to = to.index(m.at_nm);
  const std::string at = w.varies() ? " at " + fmt(m.at_nm) + " nm" : "";
  if (m.value >= 0)
    return {false, way + ": never into a rarer medium " + w.text() + "; smallest n_" + to.name +
                       " - n_" + from.name + " = " + fmt(n_to - n_from, 4) + at};
  if (n_from > n_to) {
    const double critical = std::asin(n_to / n_from) * 180 / std::numbers::pi;
    return {true, way + ": into a rarer medium" + at + " (n " + fmt(n_from) + " -> " + fmt(n_to) +
                      ", critical angle " + fmt(critical, 4) + " deg; checked " + w.text() + ")"};
  }
  return {true, way + ": indices within the rounding margin (n " + fmt(n_from) + " -> " +
                    fmt(n_to) + at + ", margin " + fmt(index_order_margin) + " relative; checked " +
                    w.text() + "): a computed eta may exceed 1"};
}

/// The materials the interfaces use (outside and inside), by name.
std::set<std::string> used_materials(const Scene& s) {
  std::set<std::string> used;
  for (const auto& f : s.interfaces) used.insert(f.outside), used.insert(f.inside);
  return used;
}

std::string names(const std::vector<std::string>& v) {
  std::string t;
  for (const auto& n : v) t += (t.empty() ? "" : ", ") + n;
  return t;
}

/// Dispersion: do the rays see different indices? Sets e.dispersion; returns the reason.
std::string analyse_dispersion(const Scene& s, const std::set<std::string>& used, Effects& e) {
  std::vector<std::string> dispersive;
  // A conductor's n + ik are the conductor effect's, not a dispersion of the indices.
  for (const auto& name : used)
    if (!s.material(name).is_constant() && !s.material(name).is_conductor())
      dispersive.push_back(name);
  std::string dispersion_why;
  if (!s.wavelength_nm) {
    dispersion_why =
        "the rays carry no wavelength (no rays.wavelength_nm): every material is "
        "evaluated at " +
        fmt(mat::d_line_nm) + " nm, the d line";
    if (!dispersive.empty()) dispersion_why += " (" + names(dispersive) + " included)";
  } else if (s.wavelength_nm->first == s.wavelength_nm->second) {
    dispersion_why = "every ray has the one wavelength " + fmt(s.wavelength_nm->first) +
                     " nm: materials are evaluated there";
  } else if (dispersive.empty()) {
    dispersion_why = "every material the interfaces use has a constant index (" +
                     names(std::vector<std::string>(used.begin(), used.end())) +
                     "): the rays' wavelengths change nothing";
  } else {
    const auto [lo, hi] = *s.wavelength_nm;
    e.dispersion = s.dispersion == Dispersion::table ? Dispersion::table : Dispersion::formula;
    dispersion_why = "indices vary over " + fmt(lo) + "-" + fmt(hi) + " nm:";
    for (const auto& name : dispersive) {
      const mat::IndexBounds b = mat::index_bounds(s.material(name), lo, hi);
      dispersion_why += " " + name + " " + fmt(b.min_n) + "-" + fmt(b.max_n) + ";";
    }
    dispersion_why += e.dispersion == Dispersion::table
                          ? " evaluated from tables (dispersion: table)"
                          : (s.dispersion ? " evaluated by formula (dispersion: formula)"
                                          : " evaluated by formula (the default)");
  }
  if (e.dispersion == Dispersion::none && s.dispersion)
    dispersion_why +=
        "; the scene's dispersion: " + std::string(to_string(*s.dispersion)) + " is not needed";

  return dispersion_why;
}

/// TIR: can any allowed ray go from a denser into a rarer medium? Sets e.tir_handling; returns
/// the reason.
std::string analyse_tir(const Scene& s, const Wavelengths& w, Effects& e) {
  std::string tir_why;
  for (const auto& f : s.interfaces) {
    const mat::Material& out = s.material(f.outside);
    const mat::Material& in = s.material(f.inside);
    if (in.is_conductor()) {
      tir_why += (tir_why.empty() ? "" : "; ") + ("interface '" + f.name + "' ") +
                 "has a conductor inside (" + f.inside + "): no transmitted ray to test";
      continue;
    }
    std::vector<std::pair<bool, std::string>> ways;
    if (s.sides != Scene::Sides::leaving)
      ways.push_back(tir_possible(out, in, w, "entering " + f.outside + " -> " + f.inside));
    if (s.sides != Scene::Sides::entering)
      ways.push_back(tir_possible(in, out, w, "leaving " + f.inside + " -> " + f.outside));
    for (const auto& [possible, why] : ways) {
      e.tir_handling |= possible;
      tir_why += (tir_why.empty() ? "" : "; ") + ("interface '" + f.name + "' ") + why;
    }
  }
  tir_why =
      (e.tir_handling ? "some ray can be totally reflected: "
                      : "no ray can be totally reflected (rays arrive " +
                            std::string(s.sides == Scene::Sides::both       ? "from both sides"
                                        : s.sides == Scene::Sides::entering ? "entering only"
                                                                            : "leaving only") +
                            "): ") +
      tir_why;
  return tir_why;
}

/// Conductors: interfaces with a metal inside. Sets e.conductor (and e.effect_wavelength where
/// n, k vary over the rays' wavelengths, saying why in effect_wavelength_why); returns the reason.
std::string analyse_conductors(const Scene& s, const Wavelengths& w, Effects& e,
                               std::string& effect_wavelength_why) {
  std::string conductor_why;
  for (const auto& f : s.interfaces) {
    const mat::Material& in = s.material(f.inside);
    if (!in.is_conductor()) continue;
    e.conductor = true;
    const mat::ComplexIndex lo = in.complex_index(w.lo), hi = in.complex_index(w.hi);
    conductor_why +=
        (conductor_why.empty() ? "" : "; ") +
        ("interface '" + f.name + "': " + f.inside + " inside, n + ik = " + fmt(lo.n, 4) + " + " +
         fmt(lo.k, 4) + "i at " + fmt(w.lo) + " nm");
    if (s.wavelength_nm && s.wavelength_nm->second > s.wavelength_nm->first && !in.is_constant()) {
      e.effect_wavelength = true;
      const mat::ComplexIndex top = in.complex_index(s.wavelength_nm->second);
      conductor_why += " to " + fmt(top.n, 4) + " + " + fmt(top.k, 4) + "i at " +
                       fmt(s.wavelength_nm->second) + " nm (" + std::to_string(in.nk_nm.size()) +
                       "-row table interpolated per ray; source: " + in.source + ")";
      effect_wavelength_why += (effect_wavelength_why.empty() ? "" : "; ") + f.inside +
                               "'s n, k vary over the rays' wavelengths";
    } else {
      (void)hi;
      conductor_why += " (source: " + in.source + ")";
    }
  }
  return e.conductor
             ? "rays entering a conductor are reflected only (status 1, T as the tir policy says, "
               "exact complex-index Fresnel), rays from inside one are invalid (status 2): " +
                   conductor_why
             : "every interface is between dielectrics";
}

/// Absorption: Beer-Lambert where the transmittance is asked for. Sets e.absorption (and
/// e.effect_wavelength, as analyse_conductors); returns the reason.
std::string analyse_absorption(const Scene& s, const std::set<std::string>& used,
                               const Wavelengths& w, Effects& e,
                               std::string& effect_wavelength_why) {
  std::string absorbing;
  for (const auto& name : used) {
    const mat::Material& m = s.material(name);
    if (!m.absorption.any()) continue;
    absorbing += (absorbing.empty() ? "" : ", ") + name +
                 " alpha = " + fmt(m.absorption.alpha_per_mm(w.lo), 4) + "/mm at " + fmt(w.lo) +
                 " nm";
  }
  std::string absorption_why;
  if (!s.wants("transmittance")) {
    absorption_why = "transmittance is not listed in outputs";
    if (!absorbing.empty()) absorption_why += " (absorbing: " + absorbing + ")";
  } else {
    e.absorption = true;
    absorption_why =
        "transmittance is asked for: exp(-alpha path_length) per ray in the medium T "
        "enters; " +
        (absorbing.empty() ? std::string("no medium absorbs (transmittance 1)")
                           : "absorbing: " + absorbing);
    if (s.wavelength_nm && s.wavelength_nm->second > s.wavelength_nm->first)
      for (const auto& name : used)
        if (s.material(name).absorption.kappa != 0) {
          e.effect_wavelength = true;
          effect_wavelength_why += (effect_wavelength_why.empty() ? "" : "; ") + name +
                                   "'s alpha = 4 pi kappa/lambda varies over the rays' wavelengths";
        }
  }
  return absorption_why;
}

/// Thin films: coatings change the reflectances and transmittances, not the directions. Sets
/// e.film, e.film_absorbing (and e.effect_wavelength, as analyse_conductors); returns the reason.
std::string analyse_film(const Scene& s, Effects& e, std::string& effect_wavelength_why) {
  std::string film_why, coated, absorbing_film;
  for (const auto& f : s.interfaces) {
    if (f.coating.empty()) continue;
    std::string layers, lossy;
    for (const auto& l : f.coating) {
      layers += (layers.empty() ? "" : ", ") + l.material + " " + fmt(l.thickness_nm, 6) + " nm";
      const mat::Material& m = s.material(l.material);
      if (m.is_conductor() || m.absorption.any())
        lossy += (lossy.empty() ? "" : ", ") + l.material +
                 (m.is_conductor() ? " (a conductor)" : " (absorbing)");
    }
    if (s.material(f.inside).is_conductor())
      lossy += (lossy.empty() ? "" : ", ") + ("on the conductor " + f.inside);
    coated += (coated.empty() ? "" : "; ") + ("interface '" + f.name + "': " + layers);
    if (!lossy.empty())
      absorbing_film +=
          (absorbing_film.empty() ? "" : "; ") + ("interface '" + f.name + "': " + lossy);
  }
  // The outputs a coating changes: the reflectances and, through its amplitudes, the Stokes
  // vectors of R and T (polarisation.cl takes the coating's amplitudes from the film's pass).
  bool stokes_outputs = false;
  for (const auto& row : output_table)
    stokes_outputs =
        stokes_outputs || (std::string_view(row.name).starts_with("stokes_") && s.wants(row.name));
  const bool film_outputs = s.wants("reflectance") || s.wants("reflectance_s") ||
                            s.wants("reflectance_p") || stokes_outputs;
  const bool transmittances = s.wants("transmittance_s") || s.wants("transmittance_p");
  e.film = transmittances || (!coated.empty() && film_outputs);
  if (coated.empty())
    film_why = transmittances ? "no interface is coated: transmittance_s/_p are 1 - R of the bare "
                                "interfaces"
                              : "no interface is coated";
  else if (!e.film)
    film_why =
        "coatings change only the reflectances, the transmittances and the Stokes vectors, none "
        "listed (" +
        coated + ")";
  else
    film_why = "characteristic matrices (s, p) per ray and wavelength: " + coated;
  // Complex matrices only where a coating absorbs: lossless ones keep the real form.
  e.film_absorbing = e.film && !absorbing_film.empty();
  if (e.film_absorbing)
    film_why +=
        "; complex matrices (index n + i kappa; absorptance 1 - R - T) for " + absorbing_film;
  else if (e.film && !coated.empty())
    film_why += "; every layer and substrate lossless: the real form of the matrices";
  if (e.film && !coated.empty() && s.wavelength_nm &&
      s.wavelength_nm->second > s.wavelength_nm->first) {
    // The phase 2 pi n d cos / lambda depends on every ray's wavelength.
    e.effect_wavelength = true;
    effect_wavelength_why += (effect_wavelength_why.empty() ? "" : "; ") +
                             std::string("the coatings' phases vary with the wavelength");
  }

  return film_why;
}

/// The outputs: those listed, and the status where tir: flag reports TIR or a conductor's
/// reflection. Sets e.outputs; says each output's reason.
template <class Say>
void analyse_outputs(const Scene& s, Effects& e, Say say) {
  for (const auto& row : output_table) e.outputs.set(row.id, s.wants(row.name));
  e.outputs.status =
      e.outputs.status || ((e.tir_handling || e.conductor) && s.tir == TirPolicy::flag);
  for (const auto& row : output_table) {
    std::string why = listed(s.wants(row.name));
    if (row.id == Output::reflected && !e.outputs.reflected && s.tir == TirPolicy::reflect)
      why += e.tir_handling
                 ? "; the reflected direction is still computed for totally reflected rays, "
                   "which tir: reflect sends on as T"
                 : "; tir: reflect never applies (no TIR), so no reflected direction is computed";
    if (row.id == Output::status && !s.wants("status") && s.tir == TirPolicy::flag)
      why += e.tir_handling ? ", but on: tir: flag reports each totally reflected ray in the status"
                            : "; tir: flag never applies (no TIR)";
    say(std::string(row.name), why);
  }
}

/// What the scene's tir: policy does, given whether TIR can happen.
std::string tir_policy_why(const Scene& s, const Effects& e) {
  std::string policy_why = "tir: " + std::string(to_string(s.tir));
  if (!e.tir_handling)
    policy_why += " never applies: no ray can be totally reflected";
  else if (s.tir == TirPolicy::zero)
    policy_why += ": a totally reflected ray gets T = (0,0,0)";
  else if (s.tir == TirPolicy::flag)
    policy_why += ": T = (0,0,0) and status 1 for a totally reflected ray";
  else
    policy_why += ": a totally reflected ray gets T = R, its reflected direction";
  return policy_why;
}

/// Fresnel: only where a reflectance is an output. Sets e.fresnel; returns the reason.
std::string analyse_fresnel(const Scene& s, Effects& e) {
  // transmittance_s/_p of a bare interface are 1 - R_s/_p: the exact equations too.
  const bool polarised = e.outputs.reflectance_s || e.outputs.reflectance_p ||
                         e.outputs.transmittance_s || e.outputs.transmittance_p;
  std::string fresnel_why;
  if (!e.outputs.reflectance && !polarised) {
    fresnel_why = "no reflectance, reflectance_s or reflectance_p in outputs";
    if (s.fresnel)
      fresnel_why += "; the scene's fresnel: " + std::string(to_string(*s.fresnel)) + " is unused";
    if (s.tir == TirPolicy::reflect && e.tir_handling)
      fresnel_why += "; tir: reflect needs only the reflected direction (R = 1 under TIR)";
  } else if (s.fresnel == scene::FresnelModel::schlick) {
    e.fresnel = FresnelModel::schlick;
    fresnel_why = "reflectance is asked for with fresnel: schlick";
  } else {
    e.fresnel = FresnelModel::exact;
    fresnel_why = polarised ? "reflectance_s/reflectance_p need the exact equations' s/p split"
                            : (s.fresnel ? "reflectance is asked for with fresnel: exact"
                                         : "reflectance is asked for; exact is the default");
  }
  if (e.fresnel != FresnelModel::none && e.conductor)
    fresnel_why += "; conductors always get the exact complex-index equations";
  if (e.fresnel != FresnelModel::none && e.tir_handling)
    fresnel_why += "; totally reflected rays get reflectance 1";
  return fresnel_why;
}

/// Polarisation: where a stokes_* output is asked for (e.polarisation, set from the outputs);
/// returns the reason, with the amplitudes each interface gives its rays.
std::string polarisation_why(const Scene& s, const Effects& e) {
  // Which amplitudes each interface gives its rays' Mueller matrices.
  std::string amplitudes;
  for (const auto& f : s.interfaces)
    amplitudes += (amplitudes.empty() ? "; " : ", ") + std::string("interface '") + f.name + "': " +
                  (s.material(f.inside).is_conductor() ? "a conductor's"
                   : f.coating.empty()                 ? "a bare dielectric's"
                                                       : "its coating's");
  return e.polarisation
             ? "a stokes_* output is asked for: each ray's Stokes vector (stokes_s0..s3) is "
               "rotated "
               "into the s/p frame, multiplied by the Mueller matrices of the exact complex "
               "amplitudes (a dielectric's Fresnel ones with their phases under TIR, a "
               "conductor's for n + ik, a coating's from its characteristic matrix) and rotated "
               "into R's and T's own frames" +
                   amplitudes
             : "no stokes_reflected_*/stokes_transmitted_* in outputs";
}

}  // namespace

const std::string& Explained::reason(std::string_view effect) const {
  for (const auto& [name, why] : reasons)
    if (name == effect) return why;
  throw Error("no reason recorded for effect '" + std::string(effect) + "'");
}

double fixed_wavelength_nm(const Scene& s) {
  return s.wavelength_nm ? s.wavelength_nm->first : mat::d_line_nm;
}

Explained analyse(const Scene& s) {
  Explained x;
  Effects& e = x.effects;
  auto say = [&](std::string effect, std::string why) {
    x.reasons.emplace_back(std::move(effect), std::move(why));
  };
  const std::set<std::string> used = used_materials(s);
  const std::string dispersion_why = analyse_dispersion(s, used, e);
  // The wavelengths the indices are evaluated over: the rays' range where they disperse.
  const Wavelengths w = e.dispersion == Dispersion::none
                            ? Wavelengths{fixed_wavelength_nm(s), fixed_wavelength_nm(s)}
                            : Wavelengths{s.wavelength_nm->first, s.wavelength_nm->second};
  const std::string tir_why = analyse_tir(s, w, e);
  e.tir_policy = s.tir;
  std::string effect_wavelength_why;
  const std::string conductor_why = analyse_conductors(s, w, e, effect_wavelength_why);
  const std::string absorption_why = analyse_absorption(s, used, w, e, effect_wavelength_why);
  const std::string film_why = analyse_film(s, e, effect_wavelength_why);
  if (effect_wavelength_why.empty())
    effect_wavelength_why = "no effect of an interface varies with the rays' wavelength";
  // The order of the reasons is what `refract scene explain` prints.
  analyse_outputs(s, e, say);
  say("tir_handling", tir_why);
  say("tir_policy", tir_policy_why(s, e));
  say("fresnel", analyse_fresnel(s, e));
  say("dispersion", dispersion_why);
  e.per_ray_interfaces = s.interfaces.size() > 1;
  say("per_ray_interfaces", e.per_ray_interfaces
                                ? std::to_string(s.interfaces.size()) +
                                      " interfaces: each ray carries the index of its interface"
                                : "one interface: its two indices apply to every ray");
  say("conductor", conductor_why);
  say("absorption", absorption_why);
  say("film", film_why);
  say("effect_wavelength", effect_wavelength_why);
  e.polarisation = e.outputs.any_stokes();
  say("polarisation", polarisation_why(s, e));
  return x;
}

std::string value_of(const Effects& e, std::string_view name) {
  auto on = [](bool b) { return std::string(b ? "on" : "off"); };
  if (auto o = parse_output(name)) return on(e.outputs.has(*o));
  if (name == "tir_handling") return on(e.tir_handling);
  if (name == "tir_policy") return std::string(to_string(e.tir_policy));
  if (name == "fresnel") return std::string(to_string(e.fresnel));
  if (name == "dispersion") return std::string(to_string(e.dispersion));
  if (name == "per_ray_interfaces") return on(e.per_ray_interfaces);
  for (const EffectInfo& row : effect_table_rows)
    if (name == row.name) return on((effect_mask(e) & bit(row.id)) != 0);
  throw Error("no effect named '" + std::string(name) + "'");
}

}  // namespace refract::effects
