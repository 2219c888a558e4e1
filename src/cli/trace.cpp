// `refract trace`: the command and its flags. Traces a batch of rays read from .npy files (or
// generated) and writes the results per ray as .npy files: through one interface with
// --eta1/--eta2 (T, R and the status), or through a scene: --scene FILE, or --material1/--material2
// with --wavelength, --interface, --fresnel and --outputs. Every trace runs through the one
// pipeline of src/cli/trace_pipeline.cpp (a scene traced by a SceneTracer with only the effects
// it calls for); only the scene flags print the scene and its effects to stderr.
//
// Conventions (refract/conventions.hpp): I points TOWARDS the surface; N is unit and points INTO
// medium 1 (index --eta1); medium 2 (index --eta2) is on the other side. A ray with I·N > 0 leaves
// medium 2 (N flipped, eta = eta2/eta1); every other one, I·N = +0 and -0 included, enters it
// (eta = eta1/eta2).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <charconv>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common.hpp"
#include "refract/conventions.hpp"
#include "refract/layout.hpp"
#include "refract/materials.hpp"
#include "refract/outputs.hpp"
#include "trace_pipeline.hpp"

namespace refract::cli {

namespace {

using tracing::TraceArgs;

/// --generate N: a whole number of rays. Checked here, before CLI11 converts it, so that a
/// negative, fractional or huge count is named as given (not as a 309-digit range or a clamped
/// value).
CLI::Validator ray_count_validator() {
  return CLI::Validator(
      [](std::string& value) -> std::string {
        const bool digits = !value.empty() && std::all_of(value.begin(), value.end(), [](char c) {
          return c >= '0' && c <= '9';
        });
        if (!digits)
          return (value.empty() ? std::string("an empty value") : value) +
                 " is not a number of rays: give a whole number, 0 or more";
        std::uint64_t n = 0;
        const auto [end, ec] = std::from_chars(value.data(), value.data() + value.size(), n);
        if (ec != std::errc{} || end != value.data() + value.size() ||
            n > std::numeric_limits<std::size_t>::max())
          return value + " rays: more than memory can hold";
        return {};
      },
      "");
}

/// --fresnel: the models that compute reflectances (none is what leaving reflectances out gives).
std::optional<FresnelModel> parse_fresnel_flag(std::string_view s) {
  const std::optional<FresnelModel> f = parse_fresnel(s);
  return f == FresnelModel::none ? std::nullopt : f;
}

/// "transmitted, reflected, status": the outputs of a plain trace (the table's defaults).
std::string default_outputs_text() {
  std::string s;
  for (const auto& row : output_table)
    if (row.default_on) s += (s.empty() ? "" : ", ") + std::string(row.name);
  return s;
}

/// "transmitted (n,3), ..., status (n,) uint8, ...": every output with its file's shape and type.
std::string output_shapes_text() {
  std::string s;
  for (const auto& row : output_table)
    s += (s.empty() ? "" : "; ") + std::string(row.name) +
         (row.kind == ElementKind::vector ? " (n,3)"
          : row.kind == ElementKind::byte ? " (n,) uint8"
                                          : " (n,)");
  return s + " (the directions and scalars in the precision's type)";
}

/// The flags as the library's types (the door's checks), then the pipeline.
int run_trace(const TraceArgs& args) {
  return tracing::run_trace_pipeline(tracing::make_trace_request(args));
}

}  // namespace

void add_trace_command(CLI::App& app) {
  auto args = std::make_shared<TraceArgs>();
  CLI::App* sub = app.add_subcommand(
      "trace", "Trace a batch of rays through one interface, or through a scene's interfaces");
  sub->footer(
      "I points towards the surface; N is unit and points into medium 1 (index --eta1, or "
      "--material1: an interface's outside); medium 2 (--eta2, --material2: the inside) is on "
      "the other side. Writes DIR/transmitted.npy and DIR/reflected.npy (n,3) in the precision's "
      "type (float32; float64 for double) and DIR/status.npy (n,) uint8: 0 refracted, 1 total "
      "internal reflection (T = 0), 2 invalid input (T = R = 0).\n"
      "Inputs: --incident and --normal are (n,3) rows, (n,4) rows (x, y, z, w; w ignored) or "
      "(3,n) planes (x, y and z), of float16, float32 or float64 (an (n,3) or (n,4) array is "
      "always read as rows, also where n = 3); --normal may be one vector, (1,3), for every "
      "ray. The rays are traced in the files' layout (packed, xyzw, planar; half for float16 "
      "files under a float tier; packed where the two files differ) unless --layout says "
      "otherwise; the outputs are (n,3) whatever the layout (half's binary16 results widened "
      "exactly to float32). The float tiers store float32: float64 inputs are rounded to "
      "nearest, and the summary says so.\n"
      "Scenes (docs/scenes.md): --scene FILE, or --material1/--material2 for one interface (rays "
      "from both sides; with --wavelength the rays carry the wavelengths given, over their "
      "min-max). Only the effects the scene calls for are simulated; each is printed to stderr "
      "with its reason. --outputs (default: the scene's outputs; without --scene " +
      default_outputs_text() +
      ") lists what is written, each as DIR/NAME.npy: " + output_shapes_text() +
      ". A scene with tir: flag writes status.npy too. Rays must come from the side the scene's "
      "rays arrive from (I·N > 0 leaving; every other ray, I·N = 0 included, entering; "
      "--generate turns its rays that way). An --interface index outside the scene's "
      "interfaces, and a --wavelength outside the scene's range or not finite where the indices "
      "depend on it, make that ray invalid input: status 2, zero T and R.\n"
      "Exit codes: 0 success, 1 run-time error, 2 bad command line or input, 3 NaN/Inf results "
      "withheld. Nothing is written unless the exit code is 0.\n"
      "stderr: the device line and, for the scene flags, one line per effect; a trace of 2^20 "
      "rays or more says 'tracing N rays...' while it runs where stderr is a terminal. --quiet "
      "leaves errors and warnings only. The summary's Mrays/s is the steady state: batches up "
      "to 2^24 rays are traced twice and the warm second call timed (the first call, which "
      "includes PoCL compiling for the batch's size, is shown beside it); larger ones once.");
  CLI::Option* incident =
      sub->add_option("--incident", args->incident_file,
                      "(n,3), (n,4) or (3,n) float16, float32 or float64 .npy of incident "
                      "directions I (towards the surface; unit for heckbert and other)")
          ->type_name("FILE");
  CLI::Option* normal =
      sub->add_option("--normal", args->normal_file,
                      "(n,3), (n,4) or (3,n) float16, float32 or float64 .npy of unit normals N "
                      "(into medium 1); one vector, (1,3), stands for every ray")
          ->type_name("FILE");
  incident->needs(normal);
  normal->needs(incident);
  CLI::Option* eta1 = sub->add_option(
      "--eta1", args->eta1,
      "Refractive index of medium 1, the side N points into (required unless --material1 or "
      "--scene)");
  eta1->check(number_validator("a refractive index"));
  CLI::Option* eta2 = sub->add_option(
      "--eta2", args->eta2,
      "Refractive index of medium 2, the other side (required unless --material2 or --scene)");
  eta2->check(number_validator("a refractive index"));
  const std::string catalogue = materials::catalogue_names();
  CLI::Option* material1 =
      sub->add_option("--material1", args->material1,
                      "Medium 1 (the outside, N points into it) instead of --eta1: a catalogue "
                      "material (" +
                          catalogue + ") or an index")
          ->type_name("NAME|INDEX");
  CLI::Option* material2 =
      sub->add_option("--material2", args->material2,
                      "Medium 2 (the inside) instead of --eta2: a catalogue material or an index")
          ->type_name("NAME|INDEX");
  material1->excludes(eta1);
  material2->excludes(eta2);
  CLI::Option* scene_file =
      sub->add_option("--scene", args->scene_file,
                      "Scene file (JSON, docs/scenes.md): materials, interfaces, the rays' sides "
                      "and wavelengths, the outputs")
          ->type_name("FILE");
  for (CLI::Option* o : {eta1, eta2, material1, material2}) scene_file->excludes(o);
  CLI::Option* wavelength =
      sub->add_option("--wavelength", args->wavelength_file,
                      "(n,) float32 or float64 .npy: each ray's vacuum wavelength in nm (where "
                      "the scene's rays carry one; with --generate and --scene, generated "
                      "uniformly over the scene's range when not given)")
          ->type_name("W.npy");
  CLI::Option* interface =
      sub->add_option("--interface", args->interface_file,
                      "(n,) .npy of any integer type: each ray's interface, an index into the "
                      "scene's interfaces (required where it has several; out of range: status 2)")
          ->type_name("IDX.npy");
  CLI::Option* stokes =
      sub->add_option("--stokes", args->stokes_file,
                      "(n, 4) float32 or float64 .npy: each ray's Stokes vector S0..S3 in its own "
                      "frame (required where the scene lists a stokes_* output)")
          ->type_name("S.npy");
  CLI::Option* path_length =
      sub->add_option("--path-length", args->path_length_file,
                      "(n,) float32 or float64 .npy: each ray's path in mm through the medium it "
                      "enters, finite and >= 0 (required where the scene lists transmittance)")
          ->type_name("D.npy");
  CLI::Option* fresnel =
      sub->add_option("--fresnel", args->fresnel,
                      "Fresnel equations for the reflectances: exact (default) or schlick")
          ->check(spelling_validator(parse_fresnel_flag, "Fresnel model",
                                     choice_names(FresnelModel::exact, FresnelModel::schlick)));
  CLI::Option* outputs =
      sub->add_option("--outputs", args->outputs,
                      "Comma-separated outputs to write, from: " + std::string(output_names_list()))
          ->type_name("LIST");
  sub->add_option("--method", args->method, "Refraction formula (default heckbert)")
      ->check(spelling_validator(parse_method, "method", names_of(method_names)));
  sub->add_option("--form", args->form, "Algebraic form (default stable)")
      ->check(spelling_validator(parse_form, "form", names_of(form_names)));
  sub->add_option(
         "--precision", args->precision,
         "Precision tier: " + precision_help() + " (default float); all but double store float32")
      ->check(spelling_validator(parse_precision_flag, "precision", precision_spellings()));
  CLI::Option* layout =
      sub->add_option(
             "--layout", args->layout,
             "How the kernel reads and writes the directions: " + join(layout_names(), ", ") +
                 " (default: the input files' own; half and oct32 encode the inputs, "
                 "rounding them, and need a float tier)")
          ->check(spelling_validator(parse_layout, "layout", layout_names()));
  sub->add_option(
         "--out", args->out_dir,
         "Output directory (created if needed); optional with --generate. Written whole or not "
         "at all: the new set (with summary.json) replaces the old in one rename, other "
         "plain files in DIR are kept; a second writer of DIR fails at once")
      ->type_name("DIR");
  CLI::Option* generate =
      sub->add_option("--generate", args->generate,
                      "Generate N rays (unit normals, unit incident directions, half entering and "
                      "half leaving) instead of reading them, and with --scene their "
                      "wavelengths where the scene's indices depend on them (uniform over its "
                      "range); with --out also writes DIR/incident.npy and DIR/normal.npy (and "
                      "DIR/wavelength.npy)")
          ->type_name("N")
          ->check(ray_count_validator());
  incident->excludes(generate);
  normal->excludes(generate);
  sub->add_option("--seed", args->seed, "Seed of --generate (default 1)")
      ->needs(generate)
      ->check(seed_validator());
  sub->add_flag("--json", args->json, "Print the summary as one JSON object instead of text");
  sub->add_flag("--quiet", args->quiet,
                "Nothing on stderr but errors and warnings: no device line, no effect lines, no "
                "progress");
  sub->callback([=] {
    args->has_incident = incident->count() > 0;
    args->has_generate = generate->count() > 0;
    args->has_out = sub->count("--out") > 0;
    args->has_eta1 = eta1->count() > 0;
    args->has_eta2 = eta2->count() > 0;
    args->has_scene = scene_file->count() > 0;
    args->has_material1 = material1->count() > 0;
    args->has_material2 = material2->count() > 0;
    args->has_wavelength = wavelength->count() > 0;
    args->has_interface = interface->count() > 0;
    args->has_fresnel = fresnel->count() > 0;
    args->has_outputs = outputs->count() > 0;
    args->has_layout = layout->count() > 0;
    args->has_stokes = stokes->count() > 0;
    args->has_path_length = path_length->count() > 0;
    run_subcommand([&] { return run_trace(*args); });
  });
}

}  // namespace refract::cli
