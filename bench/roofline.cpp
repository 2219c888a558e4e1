#include "roofline.hpp"

#include <omp.h>

#include <cstdio>
#include <vector>

#include "bench_kernels.hpp"
#include "host_loops.hpp"
#include "memory.hpp"
#include "stats.hpp"

namespace refract_bench {

namespace {
constexpr std::size_t kArrayBytes = RooflineProbe::array_bytes;
}  // namespace

Record roofline_record(const std::string& name, const char* when, int threads, double bytes,
                       const Summary& s) {
  Record r;
  r["kind"] = "roofline";
  r["name"] = name;
  r["when"] = when;
  r["threads"] = threads;
  r["array_bytes"] = kArrayBytes;
  r["bytes_per_pass"] = bytes;
  r["seconds"] = s.median;
  r["seconds_min"] = s.min;
  r["seconds_max"] = s.max;
  r["samples"] = s.samples;
  r["gbytes_per_s"] = bytes / s.median / 1e9;
  r["gbytes_per_s_best"] = bytes / s.min / 1e9;
  return r;
}

RooflineProbe::RooflineProbe(refract::Engine& engine)
    : engine_(engine), a_(kArrayBytes), b_(kArrayBytes), c_(kArrayBytes) {
  const std::size_t n = kArrayBytes / sizeof(double);
  std::fill_n(b_.as<double>(), n, 1.0);
  std::fill_n(c_.as<double>(), n, 2.0);
  const cl::Context& context = engine.context();
  cl::CommandQueue queue = engine.queue();
  cl::Device device = queue.getInfo<CL_QUEUE_DEVICE>();
  cl::Program program = build_bench_program(context, device, "roofline.cl");
  da_ = cl::Buffer(context, CL_MEM_READ_WRITE, kArrayBytes);
  db_ = cl::Buffer(context, CL_MEM_READ_WRITE, kArrayBytes);
  dc_ = cl::Buffer(context, CL_MEM_READ_WRITE, kArrayBytes);
  for (cl::Buffer* buf : {&da_, &db_, &dc_})
    queue.enqueueFillBuffer(*buf, cl_float(1), 0, kArrayBytes);  // first touch
  queue.finish();
  copy_ = cl::Kernel(program, "copy_float4");
  copy_.setArg(0, db_);
  copy_.setArg(1, da_);
  triad_ = cl::Kernel(program, "triad_float4");
  triad_.setArg(0, da_);
  triad_.setArg(1, db_);
  triad_.setArg(2, dc_);
  triad_.setArg(3, cl_float(3));
}

void RooflineProbe::host_triad(int threads) {
  stream_triad(a_.as<double>(), b_.as<double>(), c_.as<double>(), kArrayBytes / sizeof(double), 3.0,
               threads > 0 ? threads : omp_get_max_threads());
}

void RooflineProbe::host_triad_streaming() {
  stream_triad_nt(a_.as<double>(), b_.as<double>(), c_.as<double>(), kArrayBytes / sizeof(double),
                  3.0, omp_get_max_threads());
}

void RooflineProbe::cl_copy() {
  cl::CommandQueue q = engine_.queue();
  q.enqueueNDRangeKernel(copy_, cl::NullRange, cl::NDRange(kArrayBytes / 16), cl::NullRange);
  q.finish();
}

void RooflineProbe::cl_triad() {
  cl::CommandQueue q = engine_.queue();
  q.enqueueNDRangeKernel(triad_, cl::NullRange, cl::NDRange(kArrayBytes / 16), cl::NullRange);
  q.finish();
}

Roofline measure_roofline(RooflineProbe& probe, const Options& options, Report& report,
                          const char* when) {
  Roofline roof;
  const int repeats = std::max(options.repeats, 5);
  const int all = omp_get_max_threads();
  // The five passes alternate, so drift on the shared machine hits all of them alike.
  std::vector<double> tn, ts, t1, tc, tt;
  for (int i = 0; i < repeats + 1; ++i) {
    double sn = time_once([&] { probe.host_triad(all); });
    double ss = time_once([&] { probe.host_triad_streaming(); });
    double s1 = time_once([&] { probe.host_triad(1); });
    double sc = time_once([&] { probe.cl_copy(); });
    double st = time_once([&] { probe.cl_triad(); });
    if (i == 0) continue;  // warm-up
    tn.push_back(sn), ts.push_back(ss), t1.push_back(s1), tc.push_back(sc), tt.push_back(st);
  }
  const double triad_bytes = RooflineProbe::triad_bytes, copy_bytes = RooflineProbe::copy_bytes;
  Summary sn = summarize(tn), ss = summarize(ts), s1 = summarize(t1), sc = summarize(tc),
          st = summarize(tt);
  report.add(roofline_record("host_triad", when, all, triad_bytes, sn));
  Record streaming = roofline_record("host_triad_streaming", when, all, triad_bytes, ss);
  streaming["stores"] = stream_triad_nt_isa();
  report.add(streaming);
  report.add(roofline_record("host_triad_1thread", when, 1, triad_bytes, s1));
  report.add(roofline_record("cl_copy_float4", when, 0, copy_bytes, sc));
  report.add(roofline_record("cl_triad_float4", when, 0, triad_bytes, st));
  roof.triad_gbs = triad_bytes / sn.median / 1e9;
  roof.triad_1t_gbs = triad_bytes / s1.median / 1e9;
  roof.streaming_triad_gbs = triad_bytes / ss.median / 1e9;
  roof.cl_copy_gbs = copy_bytes / sc.median / 1e9;
  roof.cl_triad_gbs = triad_bytes / st.median / 1e9;
  std::printf(
      "roofline (%s): host triad %.1f GB/s (%d threads), %.1f GB/s (1 thread), with streaming "
      "stores (%s) %.1f GB/s; OpenCL float4 copy %.1f GB/s, triad %.1f GB/s; 256 MiB arrays, "
      "bytes read + written\n",
      when, roof.triad_gbs, all, roof.triad_1t_gbs, stream_triad_nt_isa(), roof.streaming_triad_gbs,
      roof.cl_copy_gbs, roof.cl_triad_gbs);
  std::fflush(stdout);
  return roof;
}

}  // namespace refract_bench
