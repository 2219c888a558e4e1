// refract: one "lane set" of the device functions. The formula files are included once per lane
// count: REFRACT_LANES 1 (one ray per value) and REFRACT_LANES 4, 8 or 16 (that many rays per
// value: SIMD inside a work-item). PoCL 3.1 leaves the one-ray kernels scalar (its work-group
// vectoriser gives up on them), so the batch kernel feeds explicit vectors; 16 lanes fill an
// AVX-512 register, 8 an AVX2 one (see docs/benchmark.md).
#undef real_v
#undef mask_v
#undef bits_v
#undef as_bits_v
#undef FN
#undef int_v
#undef uint_v
#undef convert_real_v
#undef convert_int_v
#undef as_uint_v
#undef as_int_v
#undef int_mask_v
#undef mask_int_v
#if REFRACT_LANES == 1
#define real_v real
#define mask_v mask1
#define bits_v bits1
#define as_bits_v(x) as_bits1(x)
#define int_v int
#define uint_v uint
#define convert_real_v(x) ((real)(x))
#define convert_int_v(x) ((int)(x))
#define as_uint_v(x) as_uint(x)
#define as_int_v(x) as_int(x)
#define int_mask_v(x) (x)
#define mask_int_v(x) (x)
#elif REFRACT_LANES == 4 || REFRACT_LANES == 8 || REFRACT_LANES == 16
// REFRACT_PASTE(real, 8) is real8, and so on: the lane count names the vector types.
#define real_v REFRACT_PASTE(real, REFRACT_LANES)
#define mask_v REFRACT_PASTE(mask, REFRACT_LANES)
#define bits_v REFRACT_PASTE(bits, REFRACT_LANES)
#define as_bits_v(x) REFRACT_PASTE(as_bits, REFRACT_LANES)(x)
#define int_v REFRACT_PASTE(int, REFRACT_LANES)
#define uint_v REFRACT_PASTE(uint, REFRACT_LANES)
#define convert_real_v(x) REFRACT_PASTE(convert_real, REFRACT_LANES)(x)
#define convert_int_v(x) REFRACT_PASTE(convert_int, REFRACT_LANES)(x)
#define as_uint_v(x) REFRACT_PASTE(as_uint, REFRACT_LANES)(x)
#define as_int_v(x) REFRACT_PASTE(as_int, REFRACT_LANES)(x)
#define int_mask_v(x) REFRACT_PASTE(int_mask, REFRACT_LANES)(x)
#define mask_int_v(x) REFRACT_PASTE(mask_int, REFRACT_LANES)(x)
#else
#error "REFRACT_LANES must be 1, 4, 8 or 16"
#endif
// Function names carry the lane count: dot3_x1, dot3_x4, dot3_x8, dot3_x16.
#define FN(name) REFRACT_PASTE(name, REFRACT_PASTE(_x, REFRACT_LANES))
#undef vec3_v
#define vec3_v FN(vec3)
