// refract: the effects of effects.h that change a lane set's result, each as one gather and one
// apply, compiled once per lane set: the one-ray path of trace.cl calls lane set 1's (slot 0), the
// lane-set path REFRACT_RAYS_PER_ITEM's, so both paths apply an effect through the same code. A
// gather puts one ray's values (effect_tables.cl, the batch's per-ray inputs) into slot j of the
// lane set; an apply loads the slots into lanes and changes the result (effects.cl,
// polarisation.cl). In the program only where an effect of the build reads the effect table or
// REFRACT_POLARISATION is set, after effect_tables.cl (batch_program_source).
//
// A slot's mask is the lane set's own: 1 for one lane (a scalar comparison's true, which
// effects.cl's bit operations on one lane expect), -1 for vector lanes. polarisation.cl's
// amplitudes take -1 in every lane set (REFRACT_AMPLITUDE_MASK).
#undef REFRACT_SLOT_TRUE
#undef REFRACT_AMPLITUDE_MASK
#if REFRACT_LANES == 1
#define REFRACT_SLOT_TRUE 1
#define REFRACT_AMPLITUDE_MASK(m) (-(m))
#else
#define REFRACT_SLOT_TRUE -1
#define REFRACT_AMPLITUDE_MASK(m) (m)
#endif

#if REFRACT_READS_EFFECT_TABLE
// One lane set's per-ray values of the effects that read the effect table.
typedef struct {
  refract_real metal_n[REFRACT_LANES], metal_k[REFRACT_LANES];
  refract_real alpha_outside[REFRACT_LANES], alpha_inside[REFRACT_LANES], path[REFRACT_LANES];
  int metal[REFRACT_LANES], bad[REFRACT_LANES], coated[REFRACT_LANES];
  refract_real film_rs[REFRACT_LANES], film_rp[REFRACT_LANES], film_ts[REFRACT_LANES],
      film_tp[REFRACT_LANES];
#if REFRACT_POLARISATION
  refract_film films[REFRACT_LANES];  // the coating's amplitudes, for the Stokes vectors
#endif
} REFRACT_FN(effect_lanes);

// ---- conductor ----
REFRACT_INLINE void REFRACT_FN(gather_conductor)(REFRACT_FN(effect_lanes) * g, int j,
                                                 refract_ray_effects fx) {
  g->metal_n[j] = fx.metal_n;
  g->metal_k[j] = fx.metal_k;
  g->metal[j] = fx.conductor ? REFRACT_SLOT_TRUE : 0;
}
REFRACT_INLINE void REFRACT_FN(apply_conductor_lanes)(REFRACT_FN(ray_result) * o,
                                                      const REFRACT_FN(effect_lanes) * g,
                                                      refract_vec3_v i, refract_vec3_v n,
                                                      refract_real_v eta1) {
  REFRACT_FN(apply_conductor)(o, i, n, eta1, refract_vload_v(0, g->metal_n),
                              refract_vload_v(0, g->metal_k),
                              refract_int_mask_v(refract_vload_v(0, g->metal)));
}

// ---- absorption ----
REFRACT_INLINE void REFRACT_FN(gather_absorption)(REFRACT_FN(effect_lanes) * g, int j,
                                                  refract_ray_effects fx,
                                                  refract_real path_length) {
  g->alpha_outside[j] = fx.alpha_outside;
  g->alpha_inside[j] = fx.alpha_inside;
  g->path[j] = path_length;
}
REFRACT_INLINE void REFRACT_FN(apply_absorption_lanes)(REFRACT_FN(ray_result) * o,
                                                       const REFRACT_FN(effect_lanes) * g,
                                                       refract_vec3_v i, refract_vec3_v n) {
  REFRACT_FN(apply_absorption)(o, i, n, refract_vload_v(0, g->alpha_outside),
                               refract_vload_v(0, g->alpha_inside), refract_vload_v(0, g->path));
}

// ---- film: the coating one ray at a time (its layers differ from interface to interface) ----
REFRACT_INLINE void REFRACT_FN(gather_film)(REFRACT_FN(effect_lanes) * g, int j,
                                            refract_ray_effects fx, refract_vec3_x1 i,
                                            refract_vec3_x1 n, refract_real eta1,
                                            refract_real eta2,
                                            __global const refract_real* effect_table) {
  g->coated[j] = fx.film_layers > 0u ? REFRACT_SLOT_TRUE : 0;
  if (REFRACT_FILM) {
    refract_film f = ray_film(i, n, eta1, eta2, fx, effect_table);
    g->film_rs[j] = f.rs;
    g->film_rp[j] = f.rp;
    g->film_ts[j] = f.ts;
    g->film_tp[j] = f.tp;
#if REFRACT_POLARISATION
    g->films[j] = f;
#endif
  }
}
REFRACT_INLINE void REFRACT_FN(apply_film_lanes)(REFRACT_FN(ray_result) * o,
                                                 const REFRACT_FN(effect_lanes) * g) {
  REFRACT_FN(apply_film)(o, refract_vload_v(0, g->film_rs), refract_vload_v(0, g->film_rp),
                         refract_vload_v(0, g->film_ts), refract_vload_v(0, g->film_tp),
                         refract_int_mask_v(refract_vload_v(0, g->coated)));
}

// Ray k's values of every effect the build has into slot j; eta1, eta2 are the ray's indices.
REFRACT_INLINE void REFRACT_FN(gather_effects)(REFRACT_FN(effect_lanes) * g, int j, ulong k,
                                               __global const int* interface_index,
                                               __global const scalar_t* wavelength,
                                               __global const scalar_t* path_length,
                                               __global const vec_store_t* incident,
                                               __global const vec_store_t* normal,
                                               ulong plane_stride, refract_real eta1,
                                               refract_real eta2,
                                               __global const refract_real* effect_table,
                                               uint interface_count) {
  refract_ray_effects fx =
      ray_effects(k, interface_index, wavelength, effect_table, interface_count);
  g->bad[j] = fx.bad ? REFRACT_SLOT_TRUE : 0;
  REFRACT_FN(gather_conductor)(g, j, fx);
  REFRACT_FN(gather_absorption)(g, j, fx,
                                REFRACT_ABSORPTION ? (refract_real)path_length[k] : REFRACT_R(0));
  REFRACT_FN(gather_film)(g, j, fx, load_rays_x1(incident, k, plane_stride),
                          load_rays_x1(normal, k, plane_stride), eta1, eta2, effect_table);
}

// Every effect the build has, in their order: a conductor, the coating, absorption (which reads
// the status the first two leave).
REFRACT_INLINE void REFRACT_FN(apply_effects)(REFRACT_FN(ray_result) * o,
                                              const REFRACT_FN(effect_lanes) * g,
                                              refract_vec3_v i, refract_vec3_v n,
                                              refract_real_v eta1) {
  if (REFRACT_CONDUCTOR) REFRACT_FN(apply_conductor_lanes)(o, g, i, n, eta1);
  if (REFRACT_FILM) REFRACT_FN(apply_film_lanes)(o, g);
  if (REFRACT_ABSORPTION) REFRACT_FN(apply_absorption_lanes)(o, g, i, n);
}
#endif

#if REFRACT_POLARISATION
// ---- polarisation: the incident Stokes vectors, gathered ray by ray like the effects ----
typedef struct {
  refract_real s0[REFRACT_LANES], s1[REFRACT_LANES], s2[REFRACT_LANES], s3[REFRACT_LANES];
} REFRACT_FN(stokes_lanes);

REFRACT_INLINE void REFRACT_FN(gather_stokes)(REFRACT_FN(stokes_lanes) * s, int j, ulong k,
                                              __global const scalar_t* stokes_s0,
                                              __global const scalar_t* stokes_s1,
                                              __global const scalar_t* stokes_s2,
                                              __global const scalar_t* stokes_s3) {
  s->s0[j] = (refract_real)stokes_s0[k];
  s->s1[j] = (refract_real)stokes_s1[k];
  s->s2[j] = (refract_real)stokes_s2[k];
  s->s3[j] = (refract_real)stokes_s3[k];
}

// The interface's amplitudes where an effect replaces the bare dielectric's (a conductor, a
// coating), then the Stokes vectors of R and T.
REFRACT_INLINE void REFRACT_FN(apply_polarisation_lanes)(
    REFRACT_FN(ray_result) * o, const REFRACT_FN(stokes_lanes) * s,
#if REFRACT_READS_EFFECT_TABLE
    const REFRACT_FN(effect_lanes) * g,
#endif
    refract_vec3_v i, refract_vec3_v n, refract_real_v eta1, refract_real_v eta2) {
  REFRACT_FN(interface_amplitudes) own = REFRACT_FN(bare_amplitudes)();
#if REFRACT_READS_EFFECT_TABLE
  own.metal = REFRACT_AMPLITUDE_MASK(refract_int_mask_v(refract_vload_v(0, g->metal)));
  own.metal_n = refract_vload_v(0, g->metal_n);
  own.metal_k = refract_vload_v(0, g->metal_k);
  if (REFRACT_FILM) {
    refract_real rs_re[REFRACT_LANES], rs_im[REFRACT_LANES], rp_re[REFRACT_LANES],
        rp_im[REFRACT_LANES], tx_re[REFRACT_LANES], tx_im[REFRACT_LANES];
    for (int j = 0; j < REFRACT_LANES; ++j) {
      rs_re[j] = g->films[j].rs_re;
      rs_im[j] = g->films[j].rs_im;
      rp_re[j] = g->films[j].rp_re;
      rp_im[j] = g->films[j].rp_im;
      tx_re[j] = g->films[j].tx_re;
      tx_im[j] = g->films[j].tx_im;
    }
    own.coated = REFRACT_AMPLITUDE_MASK(refract_int_mask_v(refract_vload_v(0, g->coated)));
    own.rs_re = refract_vload_v(0, rs_re);
    own.rs_im = refract_vload_v(0, rs_im);
    own.rp_re = refract_vload_v(0, rp_re);
    own.rp_im = refract_vload_v(0, rp_im);
    own.ts2 = refract_vload_v(0, g->film_ts);
    own.tp2 = refract_vload_v(0, g->film_tp);
    own.tx_re = refract_vload_v(0, tx_re);
    own.tx_im = refract_vload_v(0, tx_im);
  }
#endif
  REFRACT_FN(apply_polarisation)(o, i, n, eta1, eta2, refract_vload_v(0, s->s0),
                                 refract_vload_v(0, s->s1), refract_vload_v(0, s->s2),
                                 refract_vload_v(0, s->s3), own);
}
#endif
