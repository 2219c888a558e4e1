// refract: the effect table of the effects that read it (effects.h: REFRACT_CONDUCTOR,
// REFRACT_ABSORPTION, REFRACT_FILM): what a ray's interface adds to its two indices, looked up
// one ray at a time (as indices.cl does; the batch kernel gathers a lane set's values ray by ray).
// Built by the host (src/scene/scene_tracer.cpp, SceneTracer), in the tier's arithmetic type:
// the header and one record per interface, their values named in effects.h
// (REFRACT_EFFECT_HEADER_FIELDS, REFRACT_EFFECT_RECORD_FIELDS), then the rows they point at.
// A coating's layers (record film_layers, film_at): per layer, from the outside in,
// REFRACT_FILM_LAYER_VALUES values: its thickness (nm); its index n as a dispersion formula of
// REFRACT_FORMULA_VALUES (indices.cl; a constant where the rays have one wavelength); its
// extinction kappa = kappa_0 + kappa_per_nm lambda (the library's n + i kappa, kappa >= 0
// absorbs: an absorbing dielectric's kappa plus alpha lambda/(4 pi)); conductor_rows and
// conductor_at as in the record for a metal layer (rows > 0: its n, kappa from its table
// instead). The lossless path (REFRACT_FILM_ABSORBING 0) reads only d and n.
// With REFRACT_EFFECT_WAVELENGTH 0 the host has evaluated everything at the one wavelength the
// rays carry: one row per conductor, kappa folded into alpha (kappa = 0), and every layer a
// constant n and kappa, so no wavelength is read. Compiled once, after indices.cl.
// 4 pi / lambda with lambda in mm = 4 pi 1e6 / lambda_nm.
#define REFRACT_FOUR_PI_PER_NM_IN_MM REFRACT_R(12566370.614359172)

typedef struct {
  refract_real metal_n, metal_k;       // n + ik of a conductor inside (conductor set)
  refract_real alpha_outside, alpha_inside;  // 1/mm
  int conductor;                       // the interface's inside is a conductor
  int bad;                             // wavelength outside the table (invalid input)
  refract_real lambda;                 // the ray's wavelength (nm), or the scene's one
  uint film_layers, film_at;           // its interface's coating (REFRACT_FILM)
} refract_ray_effects;

// A conductor's n + ik at lambda from its m >= 1 rows at nm: m wavelengths (nm), then m values
// of n, m of k.
REFRACT_INLINE void conductor_index(__global const refract_real* nm, uint m, refract_real lambda,
                                    refract_real* metal_n, refract_real* metal_k) {
  __global const refract_real* n = nm + m;
  __global const refract_real* kk = n + m;
  if (m == 1) {
    *metal_n = n[0];
    *metal_k = kk[0];
  } else {
    // The row interval holding lambda (the first where it is not above the next row), as
    // materials::Material::complex_index finds it; rows are few (about 20 over 380-780 nm).
    uint j = 0;
    while (j + 2 < m && lambda > nm[j + 1]) ++j;
    refract_real t = REFRACT_DIV(lambda - nm[j], nm[j + 1] - nm[j]);
    *metal_n = n[j] + t * (n[j + 1] - n[j]);
    *metal_k = kk[j] + t * (kk[j + 1] - kk[j]);
  }
}

REFRACT_INLINE refract_ray_effects ray_effects(ulong k, __global const int* interface_index,
                                       __global const scalar_t* wavelength,
                                       __global const refract_real* table,
                                       uint interface_count) {
  refract_ray_effects e = {REFRACT_R(1), REFRACT_R(0), REFRACT_R(0), REFRACT_R(0), 0, 0,
                           REFRACT_R(0), 0u, 0u};
  uint interface = 0;
  if (REFRACT_PER_RAY_INTERFACE) {
    // An index out of range is reported by ray_indices; here it reads interface 0.
    int idx = interface_index[k];
    interface = idx < 0 || (uint)idx >= interface_count ? 0 : (uint)idx;
  }
  refract_real lambda = table[REFRACT_HEADER_LO_NM];
  if (REFRACT_EFFECT_WAVELENGTH) {
    lambda = (refract_real)wavelength[k];
    e.bad = !(lambda >= table[REFRACT_HEADER_LO_NM] &&
             lambda <= table[REFRACT_HEADER_HI_NM]);  // false for NaN too
    lambda = e.bad ? table[REFRACT_HEADER_LO_NM] : lambda;
  }
  e.lambda = lambda;
  __global const refract_real* r = table + REFRACT_EFFECT_HEADER + REFRACT_EFFECT_RECORD * interface;
  if (REFRACT_FILM) {
    e.film_layers = (uint)r[REFRACT_RECORD_FILM_LAYERS];
    e.film_at = (uint)r[REFRACT_RECORD_FILM_AT];
  }
  if (REFRACT_CONDUCTOR) {
    uint m = (uint)r[REFRACT_RECORD_CONDUCTOR_ROWS];
    e.conductor = m > 0;
    if (e.conductor)
      conductor_index(table + (uint)r[REFRACT_RECORD_CONDUCTOR_AT], m, lambda, &e.metal_n,
                      &e.metal_k);
  }
  if (REFRACT_ABSORPTION) {
    refract_real per_length = REFRACT_DIV(REFRACT_FOUR_PI_PER_NM_IN_MM, lambda);
    e.alpha_outside =
        r[REFRACT_RECORD_ALPHA_OUTSIDE] + r[REFRACT_RECORD_KAPPA_OUTSIDE] * per_length;
    e.alpha_inside = r[REFRACT_RECORD_ALPHA_INSIDE] + r[REFRACT_RECORD_KAPPA_INSIDE] * per_length;
  }
  return e;
}

// ---- Thin-film coatings: the characteristic-matrix method (Born & Wolf, sec. 1.6; Macleod,
// "Thin-Film Optical Filters", ch. 2) ----
//
// Lossless coatings on dielectrics (absorbing layers and coated conductors: the complex path,
// ray_film_absorbing below). Layer j of index n_j and thickness d_j, for light whose invariant is
// beta = (n0 sin theta0)^2:
// g_j = n_j cos(theta_j) = sqrt(n_j^2 - beta), real where the wave propagates in the layer and
// imaginary (evanescent) where beta > n_j^2. Tilted admittances eta_s = g, eta_p = n^2/g; phase
// delta = 2 pi d g / lambda. The layer's matrix [[cos delta, i sin delta/eta], [i eta sin delta,
// cos delta]] always has the form [[A, iB], [iC, D]] with A..D real (for an evanescent layer
// cos -> cosh, sin -> i sinh), and so has every product of them: four reals per polarisation.
// With the product M of the layers from the incident side on, the incident medium eta_0 and the
// substrate eta_t (both real: a refracted ray propagates),
//   r = (eta_0 A - eta_t D + i (eta_0 eta_t B - C)) / (eta_0 A + eta_t D + i (eta_0 eta_t B + C)),
//   R = |r|^2,  T = 4 eta_0 eta_t / |denominator|^2  (R + T = 1: det M = AD + BC = 1).
// A ray leaving (from the inside) meets the layers in the reverse order. An evanescent layer's
// exponent is capped at 20 (e^-40 ~ 4e-18 of the power tunnels through): beyond it float and
// double would overflow in cosh and sinh; the cap changes T by less than that. The product of
// several such layers is kept in range by powers of two (film_rescale).
#define REFRACT_FILM_LAYER_VALUES (5 + REFRACT_FORMULA_VALUES)
#define REFRACT_FILM_KAPPA (1 + REFRACT_FORMULA_VALUES)
#define REFRACT_TWO_PI REFRACT_R(6.283185307179586)

typedef struct {
  refract_real rs, rp, ts, tp;
  // With REFRACT_POLARISATION, the amplitudes too (polarisation.cl's s/p basis): r_s, r_p and
  // T's power-weighted t_s* t_p (|t_s|^2, |t_p|^2 weighted are ts, tp).
  refract_real rs_re, rs_im, rp_re, rp_im, tx_re, tx_im;
} refract_film;

typedef struct {
  refract_real a, b, c, d;  // [[a, ib], [ic, d]]
} refract_film_matrix;

REFRACT_INLINE refract_film_matrix film_multiply(refract_film_matrix m, refract_film_matrix l) {
  refract_film_matrix p;
  p.a = m.a * l.a - m.b * l.c;
  p.b = m.a * l.b + m.b * l.d;
  p.c = m.c * l.a + m.d * l.c;
  p.d = m.d * l.d - m.c * l.b;
  return p;
}

// m scaled by 2^-e where an entry passes 1e4 (e added to *exponent), to entries of about 1: the
// product of evanescent layers grows as e^(sum of their exponents), past what float's squares
// hold from three capped layers on (cosh(20)^3 ~ 1e25). Exact (a power of two); r, a ratio of
// the entries, does not see it; T and t_s* t_p are scaled back at the end.
REFRACT_INLINE refract_film_matrix film_rescale(refract_film_matrix m, int* exponent) {
  refract_real size = fmax(fmax(fabs(m.a), fabs(m.b)), fmax(fabs(m.c), fabs(m.d)));
  if (size > REFRACT_R(1e4)) {
    int e = ilogb(size);
    m.a = ldexp(m.a, -e);
    m.b = ldexp(m.b, -e);
    m.c = ldexp(m.c, -e);
    m.d = ldexp(m.d, -e);
    *exponent += e;
  }
  return m;
}

REFRACT_INLINE void film_r_t(refract_film_matrix m, refract_real eta0, refract_real etat, refract_real* r,
                     refract_real* t) {
  refract_real nr = eta0 * m.a - etat * m.d, ni = eta0 * etat * m.b - m.c;
  refract_real dr = eta0 * m.a + etat * m.d, di = eta0 * etat * m.b + m.c;
  refract_real den = dr * dr + di * di;
  *r = REFRACT_DIV(nr * nr + ni * ni, den);
  *t = REFRACT_DIV(REFRACT_R(4) * eta0 * etat, den);
}

// The amplitude r = (nr + i ni)/(dr + i di) of the same quotient, and the denominator dr + i di
// itself (t = 2 eta0/(dr + i di): its phase is that of the conjugate of the denominator).
REFRACT_INLINE void film_amplitude(refract_film_matrix m, refract_real eta0, refract_real etat,
                           refract_real* r_re, refract_real* r_im, refract_real* d_re,
                           refract_real* d_im) {
  refract_real nr = eta0 * m.a - etat * m.d, ni = eta0 * etat * m.b - m.c;
  refract_real dr = eta0 * m.a + etat * m.d, di = eta0 * etat * m.b + m.c;
  refract_real den = dr * dr + di * di;
  *r_re = REFRACT_DIV(nr * dr + ni * di, den);
  *r_im = REFRACT_DIV(ni * dr - nr * di, den);
  *d_re = dr;
  *d_im = di;
}

// The same with an evanescent substrate (total internal reflection), eta_t = i h (h real):
// r = (X - iY)/(X + iY), X = eta0 (A - B h), Y = C + D h, of modulus 1.
REFRACT_INLINE void film_amplitude_evanescent(refract_film_matrix m, refract_real eta0, refract_real h,
                                      refract_real* r_re, refract_real* r_im) {
  refract_real x = eta0 * (m.a - m.b * h), y = m.c + m.d * h;
  refract_real den = x * x + y * y;
  *r_re = REFRACT_DIV((x - y) * (x + y), den);
  *r_im = REFRACT_DIV(REFRACT_R(-2) * x * y, den);
}

// The geometry both paths start from: the side from the exact sign of I·N, as trace_rays.cl
// decides it; the cosine from the normalised geometry where the formula takes I and N of any
// length; the incident and far media's indices n0, nt (the far one's as the index table gives
// it: a copy of the outside for a conductor), beta = (n0 sin theta0)^2 and g0 = n0 cos theta0.
typedef struct {
  int leaving;
  refract_real cos_i, n0, nt, beta, g0;
} refract_film_incidence;

REFRACT_INLINE refract_film_incidence film_incidence(refract_vec3_x1 i, refract_vec3_x1 n,
                                                     refract_real eta1, refract_real eta2) {
  refract_film_incidence v;
  v.leaving = refract_dot3_positive_x1(i, n);
  refract_real cos_i = REFRACT_ANY_LENGTH ? fabs(refract_incidence_of_x1(i, n).cos1)
                                          : fabs(refract_dot3_x1(i, n));
  v.cos_i = min(cos_i, REFRACT_R(1));
  v.n0 = v.leaving ? eta2 : eta1;
  v.nt = v.leaving ? eta1 : eta2;
  v.beta = v.n0 * v.n0 * ((REFRACT_R(1) - v.cos_i) * (REFRACT_R(1) + v.cos_i));
  v.g0 = v.n0 * v.cos_i;
  return v;
}

// No wave in: R = 1, T = 0, r_s = r_p = -1 (grazing incidence, the bare interface's limit).
REFRACT_INLINE refract_film film_none(void) {
  refract_film f = {REFRACT_R(1),  REFRACT_R(1), REFRACT_R(0),  REFRACT_R(0),
                    REFRACT_R(-1), REFRACT_R(0), REFRACT_R(-1), REFRACT_R(0),
                    REFRACT_R(0),  REFRACT_R(0)};
  return f;
}

// ---- Absorbing layers and coated conductors (REFRACT_FILM_ABSORBING): complex matrices ----
//
// A layer of complex index (a metal, an absorbing dielectric) has complex g, admittances and
// phase, and its matrix [[cos delta, i sin delta/eta], [i eta sin delta, cos delta]] no longer
// has the real form above: this path multiplies general complex 2x2 matrices (8 reals per
// polarisation). It is its own build option so that lossless coatings keep the real form (a
// quarter of the multiplications per layer product: 16 against 64; a four-layer lossless stack
// traced through this path took 3.6x (double) to 4.3x (float) the real form's time at 2^20 rays
// on PoCL) and their results bit for bit; a scene turns it on only
// where a coated interface has an absorbing layer or a conductor inside (effects.cpp, analyse).
//
// Everything is computed in Macleod's convention exp(i(wt - kz)), where an index is n - i kappa
// (kappa >= 0 absorbs; the library's n + i kappa, its complex conjugate), and conjugated at the
// end, as the lossless path does. In medium j: eps_j = (n_j - i kappa_j)^2, g_j = sqrt(eps_j -
// beta) on the branch Re g >= 0, Im g <= 0 (the wave exp(-i k0 g z) decays into the medium: the
// substrate's choice matters; a layer's matrix is even in g), eta_s = g, eta_p = eps/g and delta
// = 2 pi d g / lambda. With [B; C] = M [1; eta_t] (M the product from the incident side on):
//   r = (eta0 B - C)/(eta0 B + C),  T = 4 eta0 Re(eta_t)/|eta0 B + C|^2
// for a dielectric substrate the wave propagates in (eta_t real), T = 0 into a conductor (as for
// the bare conductor: its power is absorbed there) and under total internal reflection; the
// absorptance of the coating is 1 - R - T. The media on either side enter with their real index.
//
// A layer's |Im delta| is capped at 20, as the lossless path caps an evanescent one: cosh and
// sinh stay below 2.5e8. Such a layer passes at most e^-20 of the amplitude each way, so what
// lies beyond it changes r and T by terms of order e^-40 ~ 4e-18, below double's resolution of R
// and T (a resonance through it, as between two such barriers, is as narrow in angle and
// wavelength: unresolved by a double ray). The products of many decaying layers would still
// overflow float: after each layer a matrix whose entries pass 1e4 is scaled by a power of two
// (exact), which r, a ratio of its entries, does not see; T and the weight of t_s* t_p are scaled
// back at the end (and underflow to 0 where the stack lets nothing through).
typedef struct {
  refract_real re, im;
} refract_cx;

REFRACT_INLINE refract_cx cx_make(refract_real re, refract_real im) {
  refract_cx z = {re, im};
  return z;
}

REFRACT_INLINE refract_cx cx_mul(refract_cx a, refract_cx b) {
  return cx_make(a.re * b.re - a.im * b.im, a.re * b.im + a.im * b.re);
}

REFRACT_INLINE refract_cx cx_div(refract_cx a, refract_cx b) {
  refract_real d = b.re * b.re + b.im * b.im;
  return cx_make(REFRACT_DIV(a.re * b.re + a.im * b.im, d), REFRACT_DIV(a.im * b.re - a.re * b.im, d));
}

REFRACT_INLINE refract_real cx_norm(refract_cx a) {
  return a.re * a.re + a.im * a.im;
}

// g = sqrt(eps - beta) of eps = (n - i kappa)^2 on the decaying branch (Re g >= 0, Im g <= 0),
// the smaller part from the product 2 Re Im = -2 n kappa so that neither cancels (as
// formulas/conductor.cl's cosine); |g| floored at 1e-12 |n - i kappa| so that eta_p = eps/g stays
// finite at a lossless layer's own critical angle (as the lossless path does).
REFRACT_INLINE refract_cx film_root(refract_real n, refract_real kappa, refract_real beta,
                                    refract_cx* eps) {
  *eps = cx_make((n - kappa) * (n + kappa), REFRACT_R(-2) * n * kappa);
  refract_real qr = eps->re - beta, qi = eps->im;
  refract_real big = REFRACT_SQRT(REFRACT_R(0.5) * (REFRACT_SQRT(qr * qr + qi * qi) + fabs(qr)));
  refract_real small = big > REFRACT_R(0) ? REFRACT_DIV(REFRACT_R(0.5) * fabs(qi), big) : REFRACT_R(0);
  refract_real least = REFRACT_R(1e-12) * (n + kappa);
  refract_cx g = qr >= REFRACT_R(0) ? cx_make(fmax(big, least), -small) : cx_make(small, -big);
  if (qr < REFRACT_R(0) && big < least) g.im = -least;
  return g;
}

// A layer's n and kappa (library convention, kappa >= 0) at lambda: from its conductor rows, or
// its formula and extinction kappa_0 + kappa_per_nm lambda.
REFRACT_INLINE void film_layer_index(__global const refract_real* layer,
                                     __global const refract_real* table, refract_real lambda,
                                     refract_real* n, refract_real* kappa) {
  uint rows = (uint)layer[REFRACT_FILM_KAPPA + 2];
  if (rows > 0) {
    conductor_index(table + (uint)layer[REFRACT_FILM_KAPPA + 3], rows, lambda, n, kappa);
  } else {
    *n = index_from_formula(layer + 1, lambda);
    *kappa = layer[REFRACT_FILM_KAPPA] + layer[REFRACT_FILM_KAPPA + 1] * lambda;
  }
}

typedef struct {
  refract_cx a, b, c, d;  // [[a, b], [c, d]]
} refract_film_cmatrix;

// m scaled by 2^-e where its entries pass 1e4 (e added to *exponent), to entries of about 1.
REFRACT_INLINE refract_film_cmatrix film_cx_rescale(refract_film_cmatrix m, int* exponent) {
  refract_real size = fmax(fmax(cx_norm(m.a), cx_norm(m.b)), fmax(cx_norm(m.c), cx_norm(m.d)));
  if (size > REFRACT_R(1e8)) {
    int e = ilogb(size) / 2;
    m.a = cx_make(ldexp(m.a.re, -e), ldexp(m.a.im, -e));
    m.b = cx_make(ldexp(m.b.re, -e), ldexp(m.b.im, -e));
    m.c = cx_make(ldexp(m.c.re, -e), ldexp(m.c.im, -e));
    m.d = cx_make(ldexp(m.d.re, -e), ldexp(m.d.im, -e));
    *exponent += e;
  }
  return m;
}

// M times the layer matrix [[co, l12], [l21, co]].
REFRACT_INLINE refract_film_cmatrix film_cx_step(refract_film_cmatrix m, refract_cx co,
                                                 refract_cx l12, refract_cx l21) {
  refract_film_cmatrix p;
  refract_cx x = cx_mul(m.a, co), y = cx_mul(m.b, l21);
  p.a = cx_make(x.re + y.re, x.im + y.im);
  x = cx_mul(m.a, l12), y = cx_mul(m.b, co);
  p.b = cx_make(x.re + y.re, x.im + y.im);
  x = cx_mul(m.c, co), y = cx_mul(m.d, l21);
  p.c = cx_make(x.re + y.re, x.im + y.im);
  x = cx_mul(m.c, l12), y = cx_mul(m.d, co);
  p.d = cx_make(x.re + y.re, x.im + y.im);
  return p;
}

// eta0 B - C and eta0 B + C of [B; C] = M [1; eta_t]: r's numerator and denominator.
REFRACT_INLINE void film_cx_quotient(refract_film_cmatrix m, refract_real eta0, refract_cx etat,
                                     refract_cx* num, refract_cx* den) {
  refract_cx b = cx_mul(m.b, etat), c = cx_mul(m.d, etat);
  b = cx_make(eta0 * (m.a.re + b.re), eta0 * (m.a.im + b.im));
  c = cx_make(m.c.re + c.re, m.c.im + c.im);
  *num = cx_make(b.re - c.re, b.im - c.im);
  *den = cx_make(b.re + c.re, b.im + c.im);
}

REFRACT_INLINE refract_film ray_film_absorbing(refract_film_incidence v, refract_ray_effects fx,
                                               __global const refract_real* table) {
  refract_film f = film_none();
  // From inside a conductor the ray is invalid (effects.cl, apply_conductor).
  if (!(v.g0 > REFRACT_R(0)) || (fx.conductor && v.leaving)) return f;
  refract_cx one = cx_make(REFRACT_R(1), REFRACT_R(0)), zero = cx_make(REFRACT_R(0), REFRACT_R(0));
  refract_film_cmatrix ms = {one, zero, zero, one}, mp = ms;
  int scale_s = 0, scale_p = 0;  // ms, mp are 2^-scale of the layers' products
  for (uint k = 0; k < fx.film_layers; ++k) {
    uint j = v.leaving ? fx.film_layers - 1 - k : k;
    __global const refract_real* layer = table + fx.film_at + REFRACT_FILM_LAYER_VALUES * j;
    refract_real nj, kj;
    film_layer_index(layer, table, fx.lambda, &nj, &kj);
    refract_cx eps, g = film_root(nj, kj, v.beta, &eps);
    refract_real scale = REFRACT_DIV(REFRACT_TWO_PI * layer[0], fx.lambda);
    refract_real dr = scale * g.re, di = fmax(scale * g.im, REFRACT_R(-20));  // the cap above
    refract_real c = cos(dr), sn = sin(dr), ch = cosh(di), sh = sinh(di);
    // cos(dr + i di) and i sin(dr + i di).
    refract_cx co = cx_make(c * ch, -sn * sh), isin = cx_make(-c * sh, sn * ch);
    refract_cx isin_over_g = cx_div(isin, g), isin_g = cx_mul(isin, g);
    ms = film_cx_step(ms, co, isin_over_g, isin_g);                              // eta = g
    mp = film_cx_step(mp, co, cx_div(isin_g, eps), cx_mul(isin_over_g, eps));  // eta = eps/g
    ms = film_cx_rescale(ms, &scale_s);
    mp = film_cx_rescale(mp, &scale_p);
  }
  refract_real nt = fx.conductor ? fx.metal_n : v.nt, kt = fx.conductor ? fx.metal_k : REFRACT_R(0);
  refract_cx eps_t, gt = film_root(nt, kt, v.beta, &eps_t);
  refract_cx etat_p = cx_div(eps_t, gt);
  refract_real eta0p = REFRACT_DIV(v.n0, v.cos_i);
  refract_cx ns, ds, np, dp;
  film_cx_quotient(ms, v.g0, gt, &ns, &ds);
  film_cx_quotient(mp, eta0p, etat_p, &np, &dp);
  refract_real ds2 = cx_norm(ds), dp2 = cx_norm(dp);
  f.rs = REFRACT_DIV(cx_norm(ns), ds2);
  f.rp = REFRACT_DIV(cx_norm(np), dp2);
  // T only into a dielectric the wave propagates in (gt real there, as eta_p).
  int through = !fx.conductor && v.nt * v.nt - v.beta > REFRACT_R(0);
  // |D|^2 of the products themselves is 2^(2 scale) times that of the scaled ones.
  f.ts = through ? ldexp(REFRACT_DIV(REFRACT_R(4) * v.g0 * gt.re, ds2), -2 * scale_s) : REFRACT_R(0);
  f.tp = through ? ldexp(REFRACT_DIV(REFRACT_R(4) * eta0p * etat_p.re, dp2), -2 * scale_p)
                 : REFRACT_R(0);
  if (REFRACT_POLARISATION) {
    refract_cx rs = cx_div(ns, ds), rp = cx_div(np, dp);
    // Into the library's exp(i(k.r - wt)): the complex conjugates of r_s, r_p and T's
    // power-weighted t_s* t_p = 4 n0 nt D_s conj(D_p)/(|D_s|^2 |D_p|^2) (the lossless path's);
    // r_p into polarisation.cl's basis: negated.
    f.rs_re = rs.re;
    f.rs_im = -rs.im;
    f.rp_re = -rp.re;
    f.rp_im = rp.im;
    refract_real w =
        through ? ldexp(REFRACT_DIV(REFRACT_R(4) * v.n0 * v.nt, ds2 * dp2), -scale_s - scale_p)
                : REFRACT_R(0);
    f.tx_re = w * (ds.re * dp.re + ds.im * dp.im);
    f.tx_im = -w * (ds.im * dp.re - ds.re * dp.im);
  }
  return f;
}

// The coated interface's R and T (s, p) for one ray: I towards the surface, N into the outside
// (eta1), indices as the ray sees them. Where no wave propagates in the far medium (TIR, grazing
// incidence) R = 1 and T = 0, as for the bare interface.
//
// The amplitudes (REFRACT_POLARISATION): the layer matrices above are written for phasors
// exp(i(wt - kz)) (Macleod's convention), the library's are exp(i(k.r - wt)) (docs/scenes.md,
// as polarisation.cl's cos_t = i kappa): every quantity is computed in the first, the evanescent
// ones included (g = -i|g| decays there), and the complex amplitudes are conjugated at the end,
// which maps one convention onto the other exactly. This method's p admittance n/cos gives r_p
// the opposite sign of polarisation.cl's basis (a bare interface: (eta0 - etat)/(eta0 + etat) =
// -(cos_i - eta cos_t)/(cos_i + eta cos_t)), so r_p is negated; t_p's sign agrees (both positive
// for a bare interface). T's t_s* t_p weighted by the power it carries: 4 sqrt(eta0s etats eta0p
// etatp) D_s conj(D_p) / (|D_s|^2 |D_p|^2) with D the denominators and sqrt(...) = n0 nt. Under
// TIR the substrate's admittances are -i|gt| (s) and +i nt^2/|gt| (p). Grazing incidence:
// r_s = r_p = -1.
REFRACT_INLINE refract_film ray_film(refract_vec3_x1 i, refract_vec3_x1 n, refract_real eta1,
                             refract_real eta2, refract_ray_effects fx,
                             __global const refract_real* table) {
  refract_film_incidence v = film_incidence(i, n, eta1, eta2);
  if (REFRACT_FILM_ABSORBING) return ray_film_absorbing(v, fx, table);
  refract_film f = film_none();
  int leaving = v.leaving;
  refract_real cos_i = v.cos_i, n0 = v.n0, nt = v.nt, beta = v.beta, g0 = v.g0;
  refract_real gt2 = nt * nt - beta;
  if (!(g0 > REFRACT_R(0))) return f;
  // Under TIR only the amplitudes (for polarisation) need the layers.
  if (!REFRACT_POLARISATION) {
    if (!(gt2 > REFRACT_R(0))) return f;
  }
  refract_film_matrix ms = {REFRACT_R(1), REFRACT_R(0), REFRACT_R(0), REFRACT_R(1)}, mp = ms;
  int es = 0, ep = 0;  // the matrices are ms 2^es and mp 2^ep (film_rescale)
  for (uint k = 0; k < fx.film_layers; ++k) {
    uint j = leaving ? fx.film_layers - 1 - k : k;
    __global const refract_real* layer = table + fx.film_at + REFRACT_FILM_LAYER_VALUES * j;
    refract_real nj = index_from_formula(layer + 1, fx.lambda);
    refract_real q = nj * nj - beta;
    // |g| floored so that eta_p = n^2/g stays finite at the layer's own critical angle.
    refract_real g = fmax(REFRACT_SQRT(fabs(q)), REFRACT_R(1e-12) * nj);
    refract_real phase = REFRACT_DIV(REFRACT_TWO_PI * layer[0] * g, fx.lambda);
    refract_real co, si, hs = g, hp = REFRACT_DIV(nj * nj, g);
    if (q > REFRACT_R(0)) {
      co = cos(phase);
      si = sin(phase);
    } else {
      phase = fmin(phase, REFRACT_R(20));
      co = cosh(phase);
      si = sinh(phase);
      hp = -hp;  // eta = i h: h_s = |g|, h_p = -n^2/|g|
    }
    refract_real sign = q > REFRACT_R(0) ? REFRACT_R(1) : REFRACT_R(-1);
    refract_film_matrix ls = {co, REFRACT_DIV(si, hs), sign * hs * si, co};
    refract_film_matrix lp = {co, REFRACT_DIV(si, hp), sign * hp * si, co};
    ms = film_rescale(film_multiply(ms, ls), &es);
    mp = film_rescale(film_multiply(mp, lp), &ep);
  }
  refract_real eta0p = REFRACT_DIV(n0, cos_i);
  if (!(gt2 > REFRACT_R(0))) {
    if (REFRACT_POLARISATION && gt2 == gt2) {  // not NaN
      // The substrate's admittances in the layers' convention exp(i(wt - kz)), where the
      // decaying wave has g = -i|g|: eta_s = -i|g|, eta_p = n^2/g = +i n^2/|g|.
      refract_real h = REFRACT_SQRT(-gt2);
      film_amplitude_evanescent(ms, g0, -h, &f.rs_re, &f.rs_im);
      film_amplitude_evanescent(mp, eta0p, REFRACT_DIV(nt * nt, h), &f.rp_re, &f.rp_im);
      // Into the library's exp(i(k.r - wt)): the complex conjugate; r_p into polarisation.cl's
      // basis: negated.
      f.rs_im = -f.rs_im;
      f.rp_re = -f.rp_re;
    }
    return f;
  }
  refract_real gt = REFRACT_SQRT(gt2);
  film_r_t(ms, g0, gt, &f.rs, &f.ts);
  film_r_t(mp, REFRACT_DIV(n0, cos_i), REFRACT_DIV(nt * nt, gt), &f.rp, &f.tp);
  // T = 4 eta0 etat / |denominator|^2 of the scaled matrices: scaled back (underflowing to 0
  // where the stack lets nothing through).
  f.ts = ldexp(f.ts, -2 * es);
  f.tp = ldexp(f.tp, -2 * ep);
  if (REFRACT_POLARISATION) {
    refract_real ds_re, ds_im, dp_re, dp_im;
    film_amplitude(ms, g0, gt, &f.rs_re, &f.rs_im, &ds_re, &ds_im);
    film_amplitude(mp, eta0p, REFRACT_DIV(nt * nt, gt), &f.rp_re, &f.rp_im, &dp_re, &dp_im);
    refract_real w = REFRACT_DIV(REFRACT_R(4) * n0 * nt, (ds_re * ds_re + ds_im * ds_im) *
                                                             (dp_re * dp_re + dp_im * dp_im));
    // w ds dp of the scaled denominators: 2^(es + ep) too large.
    f.tx_re = ldexp(w * (ds_re * dp_re + ds_im * dp_im), -(es + ep));
    f.tx_im = ldexp(w * (ds_im * dp_re - ds_re * dp_im), -(es + ep));
    // Into the library's exp(i(k.r - wt)): the complex conjugates of r_s, r_p and t_s* t_p;
    // r_p into polarisation.cl's basis: negated.
    f.rs_im = -f.rs_im;
    f.rp_re = -f.rp_re;
    f.tx_im = -f.tx_im;
  }
  return f;
}
