// refract: 3-vectors of lanes (structure of arrays inside a work-item). Written once for every
// lane set; see lanes.h.
typedef struct {
  refract_real_v x, y, z;
} refract_vec3_v;

inline refract_vec3_v REFRACT_FN(refract_make_vec3)(refract_real_v x, refract_real_v y,
                                                    refract_real_v z) {
  refract_vec3_v v;
  v.x = x;
  v.y = y;
  v.z = z;
  return v;
}
inline refract_real_v REFRACT_FN(refract_dot3)(refract_vec3_v a, refract_vec3_v b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
inline refract_vec3_v REFRACT_FN(refract_scale3)(refract_vec3_v a, refract_real_v s) {
  return REFRACT_FN(refract_make_vec3)(a.x * s, a.y * s, a.z * s);
}
inline refract_vec3_v REFRACT_FN(refract_neg3)(refract_vec3_v a) {
  return REFRACT_FN(refract_make_vec3)(-a.x, -a.y, -a.z);
}
// a * s + b, one fused multiply-add per component.
inline refract_vec3_v REFRACT_FN(refract_fma3)(refract_vec3_v a, refract_real_v s,
                                               refract_vec3_v b) {
  return REFRACT_FN(refract_make_vec3)(fma(a.x, s, b.x), fma(a.y, s, b.y), fma(a.z, s, b.z));
}
inline refract_vec3_v REFRACT_FN(refract_div3)(refract_vec3_v a, refract_real_v s) {
  return REFRACT_FN(refract_make_vec3)(REFRACT_DIV(a.x, s), REFRACT_DIV(a.y, s),
                                       REFRACT_DIV(a.z, s));
}
// Component-wise choice: where `take_b` is set, b, else a.
inline refract_vec3_v REFRACT_FN(refract_select3)(refract_vec3_v a, refract_vec3_v b,
                                                  refract_mask_v take_b) {
  return REFRACT_FN(refract_make_vec3)(take_b ? b.x : a.x, take_b ? b.y : a.y, take_b ? b.z : a.z);
}
// a, or the zero vector (+0 components) where `take_zero` is set: T of the formulas under total
// internal reflection.
// The batch program (REFRACT_BATCH_PROGRAM, set by the host) chooses T under TIR itself, by its
// policy (zero, or R), so there the formulas' zero would be a select nobody reads: in 16-lane
// builds it was not folded away, and in builds without TIR handling it kept the TIR test alive.
inline refract_vec3_v REFRACT_FN(refract_zero_where3)(refract_vec3_v a, refract_mask_v take_zero) {
#ifdef REFRACT_BATCH_PROGRAM
  return a;
#else
  const refract_real_v zero = (refract_real_v)(0);
  return REFRACT_FN(refract_make_vec3)(take_zero ? zero : a.x, take_zero ? zero : a.y,
                                       take_zero ? zero : a.z);
#endif
}
inline refract_mask_v REFRACT_FN(refract_nonfinite1)(refract_real_v v) {
  // Integer test on the bit pattern: it survives -cl-finite-math-only, which lets the compiler
  // assume isnan() and isinf() are false.
  return (refract_as_bits_v(v) & (refract_bits_v)REFRACT_REAL_EXPONENT_MASK) ==
         (refract_bits_v)REFRACT_REAL_EXPONENT_MASK;
}
inline refract_mask_v REFRACT_FN(refract_nonfinite3)(refract_vec3_v a) {
  return REFRACT_FN(refract_nonfinite1)(a.x) | REFRACT_FN(refract_nonfinite1)(a.y) |
         REFRACT_FN(refract_nonfinite1)(a.z);
}
inline refract_mask_v REFRACT_FN(refract_is_zero3)(refract_vec3_v a) {
  return (a.x == REFRACT_R(0)) & (a.y == REFRACT_R(0)) & (a.z == REFRACT_R(0));
}
// Where a is invalid input: a component Inf or NaN, or the zero vector. The largest magnitude of
// the components compared as bits: at least the exponent mask is Inf or NaN, 0 is +-0 in every
// component. Exact, unaffected by -cl-finite-math-only, and two integer maxima where a test per
// component took twelve operations (the batch kernel tests I and N of every ray).
inline refract_mask_v REFRACT_FN(refract_invalid3)(refract_vec3_v a) {
  const refract_bits_v magnitude = (refract_bits_v)REFRACT_REAL_MAGNITUDE_MASK;
  refract_bits_v m = max(refract_as_bits_v(a.x) & magnitude, refract_as_bits_v(a.y) & magnitude);
  m = max(m, refract_as_bits_v(a.z) & magnitude);
  return (m >= (refract_bits_v)REFRACT_REAL_EXPONENT_MASK) | (m == (refract_bits_v)(0));
}
// Multiplies a by the power of two that brings its largest component into [1, 2). Exact, so
// scale-free formulas give bit-identical results, and |a|^2 can neither overflow nor underflow.
inline refract_vec3_v REFRACT_FN(refract_rescale_pow2)(refract_vec3_v a) {
  refract_real_v m = fmax(fabs(a.x), fmax(fabs(a.y), fabs(a.z)));
  // Keep zero vectors unchanged (they are rejected as invalid input elsewhere).
  m = m > REFRACT_R(0) ? m : REFRACT_R(1);
  return REFRACT_FN(refract_make_vec3)(ldexp(a.x, -ilogb(m)), ldexp(a.y, -ilogb(m)),
                                       ldexp(a.z, -ilogb(m)));
}
