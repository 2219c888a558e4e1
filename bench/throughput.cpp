#include "throughput.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <limits>
#include <memory>
#include <numeric>
#include <thread>

#include "drjit_peer.hpp"
#include "host_loops.hpp"
#include "memory.hpp"
#include "refract/error.hpp"
#include "refract/reference.hpp"
#include "stats.hpp"
#include "workload.hpp"

namespace refract_bench {

std::size_t last_level_cache_bytes() {
  std::size_t best = 0;
  for (int index = 0; index < 8; ++index) {
    std::ifstream f("/sys/devices/system/cpu/cpu0/cache/index" + std::to_string(index) + "/size");
    std::string text;
    if (!(f >> text)) break;
    std::size_t value = std::stoull(text);
    char unit = text.back();
    value *= unit == 'K' ? 1024 : unit == 'M' ? 1024 * 1024 : 1;
    best = std::max(best, value);
  }
  return best;
}

namespace {

using refract::Vec3;

// ---- The data of one size: rays in each layout, shared outputs ----

struct GroupKey {
  refract::Layout layout;
  Storage storage;
  bool operator==(const GroupKey&) const = default;
  refract::Precision precision() const { return storing(storage); }
  std::size_t vector_bytes() const { return refract::bytes_per_vector(layout, precision()); }
};

/// Incident and normal arrays of n rays in one layout and storage type, on the host and as the
/// kernel-only device buffers.
struct Group {
  GroupKey key;
  HostBuffer incident, normal;
  cl::Buffer device_incident, device_normal;
};

/// Outputs shared by every competitor of a phase (each overwrites them): sized for the largest
/// layout, on the host (end-to-end, peers) and as device buffers (kernel-only).
struct Outputs {
  HostBuffer transmitted, reflected, status;
  cl::Buffer device_transmitted, device_reflected, device_status;
};

struct Check {
  double max_abs_error = 0;  // over every component of T and R of the sampled rays
  std::size_t status_mismatches = 0, samples = 0;
  // A coarse check (layout, indexing and plumbing errors, not accuracy: that is the metrics'
  // job): float results within 1e-3 of Snell's law, double within 1e-9, plus the encoding's own
  // quantum for compact layouts.
  bool ok(const GroupKey& data) const {
    const double tolerance = (data.storage == Storage::f64 ? 1e-9 : 1e-3) +
                             4 * refract::info(data.layout).output_quantum;
    return status_mismatches == 0 && max_abs_error <= tolerance;
  }
};

enum class Kind { kernel, end_to_end, peer, roofline };

struct Competitor {
  Kind kind;
  std::string label;
  const Variant* variant = nullptr;  // kernel and end-to-end
  std::string peer;                  // peer name
  GroupKey data;                     // the rays it reads and the layout it writes
  std::function<void()> call;
  std::function<void()> poison;  // marks the sampled outputs invalid before the checked call
  std::function<Check()> check;
  // Set where the competitor times itself (the Dr.Jit child): seconds for k calls. `call` is then
  // the checked call only.
  std::function<double(int)> timed;
  Record info;  // extra fields of its record (the Dr.Jit peer's versions, vector width, ...)
  int inner = 1;
  std::vector<double> samples;
  Check checked;
  std::string error;
};

struct Peer {
  std::string name, description;
  GroupKey data;
  void (*loop)(const float*, const float*, std::size_t, float, float*, float*, std::uint8_t*);
};

/// The in-process peers. Every one computes T, R and status with the bench's conventions (I
/// towards the surface, unit N on I's side, I·N < 0, eta = eta1/eta2, T = 0 and status 1 under
/// total internal reflection, R = I + 2 c1 N). The Dr.Jit peer, a child process, is added by
/// run_phase.
std::vector<Peer> peers(const Options& options) {
  constexpr refract::Layout packed = refract::Layout::packed, planar = refract::Layout::planar;
  std::vector<Peer> out = {
      {"cpp_soa", "C++ loop, SoA, omp parallel for simd", {planar, Storage::f32}, cpp_heckbert_soa},
      {"cpp_aos", "C++ loop, AoS, omp parallel for", {packed, Storage::f32}, cpp_heckbert_aos},
      {"glm_refract",
       "glm::refract loop, AoS, omp parallel for",
       {packed, Storage::f32},
       glm_refract_loop},
  };
  if (options.highway && have_highway())
    out.push_back({"highway_soa",
                   std::string("Highway ") + highway_target() +
                       " SoA, streaming stores, omp over 64-ray blocks",
                   {planar, Storage::f32},
                   highway_heckbert_soa});
  return out;
}

/// The Dr.Jit peer's rays: planar float, like cpp_soa's.
constexpr GroupKey kDrJitData{refract::Layout::planar, Storage::f32};

/// Whether the Dr.Jit peer's line ("skipped: why", or what it runs) was printed already: once per
/// run, not once per size.
bool drjit_reported = false;

/// Bytes of one direction in the widest layout of a phase: the shared outputs hold any of them.
std::size_t largest_vector_bytes(const std::vector<GroupKey>& keys) {
  std::size_t vb = 0;
  for (const GroupKey& k : keys) vb = std::max(vb, k.vector_bytes());
  return vb;
}

std::vector<std::size_t> sample_indices(std::size_t n) {
  const std::size_t count = std::min<std::size_t>(n, 1024);
  std::vector<std::size_t> idx;
  for (std::size_t i = 0; i < count; ++i)
    idx.push_back(i * (n - 1) / std::max<std::size_t>(count - 1, 1));
  return idx;
}

class SizeRun {
 public:
  SizeRun(refract::Engine& engine, const Options& options, const std::vector<Variant>& variants,
          const Roofline& roofline, RooflineProbe* probe,
          const std::map<std::string, AccuracyResult>& accuracy, Report& report, int log2)
      : engine_(engine),
        options_(options),
        variants_(variants),
        roofline_(roofline),
        probe_(probe),
        accuracy_(accuracy),
        report_(report),
        n_(std::size_t{1} << log2),
        log2_(log2),
        rays_(options.seed),
        samples_(sample_indices(n_)) {
    const std::string& mode = options.device_buffers;
    host_ptr_ = mode == "host-ptr" || (mode == "auto" && engine.device().host_unified_memory);
  }

  void run();

 private:
  std::size_t group_bytes(const GroupKey& g) const {
    return 2 * g.vector_bytes() * n_ * (host_ptr_ ? 1 : 2);
  }
  std::size_t output_bytes(const std::vector<GroupKey>& groups) const {
    std::size_t one = (2 * largest_vector_bytes(groups) + 1) * n_;
    // Outputs on host and device, plus the end-to-end path's own device copies where the device
    // does not share host memory.
    std::size_t copies = host_ptr_ ? 1 : 2;
    if (!engine_.device().host_unified_memory && options_.end_to_end) copies += 1;
    return one * copies;
  }

  void run_phase(const std::vector<GroupKey>& keys);
  Group make_group(const GroupKey& key);
  Outputs make_outputs(const std::vector<GroupKey>& keys);
  Competitor kernel_competitor(const Variant& v, Group& g, Outputs& out);
  Competitor end_to_end_competitor(const Variant& v, Group& g, Outputs& out);
  Competitor peer_competitor(const Peer& p, Group& g, Outputs& out);
  /// The Dr.Jit child's competitor on g's rays (its own outputs in the shared memory).
  Competitor drjit_competitor(const std::shared_ptr<DrJitPeer>& peer, Group& g);
  Check check_host(const GroupKey& data, const Group& g, const std::byte* t, const std::byte* r,
                   const std::uint8_t* s) const;
  void poison_host(const GroupKey& data, std::byte* t, std::byte* r, std::uint8_t* s) const;
  /// A competitor that writes the host output arrays `out`: poison them, check them.
  void attach_host_checks(Competitor& c, const Group& g, Outputs& out);
  void measure(std::vector<Competitor>& competitors);
  void record(const std::vector<Competitor>& competitors);
  void print_size_summary();

  refract::Engine& engine_;
  const Options& options_;
  const std::vector<Variant>& variants_;
  const Roofline& roofline_;
  RooflineProbe* probe_;
  // Measured in the current phase's rounds.
  double phase_triad_gbs_ = 0, phase_stream_gbs_ = 0, phase_copy_gbs_ = 0;
  double first_triad_gbs_ = 0, first_stream_gbs_ = 0;  // of this size's first phase, for the header
  const std::map<std::string, AccuracyResult>& accuracy_;
  Report& report_;
  const std::size_t n_;
  const int log2_;
  const RayGenerator rays_;
  const std::vector<std::size_t> samples_;
  bool host_ptr_ = true;
  std::vector<Record> size_records_;  // this size's kernel and peer records, for the summary
};

Group SizeRun::make_group(const GroupKey& key) {
  Group g{key, {}, {}, {}, {}};
  const std::size_t bytes = key.vector_bytes() * n_;
  g.incident = HostBuffer(bytes);
  g.normal = HostBuffer(bytes);
  fill_rays(rays_, key.layout, key.storage, n_, g.incident.data(), g.normal.data());
  const cl::Context& c = engine_.context();
  if (host_ptr_) {
    g.device_incident =
        cl::Buffer(c, CL_MEM_READ_ONLY | CL_MEM_USE_HOST_PTR, bytes, g.incident.data());
    g.device_normal = cl::Buffer(c, CL_MEM_READ_ONLY | CL_MEM_USE_HOST_PTR, bytes, g.normal.data());
  } else {
    cl::CommandQueue q = engine_.queue();
    g.device_incident = cl::Buffer(c, CL_MEM_READ_ONLY, bytes);
    g.device_normal = cl::Buffer(c, CL_MEM_READ_ONLY, bytes);
    q.enqueueWriteBuffer(g.device_incident, CL_TRUE, 0, bytes, g.incident.data());
    q.enqueueWriteBuffer(g.device_normal, CL_TRUE, 0, bytes, g.normal.data());
  }
  return g;
}

Outputs SizeRun::make_outputs(const std::vector<GroupKey>& keys) {
  const std::size_t vb = largest_vector_bytes(keys);
  Outputs o;
  o.transmitted = HostBuffer(vb * n_);
  o.reflected = HostBuffer(vb * n_);
  o.status = HostBuffer(n_);
  const cl::Context& c = engine_.context();
  auto wrap = [&](HostBuffer& h) {
    return host_ptr_ ? cl::Buffer(c, CL_MEM_READ_WRITE | CL_MEM_USE_HOST_PTR, h.size(), h.data())
                     : cl::Buffer(c, CL_MEM_READ_WRITE, h.size());
  };
  o.device_transmitted = wrap(o.transmitted);
  o.device_reflected = wrap(o.reflected);
  o.device_status = wrap(o.status);
  return o;
}

Check SizeRun::check_host(const GroupKey& data, const Group& g, const std::byte* t,
                          const std::byte* r, const std::uint8_t* s) const {
  Check c;
  const GroupKey& in = g.key;
  auto load = [this](const GroupKey& key, const std::byte* base, std::size_t k) {
    return refract::load_vector(key.layout, key.precision(), base, n_, k);
  };
  for (std::size_t k : samples_) {
    Vec3<double> i = load(in, g.incident.data(), k), nn = load(in, g.normal.data(), k);
    // Snell's law with angles: an independent derivation, in long double, on the stored rays.
    auto ref = refract::reference::snell<long double>(i.as<long double>(), nn.as<long double>(),
                                                      options_.eta1, options_.eta2);
    Vec3<double> tt = ref.transmitted.as<double>(), rr = ref.reflected.as<double>();
    Vec3<double> t_got = load(data, t, k), r_got = load(data, r, k);
    for (double d : {t_got.x - tt.x, t_got.y - tt.y, t_got.z - tt.z, r_got.x - rr.x, r_got.y - rr.y,
                     r_got.z - rr.z}) {
      double e = std::isnan(d) ? std::numeric_limits<double>::infinity() : std::fabs(d);
      c.max_abs_error = std::max(c.max_abs_error, e);
    }
    if (s[k] != static_cast<std::uint8_t>(ref.status)) ++c.status_mismatches;
    ++c.samples;
  }
  return c;
}

void SizeRun::poison_host(const GroupKey& data, std::byte* t, std::byte* r, std::uint8_t* s) const {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t k : samples_) {
    refract::store_vector(data.layout, data.precision(), t, n_, k, {nan, nan, nan});
    refract::store_vector(data.layout, data.precision(), r, n_, k, {nan, nan, nan});
    s[k] = 255;
  }
}

void SizeRun::attach_host_checks(Competitor& c, const Group& g, Outputs& out) {
  GroupKey data = g.key;
  c.poison = [this, data, &out] {
    poison_host(data, out.transmitted.data(), out.reflected.data(), out.status.as<std::uint8_t>());
  };
  c.check = [this, data, &g, &out] {
    return check_host(data, g, out.transmitted.data(), out.reflected.data(),
                      out.status.as<std::uint8_t>());
  };
}

refract::DeviceBatch device_batch(refract::Layout layout, std::size_t n, const cl::Buffer& i,
                                  const cl::Buffer& nn, const cl::Buffer& t, const cl::Buffer& r,
                                  const cl::Buffer& s) {
  refract::DeviceBatch b;
  b.layout = layout;
  b.count = n;
  b.plane_stride = n;
  b.incident.buffer = i;
  b.normal.buffer = nn;
  b.transmitted.buffer = t;
  b.reflected.buffer = r;
  b.status.buffer = s;
  return b;
}

Competitor SizeRun::kernel_competitor(const Variant& v, Group& g, Outputs& out) {
  Competitor c;
  c.kind = Kind::kernel;
  c.variant = &v;
  c.label = v.label();
  c.data = g.key;
  const refract::DeviceBatch batch =
      device_batch(v.layout, n_, g.device_incident, g.device_normal, out.device_transmitted,
                   out.device_reflected, out.device_status);
  const refract::TraceOptions opts = v.trace_options();
  const double eta1 = options_.eta1, eta2 = options_.eta2;
  refract::Engine& engine = engine_;
  c.call = [&engine, batch, opts, eta1, eta2] {
    engine.enqueue_trace(batch, eta1, eta2, opts);
    engine.queue().finish();
  };
  // The device outputs are read and written through maps: the only access OpenCL defines for a
  // buffer's memory while the buffer exists (a copy on devices without shared memory).
  auto mapped = [this, &out](cl_map_flags flags, auto&& f) {
    cl::CommandQueue q = engine_.queue();
    auto* t = static_cast<std::byte*>(
        q.enqueueMapBuffer(out.device_transmitted, CL_TRUE, flags, 0, out.transmitted.size()));
    auto* r = static_cast<std::byte*>(
        q.enqueueMapBuffer(out.device_reflected, CL_TRUE, flags, 0, out.reflected.size()));
    auto* s = static_cast<std::uint8_t*>(
        q.enqueueMapBuffer(out.device_status, CL_TRUE, flags, 0, out.status.size()));
    f(t, r, s);
    q.enqueueUnmapMemObject(out.device_transmitted, t);
    q.enqueueUnmapMemObject(out.device_reflected, r);
    q.enqueueUnmapMemObject(out.device_status, s);
    q.finish();
  };
  GroupKey data = g.key;
  c.poison = [this, mapped, data] {
    mapped(CL_MAP_WRITE,
           [&](std::byte* t, std::byte* r, std::uint8_t* s) { poison_host(data, t, r, s); });
  };
  c.check = [this, mapped, data, &g] {
    Check result;
    mapped(CL_MAP_READ, [&](std::byte* t, std::byte* r, std::uint8_t* s) {
      result = check_host(data, g, t, r, s);
    });
    return result;
  };
  return c;
}

Competitor SizeRun::end_to_end_competitor(const Variant& v, Group& g, Outputs& out) {
  Competitor c;
  c.kind = Kind::end_to_end;
  c.variant = &v;
  c.label = v.label() + " (end-to-end)";
  c.data = g.key;
  // The host arrays as they are, in the variant's layout: Engine::trace wraps them (zero-copy on
  // devices that share host memory, copies elsewhere), launches and reads back.
  refract::HostBatch batch;
  batch.layout = v.layout;
  batch.count = n_;
  batch.plane_stride = n_;
  batch.incident =
      vector_array<refract::ConstHostArray>(g.incident.data(), v.layout, v.precision, n_);
  batch.normal = vector_array<refract::ConstHostArray>(g.normal.data(), v.layout, v.precision, n_);
  batch.transmitted =
      vector_array<refract::HostArray>(out.transmitted.data(), v.layout, v.precision, n_);
  batch.reflected =
      vector_array<refract::HostArray>(out.reflected.data(), v.layout, v.precision, n_);
  batch.status = std::span<std::uint8_t>(out.status.as<std::uint8_t>(), n_);
  const refract::TraceOptions opts = v.trace_options();
  const double eta1 = options_.eta1, eta2 = options_.eta2;
  refract::Engine& engine = engine_;
  c.call = [&engine, batch, opts, eta1, eta2] { engine.trace(batch, eta1, eta2, {}, opts); };
  attach_host_checks(c, g, out);
  return c;
}

Competitor SizeRun::peer_competitor(const Peer& p, Group& g, Outputs& out) {
  Competitor c;
  c.kind = Kind::peer;
  c.peer = p.name;
  c.label = p.name + " (" + p.description + ")";
  c.data = g.key;
  const float eta = static_cast<float>(options_.eta1 / options_.eta2);
  const std::size_t n = n_;
  auto loop = p.loop;
  c.call = [loop, &g, &out, n, eta] {
    loop(g.incident.as<const float>(), g.normal.as<const float>(), n, eta,
         out.transmitted.as<float>(), out.reflected.as<float>(), out.status.as<std::uint8_t>());
  };
  attach_host_checks(c, g, out);
  return c;
}

Competitor SizeRun::drjit_competitor(const std::shared_ptr<DrJitPeer>& peer, Group& g) {
  Competitor c;
  c.kind = Kind::peer;
  c.peer = "drjit";
  const Record& info = peer->info();
  char description[160];
  std::snprintf(description, sizeof description,
                "Dr.Jit %s LLVM %s, %d-wide, %s, one fused kernel%s, child process",
                info.value("drjit_version", "?").c_str(), info.value("llvm_version", "?").c_str(),
                info.value("vector_width_floats", 0), info.value("target_cpu", "?").c_str(),
                info.value("frozen", false) ? ", dr.freeze" : "");
  c.label = "drjit (" + std::string(description) + ")";
  c.data = g.key;
  c.info = info;
  c.info["timing"] =
      "measured in the child around the calls and their dr.eval + dr.sync_thread; pipe round "
      "trip excluded";
  c.call = [peer] { peer->store(); };
  c.timed = [peer](int k) { return peer->run(k); };
  const GroupKey data = g.key;
  c.poison = [this, peer, data] {
    poison_host(data, peer->transmitted(), peer->reflected(), peer->status());
  };
  c.check = [this, peer, data, &g] {
    return check_host(data, g, peer->transmitted(), peer->reflected(), peer->status());
  };
  return c;
}

void SizeRun::measure(std::vector<Competitor>& competitors) {
  // Warm-up round: one checked call (it also pays PoCL's lazy work-group compilation for this
  // global size), then one timed call to choose how many calls make a sample.
  for (Competitor& c : competitors) {
    try {
      c.poison();
      c.call();
      c.checked = c.check();
      double t = c.timed ? c.timed(1) : time_once(c.call);
      c.inner = static_cast<int>(
          std::clamp(std::ceil(options_.min_sample_s / std::max(t, 1e-9)), 1.0, 10000.0));
    } catch (const std::exception& e) {
      c.error = e.what();
    }
  }
  for (int round = 0; round < options_.repeats; ++round) {
    // Rotate the order so that no competitor always follows the same one.
    for (std::size_t j = 0; j < competitors.size(); ++j) {
      Competitor& c = competitors[(j + static_cast<std::size_t>(round)) % competitors.size()];
      if (!c.error.empty()) continue;
      try {
        double t = c.timed ? c.timed(c.inner) : time_once([&] {
          for (int i = 0; i < c.inner; ++i) c.call();
        });
        c.samples.push_back(t / c.inner);
        // Let this competitor's threads (OpenMP's, PoCL's) go idle before the next one starts.
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      } catch (const std::exception& e) {
        c.error = e.what();
      }
    }
  }
}

std::vector<GroupKey> unique_keys(std::vector<GroupKey> keys) {
  std::vector<GroupKey> out;
  for (const GroupKey& k : keys)
    if (std::find(out.begin(), out.end(), k) == out.end()) out.push_back(k);
  return out;
}

void SizeRun::run_phase(const std::vector<GroupKey>& keys) {
  std::vector<Group> groups;
  groups.reserve(keys.size());
  for (const GroupKey& k : keys) groups.push_back(make_group(k));
  Outputs out = make_outputs(keys);
  auto group_of = [&](const GroupKey& k) -> Group& {
    for (Group& g : groups)
      if (g.key == k) return g;
    throw std::logic_error("refract-bench: no data group for a competitor");
  };
  std::vector<Competitor> competitors;
  if (options_.kernels)
    for (const Variant& v : variants_) {
      GroupKey k{v.layout, v.storage()};
      if (std::find(keys.begin(), keys.end(), k) == keys.end()) continue;
      competitors.push_back(kernel_competitor(v, group_of(k), out));
      if (options_.end_to_end) competitors.push_back(end_to_end_competitor(v, group_of(k), out));
    }
  if (options_.peers)
    for (const Peer& p : peers(options_))
      if (std::find(keys.begin(), keys.end(), p.data) != keys.end())
        competitors.push_back(peer_competitor(p, group_of(p.data), out));
  // The Dr.Jit child lives for this phase: it holds its own copy of the rays (and its outputs).
  std::shared_ptr<DrJitPeer> drjit;
  if (options_.peers && options_.drjit &&
      std::find(keys.begin(), keys.end(), kDrJitData) != keys.end()) {
    Group& g = group_of(kDrJitData);
    try {
      drjit = std::make_shared<DrJitPeer>(options_.drjit_python, g.incident.as<const float>(),
                                          g.normal.as<const float>(), n_,
                                          static_cast<float>(options_.eta1 / options_.eta2));
      competitors.push_back(drjit_competitor(drjit, g));
      if (!drjit_reported) {
        // What shows that Dr.Jit vectorises (the widest float vector of its kernel's LLVM IR)
        // and that its JIT compile is outside the timings (done in the warm-up, before "ready").
        const Record& i = drjit->info();
        std::printf(
            "  Dr.Jit peer: Dr.Jit %s on LLVM %s (%s), %d threads, %d-wide float vectors in its "
            "kernel, %s; warm-up (trace + JIT compile%s) %.3f s, outside every timing; %s\n",
            i.value("drjit_version", "?").c_str(), i.value("llvm_version", "?").c_str(),
            i.value("target_cpu", "?").c_str(), i.value("threads", 0),
            i.value("vector_width_floats", 0),
            i.value("frozen", false) ? "dr.freeze" : "traced every call",
            i.value("first_call_cache_hit", false) ? ", from Dr.Jit's kernel cache" : "",
            i.value("warmup_s", 0.0), i.value("python", "?").c_str());
      }
      drjit_reported = true;
    } catch (const std::exception& e) {
      if (!drjit_reported) std::printf("  Dr.Jit peer skipped: %s\n", e.what());
      drjit_reported = true;
    }
  }
  if (probe_ != nullptr) {
    for (const char* name : {"host_triad", "host_triad_streaming", "cl_copy_float4"}) {
      Competitor c;
      c.kind = Kind::roofline;
      c.label = name;
      c.peer = name;
      c.data = keys.front();
      RooflineProbe* probe = probe_;
      if (c.label == "host_triad")
        c.call = [probe] { probe->host_triad(); };
      else if (c.label == "host_triad_streaming")
        c.call = [probe] { probe->host_triad_streaming(); };
      else
        c.call = [probe] { probe->cl_copy(); };
      c.poison = [] {};
      c.check = [] { return Check{}; };
      competitors.push_back(std::move(c));
    }
  }
  std::printf("  2^%d rays: %zu competitors x (2 warm-up calls + %d samples) ...\n", log2_,
              competitors.size(), options_.repeats);
  std::fflush(stdout);
  measure(competitors);
  record(competitors);
}

void SizeRun::record(const std::vector<Competitor>& competitors) {
  const std::size_t llc = last_level_cache_bytes();
  // The roofline of this phase first: every fraction below refers to it.
  phase_triad_gbs_ = roofline_.triad_gbs;
  phase_stream_gbs_ = roofline_.streaming_triad_gbs;
  phase_copy_gbs_ = roofline_.cl_copy_gbs;
  for (const Competitor& c : competitors) {
    if (c.kind != Kind::roofline || c.samples.empty()) continue;
    const bool triad = c.peer == "host_triad", streaming = c.peer == "host_triad_streaming";
    const double bytes =
        triad || streaming ? RooflineProbe::triad_bytes : RooflineProbe::copy_bytes;
    Summary s = summarize(c.samples);
    Record r = roofline_record(c.peer, "interleaved",
                               triad || streaming ? omp_get_max_threads() : 0, bytes, s);
    if (streaming) r["stores"] = stream_triad_nt_isa();
    r["n_rays"] = n_;  // the batch size whose rounds it ran in
    r["log2_rays"] = log2_;
    (triad       ? phase_triad_gbs_
     : streaming ? phase_stream_gbs_
                 : phase_copy_gbs_) = bytes / s.median / 1e9;
    report_.add(r);
  }
  if (first_stream_gbs_ == 0) first_stream_gbs_ = phase_stream_gbs_;
  if (first_triad_gbs_ == 0) first_triad_gbs_ = phase_triad_gbs_;
  auto rate_fields = [&](Record& r, const std::string& prefix, double seconds, std::size_t bpr) {
    const double gbs = static_cast<double>(bpr) * static_cast<double>(n_) / seconds / 1e9;
    r[prefix + "mrays_per_s"] = static_cast<double>(n_) / seconds / 1e6;
    r[prefix + "gbytes_per_s"] = gbs;
    r[prefix + "roofline_fraction"] = gbs / phase_triad_gbs_;
    r[prefix + "streaming_triad_fraction"] = gbs / phase_stream_gbs_;
    r[prefix + "cl_copy_fraction"] = gbs / phase_copy_gbs_;
  };
  auto base = [&](Record r, const GroupKey& data, std::size_t bpr) {
    r["layout"] = std::string(refract::to_string(data.layout));
    r["storage"] = std::string(to_string(data.storage));
    r["n_rays"] = n_;
    r["log2_rays"] = log2_;
    r["bytes_per_ray"] = bpr;
    r["working_set_bytes"] = bpr * n_;
    r["fits_in_last_level_cache"] = llc != 0 && bpr * n_ <= llc;
    r["repeats"] = options_.repeats;
    r["roofline_triad_gbytes_per_s"] = phase_triad_gbs_;
    r["roofline_streaming_triad_gbytes_per_s"] = phase_stream_gbs_;
    r["roofline_triad_interleaved"] = probe_ != nullptr;
    return r;
  };
  auto check_fields = [](Record& r, const std::string& prefix, const Competitor& c) {
    r[prefix + "check_max_abs_error"] =
        c.checked.samples ? Record(c.checked.max_abs_error) : Record();
    r[prefix + "check_status_mismatches"] =
        c.checked.samples ? Record(c.checked.status_mismatches) : Record();
    r[prefix + "check_ok"] = c.checked.samples ? Record(c.checked.ok(c.data)) : Record();
    if (!c.error.empty()) r[prefix + "error"] = c.error;
    r[prefix + "calls_per_sample"] = c.inner;
  };

  for (std::size_t i = 0; i < competitors.size(); ++i) {
    const Competitor& c = competitors[i];
    const std::size_t bpr = bytes_per_ray(c.data.layout, c.data.storage);
    if (c.kind == Kind::kernel) {
      const Variant& v = *c.variant;
      Record r = base(throughput_record_skeleton("kernel"), c.data, bpr);
      r["name"] = v.label();
      r["method"] = std::string(refract::to_string(v.method));
      r["form"] = std::string(refract::to_string(v.form));
      r["precision"] = std::string(refract::to_string(v.precision));
      r["rays_per_item"] = v.rays_per_item;  // 0: the library's choice ("tuned" says whose)
      if (v.rays_per_item == 0) {
        // The library's choice, as it resolved it: tuned and untuned may be the same.
        r["tuned"] = v.tuned;
        const refract::KernelConfig k =
            engine_.config_for(v.trace_options(), v.layout, refract::Outputs{});
        refract::TunedChoice chosen;
        chosen.rays_per_item = k.rays_per_item;
        chosen.contiguous_walk = k.contiguous_walk;
        chosen.prefetch_rays = k.prefetch_rays;
        r["chosen"] = chosen.knobs();
      }
      r["streaming"] = v.streaming == refract::TraceOptions::Streaming::always  ? "always"
                       : v.streaming == refract::TraceOptions::Streaming::never ? "never"
                                                                                : "auto";
      r["prefetch_rays"] = v.prefetch_rays >= 0 ? Record(v.prefetch_rays) : Record("auto");
      r["work_split"] =
          v.work_split == refract::TraceOptions::WorkSplit::interleaved  ? "interleaved"
          : v.work_split == refract::TraceOptions::WorkSplit::contiguous ? "contiguous"
                                                                         : "auto";
      check_fields(r, "", c);
      if (!c.samples.empty()) {
        put_summary(r, "kernel", summarize(c.samples));
        rate_fields(r, "", r["kernel_s"].get<double>(), bpr);
      }
      // The end-to-end competitor of the same variant follows it in the list.
      if (i + 1 < competitors.size() && competitors[i + 1].kind == Kind::end_to_end &&
          competitors[i + 1].variant == c.variant) {
        const Competitor& e = competitors[i + 1];
        r["end_to_end_via"] = "Engine::trace";
        check_fields(r, "end_to_end_", e);
        if (!e.samples.empty()) {
          put_summary(r, "end_to_end", summarize(e.samples));
          rate_fields(r, "end_to_end_", r["end_to_end_s"].get<double>(), bpr);
          if (r["kernel_s"].is_number())
            r["end_to_end_over_kernel"] =
                r["end_to_end_s"].get<double>() / r["kernel_s"].get<double>();
        }
      }
      auto acc = accuracy_.find(v.label());
      add_accuracy_fields(
          r, acc == accuracy_.end() ? std::nullopt : std::optional<AccuracyResult>(acc->second));
      size_records_.push_back(r);
    } else if (c.kind == Kind::peer) {
      Record r = base(throughput_record_skeleton("peer"), c.data, bpr);
      r["name"] = c.peer;
      r["description"] = c.label;
      r["method"] = "heckbert";
      r["form"] = "textbook";
      r["precision"] = "float";
      r["compiler_flags"] = c.peer == "drjit" ? "Dr.Jit LLVM back end (JIT)"
                                              : "-O3 -march=native -fno-math-errno -fopenmp";
      for (auto it = c.info.begin(); it != c.info.end(); ++it) r[it.key()] = *it;
      check_fields(r, "", c);
      if (!c.samples.empty()) {
        // A peer works on host arrays: its time is end-to-end by nature.
        put_summary(r, "end_to_end", summarize(c.samples));
        rate_fields(r, "", r["end_to_end_s"].get<double>(), bpr);
      }
      size_records_.push_back(r);
    }
  }
}

double number_or(const Record& r, const char* key, double fallback) {
  auto it = r.find(key);
  return it != r.end() && it->is_number() ? it->get<double>() : fallback;
}

std::string ms_range(const Record& r, const std::string& prefix) {
  if (!r[prefix + "_s"].is_number()) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3f [%.3f-%.3f]", r[prefix + "_s"].get<double>() * 1e3,
                r[prefix + "_min_s"].get<double>() * 1e3, r[prefix + "_max_s"].get<double>() * 1e3);
  return buf;
}

void SizeRun::print_size_summary() {
  std::vector<Record*> kernels, peer_records;
  for (Record& r : size_records_) (r["kind"] == "kernel" ? kernels : peer_records).push_back(&r);
  // Best peer: the fastest of the C++ loops (glm included), by median.
  double best_peer_s = std::numeric_limits<double>::infinity();
  std::string best_peer;
  for (Record* p : peer_records)
    if (number_or(*p, "end_to_end_s", 1e300) < best_peer_s)
      best_peer_s = (*p)["end_to_end_s"].get<double>(), best_peer = (*p)["name"];
  for (Record* k : kernels) {
    Record& r = *k;
    for (Record* p : peer_records) {
      double ps = number_or(*p, "end_to_end_s", NAN);
      std::string name = (*p)["name"];
      r["kernel_over_" + name] =
          number_or(r, "kernel_s", NAN) > 0 ? ps / number_or(r, "kernel_s", NAN) : NAN;
      r["end_to_end_over_" + name] = ps / number_or(r, "end_to_end_s", NAN);
    }
    if (!peer_records.empty()) {
      r["best_peer"] = best_peer;
      r["kernel_over_best_peer"] = best_peer_s / number_or(r, "kernel_s", NAN);
      r["end_to_end_over_best_peer"] = best_peer_s / number_or(r, "end_to_end_s", NAN);
    }
    for (auto it = r.begin(); it != r.end(); ++it)
      if (it->is_number_float() && !std::isfinite(it->get<double>())) *it = nullptr;
  }
  std::sort(kernels.begin(), kernels.end(), [](Record* a, Record* b) {
    return number_or(*a, "mrays_per_s", 0) > number_or(*b, "mrays_per_s", 0);
  });

  const std::size_t llc = last_level_cache_bytes();
  std::printf(
      "\n== 2^%d = %zu rays ==  (median [min-max] of %d samples; GB/s counts I, N read and "
      "T, R, status written; /triad, /stream = fraction of the host triad, %.1f GB/s, and of the "
      "host triad with streaming stores, %.1f GB/s, %s)\n",
      log2_, n_, options_.repeats, first_triad_gbs_, first_stream_gbs_,
      probe_ ? "measured in the same rounds" : "measured at the start");
  if (llc != 0 && 49 * n_ <= llc)
    std::printf(
        "   working sets marked * fit in the %zu MiB last-level cache: fractions above 1 "
        "are cache, not DRAM, bandwidth\n",
        llc >> 20);
  std::printf("  %-45s %5s | %-26s %8s %6s %6s %6s | %-26s %8s %6s %6s %6s | %6s %6s  %s\n",
              "variant", "B/ray", "kernel ms", "Mray/s", "GB/s", "/triad", "/stream",
              "end-to-end ms", "Mray/s", "/triad", "/stream", "e2e/k", "k/peer", "e/peer", "check");
  for (Record* k : kernels) {
    const Record& r = *k;
    // operator[] on a const json with a missing key is undefined: --no-end-to-end has none.
    bool ok = r.value("check_ok", false) == true &&
              (!r.contains("end_to_end_check_ok") || r["end_to_end_check_ok"].is_null() ||
               r["end_to_end_check_ok"] == true);
    std::string note = r.contains("error") ? "ERROR: " + r["error"].get<std::string>()
                       : ok                ? "ok"
                                           : "CHECK FAILED";
    std::printf(
        "  %-45s %4zu%s | %-26s %8.1f %6.1f %6.2f %6.2f | %-26s %8.1f %6.2f %6.2f %6.2f | %6.2f "
        "%6.2f  %s\n",
        r["name"].get<std::string>().c_str(), r["bytes_per_ray"].get<std::size_t>(),
        r["fits_in_last_level_cache"] == true ? "*" : " ", ms_range(r, "kernel").c_str(),
        number_or(r, "mrays_per_s", NAN), number_or(r, "gbytes_per_s", NAN),
        number_or(r, "roofline_fraction", NAN), number_or(r, "streaming_triad_fraction", NAN),
        ms_range(r, "end_to_end").c_str(), number_or(r, "end_to_end_mrays_per_s", NAN),
        number_or(r, "end_to_end_roofline_fraction", NAN),
        number_or(r, "end_to_end_streaming_triad_fraction", NAN),
        number_or(r, "end_to_end_over_kernel", NAN), number_or(r, "kernel_over_best_peer", NAN),
        number_or(r, "end_to_end_over_best_peer", NAN), note.c_str());
  }
  for (Record* p : peer_records) {
    const Record& r = *p;
    bool ok = r["check_ok"] == true;
    std::printf(
        "  %-45s %4zu%s | %-26s %8s %6s %6s %6s | %-26s %8.1f %6.2f %6.2f %6s | %6s %6s  %s\n",
        ("peer " + r["name"].get<std::string>()).c_str(), r["bytes_per_ray"].get<std::size_t>(),
        r["fits_in_last_level_cache"] == true ? "*" : " ", "-", "", "", "", "",
        ms_range(r, "end_to_end").c_str(), number_or(r, "mrays_per_s", NAN),
        number_or(r, "roofline_fraction", NAN), number_or(r, "streaming_triad_fraction", NAN), "",
        "", "",
        r.contains("error") ? ("ERROR: " + r["error"].get<std::string>()).c_str()
        : ok                ? "ok"
                            : "CHECK FAILED");
  }
  if (!kernels.empty() && !peer_records.empty()) {
    const Record& fastest = *kernels.front();
    Record* fastest_e2e =
        *std::max_element(kernels.begin(), kernels.end(), [](Record* a, Record* b) {
          return number_or(*a, "end_to_end_mrays_per_s", 0) <
                 number_or(*b, "end_to_end_mrays_per_s", 0);
        });
    std::printf("  fastest kernel-only: %s, %.0f Mray/s:",
                fastest["name"].get<std::string>().c_str(), number_or(fastest, "mrays_per_s", NAN));
    for (Record* p : peer_records)
      std::printf(
          " %.2fx %s",
          number_or(fastest, ("kernel_over_" + (*p)["name"].get<std::string>()).c_str(), NAN),
          (*p)["name"].get<std::string>().c_str());
    std::printf("\n  fastest end-to-end:  %s, %.0f Mray/s:",
                (*fastest_e2e)["name"].get<std::string>().c_str(),
                number_or(*fastest_e2e, "end_to_end_mrays_per_s", NAN));
    for (Record* p : peer_records)
      std::printf(" %.2fx %s",
                  number_or(*fastest_e2e,
                            ("end_to_end_over_" + (*p)["name"].get<std::string>()).c_str(), NAN),
                  (*p)["name"].get<std::string>().c_str());
    std::printf("  (peer time / our time)\n");
  }
  std::fflush(stdout);
  for (Record& r : size_records_) report_.add(std::move(r));
  size_records_.clear();
}

void SizeRun::run() {
  std::vector<GroupKey> wanted;
  if (options_.kernels)
    for (const Variant& v : variants_) wanted.push_back({v.layout, v.storage()});
  if (options_.peers)
    for (const Peer& p : peers(options_)) wanted.push_back(p.data);
  // Float groups first (the peers read float), then double; table order within each.
  std::stable_sort(wanted.begin(), wanted.end(),
                   [](const GroupKey& a, const GroupKey& b) { return a.storage < b.storage; });
  wanted = unique_keys(wanted);

  double budget = options_.memory_budget_gib > 0
                      ? options_.memory_budget_gib * (1ull << 30)
                      : 0.6 * static_cast<double>(available_memory_bytes());
  // Greedy phases: as many groups at once as the budget allows (interleaving needs them alive
  // together); a group that alone exceeds it is skipped.
  std::vector<std::vector<GroupKey>> phases;
  std::vector<GroupKey> current;
  auto phase_bytes = [&](const std::vector<GroupKey>& gs) {
    std::size_t b = output_bytes(gs);
    for (const GroupKey& g : gs) b += group_bytes(g);
    // The Dr.Jit peer: the shared memory (49 bytes a ray) and the child's own copy of the rays
    // and its outputs (as much again).
    if (options_.peers && options_.drjit && std::find(gs.begin(), gs.end(), kDrJitData) != gs.end())
      b += 2 * 49 * n_;
    return static_cast<double>(b);
  };
  for (const GroupKey& g : wanted) {
    std::vector<GroupKey> with = current;
    with.push_back(g);
    if (phase_bytes(with) <= budget) {
      current = with;
      continue;
    }
    if (!current.empty()) phases.push_back(current);
    current.clear();
    if (phase_bytes({g}) <= budget) {
      current.push_back(g);
    } else {
      std::printf(
          "  2^%d rays, %s %s: skipped, needs %.1f GiB (budget %.1f GiB; "
          "--memory-budget-gib)\n",
          log2_, std::string(refract::to_string(g.layout)).c_str(),
          std::string(to_string(g.storage)).c_str(), phase_bytes({g}) / (1ull << 30),
          budget / (1ull << 30));
    }
  }
  if (!current.empty()) phases.push_back(current);
  if (phases.size() > 1)
    std::printf(
        "  2^%d rays: memory budget %.1f GiB splits this size into %zu phases; "
        "competitors are interleaved within a phase only\n",
        log2_, budget / (1ull << 30), phases.size());
  std::fflush(stdout);
  for (const auto& phase : phases) run_phase(phase);
  print_size_summary();
}

}  // namespace

void run_throughput(refract::Engine& engine, const Options& options,
                    const std::vector<Variant>& variants, const Roofline& roofline,
                    RooflineProbe* probe, const std::map<std::string, AccuracyResult>& accuracy,
                    Report& report) {
  for (int log2 : options.size_log2) {
    SizeRun run(engine, options, variants, roofline, probe, accuracy, report, log2);
    run.run();
  }
}

}  // namespace refract_bench
