// refract command line: reading the per-ray input files of `refract trace` (--incident, --normal,
// --wavelength, --interface). Each input says which element types and shapes it takes, and every
// refusal lists exactly those. Directions come as (n,3) rows (packed), (n,4) rows whose w is
// ignored (xyzw), or (3,n) planes (planar), in float16, float32 or float64; a single row of
// --normal stands for every ray. refract::npy reads the file (it does not read 2-byte types yet:
// float16, int16 and uint16 are read here, with the same checks).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "refract/layout.hpp"

namespace refract::cli::inputs {

/// The element type a direction file stores.
enum class Stored { float16, float32, float64 };
const char* to_string(Stored s);

/// A file of directions as stored: its layout (packed (n,3), xyzw (n,4) or planar (3,n)), the
/// element type and the values, not yet converted.
struct VectorFile {
  std::string file, flag;
  Stored stored = Stored::float32;
  Layout layout = Layout::packed;
  std::vector<std::size_t> shape;
  std::size_t count = 0;                ///< Vectors.
  std::vector<std::uint16_t> binary16;  ///< float16: the bits
  std::vector<float> f32;
  std::vector<double> f64;

  /// "(n,4) float64", for the summary.
  std::string form() const;
};

/// Reads an --incident or --normal file. Throws UsageError naming the file and flag for a file
/// refract cannot read, an element type other than float16, float32 or float64, or a shape
/// other than (n,3), (n,4) and (3,n). An (n,3) array is read as rows even where n = 3 (and an
/// (n,4) one where n = 3): the planar reading is taken only where the rows cannot be rays.
VectorFile read_vectors(const std::string& file, const char* flag);

/// The file's vectors as packed xyz in Real (float rounds float64 to nearest), `count` of them:
/// a file holding one vector gives it to every ray (broadcast).
template <class Real>
std::vector<Real> packed(const VectorFile& v, std::size_t count);

/// --wavelength: (n,) float32 or float64, as doubles.
std::vector<double> read_wavelengths(const std::string& file);

/// --interface: (n,) of any integer type (int8 to int64, uint8 to uint64), as int64.
std::vector<std::int64_t> read_interfaces(const std::string& file);

/// (n, 4) float32 or float64 .npy: each ray's Stokes vector (its own frame, <refract/outputs.h>),
/// row-major: S0, S1, S2, S3 of ray 0, then ray 1, ...
std::vector<double> read_stokes(const std::string& file);

/// --path-length: (n,) float32 or float64 .npy, each ray's path (mm) through the medium it
/// enters (Beer-Lambert, the transmittance output); refuses a non-finite or negative value,
/// naming its element.
std::vector<double> read_path_lengths(const std::string& file);

}  // namespace refract::cli::inputs
