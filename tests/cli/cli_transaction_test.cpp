// refract tests: the one output transaction (refract/output_transaction.hpp) as the command line
// uses it, the refusals before any work (non-regular inputs, counts, paths) and stdout's
// failures. Faults the OS cannot give on demand are injected with REFRACT_FAULT_INJECT (a rename
// failing with EBUSY, SIGKILL between two steps); a concurrent writer is this process holding
// the lock; the crash-consistency test kills `refract trace` at random points of its run.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/file.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <nlohmann/json.hpp>
#include <random>
#include <thread>

#include "cli_runner.hpp"

namespace refract_cli_test {
namespace {

/// Spawns argv with stdout on `out_fd` (-1: /dev/null) and stderr into `err`; returns the pid.
pid_t spawn(std::vector<std::string> args, int out_fd, const std::string& err) {
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (out_fd >= 0)
    posix_spawn_file_actions_adddup2(&actions, out_fd, 1);
  else
    posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  EXPECT_EQ(rc, 0) << "posix_spawn " << args[0];
  return rc == 0 ? pid : -1;
}

class CliTransaction : public CliFixture {
 protected:
  /// `refract trace --generate n` into `out`, with the environment changes given.
  CliResult trace(std::size_t n, const fs::path& out, const EnvChanges& env = {}) {
    return run({"trace", "--generate", std::to_string(n), "--eta1", "1", "--eta2", "1.5", "--quiet",
                "--out", out.string()},
               env);
  }

  /// `refract args...` under `ulimit -v kb`, as in docs/robustness.md, "Memory limits" (the shell
  /// sets the limit, then execs the binary).
  CliResult run_limited(std::size_t kb, const std::vector<std::string>& args,
                        const EnvChanges& env = {}) {
    launcher_ = {"/bin/sh", "-c", "ulimit -v " + std::to_string(kb) + " && exec \"$0\" \"$@\""};
    CliResult r = run(args, env);
    launcher_.clear();
    return r;
  }

  /// A vendor folder holding PoCL's ICD file alone (CI's also holds Intel's runtime, whose
  /// libraries would take address space of their own), for OCL_ICD_VENDORS; empty (the test
  /// is skipped) where PoCL's ICD file is missing.
  fs::path pocl_only_vendors() {
    const char* vendors = std::getenv("OCL_ICD_VENDORS");
    const fs::path icd =
        fs::path(vendors != nullptr && *vendors ? vendors : "/etc/OpenCL/vendors") / "pocl.icd";
    if (!fs::exists(icd)) return {};
    fs::create_directories(work_ / "pocl-only");
    if (!fs::exists(work_ / "pocl-only" / "pocl.icd"))
      fs::copy_file(icd, work_ / "pocl-only" / "pocl.icd");
    return work_ / "pocl-only";
  }

  /// run_limited with PoCL as the only platform.
  CliResult run_limited_on_pocl(std::size_t kb, const std::vector<std::string>& args,
                                EnvChanges env = {}) {
    const fs::path vendors = pocl_only_vendors();
    if (vendors.empty()) {
      ADD_FAILURE() << "PoCL's pocl.icd is missing";
      return {};
    }
    env.emplace_back("OCL_ICD_VENDORS", vendors.string());
    return run_limited(kb, args, env);
  }

  /// Names in `dir` (hidden ones included).
  static std::set<std::string> names_in(const fs::path& dir) {
    std::set<std::string> names;
    for (const auto& e : fs::directory_iterator(dir)) names.insert(e.path().filename().string());
    return names;
  }

  /// The temporaries refract left in `dir` (`.NAME.refract-new-...`).
  static std::vector<std::string> temporaries_in(const fs::path& dir) {
    std::vector<std::string> t;
    for (const std::string& n : names_in(dir))
      if (n.find(".refract-new-") != std::string::npos) t.push_back(n);
    return t;
  }

  /// The number of rays of a complete set in `dir`: summary.json's, and every file's rows equal
  /// to it. Fails the test (and returns 0) for a mixed or partial set.
  static std::size_t complete_set(const fs::path& dir) {
    const std::set<std::string> expected = {"incident.npy",  "normal.npy", "transmitted.npy",
                                            "reflected.npy", "status.npy", "summary.json"};
    EXPECT_EQ(names_in(dir), expected) << dir;
    const nlohmann::json summary = nlohmann::json::parse(slurp(dir / "summary.json"));
    const std::size_t rays = summary.at("rays").get<std::size_t>();
    for (const std::string& f : expected) {
      if (f == "summary.json") continue;
      const npy::Array a = npy::read(dir / f);
      EXPECT_EQ(a.shape.at(0), rays) << f << " of a set of " << rays << " rays";
      if (a.shape.at(0) != rays) return 0;
    }
    return rays;
  }
};

// ---- The summary, stdout and paths ----

// ASan and TSan reserve terabytes of shadow address space as an instrumented process starts:
// under `ulimit -v` it cannot start at all ("ReserveShadowMemoryRange failed"), so the tests that
// run the CLI under a memory limit run in the plain build only (scripts/test.sh runs both).
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define REFRACT_SKIP_UNDER_SANITIZER_SHADOW() \
  GTEST_SKIP() << "a sanitizer's shadow memory cannot start under ulimit -v"
#else
#define REFRACT_SKIP_UNDER_SANITIZER_SHADOW() (void)0
#endif

TEST_F(CliTransaction, SummaryIsWrittenIntoTheDirectoryAndNothingBeside) {
  const fs::path out = work_ / "out";
  const CliResult r = trace(10, out);
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  EXPECT_EQ(complete_set(out), 10u);
  const nlohmann::json summary = nlohmann::json::parse(slurp(out / "summary.json"));
  EXPECT_EQ(summary.at("out"), out.string());
  // Nothing beside DIR: no temporary, and the lock file is removed on the way out.
  EXPECT_EQ(names_in(work_), (std::set<std::string>{"out"}));
}

TEST_F(CliTransaction, NonUtf8OutWithJsonIsRefusedBeforeAnything) {
  const fs::path out = work_ / "o\xff";
  const CliResult r = run({"trace", "--generate", "10", "--eta1", "1", "--eta2", "1.5", "--json",
                           "--out", out.string()});
  EXPECT_EQ(r.exit_code, 2) << describe(r);
  EXPECT_NE(r.err.find("o\\xff' is not valid UTF-8"), std::string::npos) << r.err;
  EXPECT_TRUE(names_in(work_).empty()) << "something was written";
}

TEST_F(CliTransaction, NonUtf8SceneWithJsonIsRefusedWithExit2) {
  const fs::path scene = work_ / "s\xff.json";
  std::ofstream(scene) << R"({"interfaces": [{"name": "w", "outside": "vacuum", "inside": "g"}],
                              "materials": {"g": 1.5}, "outputs": ["transmitted"]})";
  CliResult r = run({"scene", "explain", "--json", scene.string()});
  EXPECT_EQ(r.exit_code, 2) << describe(r);
  EXPECT_EQ(r.out, "");
  r = run({"trace", "--generate", "10", "--scene", scene.string(), "--json", "--out",
           (work_ / "out").string()});
  EXPECT_EQ(r.exit_code, 2) << describe(r);
  EXPECT_FALSE(fs::exists(work_ / "out"));
}

TEST_F(CliTransaction, FullStdoutIsAFailureThatWritesNothing) {
  // stdout is written before the commit: a full disk there is exit 1 and DIR as it was. Before:
  // exit 1 with the new set written ("had been written completely before it"), against "no file
  // changes unless the exit status is 0".
  const fs::path out = work_ / "out";
  ASSERT_EQ(trace(7, out).exit_code, 0);
  const int full = ::open("/dev/full", O_WRONLY);
  ASSERT_GE(full, 0);
  const std::string err = (root_ / "io" / "err").string();
  const pid_t pid = spawn({cli_, "trace", "--generate", "10", "--eta1", "1", "--eta2", "1.5",
                           "--json", "--quiet", "--out", out.string()},
                          full, err);
  ::close(full);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1);
  EXPECT_NE(slurp(err).find("cannot write to stdout: No space left on device; nothing was "
                            "written (--out " +
                            out.string() + " is as it was)"),
            std::string::npos)
      << slurp(err);
  EXPECT_EQ(complete_set(out), 7u) << "written although the run failed";
  EXPECT_EQ(names_in(work_), (std::set<std::string>{"out"}));
  // The same for accuracy's files.
  const int full_again = ::open("/dev/full", O_WRONLY);
  const fs::path json = work_ / "rows.json";
  const pid_t accuracy = spawn(
      {cli_, "accuracy", "--rays-per-batch", "8", "--families", "normal", "--methods", "heckbert",
       "--forms", "stable", "--precisions", "float", "--quiet", "--out-json", json.string()},
      full_again, err);
  ::close(full_again);
  ASSERT_EQ(::waitpid(accuracy, &status, 0), accuracy);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1) << slurp(err);
  EXPECT_NE(slurp(err).find("nothing was written (--out-json is as it was)"), std::string::npos)
      << slurp(err);
  EXPECT_FALSE(fs::exists(json));
}

TEST_F(CliTransaction, ClosedPipeIsExit1NotSigpipe) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  ::close(fds[0]);  // nobody reads: the first write gets EPIPE (SIGPIPE is ignored)
  const std::string err = (root_ / "io" / "err").string();
  const pid_t pid = spawn(
      {cli_, "trace", "--generate", "10", "--eta1", "1", "--eta2", "1.5", "--quiet"}, fds[1], err);
  ::close(fds[1]);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 1);
  EXPECT_NE(slurp(err).find("cannot write to stdout: Broken pipe"), std::string::npos)
      << slurp(err);
}

TEST_F(CliTransaction, DanglingLinkAsOutIsRefusedAndKept) {
  fs::create_symlink("nowhere", work_ / "link");
  const CliResult r = trace(10, work_ / "link");
  EXPECT_EQ(r.exit_code, 2) << describe(r);
  EXPECT_NE(r.err.find("is a symbolic link to 'nowhere', which does not exist"), std::string::npos)
      << r.err;
  EXPECT_TRUE(fs::is_symlink(work_ / "link")) << "the user's link was removed";
  EXPECT_EQ(names_in(work_), std::set<std::string>{"link"});
}

TEST_F(CliTransaction, SymbolicLinkLoopIsRefusedAndKept) {
  fs::create_symlink("loopB", work_ / "loopA");
  fs::create_symlink("loopA", work_ / "loopB");
  const CliResult r = trace(10, work_ / "loopA" / "sub");
  EXPECT_EQ(r.exit_code, 2) << describe(r);
  EXPECT_NE(r.err.find("Too many levels of symbolic links"), std::string::npos) << r.err;
  EXPECT_EQ(names_in(work_), (std::set<std::string>{"loopA", "loopB"}));
}

TEST_F(CliTransaction, LinkToADirectoryIsFollowedAndStays) {
  fs::create_directories(work_ / "real");
  fs::create_directory_symlink("real", work_ / "link");
  const CliResult r = trace(10, work_ / "link");
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  EXPECT_TRUE(fs::is_symlink(work_ / "link"));
  EXPECT_EQ(complete_set(work_ / "real"), 10u);
}

TEST_F(CliTransaction, TooLongOutIsRefusedBeforeTracing) {
  const CliResult r = run({"trace", "--generate", "10", "--eta1", "1", "--eta2", "1.5", "--out",
                           (work_ / std::string(240, 'a')).string()});
  EXPECT_EQ(r.exit_code, 2) << describe(r);
  EXPECT_NE(r.err.find("is too long"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("refract: device"), std::string::npos) << "refused after opening the device";
}

// ---- Replacing an earlier set ----

TEST_F(CliTransaction, NewSetReplacesTheOldWholeAndCarriesOverOtherFiles) {
  const fs::path out = work_ / "out";
  ASSERT_EQ(trace(10, out).exit_code, 0);
  std::ofstream(out / "notes.txt") << "mine";
  // Traced from the first run's rays: the inputs inside DIR stay beside the new outputs.
  const CliResult r = run({"trace", "--incident", (out / "incident.npy").string(), "--normal",
                           (out / "normal.npy").string(), "--eta1", "1", "--eta2", "1.33",
                           "--outputs", "transmitted,status", "--quiet", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  EXPECT_EQ(names_in(out), (std::set<std::string>{"incident.npy", "normal.npy", "notes.txt",
                                                  "status.npy", "summary.json", "transmitted.npy"}))
      << "reflected.npy of the old set must go, the inputs and notes.txt stay";
  EXPECT_EQ(slurp(out / "notes.txt"), "mine");
  EXPECT_EQ(npy::read(out / "incident.npy").shape.at(0), 10u);
  EXPECT_TRUE(temporaries_in(work_).empty());
}

TEST_F(CliTransaction, LinkedInputsInsideTheOutputDirectoryStayLinks) {
  // DIR/incident.npy and DIR/normal.npy are links to another run's rays and the run's own
  // inputs. Before: the exit-0 run dropped both links (they bear refract's output names), and
  // the same command then failed with "D/incident.npy (--incident): no such file".
  const fs::path rays = work_ / "rays", out = work_ / "out";
  ASSERT_EQ(trace(10, rays).exit_code, 0);
  fs::create_directories(out);
  fs::create_symlink("../rays/incident.npy", out / "incident.npy");
  fs::create_symlink("../rays/normal.npy", out / "normal.npy");
  for (int k = 0; k < 2; ++k) {
    const CliResult r = run({"trace", "--incident", (out / "incident.npy").string(), "--normal",
                             (out / "normal.npy").string(), "--eta1", "1", "--eta2", "1.5",
                             "--quiet", "--out", out.string()});
    ASSERT_EQ(r.exit_code, 0) << "run " << k << ": " << describe(r);
    for (const char* name : {"incident.npy", "normal.npy"}) {
      EXPECT_TRUE(fs::is_symlink(out / name)) << name << " after run " << k;
      EXPECT_EQ(fs::read_symlink(out / name), fs::path("../rays") / name);
    }
    EXPECT_EQ(npy::read(out / "transmitted.npy").shape.at(0), 10u);
  }
  EXPECT_EQ(complete_set(rays), 10u) << "the linked files changed";
}

TEST_F(CliTransaction, OutThatIsTheWorkingDirectoryIsRefused) {
  // The exchange replaces DIR itself; run from inside DIR, `--out .` (or DIR's full path) left
  // the shell in the removed old directory (exit 0, then `ls transmitted.npy` failed there).
  const fs::path out = work_ / "out";
  ASSERT_EQ(trace(10, out).exit_code, 0);
  for (const std::string& given : {std::string("."), out.string()}) {
    const CliResult r =
        run({"trace", "--generate", "20", "--eta1", "1", "--eta2", "1.5", "--out", given}, {}, out);
    EXPECT_EQ(r.exit_code, 2) << given << ": " << describe(r);
    EXPECT_NE(r.err.find("refract: error: --out " + given +
                         " is the working directory: refract "
                         "replaces the output directory as a whole"),
              std::string::npos)
        << r.err;
    EXPECT_EQ(r.err.find("refract: device"), std::string::npos) << "refused after the device";
  }
  EXPECT_EQ(complete_set(out), 10u);
  EXPECT_EQ(names_in(work_), (std::set<std::string>{"out"}));
  const CliResult below =
      run({"trace", "--generate", "20", "--eta1", "1", "--eta2", "1.5", "--quiet", "--out", "run1"},
          {}, out);
  EXPECT_EQ(below.exit_code, 0) << describe(below);
  EXPECT_EQ(complete_set(out / "run1"), 20u);
}

TEST_F(CliTransaction, WriteProtectedOutIsRefusedForAnOrdinaryUser) {
  // As user nobody (root is let through, as the kernel lets it): `chmod 555 DIR` and a mode-444
  // --out-json file are refused with exit 2 before any work, the old content kept. Before: DIR
  // was replaced with a warning and each run left a mode-555 copy of the old set beside it that
  // no later run could remove.
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to run refract as another user (setpriv)";
  if (!fs::exists("/usr/bin/setpriv")) GTEST_SKIP() << "setpriv (util-linux) is missing";
  char tmpl[] = "/tmp/refract-nobody-XXXXXX";
  ASSERT_NE(::mkdtemp(tmpl), nullptr);
  const fs::path dir = tmpl;
  fs::permissions(dir, fs::perms::all);
  const std::vector<std::string> as_nobody = {"/usr/bin/setpriv",
                                              "--reuid=nobody",
                                              "--regid=nogroup",
                                              "--clear-groups",
                                              "env",
                                              "HOME=" + dir.string(),
                                              "POCL_CACHE_DIR=" + (dir / "cache").string()};
  auto run_as_nobody = [&](std::vector<std::string> args) {
    args.insert(args.begin(), cli_);
    args.insert(args.begin(), as_nobody.begin(), as_nobody.end());
    const std::string out = (dir / "stdout").string(), err = (root_ / "io" / "err").string();
    const int fd = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const pid_t pid = spawn(args, fd, err);
    ::close(fd);
    int status = 0;
    ::waitpid(pid, &status, 0);
    return std::make_pair(WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(err));
  };
  // The build tree must be reachable for nobody (a checkout under a mode-700 directory is not).
  if (run_as_nobody({"--version"}).first != 0)
    GTEST_SKIP() << "user nobody cannot run " << cli_ << " (a directory above it is closed)";
  const fs::path out = dir / "D";
  const std::vector<std::string> trace_args = {"trace",  "--generate", "10",      "--eta1", "1",
                                               "--eta2", "1.5",        "--quiet", "--out",  out};
  ASSERT_EQ(run_as_nobody(trace_args).first, 0);
  fs::permissions(out, fs::perms::owner_read | fs::perms::owner_exec | fs::perms::group_read |
                           fs::perms::group_exec | fs::perms::others_read | fs::perms::others_exec);
  for (int k = 0; k < 2; ++k) {
    const auto [code, err] = run_as_nobody(trace_args);
    EXPECT_EQ(code, 2) << err;
    EXPECT_NE(err.find("refract: error: --out " + out.string() +
                       " is write-protected: refract "
                       "replaces it and its files; make it writable (chmod u+w)"),
              std::string::npos)
        << err;
  }
  EXPECT_EQ(complete_set(out), 10u);
  std::set<std::string> beside;
  for (const auto& e : fs::directory_iterator(dir)) beside.insert(e.path().filename().string());
  EXPECT_EQ(beside, (std::set<std::string>{"D", "cache", "stdout"}));
  // A read-only file target is refused the same way.
  const fs::path json = dir / "accuracy.json";
  std::ofstream(json) << "{}";
  ASSERT_EQ(::chown(json.c_str(), 65534, 65534), 0);
  fs::permissions(json, fs::perms::owner_read | fs::perms::group_read | fs::perms::others_read);
  const auto [code, err] = run_as_nobody(
      {"accuracy", "--rays-per-batch", "8", "--families", "normal", "--out-json", json});
  EXPECT_EQ(code, 2) << err;
  EXPECT_NE(err.find("--out-json " + json.string() + " is write-protected"), std::string::npos)
      << err;
  EXPECT_EQ(slurp(json), "{}");
  fs::permissions(out, fs::perms::owner_all);
  fs::remove_all(dir);
}

TEST_F(CliTransaction, FailingRenameLeavesThePreviousSetWhole) {
  const fs::path out = work_ / "out";
  ASSERT_EQ(trace(10, out).exit_code, 0);
  const CliResult r = trace(20, out, {{"REFRACT_FAULT_INJECT", "fail-rename:1"}});
  EXPECT_EQ(r.exit_code, 1) << describe(r);
  EXPECT_NE(r.err.find("Device or resource busy"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("nothing was written"), std::string::npos) << r.err;
  EXPECT_EQ(complete_set(out), 10u);
  EXPECT_TRUE(temporaries_in(work_).empty()) << "the failed run's temporary was left";
}

TEST_F(CliTransaction, KillBeforeTheRenameLeavesTheOldSetAndTheNextRunCleansUp) {
  const fs::path out = work_ / "out";
  ASSERT_EQ(trace(10, out).exit_code, 0);
  const CliResult killed = trace(20, out, {{"REFRACT_FAULT_INJECT", "kill:staged"}});
  EXPECT_EQ(killed.exit_code, -SIGKILL) << describe(killed);
  EXPECT_EQ(complete_set(out), 10u);
  ASSERT_EQ(temporaries_in(work_).size(), 1u) << "the killed run's temporary";
  ASSERT_EQ(trace(30, out).exit_code, 0);
  EXPECT_EQ(complete_set(out), 30u);
  EXPECT_TRUE(temporaries_in(work_).empty()) << "the stale temporary was not removed";
}

TEST_F(CliTransaction, KillAfterTheExchangeLeavesTheNewSetAndTheNextRunCleansUp) {
  const fs::path out = work_ / "out";
  ASSERT_EQ(trace(10, out).exit_code, 0);
  std::ofstream(out / "notes.txt") << "mine";
  const CliResult killed = trace(20, out, {{"REFRACT_FAULT_INJECT", "kill:exchanged"}});
  EXPECT_EQ(killed.exit_code, -SIGKILL) << describe(killed);
  ASSERT_EQ(temporaries_in(work_).size(), 1u) << "the old set, not yet removed";
  ASSERT_EQ(trace(30, out).exit_code, 0);
  EXPECT_TRUE(temporaries_in(work_).empty()) << "the stale old set was not removed";
  EXPECT_EQ(slurp(out / "notes.txt"), "mine") << "removing the old set lost the user's file";
}

TEST_F(CliTransaction, ASecondWriterFailsAtOnceAndChangesNothing) {
  const fs::path out = work_ / "out";
  ASSERT_EQ(trace(10, out).exit_code, 0);
  // This process holds the lock, as a running `refract trace --out out` would.
  const int fd = ::open((work_ / ".out.refract-lock").c_str(), O_RDWR | O_CREAT, 0644);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::flock(fd, LOCK_EX | LOCK_NB), 0);
  const CliResult r =
      run({"trace", "--generate", "20", "--eta1", "1", "--eta2", "1.5", "--out", out.string()});
  ::close(fd);
  EXPECT_EQ(r.exit_code, 1) << describe(r);
  EXPECT_NE(r.err.find("is being written by another process"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("refract does not wait"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("refract: device"), std::string::npos) << "the second writer traced";
  EXPECT_EQ(complete_set(out), 10u);
}

TEST_F(CliTransaction, KilledAtRandomPointsTheTargetIsAlwaysOneWholeSet) {
  // Runs of 2^17 and 2^17 + 1 rays (about 5 MB a set) killed after a random delay over a run's
  // length; after each kill DIR holds a whole set of one of the two sizes, never a mix.
  const fs::path out = work_ / "out";
  const std::size_t sizes[2] = {131072, 131073};
  ASSERT_EQ(trace(sizes[0], out).exit_code, 0);
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(trace(sizes[1], out).exit_code, 0);
  const double run_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::mt19937 random(20261215);
  const std::string err = (root_ / "io" / "err").string();
  int killed = 0, finished = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(25);
  for (int k = 0; k < 40 && std::chrono::steady_clock::now() < deadline; ++k) {
    const pid_t pid = spawn({cli_, "trace", "--generate", std::to_string(sizes[k % 2]), "--eta1",
                             "1", "--eta2", "1.5", "--quiet", "--out", out.string()},
                            -1, err);
    ASSERT_GT(pid, 0);
    std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(
        std::uniform_real_distribution<double>(0, 1.1 * run_ms)(random)));
    ::kill(pid, SIGKILL);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    (WIFSIGNALED(status) ? killed : finished) += 1;
    const std::size_t rays = complete_set(out);
    ASSERT_TRUE(rays == sizes[0] || rays == sizes[1]) << "after run " << k << ": " << rays;
  }
  EXPECT_GT(killed, 5) << "too few runs were killed to test anything";
  std::cout << killed << " runs killed, " << finished << " finished (a run takes " << run_ms
            << " ms)\n";
  ASSERT_EQ(trace(10, out).exit_code, 0);
  EXPECT_TRUE(temporaries_in(work_).empty()) << "stale temporaries were not removed";
}

TEST_F(CliTransaction, TerminationSignalsRemoveTheTemporaryAndTheLockAndEndTheRun) {
  // SIGINT, SIGTERM and SIGHUP at moments spread over a run of 2^20 rays (about 40 MB a set):
  // the run dies of the signal (128 + N in a shell) or has finished, DIR holds a whole set of
  // the old size or the new one, and nothing is left beside it: no temporary, no lock file.
  // Before: the staging directory stayed until a later run of the same --out, and every run
  // left .DIR.refract-lock.
  const fs::path out = work_ / "out";
  const std::size_t sizes[2] = {1 << 20, (1 << 20) + 1};
  ASSERT_EQ(trace(sizes[0], out).exit_code, 0);
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(trace(sizes[1], out).exit_code, 0);
  const double run_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  const std::string err = (root_ / "io" / "err").string();
  int signalled = 0, k = 0;
  for (const int sig : {SIGINT, SIGTERM, SIGHUP})
    for (const double at : {0.15, 0.45, 0.75, 0.95}) {
      SCOPED_TRACE(std::string(::sigabbrev_np(sig)) + " at " + std::to_string(at) + " of a run");
      const pid_t pid = spawn({cli_, "trace", "--generate", std::to_string(sizes[++k % 2]),
                               "--eta1", "1", "--eta2", "1.5", "--quiet", "--out", out.string()},
                              -1, err);
      ASSERT_GT(pid, 0);
      std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(at * run_ms));
      ::kill(pid, sig);
      int status = 0;
      ASSERT_EQ(::waitpid(pid, &status, 0), pid);
      if (WIFSIGNALED(status)) {
        EXPECT_EQ(WTERMSIG(status), sig) << slurp(err);
        ++signalled;
      } else {
        EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status << slurp(err);
      }
      const std::size_t rays = complete_set(out);
      EXPECT_TRUE(rays == sizes[0] || rays == sizes[1]) << rays;
      EXPECT_EQ(names_in(work_), (std::set<std::string>{"out"})) << "left beside --out";
    }
  EXPECT_GE(signalled, 6) << "too few runs were interrupted to test anything (a run takes "
                          << run_ms << " ms)";
}

TEST_F(CliTransaction, ConcurrentWritersLeaveOneWholeSetAndNothingBeside) {
  // Six writers of one --out at once, four times: each either wins (exit 0) or fails at once
  // naming the other writer (exit 1); the lock file goes with the last holder, and a writer
  // that locked a file its holder had just removed opens the name again.
  const fs::path out = work_ / "out";
  for (int round = 0; round < 4; ++round) {
    std::vector<pid_t> pids;
    std::vector<std::string> errs;
    for (int w = 0; w < 6; ++w) {
      errs.push_back((root_ / "io" / ("err" + std::to_string(w))).string());
      pids.push_back(spawn({cli_, "trace", "--generate", std::to_string(10000 + w), "--eta1", "1",
                            "--eta2", "1.5", "--quiet", "--out", out.string()},
                           -1, errs.back()));
    }
    int won = 0;
    for (std::size_t w = 0; w < pids.size(); ++w) {
      int status = 0;
      ASSERT_EQ(::waitpid(pids[w], &status, 0), pids[w]);
      ASSERT_TRUE(WIFEXITED(status)) << status;
      if (WEXITSTATUS(status) == 0) {
        ++won;
      } else {
        EXPECT_EQ(WEXITSTATUS(status), 1) << slurp(errs[w]);
        EXPECT_NE(slurp(errs[w]).find("is being written by another process"), std::string::npos)
            << slurp(errs[w]);
      }
    }
    EXPECT_GE(won, 1) << "round " << round;
    const std::size_t rays = complete_set(out);
    EXPECT_TRUE(rays >= 10000 && rays < 10006) << rays;
    EXPECT_EQ(names_in(work_), (std::set<std::string>{"out"})) << "round " << round;
  }
}

// ---- Refused before reading: non-regular inputs ----

TEST_F(CliTransaction, NamedPipesAndDevicesAsInputsAreRefusedUnopened) {
  ASSERT_EQ(::mkfifo((work_ / "fifo").c_str(), 0644), 0);
  ASSERT_EQ(trace(4, work_ / "rays").exit_code, 0);
  const std::string fifo = (work_ / "fifo").string(), rays = (work_ / "rays").string();
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
      {"--incident", {"--incident", fifo, "--normal", rays + "/normal.npy"}},
      {"--normal", {"--incident", rays + "/incident.npy", "--normal", fifo}},
      {"--normal", {"--incident", rays + "/incident.npy", "--normal", "/dev/zero"}},
  };
  for (const auto& [flag, files] : cases) {
    std::vector<std::string> args = {
        "trace", "--eta1", "1", "--eta2", "1.5", "--out", (work_ / "out").string()};
    args.insert(args.end(), files.begin(), files.end());
    const CliResult r = run(args);  // a hang here is the bug (ctest's timeout ends it)
    EXPECT_EQ(r.exit_code, 2) << flag << ": " << describe(r);
    EXPECT_NE(r.err.find("(" + flag + "): is a "), std::string::npos) << r.err;
  }
  EXPECT_FALSE(fs::exists(work_ / "out"));
}

TEST_F(CliTransaction, NamedPipeInTheKernelFolderIsRefusedUnopened) {
  // A copy of the source tree's kernels (and the headers they share with the host), with a
  // named pipe in place of trace.cl.
  const fs::path source = fs::path(REFRACT_TEST_DATA_DIR) / ".." / "..";
  fs::copy(source / "kernels", work_ / "kernels", fs::copy_options::recursive);
  fs::create_directories(work_ / "include");
  fs::copy(source / "include" / "refract", work_ / "include" / "refract",
           fs::copy_options::recursive);
  fs::remove(work_ / "kernels" / "trace.cl");
  ASSERT_EQ(::mkfifo((work_ / "kernels" / "trace.cl").c_str(), 0644), 0);
  const CliResult r = run({"trace", "--generate", "4", "--eta1", "1", "--eta2", "1.5"},
                          {{"REFRACT_KERNEL_DIR", (work_ / "kernels").string()}});
  EXPECT_EQ(r.exit_code, 1) << describe(r);
  EXPECT_NE(r.err.find("is not a regular file but a named pipe"), std::string::npos) << r.err;
}

// ---- Counts and spellings refused with exit 2 ----

TEST_F(CliTransaction, SeedsOutOfRangeAreRefused) {
  for (const char* seed : {"-1", "18446744073709551616", "1e23", "0x10"}) {
    const CliResult r =
        run({"trace", "--generate", "4", "--eta1", "1", "--eta2", "1.5", "--seed", seed});
    EXPECT_EQ(r.exit_code, 2) << seed << ": " << describe(r);
    EXPECT_NE(r.err.find("a seed is a whole number from 0 to 18446744073709551615"),
              std::string::npos)
        << r.err;
  }
  const CliResult r = run({"trace", "--generate", "4", "--eta1", "1", "--eta2", "1.5", "--seed",
                           "18446744073709551615", "--json", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  EXPECT_EQ(nlohmann::json::parse(r.out).at("seed").get<std::uint64_t>(), 18446744073709551615u);
}

TEST_F(CliTransaction, AccuracyBatchSizesBeyondTheCapAreRefused) {
  // Named as written: CLI11 alone read "-4" as 18446744073709551612 and "" as 0.
  for (const char* n : {"2305843009213693952", "18446744073709551615", "16777217", "-4", "0", "",
                        "1.5", "99999999999999999999999"}) {
    const CliResult r = run({"accuracy", "--rays-per-batch", n});
    EXPECT_EQ(r.exit_code, 2) << n << ": " << describe(r);
    const std::string shown = *n ? n : "\"\"";
    EXPECT_NE(r.err.find("--rays-per-batch: " + shown +
                         " is not a whole number from 1 to 16777216 (2^24), the rays per batch"),
              std::string::npos)
        << r.err;
  }
}

TEST_F(CliTransaction, IndicesThatAreNoNumbersAreNamedAsWritten) {
  for (const char* flag : {"--eta1", "--eta2"})
    for (const char* x : {"", "1.5x", "abc", " 1"}) {
      std::vector<std::string> a = {"trace", "--generate", "4", "--eta1", "1", "--eta2", "1.5"};
      *std::find(a.begin(), a.end(), std::string(flag) == "--eta1" ? "1" : "1.5") = x;
      const CliResult r = run(a);
      EXPECT_EQ(r.exit_code, 2) << flag << " '" << x << "': " << describe(r);
      const std::string shown = *x ? x : "\"\"";
      EXPECT_NE(
          r.err.find(std::string(flag) + ": " + shown + " is not a number (a refractive index)"),
          std::string::npos)
          << r.err;
    }
}

TEST_F(CliTransaction, AccuracyFilesAreBothOrNeither) {
  const std::vector<std::string> small = {
      "accuracy", "--families",   "standard", "--methods",        "heckbert", "--forms",
      "stable",   "--precisions", "float",    "--rays-per-batch", "8",        "--quiet"};
  // A directory as --out-json FILE: refused before the run, nothing left beside it.
  fs::create_directories(work_ / "dir");
  std::vector<std::string> args = small;
  args.insert(args.end(), {"--out-json", (work_ / "dir").string()});
  CliResult r = run(args);
  EXPECT_EQ(r.exit_code, 2) << describe(r);
  EXPECT_NE(r.err.find("is a directory"), std::string::npos) << r.err;
  EXPECT_EQ(names_in(work_), std::set<std::string>{"dir"});
  // The second file's rename fails: the first, already renamed, gets its old content back.
  std::ofstream(work_ / "a.json") << "old json";
  args = small;
  args.insert(args.end(),
              {"--out-json", (work_ / "a.json").string(), "--out-csv", (work_ / "a.csv").string()});
  r = run(args, {{"REFRACT_FAULT_INJECT", "fail-rename:2"}});
  EXPECT_EQ(r.exit_code, 1) << describe(r);
  EXPECT_EQ(slurp(work_ / "a.json"), "old json");
  EXPECT_FALSE(fs::exists(work_ / "a.csv"));
  EXPECT_TRUE(temporaries_in(work_).empty());
  r = run(args);
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  EXPECT_EQ(nlohmann::json::parse(slurp(work_ / "a.json")).at("rays_per_batch"), 8);
  EXPECT_NE(slurp(work_ / "a.csv").find("heckbert,stable,float"), std::string::npos);
}

TEST_F(CliTransaction, EscapeBytesOfADtypeAreNotEchoed) {
  // A .npy header whose descr holds ESC [ 2 J (clear the screen).
  std::string header = "{'descr': '<\x1b[2J', 'fortran_order': False, 'shape': (1, 3), }";
  // Padded so that the 10-byte preamble, the header and its newline end on a 64-byte boundary.
  const std::size_t total = (10 + header.size() + 1 + 63) / 64 * 64;
  header.append(total - 10 - header.size() - 1, ' ');
  header += '\n';
  std::string file = "\x93NUMPY\x01";
  file += '\0';
  file += static_cast<char>(header.size());
  file += '\0';
  file += header;
  file.append(12, '\0');
  std::ofstream(work_ / "I.npy", std::ios::binary) << file;
  const CliResult r = run({"trace", "--incident", (work_ / "I.npy").string(), "--normal",
                           (work_ / "I.npy").string(), "--eta1", "1", "--eta2", "1.5", "--out",
                           (work_ / "out").string()});
  EXPECT_EQ(r.exit_code, 2) << describe(r);
  EXPECT_EQ(r.err.find('\x1b'), std::string::npos) << "the escape byte reached the terminal";
  EXPECT_NE(r.err.find("\\x1b[2J"), std::string::npos) << r.err;
}

TEST_F(CliTransaction, SceneNamesAndPathsAreEscapedInErrors) {
  // A scene's names are JSON strings: "\u001b" is a valid one, and reached the terminal raw.
  const fs::path scene = work_ / "esc.json";
  std::ofstream(scene) << R"({"interfaces": [{"name": "w", "outside": "vacuum",
                                              "inside": "g\u001b[31m\u009b2J"}],
                              "materials": {"g": 1.5}, "outputs": ["transmitted"]})";
  CliResult r = run({"trace", "--generate", "4", "--scene", scene.string()});
  EXPECT_EQ(r.exit_code, 2) << describe(r);
  EXPECT_EQ(r.err.find('\x1b'), std::string::npos) << "the escape byte reached the terminal";
  EXPECT_EQ(r.err.find("\xc2\x9b"), std::string::npos) << "a C1 CSI reached the terminal";
  EXPECT_NE(r.err.find("/interfaces/0/inside: unknown material 'g\\x1b[31m\\xc2\\x9b2J'"),
            std::string::npos)
      << r.err;
  // The file's own name: not UTF-8, with an escape sequence, in a file that does not parse.
  const fs::path bad = work_ / "s\x1b[2J\xff.json";
  std::ofstream(bad) << "{";
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"trace", "--generate", "4", "--scene", bad.string()},
        std::vector<std::string>{"scene", "explain", bad.string()}}) {
    r = run(args);
    EXPECT_EQ(r.exit_code, 2) << describe(r);
    EXPECT_EQ(r.err.find('\x1b'), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find('\xff'), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("s\\x1b[2J\\xff.json"), std::string::npos) << r.err;
  }
}

TEST_F(CliTransaction, SceneIndexOutsideFloatNamesTheFileAndKey) {
  const fs::path scene = work_ / "tiny.json";
  std::ofstream(scene) << R"({"interfaces": [{"name": "w", "outside": "vacuum", "inside": "g"}],
                              "materials": {"g": 1e-320}, "outputs": ["transmitted"]})";
  const CliResult r = run({"trace", "--generate", "4", "--scene", scene.string()});
  EXPECT_EQ(r.exit_code, 2) << describe(r);
  EXPECT_NE(r.err.find("--scene " + scene.string() +
                       ": /materials/g: index 1e-320 is outside float's range"),
            std::string::npos)
      << r.err;
}

TEST_F(CliTransaction, FlagIndexOutsideTheTierNamesTheFlagBeforeTheDevice) {
  // Before: "eta1 = 9.99989e-321 is outside float's range", after the device line, and no name
  // a user typed.
  const fs::path out = work_ / "out";
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"--eta1", "1e-320", "--eta2", "1.5"},
       "refract: error: --eta1 = 9.99989e-321 is outside float's range"},
      {{"--eta1", "1", "--material2", "1e39"},
       "refract: error: --material2 = 1e+39 is outside float's range"},
      {{"--material1", "N-BK7", "--eta2", "1e-40", "--precision", "float-fast"},
       "refract: error: --eta2 = 1e-40 is subnormal in float, which precision 'float-fast' may "
       "flush to zero"},
      {{"--eta1", "1e30", "--eta2", "1", "--precision", "float-fast"},
       "ratios --eta1/--eta2 in [2^-20, 2^20] only"},
  };
  for (const auto& [flags, message] : cases) {
    std::vector<std::string> args = {"trace", "--generate", "10", "--out", out.string()};
    args.insert(args.end(), flags.begin(), flags.end());
    const CliResult r = run(args);
    EXPECT_EQ(r.exit_code, 2) << describe(r);
    EXPECT_NE(r.err.find(message), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("refract: device"), std::string::npos) << "after the device: " << r.err;
    EXPECT_FALSE(fs::exists(out));
  }
  // The same indices in double are traced.
  EXPECT_EQ(run({"trace", "--generate", "10", "--eta1", "1e-320", "--eta2", "1.5", "--precision",
                 "double", "--quiet", "--out", out.string()})
                .exit_code,
            0);
}

TEST_F(CliTransaction, FullDiskNamesOutAndTheFileNotTheTemporary) {
  // A 2 MiB tmpfs holds a 10-ray set but not a 100000-ray one (1.2 MB per input array). Before:
  // "/x/.D.refract-new-12282-804282-0/normal.npy: cannot write temporary file '/x/.D.refract-
  // new-.../.normal.npy.tmp-...': No space left on device", a path the user never gave.
  const fs::path small = work_ / "small";
  fs::create_directories(small);
  if (::mount("tmpfs", small.c_str(), "tmpfs", 0, "size=2m") != 0)
    GTEST_SKIP() << "cannot mount a tmpfs here (" << std::strerror(errno) << ")";
  struct Unmount {
    fs::path at;
    ~Unmount() { ::umount2(at.c_str(), MNT_DETACH); }
  } unmount{small};
  const fs::path out = small / "D";
  ASSERT_EQ(trace(10, out).exit_code, 0);
  const CliResult r = trace(100000, out);
  EXPECT_EQ(r.exit_code, 1) << describe(r);
  EXPECT_NE(r.err.find("refract: error: --out " + out.string() + ": cannot write "),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find(".npy: No space left on device; nothing was written (" + out.string() +
                       " is as it was)"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(r.err.find(".refract-new-"), std::string::npos) << r.err;
  EXPECT_EQ(complete_set(out), 10u);
  EXPECT_EQ(names_in(small), (std::set<std::string>{"D"}));
}

// ---- Memory and compiler failures: exit 1 with the truth ----

TEST_F(CliTransaction, AllocationFailureInTheCompilerIsExit1AndNoHang) {
  const fs::path out = work_ / "out";
  const CliResult r = trace(10, out, {{"REFRACT_FAULT_INJECT", "build-bad-alloc"}});
  EXPECT_EQ(r.exit_code, 1) << describe(r);
  EXPECT_NE(r.err.find("out of host memory while the OpenCL compiler built the kernel"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_TRUE(temporaries_in(work_).empty());
}

TEST_F(CliTransaction, MemoryLimitRefusesGeneratedRaysBeforeDrawingThem) {
  REFRACT_SKIP_UNDER_SANITIZER_SHADOW();
  // 2^24 rays under ulimit -v are refused before they are drawn: not "out of host memory (the
  // batch is too large for this machine)" after the allocation fails, nor an abort inside LLVM.
  const fs::path out = work_ / "out";
  const CliResult r = run_limited(600000, {"trace", "--generate", std::to_string(1 << 24), "--eta1",
                                           "1", "--eta2", "1.5", "--out", out.string()});
  EXPECT_EQ(r.exit_code, 1) << describe(r);
  EXPECT_NE(r.err.find("refract: error: --generate 16777216: the rays (drawn in double, then "
                       "rounded) need 1152 MiB (72 bytes per ray) but ulimit -v (RLIMIT_AS) "
                       "allows 586 MiB, "),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find(": raise the limit or trace at most about "), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("refract: device:"), std::string::npos) << "the device was opened";
  EXPECT_FALSE(fs::exists(out));
  EXPECT_TRUE(temporaries_in(work_).empty());
}

/// A child memory cgroup of this process's own (v1 memory controller or v2 with memory
/// enabled) limited to `bytes`, removed when it goes; empty `dir` where none can be made here
/// (`why` says why).
struct MemoryCgroup {
  fs::path dir;
  std::string why, limit_file;
  explicit MemoryCgroup(std::uint64_t bytes) {
    std::ifstream in("/proc/self/cgroup");
    std::string v1_path, v2_path;
    for (std::string line; std::getline(in, line);) {
      const std::size_t a = line.find(':'), b = line.find(':', a + 1);
      const std::string controllers = line.substr(a + 1, b - a - 1);
      if (("," + controllers + ",").find(",memory,") != std::string::npos)
        v1_path = line.substr(b + 1);
      if (line.starts_with("0::")) v2_path = line.substr(3);
    }
    std::vector<std::pair<fs::path, std::string>> candidates;
    if (!v1_path.empty())
      candidates.emplace_back(fs::path("/sys/fs/cgroup/memory") / fs::path(v1_path).relative_path(),
                              "memory.limit_in_bytes");
    if (!v2_path.empty())
      candidates.emplace_back(fs::path("/sys/fs/cgroup") / fs::path(v2_path).relative_path(),
                              "memory.max");
    for (const auto& [parent, file] : candidates) {
      const fs::path child =
          parent / ("refract-test-" + std::to_string(::getpid()) + "-" + std::to_string(bytes));
      if (::mkdir(child.c_str(), 0755) != 0) {
        why += parent.string() + ": " + std::strerror(errno) + "; ";
        continue;
      }
      std::ofstream(child / file) << bytes;
      std::ifstream check(child / file);
      std::uint64_t got = 0;
      if (!(check >> got) || got != bytes) {
        why += (child / file).string() + " did not take the limit; ";
        ::rmdir(child.c_str());
        continue;
      }
      dir = child;
      limit_file = file;
      return;
    }
    if (candidates.empty()) why = "no memory cgroup in /proc/self/cgroup";
  }
  ~MemoryCgroup() {
    if (dir.empty()) return;
    for (int k = 0; k < 50 && ::rmdir(dir.c_str()) != 0; ++k)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));  // its process is reaped
  }
};

TEST_F(CliTransaction, CgroupMemoryLimitIsNamedBeforeAllocating) {
  REFRACT_SKIP_UNDER_SANITIZER_SHADOW();
  // Under a 200 MiB cgroup limit (a container's), 4000000 generated rays need 275 MiB. Before:
  // the kernel's OOM killer, exit 137 and no message; only ulimit -v and -d were checked.
  MemoryCgroup group(200u << 20);
  if (group.dir.empty()) GTEST_SKIP() << "cannot make a memory cgroup here: " << group.why;
  const fs::path out = work_ / "out";
  const std::string command = "echo $$ > " + (group.dir / "cgroup.procs").string() + " && exec " +
                              cli_ + " trace --generate 4000000 --eta1 1 --eta2 1.5 --out " +
                              out.string();
  const std::string err = (root_ / "io" / "err").string();
  const pid_t pid = spawn({"/bin/sh", "-c", command}, -1, err);
  ASSERT_GT(pid, 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  const std::string text = slurp(err);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status) << ": " << text;
  EXPECT_EQ(WEXITSTATUS(status), 1) << text;
  EXPECT_NE(text.find("refract: error: --generate 4000000: the rays (drawn in double, then "
                      "rounded) need 275 MiB (72 bytes per ray) but the cgroup memory limit (" +
                      (group.dir / group.limit_file).string() + ") allows 200 MiB, "),
            std::string::npos)
      << text;
  EXPECT_NE(text.find(": raise the limit or trace at most about "), std::string::npos) << text;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_TRUE(temporaries_in(work_).empty());
}

TEST_F(CliTransaction, MemoryLimitRefusesTheOutputsBeforeAllocatingThem) {
  REFRACT_SKIP_UNDER_SANITIZER_SHADOW();
  // Double xyzw: 96 bytes per ray while drawing; then the outputs and the layout's copies,
  // 177 bytes per ray (I, N, T, R as xyzw doubles, T, R packed, status), beside PoCL.
  const fs::path out = work_ / "out";
  const CliResult r = run_limited_on_pocl(
      900000, {"trace", "--generate", std::to_string(1 << 22), "--eta1", "1", "--eta2", "1.5",
               "--precision", "double", "--layout", "xyzw", "--out", out.string()});
  EXPECT_EQ(r.exit_code, 1) << describe(r);
  EXPECT_NE(r.err.find("refract: error: the outputs of 4194304 rays need 708 MiB (177 bytes per "
                       "ray) but ulimit -v (RLIMIT_AS) allows 879 MiB, "),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_TRUE(temporaries_in(work_).empty());
}

TEST_F(CliTransaction, MemoryLimitThatStopsTheDriverIsNamed) {
  REFRACT_SKIP_UNDER_SANITIZER_SHADOW();
  // 150 MB: PoCL cannot map LLVM and the loader drops it ("none started"). Before: "no OpenCL
  // platform ... apt-get install".
  CliResult r = run_limited_on_pocl(150000, {"devices"});
  EXPECT_EQ(r.exit_code, 1) << describe(r);
  EXPECT_NE(r.err.find("no OpenCL platform initialised"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("A memory limit stops a driver from starting too: ulimit -v (RLIMIT_AS) "
                       "allows 147 MiB, "),
            std::string::npos)
      << r.err;
  EXPECT_EQ(r.err.find("apt-get install"), std::string::npos) << "wrong advice: " << r.err;
  // 280 MB: PoCL starts far enough to fail clGetDeviceIDs with CL_OUT_OF_HOST_MEMORY. Before:
  // that line alone, the limit unnamed.
  r = run_limited_on_pocl(280000, {"trace", "--generate", "10", "--eta1", "1", "--eta2", "1.5",
                                   "--out", (work_ / "out").string()});
  EXPECT_EQ(r.exit_code, 1) << describe(r);
  if (r.err.find("CL_OUT_OF_HOST_MEMORY") != std::string::npos) {
    EXPECT_NE(r.err.find("CL_OUT_OF_HOST_MEMORY (platform 0); ulimit -v (RLIMIT_AS) allows 274 "
                         "MiB, "),
              std::string::npos)
        << r.err;
  }
  EXPECT_NE(r.err.find("ulimit -v (RLIMIT_AS) allows 274 MiB"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(work_ / "out"));
  // 250 MB: PoCL starts, cannot create its worker threads and aborts from inside its start,
  // under LLVM's signal handler ("PTHREAD ERROR"; before: exit 134). The start is tried first in
  // a child process where the limit is this tight, and its death is exit 1 with the reason.
  for (const char* command : {"devices", "trace"}) {
    std::vector<std::string> args = {command};
    if (std::string(command) == "trace")
      args.insert(args.end(), {"--generate", "10", "--eta1", "1", "--eta2", "1.5", "--out",
                               (work_ / "out").string()});
    r = run_limited_on_pocl(250000, args);
    EXPECT_EQ(r.exit_code, 1) << describe(r);
    EXPECT_NE(r.err.find("the OpenCL driver was killed by SIG"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("while it started (tried first in a child process; its own message is "
                         "above): ulimit -v (RLIMIT_AS) allows 245 MiB, "),
              std::string::npos)
        << r.err;
    EXPECT_NE(r.err.find("PoCL takes about 300 MiB of address space to start"), std::string::npos)
        << r.err;
    EXPECT_FALSE(fs::exists(work_ / "out"));
  }
}

TEST_F(CliTransaction, RealAllocationFailureInTheCompilerIsExit1) {
  REFRACT_SKIP_UNDER_SANITIZER_SHADOW();
  // Not injected: a fresh PoCL cache, so the compiler runs, under limits that let PoCL start
  // (about 340-390 MB in use by then here, depending on the run) but not build (about 220 MB
  // more). Where the compiler stops depends on the limit: std::bad_alloc thrown through PoCL
  // (caught: the program is leaked, not released, so nothing deadlocks; the message is made
  // before the build, since LLVM keeps what it took), LLVM or PoCL aborting (explained), or
  // clBuildProgram failing with no reason in its log (the limit named beside it). Before: at
  // 411 MiB composing the message threw again and the compiler went unnamed.
  const fs::path out = work_ / "out";
  for (const std::size_t kb : {400000, 420000, 440000, 460000, 480000}) {
    SCOPED_TRACE("ulimit -v " + std::to_string(kb));
    const fs::path cache = work_ / ("fresh-cache-" + std::to_string(kb));
    fs::create_directories(cache);
    const CliResult r = run_limited_on_pocl(
        kb, {"trace", "--generate", "1000", "--eta1", "1", "--eta2", "1.5", "--out", out.string()},
        {{"POCL_CACHE_DIR", cache.string()}});
    EXPECT_EQ(r.exit_code, 1) << describe(r);
    EXPECT_TRUE(
        r.err.find("refract: error: out of host memory while the OpenCL compiler built the "
                   "kernel for ") != std::string::npos ||
        r.err.find("refract: error: aborted (SIGABRT) inside a library") != std::string::npos ||
        r.err.find("the compiler probably ran out of memory: ulimit -v (RLIMIT_AS) allows ") !=
            std::string::npos)
        << r.err;
    EXPECT_FALSE(fs::exists(out));
    EXPECT_TRUE(temporaries_in(work_).empty());
  }
}

TEST_F(CliTransaction, CorruptedPoclCacheIsExit1NamingTheCacheToRemove) {
  // A cached kernel that is no longer an ELF file: PoCL's dlopen fails and it aborts, every run.
  // Before: exit 134 with PoCL's line only.
  const fs::path cache = work_ / "pocl-cache";
  fs::create_directories(cache);
  ASSERT_EQ(trace(10, work_ / "first", {{"POCL_CACHE_DIR", cache.string()}}).exit_code, 0);
  int corrupted = 0;
  for (const auto& e : fs::recursive_directory_iterator(cache))
    if (e.path().extension() == ".so") {
      std::ofstream(e.path(), std::ios::binary | std::ios::trunc) << "not an ELF file";
      ++corrupted;
    }
  ASSERT_GT(corrupted, 0) << "no cached kernel in " << cache;
  const CliResult r = trace(10, work_ / "second", {{"POCL_CACHE_DIR", cache.string()}});
  EXPECT_EQ(r.exit_code, 1) << describe(r);
  EXPECT_NE(r.err.find("a corrupted kernel cache"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("remove " + cache.string() + " (PoCL rebuilds it) and run again"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(work_ / "second"));
}

TEST_F(CliTransaction, PlatformThatFailedToStartIsNotCalledUninstalled) {
  // PoCL alone is registered (CI's vendor folder also holds Intel's runtime), but it cannot
  // create its kernel cache: it does not start.
  const fs::path vendors = pocl_only_vendors();
  if (vendors.empty()) GTEST_SKIP() << "PoCL's pocl.icd is missing";
  const CliResult r = run({"devices"}, {{"POCL_CACHE_DIR", "/proc/refract-no-such-dir"},
                                        {"OCL_ICD_VENDORS", vendors.string()}});
  EXPECT_EQ(r.exit_code, 1) << describe(r);
  EXPECT_NE(r.err.find("no OpenCL platform initialised: 1 driver(s) are registered"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("POCL_CACHE_DIR=/proc/refract-no-such-dir"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("apt-get install"), std::string::npos) << "wrong advice: " << r.err;
  // With no driver registered at all the advice is to install one.
  fs::create_directories(work_ / "no-vendors");
  const CliResult none = run({"devices"}, {{"OCL_ICD_VENDORS", (work_ / "no-vendors").string()}});
  EXPECT_EQ(none.exit_code, 1) << describe(none);
  EXPECT_NE(none.err.find("no OpenCL platform is installed"), std::string::npos) << none.err;
}

}  // namespace
}  // namespace refract_cli_test
