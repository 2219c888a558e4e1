// Device choice: DeviceSelector's fields (type, platform with its vendor aliases, device) and
// REFRACT_DEVICE_TYPE / REFRACT_PLATFORM / REFRACT_DEVICE, on synthetic device lists (any mix of
// vendors and types) and once on the machine's own devices.
#include "refract/device.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <optional>
#include <string>
#include <vector>

#include "refract/engine.hpp"
#include "refract/error.hpp"
#include "support.hpp"

namespace refract::test {
namespace {

DeviceInfo fake(std::size_t platform, std::size_t device, const std::string& platform_name,
                const std::string& device_name, DeviceType type, bool platform_default) {
  DeviceInfo d;
  d.platform_index = platform;
  d.device_index = device;
  d.platform_name = platform_name;
  d.device_name = device_name;
  d.device_version = "OpenCL 3.0";
  d.is_cpu = type == DeviceType::cpu;
  d.is_gpu = type == DeviceType::gpu;
  d.is_accelerator = type == DeviceType::accelerator;
  d.is_platform_default = platform_default;
  return d;
}

// A machine with most of what there is: GPUs first, CPUs later, one accelerator.
const std::vector<DeviceInfo>& machine() {
  static const std::vector<DeviceInfo> devices = {
      fake(0, 0, "NVIDIA CUDA", "NVIDIA H100 80GB HBM3", DeviceType::gpu, true),   // 0
      fake(0, 1, "NVIDIA CUDA", "NVIDIA A100-SXM4-40GB", DeviceType::gpu, false),  // 1
      fake(1, 0, "Intel(R) OpenCL HD Graphics", "Intel(R) UHD Graphics 770",       // 2
           DeviceType::gpu, true),
      fake(2, 0, "Intel(R) OpenCL", "13th Gen Intel(R) Core(TM) i9-13900K", DeviceType::cpu,
           true),                                                             // 3
      fake(3, 0, "Portable Computing Language", "cpu-haswell-AMD EPYC 7763",  // 4
           DeviceType::cpu, true),
      fake(3, 1, "Portable Computing Language", "NVIDIA H100 80GB HBM3", DeviceType::gpu,  // 5
           false),
      fake(4, 0, "Intel(R) FPGA Emulation Platform for OpenCL(TM)",  // 6
           "Intel(R) FPGA Emulation Device", DeviceType::accelerator, true),
      fake(5, 0, "AMD Accelerated Parallel Processing", "gfx90a:sramecc+:xnack-",  // 7
           DeviceType::gpu, true),
      fake(6, 0, "rusticl", "llvmpipe (LLVM 15.0.7, 256 bits)", DeviceType::cpu, true),  // 8
  };
  return devices;
}

std::size_t chosen(const std::vector<DeviceInfo>& devices, const DeviceSelector& selector) {
  return static_cast<std::size_t>(&select_device(devices, selector) - devices.data());
}

DeviceSelector selector(std::optional<DeviceType> type, std::optional<std::string> platform = {},
                        std::optional<std::string> device = {}) {
  DeviceSelector s;
  s.type = type;
  s.platform = std::move(platform);
  s.device = std::move(device);
  return s;
}

// The ArgumentError select_device throws (empty when it throws none).
std::string selection_error(const std::vector<DeviceInfo>& devices, const DeviceSelector& s) {
  try {
    select_device(devices, s);
  } catch (const ArgumentError& e) {
    return e.what();
  }
  return {};
}

void expect_lists_every_device(const std::string& what, const std::vector<DeviceInfo>& devices) {
  EXPECT_NE(what.find("the devices are:"), std::string::npos) << what;
  for (const DeviceInfo& d : devices)
    EXPECT_NE(what.find(d.describe()), std::string::npos) << d.describe() << "\n" << what;
}

#define EXPECT_HAS(haystack, needle) \
  EXPECT_NE(std::string(haystack).find(needle), std::string::npos) << (haystack)

// ---- The type names ----

TEST(DeviceType, ParsesEveryNameCaseInsensitively) {
  EXPECT_EQ(parse_device_type("cpu"), DeviceType::cpu);
  EXPECT_EQ(parse_device_type("GPU"), DeviceType::gpu);
  EXPECT_EQ(parse_device_type("Accelerator"), DeviceType::accelerator);
  EXPECT_EQ(parse_device_type("default"), DeviceType::platform_default);
  EXPECT_EQ(parse_device_type("ALL"), DeviceType::all);
  for (DeviceType t : {DeviceType::cpu, DeviceType::gpu, DeviceType::accelerator,
                       DeviceType::platform_default, DeviceType::all}) {
    EXPECT_EQ(parse_device_type(to_string(t)), t);
    EXPECT_HAS(std::string(device_type_names()), std::string(to_string(t)));
  }
  EXPECT_EQ(device_type_names(), "cpu, gpu, accelerator, default, all");
}

TEST(DeviceType, UnknownNameIsAnArgumentErrorListingTheValidOnes) {
  for (const char* bad : {"xpu", "", "cpus", " cpu", "custom", "0"}) {
    try {
      parse_device_type(bad);
      ADD_FAILURE() << "'" << bad << "' parsed";
    } catch (const ArgumentError& e) {
      EXPECT_HAS(e.what(), "REFRACT_DEVICE_TYPE '" + std::string(bad) + "'");
      EXPECT_HAS(e.what(), "the valid ones are cpu, gpu, accelerator, default, all");
    }
  }
  try {
    parse_device_type("fpga", "--device-type");
    ADD_FAILURE() << "'fpga' parsed";
  } catch (const ArgumentError& e) {
    EXPECT_HAS(e.what(), "--device-type 'fpga'");
  }
}

TEST(DeviceType, HasTypeFollowsTheTypeBits) {
  const auto& m = machine();
  EXPECT_TRUE(m[3].has_type(DeviceType::cpu));
  EXPECT_FALSE(m[3].has_type(DeviceType::gpu));
  EXPECT_TRUE(m[0].has_type(DeviceType::gpu));
  EXPECT_TRUE(m[0].has_type(DeviceType::platform_default));
  EXPECT_FALSE(m[1].has_type(DeviceType::platform_default));
  EXPECT_TRUE(m[6].has_type(DeviceType::accelerator));
  for (const DeviceInfo& d : m) EXPECT_TRUE(d.has_type(DeviceType::all));
}

// ---- The environment ----

TEST(DeviceSelectorEnvironment, ReadsTheThreeVariables) {
  ScopedEnvironment p("REFRACT_PLATFORM", "pocl"), d("REFRACT_DEVICE", "1"),
      t("REFRACT_DEVICE_TYPE", "GPU");
  const DeviceSelector s = DeviceSelector::from_environment();
  EXPECT_EQ(s.platform, "pocl");
  EXPECT_EQ(s.device, "1");
  EXPECT_EQ(s.type, DeviceType::gpu);
  EXPECT_FALSE(s.empty());
}

TEST(DeviceSelectorEnvironment, UnsetOrEmptyMeansTheDefault) {
  ScopedEnvironment p("REFRACT_PLATFORM", std::nullopt), d("REFRACT_DEVICE", ""),
      t("REFRACT_DEVICE_TYPE", "");
  const DeviceSelector s = DeviceSelector::from_environment();
  EXPECT_FALSE(s.platform);
  EXPECT_FALSE(s.device);
  EXPECT_FALSE(s.type);
  EXPECT_TRUE(s.empty());
}

TEST(DeviceSelectorEnvironment, UnknownDeviceTypeIsAnArgumentError) {
  ScopedEnvironment t("REFRACT_DEVICE_TYPE", "tpu");
  try {
    DeviceSelector::from_environment();
    FAIL() << "expected ArgumentError";
  } catch (const ArgumentError& e) {
    EXPECT_HAS(e.what(), "REFRACT_DEVICE_TYPE 'tpu'");
    EXPECT_HAS(e.what(), "cpu, gpu, accelerator, default, all");
  }
}

// ---- Selection on a synthetic machine ----

TEST(DeviceSelect, EmptySelectorIsTheFirstCpuElseTheFirstDevice) {
  EXPECT_EQ(chosen(machine(), {}), 3u);
  EXPECT_EQ(default_device_index(machine()), 3u);
  const std::vector<DeviceInfo> gpus(machine().begin(), machine().begin() + 3);
  EXPECT_EQ(chosen(gpus, {}), 0u);
}

TEST(DeviceSelect, TypeAlonePicksTheFirstDeviceOfThatType) {
  EXPECT_EQ(chosen(machine(), selector(DeviceType::cpu)), 3u);
  EXPECT_EQ(chosen(machine(), selector(DeviceType::gpu)), 0u);
  EXPECT_EQ(chosen(machine(), selector(DeviceType::accelerator)), 6u);
  EXPECT_EQ(chosen(machine(), selector(DeviceType::platform_default)), 0u);
  // "all" is any device: the first one, not the library's default (the first CPU).
  EXPECT_EQ(chosen(machine(), selector(DeviceType::all)), 0u);
  // "default" is each platform's own default device.
  std::vector<DeviceInfo> m = machine();
  m[0].is_platform_default = false;
  EXPECT_EQ(chosen(m, selector(DeviceType::platform_default)), 2u);
}

TEST(DeviceSelect, PlatformAndDeviceNarrowWithinTheType) {
  EXPECT_EQ(chosen(machine(), selector(DeviceType::gpu, "intel")), 2u);
  EXPECT_EQ(chosen(machine(), selector(DeviceType::cpu, "intel")), 3u);
  EXPECT_EQ(chosen(machine(), selector(DeviceType::cpu, "pocl")), 4u);
  EXPECT_EQ(chosen(machine(), selector(DeviceType::gpu, "pocl")), 5u);
  EXPECT_EQ(chosen(machine(), selector(DeviceType::gpu, "amd")), 7u);
  EXPECT_EQ(chosen(machine(), selector(DeviceType::gpu, {}, "a100")), 1u);
  EXPECT_EQ(chosen(machine(), selector(DeviceType::gpu, "0", "1")), 1u);
  // The device index is the position among all of the platform's devices, whatever the type.
  EXPECT_EQ(chosen(machine(), selector(DeviceType::gpu, "3", "1")), 5u);
  EXPECT_EQ(chosen(machine(), selector(DeviceType::gpu, {}, "1")), 1u);
  // No CPU is any platform's device 1.
  EXPECT_HAS(selection_error(machine(), selector(DeviceType::cpu, {}, "1")),
             "no OpenCL device of type cpu (REFRACT_DEVICE_TYPE) matches device '1'");
}

TEST(DeviceSelect, TypeThatNarrowsToNothingNamesTypeAndSelectors) {
  std::string what = selection_error(machine(), selector(DeviceType::cpu, "nvidia"));
  EXPECT_HAS(what,
             "no OpenCL device of type cpu (REFRACT_DEVICE_TYPE) matches platform 'nvidia' "
             "(REFRACT_PLATFORM); the devices are:");
  expect_lists_every_device(what, machine());
  what = selection_error(machine(), selector(DeviceType::cpu, "pocl", "1"));
  EXPECT_HAS(what,
             "no OpenCL device of type cpu (REFRACT_DEVICE_TYPE) matches platform 'pocl' "
             "(REFRACT_PLATFORM) device '1' (REFRACT_DEVICE)");
}

TEST(DeviceSelect, MissingTypeSaysNoDeviceOfTypeAndListsTheDevicesWithTheirTypes) {
  const std::vector<DeviceInfo> cpus = {machine()[3], machine()[4]};
  const std::string what = selection_error(cpus, selector(DeviceType::gpu));
  EXPECT_HAS(what, "no OpenCL device of type gpu (REFRACT_DEVICE_TYPE); the devices are:");
  expect_lists_every_device(what, cpus);
  EXPECT_HAS(what, cpus[0].describe() + " [type: cpu, default]");
  const std::string none = selection_error({}, selector(DeviceType::cpu));
  EXPECT_HAS(none, "the devices are: (none)");
}

TEST(DeviceSelect, PlatformVendorAliases) {
  const struct {
    const char* selector;
    std::size_t index;
  } cases[] = {
      {"pocl", 4},  {"PoCL", 4},        {"Portable", 4}, {"portable computing language", 4},
      {"intel", 2}, {"INTEL", 2},       {"oneapi", 2},   {"nvidia", 0},
      {"cuda", 0},  {"NVIDIA CUDA", 0}, {"amd", 7},      {"rocm", 7},
      {"mesa", 8},  {"rusticl", 8},     {"fpga", 6},
  };
  for (const auto& c : cases)
    EXPECT_EQ(chosen(machine(), selector({}, c.selector)), c.index) << c.selector;
  // Aliases are whole names, and only for platforms.
  for (const char* bad : {"poc", "pocl2", "xpocl"})
    EXPECT_HAS(selection_error(machine(), selector({}, bad)),
               "platform '" + std::string(bad) + "' (REFRACT_PLATFORM)");
  EXPECT_HAS(selection_error(machine(), selector({}, {}, "pocl")),
             "no OpenCL device matches device 'pocl' (REFRACT_DEVICE)");
  // Other aliases for the platforms not on this machine.
  std::vector<DeviceInfo> more = {
      fake(0, 0, "Apple", "Apple M2 Max", DeviceType::gpu, true),
      fake(1, 0, "ARM Platform", "Mali-G710", DeviceType::gpu, true),
      fake(2, 0, "QUALCOMM Snapdragon(TM)", "QUALCOMM Adreno(TM) 740", DeviceType::gpu, true),
      fake(3, 0, "OpenCLOn12", "NVIDIA GeForce RTX 4090", DeviceType::gpu, true),
      fake(4, 0, "Clover", "AMD Radeon RX 6800 (navi21, LLVM 15.0.7, DRM 3.49)", DeviceType::gpu,
           true),
  };
  const struct {
    const char* selector;
    std::size_t index;
  } others[] = {{"apple", 0},     {"arm", 1},    {"mali", 1}, {"qualcomm", 2}, {"adreno", 2},
                {"microsoft", 3}, {"clon12", 3}, {"mesa", 4}, {"clover", 4}};
  for (const auto& c : others)
    EXPECT_EQ(chosen(more, selector({}, c.selector)), c.index) << c.selector;
}

TEST(DeviceSelect, IndicesAndNamesAsBefore) {
  EXPECT_EQ(chosen(machine(), selector({}, "1")), 2u);
  EXPECT_EQ(chosen(machine(), selector({}, "3", "1")), 5u);
  EXPECT_EQ(chosen(machine(), selector({}, {}, "1")), 1u);
  EXPECT_EQ(chosen(machine(), selector({}, {}, "EPYC")), 4u);
  EXPECT_EQ(chosen(machine(), selector({}, "000003", "01")), 5u);
  // A platform alone is its first device, of whatever type.
  EXPECT_EQ(chosen(machine(), selector({}, "portable")), 4u);
  const std::string what = selection_error(machine(), selector({}, "0", "7"));
  EXPECT_HAS(what,
             "no OpenCL device matches platform '0' (REFRACT_PLATFORM) device '7' "
             "(REFRACT_DEVICE); the devices are:");
  expect_lists_every_device(what, machine());
}

TEST(DeviceSelect, IndexTooLargeToHoldIsAnArgumentErrorNotStoull) {
  const std::string huge = "99999999999999999999999";
  std::string what = selection_error(machine(), selector({}, {}, huge));
  EXPECT_HAS(what, "device index '" + huge + "' (REFRACT_DEVICE) is too large");
  EXPECT_HAS(what, "the device indices are 0 to 1");
  EXPECT_EQ(what.find("stoull"), std::string::npos) << what;
  expect_lists_every_device(what, machine());
  what = selection_error(machine(), selector(DeviceType::gpu, huge));
  EXPECT_HAS(what, "platform index '" + huge + "' (REFRACT_PLATFORM) is too large");
  EXPECT_HAS(what, "the platform indices are 0 to 6");
  expect_lists_every_device(what, machine());
  // 2^64 - 1 still fits (and matches nothing); 2^64 does not.
  EXPECT_HAS(selection_error(machine(), selector({}, {}, "18446744073709551615")),
             "no OpenCL device matches device '18446744073709551615'");
  EXPECT_HAS(selection_error(machine(), selector({}, {}, "18446744073709551616")), "is too large");
  // Not an index at all: a name that matches nothing.
  EXPECT_HAS(selection_error(machine(), selector({}, {}, "-2")),
             "no OpenCL device matches device '-2'");
}

// ---- The machine's own devices (PoCL's CPU device in CI) ----

TEST(DeviceSelectEnvironment, DeviceTypeOnThisMachine) {
  ScopedEnvironment p("REFRACT_PLATFORM", std::nullopt), d("REFRACT_DEVICE", std::nullopt);
  const std::vector<DeviceInfo> devices = list_devices();
  std::optional<std::size_t> first_cpu, first_gpu, pocl_cpu;
  for (std::size_t i = 0; i < devices.size(); ++i) {
    if (devices[i].is_cpu && !first_cpu) first_cpu = i;
    if (devices[i].is_gpu && !first_gpu) first_gpu = i;
    if (devices[i].is_cpu && !pocl_cpu &&
        devices[i].platform_name.find("Portable Computing Language") != std::string::npos)
      pocl_cpu = i;
  }
  {
    ScopedEnvironment t("REFRACT_DEVICE_TYPE", "cpu");
    const DeviceSelector s = DeviceSelector::from_environment();
    if (first_cpu) {
      EXPECT_EQ(chosen(devices, s), *first_cpu);
      Engine engine;  // The same selection through the environment.
      EXPECT_TRUE(engine.device().is_cpu) << engine.device().describe();
      EXPECT_EQ(engine.device().describe(), devices[*first_cpu].describe());
    }
    if (pocl_cpu) {
      ScopedEnvironment pp("REFRACT_PLATFORM", "pocl");
      EXPECT_EQ(chosen(devices, DeviceSelector::from_environment()), *pocl_cpu);
    }
  }
  {
    ScopedEnvironment t("REFRACT_DEVICE_TYPE", "gpu");
    if (first_gpu) {
      EXPECT_EQ(chosen(devices, DeviceSelector::from_environment()), *first_gpu);
    } else {
      try {
        Engine engine;
        ADD_FAILURE() << "expected ArgumentError, got " << engine.device().describe();
      } catch (const ArgumentError& e) {
        EXPECT_HAS(e.what(), "no OpenCL device of type gpu (REFRACT_DEVICE_TYPE)");
        expect_lists_every_device(e.what(), devices);
      }
    }
  }
  // Every platform with devices has a default one, and "all" is the very first device.
  EXPECT_NO_THROW(select_device(devices, selector(DeviceType::platform_default)));
  EXPECT_EQ(chosen(devices, selector(DeviceType::all)), 0u);
  if (!pocl_cpu) GTEST_SKIP() << "no PoCL CPU device here; checked the first CPU device instead";
}

}  // namespace
}  // namespace refract::test
