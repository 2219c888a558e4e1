// refract: the effects a ray's interface adds after refraction (trace_rays.cl), one lane set at a
// time, each compiled in only where its build option is set (REFRACT_CONDUCTOR,
// REFRACT_ABSORPTION, REFRACT_FILM: the effects of effects.h that read the effect table;
// kernels/effect_tables.cl gives the per-ray values). Conventions as in
// trace_rays.cl: I towards the surface, N into the interface's outside (eta1), which is where
// light meets a conductor from.

// A conductor inside (lanes `metal`): no transmitted ray. A ray arriving from the outside
// (I·N <= 0, the one rule of orientation.h) gets status 1 (no T), T as the TIR policy says (zero,
// or R under reflect), R the mirror direction, the conductor's reflectance, eta = eta1/n and
// cos_theta_t = 0. A ray from inside the metal (I·N > 0) is invalid input: status 2, T = R = 0,
// every scalar 0. Lanes already invalid stay as they are.
REFRACT_INLINE void REFRACT_FN(apply_conductor)(REFRACT_FN(ray_result) * o, refract_vec3_v i,
                                        refract_vec3_v n, refract_real_v eta1,
                                        refract_real_v metal_n, refract_real_v metal_k,
                                        refract_mask_v metal) {
  refract_mask_v invalid = o->status == (refract_mask_v)(2);
  refract_mask_v leaving = REFRACT_FN(refract_dot3_positive)(i, n);  // as trace_rays.cl
  refract_mask_v from_metal = metal & leaving & ~invalid;
  refract_mask_v reflect = metal & ~leaving & ~invalid;
  refract_vec3_v zero =
      REFRACT_FN(refract_make_vec3)((refract_real_v)(0), (refract_real_v)(0), (refract_real_v)(0));
  refract_vec3_v r = REFRACT_ANY_LENGTH ? REFRACT_FN(refract_reflect_any_length)(i, n)
                                        : REFRACT_FN(refract_reflect)(i, n);
  refract_vec3_v t = REFRACT_TIR_POLICY == REFRACT_TIR_REFLECT ? r : zero;
  o->transmitted = REFRACT_FN(refract_select3)(o->transmitted, t, reflect);
  o->transmitted = REFRACT_FN(refract_select3)(o->transmitted, zero, from_metal);
  o->reflected = REFRACT_FN(refract_select3)(o->reflected, r, reflect);
  o->reflected = REFRACT_FN(refract_select3)(o->reflected, zero, from_metal);
  o->status = reflect ? (refract_mask_v)(1) : o->status;
  o->status = from_metal ? (refract_mask_v)(2) : o->status;
  o->eta = reflect ? REFRACT_DIV(eta1, metal_n) : o->eta;
  o->cos_theta_t = reflect | from_metal ? REFRACT_R(0) : o->cos_theta_t;
  o->eta = from_metal ? REFRACT_R(0) : o->eta;
  if (REFRACT_WRITES(REFLECTANCE) || REFRACT_WRITES(REFLECTANCE_S) ||
      REFRACT_WRITES(REFLECTANCE_P)) {
    // From the normalised geometry where the formula takes I and N of any length.
    refract_real_v cos_i = REFRACT_ANY_LENGTH ? REFRACT_FN(refract_incidence_of)(i, n).cos1
                                              : -REFRACT_FN(refract_dot3)(i, n);
    cos_i = clamp(cos_i, REFRACT_R(0), REFRACT_R(1));
    refract_real_v rs, rp;
    REFRACT_FN(refract_fresnel_conductor)(cos_i, eta1, metal_n, metal_k, &rs, &rp);
    o->reflectance_s = reflect ? rs : o->reflectance_s;
    o->reflectance_p = reflect ? rp : o->reflectance_p;
    o->reflectance = reflect ? REFRACT_R(0.5) * (rs + rp) : o->reflectance;
    o->reflectance_s = from_metal ? REFRACT_R(0) : o->reflectance_s;
    o->reflectance_p = from_metal ? REFRACT_R(0) : o->reflectance_p;
    o->reflectance = from_metal ? REFRACT_R(0) : o->reflectance;
  }
}

// Beer-Lambert: the power a transmitted ray keeps over path_length (mm) in the medium it enters,
// exp(-alpha d), alpha that medium's coefficient (1/mm): the inside's for a ray entering, the
// outside's for one leaving. 0 where there is no T (status 1 or 2). Run after apply_conductor.
REFRACT_INLINE void REFRACT_FN(apply_absorption)(REFRACT_FN(ray_result) * o, refract_vec3_v i,
                                         refract_vec3_v n, refract_real_v alpha_outside,
                                         refract_real_v alpha_inside,
                                         refract_real_v path_length) {
  refract_mask_v leaving = REFRACT_FN(refract_dot3_positive)(i, n);  // as trace_rays.cl
  refract_real_v alpha = leaving ? alpha_outside : alpha_inside;
  refract_real_v tau = exp(-alpha * path_length);
  o->transmittance = o->status == (refract_mask_v)(0) ? tau : REFRACT_R(0);
}

// A thin-film coating (lanes `coated`, REFRACT_FILM): where the ray is refracted its
// reflectances are those of the coated interface (effect_tables.cl, ray_film), and
// transmittance_s/_p the power the coating lets through; a bare interface transmits 1 - R. No T
// (TIR, a conductor, invalid input): transmittance 0. The reflectances there: a lossless coating
// reflects everything a bare interface totally reflects (R = 1, kept as it is); with absorbing
// layers or on a conductor (REFRACT_FILM_ABSORBING) the coating's R of every valid ray (the
// layers absorb part of a totally reflected ray; the conductor's own R is the bare one). The
// directions are the bare interface's (parallel layers do not change them).
REFRACT_INLINE void REFRACT_FN(apply_film)(REFRACT_FN(ray_result) * o, refract_real_v rs,
                                   refract_real_v rp, refract_real_v ts, refract_real_v tp,
                                   refract_mask_v coated) {
  refract_mask_v refracted = o->status == (refract_mask_v)(0);
  refract_mask_v valid = o->status != (refract_mask_v)(2);
  refract_mask_v use = (REFRACT_FILM_ABSORBING ? valid : refracted) & coated;
  o->reflectance_s = use ? rs : o->reflectance_s;
  o->reflectance_p = use ? rp : o->reflectance_p;
  o->reflectance = use ? REFRACT_R(0.5) * (rs + rp) : o->reflectance;
  o->transmittance_s = refracted ? (coated ? ts : REFRACT_R(1) - o->reflectance_s) : REFRACT_R(0);
  o->transmittance_p = refracted ? (coated ? tp : REFRACT_R(1) - o->reflectance_p) : REFRACT_R(0);
}
