// refract-bench-effects: what each effect costs. An effects ladder at 2^24 rays (T only; + R;
// + TIR handling; + Fresnel Schlick, exact, polarised; + dispersion per-ray formula, tabulated;
// + per-ray interfaces; + a conductor among them, n and k per ray from its table; + Beer-Lambert
// absorption over a per-ray path length; + a thin film; + polarisation, the Stokes vectors of R
// and T through all of them), kernel-only on device-resident buffers, median of
// repeated runs; and, for sample scenes that need less, the scene-derived kernel against the
// everything-on kernel. docs/benchmark.md has a run and its command.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <random>
#include <refract/refract.hpp>

using namespace refract;

namespace {

struct Buffers {
  cl::Buffer incident, normal, transmitted, reflected, status, reflectance, rs, rp, wavelength,
      interface_index, formula_table, lookup_table, constant_table, transmittance, path_length,
      effect_table, ts, tp;
  cl::Buffer stokes_in[4], stokes_out[8];
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

template <class F>
double time_median(F&& f, int repeats) {
  f();  // warm-up (and program build)
  std::vector<double> t;
  for (int r = 0; r < repeats; ++r) {
    auto start = std::chrono::steady_clock::now();
    f();
    t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  return median(t);
}

std::vector<float> n_bk7_formula_interface() {
  const materials::Material& air = materials::from_catalogue("air");
  const materials::Material& glass = materials::from_catalogue("N-BK7");
  std::vector<float> t = {400, 700, 0, 0};
  for (const materials::Material* m : {&air, &glass}) {
    const auto& f = m->formula;
    t.insert(t.end(), {float(f.kind), float(f.terms), float(f.a)});
    for (double b : f.b) t.push_back(float(b));
    for (double c : f.c) t.push_back(float(c));
  }
  return t;
}

/// The effect table of kernels/effect_tables.cl for the ladder's 4 constant interfaces: the
/// fourth has gold inside (its Johnson & Christy rows, interpolated per ray over 400-700 nm),
/// every inside medium absorbs (alpha 0.1/mm), and the first has a quarter-wave MgF2-like layer
/// (n = 1.38, 99.6 nm; read only by the thin-film rung).
std::vector<float> effect_table_of_the_ladder() {
  const materials::Material& gold = materials::from_catalogue("gold");
  constexpr std::size_t header = REFRACT_EFFECT_HEADER, record = REFRACT_EFFECT_RECORD,
                        interfaces = 4;
  std::vector<float> t(header + record * interfaces, 0.0f);
  // Value `field` of interface i's record (the names of <refract/effects.h>).
  auto at = [&](std::size_t i, refract_effect_record field) -> float& {
    return t[header + record * i + field];
  };
  t[REFRACT_HEADER_LO_NM] = 400, t[REFRACT_HEADER_HI_NM] = 700;
  for (std::size_t i = 0; i < interfaces; ++i) at(i, REFRACT_RECORD_ALPHA_INSIDE) = 0.1f;
  at(3, REFRACT_RECORD_CONDUCTOR_ROWS) = float(gold.nk_nm.size());
  at(3, REFRACT_RECORD_CONDUCTOR_AT) = float(t.size());
  for (const std::vector<double>* column : {&gold.nk_nm, &gold.nk_n, &gold.nk_k})
    t.insert(t.end(), column->begin(), column->end());
  // The layer: its thickness, then its index as a constant formula (kind 0, terms 0, a = n).
  at(0, REFRACT_RECORD_FILM_LAYERS) = 1;
  at(0, REFRACT_RECORD_FILM_AT) = float(t.size());
  t.insert(t.end(), {99.6f, 0.0f, 0.0f, 1.38f, 0, 0, 0, 0, 0, 0, 0, 0});
  return t;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app(
      "refract-bench-effects: the cost of each effect, and scene-derived vs everything-on");
  int log2 = 24, repeats = 5;
  std::string json_file, scenes_dir = REFRACT_SCENES_DIR;
  app.add_option("--log2", log2, "Batch size, log2 rays")->capture_default_str();
  app.add_option("--repeats", repeats, "Timed runs per row (median)")->capture_default_str();
  app.add_option("--json", json_file, "Write the rows as JSON");
  app.add_option("--scenes", scenes_dir, "Folder of sample scenes")->capture_default_str();
  std::string streaming = "auto";
  int rays_per_item = 0;
  app.add_option("--streaming", streaming, "Output stores of the ladder: auto, always, never")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "always", "never"}));
  app.add_option("--rays-per-item", rays_per_item, "Rays per work-item of the ladder (0: auto)")
      ->capture_default_str()
      ->check(CLI::IsMember({0, 1, 4, 8, 16}));
  CLI11_PARSE(app, argc, argv);
  TraceOptions ladder_options;
  ladder_options.rays_per_item = rays_per_item;
  ladder_options.streaming = streaming == "always"  ? TraceOptions::Streaming::always
                             : streaming == "never" ? TraceOptions::Streaming::never
                                                    : TraceOptions::Streaming::automatic;

  Engine engine;
  std::fprintf(stderr, "device: %s\n", engine.device().describe().c_str());
  const std::size_t n = std::size_t(1) << log2;
  const cl::Context& ctx = engine.context();
  std::mt19937_64 rng(1);
  auto uniform = [&] { return (rng() >> 11) * 0x1p-53; };
  std::vector<float> in_i(3 * n), in_n(3 * n), wl(n);
  std::vector<std::int32_t> idx(n);
  for (std::size_t k = 0; k < n; ++k) {
    // Rays from the air side into glass (the scene "air -> N-BK7, entering" allows these).
    double z = -(0.05 + 0.95 * uniform()), phi = 2 * M_PI * uniform(), r = std::sqrt(1 - z * z);
    in_i[3 * k] = float(r * std::cos(phi));
    in_i[3 * k + 1] = float(r * std::sin(phi));
    in_i[3 * k + 2] = float(z);
    in_n[3 * k + 2] = 1;
    wl[k] = float(400 + 300 * uniform());
    idx[k] = std::int32_t(k % 4);
  }
  Buffers b;
  auto in = [&](auto& v) {
    return cl::Buffer(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, v.size() * sizeof(v[0]),
                      v.data());
  };
  b.incident = in(in_i);
  b.normal = in(in_n);
  b.wavelength = in(wl);
  b.interface_index = in(idx);
  b.transmitted = cl::Buffer(ctx, CL_MEM_READ_WRITE, 12 * n);
  b.reflected = cl::Buffer(ctx, CL_MEM_READ_WRITE, 12 * n);
  b.status = cl::Buffer(ctx, CL_MEM_READ_WRITE, n);
  b.reflectance = cl::Buffer(ctx, CL_MEM_READ_WRITE, 4 * n);
  b.rs = cl::Buffer(ctx, CL_MEM_READ_WRITE, 4 * n);
  b.rp = cl::Buffer(ctx, CL_MEM_READ_WRITE, 4 * n);
  std::vector<float> formula = n_bk7_formula_interface();
  b.formula_table = in(formula);
  const int samples = 257;
  std::vector<float> lookup = {400, 700, float((samples - 1) / 300.0), float(samples)};
  for (const char* m : {"air", "N-BK7"})
    for (int s = 0; s < samples; ++s)
      lookup.push_back(float(materials::from_catalogue(m).index(400 + 300.0 * s / (samples - 1))));
  b.lookup_table = in(lookup);
  std::vector<float> constants = {0, 0, 0, 0};
  for (int i = 0; i < 4; ++i) constants.insert(constants.end(), {1.0f, 1.4f + 0.1f * i});
  b.constant_table = in(constants);
  std::vector<float> effect_table = effect_table_of_the_ladder(), path(n);
  for (std::size_t k = 0; k < n; ++k) path[k] = float(10 * uniform());
  b.effect_table = in(effect_table);
  b.path_length = in(path);
  b.transmittance = cl::Buffer(ctx, CL_MEM_READ_WRITE, 4 * n);
  b.ts = cl::Buffer(ctx, CL_MEM_READ_WRITE, 4 * n);
  b.tp = cl::Buffer(ctx, CL_MEM_READ_WRITE, 4 * n);
  // Unpolarised and fully polarised rays alternately (S1^2 + S2^2 + S3^2 = S0^2).
  std::vector<float> stokes[4];
  for (auto& c : stokes) c.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const bool polarised = k % 2 == 1;
    const double a = 2 * M_PI * uniform(), e = M_PI * (uniform() - 0.5);
    stokes[0][k] = 1;
    stokes[1][k] = polarised ? float(std::cos(e) * std::cos(a)) : 0.0f;
    stokes[2][k] = polarised ? float(std::cos(e) * std::sin(a)) : 0.0f;
    stokes[3][k] = polarised ? float(std::sin(e)) : 0.0f;
  }
  for (int c = 0; c < 4; ++c) b.stokes_in[c] = in(stokes[c]);
  for (auto& out : b.stokes_out) out = cl::Buffer(ctx, CL_MEM_READ_WRITE, 4 * n);

  struct Step {
    const char* name;
    bool r, status, tir, reflectance, polarised;
    FresnelModel fresnel;
    IndexSource indices;
    bool conductor = false, absorption = false, film = false, stokes = false;
  };
  const Step ladder[] = {
      {"T only", false, false, false, false, false, FresnelModel::none, IndexSource::arguments},
      {"+ R", true, false, false, false, false, FresnelModel::none, IndexSource::arguments},
      {"+ TIR handling (status)", true, true, true, false, false, FresnelModel::none,
       IndexSource::arguments},
      {"+ Fresnel Schlick", true, true, true, true, false, FresnelModel::schlick,
       IndexSource::arguments},
      {"+ Fresnel exact", true, true, true, true, false, FresnelModel::exact,
       IndexSource::arguments},
      {"+ polarised (R_s, R_p)", true, true, true, true, true, FresnelModel::exact,
       IndexSource::arguments},
      {"+ dispersion, per-ray formula", true, true, true, true, true, FresnelModel::exact,
       IndexSource::formula},
      {"  (dispersion tabulated instead)", true, true, true, true, true, FresnelModel::exact,
       IndexSource::table},
      {"+ per-ray interfaces (4)", true, true, true, true, true, FresnelModel::exact,
       IndexSource::interfaces},
      {"+ conductor (1 of 4, n,k per ray)", true, true, true, true, true, FresnelModel::exact,
       IndexSource::interfaces, true},
      {"+ absorption (transmittance)", true, true, true, true, true, FresnelModel::exact,
       IndexSource::interfaces, true, true},
      {"+ thin film (1 of 4 coated; T_s, T_p)", true, true, true, true, true, FresnelModel::exact,
       IndexSource::interfaces, true, true, true},
      {"+ polarisation (Stokes in, of R and T out)", true, true, true, true, true,
       FresnelModel::exact, IndexSource::interfaces, true, true, true, true},
  };
  nlohmann::json rows = nlohmann::json::array();
  // Every step's batch and effects first; then rounds in which every step runs once, so that the
  // machine's load (it is shared) lands on all steps alike; medians over the rounds.
  const std::size_t steps = std::size(ladder);
  std::vector<DeviceBatch> batches(steps);
  std::vector<EffectInputs> effects(steps);
  std::vector<double> bytes(steps);
  for (std::size_t i = 0; i < steps; ++i) {
    const Step& s = ladder[i];
    DeviceBatch& batch = batches[i];
    batch.count = n;
    batch.incident.buffer = b.incident;
    batch.normal.buffer = b.normal;
    batch.transmitted.buffer = b.transmitted;
    bytes[i] = 24 + 12;
    if (s.r) batch.reflected.buffer = b.reflected, bytes[i] += 12;
    if (s.status) batch.status.buffer = b.status, bytes[i] += 1;
    if (s.reflectance) batch.reflectance.buffer = b.reflectance, bytes[i] += 4;
    if (s.polarised)
      batch.reflectance_s.buffer = b.rs, batch.reflectance_p.buffer = b.rp, bytes[i] += 8;
    EffectInputs& fx = effects[i];
    fx.tir_handling = s.tir;
    fx.fresnel = s.fresnel;
    fx.indices = s.indices;
    if (s.indices == IndexSource::formula || s.indices == IndexSource::table) {
      batch.wavelength.buffer = b.wavelength;
      fx.interfaces = s.indices == IndexSource::formula ? b.formula_table : b.lookup_table;
      fx.interface_count = 1;
      bytes[i] += 4;
    } else if (s.indices == IndexSource::interfaces) {
      batch.interface_index.buffer = b.interface_index;
      fx.interfaces = b.constant_table;
      fx.interface_count = 4;
      bytes[i] += 4;
    }
    fx.conductor = s.conductor;
    fx.absorption = s.absorption;
    fx.film = s.film;
    if (reads_effect_table(fx)) {
      // n, k of the conductor at each ray's wavelength (which the ray now carries).
      fx.effect_wavelength = true;
      fx.effect_table = b.effect_table;
      batch.wavelength.buffer = b.wavelength;
      bytes[i] += 4;
    }
    if (s.film) {
      batch.transmittance_s.buffer = b.ts;
      batch.transmittance_p.buffer = b.tp;
      bytes[i] += 8;
    }
    if (s.absorption) {
      batch.path_length.buffer = b.path_length;
      batch.transmittance.buffer = b.transmittance;
      bytes[i] += 8;
    }
    if (s.stokes) {
      // Four Stokes components in, four for R and four for T out; the Mueller matrices of the
      // conductor's and the coating's complex amplitudes where a ray meets them.
      fx.polarisation = true;
      batch.stokes_s0.buffer = b.stokes_in[0];
      batch.stokes_s1.buffer = b.stokes_in[1];
      batch.stokes_s2.buffer = b.stokes_in[2];
      batch.stokes_s3.buffer = b.stokes_in[3];
      batch.stokes_reflected_s0.buffer = b.stokes_out[0];
      batch.stokes_reflected_s1.buffer = b.stokes_out[1];
      batch.stokes_reflected_s2.buffer = b.stokes_out[2];
      batch.stokes_reflected_s3.buffer = b.stokes_out[3];
      batch.stokes_transmitted_s0.buffer = b.stokes_out[4];
      batch.stokes_transmitted_s1.buffer = b.stokes_out[5];
      batch.stokes_transmitted_s2.buffer = b.stokes_out[6];
      batch.stokes_transmitted_s3.buffer = b.stokes_out[7];
      bytes[i] += 48;
    }
    engine.enqueue_trace(batch, fx, 1.0, 1.5, ladder_options).wait();  // warm-up and build
  }
  std::vector<std::vector<double>> times(steps);
  for (int r = 0; r < repeats; ++r)
    for (std::size_t i = 0; i < steps; ++i) {
      auto start = std::chrono::steady_clock::now();
      engine.enqueue_trace(batches[i], effects[i], 1.0, 1.5, ladder_options).wait();
      times[i].push_back(
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    }
  std::printf(
      "Effects ladder, %zu rays (2^%d), Heckbert stable float, packed layout, kernel only, "
      "median of %d interleaved rounds; rays per work-item %s, streaming stores %s\n",
      n, log2, repeats, rays_per_item == 0 ? "auto" : std::to_string(rays_per_item).c_str(),
      streaming.c_str());
  std::printf("%-44s %10s %10s %10s %10s\n", "step", "ms", "Mrays/s", "GB/s", "bytes/ray");
  const double base = median(times[0]);
  for (std::size_t i = 0; i < steps; ++i) {
    double t = median(times[i]);
    double mrays = n / t / 1e6, gbs = bytes[i] * n / t / 1e9;
    std::printf("%-44s %10.2f %10.1f %10.1f %10.0f   (x%.2f of T only)\n", ladder[i].name, t * 1e3,
                mrays, gbs, bytes[i], t / base);
    rows.push_back({{"kind", "effects_ladder"},
                    {"step", ladder[i].name},
                    {"n_rays", n},
                    {"kernel_s", t},
                    {"mrays_per_s", mrays},
                    {"gbytes_per_s", gbs},
                    {"bytes_per_ray", bytes[i]}});
  }

  // Scene-derived kernels against the everything-on kernel of the same scene.
  std::printf(
      "\nScene-derived kernel vs everything-on, same rays (host arrays, zero-copy), median of %d\n",
      repeats);
  std::printf("%-28s %12s %14s %8s\n", "scene", "derived ms", "everything ms", "speed-up");
  for (const char* name : {"air_water_entering.json", "constant_glass_visible.json",
                           "pond_schlick.json", "glass_sphere.json"}) {
    scene::Scene sc = scene::parse_file(std::string(scenes_dir) + "/" + name);
    SceneTracer derived(engine, sc), everything = SceneTracer::everything_on(engine, sc);
    auto run = [&](SceneTracer& tracer) {
      Outputs o = tracer.outputs();
      static std::vector<float> t, r, rf, rs, rp, eta, cos_t;
      static std::vector<std::uint8_t> st;
      auto sized = [&](std::vector<float>& v, bool on, std::size_t m) -> std::span<float> {
        v.resize(on ? m : 0);
        return v;
      };
      SceneResults<float> res{sized(t, o.transmitted, 3 * n),
                              sized(r, o.reflected, 3 * n),
                              {},
                              sized(rf, o.reflectance, n),
                              sized(rs, o.reflectance_s, n),
                              sized(rp, o.reflectance_p, n),
                              sized(eta, o.eta, n),
                              sized(cos_t, o.cos_theta_t, n),
                              {},
                              {},
                              {}};
      st.resize(o.status ? n : 0);
      res.status = st;
      SceneRays<float> rays{in_i, in_n, {}, {}, {}};
      return time_median([&] { tracer.trace(rays, res); }, repeats);
    };
    if (sc.wavelength_nm || sc.interfaces.size() > 1) continue;  // fixed-index scenes only here
    double d = run(derived), e = run(everything);
    std::printf("%-28s %12.2f %14.2f %8.2f\n", name, d * 1e3, e * 1e3, e / d);
    rows.push_back({{"kind", "scene_vs_everything"},
                    {"scene", name},
                    {"n_rays", n},
                    {"derived_s", d},
                    {"everything_s", e},
                    {"speedup", e / d}});
  }
  if (!json_file.empty()) {
    std::FILE* f = std::fopen(json_file.c_str(), "w");
    if (!f) {
      std::fprintf(stderr, "cannot write %s\n", json_file.c_str());
      return 1;
    }
    std::fputs(rows.dump(1).c_str(), f);
    std::fclose(f);
  }
  return 0;
}
