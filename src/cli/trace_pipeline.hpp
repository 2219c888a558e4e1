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
#include <string>

#include "refract/conventions.hpp"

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

/// The spellings of --method, --form and --precision, parsed.
struct Setup {
  Method method;
  Form form;
  Precision precision;
};

/// Runs the trace the flags describe (the command line's own checks, such as "some rays are
/// given", are done). Everything is validated before DIR is created; nothing is written unless
/// the run succeeds. Returns exit_success or throws (UsageError: exit 2, RejectedResults: exit
/// 3, anything else: exit 1; see common.hpp).
int run_trace_pipeline(const TraceArgs& args, const Setup& setup);

}  // namespace refract::cli::tracing
