// `refract devices`: every OpenCL device the loader sees, which one the library picks by default
// and which one REFRACT_DEVICE_TYPE / REFRACT_PLATFORM / REFRACT_DEVICE select.
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "common.hpp"
#include "refract/device.hpp"
#include "refract/device_json.hpp"
#include "refract/error.hpp"
#include "refract/tuning.hpp"

namespace refract::cli {

namespace {

struct DevicesOptions {
  bool json = false;
};

std::string device_type(const DeviceInfo& d) {
  if (d.is_cpu) return "CPU";
  if (d.is_gpu) return "GPU";
  if (d.is_accelerator) return "accelerator";
  return "other";
}

/// Which tuning the device's automatic choices follow (find_tuning), or why none can be read.
std::string tuning_source(const DeviceInfo& d) {
  try {
    return find_tuning(d).source;
  } catch (const Error& e) {
    return std::string("none: ") + e.what();
  }
}

std::string yes_no(bool b) {
  return b ? "yes" : "no";
}

int run_devices(const DevicesOptions& options) {
  // Throws UnsupportedError with installation advice when no platform is installed (exit 1).
  check_opencl_can_start();
  const std::vector<DeviceInfo> devices = list_devices();
  const std::size_t default_index = default_device_index(devices);

  // An environment selection that matches nothing does not stop the listing: the list is what
  // one needs to correct it. It is reported on stderr.
  const DeviceSelector selector = DeviceSelector::from_environment();
  std::optional<std::size_t> selected_index;
  std::string selection_error;
  if (!selector.empty()) {
    try {
      selected_index = static_cast<std::size_t>(&select_device(devices, selector) - devices.data());
    } catch (const ArgumentError& e) {
      selection_error = e.what();
    }
  }

  if (options.json) {
    nlohmann::json list = nlohmann::json::array();
    for (std::size_t i = 0; i < devices.size(); ++i) {
      // The device-information record, and two facts about the list: which device the library
      // picks with no selection ("library_default"; the record's "types" has "default" for the
      // platform's own default device, another thing) and which one the environment selects.
      nlohmann::json d = device_json(devices[i]);
      d["library_default"] = i == default_index;
      d["selected"] = i == selected_index.value_or(default_index) && selection_error.empty();
      d["tuning"] = tuning_source(devices[i]);
      list.push_back(std::move(d));
    }
    std::cout << nlohmann::json{{"devices", list}}.dump(2) << '\n';
  } else {
    std::cout << "OpenCL devices (* default";
    if (selected_index && *selected_index != default_index)
      std::cout << ", > selected by REFRACT_DEVICE_TYPE/REFRACT_PLATFORM/REFRACT_DEVICE";
    std::cout << "):\n";
    std::optional<std::size_t> platform;
    for (std::size_t i = 0; i < devices.size(); ++i) {
      const DeviceInfo& d = devices[i];
      if (platform != d.platform_index) {
        platform = d.platform_index;
        std::cout << "platform " << d.platform_index << ": " << d.platform_name << " ("
                  << d.platform_version << ")\n";
      }
      const char mark = i == default_index ? '*' : (i == selected_index ? '>' : ' ');
      std::cout << "  " << mark << " device " << d.device_index << ": " << d.device_name << '\n'
                << "      version: " << d.device_version << ", driver " << d.driver_version << '\n'
                << "      type: " << device_type(d) << ", fp64: " << yes_no(d.fp64)
                << ", host-unified memory: " << yes_no(d.host_unified_memory)
                << ", max allocation: " << format_bytes(d.max_alloc_bytes)
                << ", global memory: " << format_bytes(d.global_memory_bytes)
                << ", compute units: " << d.compute_units << '\n'
                << "      tuning: " << tuning_source(d) << '\n';
      if (i == default_index && selected_index && *selected_index != default_index)
        std::cout << "      (default, but REFRACT_DEVICE_TYPE/REFRACT_PLATFORM/REFRACT_DEVICE "
                     "select another)\n";
    }
  }
  if (!selection_error.empty())
    std::cerr << "refract: warning: " << selection_error
              << "\nrefract: warning: `refract trace` will fail until REFRACT_DEVICE_TYPE / "
                 "REFRACT_PLATFORM / REFRACT_DEVICE name one of the devices above\n";
  return exit_success;
}

}  // namespace

void add_devices_command(CLI::App& app) {
  auto options = std::make_shared<DevicesOptions>();
  CLI::App* sub = app.add_subcommand("devices", "List every OpenCL platform and device");
  sub->footer(
      "'*' marks the default device (the first CPU device); '>' the one REFRACT_DEVICE_TYPE "
      "(cpu, gpu, accelerator, default, all), REFRACT_PLATFORM and REFRACT_DEVICE select (each "
      "an index, a case-insensitive name substring or, for the platform, a vendor alias such as "
      "pocl, intel, nvidia, amd), where that is another. 'tuning' says where the device's "
      "automatic choices come from: its cache file (refract tune), the tuning database, or the "
      "generic defaults. Exit code 1 when no OpenCL platform is installed.");
  sub->add_flag("--json", options->json, "Print the list as one JSON object");
  sub->callback([options] { run_subcommand([&] { return run_devices(*options); }); });
}

}  // namespace refract::cli
