// refract: the head of one "lane set". The lane-generic files (vec3.cl, the formulas, the
// octahedral codec, trace_rays.cl, a layout file, outputs.cl) are written once in these names and
// compiled once per lane count: REFRACT_LANES 1 (one ray per value) and REFRACT_LANES 4, 8 or 16
// (that many rays per value: SIMD inside a work-item). The host puts this file, after
// `#define REFRACT_LANES n`, at the head of every lane set (src/engine/kernel_source.cpp): a batch
// program has the sets 1 (one ray, the tail) and REFRACT_RAYS_PER_ITEM; refract_device.h has all
// four. PoCL 3.1 leaves one-ray kernels scalar (its work-group vectoriser gives up on them), so
// the batch kernel feeds explicit vectors; 16 lanes fill an AVX-512 register, 8 an AVX2 one (see
// docs/benchmark.md).
#undef refract_real_v
#undef refract_mask_v
#undef refract_bits_v
#undef refract_as_bits_v
#undef REFRACT_FN
#undef refract_int_v
#undef refract_uint_v
#undef refract_convert_real_v
#undef refract_convert_int_v
#undef refract_as_uint_v
#undef refract_as_int_v
#undef refract_int_mask_v
#undef refract_mask_int_v
#undef refract_vector_v
#undef refract_vload_v
#undef refract_vstore_v
#undef refract_convert_store_v
#undef refract_convert_float_v
#undef refract_convert_uchar_v
#undef refract_as_real_v
#undef refract_convert_double_v
#undef refract_wide_mask_v
#undef refract_any_v
#undef refract_all_v
// One lane is the plain scalar: its types and conversions have no lane count in their names.
#if REFRACT_LANES == 1
#define refract_real_v refract_real
#define refract_mask_v refract_mask1
#define refract_bits_v refract_bits1
#define refract_as_bits_v(x) refract_as_bits1(x)
#define refract_int_v int
#define refract_uint_v uint
#define refract_convert_real_v(x) ((refract_real)(x))
#define refract_convert_int_v(x) ((int)(x))
#define refract_as_uint_v(x) as_uint(x)
#define refract_as_int_v(x) as_int(x)
#define refract_int_mask_v(x) (x)
#define refract_mask_int_v(x) (x)
#define refract_vector_v(type) type
#define refract_vload_v(i, p) ((p)[i])
#define refract_vstore_v(v, i, p) ((p)[i] = (v))
#define refract_convert_store_v(x) ((refract_store_t)(x))
#define refract_convert_float_v(x) ((float)(x))
#define refract_convert_uchar_v(x) ((uchar)(x))
#define refract_as_real_v(x) refract_as_real1(x)
#define refract_convert_double_v(x) ((double)(x))
#define refract_wide_mask_v(x) (x)
// Whether any (every) lane of a mask is set, as a scalar condition: a branch for the whole lane
// set. Scalar comparisons give 1, vector ones -1 (any() and all() test the sign bit).
#define refract_any_v(m) ((m) != 0)
#define refract_all_v(m) ((m) != 0)
#elif REFRACT_LANES == 4 || REFRACT_LANES == 8 || REFRACT_LANES == 16
// REFRACT_PASTE(refract_real, 8) is refract_real8, and so on: the lane count names the vector
// types.
#define refract_real_v REFRACT_PASTE(refract_real, REFRACT_LANES)
#define refract_mask_v REFRACT_PASTE(refract_mask, REFRACT_LANES)
#define refract_bits_v REFRACT_PASTE(refract_bits, REFRACT_LANES)
#define refract_as_bits_v(x) REFRACT_PASTE(refract_as_bits, REFRACT_LANES)(x)
#define refract_int_v REFRACT_PASTE(int, REFRACT_LANES)
#define refract_uint_v REFRACT_PASTE(uint, REFRACT_LANES)
#define refract_convert_real_v(x) REFRACT_PASTE(refract_convert_real, REFRACT_LANES)(x)
#define refract_convert_int_v(x) REFRACT_PASTE(convert_int, REFRACT_LANES)(x)
#define refract_as_uint_v(x) REFRACT_PASTE(as_uint, REFRACT_LANES)(x)
#define refract_as_int_v(x) REFRACT_PASTE(as_int, REFRACT_LANES)(x)
#define refract_int_mask_v(x) REFRACT_PASTE(refract_int_mask, REFRACT_LANES)(x)
#define refract_mask_int_v(x) REFRACT_PASTE(refract_mask_int, REFRACT_LANES)(x)
#define refract_vector_v(type) REFRACT_PASTE(type, REFRACT_LANES)
#define refract_vload_v(i, p) REFRACT_PASTE(vload, REFRACT_LANES)(i, p)
#define refract_vstore_v(v, i, p) REFRACT_PASTE(vstore, REFRACT_LANES)(v, i, p)
#define refract_convert_store_v(x) REFRACT_PASTE(refract_convert_store, REFRACT_LANES)(x)
#define refract_convert_float_v(x) REFRACT_PASTE(convert_float, REFRACT_LANES)(x)
#define refract_convert_uchar_v(x) REFRACT_PASTE(convert_uchar, REFRACT_LANES)(x)
#define refract_as_real_v(x) REFRACT_PASTE(refract_as_real, REFRACT_LANES)(x)
#define refract_convert_double_v(x) REFRACT_PASTE(convert_double, REFRACT_LANES)(x)
// any() and all() test the lanes' sign bits, as the reductions of the lanes' OR and AND do: Clang's
// reductions become one mask test (kortest on AVX-512), where PoCL 3.1's any() and all() took a
// shuffle, an AND and a branch per pair of lanes (~45 instructions for 16 lanes; measured in
// docs/benchmark.md, "What stability costs"). A program may define REFRACT_PORTABLE_REDUCTIONS
// to keep any() and all() (Oclgrind's interpreter has no llvm.vector.reduce.*; the engine defines
// it there).
#if defined(__has_builtin) && !defined(REFRACT_PORTABLE_REDUCTIONS)
#if __has_builtin(__builtin_reduce_and) && __has_builtin(__builtin_reduce_or)
#define REFRACT_HAS_REDUCE 1
#endif
#endif
#ifdef REFRACT_HAS_REDUCE
#define refract_any_v(m) (__builtin_reduce_or(m) < 0)
#define refract_all_v(m) (__builtin_reduce_and(m) < 0)
#else
#define refract_any_v(m) any(m)
#define refract_all_v(m) all(m)
#endif
// A comparison of double lanes (long lanes) as the lane set's mask.
#ifdef REFRACT_COMPUTE_DOUBLE
#define refract_wide_mask_v(x) (x)
#else
#define refract_wide_mask_v(x) REFRACT_PASTE(convert_int, REFRACT_LANES)(x)
#endif
#else
#error "REFRACT_LANES must be 1, 4, 8 or 16"
#endif
// Function names carry the lane count: refract_dot3_x1, refract_dot3_x4, refract_dot3_x8,
// refract_dot3_x16.
#define REFRACT_FN(name) REFRACT_PASTE(name, REFRACT_PASTE(_x, REFRACT_LANES))
#undef refract_vec3_v
#define refract_vec3_v REFRACT_FN(refract_vec3)
