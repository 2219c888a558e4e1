// refract: the half layout: packed x0 y0 z0 x1 ... in IEEE half precision (6 bytes per ray). The
// halves are storage only, read with vload_half and written with vstore_half_rte (core OpenCL, no
// cl_khr_fp16 needed); the arithmetic is float's. Per-ray scalars are float. The names every
// layout file defines, and why it is compiled once per lane set, are listed in trace.cl. The
// transposes are the packed layout's (vector_io.cl); half stores convert as they store, so they
// have no streaming form.
#define vec_store_t half
#define scalar_t float
#define convert_scalar_v(x) refract_convert_float_v(x)
#define RAY_ELEMENTS 3
#define REFRACT_LAYOUT_ALIGNED(plane_stride) 1
#define REFRACT_LAYOUT_PLANES 1

#if REFRACT_LANES == 1
REFRACT_INLINE refract_vec3_x1 load_rays_x1(__global const vec_store_t* p, ulong k, ulong plane_stride) {
  float3 v = vload_half3(k, p);
  return refract_make_vec3_x1((refract_real)v.x, (refract_real)v.y, (refract_real)v.z);
}

REFRACT_INLINE void store_rays_x1(__global vec_store_t* p, ulong k, ulong plane_stride, refract_vec3_x1 v,
                          int store_kind) {
  vstore_half3_rte((float3)((float)v.x, (float)v.y, (float)v.z), k, p);
}

#elif REFRACT_LANES == 4
// Three 4-wide loads, transposed in registers (vector_io.cl). 4 lanes never stream (16-byte
// stores: slower).
REFRACT_INLINE refract_vec3_x4 load_rays_x4(__global const vec_store_t* p, ulong first,
                                    ulong plane_stride) {
  __global const vec_store_t* q = p + 3 * first;
  rays4 r = interleaved_to_lanes4(refract_convert_real4(vload_half4(0, q)),
                                  refract_convert_real4(vload_half4(1, q)),
                                  refract_convert_real4(vload_half4(2, q)));
  return refract_make_vec3_x4(r.x, r.y, r.z);
}

REFRACT_INLINE void store_rays_x4(__global vec_store_t* p, ulong first, ulong plane_stride,
                          refract_vec3_x4 v, int store_kind) {
  __global vec_store_t* q = p + 3 * first;
  vstore_half4_rte(convert_float4(interleaved4_0(v.x, v.y, v.z)), 0, q);
  vstore_half4_rte(convert_float4(interleaved4_1(v.x, v.y, v.z)), 1, q);
  vstore_half4_rte(convert_float4(interleaved4_2(v.x, v.y, v.z)), 2, q);
}

#elif REFRACT_LANES == 8
REFRACT_INLINE refract_vec3_x8 load_rays_x8(__global const vec_store_t* p, ulong first,
                                    ulong plane_stride) {
  __global const vec_store_t* q = p + 3 * first;
  rays8 r = interleaved_to_lanes8(refract_convert_real8(vload_half8(0, q)),
                                  refract_convert_real8(vload_half8(1, q)),
                                  refract_convert_real8(vload_half8(2, q)));
  return refract_make_vec3_x8(r.x, r.y, r.z);
}

REFRACT_INLINE void store_rays_x8(__global vec_store_t* p, ulong first, ulong plane_stride,
                          refract_vec3_x8 v, int store_kind) {
  __global vec_store_t* q = p + 3 * first;
  vstore_half8_rte(convert_float8(interleaved8_0(v.x, v.y, v.z)), 0, q);
  vstore_half8_rte(convert_float8(interleaved8_1(v.x, v.y, v.z)), 1, q);
  vstore_half8_rte(convert_float8(interleaved8_2(v.x, v.y, v.z)), 2, q);
}

#elif REFRACT_LANES == 16
// Two groups of eight rays, the second 24 values on.
REFRACT_INLINE refract_vec3_x16 load_rays_x16(__global const vec_store_t* p, ulong first,
                                      ulong plane_stride) {
  __global const vec_store_t* q = p + 3 * first;
  rays8 g0 = interleaved_to_lanes8(refract_convert_real8(vload_half8(0, q)),
                                   refract_convert_real8(vload_half8(1, q)),
                                   refract_convert_real8(vload_half8(2, q)));
  rays8 g1 = interleaved_to_lanes8(refract_convert_real8(vload_half8(0, q + 24)),
                                   refract_convert_real8(vload_half8(1, q + 24)),
                                   refract_convert_real8(vload_half8(2, q + 24)));
  return refract_make_vec3_x16((refract_real16)(g0.x, g1.x), (refract_real16)(g0.y, g1.y),
                               (refract_real16)(g0.z, g1.z));
}

REFRACT_INLINE void store_rays_x16(__global vec_store_t* p, ulong first, ulong plane_stride,
                           refract_vec3_x16 v, int store_kind) {
  __global vec_store_t* q = p + 3 * first;
  vstore_half8_rte(convert_float8(interleaved8_0(v.x.lo, v.y.lo, v.z.lo)), 0, q);
  vstore_half8_rte(convert_float8(interleaved8_1(v.x.lo, v.y.lo, v.z.lo)), 1, q);
  vstore_half8_rte(convert_float8(interleaved8_2(v.x.lo, v.y.lo, v.z.lo)), 2, q);
  vstore_half8_rte(convert_float8(interleaved8_0(v.x.hi, v.y.hi, v.z.hi)), 0, q + 24);
  vstore_half8_rte(convert_float8(interleaved8_1(v.x.hi, v.y.hi, v.z.hi)), 1, q + 24);
  vstore_half8_rte(convert_float8(interleaved8_2(v.x.hi, v.y.hi, v.z.hi)), 2, q + 24);
}
#endif
