// refract: the batch kernel, one launch per batch of rays (launched by src/engine/launch.cpp).
//
// Every ray: I (towards the surface), N (unit normal pointing into medium 1, index eta1),
// medium 2 (index eta2) on the other side. Rays with I·N > 0 leave medium 2: N is flipped and the
// indices swapped (orientation.h), so T always lies on the far side from where I came and R on the
// same side. Outputs (the table REFRACT_OUTPUTS of outputs.h): T (unit, or zero under total
// internal reflection or invalid input), R (unit, or zero for invalid input), status (0 refracted,
// 1 total internal reflection, 2 invalid input), and, where asked for, Fresnel reflectances, the
// ratio eta = eta_i/eta_t each ray saw, cos(theta_t).
//
// The program is put together by the host from the pieces this build needs (batch_program_source,
// src/engine/kernel_source.cpp), in this order:
//   types/refract_types.h, orientation.h, outputs.h, effects.h, layouts/vector_io.cl
//   the lane sets 1 (one ray: the tail) and REFRACT_RAYS_PER_ITEM (unless 1), each: types/lanes.h,
//     types/vec3.cl, layouts/octahedral.cl, formulas/*.cl, trace_rays.cl, the layout's file
//     (layouts/<layout>.cl, from layout_table), outputs.cl
//   indices.cl, this file (REFRACT_LANES is then REFRACT_RAYS_PER_ITEM: refract_real_v,
//     refract_vec3_v and REFRACT_FN() name the work-item's lanes, the _x1 names one ray).
// The layout is the file chosen, compiled once per lane set like the formulas (its macros are the
// same each time, its functions those of the set's lane count); every layout file defines:
//   vec_store_t, scalar_t     element types of a direction buffer and of a per-ray scalar buffer
//   convert_scalar_v(x)       refract_real_v -> the lanes of scalar_t
//   RAY_ELEMENTS              elements of a direction buffer from one ray to the next
//   REFRACT_LAYOUT_ALIGNED(plane_stride)  whether 64-byte aligned buffers keep every wide store
//                             on whole 64-byte lines (a condition of the aligned and streaming
//                             stores)
//   REFRACT_LAYOUT_PLANES     how many regions plane_stride elements apart hold a ray (3 for
//                             planar, 1 for the others): the regions the prefetch below reaches
//   REFRACT_FN(load_rays)(p, first, plane_stride),
//   REFRACT_FN(store_rays)(p, first, plane_stride, v, store_kind)
//                             rays first .. first + REFRACT_LANES - 1 of a direction buffer
// Build options (KernelConfig::build_options, src/engine/kernel_config.cpp), one per concept, each
// always defined. They are compile-time constants: an `if` on one compiles only the branch this
// build takes (Clang drops the other before optimising), so the kernels need no #if for them.
//   REFRACT_RAYS_PER_ITEM  1, or 4, 8, 16 consecutive rays in the SIMD lanes of one work-item
//   REFRACT_OUTPUT_MASK    the outputs written (outputs.cl): the others are neither computed nor
//                          written, and their buffers may be NULL
//   REFRACT_INDICES, REFRACT_PER_RAY_INTERFACE  where the indices come from (indices.cl)
//   REFRACT_METHOD_NAME, REFRACT_ANY_LENGTH, REFRACT_NO_TIR, REFRACT_TIR_POLICY,
//   REFRACT_FRESNEL        the formula and the effects (trace_rays.cl)
//   REFRACT_CONDUCTOR, REFRACT_ABSORPTION, REFRACT_EFFECT_WAVELENGTH, REFRACT_FILM,
//   REFRACT_FILM_ABSORBING, REFRACT_POLARISATION  the effects of the table in effects.h, one
//                          macro per row (effect_tables.cl and effects.cl are in the program only
//                          where an effect that reads the effect table is set; polarisation.cl
//                          only with REFRACT_POLARISATION, here under #if, so a program without it
//                          has none of its code)
//   REFRACT_FAST, REFRACT_COMPUTE_DOUBLE, REFRACT_STORAGE_DOUBLE  the precision tier
//                          (refract_types.h)
//   REFRACT_PREFETCH_RAYS  how many rays ahead of its own a work-item prefetches I and N
//                          (KernelConfig::prefetch_rays; 0: no prefetch)
//   REFRACT_CONTIGUOUS_WALK  each work-item walks a contiguous share of `walk` rays, a lane set
//                          a step (KernelConfig::contiguous_walk; 0: one lane set per work-item)
// Argument walk: the rays of each work-item's share under REFRACT_CONTIGUOUS_WALK (whole lane
// sets; the host launches one work-group per compute unit), unread otherwise.
// Argument stream_outputs (set per launch, TraceOptions::streaming): 8- and 16-ray work-items
// write their outputs with streaming stores where every output is 64-byte aligned (and with
// ordinary whole-vector stores there otherwise; vector_io.cl, REFRACT_STORE_*).

// REFRACT_READS_EFFECT_TABLE (effects.h): whether an effect of this build reads the interfaces'
// effect table (a conductor, absorption, a film): then effect_tables.cl and effects.cl are part of
// the program (batch_program_source), and nothing of them otherwise.

// Whether every ray sees the kernel's eta1 and eta2 (one interface, no dispersion): then the
// formula's index terms are computed from the arguments, once for each side of the surface (work
// the compiler hoists out of PoCL's loop over the work-items), not per ray.
#define REFRACT_SHARED_INDICES (REFRACT_INDICES == REFRACT_INDICES_ARGUMENTS)

// The lines that hold rays first .. first + REFRACT_LANES - 1 of a direction buffer, into the
// cache, for a work-item REFRACT_PREFETCH_RAYS rays behind: on the CPU the hardware prefetchers
// alone left ~10 % of the memory bandwidth unused at 2^24 rays, and more where a work-item has
// more arithmetic to do (the stable forms), because fewer work-items' loads are then in flight at
// once (docs/benchmark.md, "Software prefetch"). Clang's builtin is a hint that never faults; the
// kernel prefetches only rays of the batch all the same (devices other than the CPU get 0).
REFRACT_INLINE void prefetch_rays(__global const vec_store_t* p, ulong first, ulong plane_stride) {
#if defined(__clang__)
  const int bytes = REFRACT_LANES * RAY_ELEMENTS * (int)sizeof(vec_store_t);
  for (int plane = 0; plane < REFRACT_LAYOUT_PLANES; ++plane)
    for (int b = 0; b < bytes; b += 64)
      __builtin_prefetch((__global const char*)(p + plane * plane_stride + RAY_ELEMENTS * first) + b,
                         0, 3);
#endif
}

// One ray: indices, load, trace, store. The whole of a one-ray build, and the tail of the others
// (which never streams).
REFRACT_INLINE void trace_ray_x1(REFRACT_INPUT_PARAMS __global const refract_real* interfaces,
                         uint interface_count, __global const refract_real* effect_table,
                         ulong plane_stride, refract_real eta1, refract_real eta2,
                         REFRACT_OUTPUT_PARAMS ulong k) {
  refract_real e1, e2;
  int bad = ray_indices(k, interface_index, wavelength, interfaces, interface_count, eta1, eta2,
                        &e1, &e2);
#if REFRACT_READS_EFFECT_TABLE
  // The interface's effects (effect_tables.cl, effects.cl): a wavelength outside their table
  // makes the ray invalid before it is traced.
  refract_ray_effects fx =
      ray_effects(k, interface_index, wavelength, effect_table, interface_count);
  bad |= fx.bad;
  refract_vec3_x1 i = load_rays_x1(incident, k, plane_stride);
  refract_vec3_x1 n = load_rays_x1(normal, k, plane_stride);
  ray_result_x1 o =
      trace_rays_x1(i, n, e1, e2, bad, REFRACT_SHARED_INDICES,
                    REFRACT_PASTE(REFRACT_METHOD_NAME, _index_terms_x1)(eta1, eta2),
                    REFRACT_PASTE(REFRACT_METHOD_NAME, _index_terms_x1)(eta2, eta1));
  if (REFRACT_CONDUCTOR)
    apply_conductor_x1(&o, i, n, e1, fx.metal_n, fx.metal_k, fx.conductor);
  refract_film f;
  if (REFRACT_FILM) {
    f = ray_film(i, n, e1, e2, fx, effect_table);
    apply_film_x1(&o, f.rs, f.rp, f.ts, f.tp, fx.film_layers > 0u);
  }
  if (REFRACT_ABSORPTION)
    apply_absorption_x1(&o, i, n, fx.alpha_outside, fx.alpha_inside,
                        (refract_real)path_length[k]);
#else
  ray_result_x1 o = trace_rays_x1(
      load_rays_x1(incident, k, plane_stride), load_rays_x1(normal, k, plane_stride), e1, e2, bad,
      REFRACT_SHARED_INDICES, REFRACT_PASTE(REFRACT_METHOD_NAME, _index_terms_x1)(eta1, eta2),
      REFRACT_PASTE(REFRACT_METHOD_NAME, _index_terms_x1)(eta2, eta1));
#endif
#if REFRACT_POLARISATION
  // The Stokes vectors of R and T (polarisation.cl): only in a program that has them.
  interface_amplitudes_x1 own = bare_amplitudes_x1();
#if REFRACT_READS_EFFECT_TABLE
  own.metal = fx.conductor ? -1 : 0;
  own.metal_n = fx.metal_n;
  own.metal_k = fx.metal_k;
  if (REFRACT_FILM) film_amplitudes(&own, f, fx.film_layers > 0u);
#endif
  apply_polarisation_x1(&o, load_rays_x1(incident, k, plane_stride),
                        load_rays_x1(normal, k, plane_stride), e1, e2,
                        (refract_real)stokes_s0[k], (refract_real)stokes_s1[k],
                        (refract_real)stokes_s2[k], (refract_real)stokes_s3[k], own);
#endif
  store_outputs_x1(REFRACT_OUTPUT_ARGS k, plane_stride, o, REFRACT_STORE_UNALIGNED);
}

#define REFRACT_OR_ADDRESS(name, NAME, KIND, DEFAULT) | (ulong)name

__kernel void refract_batch(REFRACT_KERNEL_BUFFER_PARAMS __global const refract_real* interfaces,
                            uint interface_count, __global const refract_real* effect_table,
                            ulong count, ulong plane_stride,
                            refract_real eta1, refract_real eta2, uint stream_outputs,
                            ulong walk) {
  // Offsets are in rays. Buffers not given are NULL with offset 0 (never dereferenced). The rays,
  // the outputs, then the inputs of the effects: the order the benchmark's figures are for.
  REFRACT_INPUTS(REFRACT_SKIP_OFFSET_IF_DEFAULT)
  REFRACT_OUTPUTS(REFRACT_SKIP_OFFSET)
  REFRACT_INPUTS(REFRACT_SKIP_OFFSET_IF_OPTIONAL)
  if (REFRACT_RAYS_PER_ITEM == 1) {
#if REFRACT_CONTIGUOUS_WALK
    const ulong walk_begin = walk * (ulong)get_global_id(0);
    const ulong walk_end = min(walk_begin + walk, count);
    for (ulong k = walk_begin; k < walk_end; ++k)
#else
    ulong k = get_global_id(0);
    if (k < count)
#endif
      trace_ray_x1(REFRACT_INPUT_ARGS interfaces, interface_count, effect_table, plane_stride,
                   eta1, eta2, REFRACT_OUTPUT_ARGS k);
  } else {
#if REFRACT_CONTIGUOUS_WALK
    // A contiguous share of `walk` rays (whole lane sets) per work-item, a lane set a step.
    const ulong walk_begin = walk * (ulong)get_global_id(0);
    const ulong walk_end = min(walk_begin + walk, count);
    for (ulong first = walk_begin; first < walk_end; first += REFRACT_RAYS_PER_ITEM) {
#else
    {
    // REFRACT_RAYS_PER_ITEM consecutive rays per work-item, one per SIMD lane.
    ulong first = REFRACT_RAYS_PER_ITEM * (ulong)get_global_id(0);
#endif
    int store_kind = REFRACT_STORE_UNALIGNED;
    if (REFRACT_RAYS_PER_ITEM >= 8) {
      // Whole-vector stores where every output starts on a 64-byte boundary, so that each wide
      // store covers whole aligned vectors; streaming ones where the host also asks for them
      // (TraceOptions::streaming). Outputs not written are NULL with offset 0 (the host passes 0
      // for them): OR-ing all the addresses tests exactly those written. The test is the same
      // for every work-item. 4 lanes store unaligned (16-byte streaming stores: slower).
      const ulong output_addresses = 0 REFRACT_OUTPUTS(REFRACT_OR_ADDRESS);
      if ((output_addresses & 63ul) == 0 && REFRACT_LAYOUT_ALIGNED(plane_stride))
        store_kind = stream_outputs != 0 ? REFRACT_STORE_STREAMING : REFRACT_STORE_ALIGNED;
    }
    if (REFRACT_PREFETCH_RAYS > 0 && first + REFRACT_PREFETCH_RAYS + REFRACT_RAYS_PER_ITEM <= count) {
      prefetch_rays(incident, first + REFRACT_PREFETCH_RAYS, plane_stride);
      prefetch_rays(normal, first + REFRACT_PREFETCH_RAYS, plane_stride);
    }
    if (first + REFRACT_RAYS_PER_ITEM <= count) {
      refract_real_v e1 = (refract_real_v)(eta1), e2 = (refract_real_v)(eta2);
      refract_mask_v bad = (refract_mask_v)(0);
      // Per-ray indices are looked up one ray at a time (a gather), then joined into lanes.
      // Written here, not as a function of indices.cl, and with the arrays in this block: the
      // code the benchmark's figures are for.
      refract_real a1[REFRACT_RAYS_PER_ITEM], a2[REFRACT_RAYS_PER_ITEM];
      int b[REFRACT_RAYS_PER_ITEM];
      if (REFRACT_INDICES != REFRACT_INDICES_ARGUMENTS) {
        for (int j = 0; j < REFRACT_RAYS_PER_ITEM; ++j)
          b[j] = ray_indices(first + j, interface_index, wavelength, interfaces, interface_count,
                             eta1, eta2, &a1[j], &a2[j]) != 0 ? -1 : 0;
        e1 = refract_vload_v(0, a1);
        e2 = refract_vload_v(0, a2);
        bad = refract_int_mask_v(refract_vload_v(0, b));
      }
#if REFRACT_READS_EFFECT_TABLE
      // The interfaces' effects, gathered ray by ray like the indices.
      refract_real metal_n[REFRACT_RAYS_PER_ITEM], metal_k[REFRACT_RAYS_PER_ITEM],
          alpha_out[REFRACT_RAYS_PER_ITEM], alpha_in[REFRACT_RAYS_PER_ITEM],
          path[REFRACT_RAYS_PER_ITEM];
      int metal[REFRACT_RAYS_PER_ITEM], fx_bad[REFRACT_RAYS_PER_ITEM],
          coated[REFRACT_RAYS_PER_ITEM];
      refract_real film_rs[REFRACT_RAYS_PER_ITEM], film_rp[REFRACT_RAYS_PER_ITEM],
          film_ts[REFRACT_RAYS_PER_ITEM], film_tp[REFRACT_RAYS_PER_ITEM];
#if REFRACT_POLARISATION
      // The coating's amplitudes, for the Stokes vectors below.
      refract_film films[REFRACT_RAYS_PER_ITEM];
#endif
      for (int j = 0; j < REFRACT_RAYS_PER_ITEM; ++j) {
        refract_ray_effects fx =
            ray_effects(first + j, interface_index, wavelength, effect_table, interface_count);
        metal_n[j] = fx.metal_n;
        metal_k[j] = fx.metal_k;
        alpha_out[j] = fx.alpha_outside;
        alpha_in[j] = fx.alpha_inside;
        metal[j] = fx.conductor ? -1 : 0;
        fx_bad[j] = fx.bad ? -1 : 0;
        path[j] = REFRACT_ABSORPTION ? (refract_real)path_length[first + j] : REFRACT_R(0);
        coated[j] = fx.film_layers > 0u ? -1 : 0;
        if (REFRACT_FILM) {
          // The coating one ray at a time (its layers differ from interface to interface).
          refract_film f = ray_film(load_rays_x1(incident, first + j, plane_stride),
                                    load_rays_x1(normal, first + j, plane_stride),
                                    REFRACT_INDICES != REFRACT_INDICES_ARGUMENTS ? a1[j] : eta1,
                                    REFRACT_INDICES != REFRACT_INDICES_ARGUMENTS ? a2[j] : eta2,
                                    fx, effect_table);
          film_rs[j] = f.rs;
          film_rp[j] = f.rp;
          film_ts[j] = f.ts;
          film_tp[j] = f.tp;
#if REFRACT_POLARISATION
          films[j] = f;
#endif
        }
      }
      bad |= refract_int_mask_v(refract_vload_v(0, fx_bad));
      refract_vec3_v i = REFRACT_FN(load_rays)(incident, first, plane_stride);
      refract_vec3_v n = REFRACT_FN(load_rays)(normal, first, plane_stride);
      REFRACT_FN(ray_result) o = REFRACT_FN(trace_rays)(
          i, n, e1, e2, bad, REFRACT_SHARED_INDICES,
          REFRACT_METHOD(_index_terms)((refract_real_v)(eta1), (refract_real_v)(eta2)),
          REFRACT_METHOD(_index_terms)((refract_real_v)(eta2), (refract_real_v)(eta1)));
      if (REFRACT_CONDUCTOR)
        REFRACT_FN(apply_conductor)(&o, i, n, e1, refract_vload_v(0, metal_n),
                                    refract_vload_v(0, metal_k),
                                    refract_int_mask_v(refract_vload_v(0, metal)));
      if (REFRACT_FILM)
        REFRACT_FN(apply_film)(&o, refract_vload_v(0, film_rs), refract_vload_v(0, film_rp),
                               refract_vload_v(0, film_ts), refract_vload_v(0, film_tp),
                               refract_int_mask_v(refract_vload_v(0, coated)));
      if (REFRACT_ABSORPTION)
        REFRACT_FN(apply_absorption)(&o, i, n, refract_vload_v(0, alpha_out),
                                     refract_vload_v(0, alpha_in), refract_vload_v(0, path));
#else
      REFRACT_FN(ray_result) o = REFRACT_FN(trace_rays)(
          REFRACT_FN(load_rays)(incident, first, plane_stride),
          REFRACT_FN(load_rays)(normal, first, plane_stride), e1, e2, bad, REFRACT_SHARED_INDICES,
          REFRACT_METHOD(_index_terms)((refract_real_v)(eta1), (refract_real_v)(eta2)),
          REFRACT_METHOD(_index_terms)((refract_real_v)(eta2), (refract_real_v)(eta1)));
#endif
#if REFRACT_POLARISATION
      // The incident Stokes vectors, gathered ray by ray like the effects.
      refract_real st0[REFRACT_RAYS_PER_ITEM], st1[REFRACT_RAYS_PER_ITEM],
          st2[REFRACT_RAYS_PER_ITEM], st3[REFRACT_RAYS_PER_ITEM];
      for (int j = 0; j < REFRACT_RAYS_PER_ITEM; ++j) {
        st0[j] = (refract_real)stokes_s0[first + j];
        st1[j] = (refract_real)stokes_s1[first + j];
        st2[j] = (refract_real)stokes_s2[first + j];
        st3[j] = (refract_real)stokes_s3[first + j];
      }
      REFRACT_FN(interface_amplitudes) own = REFRACT_FN(bare_amplitudes)();
#if REFRACT_READS_EFFECT_TABLE
      own.metal = refract_int_mask_v(refract_vload_v(0, metal));
      own.metal_n = refract_vload_v(0, metal_n);
      own.metal_k = refract_vload_v(0, metal_k);
      if (REFRACT_FILM) {
        refract_real rs_re[REFRACT_RAYS_PER_ITEM], rs_im[REFRACT_RAYS_PER_ITEM],
            rp_re[REFRACT_RAYS_PER_ITEM], rp_im[REFRACT_RAYS_PER_ITEM],
            tx_re[REFRACT_RAYS_PER_ITEM], tx_im[REFRACT_RAYS_PER_ITEM];
        for (int j = 0; j < REFRACT_RAYS_PER_ITEM; ++j) {
          rs_re[j] = films[j].rs_re;
          rs_im[j] = films[j].rs_im;
          rp_re[j] = films[j].rp_re;
          rp_im[j] = films[j].rp_im;
          tx_re[j] = films[j].tx_re;
          tx_im[j] = films[j].tx_im;
        }
        own.coated = refract_int_mask_v(refract_vload_v(0, coated));
        own.rs_re = refract_vload_v(0, rs_re);
        own.rs_im = refract_vload_v(0, rs_im);
        own.rp_re = refract_vload_v(0, rp_re);
        own.rp_im = refract_vload_v(0, rp_im);
        own.ts2 = refract_vload_v(0, film_ts);
        own.tp2 = refract_vload_v(0, film_tp);
        own.tx_re = refract_vload_v(0, tx_re);
        own.tx_im = refract_vload_v(0, tx_im);
      }
#endif
      REFRACT_FN(apply_polarisation)(&o, REFRACT_FN(load_rays)(incident, first, plane_stride),
                                     REFRACT_FN(load_rays)(normal, first, plane_stride), e1, e2,
                                     refract_vload_v(0, st0), refract_vload_v(0, st1),
                                     refract_vload_v(0, st2), refract_vload_v(0, st3), own);
#endif
      REFRACT_FN(store_outputs)(REFRACT_OUTPUT_ARGS first, plane_stride, o, store_kind);
    } else {
      // The last work-item takes the rays left over, one at a time.
      for (ulong k = first; k < count; ++k)
        trace_ray_x1(REFRACT_INPUT_ARGS interfaces, interface_count, effect_table, plane_stride,
                     eta1, eta2, REFRACT_OUTPUT_ARGS k);
    }
    }  // the lane set, or the walk's loop over its lane sets
  }
}
