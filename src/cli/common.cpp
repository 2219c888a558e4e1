#include "common.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <limits>
#include <new>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "refract/conventions.hpp"
#include "refract/engine.hpp"
#include "refract/error.hpp"
#include "refract/host_memory.hpp"
#include "refract/npy.hpp"
#include "refract/output_transaction.hpp"

namespace refract::cli {

namespace {

int fail(int code, const std::string& what) {
  // Whatever a message quotes (a file name, a scene key, a library's text) reaches the terminal
  // escaped; the parts that escape it at the source come out the same.
  std::cerr << "refract: error: " << printable(what, true) << '\n';
  return code;
}

/// The library's messages name precisions as C++ does ("Precision::float32 handles it",
/// "Precision::mixed and float64 take doubles"); on the command line they are --precision's
/// spellings ("--precision float handles it", "--precision mixed and double take doubles").
std::string with_flag_names(std::string message) {
  struct Name {
    std::string_view enumerator;
    Precision precision;
  };
  static constexpr Name names[] = {{"float_fast", Precision::float_fast},
                                   {"float_correct", Precision::float_correct},
                                   {"float32", Precision::float32},
                                   {"float64", Precision::float64},
                                   {"mixed", Precision::mixed}};
  // The enumerator at `at`, if one is there (whole word), and its length.
  auto enumerator_at = [&](std::size_t at) -> std::optional<std::pair<Precision, std::size_t>> {
    for (const Name& n : names) {
      if (message.compare(at, n.enumerator.size(), n.enumerator) != 0) continue;
      const std::size_t end = at + n.enumerator.size();
      if (end < message.size() &&
          (std::isalnum(static_cast<unsigned char>(message[end])) || message[end] == '_'))
        continue;
      return std::pair{n.precision, n.enumerator.size()};
    }
    return std::nullopt;
  };
  const std::string_view prefix = "Precision::";
  for (std::size_t at = message.find(prefix); at != std::string::npos;
       at = message.find(prefix, at)) {
    const auto first = enumerator_at(at + prefix.size());
    if (!first) {
      at += prefix.size();
      continue;
    }
    std::string spelled = "--precision " + std::string(to_string(first->first));
    message.replace(at, prefix.size() + first->second, spelled);
    at += spelled.size();
    // "Precision::a and b", "Precision::a or b": b is a precision too.
    for (std::string_view joint : {" and ", " or "}) {
      if (message.compare(at, joint.size(), joint) != 0) continue;
      if (const auto second = enumerator_at(at + joint.size())) {
        spelled = std::string(to_string(second->first));
        message.replace(at + joint.size(), second->second, spelled);
        at += joint.size() + spelled.size();
      }
      break;
    }
  }
  return message;
}

}  // namespace

std::string format_number(double v) {
  char text[64];
  const auto [end, ec] = std::to_chars(text, text + sizeof text, v);
  if (ec == std::errc{}) return std::string(text, end);
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

CLI::Validator seed_validator() {
  return CLI::Validator(
      [](std::string& value) -> std::string {
        std::uint64_t seed = 0;
        const char* end = value.data() + value.size();
        const auto [ptr, ec] = std::from_chars(value.data(), end, seed);
        const bool digits =
            !value.empty() && value.find_first_not_of("0123456789") == std::string::npos;
        if (!digits || ec != std::errc{} || ptr != end)
          return "--seed " + printable(value) + ": a seed is a whole number from 0 to " +
                 std::to_string(std::numeric_limits<std::uint64_t>::max()) + " (2^64-1)";
        return {};
      },
      "SEED");
}

CLI::Validator count_validator(std::uint64_t low, std::uint64_t high, std::string unit) {
  return CLI::Validator(
      [=](std::string& value) -> std::string {
        std::uint64_t n = 0;
        const char* end = value.data() + value.size();
        const auto [ptr, ec] = std::from_chars(value.data(), end, n);
        const bool digits =
            !value.empty() && value.find_first_not_of("0123456789") == std::string::npos;
        if (!digits || ec != std::errc{} || ptr != end || n < low || n > high)
          return (value.empty() ? "\"\"" : printable(value)) + " is not a whole number from " +
                 std::to_string(low) + " to " + std::to_string(high) + " " + unit;
        return {};
      },
      "N");
}

CLI::Validator number_validator(std::string what) {
  return CLI::Validator(
      [=](std::string& value) -> std::string {
        double v = 0;
        const char* end = value.data() + value.size();
        const auto [ptr, ec] = std::from_chars(value.data(), end, v);
        // Out of double's range (ERANGE) is a number too: the command's own check names it.
        if (value.empty() || ptr != end ||
            (ec != std::errc{} && ec != std::errc::result_out_of_range))
          return (value.empty() ? "\"\"" : printable(value)) + " is not a number (" + what + ")";
        return {};
      },
      "X");
}

void write_stdout(std::string_view text, std::string_view unwritten) {
  std::cout.flush();
  while (!text.empty()) {
    const ssize_t n = ::write(STDOUT_FILENO, text.data(), text.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : EIO;
      throw std::runtime_error("cannot write to stdout: " + std::string(std::strerror(err)) +
                               (unwritten.empty() ? std::string()
                                                  : "; nothing was written (" +
                                                        std::string(unwritten) + " is as it was)"));
    }
    text.remove_prefix(static_cast<std::size_t>(n));
  }
}

void require_utf8(std::string_view flag, const std::string& value) {
  try {
    (void)nlohmann::json(value).dump();
  } catch (const nlohmann::json::type_error&) {
    throw UsageError(std::string(flag) + " '" + printable(value) +
                     "' is not valid UTF-8 and cannot be given in JSON output; rename it or "
                     "leave out --json");
  }
}

void require_host_memory(std::uint64_t bytes_per_ray, std::uint64_t rays, const std::string& what) {
  // Both kinds of limit: under a cgroup's (a container's) the kernel kills the process without a
  // word when the memory runs out, so this check is the only message there is.
  const AddressSpace memory = tightest_memory_limit();
  const std::optional<std::uint64_t> left = memory.left();
  // rays <= 2^56 (checked where counts are parsed) and a ray's arrays take under 2^7 bytes.
  if (!left || bytes_per_ray == 0 || bytes_per_ray * rays <= *left) return;
  throw Error(what + " need " + mebibytes(bytes_per_ray * rays) + " (" +
              std::to_string(bytes_per_ray) + " bytes per ray) but " + memory.describe() +
              ", leaving " + std::to_string(*left >> 20) +
              " MiB: raise the limit or trace at most about " +
              std::to_string(*left / bytes_per_ray) + " rays at a time");
}

void warn_if_opencl_may_run_out(std::uint64_t bytes_needed, const std::string& what) {
  const AddressSpace memory = address_space();
  const std::optional<std::uint64_t> left = memory.left();
  if (!left || *left >= bytes_needed) return;
  std::cerr << "refract: warning: " << memory.describe() << ", leaving " << (*left >> 20)
            << " MiB; PoCL takes about " << mebibytes(bytes_needed) << " " << what
            << ": if it aborts (PTHREAD ERROR, LLVM ERROR: out of memory, a failed assertion), "
               "raise the limit\n";
}

void check_opencl_can_start() {
  const AddressSpace memory = address_space();
  const std::optional<std::uint64_t> left = memory.left();
  if (!left || *left >= kPoclStartBytes) return;
  std::cout.flush();
  std::cerr.flush();
  const pid_t child = ::fork();
  if (child < 0) {  // no probe: the warning, and the start as before
    warn_if_opencl_may_run_out(kPoclStartBytes, kPoclStartWhat);
    return;
  }
  if (child == 0) {
    int code = 0;
    try {
      Engine probe;
    } catch (...) {
      code = 1;
    }
    ::_exit(code);
  }
  int status = 0;
  while (::waitpid(child, &status, 0) < 0 && errno == EINTR) {
  }
  if (!WIFSIGNALED(status)) return;
  const int sig = WTERMSIG(status);
  const char* name = ::sigabbrev_np(sig);
  throw Error("the OpenCL driver was killed by SIG" + std::string(name != nullptr ? name : "?") +
              " while it started (tried first in a child process; its own message is above): " +
              memory.describe() + ", leaving " + std::to_string(*left >> 20) +
              " MiB, and PoCL takes about " + mebibytes(kPoclStartBytes) + " " + kPoclStartWhat +
              ": raise the limit");
}

namespace {

char abort_text[2048];
std::size_t abort_length = 0;

extern "C" void explain_abort(int) {
  // Async-signal-safe: the output transaction's removal (system calls only), write() and
  // _exit(). Exit 1 like every runtime failure. An abort in the middle of a commit (no driver
  // runs then) leaves its temporaries to the next run of the same target.
  io::remove_temporaries_for_signal(SIGABRT);
  ssize_t ignored = ::write(STDERR_FILENO, abort_text, abort_length);
  (void)ignored;
  ::_exit(exit_runtime_error);
}

}  // namespace

void explain_aborts() {
  const char* cache = std::getenv("POCL_CACHE_DIR");
  const char* home = std::getenv("HOME");
  const std::string cache_dir = cache != nullptr && *cache != '\0' ? std::string(cache)
                                : home != nullptr && *home != '\0'
                                    ? std::string(home) + "/.cache/pocl"
                                    : std::string("PoCL's cache directory");
  const AddressSpace memory = address_space();
  std::string text =
      "refract: error: aborted (SIGABRT) inside a library; the line above is its own message. "
      "From the OpenCL driver the usual causes are: ";
  if (memory.limit)
    text +=
        "too little memory for its compiler or threads ('LLVM ERROR: out of memory', "
        "'PTHREAD ERROR'): " +
        memory.describe() + "; PoCL takes about " + mebibytes(kPoclStartBytes) +
        " of address space to start and " + mebibytes(kPoclBuildBytes) +
        " more to build a kernel: raise the limit; or ";
  else
    text +=
        "the compiler out of memory ('LLVM ERROR: out of memory'): free memory or trace "
        "fewer rays; or ";
  text +=
      "a corrupted kernel cache ('invalid ELF header', a failed dlopen of a cached .so): "
      "remove " +
      printable(cache_dir) + " (PoCL rebuilds it) and run again.\n";
  abort_length = std::min(text.size(), sizeof abort_text);
  std::memcpy(abort_text, text.data(), abort_length);
  struct sigaction action {};
  action.sa_handler = explain_abort;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESETHAND;
  ::sigaction(SIGABRT, &action, nullptr);
  io::remove_temporaries_on_termination_signals();  // LLVM's handlers go over these too
}

std::string join(const std::vector<std::string>& items, std::string_view separator) {
  std::string s;
  for (const std::string& item : items) {
    if (!s.empty()) s += separator;
    s += item;
  }
  return s;
}

namespace {

std::string lower(std::string_view s) {
  std::string l(s);
  for (char& c : l) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return l;
}

/// Optimal string alignment distance: insertions, deletions, substitutions and transpositions
/// of neighbours each cost 1.
std::size_t edit_distance(std::string_view a, std::string_view b) {
  const std::size_t n = a.size(), m = b.size();
  std::vector<std::vector<std::size_t>> d(n + 1, std::vector<std::size_t>(m + 1));
  for (std::size_t i = 0; i <= n; ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= m; ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= n; ++i)
    for (std::size_t j = 1; j <= m; ++j) {
      const std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  return d[n][m];
}

}  // namespace

std::vector<std::string> nearest(std::string_view given, const std::vector<std::string>& choices) {
  // Leading dashes are the syntax of an option, not its name: "--eta" is one edit from "--eta1".
  auto bare = [](std::string_view s) {
    while (!s.empty() && s.front() == '-') s.remove_prefix(1);
    return lower(s);
  };
  const std::string g = bare(given);
  if (g.empty()) return {};
  for (const std::string& c : choices)
    if (bare(c) == g) return {c};
  constexpr std::size_t most = 3;
  std::size_t best = std::string::npos;
  std::vector<std::string> found;
  for (const std::string& c : choices) {
    const std::size_t d = edit_distance(g, bare(c));
    if (d < best) best = d, found.clear();
    if (d == best && found.size() < most) found.push_back(c);
  }
  // One edit in three letters at most, but always two: "grazin" for "grazing", "BK7" for "N-BK7".
  if (best <= std::max<std::size_t>(2, g.size() / 3)) return found;
  found.clear();
  if (g.size() >= 3)
    for (const std::string& c : choices) {
      const std::string b = bare(c);
      if ((b.find(g) != std::string::npos || g.find(b) != std::string::npos) && found.size() < most)
        found.push_back(c);
    }
  return found;
}

std::string did_you_mean(std::string_view given, const std::vector<std::string>& choices) {
  const std::vector<std::string> close = nearest(given, choices);
  if (close.empty()) return {};
  std::string s = "; did you mean ";
  for (std::size_t i = 0; i < close.size(); ++i)
    s += (i == 0 ? "" : i + 1 == close.size() ? " or " : ", ") + close[i];
  return s + "?";
}

std::string unknown_choice(std::string_view what, std::string_view value,
                           const std::vector<std::string>& choices) {
  return "unknown " + std::string(what) + " '" + std::string(value) +
         "'; expected one of: " + join(choices) + did_you_mean(value, choices);
}

std::vector<std::string> layout_names() {
  std::vector<std::string> names;
  for (const LayoutInfo& l : layout_table) names.emplace_back(l.name);
  return names;
}

std::optional<Precision> parse_precision_flag(std::string_view s) {
  return parse_precision(s);  // float32 and float64 included
}

std::vector<std::string> precision_spellings() {
  return {"float-fast", "float", "float-correct", "mixed", "double", "float32", "float64"};
}

std::string precision_help() {
  return "float-fast, float (alias float32), float-correct, mixed, double (alias float64)";
}

namespace {

/// `what` on stderr without allocating (fputs on the unbuffered stream), control bytes as '?':
/// the report of last resort where composing the message itself ran out of memory.
int fail_without_memory(int code, const char* what) {
  std::fputs("refract: error: ", stderr);
  for (const char* c = what; *c != '\0'; ++c)
    std::fputc(static_cast<unsigned char>(*c) < 0x20 && *c != '\n' ? '?' : *c, stderr);
  std::fputc('\n', stderr);
  return code;
}

/// fail(code, compose()), or `what` as it is where composing the message runs out of memory
/// (after an allocation failure inside the OpenCL compiler, little is left).
template <class Compose>
int fail_composed(int code, const char* what, Compose compose) {
  try {
    return fail(code, compose());
  } catch (const std::bad_alloc&) {
    return fail_without_memory(code, what);
  }
}

}  // namespace

int run_guarded(const std::function<int()>& body) {
  try {
    return body();
  } catch (const UsageError& e) {
    return fail_composed(exit_usage_error, e.what(), [&] { return std::string(e.what()); });
  } catch (const RejectedResults& e) {
    return fail_composed(exit_rejected_results, e.what(), [&] { return std::string(e.what()); });
  } catch (const ArgumentError& e) {
    // The library rejected an argument before anything ran (an index outside float's range,
    // a device selector that matches nothing): a usage error like ours.
    return fail_composed(exit_usage_error, e.what(), [&] { return with_flag_names(e.what()); });
  } catch (const Error& e) {
    return fail_composed(exit_runtime_error, e.what(), [&] { return with_flag_names(e.what()); });
  } catch (const io::OutputError& e) {
    const int code = e.usage() ? exit_usage_error : exit_runtime_error;
    return fail_composed(code, e.what(), [&] { return std::string(e.what()); });
  } catch (const npy::Error& e) {
    // Reading errors are turned into UsageError where the inputs are read; one that gets here
    // happened while writing the outputs.
    return fail_composed(exit_runtime_error, e.what(), [&] { return std::string(e.what()); });
  } catch (const std::bad_alloc&) {
    return fail_composed(exit_runtime_error, "out of host memory", [] {
      const AddressSpace memory = tightest_memory_limit();
      return memory.limit ? "out of host memory: " + memory.describe() +
                                " (raise the limit or trace fewer rays at a time)"
                          : std::string(
                                "out of host memory (the batch is too large for this "
                                "machine)");
    });
  } catch (const std::exception& e) {
    return fail_composed(exit_runtime_error, e.what(), [&] { return std::string(e.what()); });
  }
}

void run_subcommand(const std::function<int()>& body) {
  int code = run_guarded(body);
  // stdout is the command's result: a closed pipe (SIGPIPE is ignored, see main.cpp) or a full
  // disk is a failure, not exit 0. Files the command wrote were committed before stdout.
  std::cout.flush();
  errno = 0;
  if (std::fflush(stdout) != 0 || std::ferror(stdout) || !std::cout) {
    const int err = errno;
    if (code == exit_success)
      code = fail(exit_runtime_error, std::string("cannot write to stdout: ") +
                                          (err ? std::strerror(err) : "write error"));
  }
  if (code != exit_success) throw CLI::RuntimeError(code);
}

std::string format_bytes(std::uint64_t bytes) {
  static const char* const units[] = {"B", "KiB", "MiB", "GiB", "TiB", "PiB"};
  double value = static_cast<double>(bytes);
  std::size_t unit = 0;
  while (value >= 1024 && unit + 1 < std::size(units)) {
    value /= 1024;
    ++unit;
  }
  char text[32];
  if (unit == 0)
    std::snprintf(text, sizeof text, "%llu B", static_cast<unsigned long long>(bytes));
  else
    std::snprintf(text, sizeof text, "%.1f %s", value, units[unit]);
  return text;
}

}  // namespace refract::cli
