// refract: the kernel text: the embedded files (or REFRACT_KERNEL_DIR's), the device functions
// for users' kernels, and the batch program of one configuration, put together from the pieces it
// uses (as CLBlast picks its kernel variants) rather than selected by build macros.
#include "refract/kernel_source.hpp"

#include <sys/stat.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <span>
#include <sstream>
#include <utility>

#include "refract/engine.hpp"
#include "refract/error.hpp"

namespace refract {
namespace detail {
extern const std::pair<std::string_view, std::string_view> embedded_kernels[];
extern const std::size_t embedded_kernel_count;
}  // namespace detail

namespace {

// The files of one lane set that refract_device.h hands out too, in dependency order: compiled
// once per lane count (see kernels/types/lanes.h).
constexpr std::string_view kDeviceLaneFiles[] = {
    "types/lanes.h",       "types/vec3.cl",        "layouts/octahedral.cl",
    "formulas/reflect.cl", "formulas/heckbert.cl", "formulas/whitted.cl",
    "formulas/other.cl",   "formulas/fresnel.cl",  "formulas/conductor.cl"};

std::string with_line_marker(std::string_view name) {
  // Build logs then name the kernel file and line, not a position in the concatenation.
  return "#line 1 \"" + std::string(name) + "\"\n" + kernel_file(name) + "\n";
}

/// One lane set: the device functions for `lanes` rays per value, then `more` (files of the batch
/// program that are written per lane set too).
std::string lane_set(int lanes, std::span<const std::string_view> more = {}) {
  std::string s = "#undef REFRACT_LANES\n#define REFRACT_LANES " + std::to_string(lanes) + "\n";
  for (std::string_view f : kDeviceLaneFiles) s += with_line_marker(f);
  for (std::string_view f : more) s += with_line_marker(f);
  return s;
}

std::string read_file(const std::filesystem::path& path, bool& found) {
  // A named pipe or device in the folder would block open() (or never end): refused unopened.
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode))
    throw Error("kernel file " + path.string() + " (REFRACT_KERNEL_DIR) is not a regular file" +
                (S_ISFIFO(st.st_mode) ? " but a named pipe" : "") +
                "; unset REFRACT_KERNEL_DIR to use the kernels embedded in the library");
  std::ifstream in(path, std::ios::binary);
  found = static_cast<bool>(in);
  if (!found) return {};
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace

std::string kernel_file(std::string_view name) {
  if (const char* dir = std::getenv("REFRACT_KERNEL_DIR"); dir != nullptr && *dir != '\0') {
    // A folder laid out like the embedded files (subfolders included), e.g. the source tree's
    // kernels/: the headers it shares with the host (outputs.h, orientation.h) are then read
    // from ../include/refract/.
    const std::filesystem::path path = std::filesystem::path(dir) / name;
    bool found = false;
    std::string text = read_file(path, found);
    if (!found && !std::filesystem::path(name).has_parent_path())
      text = read_file(std::filesystem::path(dir) / ".." / "include" / "refract" / name, found);
    if (!found)
      throw Error("cannot read kernel file " + path.string() + " (REFRACT_KERNEL_DIR=" + dir +
                  "); unset REFRACT_KERNEL_DIR to use the "
                  "kernels embedded in the library");
    return text;
  }
  for (std::size_t i = 0; i < detail::embedded_kernel_count; ++i)
    if (detail::embedded_kernels[i].first == name)
      return std::string(detail::embedded_kernels[i].second);
  throw Error("no kernel file named '" + std::string(name) + "' is embedded in the library");
}

std::vector<std::string> embedded_kernel_files() {
  std::vector<std::string> names;
  for (std::size_t i = 0; i < detail::embedded_kernel_count; ++i)
    names.emplace_back(detail::embedded_kernels[i].first);
  return names;
}

namespace {
// Clang (PoCL and most drivers) warns at every call that passes a 16-lane vector on a CPU
// without AVX-512 ("AVX vector argument ... changes the ABI", -Wpsabi): hundreds of lines on the
// user's stderr for the first build of a kernel. Every call here is inside one program and
// inlined, so no ABI boundary is crossed; the warning is switched off for this text alone (a
// push and a pop around it, so a user's own code that includes it keeps the warning).
constexpr std::string_view kQuietAbiPush =
    "#ifdef __clang__\n#pragma clang diagnostic push\n"
    "#pragma clang diagnostic ignored \"-Wpsabi\"\n#endif\n";
constexpr std::string_view kQuietAbiPop =
    "#ifdef __clang__\n#pragma clang diagnostic pop\n#endif\n";
}  // namespace

std::string device_functions_source() {
  std::string s(kQuietAbiPush);
  s += with_line_marker("types/refract_types.h");
  for (int lanes : {1, 4, 8, 16}) s += lane_set(lanes);
  s += kQuietAbiPop;
  return s;
}

std::string batch_program_source(const KernelConfig& config) {
  // Appended in order (the files are read in this order too: a missing one is the first
  // named). Per lane set, after the device functions: the result of a lane set, the loads and
  // stores of the layout chosen, the stores of the outputs (kernels/trace.cl lists the pieces).
  const std::string_view layout_file = info(config.layout).kernel_file;
  // REFRACT_BATCH_PROGRAM: trace_rays.cl sets T under TIR by the policy, so the formulas leave it
  // (kernels/types/vec3.cl, refract_zero_where3).
  std::string s = "#define REFRACT_BATCH_PROGRAM 1\n";
  s += kQuietAbiPush;  // the whole program: nothing of it is a user's
  for (std::string_view f :
       {"types/refract_types.h", "orientation.h", "outputs.h", "effects.h", "layouts/vector_io.cl"})
    s += with_line_marker(f);
  // Lane set 1 always (one-ray builds and the tail of the others), then the work-item's width.
  // The effect table's reader and the effects it feeds only where an effect of the build reads
  // the table (include/refract/effects.h).
  const bool effects = reads_effect_table(config);
  // Polarisation (the Stokes vectors of R and T) likewise only where it is asked for.
  std::vector<std::string_view> files = {"trace_rays.cl", layout_file, "outputs.cl"};
  if (effects) files.push_back("effects.cl");
  if (config.polarisation) files.push_back("polarisation.cl");
  s += lane_set(1, files);
  // The per-ray lookups (one ray at a time), then the effects' gathers and applies of each lane
  // set (effect_lanes.cl), which call them: lane set 1's here, the work-item's width's with its
  // lane set.
  s += with_line_marker("indices.cl");
  if (effects) s += with_line_marker("effect_tables.cl");
  const bool lanes = effects || config.polarisation;
  if (lanes) s += with_line_marker("effect_lanes.cl");
  if (lanes) files.push_back("effect_lanes.cl");
  if (config.rays_per_item != 1) s += lane_set(config.rays_per_item, files);
  s += with_line_marker("trace.cl");
  return s;
}

}  // namespace refract
