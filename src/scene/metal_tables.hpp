// The published n, k tables of the catalogue's conductors (metal_tables.cpp cites each).
#pragma once

#include <span>
#include <string>
#include <vector>

namespace refract::materials::detail {

struct MetalRow {
  double um, n, k;  ///< vacuum wavelength in um, as the sources print it; n + ik
};

struct MetalTable {
  const char* name;
  std::span<const MetalRow> rows;
  std::string source;
};

const std::vector<MetalTable>& metal_tables();

}  // namespace refract::materials::detail
