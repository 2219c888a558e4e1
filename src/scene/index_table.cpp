// refract: a scene's indices as the kernel reads them (kernels/indices.cl): one pair as
// arguments, a constant pair per interface, the dispersion formulas, or a dispersion table. No
// OpenCL here: the SceneTracer uploads the values, fuzz_scene_tracer checks them.
#include "refract/index_table.hpp"

#include <algorithm>
#include <map>
#include <set>
#include <string>

#include "refract/error.hpp"

namespace refract::scene {

namespace {

// The dispersion table is sized so its interpolation error stays below this (float storage alone
// is ~6e-8 for n < 2); the error achieved is IndexTable::max_error.
constexpr double kTableTarget = 2e-7;

}  // namespace

void append_formula(std::vector<double>& t, const materials::DispersionFormula& f) {
  t.push_back(f.kind);
  t.push_back(f.terms);
  t.push_back(f.a);
  t.insert(t.end(), std::begin(f.b), std::end(f.b));
  t.insert(t.end(), std::begin(f.c), std::end(f.c));
}

IndexTable index_table(const Scene& s, Dispersion dispersion, bool per_ray_interfaces) {
  IndexTable out;
  const double fixed_nm = effects::fixed_wavelength_nm(s);
  std::vector<double>& table = out.values;
  auto material = [&](const std::string& name) -> const materials::Material& {
    return s.material(name);
  };
  // Where a conductor is inside, the kernel refracts into a copy of the outside (eta = 1
  // exactly: no TIR, nothing non-finite) and the conductor effect then replaces that ray.
  auto dielectric_inside = [&](const scene::Interface& i) -> const std::string& {
    return material(i.inside).is_conductor() ? i.outside : i.inside;
  };
  if (dispersion == Dispersion::none) {
    if (!per_ray_interfaces) {
      out.source = IndexSource::arguments;
      out.eta1 = material(s.interfaces.at(0).outside).index(fixed_nm);
      out.eta2 = material(dielectric_inside(s.interfaces.at(0))).index(fixed_nm);
    } else {
      out.source = IndexSource::interfaces;
      table = {0, 0, 0, 0};
      for (const scene::Interface& i : s.interfaces) {
        table.push_back(material(i.outside).index(fixed_nm));
        table.push_back(material(dielectric_inside(i)).index(fixed_nm));
      }
    }
  } else {
    const auto [lo, hi] = *s.wavelength_nm;
    if (dispersion == Dispersion::formula) {
      out.source = IndexSource::formula;
      table = {lo, hi, 0, 0};
      for (const scene::Interface& i : s.interfaces) {
        append_formula(table, material(i.outside).formula);
        append_formula(table, material(dielectric_inside(i)).formula);
      }
    } else {
      out.source = IndexSource::table;
      // Each material is sized and tabulated once, however many interfaces name it (a scene of
      // 3000 interfaces over four materials tabulated 6000 times before).
      std::set<std::string> used;
      for (const scene::Interface& i : s.interfaces) used.insert({i.outside, dielectric_inside(i)});
      int samples = 2;
      for (const std::string& m : used) {
        int n = 2;
        try {
          n = materials::choose_table_samples(material(m), lo, hi, kTableTarget);
        } catch (const ArgumentError&) {
          n = kMaxTableSamples;  // the target is below what float storage allows: densest table
        }
        samples = std::max(samples, std::min(n, kMaxTableSamples));
      }
      std::map<std::string, materials::IndexTable> tables;
      for (const std::string& m : used) {
        materials::IndexTable t = materials::tabulate(material(m), lo, hi, samples);
        out.max_error = std::max(out.max_error, t.max_error);
        tables.emplace(m, std::move(t));
      }
      table = {lo, hi, hi > lo ? (samples - 1) / (hi - lo) : 0.0, double(samples)};
      table.reserve(4 + 2 * s.interfaces.size() * std::size_t(samples));
      for (const scene::Interface& i : s.interfaces)
        for (const std::string* m : {&i.outside, &dielectric_inside(i)}) {
          const auto& n = tables.at(*m).n;
          table.insert(table.end(), n.begin(), n.end());
        }
    }
  }
  return out;
}

}  // namespace refract::scene
