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
//   lane set 1 (one ray: the tail): types/lanes.h, types/vec3.cl, layouts/octahedral.cl,
//     formulas/*.cl, trace_rays.cl, the layout's file (layouts/<layout>.cl, from layout_table),
//     outputs.cl, and where the build has them effects.cl, polarisation.cl
//   indices.cl, effect_tables.cl (where an effect reads it), effect_lanes.cl for lane set 1
//     (where an effect reads the table or polarisation is set)
//   lane set REFRACT_RAYS_PER_ITEM (unless 1): the same files, and effect_lanes.cl
//   this file (REFRACT_LANES is then REFRACT_RAYS_PER_ITEM: refract_real_v, refract_vec3_v and
//     REFRACT_FN() name the work-item's lanes, the _x1 names one ray).
// Each effect acts through one gather and one apply of effect_lanes.cl, which both paths below
// call: the one-ray path with lane set 1's (slot 0), the lane-set path with the work-item's.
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
  // The interface's effects (effect_lanes.cl): a wavelength outside their table makes the ray
  // invalid before it is traced.
  effect_lanes_x1 g;
  gather_effects_x1(&g, 0, k, interface_index, wavelength, path_length, incident, normal,
                    plane_stride, e1, e2, effect_table, interface_count);
  bad |= g.bad[0];
#endif
  refract_vec3_x1 i = load_rays_x1(incident, k, plane_stride);
  refract_vec3_x1 n = load_rays_x1(normal, k, plane_stride);
  ray_result_x1 o =
      trace_rays_x1(i, n, e1, e2, bad, REFRACT_SHARED_INDICES,
                    REFRACT_PASTE(REFRACT_METHOD_NAME, _index_terms_x1)(eta1, eta2),
                    REFRACT_PASTE(REFRACT_METHOD_NAME, _index_terms_x1)(eta2, eta1));
#if REFRACT_READS_EFFECT_TABLE
  apply_effects_x1(&o, &g, i, n, e1);
#endif
#if REFRACT_POLARISATION
  // The Stokes vectors of R and T (polarisation.cl): only in a program that has them.
  stokes_lanes_x1 st;
  gather_stokes_x1(&st, 0, k, stokes_s0, stokes_s1, stokes_s2, stokes_s3);
  apply_polarisation_lanes_x1(&o, &st,
#if REFRACT_READS_EFFECT_TABLE
                              &g,
#endif
                              i, n, e1, e2);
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
      // The interfaces' effects, gathered ray by ray like the indices (effect_lanes.cl).
      REFRACT_FN(effect_lanes) g;
      for (int j = 0; j < REFRACT_RAYS_PER_ITEM; ++j)
        REFRACT_FN(gather_effects)(&g, j, first + j, interface_index, wavelength, path_length,
                                   incident, normal, plane_stride,
                                   REFRACT_INDICES != REFRACT_INDICES_ARGUMENTS ? a1[j] : eta1,
                                   REFRACT_INDICES != REFRACT_INDICES_ARGUMENTS ? a2[j] : eta2,
                                   effect_table, interface_count);
      bad |= refract_int_mask_v(refract_vload_v(0, g.bad));
#endif
      refract_vec3_v i = REFRACT_FN(load_rays)(incident, first, plane_stride);
      refract_vec3_v n = REFRACT_FN(load_rays)(normal, first, plane_stride);
      REFRACT_FN(ray_result) o = REFRACT_FN(trace_rays)(
          i, n, e1, e2, bad, REFRACT_SHARED_INDICES,
          REFRACT_METHOD(_index_terms)((refract_real_v)(eta1), (refract_real_v)(eta2)),
          REFRACT_METHOD(_index_terms)((refract_real_v)(eta2), (refract_real_v)(eta1)));
#if REFRACT_READS_EFFECT_TABLE
      REFRACT_FN(apply_effects)(&o, &g, i, n, e1);
#endif
#if REFRACT_POLARISATION
      REFRACT_FN(stokes_lanes) st;
      for (int j = 0; j < REFRACT_RAYS_PER_ITEM; ++j)
        REFRACT_FN(gather_stokes)(&st, j, first + j, stokes_s0, stokes_s1, stokes_s2, stokes_s3);
      REFRACT_FN(apply_polarisation_lanes)(&o, &st,
#if REFRACT_READS_EFFECT_TABLE
                                           &g,
#endif
                                           i, n, e1, e2);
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
