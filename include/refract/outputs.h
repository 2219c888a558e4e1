/* refract: the one table of per-ray inputs and outputs, read by the host (C++) and by the kernels
 * (OpenCL C) alike. Everything else is derived from it: the C++ types (Outputs, DeviceBatch,
 * HostBatch, SceneResults), the scene's output names, the command line's output files, the
 * kernel's parameters, its result struct and its stores, and the argument order between them.
 * Adding an output means adding one row here and computing it in kernels/trace_rays.cl.
 *
 * REFRACT_OUTPUTS(X) calls X(name, NAME, KIND, DEFAULT) once per output, in table order:
 *   name     the C++ member, the scene and CLI name, the file DIR/<name>.npy, the kernel's
 *            ray_result member
 *   NAME     the same in capitals (build macros)
 *   KIND     VECTOR a direction, stored in the batch's layout (3 values per ray, or the layout's
 *                   encoding); SCALAR one value per ray in the layout's scalar type; BYTE one
 *                   uchar per ray
 *   DEFAULT  1 where a plain trace writes it (T, R and the status), else 0
 * REFRACT_INPUTS(X) does the same for the per-ray inputs (KIND INDEX: one int32 per ray).
 *
 * Stokes frame (kernels/polarisation.cl, REFRACT_POLARISATION): a ray of unit direction d has the
 * reference axes x = the first tangent of Duff et al.'s orthonormal basis of d (as Mitsuba 3's
 * stokes_basis) and y = d x x; S0 = |Ex|^2 + |Ey|^2, S1 = |Ex|^2 - |Ey|^2, S2 = 2 Re(Ex* Ey),
 * S3 = 2 Im(Ex* Ey), phasors exp(i(k.r - wt)). At the interface the Stokes vector is rotated
 * into the s/p frame (x = s = normalize(N x d), y = d x s), multiplied by the Mueller matrix of
 * the exact Fresnel amplitudes, and rotated into the outgoing ray's own frame. At normal
 * incidence (N x d = 0) s is the incident ray's x.
 */
#ifndef REFRACT_OUTPUTS_H
#define REFRACT_OUTPUTS_H

#define REFRACT_OUTPUTS(X)                                                                    \
  X(transmitted, TRANSMITTED, VECTOR, 1)     /* T: unit, zero under TIR or invalid input */  \
  X(reflected, REFLECTED, VECTOR, 1)         /* R: unit, zero for invalid input */           \
  X(status, STATUS, BYTE, 1)  /* 0 refracted, 1 no transmitted ray (TIR, or a conductor:     \
                                metal interfaces reflect only), 2 invalid input (or a ray from \
                                inside a conductor) */                                          \
  X(reflectance, REFLECTANCE, SCALAR, 0)     /* unpolarised Fresnel reflectance, 1 under TIR; \
                                                a conductor's from its complex index */        \
  X(reflectance_s, REFLECTANCE_S, SCALAR, 0) /* |r_s|^2 (exact Fresnel) */                   \
  X(reflectance_p, REFLECTANCE_P, SCALAR, 0) /* |r_p|^2 (exact Fresnel) */                   \
  X(eta, ETA, SCALAR, 0)                     /* eta_i/eta_t the ray saw (a conductor: eta_i/n, \
                                                n its real part), 0 if invalid */              \
  X(cos_theta_t, COS_THETA_T, SCALAR, 0)     /* cos(theta_t), 0 without T or invalid input */  \
  X(transmittance, TRANSMITTANCE, SCALAR, 0) /* Beer-Lambert exp(-alpha path_length) in the   \
                                                medium T enters; 0 without T or invalid */     \
  X(transmittance_s, TRANSMITTANCE_S, SCALAR, 0) /* power fraction through the interface and  \
                                                    its coating, s: 1 - R_s if bare; 0 no T */ \
  X(transmittance_p, TRANSMITTANCE_P, SCALAR, 0) /* the same for p */                     \
  /* Stokes vector (S0..S3) of R and of T, in each ray's own reference frame (below); power \
     per unit interface area, so S0 is R_unpolarised*S0_in resp. T*S0_in; 0 without it */ \
  X(stokes_reflected_s0, STOKES_REFLECTED_S0, SCALAR, 0)                                     \
  X(stokes_reflected_s1, STOKES_REFLECTED_S1, SCALAR, 0)                                     \
  X(stokes_reflected_s2, STOKES_REFLECTED_S2, SCALAR, 0)                                     \
  X(stokes_reflected_s3, STOKES_REFLECTED_S3, SCALAR, 0)                                     \
  X(stokes_transmitted_s0, STOKES_TRANSMITTED_S0, SCALAR, 0)                                 \
  X(stokes_transmitted_s1, STOKES_TRANSMITTED_S1, SCALAR, 0)                                 \
  X(stokes_transmitted_s2, STOKES_TRANSMITTED_S2, SCALAR, 0)                                 \
  X(stokes_transmitted_s3, STOKES_TRANSMITTED_S3, SCALAR, 0)

#define REFRACT_INPUTS(X)                                                          \
  X(incident, INCIDENT, VECTOR, 1)           /* I, towards the surface */          \
  X(normal, NORMAL, VECTOR, 1)               /* N, into medium 1 */                \
  X(wavelength, WAVELENGTH, SCALAR, 0)       /* vacuum wavelength in nm */         \
  X(interface_index, INTERFACE_INDEX, INDEX, 0) /* index into the interface table */ \
  X(path_length, PATH_LENGTH, SCALAR, 0)     /* mm T travels in its medium (transmittance) */ \
  X(stokes_s0, STOKES_S0, SCALAR, 0)         /* incident Stokes vector (polarisation) */      \
  X(stokes_s1, STOKES_S1, SCALAR, 0)                                                          \
  X(stokes_s2, STOKES_S2, SCALAR, 0)                                                          \
  X(stokes_s3, STOKES_S3, SCALAR, 0)

/* Bit numbers in REFRACT_OUTPUT_MASK (a build option: the outputs a kernel writes). */
#define REFRACT_OUTPUT_BIT_ENUMERATOR(name, NAME, KIND, DEFAULT) REFRACT_OUTPUT_BIT_##NAME,
enum refract_output_bit { REFRACT_OUTPUTS(REFRACT_OUTPUT_BIT_ENUMERATOR) REFRACT_OUTPUT_COUNT };
#undef REFRACT_OUTPUT_BIT_ENUMERATOR
/* Bit numbers of the per-ray inputs in an input mask (effects.h: the inputs an effect reads). */
#define REFRACT_INPUT_BIT_ENUMERATOR(name, NAME, KIND, DEFAULT) REFRACT_INPUT_BIT_##NAME,
enum refract_input_bit { REFRACT_INPUTS(REFRACT_INPUT_BIT_ENUMERATOR) REFRACT_INPUT_COUNT };
#undef REFRACT_INPUT_BIT_ENUMERATOR

#endif
