// refract: the host memory this process may still use, for checks made before a large
// allocation or an OpenCL start or build (docs/robustness.md, "Memory limits").
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "refract/export.hpp"

namespace refract {

/// The tighter of the process's address-space limit (RLIMIT_AS, `ulimit -v`) and data limit
/// (RLIMIT_DATA, `ulimit -d`), with what is in use against it now. Without either limit,
/// `limit` is empty and nothing can be said in advance (physical memory is overcommitted).
struct REFRACT_ENGINE_API AddressSpace {
  std::optional<std::uint64_t> limit;  ///< Bytes (the soft limit).
  std::uint64_t used = 0;              ///< Bytes counted against that limit now.
  std::string limit_name;              ///< "ulimit -v (RLIMIT_AS)" or "ulimit -d (RLIMIT_DATA)".

  /// What may still be mapped; empty where no limit is set.
  std::optional<std::uint64_t> left() const {
    if (!limit) return std::nullopt;
    return *limit > used ? *limit - used : 0;
  }
  /// "ulimit -v (RLIMIT_AS) allows 1172 MiB, 305 MiB of it in use", for messages.
  std::string describe() const;
};

REFRACT_ENGINE_API AddressSpace address_space();

/// What PoCL 3.1 (LLVM 15) took on the development machine (docs/robustness.md, "Memory
/// limits", measured by bisecting `ulimit -v`): about 300 MiB of address space to start
/// (LLVM's libraries and one worker thread's stack per core) and about 220 MiB more for the
/// compiler while it builds a kernel its cache lacks. Estimates for advice, never refusals: other
/// drivers, versions and core counts differ.
inline constexpr std::uint64_t kPoclStartBytes = std::uint64_t(300) << 20;
inline constexpr std::uint64_t kPoclBuildBytes = std::uint64_t(220) << 20;

/// Whole MiB, rounded up: "1172 MiB".
REFRACT_ENGINE_API std::string mebibytes(std::uint64_t bytes);

}  // namespace refract
