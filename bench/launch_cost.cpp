#include "launch_cost.hpp"

#include <algorithm>
#include <cstdio>
#include <functional>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "bench_kernels.hpp"
#include "refract/kernel_source.hpp"
#include "stats.hpp"

namespace refract_bench {

namespace {

struct Probe {
  std::string name, mode;  // mode: "blocking" or "pipelined"
  int calls;               // per sample
  std::function<void(int)> run;
  std::vector<double> per_call;
};

}  // namespace

void measure_launch_cost(refract::Engine& engine, const Options& options, Report& report) {
  const cl::Context& context = engine.context();
  cl::CommandQueue queue = engine.queue();
  cl::Device device = queue.getInfo<CL_QUEUE_DEVICE>();

  cl::Program empty_program = build_bench_program(context, device, "launch.cl");
  cl::Kernel empty(empty_program, "empty_kernel");

  // One ray, in the library's default configuration for packed float rays.
  refract::TraceOptions trace_options;
  trace_options.precision = refract::Precision::float32;
  const refract::KernelConfig config =
      engine.config_for(trace_options, refract::Layout::packed, refract::Outputs{});
  float incident[3] = {0.6f, 0.0f, -0.8f}, normal[3] = {0, 0, 1}, t[3], r[3];
  std::uint8_t s[1];
  auto buffer = [&](std::size_t bytes, void* init) {
    return cl::Buffer(context, CL_MEM_READ_WRITE | (init ? CL_MEM_COPY_HOST_PTR : 0), bytes, init);
  };
  refract::DeviceBatch batch;
  batch.layout = refract::Layout::packed;
  batch.count = 1;
  batch.incident.buffer = buffer(sizeof incident, incident);
  batch.normal.buffer = buffer(sizeof normal, normal);
  batch.transmitted.buffer = buffer(sizeof t, nullptr);
  batch.reflected.buffer = buffer(sizeof r, nullptr);
  batch.status.buffer = buffer(sizeof s, nullptr);
  const double eta1 = options.eta1, eta2 = options.eta2;

  // The library's batch kernel launched directly, its arguments set once: PoCL's bare enqueue of
  // the same code, the baseline of the library's overhead. The program is built from the
  // library's public source and build options plus -cl-kernel-arg-info (which adds metadata, not
  // code), so the arguments can be set by name and type without copying src/engine/launch.cpp's
  // list.
  std::optional<cl::Kernel> bare;
  cl::Buffer scratch(context, CL_MEM_READ_WRITE, 1 << 16);
  queue.enqueueFillBuffer(scratch, cl_uchar(0), 0, 1 << 16);
  try {
    cl::Program program(context, refract::batch_program_source(config));
    program.build({device}, (config.build_options() + " -cl-kernel-arg-info").c_str());
    bare = cl::Kernel(program, "refract_batch");
    const cl_uint args = bare->getInfo<CL_KERNEL_NUM_ARGS>();
    for (cl_uint a = 0; a < args; ++a) {
      const auto address = bare->getArgInfo<CL_KERNEL_ARG_ADDRESS_QUALIFIER>(a);
      std::string type = bare->getArgInfo<CL_KERNEL_ARG_TYPE_NAME>(a);
      std::string name = bare->getArgInfo<CL_KERNEL_ARG_NAME>(a);
      type.erase(std::find(type.begin(), type.end(), '\0'), type.end());
      name.erase(std::find(name.begin(), name.end(), '\0'), name.end());
      if (address == CL_KERNEL_ARG_ADDRESS_GLOBAL || address == CL_KERNEL_ARG_ADDRESS_CONSTANT) {
        const refract::BufferView* view = name == "incident"      ? &batch.incident
                                          : name == "normal"      ? &batch.normal
                                          : name == "transmitted" ? &batch.transmitted
                                          : name == "reflected"   ? &batch.reflected
                                          : name == "status"      ? &batch.status
                                                                  : nullptr;
        bare->setArg(a, view ? view->buffer : scratch);
        continue;
      }
      const double value = name == "count" || name == "plane_stride" ? 1
                           : name == "eta1"                          ? eta1
                           : name == "eta2"                          ? eta2
                                                                     : 0;
      if (type == "ulong" || type == "size_t")
        bare->setArg(a, static_cast<cl_ulong>(value));
      else if (type == "uint")
        bare->setArg(a, static_cast<cl_uint>(value));
      else if (type == "int")
        bare->setArg(a, static_cast<cl_int>(value));
      else if (type == "double")
        bare->setArg(a, static_cast<cl_double>(value));
      else if (type == "refract_real" && refract::needs_fp64(config.precision))
        bare->setArg(a, static_cast<cl_double>(value));
      else if (type == "float" || type == "refract_real")
        bare->setArg(a, static_cast<cl_float>(value));
      else
        throw std::runtime_error("argument " + name + " has type '" + type + "'");
    }
  } catch (const std::exception& e) {
    std::printf("launch cost: the bare refract_batch baseline is not measured (%s)\n", e.what());
    bare.reset();
  }

  auto enqueue_empty = [&] { queue.enqueueNDRangeKernel(empty, cl::NullRange, cl::NDRange(1)); };
  auto enqueue_bare = [&] { queue.enqueueNDRangeKernel(*bare, cl::NullRange, cl::NDRange(1)); };
  auto enqueue_library = [&] { engine.enqueue_trace(batch, eta1, eta2, trace_options); };
  auto blocking = [&](auto enqueue) {
    return [&, enqueue](int calls) {
      for (int i = 0; i < calls; ++i) {
        enqueue();
        queue.finish();
      }
    };
  };
  auto pipelined = [&](auto enqueue) {
    return [&, enqueue](int calls) {
      for (int i = 0; i < calls; ++i) enqueue();
      queue.finish();
    };
  };
  auto host_trace = [&](int calls) {
    for (int i = 0; i < calls; ++i)
      engine.trace(std::span<const float>(incident), std::span<const float>(normal), eta1, eta2,
                   {t, r, s}, trace_options);
  };

  const int blocking_calls = 200, pipelined_calls = 1000;
  std::vector<Probe> probes = {
      {"empty_kernel", "blocking", blocking_calls, blocking(enqueue_empty), {}},
      {"enqueue_trace", "blocking", blocking_calls, blocking(enqueue_library), {}},
      {"engine_trace_host", "blocking", blocking_calls, host_trace, {}},
      {"empty_kernel", "pipelined", pipelined_calls, pipelined(enqueue_empty), {}},
      {"enqueue_trace", "pipelined", pipelined_calls, pipelined(enqueue_library), {}},
  };
  if (bare) {
    probes.insert(probes.begin() + 1,
                  {"bare_refract_batch", "blocking", blocking_calls, blocking(enqueue_bare), {}});
    probes.insert(
        probes.begin() + 5,
        {"bare_refract_batch", "pipelined", pipelined_calls, pipelined(enqueue_bare), {}});
  }
  for (Probe& p : probes) p.run(10);  // warm-up: PoCL compiles work-group functions lazily
  // Each round is ~0.1 s; many rounds, because a single launch is at the mercy of the scheduler
  // on a shared machine.
  const int rounds = 3 * std::max(options.repeats, 7);
  for (int round = 0; round < rounds; ++round)
    for (Probe& p : probes) p.per_call.push_back(time_once([&] { p.run(p.calls); }) / p.calls);

  auto median_of = [&](const std::string& name, const std::string& mode) {
    for (const Probe& p : probes)
      if (p.name == name && p.mode == mode) return summarize(p.per_call).median;
    return std::numeric_limits<double>::quiet_NaN();
  };
  std::printf(
      "\nlaunch cost per call (median of %d rounds; blocking = enqueue + clFinish, "
      "pipelined = %d enqueues, one clFinish):\n",
      rounds, pipelined_calls);
  std::printf("  %-20s %-10s %12s %12s %12s %10s %10s\n", "call", "mode", "median us", "min us",
              "max us", "/bare", "/empty");
  for (const Probe& p : probes) {
    Summary sm = summarize(p.per_call);
    double bare_s = median_of("bare_refract_batch", p.mode);
    double empty_s = median_of("empty_kernel", p.mode);
    Record rec;
    rec["kind"] = "launch";
    rec["name"] = p.name;
    rec["mode"] = p.mode;
    rec["calls_per_sample"] = p.calls;
    rec["n_rays"] = p.name == "empty_kernel" ? 0 : 1;
    put_summary(rec, "per_call", sm);
    rec["samples"] = sm.samples;
    rec["ratio_vs_bare_same_kernel"] = bare ? Record(sm.median / bare_s) : Record();
    rec["ratio_vs_empty_kernel"] = sm.median / empty_s;
    if (p.name == "enqueue_trace" && bare)
      rec["within_10_percent_of_bare"] = sm.median / bare_s <= 1.10;
    report.add(rec);
    std::printf("  %-20s %-10s %12.2f %12.2f %12.2f %10.3f %10.3f\n", p.name.c_str(),
                p.mode.c_str(), sm.median * 1e6, sm.min * 1e6, sm.max * 1e6, sm.median / bare_s,
                sm.median / empty_s);
  }
  std::printf(
      "  library overhead, enqueue_trace vs bare enqueue of the same kernel: blocking "
      "%+.1f %%, pipelined %+.1f %% (target: within 10 %%)\n",
      100 * (median_of("enqueue_trace", "blocking") / median_of("bare_refract_batch", "blocking") -
             1),
      100 *
          (median_of("enqueue_trace", "pipelined") / median_of("bare_refract_batch", "pipelined") -
           1));
  std::fflush(stdout);
}

}  // namespace refract_bench
