// The Highway peer: what a performance engineer writes by hand for SoA rays. Compiled with
// -O3 -march=native like the other host loops (bench/CMakeLists.txt), so Highway's static target
// (HWY_STATIC_TARGET) is the best this CPU has: static dispatch, no runtime dispatch, which is
// what the other peers get too (they are compiled for this CPU alone).
//
// Conventions, as in every peer: I points towards the surface, N is unit and points into medium 1
// (the side I comes from, so I·N < 0 for the bench rays), eta = eta1/eta2. Outputs per ray:
// T (zero vector under total internal reflection), R = I + 2 c1 N, status (1 = TIR, 0 =
// refracted).
// Static dispatch only: compile for HWY_STATIC_TARGET alone. Highway 1.0.3's default target set
// otherwise stops with "best baseline should be included in dynamic targets" under -march=native
// on CPUs whose baseline is AVX3_DL (Ice Lake), which it does not count as attainable.
#define HWY_COMPILE_ONLY_STATIC 1
#include <hwy/cache_control.h>
#include <hwy/highway.h>
#include <omp.h>

#include <cmath>
#include <cstdint>

#include "host_loops.hpp"

HWY_BEFORE_NAMESPACE();
namespace refract_bench {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// Rays per block: one 64-byte line of status bytes, so that status too is written by whole
// streamed vectors (a float vector has Lanes(d) rays, fewer than a full byte vector holds).
constexpr std::size_t kBlock = 64;

struct Planes {
  const float *ix, *iy, *iz, *nx, *ny, *nz;
  float *tx, *ty, *tz, *rx, *ry, *rz;
  std::uint8_t* s;
};

/// The formula of cpp_heckbert_soa for one ray, for the remainder after the last whole block.
inline void scalar_ray(const Planes& p, std::size_t k, float eta) {
  const float c1 = -(p.ix[k] * p.nx[k] + p.iy[k] * p.ny[k] + p.iz[k] * p.nz[k]);
  const float cos2_theta_t = 1.0f - eta * eta * (1.0f - c1 * c1);
  const bool tir = cos2_theta_t < 0.0f;
  const float a = eta * c1 - std::sqrt(cos2_theta_t);  // NaN under TIR: not used there
  p.tx[k] = tir ? 0.0f : eta * p.ix[k] + a * p.nx[k];
  p.ty[k] = tir ? 0.0f : eta * p.iy[k] + a * p.ny[k];
  p.tz[k] = tir ? 0.0f : eta * p.iz[k] + a * p.nz[k];
  p.rx[k] = p.ix[k] + 2.0f * c1 * p.nx[k];
  p.ry[k] = p.iy[k] + 2.0f * c1 * p.ny[k];
  p.rz[k] = p.iz[k] + 2.0f * c1 * p.nz[k];
  p.s[k] = tir ? 1 : 0;
}

/// Rays [begin, begin + kBlock): whole vectors, streamed stores when `stream` (every output
/// address aligned), unaligned ordinary stores otherwise.
template <bool stream>
HWY_INLINE void block(const Planes& p, std::size_t begin, float eta_scalar) {
  const hn::ScalableTag<float> d;
  const hn::Rebind<std::int32_t, decltype(d)> di;
  const hn::Rebind<std::uint8_t, decltype(d)> du8;
  const hn::ScalableTag<std::uint8_t> du8_full;
  const std::size_t lanes = hn::Lanes(d);
  const auto eta = hn::Set(d, eta_scalar), eta2 = hn::Set(d, eta_scalar * eta_scalar);
  const auto one = hn::Set(d, 1.0f), zero = hn::Zero(d);
  const auto one_i = hn::Set(di, 1);
  HWY_ALIGN std::uint8_t status[kBlock];
  auto put = [&](auto v, float* to) {
    if constexpr (stream)
      hn::Stream(v, d, to);
    else
      hn::StoreU(v, d, to);
  };
  for (std::size_t j = 0; j < kBlock; j += lanes) {
    const std::size_t k = begin + j;
    const auto ix = hn::LoadU(d, p.ix + k), iy = hn::LoadU(d, p.iy + k),
               iz = hn::LoadU(d, p.iz + k);
    const auto nx = hn::LoadU(d, p.nx + k), ny = hn::LoadU(d, p.ny + k),
               nz = hn::LoadU(d, p.nz + k);
    // c1 = -(I·N) = cos(theta_i) > 0 for rays coming from N's side.
    const auto c1 = hn::Neg(hn::MulAdd(iz, nz, hn::MulAdd(iy, ny, hn::Mul(ix, nx))));
    // cos^2(theta_t) = 1 - eta^2 (1 - c1^2); negative: total internal reflection.
    const auto cos2_theta_t = hn::NegMulAdd(eta2, hn::NegMulAdd(c1, c1, one), one);
    const auto tir = hn::Lt(cos2_theta_t, zero);
    const auto a = hn::MulSub(eta, c1, hn::Sqrt(cos2_theta_t));  // NaN under TIR: masked below
    put(hn::IfThenZeroElse(tir, hn::MulAdd(a, nx, hn::Mul(eta, ix))), p.tx + k);
    put(hn::IfThenZeroElse(tir, hn::MulAdd(a, ny, hn::Mul(eta, iy))), p.ty + k);
    put(hn::IfThenZeroElse(tir, hn::MulAdd(a, nz, hn::Mul(eta, iz))), p.tz + k);
    const auto two_c1 = hn::Add(c1, c1);
    put(hn::MulAdd(two_c1, nx, ix), p.rx + k);
    put(hn::MulAdd(two_c1, ny, iy), p.ry + k);
    put(hn::MulAdd(two_c1, nz, iz), p.rz + k);
    // Status bytes of this vector into the block's line (L1), streamed below as whole vectors.
    const auto s32 = hn::IfThenElseZero(hn::RebindMask(di, tir), one_i);
    hn::StoreU(hn::DemoteTo(du8, s32), du8, status + j);
  }
  for (std::size_t j = 0; j < kBlock; j += hn::Lanes(du8_full)) {
    const auto v = hn::Load(du8_full, status + j);
    if constexpr (stream)
      hn::Stream(v, du8_full, p.s + begin + j);
    else
      hn::StoreU(v, du8_full, p.s + begin + j);
  }
}

void heckbert_soa(const Planes& p, std::size_t n, float eta) {
  const std::size_t vector_bytes = hn::Lanes(hn::ScalableTag<std::uint8_t>());
  auto aligned = [&](const void* q) {
    return reinterpret_cast<std::uintptr_t>(q) % vector_bytes == 0;
  };
  // Streamed stores need every output plane aligned to the vector; the bench's planes are (2 MiB
  // aligned bases, n a multiple of 64). A caller's odd n or base falls back to ordinary stores.
  const bool stream = aligned(p.tx) && aligned(p.ty) && aligned(p.tz) && aligned(p.rx) &&
                      aligned(p.ry) && aligned(p.rz) && aligned(p.s) &&
                      hn::Lanes(hn::ScalableTag<float>()) <= kBlock;
  const auto blocks = static_cast<std::ptrdiff_t>(n / kBlock);
#pragma omp parallel
  {
    if (stream) {
#pragma omp for schedule(static) nowait
      for (std::ptrdiff_t b = 0; b < blocks; ++b)
        block<true>(p, static_cast<std::size_t>(b) * kBlock, eta);
      // Streamed stores are weakly ordered: visible to the caller before the region ends.
      hwy::FlushStream();
    } else {
#pragma omp for schedule(static) nowait
      for (std::ptrdiff_t b = 0; b < blocks; ++b)
        block<false>(p, static_cast<std::size_t>(b) * kBlock, eta);
    }
  }
  for (std::size_t k = static_cast<std::size_t>(blocks) * kBlock; k < n; ++k) scalar_ray(p, k, eta);
}

}  // namespace HWY_NAMESPACE
}  // namespace refract_bench
HWY_AFTER_NAMESPACE();

namespace refract_bench {

bool have_highway() {
  return true;
}

const char* highway_target() {
  return hwy::TargetName(HWY_STATIC_TARGET);
}

void highway_heckbert_soa(const float* incident, const float* normal, std::size_t n, float eta,
                          float* transmitted, float* reflected, std::uint8_t* status) {
  const HWY_NAMESPACE::Planes p{incident,    incident + n,    incident + 2 * n,
                                normal,      normal + n,      normal + 2 * n,
                                transmitted, transmitted + n, transmitted + 2 * n,
                                reflected,   reflected + n,   reflected + 2 * n,
                                status};
  HWY_NAMESPACE::heckbert_soa(p, n, eta);
}

}  // namespace refract_bench
