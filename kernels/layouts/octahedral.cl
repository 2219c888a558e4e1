// refract: octahedral encoding of unit vectors in 32 bits (two 16-bit snorm coordinates on the
// unfolded octahedron; Cigolle et al., JCGT 2014). Mean error ~0.0013 degrees (docs/numerics.md).
// The code 0x80008000 (both halves -32768, outside the snorm range) stands for the zero vector,
// which T and R take under total internal reflection or invalid input.
#define REFRACT_OCT_ZERO 0x80008000u

REFRACT_INLINE refract_vec3_v REFRACT_FN(refract_oct32_decode)(refract_uint_v code) {
  refract_real_v u =
      fmax(refract_convert_real_v(refract_as_int_v(code << 16) >> 16) * REFRACT_R(1.0 / 32767),
           REFRACT_R(-1));
  refract_real_v v = fmax(
      refract_convert_real_v(refract_as_int_v(code) >> 16) * REFRACT_R(1.0 / 32767), REFRACT_R(-1));
  refract_real_v z = REFRACT_R(1) - fabs(u) - fabs(v);
  // The lower hemisphere is folded over the diagonals.
  refract_real_v fu = (REFRACT_R(1) - fabs(v)) * copysign(REFRACT_R(1), u);
  refract_real_v fv = (REFRACT_R(1) - fabs(u)) * copysign(REFRACT_R(1), v);
  refract_mask_v lower = z < REFRACT_R(0);
  refract_vec3_v p = REFRACT_FN(refract_make_vec3)(lower ? fu : u, lower ? fv : v, z);
  refract_vec3_v d = REFRACT_FN(refract_div3)(p, REFRACT_SQRT(REFRACT_FN(refract_dot3)(p, p)));
  refract_vec3_v zero =
      REFRACT_FN(refract_make_vec3)((refract_real_v)(0), (refract_real_v)(0), (refract_real_v)(0));
  return REFRACT_FN(refract_select3)(
      d, zero, refract_int_mask_v(code == (refract_uint_v)(REFRACT_OCT_ZERO)));
}

REFRACT_INLINE refract_uint_v REFRACT_FN(refract_oct32_encode)(refract_vec3_v d) {
  refract_real_v l1 = fabs(d.x) + fabs(d.y) + fabs(d.z);
  refract_mask_v zero = !(l1 > REFRACT_R(0));
  l1 = zero ? REFRACT_R(1) : l1;
  refract_real_v u = REFRACT_DIV(d.x, l1), v = REFRACT_DIV(d.y, l1);
  refract_real_v fu = (REFRACT_R(1) - fabs(v)) * copysign(REFRACT_R(1), u);
  refract_real_v fv = (REFRACT_R(1) - fabs(u)) * copysign(REFRACT_R(1), v);
  refract_mask_v lower = d.z < REFRACT_R(0);
  u = lower ? fu : u;
  v = lower ? fv : v;
  refract_int_v qu =
      refract_convert_int_v(rint(clamp(u, REFRACT_R(-1), REFRACT_R(1)) * REFRACT_R(32767)));
  refract_int_v qv =
      refract_convert_int_v(rint(clamp(v, REFRACT_R(-1), REFRACT_R(1)) * REFRACT_R(32767)));
  refract_uint_v code =
      (refract_as_uint_v(qu) & (refract_uint_v)(0xffffu)) | (refract_as_uint_v(qv) << 16);
  return refract_mask_int_v(zero) ? (refract_uint_v)(REFRACT_OCT_ZERO) : code;
}
