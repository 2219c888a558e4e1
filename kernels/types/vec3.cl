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
// a·b with the products fused into the sum: two roundings fewer, and two operations (|I|^2, |N|^2
// and I·N of the side test and the geometry of incidence, the stable Heckbert form's
// |eta (I_hat + c1 N_hat)|^2).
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
// scaled by 2^125, 2^1021 in double). A unit vector's largest component is in [1/sqrt(3), 1]: the
// power is 1, or 1/2 for a component of 1. Exact, so scale-free formulas give bit-identical
// results, and |a|^2 can neither overflow nor underflow. The power of two is built from the
// exponent bits (integer operations): ilogb and ldexp on vectors cost more than the formula.
// The power of two for exponent bits e (a value's bits masked by REFRACT_REAL_EXPONENT_MASK), as
// refract_pow2_scale below takes it for a vector's largest component.
REFRACT_INLINE refract_real_v REFRACT_FN(refract_pow2_scale_of_exponent)(refract_bits_v e) {
  // Biased exponent E, clamped to [1, max - 1]; 2^(bias - 1 - E), which brings the value into
  // [1/2, 1), has the biased exponent 2 bias - 1 - E, i.e. the bits of (2 bias - 1) << mantissa
  // (TWO_BIAS_HALF) minus E's bits.
  e = clamp(e, (refract_bits_v)REFRACT_REAL_EXPONENT_ONE, (refract_bits_v)REFRACT_REAL_EXPONENT_TOP);
  return refract_as_real_v((refract_bits_v)REFRACT_REAL_TWO_BIAS_HALF - e);
}
REFRACT_INLINE refract_real_v REFRACT_FN(refract_pow2_scale)(refract_vec3_v a) {
  return REFRACT_FN(refract_pow2_scale_of_exponent)(REFRACT_FN(refract_largest_exponent_bits)(a));
}
// The power of two that brings the larger of two indices (positive, finite) into [1/2, 1), as
// refract_pow2_scale does a vector's largest component. Everything an interface does to a ray
// depends on the ratio of its indices alone, so the pair times this scale gives the same
// results, exactly (a product or quotient of powers of two rounds as the unscaled one does),
// wherever the smaller index stays normal; where it does not, the ratio is below 2^-125 and its
// lost bits are far below what a result resolves. Scaled, the indices neither overflow in
// Fresnel's n_i cos(theta_i) + n_t cos(theta_t) (indices near the largest finite value) nor lose
// bits there (subnormal indices), and a relaxed division a/b = a rcp(b) (the float-fast tier)
// cannot flush: SSE's and AVX's rcpps return 0 for a reciprocal below 2^-126, i.e. for any index
// of 2^126 or more, whatever the denormal mode (AVX-512's vrcp14ps returns it subnormal), which
// made those indices' ratios 0 (docs/accuracy.md, "Index range per tier").
REFRACT_INLINE refract_real_v REFRACT_FN(refract_index_pair_scale)(refract_real_v eta_a,
                                                                  refract_real_v eta_b) {
  refract_bits_v e = max(refract_as_bits_v(eta_a), refract_as_bits_v(eta_b)) &
                     (refract_bits_v)REFRACT_REAL_EXPONENT_MASK;
  return REFRACT_FN(refract_pow2_scale_of_exponent)(e);
}
// The index terms' guard against relaxed division (refract_index_pair_scale): in the float-fast
// tier a formula's <form>_index_terms scales its two indices before dividing them; the other
// tiers divide correctly rounded, the same bits either way, and skip it.
#ifdef REFRACT_FAST
#define REFRACT_INDEX_PAIR_FOR_DIVISION(eta_i, eta_t)                                  \
  do {                                                                                 \
    refract_real_v index_pair_scale = REFRACT_FN(refract_index_pair_scale)(eta_i, eta_t); \
    eta_i *= index_pair_scale;                                                         \
    eta_t *= index_pair_scale;                                                         \
  } while (0)
#else
#define REFRACT_INDEX_PAIR_FOR_DIVISION(eta_i, eta_t) \
  do {                                                \
  } while (0)
#endif
REFRACT_INLINE refract_vec3_v REFRACT_FN(refract_rescale_pow2)(refract_vec3_v a) {
  return REFRACT_FN(refract_scale3)(a, REFRACT_FN(refract_pow2_scale)(a));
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
//    TwoSum) on exactly rescaled copies (the largest product brought into [1/2, 1), so that no
//    product's rounding error underflows); its sign is exact unless |a·b| < ~2^-45 max |a_k b_k|
//    in float (~2^-103 in double).
// Under float-fast's licence to reassociate, the compiler may drop the error terms: then the
// products and one sum in double decide it (exact unless |a·b| < 2^-52 |a||b|).
// products_bound: at least |a_x b_x| + |a_y b_y| + |a_z b_z| (refract_dot3_positive passes that sum;
// the batch kernel of the stable forms (|a|^2 + |b|^2)/2, which it computes for the lengths anyway).
REFRACT_INLINE refract_mask_v REFRACT_FN(refract_dot3_positive_within)(refract_vec3_v a,
                                                                 refract_vec3_v b,
                                                                 refract_real_v products_bound) {
  // The rounded dot product first (one product and two fmas, each rounded once): its error is at
  // most 2u products_bound (u = epsilon/2) plus 3 times the underflow threshold (a result that
  // underflows, or is flushed to zero, is off by less than REFRACT_REAL_MIN), so beyond 4 epsilon
  // (8u) of the bound plus 4 REFRACT_REAL_MIN its sign is exact (a bound rounded a few u low still
  // leaves the margin above 2u). Only where a lane is nearer to grazing (or not finite) does the
  // lane set pay for the exact sign below.
  {
    refract_real_v rounded = REFRACT_FN(refract_dot3_fused)(a, b);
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
  // Products of components far below their vectors' largest (a normal tilted 2^-1020 off an
  // axis) can lie near the underflow threshold, where their rounding errors are lost: b is scaled
  // once more, by the power of two that brings the largest product into [1/2, 1) (exact; no
  // product can overflow, every component of a and b being below 1).
  bs = REFRACT_FN(refract_scale3)(
      bs, REFRACT_FN(refract_pow2_scale)(REFRACT_FN(refract_make_vec3)(as.x * bs.x, as.y * bs.y,
                                                                       as.z * bs.z)));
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
// stable forms): I and N normalised (near unit by a series, else rescaled by powers of two,
// exact, and divided by their lengths), and
//   normal      N_hat
//   cos1        c1 = cos(theta1) = -I_hat·N_hat
//   tangential  the tangential part of I_hat, I_hat + c1 N_hat = N x (I x N)/(|I| |N|^2), of
//               length sin(theta1)
//   sin2        sin^2(theta1) = |tangential|^2
// For a ray leaving a denser medium the tangential part comes from an accurate cross product of
// the inputs as given, not from the cancelling I_hat + c1 N_hat: near normal incidence
// sin(theta1) keeps its relative accuracy, which c1 (absolute error ~u) cannot give, and which a
// large index ratio (eta^2 sin^2 theta1) amplifies (docs/numerics.md, "The geometry of
// incidence"); into a medium at least as dense nothing amplifies it, and the cancelling form is
// enough (refract_incidence_turned).
//   denser      the lanes whose ray enters a medium at least as dense (eta_i <= eta_t), which
//               took the cancelling tangential part, and which no formula can totally reflect
typedef struct {
  refract_vec3_v normal, tangential;
  refract_real_v cos1, sin2;
  refract_mask_v denser;
} REFRACT_FN(refract_incidence);

// 1/sqrt(s) for s = 1 + d within REFRACT_REAL_NEAR_UNIT of 1 (d = s - 1 is exact there, Sterbenz):
// the series 1 - d/2 + 3d^2/8, whose truncation 5|d|^3/16 is below 0.04 u in float (|d| <= 2^-9)
// and 0.003 u in double (|d| <= 2^-20), with one rounding where the square root and the division
// take two: a unit vector as stored (|I|^2 = 1 within a few u, or a half-precision one decoded)
// needs neither. Both take the divider, which the textbook forms use once per ray (c2), and the
// normalisation took it three times more (docs/benchmark.md, "What stability costs").
REFRACT_INLINE refract_real_v REFRACT_FN(refract_near_unit_inverse_length)(refract_real_v d) {
  return fma(d, fma(d, REFRACT_R(0.375), REFRACT_R(-0.5)), REFRACT_R(1));
}

// I_hat + c1 N_hat, given N_hat and c1 in g, I (scaled as for the lengths) and 1/|I|: the
// tangential part of I_hat, cancelling (its absolute error a few u).
REFRACT_INLINE refract_vec3_v REFRACT_FN(refract_tangential_cancelling)(REFRACT_FN(refract_incidence) g,
                                                                   refract_vec3_v i,
                                                                   refract_real_v inverse_i) {
  return REFRACT_FN(refract_fma3)(g.normal, g.cos1, REFRACT_FN(refract_scale3)(i, inverse_i));
}

// The geometry of I on N, or on -N where `turn` is set: the batch kernel turns N to I's side for
// rays leaving medium 2 (negating N negates N_hat and c1 exactly and leaves the tangential part as
// it is); the sign goes into the two inverse lengths, not onto the vectors. Where `denser` is set
// (the ray enters a medium at least as dense, eta_i <= eta_t) the tangential part is the
// cancelling I_hat + c1 N_hat: its absolute error of a few u is carried into T at most eta <= 1
// times, and such a ray can neither be totally reflected nor have sin(theta1) amplified, so the
// accurate cross products buy nothing there (docs/numerics.md, "The geometry of incidence").
REFRACT_INLINE REFRACT_FN(refract_incidence)
    REFRACT_FN(refract_incidence_turned)(refract_vec3_v i, refract_vec3_v n, refract_mask_v turn,
                                         refract_mask_v denser) {
  REFRACT_FN(refract_incidence) g;
  // |I|^2 and |N|^2 of the inputs as given are also the batch kernel's bound for the side test
  // (trace_rays.cl): one copy.
  refract_real_v square_i = REFRACT_FN(refract_dot3_fused)(i, i);
  refract_real_v square_n = REFRACT_FN(refract_dot3_fused)(n, n);
  refract_vec3_v is = i, ns = n;
  refract_real_v inverse_i, inverse_n, inverse_in, dot_in;
  // Where every lane's |I|^2 and |N|^2 are within REFRACT_REAL_NEAR_UNIT of 1: the series, on I
  // and N as given (no square can overflow or underflow there).
  refract_mask_v unit_as_given = (fabs(square_i - REFRACT_R(1)) <= REFRACT_REAL_NEAR_UNIT) &
                                 (fabs(square_n - REFRACT_R(1)) <= REFRACT_REAL_NEAR_UNIT);
  if (refract_all_v(unit_as_given)) {
    inverse_n = REFRACT_FN(refract_near_unit_inverse_length)(square_n - REFRACT_R(1));
    inverse_i = REFRACT_FN(refract_near_unit_inverse_length)(square_i - REFRACT_R(1));
    inverse_in = inverse_i * inverse_n;
    // I·N of the values given: the side test's rounded dot product (one copy).
    dot_in = REFRACT_FN(refract_dot3_fused)(i, n);
  } else {
    // Otherwise the lanes near unit as given keep I and N as they are (the same bits as above,
    // whatever the neighbouring lanes: a power of two of 1/2 could round a subnormal component),
    // and the others are rescaled by powers of two (exact for their largest components, so that
    // the scale-free formulas give the same bits for 2^k I), their largest component in
    // [1/2, 1): a multiple of a unit vector has |v|^2 = 1 then (power 1), or 1/4 (power 1/2, for
    // a component of 1), and those lanes take the series again, of 4 |v|^2 where |v|^2 < 1/2,
    // twice over. The others divide by the lengths.
    is = REFRACT_FN(refract_select3)(REFRACT_FN(refract_rescale_pow2)(i), i, unit_as_given);
    ns = REFRACT_FN(refract_select3)(REFRACT_FN(refract_rescale_pow2)(n), n, unit_as_given);
    refract_real_v square_is = REFRACT_FN(refract_dot3_fused)(is, is);
    refract_real_v square_ns = REFRACT_FN(refract_dot3_fused)(ns, ns);
    refract_mask_v quarter_i = square_is < REFRACT_R(0.5), quarter_n = square_ns < REFRACT_R(0.5);
    refract_real_v excess_i = (quarter_i ? REFRACT_R(4) * square_is : square_is) - REFRACT_R(1);
    refract_real_v excess_n = (quarter_n ? REFRACT_R(4) * square_ns : square_ns) - REFRACT_R(1);
    refract_real_v series_i = REFRACT_FN(refract_near_unit_inverse_length)(excess_i) *
                              (quarter_i ? REFRACT_R(2) : REFRACT_R(1));
    refract_real_v series_n = REFRACT_FN(refract_near_unit_inverse_length)(excess_n) *
                              (quarter_n ? REFRACT_R(2) : REFRACT_R(1));
    refract_mask_v near_unit = (fabs(excess_i) <= REFRACT_REAL_NEAR_UNIT) &
                               (fabs(excess_n) <= REFRACT_REAL_NEAR_UNIT);
    refract_real_v length_i = REFRACT_SQRT(square_is);
    refract_real_v length_n = REFRACT_SQRT(square_ns);
    // One division for both inverse lengths: 1/(|I||N|), then 1/|N| = |I|/(|I||N|).
    refract_real_v divided_in = REFRACT_DIV(REFRACT_R(1), length_i * length_n);
    inverse_i = near_unit ? series_i : divided_in * length_n;
    inverse_n = near_unit ? series_n : divided_in * length_i;
    inverse_in = near_unit ? series_i * series_n : divided_in;
    dot_in = REFRACT_FN(refract_dot3_fused)(is, ns);
  }
  // The turn's sign goes onto the scalars (1/|N| and I·N), not onto the vectors.
  g.normal = REFRACT_FN(refract_scale3)(ns, turn ? -inverse_n : inverse_n);
  g.cos1 = (turn ? dot_in : -dot_in) * inverse_in;
  // I_hat + c1 N_hat for the lanes that may take it, the cross products for the others; each
  // only where a lane of the set needs it. Both branches define the tangential part whole: a
  // vector defined on one path only was kept by PoCL in memory, one copy per work-item.
  if (refract_all_v(denser)) {
    g.tangential = REFRACT_FN(refract_tangential_cancelling)(g, is, inverse_i);
  } else {
    refract_vec3_v i_cross_n = REFRACT_FN(refract_cross3_accurate)(is, ns);
    g.tangential = REFRACT_FN(refract_scale3)(REFRACT_FN(refract_cross3)(ns, i_cross_n),
                                              inverse_in * inverse_n);
    if (refract_any_v(denser))
      g.tangential = REFRACT_FN(refract_select3)(
          g.tangential, REFRACT_FN(refract_tangential_cancelling)(g, is, inverse_i), denser);
  }
  g.sin2 = REFRACT_FN(refract_dot3)(g.tangential, g.tangential);
  g.denser = denser;
  return g;
}

// The same of N as given, the tangential part from the cross products (R and the Fresnel cosine
// of the effects, which do not know the indices).
REFRACT_INLINE REFRACT_FN(refract_incidence)
    REFRACT_FN(refract_incidence_of)(refract_vec3_v i, refract_vec3_v n) {
  return REFRACT_FN(refract_incidence_turned)(i, n, (refract_mask_v)(0), (refract_mask_v)(0));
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
