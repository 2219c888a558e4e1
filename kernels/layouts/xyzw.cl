// refract: the xyzw layout, x0 y0 z0 w0 x1 ...: an (n, 4) array of the storage type, 16 or 32
// bytes per ray; w is ignored on input and written as 0. Per-ray scalars are of the storage type.
// The names every layout file defines, and why it is compiled once per lane set, are listed in
// trace.cl. On PoCL (AVX-512) the 16-lane transpose (a vector literal) is slower than the 8-lane
// shuffles, so the library's automatic width for xyzw is 8 (docs/benchmark.md, "Rays per
// work-item").
#define vec_store_t refract_store_t
#define scalar_t refract_store_t
#define convert_scalar_v(x) refract_convert_store_v(x)
#define RAY_ELEMENTS 4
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
  q[3] = (refract_store_t)0;
}

#elif REFRACT_LANES == 4
// One ray per 4-wide load. 4 lanes never stream (16-byte stores: slower).
REFRACT_INLINE refract_vec3_x4 load_rays_x4(__global const vec_store_t* p, ulong first,
                                    ulong plane_stride) {
  __global const vec_store_t* q = p + 4 * first;
  refract_real4 a = refract_convert_real4(vload4(0, q)), b = refract_convert_real4(vload4(1, q));
  refract_real4 c = refract_convert_real4(vload4(2, q)), d = refract_convert_real4(vload4(3, q));
  return refract_make_vec3_x4((refract_real4)(a.s0, b.s0, c.s0, d.s0),
                              (refract_real4)(a.s1, b.s1, c.s1, d.s1),
                              (refract_real4)(a.s2, b.s2, c.s2, d.s2));
}

REFRACT_INLINE void store_rays_x4(__global vec_store_t* p, ulong first, ulong plane_stride,
                          refract_vec3_x4 v, int store_kind) {
  __global vec_store_t* q = p + 4 * first;
  vstore4(refract_convert_store4((refract_real4)(v.x.s0, v.y.s0, v.z.s0, 0)), 0, q);
  vstore4(refract_convert_store4((refract_real4)(v.x.s1, v.y.s1, v.z.s1, 0)), 1, q);
  vstore4(refract_convert_store4((refract_real4)(v.x.s2, v.y.s2, v.z.s2, 0)), 2, q);
  vstore4(refract_convert_store4((refract_real4)(v.x.s3, v.y.s3, v.z.s3, 0)), 3, q);
}

#elif REFRACT_LANES == 8
// Two rays per 8-wide load, picked apart by two-source shuffles (one permute each).
REFRACT_INLINE refract_vec3_x8 load_rays_x8(__global const vec_store_t* p, ulong first,
                                    ulong plane_stride) {
  __global const vec_store_t* q = p + 4 * first;
  refract_real8 a = refract_convert_real8(vload8(0, q)), b = refract_convert_real8(vload8(1, q));
  refract_real8 c = refract_convert_real8(vload8(2, q)), d = refract_convert_real8(vload8(3, q));
  // Component m of rays 0-1 (a), 2-3 (b), 4-5 (c), 6-7 (d).
#define XYZW_PICK(m)                                                                               \
  SHUFFLE8(SHUFFLE4(a, b, m, m + 4, m + 8, m + 12), SHUFFLE4(c, d, m, m + 4, m + 8, m + 12), 0, 1, \
           2, 3, 4, 5, 6, 7)
  return refract_make_vec3_x8(XYZW_PICK(0), XYZW_PICK(1), XYZW_PICK(2));
#undef XYZW_PICK
}

REFRACT_INLINE void store_rays_x8(__global vec_store_t* p, ulong first, ulong plane_stride,
                          refract_vec3_x8 v, int store_kind) {
  __global vec_store_t* q = p + 4 * first;
  // xy = x0 y0 x1 y1 ..., z0 = z0 0 z1 0 ...: then two rays (8 values) at a time.
  refract_real8 zero = (refract_real8)(0);
  refract_real8 xy_lo = SHUFFLE8(v.x, v.y, 0, 8, 1, 9, 2, 10, 3, 11);
  refract_real8 xy_hi = SHUFFLE8(v.x, v.y, 4, 12, 5, 13, 6, 14, 7, 15);
  refract_real8 z0_lo = SHUFFLE8(v.z, zero, 0, 8, 1, 8, 2, 8, 3, 8);
  refract_real8 z0_hi = SHUFFLE8(v.z, zero, 4, 8, 5, 8, 6, 8, 7, 8);
  PUT(8, refract_store_t, refract_convert_store8(SHUFFLE8(xy_lo, z0_lo, 0, 1, 8, 9, 2, 3, 10, 11)),
      0, q);
  PUT(8, refract_store_t,
      refract_convert_store8(SHUFFLE8(xy_lo, z0_lo, 4, 5, 12, 13, 6, 7, 14, 15)), 1, q);
  PUT(8, refract_store_t, refract_convert_store8(SHUFFLE8(xy_hi, z0_hi, 0, 1, 8, 9, 2, 3, 10, 11)),
      2, q);
  PUT(8, refract_store_t,
      refract_convert_store8(SHUFFLE8(xy_hi, z0_hi, 4, 5, 12, 13, 6, 7, 14, 15)), 3, q);
}

#elif REFRACT_LANES == 16
// Four rays per 16-wide load; component swizzles joined in vector literals (measured slower than
// the 8-lane shuffles above, see the top of the file).
REFRACT_INLINE refract_vec3_x16 load_rays_x16(__global const vec_store_t* p, ulong first,
                                      ulong plane_stride) {
  __global const vec_store_t* q = p + 4 * first;
  refract_real16 a = refract_convert_real16(vload16(0, q)),
                 b = refract_convert_real16(vload16(1, q));
  refract_real16 c = refract_convert_real16(vload16(2, q)),
                 d = refract_convert_real16(vload16(3, q));
  return refract_make_vec3_x16((refract_real16)(a.s048c, b.s048c, c.s048c, d.s048c),
                               (refract_real16)(a.s159d, b.s159d, c.s159d, d.s159d),
                               (refract_real16)(a.s26ae, b.s26ae, c.s26ae, d.s26ae));
}

REFRACT_INLINE void store_rays_x16(__global vec_store_t* p, ulong first, ulong plane_stride,
                           refract_vec3_x16 v, int store_kind) {
  __global vec_store_t* q = p + 4 * first;
  PUT(16, refract_store_t,
      refract_convert_store16((refract_real16)(v.x.s0, v.y.s0, v.z.s0, 0, v.x.s1, v.y.s1, v.z.s1, 0,
                                               v.x.s2, v.y.s2, v.z.s2, 0, v.x.s3, v.y.s3, v.z.s3,
                                               0)),
      0, q);
  PUT(16, refract_store_t,
      refract_convert_store16((refract_real16)(v.x.s4, v.y.s4, v.z.s4, 0, v.x.s5, v.y.s5, v.z.s5, 0,
                                               v.x.s6, v.y.s6, v.z.s6, 0, v.x.s7, v.y.s7, v.z.s7,
                                               0)),
      1, q);
  PUT(16, refract_store_t,
      refract_convert_store16((refract_real16)(v.x.s8, v.y.s8, v.z.s8, 0, v.x.s9, v.y.s9, v.z.s9, 0,
                                               v.x.sa, v.y.sa, v.z.sa, 0, v.x.sb, v.y.sb, v.z.sb,
                                               0)),
      2, q);
  PUT(16, refract_store_t,
      refract_convert_store16((refract_real16)(v.x.sc, v.y.sc, v.z.sc, 0, v.x.sd, v.y.sd, v.z.sd, 0,
                                               v.x.se, v.y.se, v.z.se, 0, v.x.sf, v.y.sf, v.z.sf,
                                               0)),
      3, q);
}
#endif
