// Tests of the material catalogue, the dispersion formulas and the index tables. Expected indices
// come from publications (data sheets, measured tables, independent formulations), each cited
// where it is used, or are worked out by hand from the formula; none is computed by the code
// under test.
#include "refract/materials.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "refract/error.hpp"

namespace {

namespace mat = refract::materials;
using refract::ArgumentError;
using testing::HasSubstr;

const mat::Material& cat(const char* name) {
  return mat::from_catalogue(name);
}

// IAPWS R9-97, "Release on the Refractive Index of Ordinary Water Substance as a Function of
// Wavelength, Temperature and Pressure" (1997), eq. (A1): an independent formulation for water
// (Harvey, Gallagher, Levelt Sengers, J. Phys. Chem. Ref. Data 27, 761 (1998)). T in K, rho in
// kg/m^3, lambda in um.
double iapws_water(double T, double rho, double lambda_um) {
  const double a[] = {0.244257733,   9.74634476e-3, -3.73234996e-3, 2.68678472e-4,
                      1.58920570e-3, 2.45934259e-3, 0.900704920,    -1.66626219e-2};
  const double luv = 0.2292020, lir = 5.432937;
  const double d = rho / 1000, t = T / 273.15, L = lambda_um / 0.589, L2 = L * L;
  const double A = d * (a[0] + a[1] * d + a[2] * t + a[3] * L2 * t + a[4] / L2 +
                        a[5] / (L2 - luv * luv) + a[6] / (L2 - lir * lir) + a[7] * d * d);
  return std::sqrt((2 * A + 1) / (1 - A));
}

// Birch & Downs, Metrologia 30, 155 (1993), corrected in Metrologia 31, 315 (1994), eq. (3): the
// updated Edlen equation for standard air (dry, 15 degC, 101 325 Pa, 450 ppm CO2), vacuum
// wavenumber sigma in um^-1. An independent fit to the same physical standard as Ciddor's.
double birch_downs_air(double lambda_nm) {
  const double s2 = std::pow(1000 / lambda_nm, 2);
  return 1 + 1e-8 * (8342.54 + 2406147 / (130 - s2) + 15998 / (38.9 - s2));
}

// ---- Catalogue ----

TEST(MaterialCatalogue, HasTheDocumentedNamesInOrder) {
  std::vector<std::string> names;
  for (const auto& m : mat::catalogue()) names.push_back(m.name);
  EXPECT_THAT(names, testing::ElementsAre("vacuum", "air", "water", "N-BK7", "fused-silica",
                                          "diamond", "gold", "silver", "copper", "aluminium"));
  EXPECT_EQ(mat::find_in_catalogue("BK7"), nullptr);
  EXPECT_EQ(mat::find_in_catalogue("n-bk7"), nullptr);  // exact names only
  try {
    (void)mat::from_catalogue("glass");
    FAIL() << "no throw";
  } catch (const ArgumentError& e) {
    EXPECT_THAT(e.what(), HasSubstr("'glass'"));
    EXPECT_THAT(e.what(),
                HasSubstr("vacuum, air, water, N-BK7, fused-silica, diamond, gold, silver, copper, "
                          "aluminium"));
  }
}

TEST(MaterialCatalogue, EveryEntryCitesItsSourceAndHasARange) {
  for (const auto& m : mat::catalogue()) {
    EXPECT_FALSE(m.source.empty()) << m.name;
    EXPECT_LT(m.min_nm, m.max_nm) << m.name;
  }
}

TEST(MaterialCatalogue, VacuumIsExactlyOneEverywhere) {
  const auto& v = cat("vacuum");
  EXPECT_TRUE(v.is_constant());
  for (double nm : {1.0, 200.0, 587.56, 1e6}) EXPECT_EQ(v.index(nm), 1.0) << nm;
  EXPECT_EQ(v.range_text(), "all wavelengths");
}

TEST(MaterialCatalogue, NBK7MatchesTheSchottDataSheet) {
  // SCHOTT N-BK7 data sheet: n_d (587.56 nm) = 1.51680, n_F (486.13 nm) = 1.52238,
  // n_C (656.27 nm) = 1.51432, V_d = 64.17 (also in the refractiveindex.info record of the
  // Schott catalogue, specs/schott/optical/N-BK7.yml: nd 1.5168, Vd 64.17).
  const auto& g = cat("N-BK7");
  EXPECT_NEAR(g.index(587.56), 1.51680, 1e-5);
  EXPECT_NEAR(g.index(486.13), 1.52238, 1e-5);
  EXPECT_NEAR(g.index(656.27), 1.51432, 1e-5);
  const double vd = (g.index(587.56) - 1) / (g.index(486.13) - g.index(656.27));
  EXPECT_NEAR(vd, 64.17, 0.01);
  EXPECT_EQ(g.range_text(), "300-2500 nm");
}

TEST(MaterialCatalogue, FusedSilicaMatchesMalitsonsTable) {
  // I. H. Malitson, J. Opt. Soc. Am. 55, 1205 (1965), Table I: the index his formula gives (6
  // decimals) and the measured mean of three specimens (formula + printed residual x 1e-6):
  //   587.561 nm: 1.458464, residual +6;  486.133 nm: 1.463126, +4;  656.272 nm: 1.456367, +3.
  const auto& s = cat("fused-silica");
  struct Row {
    double nm, computed;
    int residual;
  };
  for (const Row& r :
       {Row{587.561, 1.458464, 6}, Row{486.133, 1.463126, 4}, Row{656.272, 1.456367, 3}}) {
    EXPECT_NEAR(s.index(r.nm), r.computed, 1e-6) << r.nm;
    EXPECT_NEAR(s.index(r.nm), r.computed + r.residual * 1e-6, 1e-5) << r.nm;
  }
  EXPECT_NEAR(s.index(587.56), 1.45846, 1e-5);  // the usual quoted n_d
}

TEST(MaterialCatalogue, WaterMatchesTheIapwsFormulation) {
  // First check the transcription of IAPWS R9-97 against its own published check values
  // (T = 298.15 K, rho = 997.047435 kg/m^3; T = 773.15 K, rho = 30.4758534 kg/m^3).
  ASSERT_NEAR(iapws_water(298.15, 997.047435, 0.2265), 1.39277824, 5e-9);
  ASSERT_NEAR(iapws_water(298.15, 997.047435, 0.5893), 1.33285819, 5e-9);
  ASSERT_NEAR(iapws_water(773.15, 30.4758534, 0.5893), 1.00949307, 5e-9);
  // Water at 20 degC and 101.325 kPa has rho = 998.207 kg/m^3 (IAPWS-95); a 0.001 kg/m^3
  // uncertainty moves n by 3e-7. Daimon & Masumura's fit and IAPWS agree to a few 1e-6.
  const auto& w = cat("water");
  for (double nm : {587.56, 486.13, 656.27})
    EXPECT_NEAR(w.index(nm), iapws_water(293.15, 998.207, nm / 1000), 1e-5) << nm;
  EXPECT_NEAR(w.index(587.56), 1.3334, 5e-5);  // refractiveindex.info, Daimon 20.0 C: 1.3334
}

TEST(MaterialCatalogue, WaterRelativeToAirIsTheFamiliar133299) {
  // n_D^20 = 1.33299 for water (ICUMSA's zero-Brix point; "n20/D = 1.33299"): relative to room
  // air at the sodium D line, 589.3 nm in air. The catalogue's absolute index divided by air's
  // at the same vacuum wavelength gives it, within the 1e-5 that lab air (20 degC, humid) differs
  // from standard air.
  const auto& air = cat("air");
  const double vacuum_nm = 589.3 * air.index(589.3 * 1.000277);
  EXPECT_NEAR(cat("water").index(vacuum_nm) / air.index(vacuum_nm), 1.33299, 3e-5);
}

TEST(MaterialCatalogue, AirMatchesBirchAndDowns) {
  // Standard air, the conditions of Ciddor's formula: n - 1 = 2.77e-4 at the d line.
  const auto& a = cat("air");
  for (double nm : {587.56, 486.13, 656.27, 404.66})
    EXPECT_NEAR(a.index(nm), birch_downs_air(nm), 2e-9) << nm;
  EXPECT_NEAR(a.index(587.56), 1.000277, 5e-7);
  EXPECT_FALSE(a.is_constant());
}

TEST(MaterialCatalogue, DiamondMatchesPublishedValues) {
  // n_d = 2.4175 (refractiveindex.info, Handbook of Optics formula: 2.41748 at 0.5876 um);
  // gemmology (GIA): n_D = 2.417 at 589.3 nm and dispersion n_G - n_B (430.8 - 686.7 nm) = 0.044.
  const auto& d = cat("diamond");
  EXPECT_NEAR(d.index(587.56), 2.4175, 5e-5);
  EXPECT_NEAR(d.index(589.3), 2.417, 5e-4);
  EXPECT_NEAR(d.index(430.8) - d.index(686.7), 0.044, 5e-4);
}

TEST(MaterialCatalogue, OutsideTheValidityRangeIsAnErrorNamingMaterialAndRange) {
  struct Case {
    const char* name;
    double below, above;
    const char* range;
  };
  for (const Case& c :
       {Case{"air", 229, 1691, "230-1690 nm"}, Case{"water", 181, 1130, "182-1129 nm"},
        Case{"N-BK7", 299, 2501, "300-2500 nm"}, Case{"fused-silica", 209, 6701, "210-6700 nm"},
        Case{"diamond", 225, 761, "226-760 nm"}}) {
    const auto& m = cat(c.name);
    EXPECT_NO_THROW((void)m.index(m.min_nm)) << c.name;
    EXPECT_NO_THROW((void)m.index(m.max_nm)) << c.name;
    for (double nm : {c.below, c.above, std::numeric_limits<double>::quiet_NaN()}) {
      try {
        (void)m.index(nm);
        ADD_FAILURE() << c.name << " at " << nm << ": no throw";
      } catch (const ArgumentError& e) {
        EXPECT_THAT(e.what(), HasSubstr(std::string("'") + c.name + "'"));
        EXPECT_THAT(e.what(), HasSubstr(c.range));
      }
    }
  }
}

// ---- Formulas and their POD ----

TEST(MaterialFormula, CauchyWorkedByHand) {
  // l = 0.5 um: 1/l^2 = 4, 1/l^4 = 16: n = 1.5 + 0.004*4 + 0.0001*16 = 1.5176.
  const auto m = mat::cauchy("c", 1.5, 0.004, 0.0001, 300, 1000, "test");
  EXPECT_NEAR(m.index(500), 1.5176, 1e-15);
  EXPECT_EQ(m.formula.kind, 1);
  EXPECT_EQ(m.formula.terms, 2);
  EXPECT_EQ(m.formula.a, 1.5);
  EXPECT_EQ(m.formula.b[0], 0.004);
  EXPECT_EQ(m.formula.b[1], 0.0001);
  EXPECT_FALSE(m.is_constant());
  EXPECT_TRUE(mat::cauchy("flat", 1.4, 0, 0, 300, 1000, "test").is_constant());
}

TEST(MaterialFormula, SellmeierWorkedByHand) {
  const double B1[] = {1}, C0[] = {0}, Cq[] = {0.25};
  // C = 0: n^2 = 1 + B at every wavelength.
  EXPECT_NEAR(mat::sellmeier("s", B1, C0, 100, 2000, "t").index(700), std::sqrt(2.0), 1e-15);
  // l = 1 um, C = 0.25: n^2 = 1 + 1/(1 - 0.25) = 7/3.
  const auto m = mat::sellmeier("s", B1, Cq, 600, 2000, "t");
  EXPECT_NEAR(m.index(1000), std::sqrt(7.0 / 3), 1e-15);
  // Below the resonance (l^2 < C) n^2 can be negative: reported, not NaN.
  const auto wide = mat::sellmeier("w", B1, Cq, 100, 2000, "t");
  EXPECT_THROW((void)wide.index(450), ArgumentError);  // n^2 = 1 + 0.2025/(0.2025 - 0.25) < 0
}

TEST(MaterialFormula, GasWorkedByHand) {
  // l = 1 um: n - 1 = 1e-3/(101 - 1) = 1e-5 (n itself rounds to within an ulp of 1, 2.2e-16).
  const double B[] = {1e-3}, C[] = {101};
  const auto m = mat::gas("g", B, C, 200, 2000, "t");
  EXPECT_NEAR(m.index(1000), 1 + 1e-5, 2.3e-16);
  EXPECT_EQ(m.formula.kind, 3);
}

TEST(MaterialFormula, CatalogueFormulasHaveZeroedUnusedEntries) {
  const auto& f = cat("N-BK7").formula;
  EXPECT_EQ(f.kind, 2);
  EXPECT_EQ(f.terms, 3);
  EXPECT_EQ(f.a, 0.0);
  EXPECT_EQ(f.b[3], 0.0);
  EXPECT_EQ(f.c[3], 0.0);
  EXPECT_EQ(f.b[0], 1.03961212);
  EXPECT_EQ(f.c[2], 103.560653);
  // Malitson's resonance wavelengths are squared.
  EXPECT_EQ(cat("fused-silica").formula.c[0], 0.0684043 * 0.0684043);
  EXPECT_EQ(cat("vacuum").formula.kind, 0);
  EXPECT_EQ(cat("vacuum").formula.a, 1.0);
  EXPECT_EQ(cat("air").formula.kind, 3);
  EXPECT_EQ(cat("water").formula.terms, 4);
}

TEST(MaterialFormula, SameFormulaComparesEveryCoefficient) {
  EXPECT_TRUE(mat::same_formula(mat::constant("a", 1.5).formula, mat::constant("b", 1.5).formula));
  EXPECT_FALSE(
      mat::same_formula(mat::constant("a", 1.5).formula, mat::constant("b", 1.5000001).formula));
  EXPECT_FALSE(mat::same_formula(cat("N-BK7").formula, cat("fused-silica").formula));
  EXPECT_TRUE(mat::same_formula(cat("water").formula, cat("water").formula));
}

TEST(MaterialFormula, ConstructorsRejectBadCoefficients) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (double n : {0.0, -1.5, nan, inf}) EXPECT_THROW(mat::constant("x", n), ArgumentError) << n;
  const double B5[] = {1, 1, 1, 1, 1}, C5[] = {0, 0, 0, 0, 0};
  const double B2[] = {1, 1}, C1[] = {0}, Cneg[] = {-0.1};
  const double B1[] = {1}, Cnan[] = {nan};
  EXPECT_THROW(mat::sellmeier("x", B5, C5, 300, 900, "t"), ArgumentError);
  EXPECT_THROW(mat::sellmeier("x", B2, C1, 300, 900, "t"), ArgumentError);
  EXPECT_THROW(mat::sellmeier("x", B1, Cneg, 300, 900, "t"), ArgumentError);
  EXPECT_THROW(mat::sellmeier("x", B1, Cnan, 300, 900, "t"), ArgumentError);
  EXPECT_THROW(mat::gas("x", B1, Cneg, 300, 900, "t"), ArgumentError);
  EXPECT_THROW(mat::cauchy("x", 1.5, 0, 0, 900, 300, "t"), ArgumentError);  // empty range
  try {
    mat::sellmeier("my-glass", B2, C1, 300, 900, "t");
    FAIL() << "no throw";
  } catch (const ArgumentError& e) {
    EXPECT_THAT(e.what(), HasSubstr("'my-glass'"));
  }
}

// ---- Index bounds over a range ----

TEST(MaterialRange, BoundsOfAMonotoneIndexAreAtTheEnds) {
  const auto& g = cat("N-BK7");
  const mat::IndexBounds b = mat::index_bounds(g, 400, 700);
  EXPECT_EQ(b.min_n, g.index(700));
  EXPECT_EQ(b.min_at_nm, 700);
  EXPECT_EQ(b.max_n, g.index(400));
  EXPECT_EQ(b.max_at_nm, 400);
}

TEST(MaterialRange, InteriorMinimumIsFoundAndRefined) {
  // n = 1.5 - 0.02 x + 0.005 x^2 with x = 1/l^2 has its minimum at x = 2 (l = 1/sqrt(2) um =
  // 707.107 nm): n = 1.5 - 0.04 + 0.02 = 1.48.
  const auto m = mat::cauchy("dip", 1.5, -0.02, 0.005, 300, 2000, "t");
  const mat::IndexBounds b = mat::index_bounds(m, 400, 1000);
  EXPECT_NEAR(b.min_n, 1.48, 1e-12);
  EXPECT_NEAR(b.min_at_nm, 1000 / std::sqrt(2.0), 1e-3);
}

TEST(MaterialRange, DipNarrowerThanTwoGridIntervalsIsFound) {
  // Grid step 200/2048 = 0.098 nm; the dip is about one step wide and between grid points.
  const auto f = [](double x) { return -std::exp(-std::pow((x - 500.0437) / 0.1, 2)); };
  const mat::RangeMinimum m = mat::minimum_over(f, 400, 600);
  EXPECT_LT(m.value, -0.999999);
  EXPECT_NEAR(m.at_nm, 500.0437, 1e-4);
}

TEST(MaterialRange, RangeLeavingValidityNamesTheMaterial) {
  try {
    (void)mat::index_bounds(cat("water"), 150, 700);
    FAIL() << "no throw";
  } catch (const ArgumentError& e) {
    EXPECT_THAT(e.what(), HasSubstr("'water'"));
    EXPECT_THAT(e.what(), HasSubstr("182-1129 nm"));
  }
}

// ---- Tables ----

TEST(MaterialTable, ConstantIndexHasOnlyItsFloatRoundingError) {
  EXPECT_EQ(mat::tabulate(mat::constant("c", 1.5), 400, 700, 2).max_error, 0.0);  // exact in float
  const double rounding = std::abs(static_cast<double>(static_cast<float>(1.333)) - 1.333);
  ASSERT_GT(rounding, 0);
  EXPECT_EQ(mat::tabulate(mat::constant("c", 1.333), 400, 700, 7).max_error, rounding);
}

TEST(MaterialTable, InterpolationErrorFollowsTheLinearBound) {
  // n = 1.5 + B/l^2, lambda in nm: n = 1.5 + 1e6 B / lambda^2, n'' = 6e6 B / lambda^4, largest at
  // 400 nm. Linear interpolation errs by at most h^2/8 max|n''| (plus float rounding, < 6e-8);
  // the first interval, where n'' is largest, comes within 80 % of the bound.
  const double B = 0.01;
  const auto m = mat::cauchy("c", 1.5, B, 0, 300, 1000, "t");
  const double second = 6e6 * B / std::pow(400.0, 4);
  for (int samples : {11, 21, 41}) {
    const double h = 400.0 / (samples - 1);
    const double bound = h * h / 8 * second;
    const mat::IndexTable t = mat::tabulate(m, 400, 800, samples);
    EXPECT_EQ(t.n.size(), static_cast<std::size_t>(samples));
    EXPECT_LE(t.max_error, bound + 6e-8) << samples;
    EXPECT_GE(t.max_error, 0.5 * bound) << samples;
  }
}

TEST(MaterialTable, NodesHoldTheFloatIndexAndInterpolationIsLinear) {
  const auto& g = cat("N-BK7");
  const mat::IndexTable t = mat::tabulate(g, 400, 700, 4);  // nodes 400, 500, 600, 700
  EXPECT_EQ(t.n[1], static_cast<float>(g.index(500)));
  EXPECT_EQ(t.interpolate(500), static_cast<double>(t.n[1]));
  EXPECT_DOUBLE_EQ(t.interpolate(550), (static_cast<double>(t.n[1]) + t.n[2]) / 2);
  EXPECT_EQ(t.interpolate(300), static_cast<double>(t.n[0]));  // clamped
}

TEST(MaterialTable, ChooseSamplesFindsTheFewestThatMeetTheBound) {
  for (double bound : {1e-5, 1e-6}) {
    const int s = mat::choose_table_samples(cat("N-BK7"), 400, 700, bound);
    EXPECT_LE(mat::tabulate(cat("N-BK7"), 400, 700, s).max_error, bound) << bound;
    EXPECT_GT(mat::tabulate(cat("N-BK7"), 400, 700, s - 1).max_error, bound) << bound;
  }
}

TEST(MaterialTable, UnreachableBoundIsAnError) {
  // Below half a float ulp of n (6e-8 for 1 <= n < 2) no table can meet the bound.
  try {
    (void)mat::choose_table_samples(cat("N-BK7"), 400, 700, 1e-9);
    FAIL() << "no throw";
  } catch (const ArgumentError& e) {
    EXPECT_THAT(e.what(), HasSubstr("'N-BK7'"));
    EXPECT_THAT(e.what(), HasSubstr("float"));
  }
  EXPECT_THROW((void)mat::choose_table_samples(cat("N-BK7"), 400, 700, 0), ArgumentError);
  EXPECT_THROW((void)mat::tabulate(cat("N-BK7"), 400, 700, 1), ArgumentError);
  EXPECT_THROW((void)mat::tabulate(cat("N-BK7"), 200, 700, 10), ArgumentError);  // below 300 nm
}

}  // namespace
