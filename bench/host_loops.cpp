// Compiled with -O3 -march=native -fno-math-errno (see bench/CMakeLists.txt); the vectoriser's
// report for this file is written to <build>/bench/host_loops.vec.txt.
#include "host_loops.hpp"

#include <omp.h>

#include <cmath>
#include <cstdint>
#include <stdexcept>

#if defined(__SSE2__)
#include <immintrin.h>
#endif

namespace refract_bench {

namespace {
struct Xyz {
  float x, y, z;
};
static_assert(sizeof(Xyz) == 12, "packed xyz rays");
}  // namespace

void cpp_heckbert_soa(const float* incident, const float* normal, std::size_t n, float eta,
                      float* transmitted, float* reflected, std::uint8_t* status) {
  const float* __restrict ix = incident;
  const float* __restrict iy = incident + n;
  const float* __restrict iz = incident + 2 * n;
  const float* __restrict nx = normal;
  const float* __restrict ny = normal + n;
  const float* __restrict nz = normal + 2 * n;
  float* __restrict tx = transmitted;
  float* __restrict ty = transmitted + n;
  float* __restrict tz = transmitted + 2 * n;
  float* __restrict rx = reflected;
  float* __restrict ry = reflected + n;
  float* __restrict rz = reflected + 2 * n;
  std::uint8_t* __restrict s = status;
  const auto count = static_cast<std::ptrdiff_t>(n);
#pragma omp parallel for simd schedule(static)
  for (std::ptrdiff_t k = 0; k < count; ++k) {
    float c1 = -(ix[k] * nx[k] + iy[k] * ny[k] + iz[k] * nz[k]);
    float cos2_theta_t = 1.0f - eta * eta * (1.0f - c1 * c1);
    bool total_internal_reflection = cos2_theta_t < 0.0f;
    float a = eta * c1 - std::sqrt(cos2_theta_t);  // NaN under TIR: not used there
    tx[k] = total_internal_reflection ? 0.0f : eta * ix[k] + a * nx[k];
    ty[k] = total_internal_reflection ? 0.0f : eta * iy[k] + a * ny[k];
    tz[k] = total_internal_reflection ? 0.0f : eta * iz[k] + a * nz[k];
    rx[k] = ix[k] + 2.0f * c1 * nx[k];
    ry[k] = iy[k] + 2.0f * c1 * ny[k];
    rz[k] = iz[k] + 2.0f * c1 * nz[k];
    s[k] = total_internal_reflection ? 1 : 0;
  }
}

void cpp_heckbert_aos(const float* incident, const float* normal, std::size_t n, float eta,
                      float* transmitted, float* reflected, std::uint8_t* status) {
  const Xyz* __restrict i = reinterpret_cast<const Xyz*>(incident);
  const Xyz* __restrict nn = reinterpret_cast<const Xyz*>(normal);
  Xyz* __restrict t = reinterpret_cast<Xyz*>(transmitted);
  Xyz* __restrict r = reinterpret_cast<Xyz*>(reflected);
  std::uint8_t* __restrict s = status;
  const auto count = static_cast<std::ptrdiff_t>(n);
#pragma omp parallel for schedule(static)
  for (std::ptrdiff_t k = 0; k < count; ++k) {
    Xyz in = i[k], nk = nn[k];
    float c1 = -(in.x * nk.x + in.y * nk.y + in.z * nk.z);
    float cos2_theta_t = 1.0f - eta * eta * (1.0f - c1 * c1);
    bool total_internal_reflection = cos2_theta_t < 0.0f;
    float a = eta * c1 - std::sqrt(cos2_theta_t);  // NaN under TIR: not used there
    if (total_internal_reflection)
      t[k] = {0.0f, 0.0f, 0.0f};
    else
      t[k] = {eta * in.x + a * nk.x, eta * in.y + a * nk.y, eta * in.z + a * nk.z};
    r[k] = {in.x + 2.0f * c1 * nk.x, in.y + 2.0f * c1 * nk.y, in.z + 2.0f * c1 * nk.z};
    s[k] = total_internal_reflection ? 1 : 0;
  }
}

void stream_triad(double* a, const double* b, const double* c, std::size_t n, double s,
                  int threads) {
  double* __restrict pa = a;
  const double* __restrict pb = b;
  const double* __restrict pc = c;
  const auto count = static_cast<std::ptrdiff_t>(n);
#pragma omp parallel for simd schedule(static) num_threads(threads)
  for (std::ptrdiff_t k = 0; k < count; ++k) pa[k] = pb[k] + s * pc[k];
}

const char* stream_triad_nt_isa() {
#if defined(__AVX512F__)
  return "AVX-512 vmovntpd";
#elif defined(__AVX__)
  return "AVX vmovntpd";
#elif defined(__SSE2__)
  return "SSE2 movntpd";
#else
  return "plain stores (no streaming-store instructions on this target)";
#endif
}

void stream_triad_nt(double* a, const double* b, const double* c, std::size_t n, double s,
                     int threads) {
#if defined(__AVX512F__)
  constexpr std::size_t lanes = 8;
#elif defined(__AVX__)
  constexpr std::size_t lanes = 4;
#elif defined(__SSE2__)
  constexpr std::size_t lanes = 2;
#else
  constexpr std::size_t lanes = 1;
#endif
  // Written by hand rather than left to the compiler: GCC emits streaming stores only for explicit
  // intrinsics, whatever the pragma.
#pragma omp parallel num_threads(threads)
  {
    // Each thread a contiguous block of whole 64-byte lines, equal shares as schedule(static)
    // gives the ordinary triad and HostBuffer's first touch; the last thread takes the rest.
    const auto threads_now = static_cast<std::size_t>(omp_get_num_threads());
    const auto t = static_cast<std::size_t>(omp_get_thread_num());
    const std::size_t lines = n / 8;
    std::size_t k = lines * t / threads_now * 8;
    const std::size_t end = t + 1 == threads_now ? n : lines * (t + 1) / threads_now * 8;
    // A streamed store needs an aligned address: scalar until a is aligned to the vector.
    for (; k < end && reinterpret_cast<std::uintptr_t>(a + k) % (lanes * sizeof(double)) != 0; ++k)
      a[k] = b[k] + s * c[k];
#if defined(__AVX512F__)
    const __m512d vs = _mm512_set1_pd(s);
    for (; k + lanes <= end; k += lanes)
      _mm512_stream_pd(
          a + k, _mm512_add_pd(_mm512_loadu_pd(b + k), _mm512_mul_pd(vs, _mm512_loadu_pd(c + k))));
#elif defined(__AVX__)
    const __m256d vs = _mm256_set1_pd(s);
    for (; k + lanes <= end; k += lanes)
      _mm256_stream_pd(
          a + k, _mm256_add_pd(_mm256_loadu_pd(b + k), _mm256_mul_pd(vs, _mm256_loadu_pd(c + k))));
#elif defined(__SSE2__)
    const __m128d vs = _mm_set1_pd(s);
    for (; k + lanes <= end; k += lanes)
      _mm_stream_pd(a + k, _mm_add_pd(_mm_loadu_pd(b + k), _mm_mul_pd(vs, _mm_loadu_pd(c + k))));
#endif
    for (; k < end; ++k) a[k] = b[k] + s * c[k];
#if defined(__SSE2__)
    // Streamed stores are weakly ordered: make them visible before the parallel region ends.
    _mm_sfence();
#endif
  }
}

#if !defined(REFRACT_BENCH_HAVE_HWY)
bool have_highway() {
  return false;
}
const char* highway_target() {
  return "none";
}
void highway_heckbert_soa(const float*, const float*, std::size_t, float, float*, float*,
                          std::uint8_t*) {
  throw std::logic_error("refract-bench was built without Highway (libhwy-dev)");
}
#endif

}  // namespace refract_bench
