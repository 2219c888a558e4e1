// refract command line: what every subcommand shares (exit codes, error classes, running a
// subcommand). The exit codes are a contract: scripts and other tools branch on them.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "refract/conventions.hpp"
#include "refract/error.hpp"
#include "refract/host_memory.hpp"

namespace refract::cli {

/// Exit status of `refract`. Stable: external tools rely on these values.
enum ExitCode : int {
  exit_success = 0,
  /// The library or the system failed at run time (OpenCL error, no fp64, no platform, write
  /// error). Nothing was written.
  exit_runtime_error = 1,
  /// The command line or an input file is wrong (missing flag, unknown name, malformed or
  /// mismatched .npy, bad index of refraction). Nothing was written.
  exit_usage_error = 2,
  /// The trace ran but produced NaN or Inf where a result was due (status 0 or 1): the results
  /// were withheld. Nothing was written.
  exit_rejected_results = 3,
};

/// The command line or an input file is wrong: exit 2. The message names the flag or file.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Results that must not be passed off as results: exit 3.
class RejectedResults : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Runs a subcommand's body and maps what it throws onto the exit codes above, printing
/// "refract: error: <what>" to stderr. Returns the exit code.
int run_guarded(const std::function<int()>& body);

/// For a subcommand's CLI11 callback: runs `body` through run_guarded and, if the exit code is
/// not 0, throws CLI::RuntimeError(code), CLI11's way of ending main() with a code without
/// printing anything more.
void run_subcommand(const std::function<int()>& body);

/// "4.0 GiB", "512 MiB", "64 KiB", "100 B": for people reading a device list.
std::string format_bytes(std::uint64_t bytes);

// ---- Messages a user reads ----

/// A number as a person reads it: the shortest text that reads back as v ("1.33", "1e+300",
/// "-5"), never a fixed-point expansion of hundreds of digits.
std::string format_number(double v);

/// --seed: a whole number 0 to 2^64-1, spelled in decimal digits. CLI11 alone reads "-1",
/// "18446744073709551616" and "1e23" as 2^64-1.
CLI::Validator seed_validator();

/// A count spelled in decimal digits within [low, high]: CLI11 alone reads "-4" as 2^64-4 and ""
/// as 0. The message (after CLI11's "--flag: ") gives the value as written and the range.
CLI::Validator count_validator(std::uint64_t low, std::uint64_t high, std::string unit);

/// A decimal number (what std::from_chars reads whole: "1.5", "1e-3", "inf"); "" and "1.5x"
/// are refused with the value as written, before anything else runs.
CLI::Validator number_validator(std::string what);

/// Writes `text` to stdout at once (after std::cout's pending text); a closed pipe or a full
/// disk throws a runtime error (exit 1) with the system's reason, naming `unwritten` (the
/// outputs the command will then not commit: "--out D") where given. Commands write stdout
/// before they commit their files, so that a failed stdout is exit 1 with nothing written: "no
/// file is changed unless the exit status is 0" holds there too.
void write_stdout(std::string_view text, std::string_view unwritten = {});

/// Throws UsageError unless `value` (of `flag`) is valid UTF-8, which JSON output needs.
void require_utf8(std::string_view flag, const std::string& value);

/// Refuses, before allocating, `rays` rays of `bytes_per_ray` that the process's memory limit
/// (ulimit -v / -d, refract/host_memory.hpp) cannot hold: refract::Error (exit 1) saying what
/// they need, what the limit leaves, and how many rays would fit. Nothing is refused without a
/// limit (memory is overcommitted; a failed allocation is reported by run_guarded).
void require_host_memory(std::uint64_t bytes_per_ray, std::uint64_t rays, const std::string& what);

/// Before the OpenCL platform starts or a kernel is built: warns where the memory limit leaves
/// less than PoCL takes for it (kPoclStartBytes, kPoclBuildBytes), since PoCL and LLVM then abort
/// the process from inside (no catch turns that into an error). `what`: "to start ...".
void warn_if_opencl_may_run_out(std::uint64_t bytes_needed, const std::string& what);
inline constexpr const char* kPoclStartWhat =
    "of address space to start (LLVM's libraries, a worker thread per core)";

/// Before the OpenCL platform starts in this process: where the memory limit leaves less than
/// PoCL takes to start (kPoclStartBytes), the start is tried first in a child process (fork; this
/// process has started no driver and no thread yet), because PoCL aborts from inside its start
/// under LLVM's signal handler when it cannot create its worker threads, and no handler of ours
/// is in place by then. A child killed by a signal is refract::Error (exit 1) naming the limit
/// and what PoCL needs; a child that started, or failed with an ordinary error (which the real
/// start then reports itself), lets the run go on. Without a tight limit: nothing, no fork.
void check_opencl_can_start();

/// A SIGABRT from inside the OpenCL driver or its compiler (LLVM's "out of memory", PoCL's
/// "invalid ELF header" of a corrupted kernel cache, a worker thread that could not start) is
/// reported with its likely causes and the cache folder to remove, then exit 1. main() installs
/// it first, and again once the platform has started: LLVM puts its own handler over it when
/// PoCL loads it, and that one ends in SIG_DFL. The text is prepared then; the handler removes
/// the output transaction's temporaries and writes it. SIGINT, SIGTERM and SIGHUP are (re)set
/// with it: they remove the temporaries and lock files, then end the run by the signal.
void explain_aborts();

/// "a, b, c": a list of choices for a message.
std::string join(const std::vector<std::string>& items, std::string_view separator = ", ");

/// The choices closest to what was given, best first (at most three): a case-insensitive exact
/// match alone if there is one, else those at the smallest edit distance (insertions, deletions,
/// substitutions, transpositions of neighbours, all case-insensitive) if it is small for the
/// word's length, else those the given text is part of or that are part of it. Empty where
/// nothing is close.
std::vector<std::string> nearest(std::string_view given, const std::vector<std::string>& choices);

/// "; did you mean X?", "; did you mean X or Y?", or "" where nothing is close.
std::string did_you_mean(std::string_view given, const std::vector<std::string>& choices);

/// "unknown <what> 'VALUE'; expected one of: a, b, c; did you mean b?" (the suggestion only
/// where one is close).
std::string unknown_choice(std::string_view what, std::string_view value,
                           const std::vector<std::string>& choices);

/// A CLI11 validator that accepts exactly the spellings `parse` accepts; `what` names the kind
/// of value ("method"), `choices` the spellings listed and suggested in the error message.
template <class Parse>
CLI::Validator spelling_validator(Parse parse, std::string what, std::vector<std::string> choices) {
  const std::string description = join(choices, "|");
  return CLI::Validator(
      [parse, what, choices](std::string& value) -> std::string {
        if (parse(value)) return {};
        return unknown_choice(what, value, choices);
      },
      description);
}

/// The values a list flag names (`--methods heckbert,other`), in order; throws UsageError naming
/// the flag and the nearest spelling for one `parse` does not know.
template <class T, class Parse>
std::vector<T> parse_choices(const std::vector<std::string>& names, Parse parse, const char* flag,
                             const char* what, const std::vector<std::string>& choices) {
  std::vector<T> out;
  for (const std::string& n : names) {
    auto v = parse(n);
    if (!v) throw UsageError(std::string(flag) + ": " + unknown_choice(what, n, choices));
    out.push_back(*v);
  }
  return out;
}

// ---- Spellings shared by the subcommands ----

/// --precision and --precisions: the library's spellings (float-fast, float, float-correct,
/// mixed, double) and NumPy's dtype names of the two storage types as aliases (float32 = float,
/// float64 = double).
std::optional<Precision> parse_precision_flag(std::string_view s);
/// Every spelling parse_precision_flag accepts, the tiers first.
std::vector<std::string> precision_spellings();
/// "float-fast, float (alias float32), float-correct, mixed, double (alias float64)".
std::string precision_help();

/// The spellings of some of an enumeration's values, for messages: choice_names(
/// FresnelModel::exact, FresnelModel::schlick).
std::vector<std::string> choice_names(auto... values) {
  return {std::string(to_string(values))...};
}
/// --layout and --layouts: every layout of refract::layout_table.
std::vector<std::string> layout_names();
/// Every name of an enumeration's table (method_names, ...), in the table's order.
template <class E, std::size_t N>
std::vector<std::string> names_of(const NamedValue<E> (&table)[N]) {
  std::vector<std::string> out;
  for (const NamedValue<E>& e : table) out.emplace_back(e.name);
  return out;
}

// Subcommand registration: each subcommand lives in its own file and adds itself to the app
// (main.cpp calls these in order). A new subcommand declares its add_<name>_command here.
void add_devices_command(CLI::App& app);   ///< `refract devices`, src/cli/devices.cpp
void add_trace_command(CLI::App& app);     ///< `refract trace`, src/cli/trace.cpp
void add_accuracy_command(CLI::App& app);  ///< `refract accuracy`, src/cli/accuracy.cpp
void add_tune_command(CLI::App& app);      ///< `refract tune`, src/cli/tune.cpp

}  // namespace refract::cli
