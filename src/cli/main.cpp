// refract: the command line. Only dispatches; each subcommand lives in its own file and registers
// itself (src/cli/<name>.cpp, add_<name>_command in common.hpp). Exit codes: see common.hpp.
#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdlib>
#include <iostream>
#include <string>
#include <string_view>
#include <vector>

#include "common.hpp"
#include "scene.hpp"

#ifndef REFRACT_VERSION
#error "REFRACT_VERSION (the CMake project version) is defined by src/cli/CMakeLists.txt"
#endif

namespace {

namespace cli = refract::cli;

std::vector<CLI::App*> subcommands_of(CLI::App& app) {
  return app.get_subcommands([](CLI::App*) { return true; });
}

/// The subcommand the command line names ("trace", "scene explain"): argv's leading words, as
/// long as each is a subcommand of the one before; `words` receives how many that is.
CLI::App* named_subcommand(CLI::App& app, const std::vector<std::string>& args,
                           std::size_t& words) {
  CLI::App* at = &app;
  for (words = 0; words < args.size(); ++words) {
    CLI::App* next = nullptr;
    for (CLI::App* sub : subcommands_of(*at))
      if (sub->check_name(args[words])) next = sub;
    if (next == nullptr) break;
    at = next;
  }
  return at;
}

/// "--eta1", "-h", ...: every name the subcommand's options (and its parents', which CLI11 also
/// accepts there, such as --help) answer to.
std::vector<std::string> option_names(CLI::App* sub) {
  std::vector<std::string> names;
  for (CLI::App* app = sub; app != nullptr; app = app->get_parent())
    for (const CLI::Option* o : app->get_options()) {
      for (const std::string& l : o->get_lnames()) names.push_back("--" + l);
      for (const std::string& s : o->get_snames()) names.push_back("-" + s);
    }
  return names;
}

bool is_number(const std::string& s) {
  char* end = nullptr;
  std::strtod(s.c_str(), &end);
  return !s.empty() && end == s.c_str() + s.size();
}

/// The options on the command line that the subcommand has none of, as given ("--eta").
std::vector<std::string> unknown_options(const std::vector<std::string>& args,
                                         const std::vector<std::string>& known) {
  std::vector<std::string> unknown;
  for (const std::string& a : args) {
    if (a == "--") break;
    if (a.size() < 2 || a[0] != '-' || is_number(a)) continue;
    const std::string name = a.substr(0, a.find('='));
    if (std::find(known.begin(), known.end(), name) == known.end()) unknown.push_back(name);
  }
  return unknown;
}

/// "refract trace" or "refract": how --help is asked for where the error happened.
std::string command_path(const CLI::App* sub) {
  std::string path;
  for (const CLI::App* app = sub; app != nullptr; app = app->get_parent())
    path = app->get_name() + (path.empty() ? "" : " " + path);
  return path;
}

/// Prints a command-line error the way every refract error is printed ("refract: error: ..."),
/// naming an unknown option with the subcommand's nearest ones, or an unknown subcommand with
/// the nearest subcommands.
int report_parse_error(CLI::App& app, const CLI::ParseError& e,
                       const std::vector<std::string>& args) {
  std::size_t words = 0;
  CLI::App* sub = named_subcommand(app, args, words);
  std::string message = e.what();
  std::vector<std::string> names;
  for (const CLI::App* s : subcommands_of(*sub)) names.push_back(s->get_name());
  // An unknown option is named first, whatever CLI11 tripped over ("--verison" leaves the
  // subcommand missing).
  const std::vector<std::string> known = option_names(sub);
  const std::vector<std::string> unknown = unknown_options(args, known);
  if (!unknown.empty()) {
    message.clear();
    for (const std::string& u : unknown)
      message += (message.empty() ? "" : "\nrefract: error: ") + command_path(sub) +
                 ": unknown option " + u + cli::did_you_mean(u, known);
  } else if (!names.empty() && words < args.size() && !args[words].starts_with("-")) {
    // "refract scene explian": a word where a subcommand is due.
    message = command_path(sub) + ": unknown subcommand '" + args[words] +
              "'; expected one of: " + cli::join(names) + cli::did_you_mean(args[words], names);
  }
  std::cerr << "refract: error: " << message << "\nRun '" << command_path(sub)
            << " --help' for more information.\n";
  return cli::exit_usage_error;
}

}  // namespace

int main(int argc, char** argv) {
  // A closed stdout (`refract trace ... | head -1`) is reported as an error with exit 1
  // (run_subcommand) instead of killing the process by SIGPIPE part-way through its output.
  std::signal(SIGPIPE, SIG_IGN);
  cli::explain_aborts();
  CLI::App app(
      "refract: refraction of ray batches through one interface with OpenCL (Heckbert's, "
      "Whitted's and the third formula of Heckbert's note). The device is chosen by "
      "REFRACT_DEVICE_TYPE (cpu, gpu, accelerator, default, all), REFRACT_PLATFORM / "
      "REFRACT_DEVICE "
      "(index, name substring or vendor alias), default the first CPU device.",
      "refract");
  app.set_version_flag("--version", "refract " REFRACT_VERSION,
                       "Print \"refract " REFRACT_VERSION "\" and exit");
  app.require_subcommand(1);
  app.footer(
      "Options: a list takes its items separated by commas (--methods heckbert,whitted; "
      "space-separated items are accepted too). --json prints JSON on stdout instead of text, "
      "everywhere; files are written only by options that name them (--out DIR, --out-json "
      "FILE, --out-csv FILE). --quiet leaves only errors and warnings on stderr.");
  cli::add_devices_command(app);
  cli::add_trace_command(app);
  cli::add_accuracy_command(app);
  cli::add_tune_command(app);
  cli::add_scene_command(app);

  const std::vector<std::string> args(argv + (argc > 0 ? 1 : 0), argv + argc);
  // CLI11 reports an unknown first word only as "A subcommand is required": name it.
  if (!args.empty() && !args[0].empty() && args[0][0] != '-') {
    bool known = false;
    std::vector<std::string> names;
    for (const CLI::App* sub : subcommands_of(app)) {
      known = known || sub->check_name(args[0]);
      names.push_back(sub->get_name());
    }
    if (!known) {
      std::cerr << "refract: error: unknown subcommand '" << args[0]
                << "'; expected one of: " << cli::join(names) << cli::did_you_mean(args[0], names)
                << "\nRun 'refract --help' for more information.\n";
      return cli::exit_usage_error;
    }
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::RuntimeError& e) {
    return e.get_exit_code();  // a subcommand ran and failed; it has said why
  } catch (const CLI::ParseError& e) {
    // --help and --version print to stdout and exit 0; every other parse error is a bad command
    // line: exit 2, the code tools rely on, not CLI11's own numbering.
    if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) {
      app.exit(e);
      return cli::exit_success;
    }
    return report_parse_error(app, e, args);
  }
  return cli::exit_success;
}
