// refract tests: the command-line runner shared by tests/cli_test.cpp and tests/cli_scene_test.cpp.
// A fixture gives each test a fresh temporary directory and runs the `refract` binary
// (REFRACT_CLI, or REFRACT_CLI_PATH from the build) as a child process; helpers read back and
// compare the .npy files it writes.
#pragma once

#include <fcntl.h>
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "refract/npy.hpp"
#include "refract/refract.hpp"

extern char** environ;

namespace refract_cli_test {

namespace fs = std::filesystem;
namespace npy = refract::npy;

struct CliResult {
  int exit_code = -1;  ///< The process's exit status, or -signal if it was killed.
  std::string out, err;
};

/// Environment changes for the child: a value sets the variable, nullopt removes it.
using EnvChanges = std::vector<std::pair<std::string, std::optional<std::string>>>;

inline std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// One Engine per test binary for the in-process reference results.
inline refract::Engine& engine() {
  static refract::Engine e;
  return e;
}

class CliFixture : public ::testing::Test {
 protected:
  void SetUp() override {
    const char* cli = std::getenv("REFRACT_CLI");
#ifdef REFRACT_CLI_PATH
    // A build-time default, for runners that do not pass the environment through.
    if (cli == nullptr || *cli == '\0') cli = REFRACT_CLI_PATH;
#endif
    if (cli == nullptr || *cli == '\0')
      GTEST_SKIP() << "REFRACT_CLI is not set: it must name the refract binary (ctest sets it; "
                      "by hand: REFRACT_CLI=build/refract ./tests/refract_tests)";
    cli_ = cli;
    ASSERT_TRUE(fs::exists(cli_)) << "REFRACT_CLI=" << cli_ << " does not exist";
    static std::atomic<int> counter{0};
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string(info->test_suite_name()) + "-" + info->name();
    std::replace_if(
        name.begin(), name.end(), [](char c) { return !std::isalnum(c); }, '_');
    root_ = fs::temp_directory_path() / ("refract-cli-" + std::to_string(::getpid()) + "-" +
                                         std::to_string(counter++) + "-" + name);
    fs::remove_all(root_);
    fs::create_directories(root_ / "io");
    fs::create_directories(root_ / "work");
    work_ = root_ / "work";
  }
  void TearDown() override {
    std::error_code ignored;
    if (!root_.empty() && !HasFailure()) fs::remove_all(root_, ignored);
  }

  /// Runs `refract args...`; stdout and stderr are captured through files outside work_.
  CliResult run(const std::vector<std::string>& args, const EnvChanges& env = {},
                const fs::path& cwd = {}) {
    const fs::path out = root_ / "io" / ("stdout" + std::to_string(runs_));
    const fs::path err = root_ / "io" / ("stderr" + std::to_string(runs_++));

    std::vector<std::string> env_strings;
    for (char** e = environ; *e != nullptr; ++e) {
      const std::string entry = *e;
      const std::string key = entry.substr(0, entry.find('='));
      if (std::none_of(env.begin(), env.end(), [&](const auto& c) { return c.first == key; }))
        env_strings.push_back(entry);
    }
    for (const auto& [key, value] : env)
      if (value) env_strings.push_back(key + "=" + *value);
    std::vector<char*> envp;
    for (std::string& s : env_strings) envp.push_back(s.data());
    envp.push_back(nullptr);

    std::vector<std::string> argv_strings = launcher_;
    argv_strings.push_back(cli_);
    argv_strings.insert(argv_strings.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (std::string& s : argv_strings) argv.push_back(s.data());
    argv.push_back(nullptr);

    // posix_spawn rather than fork: this process runs OpenCL threads, and a forked child of a
    // multithreaded process may only call async-signal-safe functions.
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&actions, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (!cwd.empty()) posix_spawn_file_actions_addchdir_np(&actions, cwd.c_str());
    pid_t pid = 0;
    const int spawned = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), envp.data());
    posix_spawn_file_actions_destroy(&actions);
    CliResult r;
    if (spawned != 0) {
      ADD_FAILURE() << "posix_spawn " << cli_ << ": " << std::strerror(spawned);
      return r;
    }
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
    r.out = slurp(out);
    r.err = slurp(err);
    return r;
  }

  std::string cli_;
  /// Words before the binary (e.g. a shell that sets a ulimit, then `exec "$0" "$@"`).
  std::vector<std::string> launcher_;
  fs::path root_, work_;
  int runs_ = 0;
};

inline std::string describe(const CliResult& r) {
  return "exit " + std::to_string(r.exit_code) + "\n--- stdout:\n" + r.out + "--- stderr:\n" +
         r.err;
}

/// Checks a file the CLI wrote: dtype, shape and every byte.
template <class T>
void expect_npy_equals(const fs::path& file, std::vector<std::size_t> shape,
                       const std::vector<T>& expected) {
  SCOPED_TRACE(file.string());
  ASSERT_TRUE(fs::exists(file));
  const npy::Array a = npy::read(file);
  EXPECT_EQ(a.dtype, npy::dtype_of<T>()) << npy::to_string(a.dtype);
  EXPECT_EQ(a.shape, shape) << npy::format_shape(a.shape);
  ASSERT_EQ(a.bytes.size(), expected.size() * sizeof(T));
  if (a.bytes.empty()) return;  // memcmp of null pointers is undefined even for 0 bytes (UBSan)
  EXPECT_EQ(std::memcmp(a.bytes.data(), expected.data(), a.bytes.size()), 0)
      << "contents differ from the library's own result on the same inputs";
}

template <class T>
std::vector<T> npy_values(const fs::path& file) {
  const npy::Array a = npy::read(file);
  EXPECT_EQ(a.dtype, npy::dtype_of<T>()) << file;
  std::vector<T> v(a.bytes.size() / sizeof(T));
  std::memcpy(v.data(), a.bytes.data(), a.bytes.size());
  return v;
}

}  // namespace refract_cli_test
