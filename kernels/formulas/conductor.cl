// refract: Fresnel reflectance of a conductor (a metal of complex index n + ik) for light arriving
// from a dielectric of index eta_i. cos_i = cos(theta_i) in [0, 1]. Returns |r_s|^2 and |r_p|^2.
//
// The exact equations for a complex index (Born & Wolf, "Principles of Optics", sec. 14.2; the
// form of Mitsuba 0.5's fresnelConductorExact and pbrt-v4's FrComplex, written without complex
// numbers): with eta = n/eta_i, kappa = k/eta_i, s^2 = 1 - cos_i^2 and
//   t = eta^2 - kappa^2 - s^2,   a^2 + b^2 = sqrt(t^2 + 4 eta^2 kappa^2),
//   a^2 = (a^2 + b^2 + t)/2,     b^2 = (a^2 + b^2 - t)/2,
//   R_s = ((a - cos_i)^2 + b^2) / ((a + cos_i)^2 + b^2),
//   R_p = R_s ((a cos_i - s^2)^2 + b^2 cos_i^2) / ((a cos_i + s^2)^2 + b^2 cos_i^2).
// (a + ib is the complex cosine of the transmitted wave times eta + i kappa.) Written as sums of
// squares rather than Mitsuba's differences (a^2 + b^2 + cos^2 - 2 a cos), and with whichever of
// a^2, b^2 is the small one from the product 4 eta^2 kappa^2 / (2 (a^2 + b^2 + |t|)), so that no
// step cancels: the result keeps the tier's relative precision for every n, k and angle. At
// normal incidence both give ((n - eta_i)^2 + k^2)/((n + eta_i)^2 + k^2); at grazing incidence 1.
// a^2 and b^2 of the complex cosine a + ib above (b >= 0: the transmitted wave decays into the
// metal), each from the form that does not cancel.
REFRACT_INLINE void REFRACT_FN(refract_conductor_cosine)(refract_real_v cos_i, refract_real_v eta_i,
                                                 refract_real_v n, refract_real_v k,
                                                 refract_real_v* a2, refract_real_v* b2,
                                                 refract_real_v* s2) {
  refract_real_v eta = REFRACT_DIV(n, eta_i), kappa = REFRACT_DIV(k, eta_i);
  refract_real_v c2 = cos_i * cos_i;
  *s2 = REFRACT_R(1) - c2;
  refract_real_v t = eta * eta - kappa * kappa - *s2;
  refract_real_v ek2 = REFRACT_R(4) * (eta * eta) * (kappa * kappa);
  refract_real_v sum = REFRACT_SQRT(t * t + ek2);  // a^2 + b^2
  refract_real_v big = REFRACT_R(0.5) * (sum + fabs(t));
  refract_real_v small = sum + fabs(t) > REFRACT_R(0)
                             ? REFRACT_DIV(REFRACT_R(0.5) * ek2, sum + fabs(t))
                             : REFRACT_R(0);
  *a2 = t >= REFRACT_R(0) ? big : small;
  *b2 = t >= REFRACT_R(0) ? small : big;
}

REFRACT_INLINE void REFRACT_FN(refract_fresnel_conductor)(refract_real_v cos_i, refract_real_v eta_i,
                                                  refract_real_v n, refract_real_v k,
                                                  refract_real_v* rs2, refract_real_v* rp2) {
  refract_real_v a2, b2, s2;
  REFRACT_FN(refract_conductor_cosine)(cos_i, eta_i, n, k, &a2, &b2, &s2);
  refract_real_v c2 = cos_i * cos_i;
  refract_real_v a = REFRACT_SQRT(a2);
  refract_real_v dm = a - cos_i, dp = a + cos_i;
  refract_real_v rs_num = dm * dm + b2, rs_den = dp * dp + b2;
  *rs2 = rs_den > REFRACT_R(0) ? REFRACT_DIV(rs_num, rs_den) : REFRACT_R(1);
  refract_real_v pm = a * cos_i - s2, pp = a * cos_i + s2, bc = b2 * c2;
  refract_real_v rp_num = pm * pm + bc, rp_den = pp * pp + bc;
  *rp2 = *rs2 * (rp_den > REFRACT_R(0) ? REFRACT_DIV(rp_num, rp_den) : REFRACT_R(1));
}

// The complex amplitudes themselves, for polarisation (polarisation.cl), in its s/p basis (the
// one where a dielectric's r_p = (cos_i - eta cos_t)/(cos_i + eta cos_t), so r_p = -r_s at normal
// incidence): with u = a + ib,
//   r_s = (cos_i - u)/(cos_i + u),   r_p = r_s (s^2 - u cos_i)/(s^2 + u cos_i)
// (the second factor is (eps cos_i - u)/(eps cos_i + u) / r_s with eps = u^2 + s^2 the relative
// permittivity, written so that |r_p|^2 is the formula above). Phasors exp(i(k.r - wt)), so the
// metal's n + ik has k >= 0 and b >= 0. Grazing incidence: r_s = r_p = -1, as for a dielectric.
REFRACT_INLINE void REFRACT_FN(refract_fresnel_conductor_amplitudes)(
    refract_real_v cos_i, refract_real_v eta_i, refract_real_v n, refract_real_v k,
    refract_real_v* rs_re, refract_real_v* rs_im, refract_real_v* rp_re, refract_real_v* rp_im) {
  refract_real_v a2, b2, s2;
  REFRACT_FN(refract_conductor_cosine)(cos_i, eta_i, n, k, &a2, &b2, &s2);
  refract_real_v a = REFRACT_SQRT(a2), b = REFRACT_SQRT(b2);
  // r_s = ((c - a)(c + a) - b^2 - 2i b c)/((c + a)^2 + b^2).
  refract_real_v dp = a + cos_i, rs_den = dp * dp + b2;
  refract_mask_v rs_ok = rs_den > REFRACT_R(0);
  rs_den = rs_ok ? rs_den : REFRACT_R(1);
  *rs_re = rs_ok ? REFRACT_DIV((cos_i - a) * dp - b2, rs_den) : REFRACT_R(-1);
  *rs_im = rs_ok ? REFRACT_DIV(REFRACT_R(-2) * b * cos_i, rs_den) : REFRACT_R(0);
  // q = (s^2 - w)/(s^2 + w), w = u c = a c + i b c.
  refract_real_v wr = a * cos_i, wi = b * cos_i;
  refract_real_v qp = s2 + wr, q_den = qp * qp + wi * wi;
  refract_mask_v q_ok = q_den > REFRACT_R(0);
  q_den = q_ok ? q_den : REFRACT_R(1);
  refract_real_v q_re = q_ok ? REFRACT_DIV((s2 - wr) * qp - wi * wi, q_den) : REFRACT_R(-1);
  refract_real_v q_im = q_ok ? REFRACT_DIV(REFRACT_R(-2) * wi * s2, q_den) : REFRACT_R(0);
  *rp_re = *rs_re * q_re - *rs_im * q_im;
  *rp_im = *rs_re * q_im + *rs_im * q_re;
}
