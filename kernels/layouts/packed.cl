// refract: the packed layout, x0 y0 z0 x1 y1 z1 ...: an (n, 3) array of the storage type (float,
// or double for the double tier). Per-ray scalars are of the storage type too. The names every
// layout file defines, and why it is compiled once per lane set, are listed in trace.cl.
#define vec_store_t refract_store_t
#define scalar_t refract_store_t
#define convert_scalar_v(x) refract_convert_store_v(x)
#define RAY_ELEMENTS 3
#define REFRACT_LAYOUT_ALIGNED(plane_stride) 1
#define REFRACT_LAYOUT_PLANES 1

#if REFRACT_LANES == 1
REFRACT_INLINE refract_vec3_x1 load_rays_x1(__global const vec_store_t* p, ulong k, ulong plane_stride) {
  __global const vec_store_t* q = p + RAY_ELEMENTS * k;
  return refract_make_vec3_x1((refract_real)q[0], (refract_real)q[1], (refract_real)q[2]);
}

REFRACT_INLINE void store_rays_x1(__global vec_store_t* p, ulong k, ulong plane_stride, refract_vec3_x1 v,
                          int store_kind) {
  __global vec_store_t* q = p + RAY_ELEMENTS * k;
  q[0] = (refract_store_t)v.x;
  q[1] = (refract_store_t)v.y;
  q[2] = (refract_store_t)v.z;
}

#elif REFRACT_LANES == 4
// Three 4-wide loads, transposed in registers (vector_io.cl). 4 lanes never stream (16-byte
// stores: slower).
REFRACT_INLINE refract_vec3_x4 load_rays_x4(__global const vec_store_t* p, ulong first,
                                    ulong plane_stride) {
  __global const vec_store_t* q = p + 3 * first;
  rays4 r = interleaved_to_lanes4(refract_convert_real4(vload4(0, q)),
                                  refract_convert_real4(vload4(1, q)),
                                  refract_convert_real4(vload4(2, q)));
  return refract_make_vec3_x4(r.x, r.y, r.z);
}

REFRACT_INLINE void store_rays_x4(__global vec_store_t* p, ulong first, ulong plane_stride,
                          refract_vec3_x4 v, int store_kind) {
  __global vec_store_t* q = p + 3 * first;
  vstore4(refract_convert_store4(interleaved4_0(v.x, v.y, v.z)), 0, q);
  vstore4(refract_convert_store4(interleaved4_1(v.x, v.y, v.z)), 1, q);
  vstore4(refract_convert_store4(interleaved4_2(v.x, v.y, v.z)), 2, q);
}

#elif REFRACT_LANES == 8
REFRACT_INLINE refract_vec3_x8 load_rays_x8(__global const vec_store_t* p, ulong first,
                                    ulong plane_stride) {
  __global const vec_store_t* q = p + 3 * first;
  rays8 r = interleaved_to_lanes8(refract_convert_real8(vload8(0, q)),
                                  refract_convert_real8(vload8(1, q)),
                                  refract_convert_real8(vload8(2, q)));
  return refract_make_vec3_x8(r.x, r.y, r.z);
}

REFRACT_INLINE void store_rays_x8(__global vec_store_t* p, ulong first, ulong plane_stride,
                          refract_vec3_x8 v, int store_kind) {
  store_interleaved8(p + 3 * first, v.x, v.y, v.z, store_kind);
}

#elif REFRACT_LANES == 16
// Float storage: three 16-float loads and stores, transposed in registers (vector_io.cl). Double
// storage: two groups of eight rays, the second 24 values on.
REFRACT_INLINE refract_vec3_x16 load_rays_x16(__global const vec_store_t* p, ulong first,
                                      ulong plane_stride) {
  __global const vec_store_t* q = p + 3 * first;
#ifndef REFRACT_STORAGE_DOUBLE
  rays16f r = interleaved_to_lanes16f(vload16(0, q), vload16(1, q), vload16(2, q));
  return refract_make_vec3_x16(refract_convert_real16(r.x), refract_convert_real16(r.y),
                               refract_convert_real16(r.z));
#else
  rays8 g0 = interleaved_to_lanes8(refract_convert_real8(vload8(0, q)),
                                   refract_convert_real8(vload8(1, q)),
                                   refract_convert_real8(vload8(2, q)));
  rays8 g1 = interleaved_to_lanes8(refract_convert_real8(vload8(0, q + 24)),
                                   refract_convert_real8(vload8(1, q + 24)),
                                   refract_convert_real8(vload8(2, q + 24)));
  return refract_make_vec3_x16((refract_real16)(g0.x, g1.x), (refract_real16)(g0.y, g1.y),
                               (refract_real16)(g0.z, g1.z));
#endif
}

REFRACT_INLINE void store_rays_x16(__global vec_store_t* p, ulong first, ulong plane_stride,
                           refract_vec3_x16 v, int store_kind) {
  __global vec_store_t* q = p + 3 * first;
#ifndef REFRACT_STORAGE_DOUBLE
  store_interleaved16f(q, refract_convert_store16(v.x), refract_convert_store16(v.y),
                       refract_convert_store16(v.z), store_kind);
#else
  store_interleaved8(q, v.x.lo, v.y.lo, v.z.lo, store_kind);
  store_interleaved8(q + 24, v.x.hi, v.y.hi, v.z.hi, store_kind);
#endif
}
#endif
