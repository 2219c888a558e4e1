// refract: OpenCL platforms and devices, and how the library chooses one.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace refract {

/// What the library needs to know about one OpenCL device.
struct DeviceInfo {
  std::size_t platform_index = 0;  ///< Position in clGetPlatformIDs' list.
  std::size_t device_index = 0;    ///< Position in the platform's clGetDeviceIDs(ALL) list.
  std::string platform_name, platform_version, device_name, device_version, driver_version;
  bool is_cpu = false, is_gpu = false;
  bool fp64 = false;                    ///< cl_khr_fp64 (needed by the mixed and double tiers).
  bool correctly_rounded_sqrt = false;  ///< CL_FP_CORRECTLY_ROUNDED_DIVIDE_SQRT (float-correct).
  bool host_unified_memory = false;     ///< Host and device share memory: zero-copy buffers.
  std::uint64_t max_alloc_bytes = 0, global_memory_bytes = 0;
  std::uint64_t global_cache_bytes = 0;  ///< CL_DEVICE_GLOBAL_MEM_CACHE_SIZE (0: none reported).
  unsigned compute_units = 0;

  /// "platform 0 device 0: <device> (<platform>, <version>)", for people reading output.
  std::string describe() const;
};

/// Which device to use. Each field is either a decimal index or a case-insensitive substring of
/// the name; unset fields mean "the default": the first CPU device of the first platform that has
/// one (PoCL), or else the first device.
struct DeviceSelector {
  std::optional<std::string> platform;
  std::optional<std::string> device;

  /// REFRACT_PLATFORM and REFRACT_DEVICE from the environment (unset or empty: default).
  static DeviceSelector from_environment();
};

/// Every device of every platform. Throws UnsupportedError with installation advice when no OpenCL
/// platform is installed.
std::vector<DeviceInfo> list_devices();

/// The device a selector names among `devices` (throws ArgumentError naming the selector and the
/// devices there are when nothing matches).
const DeviceInfo& select_device(const std::vector<DeviceInfo>& devices,
                                const DeviceSelector& selector);

/// Index of the default device in list_devices()'s order.
std::size_t default_device_index(const std::vector<DeviceInfo>& devices);

}  // namespace refract
