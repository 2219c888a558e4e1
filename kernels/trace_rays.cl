// refract: one lane set of rays through the interface: validation, two-sided orientation, the
// formula chosen by REFRACT_METHOD_NAME, reflection, and the optional effects. Conventions as in
// trace.cl. Build options (all chosen by the host from the effects a scene needs; compile-time
// constants, so the `if`s on them leave only this build's arithmetic):
//   REFRACT_METHOD_NAME    refract_<heckbert|whitted|other>_<textbook|stable> (the formula files)
//   REFRACT_ANY_LENGTH     1 where the formula takes I and N of any non-zero length (Whitted's
//                          method, every stable form): R, the Fresnel cosine and cos(theta_t)
//                          come from the normalised geometry (vec3.cl, refract_incidence_of)
//   REFRACT_NO_TIR         1 where the scene cannot totally reflect any ray: no TIR test at all
//   REFRACT_TIR_POLICY     T under total internal reflection: 1 the zero vector, 2 reflect (T = R)
//   REFRACT_FRESNEL        0 none, 1 Schlick, 2 exact dielectric
#define REFRACT_TIR_ZERO 1
#define REFRACT_TIR_REFLECT 2
#define REFRACT_FRESNEL_NONE 0
#define REFRACT_FRESNEL_SCHLICK 1

// One member per output of the table (outputs.h), in its order: directions as refract_vec3_v, the
// status as refract_mask_v, scalars as refract_real_v.
#define REFRACT_RESULT_VECTOR refract_vec3_v
#define REFRACT_RESULT_BYTE refract_mask_v
#define REFRACT_RESULT_SCALAR refract_real_v
#define REFRACT_RESULT_MEMBER(name, NAME, KIND, DEFAULT) REFRACT_RESULT_##KIND name;
typedef struct {
  REFRACT_OUTPUTS(REFRACT_RESULT_MEMBER)
} REFRACT_FN(ray_result);

// The formula's own names: REFRACT_METHOD(_terms) is e.g. refract_heckbert_stable_terms_x16.
#undef REFRACT_METHOD
#define REFRACT_METHOD(suffix) REFRACT_FN(REFRACT_PASTE(REFRACT_METHOD_NAME, suffix))

// eta1: index on the side N points into; eta2: the other side (per lane). `invalid` marks lanes
// already known to be invalid (e.g. an interface index out of range). Where `shared_indices` (a
// compile-time constant) is set, every lane has the same eta1 and eta2, and `terms_entering` and
// `terms_leaving` hold the formula's index terms for (eta1, eta2) and (eta2, eta1): each lane
// takes the one of its side, and no index is divided per ray. Otherwise they are not read.
REFRACT_INLINE REFRACT_FN(ray_result)
    REFRACT_FN(trace_rays)(refract_vec3_v i, refract_vec3_v n, refract_real_v eta1,
                           refract_real_v eta2, refract_mask_v invalid, int shared_indices,
                           REFRACT_METHOD(_terms) terms_entering,
                           REFRACT_METHOD(_terms) terms_leaving) {
  REFRACT_FN(ray_result) o;
  invalid |= REFRACT_FN(refract_invalid3)(i) | REFRACT_FN(refract_invalid3)(n);
  // A ray leaving medium 2 sees the surface from the other side (the one rule, orientation.h),
  // decided from the exact sign of I·N for the values given, not from a rounded dot product
  // (vec3.cl, refract_dot3_positive). Where the geometry is normalised, its |I|^2 and |N|^2 bound
  // the rounded dot product's error (|I_x N_x| + ... <= |I||N| <= (|I|^2 + |N|^2)/2): the same
  // decision, with the products' magnitudes left out. (The sum unhalved, a valid bound too, makes
  // Whitted's textbook kernel about 1.25x slower at 2^24, for no known reason: keep the half.)
  refract_mask_v leaving =
      REFRACT_ANY_LENGTH ? REFRACT_FN(refract_dot3_positive_within)(
                               i, n,
                               REFRACT_R(0.5) * (REFRACT_FN(refract_dot3_fused)(i, i) +
                                                 REFRACT_FN(refract_dot3_fused)(n, n)))
                         : REFRACT_FN(refract_dot3_positive)(i, n);
  refract_vec3_v n_oriented = REFRACT_FN(refract_select3)(n, REFRACT_FN(refract_neg3)(n), leaving);
  refract_real_v eta_i = leaving ? eta2 : eta1;
  refract_real_v eta_t = leaving ? eta1 : eta2;
  refract_vec3_v zero =
      REFRACT_FN(refract_make_vec3)((refract_real_v)(0), (refract_real_v)(0), (refract_real_v)(0));
  refract_vec3_v refracted;
  REFRACT_METHOD(_terms)
  terms = shared_indices ? REFRACT_METHOD(_select_terms)(terms_entering, terms_leaving, leaving)
                         : REFRACT_METHOD(_index_terms)(eta_i, eta_t);
  // Unit I and N (the textbook forms' assumption) or the normalised geometry, computed once for
  // the formula, R and the Fresnel cosine.
  REFRACT_FN(refract_incidence) g;
  refract_mask_v total_internal_reflection;
  if (REFRACT_ANY_LENGTH) {
    // Of N as given, turned to I's side (refract_incidence_turned): the squares of I and N and
    // their dot product are then those the side test computes (one copy). Rays into a medium at
    // least as dense (eta_i <= eta_t, as the formulas' `denser` term) take the cancelling
    // tangential part: the comparison itself is the mask, which the lane set's reductions test
    // as one mask test (the terms' mask, blended by side, took a shuffle tree each).
    g = REFRACT_FN(refract_incidence_turned)(i, n, leaving, eta_i <= eta_t);
    total_internal_reflection =
        REFRACT_METHOD(_with_incidence)(i, n_oriented, g, terms, &refracted);
  } else {
    total_internal_reflection = REFRACT_METHOD(_with_terms)(i, n_oriented, terms, &refracted);
  }
  // Proved impossible by the effect analysis for every ray the scene allows.
  if (REFRACT_NO_TIR) total_internal_reflection = (refract_mask_v)(0);
  refract_vec3_v unit_normal = REFRACT_ANY_LENGTH ? g.normal : n_oriented;
  refract_vec3_v reflected = REFRACT_ANY_LENGTH
                                 ? REFRACT_FN(refract_fma3)(g.normal, g.cos1, g.tangential)
                                 : REFRACT_FN(refract_reflect)(i, n_oriented);
  refract_mask_v no_t = total_internal_reflection | invalid;

  if (REFRACT_TIR_POLICY == REFRACT_TIR_REFLECT)
    o.transmitted = REFRACT_FN(refract_select3)(
        REFRACT_FN(refract_select3)(refracted, reflected, total_internal_reflection), zero,
        invalid);
  else
    o.transmitted = REFRACT_FN(refract_select3)(refracted, zero, no_t);
  o.reflected = REFRACT_FN(refract_select3)(reflected, zero, invalid);
  o.status = invalid ? (refract_mask_v)(2)
                     : (total_internal_reflection ? (refract_mask_v)(1) : (refract_mask_v)(0));
  // The ratio and Fresnel's products from the indices scaled by one power of two (vec3.cl,
  // refract_index_pair_scale): the same bits in the normal range, and neither overflow, lost bits
  // nor a flushed relaxed reciprocal at the ends of it. Taken from eta1 and eta2, before the side's
  // choice, so that shared indices give one scale for the whole batch.
  refract_real_v index_scale = REFRACT_FN(refract_index_pair_scale)(eta1, eta2);
  refract_real_v scaled_i = eta_i * index_scale, scaled_t = eta_t * index_scale;
  o.eta = invalid ? REFRACT_R(0) : REFRACT_DIV(scaled_i, scaled_t);
  // cos(theta_t) of the unit T, clamped to [0, 1] against rounding.
  o.cos_theta_t =
      no_t ? REFRACT_R(0)
           : clamp(-REFRACT_FN(refract_dot3)(refracted, unit_normal), REFRACT_R(0), REFRACT_R(1));

  if (REFRACT_FRESNEL != REFRACT_FRESNEL_NONE) {
    refract_real_v cos_i = REFRACT_ANY_LENGTH ? g.cos1 : -REFRACT_FN(refract_dot3)(i, n_oriented);
    cos_i = clamp(cos_i, REFRACT_R(0), REFRACT_R(1));
    if (REFRACT_FRESNEL == REFRACT_FRESNEL_SCHLICK) {
      o.reflectance =
          REFRACT_FN(refract_fresnel_schlick)(cos_i, o.cos_theta_t, scaled_i, scaled_t);
      o.reflectance_s = o.reflectance_p = o.reflectance;
    } else {
      REFRACT_FN(refract_fresnel_dielectric)(cos_i, o.cos_theta_t, scaled_i, scaled_t,
                                             &o.reflectance_s, &o.reflectance_p);
      o.reflectance = REFRACT_R(0.5) * (o.reflectance_s + o.reflectance_p);
    }
    o.reflectance = total_internal_reflection ? REFRACT_R(1) : o.reflectance;
    o.reflectance_s = total_internal_reflection ? REFRACT_R(1) : o.reflectance_s;
    o.reflectance_p = total_internal_reflection ? REFRACT_R(1) : o.reflectance_p;
    o.reflectance = invalid ? REFRACT_R(0) : o.reflectance;
    o.reflectance_s = invalid ? REFRACT_R(0) : o.reflectance_s;
    o.reflectance_p = invalid ? REFRACT_R(0) : o.reflectance_p;
  }
  return o;
}
