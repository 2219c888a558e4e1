#include "drjit_peer.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <vector>

#include "stats.hpp"

extern char** environ;

namespace refract_bench {

namespace {

std::string errno_text() {
  return std::strerror(errno);
}

/// Writes all of `text` (a pipe may take it in parts).
void write_all(int fd, const std::string& text) {
  std::size_t done = 0;
  while (done < text.size()) {
    ssize_t w = ::write(fd, text.data() + done, text.size() - done);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0)
      throw std::runtime_error("Dr.Jit peer: writing to the driver failed: " + errno_text());
    done += static_cast<std::size_t>(w);
  }
}

}  // namespace

std::string DrJitPeer::default_python() {
  return REFRACT_BENCH_DRJIT_PYTHON;
}
std::string DrJitPeer::driver_path() {
  return REFRACT_BENCH_DRJIT_DRIVER;
}

DrJitPeer::DrJitPeer(std::string python, const float* incident, const float* normal, std::size_t n,
                     float eta)
    : n_(n) {
  // A driver that dies must not kill the bench on the next write to its pipe: EPIPE instead of
  // SIGPIPE (the bench writes to no other pipe).
  ::signal(SIGPIPE, SIG_IGN);
  if (python.empty()) python = default_python();
  const std::string driver = driver_path();
  if (::access(python.c_str(), X_OK) != 0)
    throw DrJitUnavailable("no python at " + python + " (" + errno_text() +
                           "); scripts/setup.sh makes build/venv with drjit, or pass "
                           "--drjit-python PATH");
  if (::access(driver.c_str(), R_OK) != 0)
    throw DrJitUnavailable("driver " + driver + " not readable (" + errno_text() + ")");

  // Shared memory: I | N | T | R (3 planes of n floats each) | status (n bytes). A memfd has no
  // name to leak in /dev/shm if the bench dies; the child opens it as /proc/<pid>/fd/<fd>.
  const std::size_t bytes = 49 * n;
  memfd_ = ::memfd_create("refract-bench-drjit", MFD_CLOEXEC);
  if (memfd_ < 0 || ::ftruncate(memfd_, static_cast<off_t>(bytes)) != 0)
    throw std::runtime_error("Dr.Jit peer: shared memory of " + std::to_string(bytes) +
                             " bytes: " + errno_text());
  void* p = ::mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_SHARED, memfd_, 0);
  if (p == MAP_FAILED) {
    ::close(memfd_);
    throw std::runtime_error("Dr.Jit peer: mmap of the shared memory: " + errno_text());
  }
  base_ = static_cast<std::byte*>(p);
  std::memcpy(base_, incident, 12 * n);
  std::memcpy(base_ + 12 * n, normal, 12 * n);

  int in[2], out[2];
  if (::pipe2(in, O_CLOEXEC) != 0 || ::pipe2(out, O_CLOEXEC) != 0) {
    stop();
    throw std::runtime_error("Dr.Jit peer: pipe: " + errno_text());
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, in[0], 0);
  posix_spawn_file_actions_adddup2(&actions, out[1], 1);
  char eta_text[32];
  std::snprintf(eta_text, sizeof eta_text, "%.9g", static_cast<double>(eta));
  std::vector<std::string> args = {
      python,  driver,
      "--shm", "/proc/" + std::to_string(::getpid()) + "/fd/" + std::to_string(memfd_),
      "--n",   std::to_string(n),
      "--eta", eta_text};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const int rc = ::posix_spawn(&pid_, python.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(in[0]);
  ::close(out[1]);
  to_child_ = in[1];
  from_child_ = out[0];
  if (rc != 0) {
    pid_ = -1;
    stop();
    throw DrJitUnavailable("cannot start " + python + ": " + std::strerror(rc));
  }
  // The first reply comes after the import, the copy of the rays into Dr.Jit arrays and the
  // warm-up calls (JIT compile): minutes at most, even at 2^26 rays on a loaded machine.
  std::string line;
  try {
    line = read_line(600);
  } catch (const std::exception& e) {
    stop();
    throw DrJitUnavailable(std::string("the driver did not start: ") + e.what());
  }
  if (line.rfind("ready ", 0) != 0) {
    stop();
    throw DrJitUnavailable(line.rfind("error ", 0) == 0 ? line.substr(6)
                                                        : "unexpected reply '" + line + "'");
  }
  info_ = Record::parse(line.substr(6));
}

DrJitPeer::~DrJitPeer() {
  stop();
}

void DrJitPeer::stop() noexcept {
  if (to_child_ >= 0) {
    if (pid_ > 0) {
      const char quit[] = "quit\n";
      [[maybe_unused]] ssize_t ignored = ::write(to_child_, quit, sizeof quit - 1);
    }
    ::close(to_child_);
    to_child_ = -1;
  }
  if (pid_ > 0) {
    // EOF or quit ends the driver; a hung one is killed after a grace period.
    int status = 0;
    for (int i = 0; i < 200 && ::waitpid(pid_, &status, WNOHANG) == 0; ++i) ::usleep(10000);
    if (::waitpid(pid_, &status, WNOHANG) == 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, &status, 0);
    }
    pid_ = -1;
  }
  if (from_child_ >= 0) ::close(from_child_), from_child_ = -1;
  if (base_ != nullptr) ::munmap(base_, 49 * n_), base_ = nullptr;
  if (memfd_ >= 0) ::close(memfd_), memfd_ = -1;
}

std::string DrJitPeer::read_line(double timeout_s) {
  const auto start = Clock::now();
  for (;;) {
    const std::size_t eol = buffered_.find('\n');
    if (eol != std::string::npos) {
      std::string line = buffered_.substr(0, eol);
      buffered_.erase(0, eol + 1);
      return line;
    }
    const double left = timeout_s - seconds_since(start);
    if (left <= 0)
      throw std::runtime_error("no reply from the Dr.Jit driver within " +
                               std::to_string(static_cast<int>(timeout_s)) + " s");
    pollfd pfd{from_child_, POLLIN, 0};
    const int ready = ::poll(&pfd, 1, static_cast<int>(left * 1000) + 1);
    if (ready < 0 && errno == EINTR) continue;
    if (ready < 0) throw std::runtime_error("Dr.Jit peer: poll: " + errno_text());
    if (ready == 0) continue;
    char chunk[4096];
    const ssize_t got = ::read(from_child_, chunk, sizeof chunk);
    if (got < 0 && errno == EINTR) continue;
    if (got <= 0)
      throw std::runtime_error("the Dr.Jit driver exited (see its messages on stderr above)");
    buffered_.append(chunk, static_cast<std::size_t>(got));
  }
}

std::string DrJitPeer::request(const std::string& line) {
  if (pid_ <= 0) throw std::runtime_error("the Dr.Jit driver is not running");
  write_all(to_child_, line + "\n");
  std::string reply = read_line(600);
  if (reply.rfind("error ", 0) == 0) throw std::runtime_error("Dr.Jit driver: " + reply.substr(6));
  return reply;
}

double DrJitPeer::run(int calls) {
  const std::string reply = request("run " + std::to_string(calls));
  if (reply.rfind("time ", 0) != 0)
    throw std::runtime_error("Dr.Jit driver: unexpected reply '" + reply + "'");
  return std::stod(reply.substr(5));
}

void DrJitPeer::store() {
  const std::string reply = request("store");
  if (reply != "ok") throw std::runtime_error("Dr.Jit driver: unexpected reply '" + reply + "'");
}

}  // namespace refract_bench
