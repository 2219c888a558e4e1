// refract accuracy: every method x form x precision tier over every hard-case family, against
// the exact refraction of the rounded inputs. A table on stdout, or the same rows as JSON or CSV
// (--json, --csv); --out-json FILE and --out-csv FILE write them to files as well.
#include "refract/accuracy.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "common.hpp"
#include "refract/device_json.hpp"
#include "refract/hard_cases.hpp"
#include "refract/output_transaction.hpp"

namespace refract::cli {

namespace {

/// The largest --rays-per-batch: 2^24 rays, a few hundred MB of arrays.
constexpr std::size_t max_rays_per_batch = std::size_t{1} << 24;

struct AccuracyArgs {
  std::size_t rays_per_batch = 256;
  std::uint64_t seed = 20261213;
  std::vector<std::string> families, methods, forms, precisions;
  /// --json and --csv: the format of stdout (the table where neither is given).
  bool json = false, csv = false;
  /// --out-json FILE, --out-csv FILE.
  std::string json_file, csv_file;
  /// The values of --json FILE and --csv FILE, the old spellings of --out-json and --out-csv.
  std::string json_value, csv_value;
  bool quiet = false;
};

double finite_or(double v, double fallback) {
  return std::isfinite(v) ? v : fallback;
}

nlohmann::json row_json(const accuracy::Row& r) {
  const metrics::BatchStats& s = r.stats;
  nlohmann::json j = {{"method", to_string(r.variant.method)},
                      {"form", to_string(r.variant.form)},
                      {"precision", to_string(r.variant.precision)},
                      {"family", r.family},
                      {"supported", r.supported},
                      {"epsilon", s.epsilon},
                      {"rays", s.count},
                      {"refracted", s.refracted},
                      {"max_angle_error_eps", s.max_angle_error_eps},
                      {"mean_angle_error_eps", s.mean_angle_error_eps()},
                      {"max_snell_residual_eps", s.max_snell_residual_eps},
                      {"max_kappa_normalised_error", s.max_conditioned_error},
                      {"max_unit_error_eps", s.max_unit_error_eps},
                      {"nan_count", s.nan_count},
                      {"tir_misclassified", s.tir_misclassified},
                      {"tir_band_rays", s.band_rays},
                      {"invalid_mismatches", s.invalid_mismatches},
                      {"side_errors", s.side_errors},
                      {"bound_kappa_normalised", accuracy::conditioned_bound(r.variant)}};
  if (!r.note.empty()) j["note"] = r.note;
  return j;
}

int run_accuracy(const AccuracyArgs& a) {
  std::vector<std::string> known = hard_cases::family_names();
  known.push_back("standard");
  for (const std::string& f : a.families)
    if (std::find(known.begin(), known.end(), f) == known.end())
      throw UsageError("--families: " + unknown_choice("family", f, known));
  if (a.rays_per_batch == 0) throw UsageError("--rays-per-batch must be at least 1");
  // Each batch holds a few arrays of 3 doubles per ray and the exact reference's state: beyond
  // this the sizes wrap or cannot be allocated (2^61 wrapped to a batch of 0 rays).
  if (a.rays_per_batch > max_rays_per_batch)
    throw UsageError("--rays-per-batch " + std::to_string(a.rays_per_batch) + ": at most " +
                     std::to_string(max_rays_per_batch) + " (2^24) rays per batch");
  if (a.json && a.csv)
    throw UsageError(
        "--json and --csv both choose the format of stdout: give one (and "
        "--out-json FILE / --out-csv FILE for files)");
  auto methods =
      parse_choices<Method>(a.methods, parse_method, "--methods", "method", names_of(method_names));
  auto forms = parse_choices<Form>(a.forms, parse_form, "--forms", "form", names_of(form_names));
  auto precisions = parse_choices<Precision>(a.precisions, parse_precision_flag, "--precisions",
                                             "precision", precision_spellings());
  std::vector<accuracy::Variant> variants;
  for (const accuracy::Variant& v : accuracy::all_variants()) {
    auto in = [](const auto& list, auto x) {
      return list.empty() || std::find(list.begin(), list.end(), x) != list.end();
    };
    if (in(methods, v.method) && in(forms, v.form) && in(precisions, v.precision))
      variants.push_back(v);
  }
  // The files are locked and checked (a directory given as FILE is refused) before the run.
  io::OutputTransaction files;
  std::optional<std::size_t> json_file, csv_file;
  if (!a.json_file.empty()) json_file = files.add_file("--out-json", a.json_file);
  if (!a.csv_file.empty()) csv_file = files.add_file("--out-csv", a.csv_file);
  check_opencl_can_start();
  Engine engine;
  explain_aborts();  // again: LLVM's own SIGABRT handler went over it as PoCL started
  if (!a.quiet) std::cerr << "refract: device: " << engine.device().describe() << "\n";
  accuracy::Options o;
  o.rays_per_batch = a.rays_per_batch;
  o.seed = a.seed;
  o.families = a.families;
  std::vector<accuracy::Row> rows = accuracy::run(engine, variants, o);

  std::ostringstream table;
  table << "angle errors in units of the storage's epsilon (2^-24 float, 2^-53 double); kappa-norm "
           "= max angle error / (eps (1 + kappa)); TIR miss = misclassified outside the band "
           "|cos^2 theta_t| <= 64 eps\n";
  table << std::left << std::setw(9) << "method" << std::setw(9) << "form" << std::setw(14)
        << "precision" << std::setw(14) << "family" << std::right << std::setw(7) << "rays"
        << std::setw(12) << "max err" << std::setw(10) << "mean err" << std::setw(10) << "snell"
        << std::setw(11) << "kappa-norm" << std::setw(6) << "NaN" << std::setw(9) << "TIR miss"
        << "\n";
  nlohmann::json records = nlohmann::json::array();
  std::ostringstream csv;
  csv << "method,form,precision,family,supported,rays,max_angle_error_eps,mean_angle_error_eps,"
         "max_snell_residual_eps,max_kappa_normalised_error,nan_count,tir_misclassified,"
         "invalid_mismatches\n";
  for (const accuracy::Row& r : rows) {
    const auto& s = r.stats;
    table << std::left << std::setw(9) << to_string(r.variant.method) << std::setw(9)
          << to_string(r.variant.form) << std::setw(14) << to_string(r.variant.precision)
          << std::setw(14) << r.family << std::right;
    if (!r.supported) {
      table << "  not supported: " << r.note << "\n";
    } else {
      table << std::setw(7) << s.count << std::setprecision(3) << std::setw(12)
            << s.max_angle_error_eps << std::setw(10) << s.mean_angle_error_eps() << std::setw(10)
            << s.max_snell_residual_eps << std::setw(11) << s.max_conditioned_error << std::setw(6)
            << s.nan_count << std::setw(9) << s.tir_misclassified
            << (r.note.empty() ? "" : "  (" + r.note.substr(0, 60) + ")") << "\n";
    }
    records.push_back(row_json(r));
    csv << to_string(r.variant.method) << ',' << to_string(r.variant.form) << ','
        << to_string(r.variant.precision) << ',' << r.family << ',' << r.supported << ',' << s.count
        << ',' << s.max_angle_error_eps << ',' << s.mean_angle_error_eps() << ','
        << s.max_snell_residual_eps << ',' << finite_or(s.max_conditioned_error, -1) << ','
        << s.nan_count << ',' << s.tir_misclassified << ',' << s.invalid_mismatches << "\n";
  }
  const nlohmann::json doc = {{"device", engine.device().describe()},
                              {"device_info", device_json(engine.device())},
                              {"rays_per_batch", a.rays_per_batch},
                              {"seed", a.seed},
                              {"rows", records}};
  // Both files or neither; stdout first, so that a failed stdout commits nothing.
  if (json_file) files.write_file(*json_file, doc.dump(1) + "\n");
  if (csv_file) files.write_file(*csv_file, csv.str());
  const std::string unwritten = json_file && csv_file ? "--out-json and --out-csv"
                                : json_file           ? "--out-json"
                                : csv_file            ? "--out-csv"
                                                      : "";
  write_stdout(a.json ? doc.dump(1) + '\n' : a.csv ? csv.str() : table.str(), unwritten);
  files.commit();
  return exit_success;
}

}  // namespace

void add_accuracy_command(CLI::App& app) {
  auto args = std::make_shared<AccuracyArgs>();
  CLI::App* sub = app.add_subcommand(
      "accuracy",
      "Every method x form x precision tier over every hard-case family, against the exact "
      "refraction of the rounded inputs");
  sub->add_option("--rays-per-batch", args->rays_per_batch, "Rays in each batch of a family")
      ->capture_default_str()
      ->check(count_validator(1, max_rays_per_batch, "(2^24), the rays per batch"));
  sub->add_option("--seed", args->seed, "Seed of the hard-case generators")
      ->capture_default_str()
      ->check(seed_validator());
  auto list = [&](const char* name, std::vector<std::string>& into, const std::string& help) {
    return sub->add_option(name, into, help + "; comma-separated (or space-separated)")
        ->delimiter(',')
        ->type_name("LIST");
  };
  list("--families", args->families,
       "Families to run, from: " + join(hard_cases::family_names()) + ", standard (default all)");
  list("--methods", args->methods, "From: heckbert, whitted, other (default all)");
  list("--forms", args->forms, "From: textbook, stable (default both)");
  list("--precisions", args->precisions, "From: " + precision_help() + " (default all)");
  // --json and --csv choose the format of stdout, as --json does everywhere. Followed by a file
  // name they are the old spellings of --out-json FILE and --out-csv FILE, still accepted.
  CLI::Option* json = sub->add_option("--json", args->json_value,
                                      "Print the rows as one JSON object instead of the table")
                          ->expected(0, 1)
                          ->type_name("");
  CLI::Option* csv =
      sub->add_option("--csv", args->csv_value, "Print the rows as CSV instead of the table")
          ->expected(0, 1)
          ->type_name("");
  CLI::Option* out_json = sub->add_option("--out-json", args->json_file,
                                          "Also write the rows as JSON to FILE (the same "
                                          "object --json prints)")
                              ->type_name("FILE");
  CLI::Option* out_csv =
      sub->add_option("--out-csv", args->csv_file, "Also write the rows as CSV to FILE")
          ->type_name("FILE");
  sub->add_flag("--quiet", args->quiet, "No device line on stderr (errors and warnings remain)");
  sub->footer(
      "--json and --csv print on stdout; --out-json FILE and --out-csv FILE write files "
      "(written whole or not at all). '--json FILE' and '--csv FILE', the spellings of earlier "
      "versions, still write FILE, with a warning.");
  sub->callback([args, json, csv, out_json, out_csv] {
    // A value after --json/--csv is the old spelling of --out-json/--out-csv: a file, and the
    // table on stdout as before.
    auto old_spelling = [&](CLI::Option* o, const std::string& value, CLI::Option* now,
                            std::string& file, bool& flag) {
      if (o->count() == 0) return;
      if (value.empty()) {
        flag = true;
        return;
      }
      if (now->count() > 0) {
        std::cerr << "refract: error: " << o->get_name() << " " << value << " and "
                  << now->get_name() << " " << file << ": give one file (" << now->get_name()
                  << " FILE writes it; " << o->get_name() << " alone prints on stdout)\n";
        throw CLI::RuntimeError(exit_usage_error);
      }
      file = value;
      if (!args->quiet)
        std::cerr << "refract: warning: " << o->get_name() << " FILE is the old spelling of "
                  << now->get_name() << " FILE; " << o->get_name()
                  << " alone prints on stdout instead of the table\n";
    };
    old_spelling(json, args->json_value, out_json, args->json_file, args->json);
    old_spelling(csv, args->csv_value, out_csv, args->csv_file, args->csv);
    run_subcommand([&] { return run_accuracy(*args); });
  });
}

}  // namespace refract::cli
