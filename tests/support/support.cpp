#include "support.hpp"

#include <fstream>

namespace refract::test {

namespace {

#ifdef REFRACT_POCL_CACHE_DIR
// PoCL's kernel cache in the build tree unless the caller chose one: tests never fill ~/.cache.
const bool pocl_cache_set = [] {
  return ::setenv("POCL_CACHE_DIR", REFRACT_POCL_CACHE_DIR, 0) == 0;
}();
#endif
#ifdef REFRACT_TEST_CACHE_DIR
// The streaming calibration's cache too (Engine::streaming_calibration).
const bool refract_cache_set = [] {
  return ::setenv("REFRACT_CACHE_DIR", REFRACT_TEST_CACHE_DIR, 0) == 0;
}();
#endif

template <class Real>
std::vector<Real> to_layout(const std::vector<double>& packed, Layout layout, std::size_t n) {
  std::vector<Real> out(n * values_per_ray(layout), Real(0));
  for (std::size_t k = 0; k < n; ++k)
    for (std::size_t c = 0; c < 3; ++c) {
      Real v = static_cast<Real>(packed[3 * k + c]);
      switch (layout) {
        case Layout::packed:
          out[3 * k + c] = v;
          break;
        case Layout::xyzw:
          out[4 * k + c] = v;
          out[4 * k + 3] = Real(7);
          break;  // w ignored
        case Layout::planar:
          out[c * n + k] = v;
          break;
        default:
          ADD_FAILURE() << "layout " << to_string(layout) << " is tested in CompactLayouts";
      }
    }
  return out;
}

template <class Real>
std::vector<double> from_layout(const std::vector<Real>& data, Layout layout, std::size_t n,
                                const char* what) {
  std::vector<double> out(3 * n);
  for (std::size_t k = 0; k < n; ++k) {
    for (std::size_t c = 0; c < 3; ++c) {
      Real v = layout == Layout::packed ? data[3 * k + c]
               : layout == Layout::xyzw ? data[4 * k + c]
                                        : data[c * n + k];
      EXPECT_FALSE(is_poison(v)) << what << " of ray " << k << " component " << c
                                 << " was never written";
      out[3 * k + c] = static_cast<double>(v);
    }
    if (layout == Layout::xyzw) {
      EXPECT_EQ(data[4 * k + 3], Real(0)) << what << " w of ray " << k;
    }
  }
  return out;
}

template <class Real>
Results run_typed(Engine& engine, const Rays& rays, double eta1, double eta2, const RunSpec& spec) {
  const std::size_t n = rays.size();
  const Layout layout = spec.path == Path::host_arrays ? Layout::packed : spec.layout;
  std::vector<Real> in_i = to_layout<Real>(rays.incident, layout, n);
  std::vector<Real> in_n = to_layout<Real>(rays.normal, layout, n);
  const std::size_t values = n * values_per_ray(layout);
  std::vector<Real> t(spec.outputs.transmitted ? values : 0, poison_value<Real>());
  std::vector<Real> r(spec.outputs.reflected ? values : 0, poison_value<Real>());
  std::vector<std::uint8_t> s(spec.outputs.status ? n : 0, kPoisonStatus);

  if (spec.path == Path::host_arrays) {
    engine.trace(std::span<const Real>(in_i), std::span<const Real>(in_n), eta1, eta2,
                 HostResults<Real>{t, r, s}, spec.options);
  } else {
    const cl::Context& ctx = engine.context();
    auto make = [&](std::vector<Real>& host) {
      return host.empty() ? cl::Buffer()
                          : cl::Buffer(ctx, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR,
                                       host.size() * sizeof(Real), host.data());
    };
    DeviceBatch b;
    b.layout = layout;
    b.count = n;
    b.incident.buffer = make(in_i);
    b.normal.buffer = make(in_n);
    b.transmitted.buffer = make(t);
    b.reflected.buffer = make(r);
    if (!s.empty())
      b.status.buffer = cl::Buffer(ctx, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, n, s.data());
    cl::Event done = engine.enqueue_trace(b, eta1, eta2, spec.options);
    std::vector<cl::Event> wait{done};
    const cl::CommandQueue& q = engine.queue();
    if (!t.empty())
      q.enqueueReadBuffer(b.transmitted.buffer, CL_FALSE, 0, t.size() * sizeof(Real), t.data(),
                          &wait);
    if (!r.empty())
      q.enqueueReadBuffer(b.reflected.buffer, CL_FALSE, 0, r.size() * sizeof(Real), r.data(),
                          &wait);
    if (!s.empty()) q.enqueueReadBuffer(b.status.buffer, CL_FALSE, 0, n, s.data(), &wait);
    q.finish();
  }
  Results res;
  if (!t.empty()) res.transmitted = from_layout(t, layout, n, "transmitted");
  if (!r.empty()) res.reflected = from_layout(r, layout, n, "reflected");
  for (std::size_t k = 0; k < s.size(); ++k)
    EXPECT_LE(s[k], 2) << "status of ray " << k << " is " << int(s[k])
                       << (s[k] == kPoisonStatus ? " (never written)" : "");
  res.status = std::move(s);
  return res;
}

}  // namespace

Results run(Engine& engine, const Rays& rays, double eta1, double eta2, const RunSpec& spec) {
  if (stores_double(spec.options.precision))
    return run_typed<double>(engine, rays, eta1, eta2, spec);
  return run_typed<float>(engine, rays, eta1, eta2, spec);
}

std::filesystem::path broken_kernel_copy(const std::filesystem::path& dir, std::string_view broken,
                                         std::string_view appended) {
  namespace fs = std::filesystem;
  fs::remove_all(dir);
  for (const std::string& name : embedded_kernel_files()) {
    fs::create_directories((dir / name).parent_path());
    std::ofstream(dir / name) << kernel_file(name);
  }
  if (!fs::exists(dir / broken)) ADD_FAILURE() << "no kernel file " << broken << " to break";
  std::ofstream(dir / broken, std::ios::app) << '\n' << appended << '\n';
  return dir;
}

}  // namespace refract::test
