// refract: Heckbert's method [Heckbert-Hanrahan 84], as derived in Heckbert's note "Derivation of
// Refraction Formulas" (docs/numerics.md: where the printed algebra loses accuracy, and why the
// stable form is written as it is).
// Inputs: I towards the surface, N the normal on I's side (I·N <= 0; the batch kernel flips N for
// rays leaving the surface), both unit for the textbook form (the note's assumption), of any
// non-zero finite length for the stable form; eta_i, eta_t the indices on the incident and transmitted sides,
// eta = eta_i/eta_t. Returns, per lane, whether the ray is totally internally reflected. *t is
// always written: the unit transmitted direction  T = eta I + (eta c1 - c2) N  where the mask is
// clear, the zero vector (+0, +0, +0) where it is set.
// Each form is four functions: <form>_index_terms(eta_i, eta_t), what it takes from the indices
// alone; <form>_with_terms(i, n, terms, t), the rest, per ray; <form>_with_incidence(i, n, g,
// terms, t), the same given g, the geometry of I on N (vec3.cl; the textbook forms ignore
// it), so that the batch kernel computes the geometry once for T, R and the Fresnel cosine; and
// <form>(i, n, eta_i, eta_t, t), all in one (refract_types.h, REFRACT_INDEX_TERMS, says why the
// index terms are apart).

// The note's algebra, as printed (docs/numerics.md, "Heckbert"): c2 = sqrt(1 - eta^2 (1 - c1^2)).
// Loses c1 once c1^2 < ulp (grazing) and cancels in eta c1 - c2 when eta ~ 1.
#define REFRACT_HECKBERT_TEXTBOOK_TERMS(X) X(real, eta)
REFRACT_INDEX_TERMS(refract_heckbert_textbook, REFRACT_HECKBERT_TEXTBOOK_TERMS)

REFRACT_INLINE REFRACT_FN(refract_heckbert_textbook_terms)
    REFRACT_FN(refract_heckbert_textbook_index_terms)(refract_real_v eta_i, refract_real_v eta_t) {
  REFRACT_INDEX_PAIR_FOR_DIVISION(eta_i, eta_t);
  REFRACT_FN(refract_heckbert_textbook_terms) k;
  k.eta = REFRACT_DIV(eta_i, eta_t);
  return k;
}

REFRACT_INLINE refract_mask_v REFRACT_FN(refract_heckbert_textbook_with_terms)(
    refract_vec3_v i, refract_vec3_v n, REFRACT_FN(refract_heckbert_textbook_terms) k,
    refract_vec3_v* t) {
  refract_real_v eta = k.eta;
  refract_real_v c1 = -REFRACT_FN(refract_dot3)(i, n);
  refract_real_v cos2_theta_t = REFRACT_R(1) - eta * eta * (REFRACT_R(1) - c1 * c1);
  refract_mask_v total_internal_reflection = !(cos2_theta_t >= REFRACT_R(0));
  refract_real_v c2 = REFRACT_SQRT(fmax(cos2_theta_t, REFRACT_R(0)));
  refract_vec3_v refracted =
      REFRACT_FN(refract_fma3)(n, eta * c1 - c2, REFRACT_FN(refract_scale3)(i, eta));
  *t = REFRACT_FN(refract_zero_where3)(refracted, total_internal_reflection);
  return total_internal_reflection;
}

REFRACT_INCIDENCE_IGNORED(refract_heckbert_textbook)

REFRACT_INLINE refract_mask_v REFRACT_FN(refract_heckbert_textbook)(refract_vec3_v i, refract_vec3_v n,
                                                            refract_real_v eta_i,
                                                            refract_real_v eta_t,
                                                            refract_vec3_v* t) {
  return REFRACT_FN(refract_heckbert_textbook_with_terms)(
      i, n, REFRACT_FN(refract_heckbert_textbook_index_terms)(eta_i, eta_t), t);
}

// Stable form. I and N of any non-zero finite length (docs/numerics.md, "Heckbert", "The
// geometry of incidence"); the geometry (N_hat, c1, the tangential part of I_hat and
// sin^2 theta1, accurate relative to themselves where eta > 1) from refract_incidence_turned
// (vec3.cl).
//  - cos^2(theta_t) from the better of two forms, per ray: for a ray leaving a denser medium
//    (eta > 1), 1 - eta^2 sin^2(theta1) where theta1 < 45 degrees (c1^2 > 1/2; either form is
//    accurate near 45 degrees, and the test needs no sin^2): there c1's absolute error, amplified
//    by eta^2, would dominate once eta >> 1 (near normal incidence); (eta c1)^2 + (1 - eta^2) with
//    one fma elsewhere, at grazing (where sin^2 theta1 rounds c1 away) and for every ray into a
//    medium at least as dense (eta <= 1: nothing amplifies c1's error there, c2 >= eta c1, and a
//    lane set of such rays needs neither the choice nor the floors). 1 - eta^2 is formed from the
//    indices: eta_t - eta_i is exact when they are within a factor 2 (Sterbenz), so thin layers of
//    air keep their index step.
//  - T = eta (I_hat + c1 N_hat) - c2 N_hat, i.e. the note's eta I + (eta c1 - c2) N with the
//    tangential part taken whole: no cancellation anywhere, and |T|^2 = eta^2 sin^2 + c2^2 = 1 to a
//    few u because both come from the same sin^2.
//  - eta_i == eta_t returns I unchanged where it is unit within rounding, else I_hat.
//  For absurd ratios (eta sin theta1 beyond the largest finite value) cos^2 theta_t is -inf and
//  the ray is reported as totally reflected, never as NaN; at exact normal incidence (I x N = 0)
//  it is refracted, T = -N_hat.
#define REFRACT_HECKBERT_STABLE_TERMS(X) X(real, eta) X(real, one_minus_eta2) X(mask, same_index) \
  X(mask, denser)
REFRACT_INDEX_TERMS(refract_heckbert_stable, REFRACT_HECKBERT_STABLE_TERMS)

REFRACT_INLINE REFRACT_FN(refract_heckbert_stable_terms)
    REFRACT_FN(refract_heckbert_stable_index_terms)(refract_real_v eta_i, refract_real_v eta_t) {
  REFRACT_INDEX_PAIR_FOR_DIVISION(eta_i, eta_t);
  REFRACT_FN(refract_heckbert_stable_terms) k;
  k.eta = REFRACT_DIV(eta_i, eta_t);
  k.one_minus_eta2 = REFRACT_DIV(eta_t - eta_i, eta_t) * (REFRACT_R(1) + k.eta);
  k.same_index = eta_i == eta_t;
  // The ray enters a medium at least as dense: the geometry may take the cheaper tangential
  // part (vec3.cl, refract_incidence_turned).
  k.denser = eta_i <= eta_t;
  return k;
}

// The per-ray part given the geometry of incidence g (vec3.cl, refract_incidence_turned): the
// batch kernel computes g once for the formula, R and the Fresnel cosine.
REFRACT_INLINE refract_mask_v REFRACT_FN(refract_heckbert_stable_with_incidence)(
    refract_vec3_v i, refract_vec3_v n, REFRACT_FN(refract_incidence) g,
    REFRACT_FN(refract_heckbert_stable_terms) k, refract_vec3_v* t) {
  // eta sin(theta1) as a vector, T's tangential part: its square, not eta^2 times sin^2, so that
  // no subnormal sin^2 loses bits at absurd ratios.
  refract_vec3_v eta_tangential = REFRACT_FN(refract_scale3)(g.tangential, k.eta);
  refract_real_v eta_c1 = k.eta * g.cos1;
  refract_real_v c2;
  refract_mask_v total_internal_reflection;
  if (refract_all_v(g.denser)) {
    // Every lane into a medium at least as dense (eta <= 1): cos^2 theta_t = (eta c1)^2 +
    // (1 - eta^2) >= 1 - eta^2 >= 0, so no lane is totally reflected (the test is for NaN input),
    // and c1's absolute error of a few u moves c2 by at most eta times that (c2 >= eta c1): the
    // fma form is accurate at every angle, and needs neither the choice below nor its floors.
    refract_real_v cos2_theta_t = fma(eta_c1, eta_c1, k.one_minus_eta2);
    total_internal_reflection = !(cos2_theta_t >= REFRACT_R(0));
    c2 = REFRACT_SQRT(cos2_theta_t);
  } else {
    // The lanes into a denser medium as above (the same bits whatever their neighbours), the
    // others by the better of the two forms.
    refract_real_v cos2_theta_t =
        ((g.cos1 * g.cos1 > REFRACT_R(0.5)) & !g.denser)
            ? REFRACT_R(1) - REFRACT_FN(refract_dot3_fused)(eta_tangential, eta_tangential)
            : fma(eta_c1, eta_c1, k.one_minus_eta2);
    total_internal_reflection = !(cos2_theta_t >= REFRACT_R(0));
    // c2 at least 8 epsilon: at the critical angle (cos^2 within rounding of 0) the tangential
    // part's own rounding (~u off the surface) must not carry T to the wrong side; the floor
    // moves T by at most 8 epsilon there, and nowhere else (outside the TIR band c2 > 8 sqrt(u);
    // into a denser medium c2 >= sqrt(1 - eta^2), sqrt(epsilon) at the least, unless eta = 1,
    // where T is I).
    c2 = fmax(REFRACT_SQRT(fmax(cos2_theta_t, REFRACT_R(0))), REFRACT_R(8) * REFRACT_REAL_EPSILON);
  }
  refract_vec3_v refracted = REFRACT_FN(refract_fma3)(g.normal, -c2, eta_tangential);
  *t = REFRACT_FN(refract_zero_where3)(
      REFRACT_FN(refract_unchanged_where)(refracted, i, g, k.same_index),
      total_internal_reflection);
  return total_internal_reflection;
}

REFRACT_WITH_TERMS_FROM_INCIDENCE(refract_heckbert_stable)

REFRACT_INLINE refract_mask_v REFRACT_FN(refract_heckbert_stable)(refract_vec3_v i, refract_vec3_v n,
                                                          refract_real_v eta_i,
                                                          refract_real_v eta_t, refract_vec3_v* t) {
  return REFRACT_FN(refract_heckbert_stable_with_terms)(
      i, n, REFRACT_FN(refract_heckbert_stable_index_terms)(eta_i, eta_t), t);
}
