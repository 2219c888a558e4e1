// refract-bench: the host loops the kernels are compared with, compiled with -O3 -march=native
// -fno-math-errno and OpenMP on all cores (bench/CMakeLists.txt), as a user who wants speed would
// build them. They compute what the batch kernel writes (T, R and a status byte) for rays that all
// enter medium 2: I towards the surface, unit N on I's side (I·N < 0), eta = eta1/eta2.
#pragma once

#include <cstddef>
#include <cstdint>

namespace refract_bench {

/// Heckbert's textbook formula, T = eta I + (eta c1 - c2) N with c2 = sqrt(1 - eta^2 (1 - c1^2)),
/// R = I + 2 c1 N, status 1 (T = 0) where c2^2 < 0, on SoA arrays: x, y, z planes of n floats
/// each, back to back. `omp parallel for simd`: the form GCC 12 vectorises for SoA.
void cpp_heckbert_soa(const float* incident, const float* normal, std::size_t n, float eta,
                      float* transmitted, float* reflected, std::uint8_t* status);

/// The same on AoS (packed xyz) arrays. `omp parallel for`: the form GCC 12 vectorises for AoS.
void cpp_heckbert_aos(const float* incident, const float* normal, std::size_t n, float eta,
                      float* transmitted, float* reflected, std::uint8_t* status);

/// glm::refract and glm::reflect over packed xyz arrays read as glm::vec3 (bench/glm_peer.cpp).
/// glm's convention: I towards the surface, N against I, eta = n1/n2; zero vector under TIR.
void glm_refract_loop(const float* incident, const float* normal, std::size_t n, float eta,
                      float* transmitted, float* reflected, std::uint8_t* status);

/// STREAM triad a[i] = b[i] + s c[i] on `threads` OpenMP threads (static schedule: the same
/// threads that touched the pages first).
void stream_triad(double* a, const double* b, const double* c, std::size_t n, double s,
                  int threads);

/// The same triad with non-temporal (streaming) stores of `a`: the widest of AVX-512, AVX or SSE2
/// that the compiler targets (-march=native), plain stores on anything else. A streamed store
/// writes the line without reading it first (no write-allocate), so this is the bandwidth bound of
/// a kernel that streams its outputs; the ordinary triad is that of one whose stores are cached.
void stream_triad_nt(double* a, const double* b, const double* c, std::size_t n, double s,
                     int threads);

/// Which instructions stream_triad_nt's stores use ("AVX-512 vmovntpd", ..., "plain stores").
const char* stream_triad_nt_isa();

/// Whether the Highway peer was compiled (libhwy found by CMake).
bool have_highway();

/// Heckbert's textbook formula exactly as cpp_heckbert_soa states it, on the same SoA planes,
/// hand-vectorised with Google Highway (bench/highway_peer.cpp): full vectors of the -march=native
/// target (static dispatch), non-temporal stores of T, R and status, OpenMP over blocks of 64
/// rays on all cores, a scalar remainder. Same conventions: I towards the surface, unit N on I's
/// side (I·N < 0), eta = eta1/eta2; status 1 and T = 0 under total internal reflection,
/// R = I + 2 c1 N. Throws std::logic_error if have_highway() is false.
void highway_heckbert_soa(const float* incident, const float* normal, std::size_t n, float eta,
                          float* transmitted, float* reflected, std::uint8_t* status);

/// The Highway target the peer was compiled for (e.g. "AVX3"), "none" without Highway.
const char* highway_target();

}  // namespace refract_bench
