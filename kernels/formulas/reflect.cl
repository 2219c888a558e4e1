// refract: reflection. I points towards the surface, N is the unit normal on I's side
// (I·N <= 0), c1 = cos(theta1) = -I·N.  R = I + 2 c1 N  (Heckbert's note, figure 4;
// docs/numerics.md, "Reflection").
REFRACT_INLINE refract_vec3_v REFRACT_FN(refract_reflect)(refract_vec3_v i, refract_vec3_v n) {
  refract_real_v c1 = -REFRACT_FN(refract_dot3)(i, n);
  return REFRACT_FN(refract_fma3)(n, REFRACT_R(2) * c1, i);
}

// Reflection for I and N of any non-zero finite length (Whitted's method and every stable form
// accept them): R = I_hat + 2 c1 N_hat = (I_hat + c1 N_hat) + c1 N_hat, from the geometry of
// refract_incidence_of (vec3.cl): unit to a few u, and the tangential part never cancels.
REFRACT_INLINE refract_vec3_v REFRACT_FN(refract_reflect_any_length)(refract_vec3_v i, refract_vec3_v n) {
  REFRACT_FN(refract_incidence) g = REFRACT_FN(refract_incidence_of)(i, n);
  return REFRACT_FN(refract_fma3)(g.normal, g.cos1, g.tangential);
}
