// refract's batch kernels under Oclgrind (tests/oclgrind/run_oclgrind.sh runs this program inside
// `oclgrind`, which then is the only OpenCL platform the process sees): every layout x rays per
// work-item x output set on small batches with ragged tails, at offsets into their buffers.
//
// Oclgrind reports out-of-bounds accesses, reads of uninitialised memory and data races itself;
// this program checks what Oclgrind cannot see:
//  - every output byte of the batch's rays is written, and no byte outside them (the rays
//    before the offset, a planar buffer's plane padding) is: each case runs twice with output
//    buffers filled with two different byte patterns, and a byte that differs between the runs
//    inside the rays (or differs from its pattern outside them) is a fault;
//  - the wide work-items (4, 8, 16 rays each) give, bit for bit, what one ray per work-item
//    gives, and the one-ray results are physical (status 0-2, a unit reflected ray).
//
// Usage: oclgrind_driver [--select all|checked|unchecked]. "unchecked" is the set Oclgrind's
// uninitialised-value check cannot follow (below); run_oclgrind.sh runs it without that check.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "refract/engine.hpp"
#include "refract/layout.hpp"

namespace {

using namespace refract;

struct Case {
  Layout layout;
  Precision precision;
  int rays_per_item;
  bool all_outputs;  // T, R, status, the Fresnel reflectances (exact), eta, cos(theta_t)
};

// Oclgrind 21.10's uninitialised-value plugin takes a shufflevector mask element equal to 11 for
// an undefined lane (it compares the element with llvm::Value::UndefValueVal, an LLVM value-kind
// number that is 11 in LLVM 14, instead of the mask's undefined marker -1): the lane's shadow is
// poisoned although the lane is defined, and the report follows it to a store or a branch. The
// in-register transposes of 8 and 16 rays (kernels/layouts/vector_io.cl for packed and half,
// xyzw.cl's stores) take element 11 of a two-vector concatenation with a constant mask.
// docs/robustness.md, "Kernels under Oclgrind".
bool uninitialised_check_is_wrong_for(const Case& c) {
  // Oclgrind 21.10 also leaves bytes that clEnqueueWriteBuffer writes at a nonzero offset marked
  // uninitialised (tests/oclgrind/write_offset_repro.cpp): the engine copies a planar batch in
  // one write per plane (Oclgrind has no host-unified memory), so planar's y and z read as such.
  if (c.layout == Layout::planar) return true;
  return c.layout != Layout::oct32 && c.rays_per_item >= 8;
}

const Output kDefaultOutputs[] = {Output::transmitted, Output::reflected, Output::status};
const Output kAllOutputs[] = {Output::transmitted, Output::reflected,     Output::status,
                              Output::reflectance, Output::reflectance_s, Output::reflectance_p,
                              Output::eta,         Output::cos_theta_t};

std::vector<Output> output_set(const Case& c) {
  if (c.all_outputs) return {std::begin(kAllOutputs), std::end(kAllOutputs)};
  return {std::begin(kDefaultOutputs), std::end(kDefaultOutputs)};
}

enum class Kind { vector, scalar, byte };
Kind kind_of(Output o) {
  if (o == Output::transmitted || o == Output::reflected) return Kind::vector;
  return o == Output::status ? Kind::byte : Kind::scalar;
}

// The byte ranges ray k occupies in an array of `kind` (planar vectors: one per plane).
struct Range {
  std::size_t begin, size;
};
std::vector<Range> ray_bytes(Layout l, Precision p, Kind kind, std::size_t stride, std::size_t k) {
  if (kind == Kind::byte) return {{k, 1}};
  if (kind == Kind::scalar) return {{k * bytes_per_scalar(l, p), bytes_per_scalar(l, p)}};
  if (l != Layout::planar) return {{k * bytes_per_vector(l, p), bytes_per_vector(l, p)}};
  std::size_t e = bytes_per_vector(l, p) / 3;
  return {{k * e, e}, {(stride + k) * e, e}, {(2 * stride + k) * e, e}};
}

std::size_t array_bytes(Layout l, Precision p, Kind kind, std::size_t stride) {
  if (kind == Kind::byte) return stride;
  return stride * (kind == Kind::scalar ? bytes_per_scalar(l, p) : bytes_per_vector(l, p));
}

struct Traced {
  std::vector<std::vector<unsigned char>> outputs;  // per output of the set, the whole buffer
};

int failures = 0;
void fail(const Case& c, std::size_t n, std::size_t offset, const std::string& what) {
  if (++failures <= 40)
    std::fprintf(stderr, "FAIL %s %s %d rays/item %s, n=%zu offset=%zu: %s\n",
                 std::string(to_string(c.layout)).c_str(),
                 std::string(to_string(c.precision)).c_str(), c.rays_per_item,
                 c.all_outputs ? "all outputs" : "default outputs", n, offset, what.c_str());
}

// The host array of `bytes` at base + offset rays, as HostBatch wants it.
template <class Array, class Byte>
Array host_array(Byte* base, std::size_t bytes_in_all, std::size_t skip, ElementType type) {
  Array a;
  a.data = base + skip;
  a.type = type;
  a.size = (bytes_in_all - skip) / size_of(type);
  return a;
}

// One trace of n rays starting `offset` rays into every array, outputs filled with `pattern`.
// Host arrays (Engine::trace, the CLI's path): the engine wraps them in buffers that begin at the
// offset, so a read or write before the batch or past its end is out of the buffer's bounds.
Traced trace_once(Engine& engine, const Case& c, std::size_t n, std::size_t offset,
                  unsigned char pattern, const std::vector<Vec3<double>>& incident,
                  const std::vector<Vec3<double>>& normal) {
  const std::size_t stride = offset + n;  // planar: the planes hold the rays before the offset too
  const Layout l = c.layout;
  const Precision p = c.precision;
  HostBatch batch;
  batch.layout = l;
  batch.count = n;
  batch.plane_stride = l == Layout::planar ? stride : 0;
  // Where ray `offset` begins (planar: in the first plane).
  auto skip = [&](Kind kind) { return ray_bytes(l, p, kind, stride, offset).front().begin; };
  std::vector<std::vector<unsigned char>> inputs;
  inputs.reserve(2);
  for (const auto* rays : {&incident, &normal}) {
    std::vector<unsigned char>& host = inputs.emplace_back(array_bytes(l, p, Kind::vector, stride));
    for (std::size_t k = 0; k < n; ++k)
      store_vector(l, p, host.data(), stride, offset + k, (*rays)[k]);
  }
  batch.incident =
      host_array<ConstHostArray>(static_cast<const unsigned char*>(inputs[0].data()),
                                 inputs[0].size(), skip(Kind::vector), vector_element(l, p));
  batch.normal =
      host_array<ConstHostArray>(static_cast<const unsigned char*>(inputs[1].data()),
                                 inputs[1].size(), skip(Kind::vector), vector_element(l, p));
  Traced t;
  for (Output o : output_set(c)) {
    Kind kind = kind_of(o);
    std::vector<unsigned char>& host =
        t.outputs.emplace_back(array_bytes(l, p, kind, stride), pattern);
    ElementType type = kind == Kind::byte     ? ElementType::u8
                       : kind == Kind::vector ? vector_element(l, p)
                                              : scalar_element(l, p);
    batch[o] = host_array<HostArray>(host.data(), host.size(), skip(kind), type);
  }
  EffectInputs fx;
  if (c.all_outputs) fx.fresnel = FresnelModel::exact;
  TraceOptions options;
  options.precision = p;
  options.rays_per_item = c.rays_per_item;
  // No streaming-store calibration (a timed measurement, meaningless and slow under Oclgrind).
  options.streaming = TraceOptions::Streaming::never;
  engine.trace(batch, 1.0, 1.5, fx, options);
  return t;
}

// Traces the case at (n, offset) with both patterns; checks what was written and returns it.
Traced trace_checked(Engine& engine, const Case& c, std::size_t n, std::size_t offset,
                     const std::vector<Vec3<double>>& incident,
                     const std::vector<Vec3<double>>& normal) {
  const unsigned char a = 0x00, b = 0xA7;
  Traced ta = trace_once(engine, c, n, offset, a, incident, normal);
  Traced tb = trace_once(engine, c, n, offset, b, incident, normal);
  const std::vector<Output> set = output_set(c);
  const std::size_t stride = offset + n;
  for (std::size_t i = 0; i < set.size(); ++i) {
    const std::string name(to_string(set[i]));
    std::vector<bool> inside(ta.outputs[i].size(), false);
    for (std::size_t k = offset; k < offset + n; ++k)
      for (Range r : ray_bytes(c.layout, c.precision, kind_of(set[i]), stride, k))
        for (std::size_t j = r.begin; j < r.begin + r.size; ++j) inside[j] = true;
    for (std::size_t j = 0; j < inside.size(); ++j) {
      unsigned char va = ta.outputs[i][j], vb = tb.outputs[i][j];
      if (inside[j] && va != vb) {
        fail(c, n, offset, name + ": byte " + std::to_string(j) + " of the batch never written");
        break;
      }
      if (!inside[j] && (va != a || vb != b)) {
        fail(c, n, offset, name + ": byte " + std::to_string(j) + " outside the batch written");
        break;
      }
    }
  }
  return ta;
}

std::string describe(const Case& c) {
  return std::string(to_string(c.layout)) + " " + std::string(to_string(c.precision)) + " x" +
         std::to_string(c.rays_per_item) + (c.all_outputs ? " all" : " default");
}

}  // namespace

int main(int argc, char** argv) {
  std::string select = "all";
  if (argc == 3 && std::string(argv[1]) == "--select") select = argv[2];
  if (select != "all" && select != "checked" && select != "unchecked") {
    std::fprintf(stderr, "usage: %s [--select all|checked|unchecked]\n", argv[0]);
    return 2;
  }
  try {
    Engine engine;
    std::printf("device: %s / %s\n", engine.device().platform_name.c_str(),
                engine.device().device_name.c_str());
    if (engine.device().platform_name.find("Oclgrind") == std::string::npos) {
      std::fprintf(stderr, "the platform is not Oclgrind: run this program inside `oclgrind`\n");
      return 1;
    }
    // Rays on both sides of the surface (eta 1 -> 1.5: leaving rays can be totally reflected),
    // and one invalid ray (a zero normal), per batch.
    std::mt19937_64 rng(20261215);
    std::normal_distribution<double> gauss;
    auto unit = [&] {
      Vec3<double> v{gauss(rng), gauss(rng), gauss(rng)};
      return v / std::sqrt(dot(v, v));
    };
    const std::size_t most = 33;
    std::vector<Vec3<double>> incident(most), normal(most);
    for (std::size_t k = 0; k < most; ++k) {
      incident[k] = unit();
      normal[k] = unit();
    }
    normal[5] = {0, 0, 0};
    // n = 1, 17, 33: one ray, ragged tails of every lane width; offsets of odd ray counts.
    const std::pair<std::size_t, std::size_t> sizes[] = {{1, 0}, {17, 3}, {33, 5}};
    std::vector<Case> cases;
    for (Layout l : {Layout::packed, Layout::xyzw, Layout::planar, Layout::half, Layout::oct32})
      for (Precision p : {Precision::float32, Precision::float64})
        for (bool all : {false, true})
          for (int lanes : {1, 4, 8, 16}) {
            if (p == Precision::float64 && (l == Layout::half || l == Layout::oct32)) continue;
            cases.push_back({l, p, lanes, all});
          }
    std::size_t ran = 0;
    std::vector<Traced> one_ray;  // the 1-lane results of the current layout/precision/outputs
    for (const Case& c : cases) {
      auto wanted_case = [&](const Case& w) {
        return select == "all" || (select == "unchecked") == uninitialised_check_is_wrong_for(w);
      };
      bool wanted = wanted_case(c);
      // The 1-lane results are the reference of the wider ones: traced whenever a case of the
      // group is wanted.
      bool needed = wanted;
      if (c.rays_per_item == 1) {
        one_ray.clear();
        for (int lanes : {4, 8, 16})
          needed |= wanted_case({c.layout, c.precision, lanes, c.all_outputs});
      }
      if (!needed) continue;
      std::size_t s = 0;
      for (auto [n, offset] : sizes) {
        // Oclgrind's reports follow on stderr: each names its case.
        std::fprintf(stderr, "case %s, n=%zu offset=%zu\n", describe(c).c_str(), n, offset);
        Traced t = trace_checked(engine, c, n, offset, incident, normal);
        if (c.rays_per_item == 1) {
          const std::size_t stride = offset + n;
          const auto& status = t.outputs[2];
          for (std::size_t k = offset; k < offset + n; ++k) {
            if (status[k] > 2) fail(c, n, offset, "status " + std::to_string(status[k]));
            Vec3<double> r = load_vector(c.layout, c.precision, t.outputs[1].data(), stride, k);
            double len = std::sqrt(dot(r, r));
            bool compact = c.layout == Layout::half || c.layout == Layout::oct32;
            if (status[k] != 2 && !(std::fabs(len - 1) <= (compact ? 2e-3 : 1e-5)))
              fail(c, n, offset, "|R| = " + std::to_string(len) + " for ray " + std::to_string(k));
          }
          one_ray.push_back(std::move(t));
        } else if (t.outputs != one_ray.at(s).outputs) {
          fail(c, n, offset, "results differ from one ray per work-item");
        }
        ++s;
      }
      if (wanted) {
        ++ran;
        std::printf("ok-ran %s\n", describe(c).c_str());
      }
    }
    std::printf("%zu cases (select %s), %d failures\n", ran, select.c_str(), failures);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "FAIL: %s\n", e.what());
    return 1;
  }
  return failures == 0 ? 0 : 1;
}
