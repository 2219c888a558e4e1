// refract: the planar layout (structure of arrays): x0 x1 ... | y0 y1 ... | z0 z1 ..., three planes
// of the storage type plane_stride elements apart. Per-ray scalars are of the storage type. The
// names every layout file defines, and why it is compiled once per lane set, are listed in
// trace.cl. Each plane loads straight into lanes.
#define vec_store_t refract_store_t
#define scalar_t refract_store_t
#define convert_scalar_v(x) refract_convert_store_v(x)
#define RAY_ELEMENTS 1
// The planes start 64-byte aligned only if they are a multiple of 64 bytes apart.
#define REFRACT_LAYOUT_ALIGNED(plane_stride) ((((plane_stride) * sizeof(vec_store_t)) & 63ul) == 0)
// Three planes, plane_stride elements apart (the prefetch in trace.cl reaches each).
#define REFRACT_LAYOUT_PLANES 3

#if REFRACT_LANES == 1
// One ray indexes each plane (p[plane_stride + k], not (p + plane_stride)[k]): the tail loop's
// code is the one the benchmark's figures are for.
REFRACT_INLINE refract_vec3_x1 load_rays_x1(__global const vec_store_t* p, ulong k, ulong plane_stride) {
  return refract_make_vec3_x1((refract_real)p[k], (refract_real)p[plane_stride + k],
                              (refract_real)p[2 * plane_stride + k]);
}

REFRACT_INLINE void store_rays_x1(__global vec_store_t* p, ulong k, ulong plane_stride, refract_vec3_x1 v,
                          int store_kind) {
  p[k] = (refract_store_t)v.x;
  p[plane_stride + k] = (refract_store_t)v.y;
  p[2 * plane_stride + k] = (refract_store_t)v.z;
}

#else
REFRACT_INLINE refract_vec3_v REFRACT_FN(load_rays)(__global const vec_store_t* p, ulong first,
                                            ulong plane_stride) {
  return REFRACT_FN(refract_make_vec3)(
      refract_convert_real_v(refract_vload_v(0, p + first)),
      refract_convert_real_v(refract_vload_v(0, p + plane_stride + first)),
      refract_convert_real_v(refract_vload_v(0, p + 2 * plane_stride + first)));
}

// Streams or stores aligned (by `store_kind`) from 8 lanes up (PUT_RAYS_V).
REFRACT_INLINE void REFRACT_FN(store_rays)(__global vec_store_t* p, ulong first, ulong plane_stride,
                                   refract_vec3_v v, int store_kind) {
  PUT_RAYS_V(refract_store_t, refract_convert_store_v(v.x), p + first);
  PUT_RAYS_V(refract_store_t, refract_convert_store_v(v.y), p + plane_stride + first);
  PUT_RAYS_V(refract_store_t, refract_convert_store_v(v.z), p + 2 * plane_stride + first);
}
#endif
