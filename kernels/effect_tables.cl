// refract: the effect table of the build options REFRACT_CONDUCTOR and REFRACT_ABSORPTION: what a
// ray's interface adds to its two indices, looked up one ray at a time (as indices.cl does; the
// batch kernel gathers a lane set's values ray by ray). Built by the host
// (src/scene/scene_tracer.cpp, SceneTracer), in the tier's arithmetic type:
//   header: lo_nm, hi_nm (the rays' wavelengths: where the table is valid), 0, 0
//   per interface, REFRACT_EFFECT_RECORD values:
//     conductor_rows   0 for a dielectric inside; else m >= 1 rows of the conductor's table
//     conductor_at     where its rows start: m wavelengths (nm), then m values of n, m of k
//     alpha_outside, kappa_outside, alpha_inside, kappa_inside
//                      Beer-Lambert: alpha = alpha_x + 4 pi kappa_x / lambda, in 1/mm
//     2 values unused
// With REFRACT_EFFECT_WAVELENGTH 0 the host has evaluated everything at the one wavelength the
// rays carry: one row per conductor, and kappa folded into alpha (kappa = 0), so no wavelength
// is read. Compiled once, after indices.cl.
#define REFRACT_EFFECT_HEADER 4
#define REFRACT_EFFECT_RECORD 8
// 4 pi / lambda with lambda in mm = 4 pi 1e6 / lambda_nm.
#define REFRACT_FOUR_PI_PER_NM_IN_MM REFRACT_R(12566370.614359172)

typedef struct {
  refract_real metal_n, metal_k;       // n + ik of a conductor inside (conductor set)
  refract_real alpha_outside, alpha_inside;  // 1/mm
  int conductor;                       // the interface's inside is a conductor
  int bad;                             // wavelength outside the table (invalid input)
} refract_ray_effects;

inline refract_ray_effects ray_effects(ulong k, __global const int* interface_index,
                                       __global const scalar_t* wavelength,
                                       __global const refract_real* table,
                                       uint interface_count) {
  refract_ray_effects e = {REFRACT_R(1), REFRACT_R(0), REFRACT_R(0), REFRACT_R(0), 0, 0};
  uint interface = 0;
  if (REFRACT_PER_RAY_INTERFACE) {
    // An index out of range is reported by ray_indices; here it reads interface 0.
    int idx = interface_index[k];
    interface = idx < 0 || (uint)idx >= interface_count ? 0 : (uint)idx;
  }
  refract_real lambda = table[0];
  if (REFRACT_EFFECT_WAVELENGTH) {
    lambda = (refract_real)wavelength[k];
    e.bad = !(lambda >= table[0] && lambda <= table[1]);  // false for NaN too
    lambda = e.bad ? table[0] : lambda;
  }
  __global const refract_real* r = table + REFRACT_EFFECT_HEADER + REFRACT_EFFECT_RECORD * interface;
  if (REFRACT_CONDUCTOR) {
    uint m = (uint)r[0];
    e.conductor = m > 0;
    if (e.conductor) {
      __global const refract_real* nm = table + (uint)r[1];
      __global const refract_real* n = nm + m;
      __global const refract_real* kk = n + m;
      if (m == 1) {
        e.metal_n = n[0];
        e.metal_k = kk[0];
      } else {
        // The row interval holding lambda (the first where it is not above the next row), as
        // materials::Material::complex_index finds it; rows are few (about 20 over 380-780 nm).
        uint j = 0;
        while (j + 2 < m && lambda > nm[j + 1]) ++j;
        refract_real t = REFRACT_DIV(lambda - nm[j], nm[j + 1] - nm[j]);
        e.metal_n = n[j] + t * (n[j + 1] - n[j]);
        e.metal_k = kk[j] + t * (kk[j + 1] - kk[j]);
      }
    }
  }
  if (REFRACT_ABSORPTION) {
    refract_real per_length = REFRACT_DIV(REFRACT_FOUR_PI_PER_NM_IN_MM, lambda);
    e.alpha_outside = r[2] + r[3] * per_length;
    e.alpha_inside = r[4] + r[5] * per_length;
  }
  return e;
}
