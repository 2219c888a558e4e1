// refract: Fresnel reflectance of a dielectric interface. eta_i, eta_t: indices on the incident
// and transmitted sides; cos_i = cos(theta1) >= 0, cos_t = cos(theta2) >= 0 of a refracted ray.
// Under total internal reflection the caller uses R = 1.

// Exact: r_s = (n1 cos_i - n2 cos_t)/(n1 cos_i + n2 cos_t), r_p = (n2 cos_i - n1 cos_t)/(n2 cos_i +
// n1 cos_t); returns |r_s|^2 and |r_p|^2. Both denominators vanish only where cos_i = cos_t = 0,
// a grazing ray between equal indices. Between equal indices there is no interface: nothing is
// reflected at any angle (0 exactly, not the rounding of cos_i - cos_t, nor at grazing the limit 1
// of the ratios at unequal indices).
REFRACT_INLINE void REFRACT_FN(refract_fresnel_dielectric)(refract_real_v cos_i, refract_real_v cos_t,
                                                   refract_real_v eta_i, refract_real_v eta_t,
                                                   refract_real_v* rs2, refract_real_v* rp2) {
  refract_real_v a = eta_i * cos_i, b = eta_t * cos_t;
  refract_real_v c = eta_t * cos_i, d = eta_i * cos_t;
  refract_mask_v interface = eta_i != eta_t;
  refract_real_v rs = ((a + b > REFRACT_R(0)) & interface) ? REFRACT_DIV(a - b, a + b) : REFRACT_R(0);
  refract_real_v rp = ((c + d > REFRACT_R(0)) & interface) ? REFRACT_DIV(c - d, c + d) : REFRACT_R(0);
  *rs2 = rs * rs;
  *rp2 = rp * rp;
}

// Schlick's approximation R0 + (1 - R0)(1 - cos)^5, R0 = ((n1 - n2)/(n1 + n2))^2. Going from the
// denser side it must use cos(theta_t), not cos(theta_i): with cos_i its error reaches 0.94 near
// the critical angle (docs/numerics.md, "Fresnel reflectance").
REFRACT_INLINE refract_real_v REFRACT_FN(refract_fresnel_schlick)(refract_real_v cos_i,
                                                          refract_real_v cos_t,
                                                          refract_real_v eta_i,
                                                          refract_real_v eta_t) {
  refract_real_v r0 = REFRACT_DIV(eta_i - eta_t, eta_i + eta_t);
  r0 = r0 * r0;
  refract_real_v m = REFRACT_R(1) - (eta_i > eta_t ? cos_t : cos_i);
  refract_real_v m2 = m * m;
  return r0 + (REFRACT_R(1) - r0) * (m2 * m2 * m);
}
