#include "refract/host_memory.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <cstdio>

namespace refract {

namespace {

/// Pages of /proc/self/statm: field 0 the whole address space (VmSize), field 5 data + stack
/// (what RLIMIT_DATA counts).
bool statm(std::uint64_t& size, std::uint64_t& data) {
  std::FILE* f = std::fopen("/proc/self/statm", "r");
  if (f == nullptr) return false;
  unsigned long long v[7] = {};
  const int got = std::fscanf(f, "%llu %llu %llu %llu %llu %llu %llu", &v[0], &v[1], &v[2], &v[3],
                              &v[4], &v[5], &v[6]);
  std::fclose(f);
  if (got < 6) return false;
  const auto page = static_cast<std::uint64_t>(::sysconf(_SC_PAGESIZE));
  size = v[0] * page;
  data = v[5] * page;
  return true;
}

std::optional<std::uint64_t> soft_limit(int resource) {
  struct rlimit r {};
  if (::getrlimit(resource, &r) != 0 || r.rlim_cur == RLIM_INFINITY) return std::nullopt;
  return static_cast<std::uint64_t>(r.rlim_cur);
}

}  // namespace

std::string mebibytes(std::uint64_t bytes) {
  return std::to_string((bytes + (std::uint64_t(1) << 20) - 1) >> 20) + " MiB";
}

std::string AddressSpace::describe() const {
  if (!limit) return "no address-space or data limit is set";
  return limit_name + " allows " + mebibytes(*limit) + ", " + mebibytes(used) + " of it in use";
}

AddressSpace address_space() {
  AddressSpace a;
  std::uint64_t size = 0, data = 0;
  if (!statm(size, data)) return a;  // no /proc: nothing known, nothing refused
  const std::optional<std::uint64_t> as = soft_limit(RLIMIT_AS), ds = soft_limit(RLIMIT_DATA);
  const auto left = [](std::uint64_t limit, std::uint64_t used) {
    return limit > used ? limit - used : 0;
  };
  if (as) {
    a.limit = as;
    a.used = size;
    a.limit_name = "ulimit -v (RLIMIT_AS)";
  }
  if (ds && (!as || left(*ds, data) < left(*as, size))) {
    a.limit = ds;
    a.used = data;
    a.limit_name = "ulimit -d (RLIMIT_DATA)";
  }
  return a;
}

}  // namespace refract
