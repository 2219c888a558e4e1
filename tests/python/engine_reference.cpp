// The C++ side of the Python tests and benchmark: Engine::trace on raw little-endian files, so
// that tests/python can compare refract.trace with the C++ Engine bit for bit, and
// bench/python_bench.py can time Engine::trace beside refract.trace in one run.
//
//   refract-py-reference trace METHOD FORM PRECISION ETA1 ETA2 N IN_I IN_N OUT_T OUT_R OUT_S
//   refract-py-reference time N REPEATS ROUNDS  (median seconds per call, one line per round)
//   refract-py-reference scene PRECISION SCENE_FILE N DIR
//     SceneTracer::trace(SceneRays, SceneResults) (Heckbert, stable): reads DIR/<input>.bin for
//     the inputs that exist there (incident, normal, wavelength, interface_index, path_length,
//     stokes_s0..s3), writes DIR/out_<output>.bin for each output the scene lists.
//
// Conventions as the library's: I towards the surface, N into medium 1 (ETA1).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include "refract/engine.hpp"
#include "refract/error.hpp"
#include "refract/scene.hpp"
#include "refract/scene_tracer.hpp"

namespace {

template <class T>
std::vector<T> read_raw(const char* path, std::size_t count) {
  std::vector<T> v(count);
  std::ifstream in(path, std::ios::binary);
  in.read(reinterpret_cast<char*>(v.data()), std::streamsize(count * sizeof(T)));
  if (!in) throw std::runtime_error(std::string("cannot read ") + path);
  return v;
}

template <class T>
void write_raw(const char* path, const std::vector<T>& v) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size() * sizeof(T)));
  if (!out) throw std::runtime_error(std::string("cannot write ") + path);
}

template <class Real>
void trace(char** a, const refract::TraceOptions& o) {
  const std::size_t n = std::stoull(a[7]);
  const std::vector<Real> i = read_raw<Real>(a[8], 3 * n), nn = read_raw<Real>(a[9], 3 * n);
  std::vector<Real> t(3 * n), r(3 * n);
  std::vector<std::uint8_t> s(n);
  refract::Engine engine;
  engine.trace(i, nn, std::stod(a[5]), std::stod(a[6]), {t, r, s}, o);
  write_raw(a[10], t);
  write_raw(a[11], r);
  write_raw(a[12], s);
}

bool exists(const std::string& path) {
  return static_cast<bool>(std::ifstream(path, std::ios::binary));
}

/// Per-ray values from DIR/<name>.bin where the file exists, else none (the tracer then says
/// whether the scene needs them).
template <class T>
std::vector<T> optional_input(const std::string& dir, const char* name, std::size_t count) {
  const std::string path = dir + "/" + name + ".bin";
  return exists(path) ? read_raw<T>(path.c_str(), count) : std::vector<T>{};
}

template <class Real>
void trace_scene(const char* precision, const char* scene_file, std::size_t n,
                 const std::string& dir) {
  refract::TraceOptions o;
  o.precision = refract::parse_precision(precision).value();
  refract::Engine engine;
  refract::SceneTracer tracer(engine, refract::scene::parse_file(scene_file), o);
  const std::vector<Real> i = optional_input<Real>(dir, "incident", 3 * n),
                          nn = optional_input<Real>(dir, "normal", 3 * n),
                          w = optional_input<Real>(dir, "wavelength", n),
                          d = optional_input<Real>(dir, "path_length", n),
                          s0 = optional_input<Real>(dir, "stokes_s0", n),
                          s1 = optional_input<Real>(dir, "stokes_s1", n),
                          s2 = optional_input<Real>(dir, "stokes_s2", n),
                          s3 = optional_input<Real>(dir, "stokes_s3", n);
  const std::vector<std::int32_t> k = optional_input<std::int32_t>(dir, "interface_index", n);
  refract::SceneRays<Real> rays{i, nn, w, k, d, s0, s1, s2, s3};
  refract::SceneResults<Real> out;
  std::vector<std::vector<Real>> reals;
  std::vector<std::vector<std::uint8_t>> bytes;
  reals.reserve(refract::output_count);
  bytes.reserve(refract::output_count);
  const refract::Outputs wanted = tracer.outputs();
  // Every output the scene lists, each in its own vector (directions 3n values, status n bytes).
#define REFRACT_ALLOCATE(name, NAME, KIND, DEFAULT)                                              \
  if (wanted.has(refract::Output::name)) {                                                       \
    if constexpr (refract::detail::KIND == refract::ElementKind::byte) {                         \
      out.name = bytes.emplace_back(n);                                                          \
    } else {                                                                                     \
      out.name =                                                                                 \
          reals.emplace_back(refract::detail::KIND == refract::ElementKind::vector ? 3 * n : n); \
    }                                                                                            \
  }
  REFRACT_OUTPUTS(REFRACT_ALLOCATE)
#undef REFRACT_ALLOCATE
  tracer.trace(rays, out);
#define REFRACT_WRITE(name, NAME, KIND, DEFAULT)                        \
  if (!out.name.empty()) {                                              \
    const std::string path = dir + "/out_" #name ".bin";                \
    std::ofstream file(path, std::ios::binary);                         \
    file.write(reinterpret_cast<const char*>(out.name.data()),          \
               std::streamsize(out.name.size() * sizeof(out.name[0]))); \
    if (!file) throw std::runtime_error("cannot write " + path);        \
  }
  REFRACT_OUTPUTS(REFRACT_WRITE)
#undef REFRACT_WRITE
}

/// Median seconds per Engine::trace call (Heckbert, stable, float; T, R, status) over REPEATS
/// calls, ROUNDS times: the figure bench/python_bench.py puts beside refract.trace's.
void time_calls(std::size_t n, int repeats, int rounds) {
  std::mt19937 rng(1);
  std::normal_distribution<float> g;
  std::vector<float> i(3 * n), nn(3 * n), t(3 * n), r(3 * n);
  std::vector<std::uint8_t> s(n);
  for (std::size_t k = 0; k < n; ++k) {
    float v[3] = {g(rng), g(rng), g(rng)}, m = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    for (int c = 0; c < 3; ++c) i[3 * k + c] = v[c] / m, nn[3 * k + c] = c == 2 ? 1.0f : 0.0f;
  }
  refract::Engine engine;
  engine.trace(i, nn, 1.0, 1.5, {t, r, s});  // build and first touch
  for (int round = 0; round < rounds; ++round) {
    std::vector<double> times;
    for (int k = 0; k < repeats; ++k) {
      const auto t0 = std::chrono::steady_clock::now();
      engine.trace(i, nn, 1.0, 1.5, {t, r, s});
      times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    std::nth_element(times.begin(), times.begin() + times.size() / 2, times.end());
    std::printf("%.9g\n", times[times.size() / 2]);
    std::fflush(stdout);
  }
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::string mode = argc > 1 ? argv[1] : "";
    if (mode == "trace" && argc == 13) {
      refract::TraceOptions o;
      o.method = refract::parse_method(argv[2]).value();
      o.form = refract::parse_form(argv[3]).value();
      o.precision = refract::parse_precision(argv[4]).value();
      if (refract::stores_double(o.precision))
        trace<double>(argv, o);
      else
        trace<float>(argv, o);
      return 0;
    }
    if (mode == "scene" && argc == 6) {
      if (refract::stores_double(refract::parse_precision(argv[2]).value()))
        trace_scene<double>(argv[2], argv[3], std::stoull(argv[4]), argv[5]);
      else
        trace_scene<float>(argv[2], argv[3], std::stoull(argv[4]), argv[5]);
      return 0;
    }
    if (mode == "time" && argc == 5) {
      time_calls(std::stoull(argv[2]), std::atoi(argv[3]), std::atoi(argv[4]));
      return 0;
    }
    std::cerr << "usage: refract-py-reference trace METHOD FORM PRECISION ETA1 ETA2 N I N T R S\n"
                 "       refract-py-reference time N REPEATS ROUNDS\n"
                 "       refract-py-reference scene PRECISION SCENE_FILE N DIR\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "refract-py-reference: " << e.what() << "\n";
    return 1;
  }
}
