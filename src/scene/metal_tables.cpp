// The catalogue's conductors: published n, k tables over the visible range, as printed by their
// sources (wavelength in um, n, k), transcribed from the refractiveindex.info database (public
// domain, CC0 1.0; files main/<metal>/nk/<author>.yml), rows from just below 380 nm to just
// above 780 nm so that the whole visible range lies inside each table. The kernels interpolate
// linearly between rows (kernels/effect_tables.cl), as materials::Material::complex_index does.
#include "metal_tables.hpp"

namespace refract::materials::detail {

namespace {

// P. B. Johnson and R. W. Christy, "Optical constants of the noble metals", Phys. Rev. B 6,
// 4370-4379 (1972), doi:10.1103/PhysRevB.6.4370, Table I; room temperature, films 18.5-50 nm.
constexpr MetalRow kGold[] = {{0.3542, 1.50, 1.866}, {0.3679, 1.48, 1.895}, {0.3815, 1.46, 1.933},
                              {0.3974, 1.47, 1.952}, {0.4133, 1.46, 1.958}, {0.4305, 1.45, 1.948},
                              {0.4509, 1.38, 1.914}, {0.4714, 1.31, 1.849}, {0.4959, 1.04, 1.833},
                              {0.5209, 0.62, 2.081}, {0.5486, 0.43, 2.455}, {0.5821, 0.29, 2.863},
                              {0.6168, 0.21, 3.272}, {0.6595, 0.14, 3.697}, {0.7045, 0.13, 4.103},
                              {0.7560, 0.14, 4.542}, {0.8211, 0.16, 5.083}};
constexpr MetalRow kSilver[] = {{0.3542, 0.10, 1.419}, {0.3679, 0.07, 1.657}, {0.3815, 0.05, 1.864},
                                {0.3974, 0.05, 2.070}, {0.4133, 0.05, 2.275}, {0.4305, 0.04, 2.462},
                                {0.4509, 0.04, 2.657}, {0.4714, 0.05, 2.869}, {0.4959, 0.05, 3.093},
                                {0.5209, 0.05, 3.324}, {0.5486, 0.06, 3.586}, {0.5821, 0.05, 3.858},
                                {0.6168, 0.06, 4.152}, {0.6595, 0.05, 4.483}, {0.7045, 0.04, 4.838},
                                {0.7560, 0.03, 5.242}, {0.8211, 0.04, 5.727}};
constexpr MetalRow kCopper[] = {{0.3542, 1.37, 1.916}, {0.3679, 1.36, 1.975}, {0.3815, 1.33, 2.045},
                                {0.3974, 1.32, 2.116}, {0.4133, 1.28, 2.207}, {0.4305, 1.25, 2.305},
                                {0.4509, 1.24, 2.397}, {0.4714, 1.25, 2.483}, {0.4959, 1.22, 2.564},
                                {0.5209, 1.18, 2.608}, {0.5486, 1.02, 2.577}, {0.5821, 0.70, 2.704},
                                {0.6168, 0.30, 3.205}, {0.6595, 0.22, 3.747}, {0.7045, 0.21, 4.205},
                                {0.7560, 0.24, 4.665}, {0.8211, 0.26, 5.180}};
// A. D. Rakic, "Algorithm for the determination of intrinsic optical constants of metal films:
// application to aluminum", Appl. Opt. 34, 4755-4767 (1995), doi:10.1364/AO.34.004755.
constexpr MetalRow kAluminium[] = {
    {0.36466, 0.39877, 4.3957}, {0.41328, 0.52135, 5.0008}, {0.44280, 0.60790, 5.3676},
    {0.47687, 0.72780, 5.7781}, {0.51660, 0.87340, 6.2418}, {0.56357, 1.0728, 6.7839},
    {0.61993, 1.3660, 7.4052},  {0.65225, 1.5724, 7.7354},  {0.68881, 1.8301, 8.0601},
    {0.72932, 2.1606, 8.3565},  {0.77491, 2.6154, 8.4914},  {0.79478, 2.7675, 8.3866}};

constexpr const char* kJohnsonChristy =
    "P. B. Johnson and R. W. Christy, Phys. Rev. B 6, 4370-4379 (1972), "
    "doi:10.1103/PhysRevB.6.4370, Table I (refractiveindex.info main/";

}  // namespace

const std::vector<MetalTable>& metal_tables() {
  static const std::vector<MetalTable> tables = {
      {"gold", kGold, std::string(kJohnsonChristy) + "Au/nk/Johnson.yml)"},
      {"silver", kSilver, std::string(kJohnsonChristy) + "Ag/nk/Johnson.yml)"},
      {"copper", kCopper, std::string(kJohnsonChristy) + "Cu/nk/Johnson.yml)"},
      {"aluminium", kAluminium,
       "A. D. Rakic, Appl. Opt. 34, 4755-4767 (1995), doi:10.1364/AO.34.004755 "
       "(refractiveindex.info main/Al/nk/Rakic.yml)"},
  };
  return tables;
}

}  // namespace refract::materials::detail
