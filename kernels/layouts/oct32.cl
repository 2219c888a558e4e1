// refract: the oct32 layout: unit directions octahedral-encoded in one uint per ray (4 bytes per
// ray, ~0.001 degrees; the codec is octahedral.cl). Per-ray scalars are float. The names every
// layout file defines, and why it is compiled once per lane set, are listed in trace.cl. The codes
// load straight into lanes: the same text for every lane count.
#define vec_store_t uint
#define scalar_t float
#define convert_scalar_v(x) refract_convert_float_v(x)
#define RAY_ELEMENTS 1
#define REFRACT_LAYOUT_ALIGNED(plane_stride) 1
#define REFRACT_LAYOUT_PLANES 1

REFRACT_INLINE refract_vec3_v REFRACT_FN(load_rays)(__global const vec_store_t* p, ulong first,
                                            ulong plane_stride) {
  return REFRACT_FN(refract_oct32_decode)(refract_vload_v(0, p + first));
}

// Streams or stores aligned (by `store_kind`) from 8 lanes up (PUT_RAYS_V).
REFRACT_INLINE void REFRACT_FN(store_rays)(__global vec_store_t* p, ulong first, ulong plane_stride,
                                   refract_vec3_v v, int store_kind) {
  PUT_RAYS_V(uint, REFRACT_FN(refract_oct32_encode)(v), p + first);
}
