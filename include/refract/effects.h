/* refract: the one table of the effects an interface adds to a ray (a conductor, absorption, a
 * thin film, polarisation and their variants), read by the host (C++) and by the kernels
 * (OpenCL C) alike. Derived from it: the effect members of effects::Effects, EffectInputs and
 * KernelConfig (one bool each, named as the row, in table order) and the copies between them,
 * the build options (-DREFRACT_<NAME>=0/1) and their part of the program key, which effects read
 * the effect table (kernels/effect_tables.cl), the checks of which effects need which, the
 * per-ray inputs each effect reads and the outputs only it computes
 * (include/refract/effect_flags.hpp has the C++ side).
 *
 * The effects that are not a plain switch (the TIR test and policy, the Fresnel model, where the
 * indices come from, per-ray interfaces) have types and names of their own in each struct (a
 * scene's Dispersion is a kernel's IndexSource) and are not rows.
 *
 * REFRACT_EFFECTS(X) calls X(name, NAME, TABLE, NEEDS, INPUTS, OUTPUTS, WHY) once per effect:
 *   name     the member of the three structs and the name `refract scene explain` prints
 *   NAME     the same in capitals: the build macro REFRACT_<NAME>, 0 or 1
 *   TABLE    1 where the effect reads the interface's record of the effect table: a build with
 *            such an effect has effect_tables.cl and effects.cl, and the trace an effect table
 *   NEEDS    effects (REFRACT_EFFECT_BIT bits) of which one must be on with it (0: none;
 *            REFRACT_NEEDS_TABLE_READER: one of those with TABLE 1)
 *   INPUTS   per-ray inputs (REFRACT_INPUT_MASK bits) the kernel reads where it is on, and that
 *            a batch gives only then
 *   OUTPUTS  outputs (REFRACT_OUTPUT_MASK bits) that only it computes: listed only with it
 *   WHY      what a scene that has it asks for, for the messages about its inputs (host only)
 *
 * The rows:
 *   conductor          some interface has a conductor (metal) inside: its rays are reflected
 *                      only (status 1, T as the TIR policy says) with the conductor's
 *                      complex-index Fresnel reflectance (a coated conductor: its coating's,
 *                      film_absorbing); rays from inside the metal are invalid (status 2)
 *   absorption         Beer-Lambert exp(-alpha d) over each ray's path_length: the
 *                      transmittance output
 *   effect_wavelength  the effect table varies over the rays' wavelengths (a conductor's n, k,
 *                      an absorption, a coating's layers): the kernel reads each ray's
 *                      wavelength for it, even where the indices are fixed
 *   film               thin-film coatings: the characteristic-matrix R and T (s, p) of coated
 *                      interfaces, and the transmittance_s/_p outputs
 *   film_absorbing     with film: some coating has an absorbing layer (a metal, a dielectric with
 *                      absorption) or a conductor inside: complex characteristic matrices;
 *                      without it the lossless real form
 *   polarisation       the Stokes vectors of R and T (the stokes_reflected_* and
 *                      stokes_transmitted_* outputs) from each ray's incident one (stokes_s0..s3),
 *                      by the Mueller matrices of the interface's amplitudes (polarisation.cl)
 */
#ifndef REFRACT_EFFECTS_H
#define REFRACT_EFFECTS_H

/* Read after outputs.h (its bit numbers), by the host and in the batch program alike. */

#define REFRACT_INPUT_BIT(NAME) (1u << REFRACT_INPUT_BIT_##NAME)
#define REFRACT_OUTPUT_BIT(NAME) (1u << REFRACT_OUTPUT_BIT_##NAME)
#define REFRACT_EFFECT_BIT(NAME) (1u << REFRACT_EFFECT_BIT_##NAME)
/* NEEDS of an effect that refines those reading the effect table (a bit no effect has). */
#define REFRACT_NEEDS_TABLE_READER 0x80000000u

#define REFRACT_EFFECTS(X)                                                                     \
  X(conductor, CONDUCTOR, 1, 0, 0, 0, "has a conductor")                                       \
  X(absorption, ABSORPTION, 1, 0, REFRACT_INPUT_BIT(PATH_LENGTH),                              \
    REFRACT_OUTPUT_BIT(TRANSMITTANCE),                                                         \
    "asks for transmittance (Beer-Lambert over each ray's path length)")                       \
  X(effect_wavelength, EFFECT_WAVELENGTH, 0, REFRACT_NEEDS_TABLE_READER,                       \
    REFRACT_INPUT_BIT(WAVELENGTH), 0, "has effects that vary with the wavelength")             \
  X(film, FILM, 1, 0, 0,                                                                       \
    REFRACT_OUTPUT_BIT(TRANSMITTANCE_S) | REFRACT_OUTPUT_BIT(TRANSMITTANCE_P),                 \
    "has thin-film coatings")                                                                  \
  X(film_absorbing, FILM_ABSORBING, 0, REFRACT_EFFECT_BIT(FILM), 0, 0,                         \
    "has absorbing coatings")                                                                  \
  X(polarisation, POLARISATION, 0, 0,                                                          \
    REFRACT_INPUT_BIT(STOKES_S0) | REFRACT_INPUT_BIT(STOKES_S1) | REFRACT_INPUT_BIT(STOKES_S2) | \
        REFRACT_INPUT_BIT(STOKES_S3),                                                          \
    REFRACT_OUTPUT_BIT(STOKES_REFLECTED_S0) | REFRACT_OUTPUT_BIT(STOKES_REFLECTED_S1) |        \
        REFRACT_OUTPUT_BIT(STOKES_REFLECTED_S2) | REFRACT_OUTPUT_BIT(STOKES_REFLECTED_S3) |    \
        REFRACT_OUTPUT_BIT(STOKES_TRANSMITTED_S0) | REFRACT_OUTPUT_BIT(STOKES_TRANSMITTED_S1) | \
        REFRACT_OUTPUT_BIT(STOKES_TRANSMITTED_S2) | REFRACT_OUTPUT_BIT(STOKES_TRANSMITTED_S3), \
    "asks for Stokes vectors (stokes_* outputs from each ray's incident one)")

/* Bit numbers of the effects in an effect mask. */
#define REFRACT_EFFECT_BIT_ENUMERATOR(name, NAME, TABLE, NEEDS, INPUTS, OUTPUTS, WHY) \
  REFRACT_EFFECT_BIT_##NAME,
enum refract_effect_bit { REFRACT_EFFECTS(REFRACT_EFFECT_BIT_ENUMERATOR) REFRACT_EFFECT_COUNT };
#undef REFRACT_EFFECT_BIT_ENUMERATOR

/* The effects that read the effect table (TABLE 1), as a mask. */
#define REFRACT_EFFECT_TABLE_BIT(name, NAME, TABLE, NEEDS, INPUTS, OUTPUTS, WHY) \
  | ((TABLE) ? REFRACT_EFFECT_BIT(NAME) : 0u)
#define REFRACT_EFFECTS_READING_TABLE (0u REFRACT_EFFECTS(REFRACT_EFFECT_TABLE_BIT))

/* In a kernel: whether this build reads the effect table (some TABLE effect is on). */
#define REFRACT_EFFECT_TABLE_READ(name, NAME, TABLE, NEEDS, INPUTS, OUTPUTS, WHY) \
  || ((TABLE) && REFRACT_##NAME)
#define REFRACT_READS_EFFECT_TABLE (0 REFRACT_EFFECTS(REFRACT_EFFECT_TABLE_READ))

/* The effect table (kernels/effect_tables.cl reads it, SceneTracer::effect_table writes it): a
 * header of REFRACT_EFFECT_HEADER values, one record of REFRACT_EFFECT_RECORD values per
 * interface, then the rows the records point at. REFRACT_EFFECT_HEADER_FIELDS(X) and
 * REFRACT_EFFECT_RECORD_FIELDS(X) call X(name, NAME) once per value, in order; the value's
 * offset is REFRACT_HEADER_<NAME> resp. REFRACT_RECORD_<NAME>.
 *   header
 *     lo_nm, hi_nm       the rays' wavelengths: where the table is valid (both the one
 *                        wavelength where no effect varies with it)
 *     reserved_2, _3     0
 *   record
 *     conductor_rows     0 for a dielectric inside; else m >= 1 rows of the conductor's table
 *     conductor_at       where its rows start: m wavelengths (nm), then m values of n, m of k
 *     alpha_outside, kappa_outside, alpha_inside, kappa_inside
 *                        Beer-Lambert: alpha = alpha_x + 4 pi kappa_x / lambda, in 1/mm
 *     film_layers        layers of the interface's thin-film coating (0: bare)
 *     film_at            where they start (effect_tables.cl says what a layer holds) */
#define REFRACT_EFFECT_HEADER_FIELDS(X) \
  X(lo_nm, LO_NM)                       \
  X(hi_nm, HI_NM)                       \
  X(reserved_2, RESERVED_2)             \
  X(reserved_3, RESERVED_3)
#define REFRACT_EFFECT_RECORD_FIELDS(X) \
  X(conductor_rows, CONDUCTOR_ROWS)     \
  X(conductor_at, CONDUCTOR_AT)         \
  X(alpha_outside, ALPHA_OUTSIDE)       \
  X(kappa_outside, KAPPA_OUTSIDE)       \
  X(alpha_inside, ALPHA_INSIDE)         \
  X(kappa_inside, KAPPA_INSIDE)         \
  X(film_layers, FILM_LAYERS)           \
  X(film_at, FILM_AT)

#define REFRACT_HEADER_ENUMERATOR(name, NAME) REFRACT_HEADER_##NAME,
enum refract_effect_header { REFRACT_EFFECT_HEADER_FIELDS(REFRACT_HEADER_ENUMERATOR)
                                 REFRACT_EFFECT_HEADER };
#undef REFRACT_HEADER_ENUMERATOR
#define REFRACT_RECORD_ENUMERATOR(name, NAME) REFRACT_RECORD_##NAME,
enum refract_effect_record { REFRACT_EFFECT_RECORD_FIELDS(REFRACT_RECORD_ENUMERATOR)
                                 REFRACT_EFFECT_RECORD };
#undef REFRACT_RECORD_ENUMERATOR

#endif
