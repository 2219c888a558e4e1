// refract: 3-vectors of lanes (structure of arrays inside a work-item). Written once for every
// lane set; see lanes.h.
typedef struct {
  refract_real_v x, y, z;
} refract_vec3_v;

REFRACT_INLINE refract_vec3_v REFRACT_FN(refract_make_vec3)(refract_real_v x, refract_real_v y,
                                                    refract_real_v z) {
  refract_vec3_v v;
  v.x = x;
  v.y = y;
  v.z = z;
  return v;
}
REFRACT_INLINE refract_real_v REFRACT_FN(refract_dot3)(refract_vec3_v a, refract_vec3_v b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
// a·b with the products fused into the sum: two roundings fewer, and two operations (|I|^2 and
// |N|^2 of the geometry of incidence, the stable Heckbert form's |eta (I_hat + c1 N_hat)|^2).
REFRACT_INLINE refract_real_v REFRACT_FN(refract_dot3_fused)(refract_vec3_v a, refract_vec3_v b) {
  return fma(a.z, b.z, fma(a.y, b.y, a.x * b.x));
}
REFRACT_INLINE refract_vec3_v REFRACT_FN(refract_scale3)(refract_vec3_v a, refract_real_v s) {
  return REFRACT_FN(refract_make_vec3)(a.x * s, a.y * s, a.z * s);
}
REFRACT_INLINE refract_vec3_v REFRACT_FN(refract_neg3)(refract_vec3_v a) {
  return REFRACT_FN(refract_make_vec3)(-a.x, -a.y, -a.z);
}
// a * s + b, one fused multiply-add per component.
REFRACT_INLINE refract_vec3_v REFRACT_FN(refract_fma3)(refract_vec3_v a, refract_real_v s,
                                               refract_vec3_v b) {
  return REFRACT_FN(refract_make_vec3)(fma(a.x, s, b.x), fma(a.y, s, b.y), fma(a.z, s, b.z));
}
REFRACT_INLINE refract_vec3_v REFRACT_FN(refract_div3)(refract_vec3_v a, refract_real_v s) {
  return REFRACT_FN(refract_make_vec3)(REFRACT_DIV(a.x, s), REFRACT_DIV(a.y, s),
                                       REFRACT_DIV(a.z, s));
}
// Component-wise choice: where `take_b` is set, b, else a.
REFRACT_INLINE refract_vec3_v REFRACT_FN(refract_select3)(refract_vec3_v a, refract_vec3_v b,
                                                  refract_mask_v take_b) {
  return REFRACT_FN(refract_make_vec3)(take_b ? b.x : a.x, take_b ? b.y : a.y, take_b ? b.z : a.z);
}
// a, or the zero vector (+0 components) where `take_zero` is set: T of the formulas under total
// internal reflection.
// The batch program (REFRACT_BATCH_PROGRAM, set by the host) chooses T under TIR itself, by its
// policy (zero, or R), so there the formulas' zero would be a select nobody reads: in 16-lane
// builds it was not folded away, and in builds without TIR handling it kept the TIR test alive.
REFRACT_INLINE refract_vec3_v REFRACT_FN(refract_zero_where3)(refract_vec3_v a, refract_mask_v take_zero) {
#ifdef REFRACT_BATCH_PROGRAM
  return a;
#else
  const refract_real_v zero = (refract_real_v)(0);
  return REFRACT_FN(refract_make_vec3)(take_zero ? zero : a.x, take_zero ? zero : a.y,
                                       take_zero ? zero : a.z);
#endif
}
REFRACT_INLINE refract_mask_v REFRACT_FN(refract_nonfinite1)(refract_real_v v) {
  // Integer test on the bit pattern: it survives -cl-finite-math-only, which lets the compiler
  // assume isnan() and isinf() are false.
  return (refract_as_bits_v(v) & (refract_bits_v)REFRACT_REAL_EXPONENT_MASK) ==
         (refract_bits_v)REFRACT_REAL_EXPONENT_MASK;
}
REFRACT_INLINE refract_mask_v REFRACT_FN(refract_nonfinite3)(refract_vec3_v a) {
  return REFRACT_FN(refract_nonfinite1)(a.x) | REFRACT_FN(refract_nonfinite1)(a.y) |
         REFRACT_FN(refract_nonfinite1)(a.z);
}
REFRACT_INLINE refract_mask_v REFRACT_FN(refract_is_zero3)(refract_vec3_v a) {
  return (a.x == REFRACT_R(0)) & (a.y == REFRACT_R(0)) & (a.z == REFRACT_R(0));
}
// Where a is invalid input: a component Inf or NaN, or the zero vector. The largest magnitude of
// the components compared as bits: at least the exponent mask is Inf or NaN, 0 is +-0 in every
// component. Exact, unaffected by -cl-finite-math-only, and two integer maxima where a test per
// component took twelve operations (the batch kernel tests I and N of every ray).
REFRACT_INLINE refract_bits_v REFRACT_FN(refract_largest_magnitude_bits)(refract_vec3_v a) {
  const refract_bits_v magnitude = (refract_bits_v)REFRACT_REAL_MAGNITUDE_MASK;
  refract_bits_v m = max(refract_as_bits_v(a.x) & magnitude, refract_as_bits_v(a.y) & magnitude);
  return max(m, refract_as_bits_v(a.z) & magnitude);
}
// The exponent bits of a's largest component (of the largest of its exponents).
REFRACT_INLINE refract_bits_v REFRACT_FN(refract_largest_exponent_bits)(refract_vec3_v a) {
  return REFRACT_FN(refract_largest_magnitude_bits)(a) & (refract_bits_v)REFRACT_REAL_EXPONENT_MASK;
}
REFRACT_INLINE refract_mask_v REFRACT_FN(refract_invalid3)(refract_vec3_v a) {
  refract_bits_v m = REFRACT_FN(refract_largest_magnitude_bits)(a);
  return (m >= (refract_bits_v)REFRACT_REAL_EXPONENT_MASK) | (m == (refract_bits_v)(0));
}
// Multiplies a by the power of two that brings its largest component into [1/2, 1) (into [1, 4)
// for components of 2^126 and more in float, 2^1022 in double; a subnormal largest component is
// scaled by 2^125, 2^1021 in double). A unit vector's largest component is in [1/sqrt(3), 1): for
// almost every unit vector the power is 1, and refract_incidence_of skips the scaling (its
// result is the same bit for bit). Exact, so scale-free formulas give bit-identical
// results, and |a|^2 can neither overflow nor underflow. The power of two is built from the
// exponent bits (integer operations): ilogb and ldexp on vectors cost more than the formula.
REFRACT_INLINE refract_vec3_v REFRACT_FN(refract_rescale_pow2)(refract_vec3_v a) {
  refract_bits_v e = REFRACT_FN(refract_largest_exponent_bits)(a);
  // Biased exponent E of the largest component, clamped to [1, max - 1]; 2^(bias - E) has the
  // biased exponent 2 bias - E, i.e. the bits (2 bias) << mantissa minus E's bits.
  e = clamp(e, (refract_bits_v)REFRACT_REAL_EXPONENT_ONE, (refract_bits_v)REFRACT_REAL_EXPONENT_TOP);
  refract_real_v s = refract_as_real_v((refract_bits_v)REFRACT_REAL_TWO_BIAS_HALF - e);
  return REFRACT_FN(refract_scale3)(a, s);
}
// Whether the largest component of a is in [1/2, 1), where refract_rescale_pow2 multiplies by 1.
REFRACT_INLINE refract_mask_v REFRACT_FN(refract_in_unit_binade)(refract_vec3_v a) {
  return REFRACT_FN(refract_largest_exponent_bits)(a) ==
         (refract_bits_v)REFRACT_REAL_EXPONENT_HALF;
}
// a x b, each component one product and one fma.
REFRACT_INLINE refract_vec3_v REFRACT_FN(refract_cross3)(refract_vec3_v a, refract_vec3_v b) {
  return REFRACT_FN(refract_make_vec3)(fma(a.y, b.z, -(a.z * b.y)), fma(a.z, b.x, -(a.x * b.z)),
                                       fma(a.x, b.y, -(a.y * b.x)));
}
// p q - r s to within 2 u of itself, however much the two products cancel (Kahan's algorithm:
// the rounding error of r s, recovered exactly by an fma, is added back).
REFRACT_INLINE refract_real_v REFRACT_FN(refract_difference_of_products)(refract_real_v p, refract_real_v q,
                                                                 refract_real_v r,
                                                                 refract_real_v s) {
  refract_real_v rs = r * s;
  refract_real_v rs_error = fma(-r, s, rs);
  return fma(p, q, -rs) + rs_error;
}
// a x b with every component accurate relative to itself: the cross product of nearly parallel
// vectors (a ray near normal incidence) keeps its few significant bits, where the plain one
// returns rounding noise of size u |a| |b|.
REFRACT_INLINE refract_vec3_v REFRACT_FN(refract_cross3_accurate)(refract_vec3_v a, refract_vec3_v b) {
  return REFRACT_FN(refract_make_vec3)(REFRACT_FN(refract_difference_of_products)(a.y, b.z, a.z, b.y),
                                       REFRACT_FN(refract_difference_of_products)(a.z, b.x, a.x, b.z),
                                       REFRACT_FN(refract_difference_of_products)(a.x, b.y, a.y, b.x));
}

// Whether a·b > 0 for the values as given, decided from the exact sign of the dot product (the
// orientation rule of orientation.h: +0 and -0 enter). A rounded dot product of a near-grazing
// ray gets the sign wrong (or 0) once |a·b| < ~u |a| |b| (docs/numerics.md, "Orientation").
//  - Float values (every float-storage tier where the device has doubles): the three products
//    are exact in double (24 + 24 bits), and with s + e = p1 + p2 exactly (Knuth's TwoSum) and
//    t = fl(s + p3), the sign of fl(t + e) is that of p1 + p2 + p3: either s + p3 is exact
//    (Sterbenz), or |t| >= |s|/2 outweighs |e| <= u|s| and the rounding of t.
//  - Otherwise (double values, or no doubles on the device): the dot product in twice the
//    working precision (Ogita, Rump and Oishi's Dot2: products split exactly by fma, sums by
//    TwoSum) on exactly rescaled copies; its sign is exact unless |a·b| < ~2^-45 |a||b| in float
//    (~2^-103 in double).
// Under float-fast's licence to reassociate, the compiler may drop the error terms: then the
// products and one sum in double decide it (exact unless |a·b| < 2^-52 |a||b|).
// products_bound: at least |a_x b_x| + |a_y b_y| + |a_z b_z| (refract_dot3_positive passes that sum;
// the batch kernel of the stable forms (|a|^2 + |b|^2)/2, which it computes for the lengths anyway).
REFRACT_INLINE refract_mask_v REFRACT_FN(refract_dot3_positive_within)(refract_vec3_v a,
                                                                 refract_vec3_v b,
                                                                 refract_real_v products_bound) {
  // The rounded dot product first: its error is at most 3u products_bound (u = epsilon/2) plus 3
  // times the underflow threshold (a product that underflows, or is flushed to zero, is off by
  // less than REFRACT_REAL_MIN), so beyond 4 epsilon (8u) of the bound plus 4 REFRACT_REAL_MIN its
  // sign is exact (a bound rounded a few u low still leaves the margin above 3u). Only where a
  // lane is nearer to grazing (or not finite) does the lane set pay for the exact sign below.
  {
    refract_real_v rounded = REFRACT_FN(refract_dot3)(a, b);
    refract_real_v margin =
        fma(products_bound, REFRACT_R(4) * REFRACT_REAL_EPSILON, REFRACT_R(4) * REFRACT_REAL_MIN);
    if (refract_all_v(fabs(rounded) > margin)) return rounded > REFRACT_R(0);
  }
#if REFRACT_SIDE_FROM_EXACT_PRODUCTS
  typedef refract_vector_v(double) wide_v;
  wide_v p1 = refract_convert_double_v(a.x) * refract_convert_double_v(b.x);
  wide_v p2 = refract_convert_double_v(a.y) * refract_convert_double_v(b.y);
  wide_v p3 = refract_convert_double_v(a.z) * refract_convert_double_v(b.z);
  wide_v s = p1 + p2;
  wide_v z = s - p1;
  wide_v e = (p1 - (s - z)) + (p2 - z);
  wide_v t = s + p3;
  return refract_wide_mask_v(t + e > 0);
#else
  refract_vec3_v as = REFRACT_FN(refract_rescale_pow2)(a), bs = REFRACT_FN(refract_rescale_pow2)(b);
  refract_real_v p1 = as.x * bs.x, p2 = as.y * bs.y, p3 = as.z * bs.z;
  refract_real_v e1 = fma(as.x, bs.x, -p1), e2 = fma(as.y, bs.y, -p2), e3 = fma(as.z, bs.z, -p3);
  refract_real_v s = p1 + p2;
  refract_real_v z = s - p1;
  refract_real_v q1 = (p1 - (s - z)) + (p2 - z);
  refract_real_v t = s + p3;
  z = t - s;
  refract_real_v q2 = (s - (t - z)) + (p3 - z);
  return t + (((e1 + e2) + e3) + (q1 + q2)) > REFRACT_R(0);
#endif
}
// The same with the bound from the products themselves.
REFRACT_INLINE refract_mask_v REFRACT_FN(refract_dot3_positive)(refract_vec3_v a, refract_vec3_v b) {
  return REFRACT_FN(refract_dot3_positive_within)(
      a, b, fabs(a.x * b.x) + fabs(a.y * b.y) + fabs(a.z * b.z));
}

// The geometry of incidence for formulas that take I and N of any non-zero finite length (the
// stable forms): I and N are rescaled by powers of two (exact) and normalised, and
//   normal      N_hat
//   cos1        c1 = cos(theta1) = -I_hat·N_hat
//   tangential  the tangential part of I_hat, I_hat + c1 N_hat = N x (I x N)/(|I| |N|^2), of
//               length sin(theta1)
//   sin2        sin^2(theta1) = |tangential|^2
// The tangential part comes from an accurate cross product of the inputs as given, never from
// the cancelling I_hat + c1 N_hat: near normal incidence sin(theta1) keeps its relative accuracy,
// which c1 (absolute error ~u) cannot give, and which a large index ratio (eta^2 sin^2 theta1)
// amplifies (docs/numerics.md, "Large ratios").
typedef struct {
  refract_vec3_v normal, tangential;
  refract_real_v cos1, sin2;
} REFRACT_FN(refract_incidence);

REFRACT_INLINE REFRACT_FN(refract_incidence)
    REFRACT_FN(refract_incidence_of)(refract_vec3_v i, refract_vec3_v n) {
  REFRACT_FN(refract_incidence) g;
  // Rescaled only where a lane needs it: a unit vector's power of two is 1 (refract_rescale_pow2),
  // so the lane set of unit rays skips the integer work and the products, with the same bits.
  refract_vec3_v is = i, ns = n;
  // |I|^2 and |N|^2 of the inputs as given are also the batch kernel's bound for the side test
  // (trace_rays.cl): one copy.
  refract_real_v square_i = REFRACT_FN(refract_dot3_fused)(i, i);
  refract_real_v square_n = REFRACT_FN(refract_dot3_fused)(n, n);
  if (!refract_all_v(REFRACT_FN(refract_in_unit_binade)(i) & REFRACT_FN(refract_in_unit_binade)(n))) {
    is = REFRACT_FN(refract_rescale_pow2)(i);
    ns = REFRACT_FN(refract_rescale_pow2)(n);
    square_i = REFRACT_FN(refract_dot3_fused)(is, is);
    square_n = REFRACT_FN(refract_dot3_fused)(ns, ns);
  }
  refract_real_v length_i = REFRACT_SQRT(square_i);
  refract_real_v length_n = REFRACT_SQRT(square_n);
  // One division for both inverse lengths: 1/(|I||N|), then 1/|N| = |I|/(|I||N|).
  refract_real_v inverse_in = REFRACT_DIV(REFRACT_R(1), length_i * length_n);
  refract_real_v inverse_n = inverse_in * length_i;
  g.normal = REFRACT_FN(refract_scale3)(ns, inverse_n);
  g.cos1 = -REFRACT_FN(refract_dot3)(is, ns) * inverse_in;
  refract_vec3_v i_cross_n = REFRACT_FN(refract_cross3_accurate)(is, ns);
  g.tangential = REFRACT_FN(refract_scale3)(REFRACT_FN(refract_cross3)(ns, i_cross_n),
                                            inverse_in * inverse_n);
  g.sin2 = REFRACT_FN(refract_dot3)(g.tangential, g.tangential);
  return g;
}
// What a stable form returns for equal indices: I itself where it is unit within rounding
// (|I|^2 within 4 epsilon of the storage type of 1), so that a ray crossing between equal indices passes bit for bit;
// elsewhere I_hat = tangential - c1 N_hat.
REFRACT_INLINE refract_vec3_v REFRACT_FN(refract_unchanged_direction)(refract_vec3_v i,
                                                              REFRACT_FN(refract_incidence) g) {
  refract_mask_v unit = fabs(REFRACT_FN(refract_dot3)(i, i) - REFRACT_R(1)) <=
                        REFRACT_R(4) * REFRACT_STORAGE_EPSILON;
  return REFRACT_FN(refract_select3)(REFRACT_FN(refract_fma3)(g.normal, -g.cos1, g.tangential), i,
                                     unit);
}

// The refracted direction, or where `same_index` is set (eta_i == eta_t) the unchanged direction;
// the lanes of a batch with shared indices all agree, so the select is a branch nobody takes there.
REFRACT_INLINE refract_vec3_v REFRACT_FN(refract_unchanged_where)(refract_vec3_v refracted, refract_vec3_v i,
                                                          REFRACT_FN(refract_incidence) g,
                                                          refract_mask_v same_index) {
  if (!refract_any_v(same_index)) return refracted;
  return REFRACT_FN(refract_select3)(refracted, REFRACT_FN(refract_unchanged_direction)(i, g),
                                     same_index);
}
