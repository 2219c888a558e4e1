// refract: polarisation (REFRACT_POLARISATION), one lane set at a time: the Stokes vectors of R
// and T from the incident ray's (inputs stokes_s0..s3), by the Mueller matrices of the interface
// built from its exact complex amplitudes: a bare dielectric's Fresnel ones, a conductor's
// (REFRACT_CONDUCTOR, formulas/conductor.cl) or a coated interface's (REFRACT_FILM, the
// characteristic matrix of effect_tables.cl). Conventions as in trace_rays.cl (I towards the
// surface, N into medium 1, eta1 on N's side); the Stokes frame is the one of outputs.h: each
// ray's own reference axes x (Duff et al.'s basis of its direction), y = d x x.

// What an interface's own effects give a lane instead of the bare dielectric's amplitudes:
// `metal` lanes a conductor inside of index n + ik (its amplitudes are computed here, from the
// same cosine as the dielectric's); `coated` lanes the coating's r_s, r_p (complex, this file's
// s/p basis) and T's power-weighted products |t_s|^2, |t_p|^2 and t_s* t_p (effect_tables.cl,
// ray_film). Read only where the build has the effect.
typedef struct {
  refract_mask_v metal, coated;
  refract_real_v metal_n, metal_k;
  refract_real_v rs_re, rs_im, rp_re, rp_im, ts2, tp2, tx_re, tx_im;
} REFRACT_FN(interface_amplitudes);

// A bare dielectric interface on every lane.
REFRACT_INLINE REFRACT_FN(interface_amplitudes) REFRACT_FN(bare_amplitudes)(void) {
  REFRACT_FN(interface_amplitudes) a;
  refract_real_v zero = (refract_real_v)(0);
  a.metal = a.coated = (refract_mask_v)(0);
  a.metal_n = a.metal_k = a.rs_re = a.rs_im = a.rp_re = a.rp_im = zero;
  a.ts2 = a.tp2 = a.tx_re = a.tx_im = zero;
  return a;
}

// The reference x axis of unit direction d: the first tangent of Duff, Burgess, Christensen et
// al., "Building an orthonormal basis, revisited" (JCGT 2017), as Mitsuba 3's stokes_basis. It
// depends on d alone, so a ray's Stokes vector means the same wherever the ray came from.
REFRACT_INLINE refract_vec3_v REFRACT_FN(stokes_reference)(refract_vec3_v d) {
  refract_real_v sign = copysign((refract_real_v)(1), d.z);
  refract_real_v a = REFRACT_DIV((refract_real_v)(-1), sign + d.z);
  refract_real_v b = d.x * d.y * a;
  return REFRACT_FN(refract_make_vec3)(REFRACT_R(1) + sign * d.x * d.x * a, sign * b,
                                       -sign * d.x);
}

// Rotates (s1, s2) from the frame with x axis `from` to the one with x axis `to` (both normal
// to d, y = d x x): with cos phi = from.to and sin phi = to.(d x from), S1' = cos 2phi S1 +
// sin 2phi S2 and S2' = -sin 2phi S1 + cos 2phi S2 (S0, S3 are unchanged). c, s need not be
// normalised (they are divided by c^2 + s^2); both zero leaves the vector as it is.
REFRACT_INLINE void REFRACT_FN(stokes_rotate)(refract_real_v c, refract_real_v s, refract_real_v* s1,
                                      refract_real_v* s2) {
  refract_real_v r2 = c * c + s * s;
  refract_mask_v none = r2 == (refract_real_v)(0);
  r2 = none ? (refract_real_v)(1) : r2;
  refract_real_v cos2 = none ? (refract_real_v)(1) : REFRACT_DIV(c * c - s * s, r2);
  refract_real_v sin2 = none ? (refract_real_v)(0) : REFRACT_DIV(REFRACT_R(2) * c * s, r2);
  refract_real_v a = *s1, b = *s2;
  *s1 = cos2 * a + sin2 * b;
  *s2 = cos2 * b - sin2 * a;
}

// The Mueller matrix of the Jones matrix diag(a, b) in the s/p frame, acting on (S0..S3):
// with m = (|a|^2 + |b|^2)/2, d = (|a|^2 - |b|^2)/2 and a* b = cr + i ci:
//   S0' = m S0 + d S1, S1' = d S0 + m S1, S2' = cr S2 - ci S3, S3' = ci S2 + cr S3.
REFRACT_INLINE void REFRACT_FN(stokes_mueller)(refract_real_v m, refract_real_v d, refract_real_v cr,
                                       refract_real_v ci, refract_real_v* s) {
  refract_real_v s0 = s[0], s1 = s[1], s2 = s[2], s3 = s[3];
  s[0] = m * s0 + d * s1;
  s[1] = d * s0 + m * s1;
  s[2] = cr * s2 - ci * s3;
  s[3] = ci * s2 + cr * s3;
}

// Stokes of R and T. With eta = n_i/n_t, ci = cos(theta_i), ct = cos(theta_t) and the s/p frame
// of outputs.h (y = d x s for incident and outgoing rays alike), the boundary conditions give
//   rs = (eta ci - ct)/(eta ci + ct),  rp = (ci - eta ct)/(ci + eta ct)   (rs = rp at ci = 1 up
//   to the frame's flip of y on reflection), ts = 2 eta ci/(eta ci + ct), tp = 2 eta ci/(ci +
//   eta ct).
// Under total internal reflection ct = i kappa, kappa = sqrt(eta^2 sin^2 - 1) (the evanescent
// wave decays): rs, rp have modulus 1 and phases of their own, whose difference turns linear into
// elliptical polarisation (S2 -> S3). T is weighted by the power it carries through the interface
// (ct/(eta ci)), so S0 of R and of T add up to S0 of the incident ray. Lanes with a conductor or
// a coating (`own`) take their amplitudes from there instead, in the same frames; a conductor
// has no T. Invalid rays (status 2): both zero; no T (status 1): T's zero.
REFRACT_INLINE void REFRACT_FN(apply_polarisation)(REFRACT_FN(ray_result) * o, refract_vec3_v i,
                                           refract_vec3_v n, refract_real_v eta1,
                                           refract_real_v eta2, refract_real_v s0,
                                           refract_real_v s1, refract_real_v s2,
                                           refract_real_v s3,
                                           REFRACT_FN(interface_amplitudes) own) {
  refract_mask_v leaving = REFRACT_LEAVING(REFRACT_FN(refract_dot3)(i, n));
  refract_vec3_v d = REFRACT_FN(refract_scale3)(
      i, REFRACT_DIV(REFRACT_R(1), REFRACT_SQRT(REFRACT_FN(refract_dot3)(i, i))));
  refract_vec3_v nn = REFRACT_FN(refract_select3)(n, REFRACT_FN(refract_neg3)(n), leaving);
  nn = REFRACT_FN(refract_scale3)(
      nn, REFRACT_DIV(REFRACT_R(1), REFRACT_SQRT(REFRACT_FN(refract_dot3)(nn, nn))));
  // The ratio of the indices scaled by one power of two (vec3.cl, refract_index_pair_scale).
  refract_real_v index_scale = REFRACT_FN(refract_index_pair_scale)(eta1, eta2);
  refract_real_v scaled1 = eta1 * index_scale, scaled2 = eta2 * index_scale;
  refract_real_v eta = leaving ? REFRACT_DIV(scaled2, scaled1) : REFRACT_DIV(scaled1, scaled2);
  refract_real_v cos_i = clamp(-REFRACT_FN(refract_dot3)(d, nn), REFRACT_R(0), REFRACT_R(1));
  refract_real_v k = REFRACT_R(1) - eta * eta * (REFRACT_R(1) - cos_i * cos_i);
  refract_mask_v tir = k < (refract_real_v)(0);
  refract_real_v root = REFRACT_SQRT(fabs(k));  // cos(theta_t), or kappa under TIR

  // The incident frame and s: at normal incidence (N x d = 0 to rounding) s is the ray's x.
  refract_vec3_v x_in = REFRACT_FN(stokes_reference)(d);
  refract_vec3_v y_in = REFRACT_FN(refract_cross3)(d, x_in);
  refract_vec3_v s = REFRACT_FN(refract_cross3)(nn, d);
  refract_real_v s_len2 = REFRACT_FN(refract_dot3)(s, s);
  refract_mask_v normal_incidence = s_len2 <= (refract_real_v)(REFRACT_R(1e-30));
  s = REFRACT_FN(refract_select3)(
      REFRACT_FN(refract_scale3)(s, REFRACT_DIV(REFRACT_R(1), REFRACT_SQRT(s_len2))), x_in,
      normal_incidence);
  refract_real_v in1 = s1, in2 = s2;
  REFRACT_FN(stokes_rotate)
  (REFRACT_FN(refract_dot3)(s, x_in), REFRACT_FN(refract_dot3)(s, y_in), &in1, &in2);

  // Reflection: rs = (A - iB)/(A + iB) under TIR (A = eta ci, B = kappa), (A - B)/(A + B)
  // otherwise; rp likewise with A = ci, B = eta kappa or eta ct.
  refract_real_v as = eta * cos_i, bs = root, ap = cos_i, bp = eta * root;
  refract_real_v ns = as * as + bs * bs, np = ap * ap + bp * bp;
  refract_real_v rs_re = tir ? REFRACT_DIV(as * as - bs * bs, ns) : REFRACT_DIV(as - bs, as + bs);
  refract_real_v rs_im = tir ? REFRACT_DIV(REFRACT_R(-2) * as * bs, ns) : REFRACT_R(0);
  refract_real_v rp_re = tir ? REFRACT_DIV(ap * ap - bp * bp, np) : REFRACT_DIV(ap - bp, ap + bp);
  refract_real_v rp_im = tir ? REFRACT_DIV(REFRACT_R(-2) * ap * bp, np) : REFRACT_R(0);
  refract_real_v rs2 = rs_re * rs_re + rs_im * rs_im, rp2 = rp_re * rp_re + rp_im * rp_im;
  refract_real_v r_m = REFRACT_R(0.5) * (rs2 + rp2), r_d = REFRACT_R(0.5) * (rs2 - rp2),
                 r_cr = rs_re * rp_re + rs_im * rp_im, r_ci = rs_re * rp_im - rs_im * rp_re;
  if (REFRACT_CONDUCTOR || REFRACT_FILM) {
    // The conductor's or the coating's amplitudes where the lane has one (the dielectric's
    // arithmetic above is kept as it is for the others).
    refract_real_v ors_re = own.rs_re, ors_im = own.rs_im, orp_re = own.rp_re,
                   orp_im = own.rp_im;
    if (REFRACT_CONDUCTOR) {
      // eta1 is the outside's index: a ray reaches a conductor from there (from inside it is
      // invalid and zeroed below).
      refract_real_v m_rs_re, m_rs_im, m_rp_re, m_rp_im;
      REFRACT_FN(refract_fresnel_conductor_amplitudes)
      (cos_i, eta1, own.metal_n, own.metal_k, &m_rs_re, &m_rs_im, &m_rp_re, &m_rp_im);
      // A coated conductor's are its coating's (ray_film, the metal as substrate).
      refract_mask_v bare_metal = own.metal & ~own.coated;
      ors_re = bare_metal ? m_rs_re : ors_re;
      ors_im = bare_metal ? m_rs_im : ors_im;
      orp_re = bare_metal ? m_rp_re : orp_re;
      orp_im = bare_metal ? m_rp_im : orp_im;
    }
    refract_mask_v mine = own.metal | own.coated;
    refract_real_v ors2 = ors_re * ors_re + ors_im * ors_im,
                   orp2 = orp_re * orp_re + orp_im * orp_im;
    r_m = mine ? REFRACT_R(0.5) * (ors2 + orp2) : r_m;
    r_d = mine ? REFRACT_R(0.5) * (ors2 - orp2) : r_d;
    r_cr = mine ? ors_re * orp_re + ors_im * orp_im : r_cr;
    r_ci = mine ? ors_re * orp_im - ors_im * orp_re : r_ci;
  }
  refract_real_v r[4] = {s0, in1, in2, s3};
  REFRACT_FN(stokes_mueller)(r_m, r_d, r_cr, r_ci, r);
  refract_vec3_v d_r = REFRACT_FN(refract_fma3)(nn, REFRACT_R(2) * cos_i, d);
  refract_vec3_v x_r = REFRACT_FN(stokes_reference)(d_r);
  REFRACT_FN(stokes_rotate)
  (REFRACT_FN(refract_dot3)(s, x_r),
   -REFRACT_FN(refract_dot3)(s, REFRACT_FN(refract_cross3)(d_r, x_r)), &r[1], &r[2]);

  // Transmission (no TIR), power-weighted: (ct/(eta ci)) ts^2 = 4 eta ci ct/(eta ci + ct)^2,
  // (ct/(eta ci)) ts tp = 4 eta ci ct/((eta ci + ct)(ci + eta ct)) (finite at grazing incidence).
  refract_real_v four = REFRACT_R(4) * eta * cos_i * root;
  refract_real_v ts2 = REFRACT_DIV(four, (as + bs) * (as + bs));
  refract_real_v tp2 = REFRACT_DIV(four, (ap + bp) * (ap + bp));
  refract_real_v tstp = REFRACT_DIV(four, (as + bs) * (ap + bp));
  refract_real_v t_m = REFRACT_R(0.5) * (ts2 + tp2), t_d = REFRACT_R(0.5) * (ts2 - tp2),
                 t_cr = tstp, t_ci = REFRACT_R(0);
  if (REFRACT_FILM) {
    // The coating's (its layers are parallel: T leaves in the bare interface's direction).
    t_m = own.coated ? REFRACT_R(0.5) * (own.ts2 + own.tp2) : t_m;
    t_d = own.coated ? REFRACT_R(0.5) * (own.ts2 - own.tp2) : t_d;
    t_cr = own.coated ? own.tx_re : t_cr;
    t_ci = own.coated ? own.tx_im : t_ci;
  }
  refract_real_v t[4] = {s0, in1, in2, s3};
  REFRACT_FN(stokes_mueller)(t_m, t_d, t_cr, t_ci, t);
  refract_vec3_v d_t = REFRACT_FN(refract_fma3)(nn, eta * cos_i - root, REFRACT_FN(refract_scale3)(d, eta));
  refract_vec3_v x_t = REFRACT_FN(stokes_reference)(d_t);
  REFRACT_FN(stokes_rotate)
  (REFRACT_FN(refract_dot3)(s, x_t),
   -REFRACT_FN(refract_dot3)(s, REFRACT_FN(refract_cross3)(d_t, x_t)), &t[1], &t[2]);

  refract_mask_v invalid = o->status == (refract_mask_v)(2);
  refract_mask_v no_t = invalid | tir | (o->status == (refract_mask_v)(1));
  o->stokes_reflected_s0 = invalid ? REFRACT_R(0) : r[0];
  o->stokes_reflected_s1 = invalid ? REFRACT_R(0) : r[1];
  o->stokes_reflected_s2 = invalid ? REFRACT_R(0) : r[2];
  o->stokes_reflected_s3 = invalid ? REFRACT_R(0) : r[3];
  o->stokes_transmitted_s0 = no_t ? REFRACT_R(0) : t[0];
  o->stokes_transmitted_s1 = no_t ? REFRACT_R(0) : t[1];
  o->stokes_transmitted_s2 = no_t ? REFRACT_R(0) : t[2];
  o->stokes_transmitted_s3 = no_t ? REFRACT_R(0) : t[3];
}
