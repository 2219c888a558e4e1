// refract: the refractive indices a ray sees, by the build option REFRACT_INDICES:
//   0 the kernel's eta1, eta2 arguments (one interface, no dispersion)
//   1 per-interface constants from the interface table
//   2 per-ray dispersion formula, 3 per-ray dispersion table (the index depends on the wavelength)
// and REFRACT_PER_RAY_INTERFACE 1 where rays carry an index into the interface table (else every
// ray sees interface 0). Both are compile-time constants: the `if`s on them leave only the lookup
// of this build. One ray at a time: the batch kernel gathers a lane set's indices ray by ray.
// Compiled once, after the layout (whose scalar_t the wavelengths are).
//
// The interface table starts with a header: lo_nm, hi_nm (the scene's wavelength range),
// inv_step_nm, samples (dispersion tables only). Then, per interface:
//   REFRACT_INDICES 1: n_outside, n_inside
//   REFRACT_INDICES 2: two dispersion formulas of 11 values (kind, terms, a, b[4], c[4]):
//                      kind 0 constant n = a; 1 Cauchy n = a + sum b_j / l^(2j+2);
//                      2 Sellmeier n^2 = 1 + sum b_j l^2/(l^2 - c_j);
//                      3 gas n = 1 + sum b_j/(c_j - l^-2) (l in micrometres)
//   REFRACT_INDICES 3: `samples` values of n_outside, then of n_inside, on a uniform grid
#define REFRACT_INDICES_ARGUMENTS 0
#define REFRACT_INDICES_INTERFACES 1
#define REFRACT_INDICES_FORMULA 2
#define REFRACT_INDICES_TABLE 3
#define REFRACT_TABLE_HEADER 4
#define REFRACT_FORMULA_VALUES 11

REFRACT_INLINE refract_real index_from_formula(__global const refract_real* f, refract_real lambda_nm) {
  int kind = (int)f[0], terms = (int)f[1];
  refract_real l2 = lambda_nm * lambda_nm * REFRACT_R(1e-6);  // micrometres squared
  refract_real sum = REFRACT_R(0), power = REFRACT_R(1);
  for (int j = 0; j < terms; ++j) {
    refract_real b = f[3 + j], c = f[7 + j];
    if (kind == 1) {
      power = REFRACT_DIV(power, l2);
      sum += b * power;
    } else if (kind == 2) {
      sum += REFRACT_DIV(b * l2, l2 - c);
    } else {
      sum += REFRACT_DIV(b, c - REFRACT_DIV(REFRACT_R(1), l2));
    }
  }
  if (kind == 0) return f[2];
  if (kind == 1) return f[2] + sum;
  if (kind == 2) return REFRACT_SQRT(REFRACT_R(1) + sum);
  return REFRACT_R(1) + sum;
}

// Sets *eta1, *eta2 for ray k; returns non-zero where the ray's interface index or wavelength is
// invalid (out of range, or not finite).
REFRACT_INLINE int ray_indices(ulong k, __global const int* interface_index,
                       __global const scalar_t* wavelength, __global const refract_real* table,
                       uint interface_count, refract_real eta1_arg, refract_real eta2_arg,
                       refract_real* eta1, refract_real* eta2) {
  *eta1 = eta1_arg;
  *eta2 = eta2_arg;
  if (REFRACT_INDICES == REFRACT_INDICES_ARGUMENTS) return 0;
  uint interface = 0;
  int bad = 0;
  if (REFRACT_PER_RAY_INTERFACE) {
    int idx = interface_index[k];
    bad = idx < 0 || (uint)idx >= interface_count;
    interface = bad ? 0 : (uint)idx;
  }
  if (REFRACT_INDICES == REFRACT_INDICES_INTERFACES) {
    __global const refract_real* e = table + REFRACT_TABLE_HEADER + 2 * interface;
    *eta1 = e[0];
    *eta2 = e[1];
    return bad;
  }
  refract_real lambda = (refract_real)wavelength[k];
  // The comparison is false for NaN too.
  bad |= !(lambda >= table[0] && lambda <= table[1]);
  lambda = bad ? table[0] : lambda;
  if (REFRACT_INDICES == REFRACT_INDICES_FORMULA) {
    __global const refract_real* f =
        table + REFRACT_TABLE_HEADER + 2 * REFRACT_FORMULA_VALUES * interface;
    *eta1 = index_from_formula(f, lambda);
    *eta2 = index_from_formula(f + REFRACT_FORMULA_VALUES, lambda);
  } else {
    uint samples = (uint)table[3];
    refract_real x = (lambda - table[0]) * table[2];
    uint j = min((uint)x, samples - 2);
    refract_real frac = x - (refract_real)j;
    __global const refract_real* t = table + REFRACT_TABLE_HEADER + 2 * samples * interface;
    *eta1 = mix(t[j], t[j + 1], frac);
    *eta2 = mix(t[samples + j], t[samples + j + 1], frac);
  }
  return bad;
}
