// `refract trace`: the one trace pipeline (src/cli/trace_pipeline.cpp) behind the command and its
// flags (src/cli/trace.cpp). Every trace is a scene traced by a SceneTracer
// (refract/scene_tracer.hpp): the scene of --scene FILE, or one interface built from
// --material1/--material2 or --eta1/--eta2 with scene::Builder. From there on every run is the
// same: the rays and per-ray arrays are checked, traced with only the effects the scene calls
// for, checked again (non-finite results, sanity figures), written in one io::OutputTransaction
// and summarised (text or --json).
//
// Conventions (refract/conventions.hpp): I points TOWARDS the surface; N is unit and points INTO
// medium 1, the interface's `outside` (index --eta1 or --material1); medium 2 (`inside`, --eta2
// or --material2) is on the other side. A ray with I·N > 0 leaves medium 2 (eta = eta2/eta1);
// every other ray, I·N = +0 and -0 included, enters it (eta = eta1/eta2): refract::leaving().
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "refract/conventions.hpp"
#include "refract/layout.hpp"
#include "refract/materials.hpp"

namespace refract::cli::tracing {

/// Every flag of `refract trace`, as given.
struct TraceArgs {
  std::string incident_file, normal_file, out_dir;
  double eta1 = 0, eta2 = 0;
  std::string method = "heckbert", form = "stable", precision = "float";
  std::size_t generate = 0;
  std::uint64_t seed = 1;
  bool json = false;
  bool quiet = false;  ///< --quiet: no device line, effect lines or progress on stderr.
  std::string layout;  ///< --layout; empty: the input files' own.
  // The scene flags.
  std::string scene_file, material1, material2, wavelength_file, interface_file, fresnel, outputs,
      stokes_file, path_length_file;
  // Which of the optional flags were given (filled in after parsing).
  bool has_incident = false, has_generate = false, has_out = false, has_eta1 = false,
       has_eta2 = false, has_scene = false, has_material1 = false, has_material2 = false,
       has_wavelength = false, has_interface = false, has_fresnel = false, has_outputs = false,
       has_layout = false, has_stokes = false, has_path_length = false;

  /// Whether a scene flag was given. Only then are the scene and its effects printed to stderr
  /// (unless --quiet): the plain trace of --eta1/--eta2 (T, R and the status) goes through a
  /// scene too, silently.
  bool scene_flags() const {
    return has_scene || has_material1 || has_material2 || has_wavelength || has_interface ||
           has_fresnel || has_outputs;
  }
};

/// A medium of the built scene: a catalogue material, or a constant index (given as a number to
/// --material1/2, or by --eta1/2). The builder names a constant one medium1 or medium2, since a
/// catalogue name cannot be redefined.
struct Medium {
  std::string flag, text;  ///< As given: "--material1 N-BK7", "--eta2 1.5".
  const materials::Material* catalogue = nullptr;
  double index = 0;
};

/// `refract trace` in the library's types: every flag parsed and checked once, at the door
/// (make_trace_request), each message naming its flag. The pipeline reads only this: what is
/// left for it to check depends on the files' contents or the scene.
struct TraceRequest {
  Method method = Method::heckbert;
  Form form = Form::stable;
  Precision precision = Precision::float32;
  /// The rays: read from --incident and --normal, or --generate N drawn with --seed.
  struct RayFiles {
    std::string incident, normal;
  };
  std::optional<RayFiles> ray_files;
  std::optional<std::size_t> generate;
  std::uint64_t seed = 1;
  /// Medium 1 (N points into it) and medium 2 of a built scene, from --eta1/--eta2 or
  /// --material1/--material2, their numeric indices checked for the precision; empty with
  /// --scene.
  std::optional<std::pair<Medium, Medium>> media;
  std::optional<std::string> scene_file;
  std::optional<std::vector<std::string>> outputs;  ///< --outputs: each a known output, once.
  std::optional<FresnelModel> fresnel;              ///< --fresnel: exact or schlick.
  std::optional<Layout> layout;  ///< --layout, one the precision's storage can hold.
  std::optional<std::string> wavelength_file, interface_file, stokes_file, path_length_file;
  std::optional<std::string> out_dir;
  bool json = false;
  bool quiet = false;
  /// A scene flag was given: only then are the scene and its effects printed to stderr (unless
  /// --quiet); the plain trace of --eta1/--eta2 goes through a scene too, silently.
  bool scene_flags = false;
  /// The spellings messages quote as the user wrote them ("--precision float32").
  struct AsGiven {
    std::string precision, outputs, fresnel;
  } as_given;
};

/// The door: `args` as the library's types, or UsageError naming the flag (exit 2). Checks what
/// the flags alone decide: some rays are given, --out where it is required, the names, the
/// numeric indices for the precision, --layout against the precision, and, with --json, that
/// the paths the summary repeats are UTF-8.
TraceRequest make_trace_request(const TraceArgs& args);

/// Runs the trace the request describes. Everything is validated before DIR is created; nothing
/// is written unless the run succeeds. Returns exit_success or throws (UsageError: exit 2,
/// RejectedResults: exit 3, anything else: exit 1; see common.hpp).
int run_trace_pipeline(const TraceRequest& request);

}  // namespace refract::cli::tracing
