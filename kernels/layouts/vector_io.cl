// refract: what the layout files and the output stores share (batch program only, once, before the
// lane sets): two-source shuffles, streaming stores, and the in-register transposes of rays whose
// x, y, z lie interleaved in memory (packed and half: x0 y0 z0 x1 y1 z1 ...).

// How a work-item's outputs are written (the kernel's store_kind, the same for every work-item of
// a launch):
//   REFRACT_STORE_UNALIGNED  vstore<n>: any address. PoCL's vstore16 of float compiles to three
//                            stores (16 + 16 + 32 bytes), not one 64-byte store.
//   REFRACT_STORE_ALIGNED    a plain store of the vector type: every output starts on a 64-byte
//                            boundary (the kernel checks), so each wide store is one instruction.
//   REFRACT_STORE_STREAMING  the same, non-temporal: the output line goes to memory without first
//                            being read into the cache (no write-allocate), a third less traffic
//                            for a batch larger than the cache.
#define REFRACT_STORE_UNALIGNED 0
#define REFRACT_STORE_ALIGNED 1
#define REFRACT_STORE_STREAMING 2

#if defined(__clang__)
// Lanes of the concatenation a|b, as many as listed (constant lanes). Clang's builtin compiles
// each to one two-source permute; OpenCL's shuffle2 is the portable spelling.
#define SHUFFLE4(a, b, ...) __builtin_shufflevector(a, b, __VA_ARGS__)
#define SHUFFLE8(a, b, ...) __builtin_shufflevector(a, b, __VA_ARGS__)
#define SHUFFLE16(a, b, ...) __builtin_shufflevector(a, b, __VA_ARGS__)
// PUT(n, type, v, i, p): vstore<n>(v, i, p) by `store_kind` (in scope).
#define PUT(n, type, v, i, p)                                                        \
  do {                                                                               \
    if (store_kind == REFRACT_STORE_STREAMING)                                       \
      __builtin_nontemporal_store((v), (__global REFRACT_PASTE(type, n)*)(p) + (i)); \
    else if (store_kind == REFRACT_STORE_ALIGNED)                                    \
      ((__global REFRACT_PASTE(type, n)*)(p))[i] = (v);                              \
    else                                                                             \
      REFRACT_PASTE(vstore, n)((v), (i), (p));                                       \
  } while (0)
// PUT_V(type, v, p): the same for the lanes of the set being compiled, at p[0 .. REFRACT_LANES),
// for per-ray scalars; PUT_RAYS_V for the directions of planar and oct32. One ray is a plain store
// whatever `store_kind` says (a branch between two scalar stores would be merged into one that
// loses the type-based alias information). 4 lanes are always unaligned stores (the kernel passes
// REFRACT_STORE_UNALIGNED there: 16-byte streaming stores are slower), and the directions'
// stores have no branch at all (the code the benchmark's figures are for).
#define PUT_V(type, v, p) PUT_V_WHERE(REFRACT_LANES > 1, type, v, p)
#define PUT_RAYS_V(type, v, p) PUT_V_WHERE(REFRACT_LANES >= 8, type, v, p)
#define PUT_V_WHERE(wide, type, v, p)                                          \
  do {                                                                         \
    if ((wide) && store_kind == REFRACT_STORE_STREAMING)                       \
      __builtin_nontemporal_store((v), (__global refract_vector_v(type)*)(p)); \
    else if ((wide) && store_kind == REFRACT_STORE_ALIGNED)                    \
      *(__global refract_vector_v(type)*)(p) = (v);                            \
    else                                                                       \
      refract_vstore_v((v), 0, (p));                                           \
  } while (0)
#else
#define SHUFFLE4(a, b, ...) shuffle2(a, b, (refract_bits4)(__VA_ARGS__))
#define SHUFFLE8(a, b, ...) shuffle2(a, b, (refract_bits8)(__VA_ARGS__))
#define SHUFFLE16(a, b, ...) shuffle2(a, b, (uint16)(__VA_ARGS__))
#define PUT(n, type, v, i, p)                             \
  do {                                                    \
    if (store_kind != REFRACT_STORE_UNALIGNED)            \
      ((__global REFRACT_PASTE(type, n)*)(p))[i] = (v);   \
    else                                                  \
      REFRACT_PASTE(vstore, n)((v), (i), (p));            \
  } while (0)
#define PUT_V(type, v, p) PUT_V_WHERE(REFRACT_LANES > 1, type, v, p)
#define PUT_RAYS_V(type, v, p) PUT_V_WHERE(REFRACT_LANES >= 8, type, v, p)
#define PUT_V_WHERE(wide, type, v, p)                                          \
  do {                                                                         \
    if ((wide) && store_kind != REFRACT_STORE_UNALIGNED)                       \
      *(__global refract_vector_v(type)*)(p) = (v);                            \
    else                                                                       \
      refract_vstore_v((v), 0, (p));                                           \
  } while (0)
#endif

// The x, y and z of 4 or 8 rays.
typedef struct {
  refract_real4 x, y, z;
} rays4;
typedef struct {
  refract_real8 x, y, z;
} rays8;

// Four interleaved rays (x0 y0 z0 x1)(y1 z1 x2 y2)(z2 x3 y3 z3) -> x, y, z of the four.
REFRACT_INLINE rays4 interleaved_to_lanes4(refract_real4 a, refract_real4 b, refract_real4 c) {
  rays4 r;
  r.x = (refract_real4)(a.s0, a.s3, b.s2, c.s1);
  r.y = (refract_real4)(a.s1, b.s0, b.s3, c.s2);
  r.z = (refract_real4)(a.s2, b.s1, c.s0, c.s3);
  return r;
}

// And back: values 0-3, 4-7 and 8-11 of the interleaved form, one function each so that a store
// of each is written as one expression (the stores the benchmark's figures are for).
REFRACT_INLINE refract_real4 interleaved4_0(refract_real4 x, refract_real4 y, refract_real4 z) {
  return (refract_real4)(x.s0, y.s0, z.s0, x.s1);
}
REFRACT_INLINE refract_real4 interleaved4_1(refract_real4 x, refract_real4 y, refract_real4 z) {
  return (refract_real4)(y.s1, z.s1, x.s2, y.s2);
}
REFRACT_INLINE refract_real4 interleaved4_2(refract_real4 x, refract_real4 y, refract_real4 z) {
  return (refract_real4)(z.s2, x.s3, y.s3, z.s3);
}

// Eight interleaved rays (24 values): two-source shuffles with constant lanes, each one vpermt2ps
// on AVX-512 (component swizzles joined in a vector literal compiled to several times more
// permutes). 16 lanes take two groups. No private arrays here or in the layouts: PoCL turns an
// array it cannot keep in registers into one copy per work-item of the work-group (on the stack).
REFRACT_INLINE rays8 interleaved_to_lanes8(refract_real8 a, refract_real8 b, refract_real8 c) {
  rays8 r;
  r.x = SHUFFLE8(SHUFFLE8(a, b, 0, 3, 6, 9, 12, 15, 0, 0), c, 0, 1, 2, 3, 4, 5, 10, 13);
  r.y = SHUFFLE8(SHUFFLE8(a, b, 1, 4, 7, 10, 13, 0, 0, 0), c, 0, 1, 2, 3, 4, 8, 11, 14);
  r.z = SHUFFLE8(SHUFFLE8(a, b, 2, 5, 8, 11, 14, 0, 0, 0), c, 0, 1, 2, 3, 4, 9, 12, 15);
  return r;
}

// And back: values 0-7, 8-15 and 16-23 of the interleaved form.
REFRACT_INLINE refract_real8 interleaved8_0(refract_real8 x, refract_real8 y, refract_real8 z) {
  return SHUFFLE8(SHUFFLE8(x, y, 0, 8, 0, 1, 9, 0, 2, 10), z, 0, 1, 8, 3, 4, 9, 6, 7);
}
REFRACT_INLINE refract_real8 interleaved8_1(refract_real8 x, refract_real8 y, refract_real8 z) {
  return SHUFFLE8(SHUFFLE8(x, y, 0, 3, 11, 0, 4, 12, 0, 5), z, 10, 1, 2, 11, 4, 5, 12, 7);
}
REFRACT_INLINE refract_real8 interleaved8_2(refract_real8 x, refract_real8 y, refract_real8 z) {
  return SHUFFLE8(SHUFFLE8(x, y, 13, 0, 6, 14, 0, 7, 15, 0), z, 0, 13, 2, 3, 14, 5, 6, 15);
}

// Eight rays interleaved in the storage type at q (packed), stored by `store_kind`. The
// 16-lane store calls it once per group of eight: written inline, the two groups compile to other
// code than the benchmark's figures are for.
REFRACT_INLINE void store_interleaved8(__global refract_store_t* q, refract_real8 x, refract_real8 y,
                               refract_real8 z, int store_kind) {
  PUT(8, refract_store_t, refract_convert_store8(interleaved8_0(x, y, z)), 0, q);
  PUT(8, refract_store_t, refract_convert_store8(interleaved8_1(x, y, z)), 1, q);
  PUT(8, refract_store_t, refract_convert_store8(interleaved8_2(x, y, z)), 2, q);
}

// Sixteen interleaved float rays (48 values, three 16-float vectors a, b, c) and back: six
// two-source shuffles each way (vpermt2ps on AVX-512), whole 64-byte loads and stores, against
// twelve 8-wide shuffles, six 32-byte halves and their joins for two groups of eight. Float
// storage only (16 doubles are two registers per value).
typedef struct {
  float16 x, y, z;
} rays16f;

REFRACT_INLINE rays16f interleaved_to_lanes16f(float16 a, float16 b, float16 c) {
  rays16f r;
  r.x = SHUFFLE16(SHUFFLE16(a, b, 0, 3, 6, 9, 12, 15, 18, 21, 24, 27, 30, 0, 0, 0, 0, 0), c, 0, 1,
                  2, 3, 4, 5, 6, 7, 8, 9, 10, 17, 20, 23, 26, 29);
  r.y = SHUFFLE16(SHUFFLE16(a, b, 1, 4, 7, 10, 13, 16, 19, 22, 25, 28, 31, 0, 0, 0, 0, 0), c, 0,
                  1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 18, 21, 24, 27, 30);
  r.z = SHUFFLE16(SHUFFLE16(a, b, 2, 5, 8, 11, 14, 17, 20, 23, 26, 29, 0, 0, 0, 0, 0, 0), c, 0,
                  1, 2, 3, 4, 5, 6, 7, 8, 9, 16, 19, 22, 25, 28, 31);
  return r;
}

// Values 0-15, 16-31 and 32-47 of the interleaved form of x, y, z, stored at q by `store_kind`.
REFRACT_INLINE void store_interleaved16f(__global float* q, float16 x, float16 y, float16 z,
                                 int store_kind) {
  PUT(16, float,
      SHUFFLE16(SHUFFLE16(x, y, 0, 16, 0, 1, 17, 0, 2, 18, 0, 3, 19, 0, 4, 20, 0, 5), z, 0, 1, 16,
                3, 4, 17, 6, 7, 18, 9, 10, 19, 12, 13, 20, 15),
      0, q);
  PUT(16, float,
      SHUFFLE16(SHUFFLE16(x, y, 21, 0, 6, 22, 0, 7, 23, 0, 8, 24, 0, 9, 25, 0, 10, 26), z, 0, 21,
                2, 3, 22, 5, 6, 23, 8, 9, 24, 11, 12, 25, 14, 15),
      1, q);
  PUT(16, float,
      SHUFFLE16(SHUFFLE16(x, y, 0, 11, 27, 0, 12, 28, 0, 13, 29, 0, 14, 30, 0, 15, 31, 0), z, 26,
                1, 2, 27, 4, 5, 28, 7, 8, 29, 10, 11, 30, 13, 14, 31),
      2, q);
}
