// refract: the engine that owns an OpenCL context, a queue and the built programs, and traces
// batches of rays through one interface.
//
// Conventions (see <refract/conventions.hpp>): I points towards the surface; N is unit and points
// into medium 1 (index eta1); medium 2 (index eta2) is on the other side. Rays with I·N < 0 go from
// medium 1 into medium 2 (eta = eta1/eta2); rays with I·N > 0 from medium 2 into medium 1
// (-N, eta = eta2/eta1). T lies on the far side, R on the near side; both unit. Status per ray:
// 0 refracted, 1 total internal reflection (T = 0), 2 invalid input (T = R = 0).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

#include "refract/conventions.hpp"
#include "refract/device.hpp"
#include "refract/effect_flags.hpp"
#include "refract/export.hpp"
#include "refract/layout.hpp"
#include "refract/opencl.hpp"
#include "refract/outputs.hpp"
#include "refract/tuning.hpp"

namespace refract {

/// Where the indices a ray sees come from.
enum class IndexSource {
  arguments,   ///< eta1, eta2 of the call: one interface, no dispersion.
  interfaces,  ///< A table of (eta1, eta2) per interface; rays carry an interface index.
  formula,     ///< Per-ray wavelength, each material's dispersion formula evaluated per ray.
  table,       ///< Per-ray wavelength, linear interpolation in a tabulated n(lambda).
};

struct TraceOptions {
  Method method = Method::heckbert;
  Form form = Form::stable;
  Precision precision = Precision::float32;
  /// Rays per work-item: 1, 4, 8 or 16 consecutive rays in the SIMD lanes of one work-item
  /// (interleaved layouts go through an in-register transpose). 0 = the library's choice: the
  /// device's tuning (Engine::tuning, <refract/tuning.hpp>) where it has a choice for the
  /// configuration's family, else the generic default: on CPUs 16, or 8 for xyzw and for the
  /// double tier (measured fastest on PoCL, docs/benchmark.md); 4 on other devices.
  int rays_per_item = 0;
  /// Streaming (non-temporal) stores of the outputs: they go to memory without being read into
  /// the cache first, which saves a third of the memory traffic of a batch larger than the cache
  /// but leaves the outputs out of the cache for whoever reads them next. Used only by 8- and
  /// 16-ray work-items compiled by Clang (PoCL and most drivers), on 64-byte aligned outputs.
  enum class Streaming {
    automatic,  ///< On CPUs where one launch moves at least the device's measured threshold
                ///< (Engine::streaming_calibration).
    always,
    never,
  };
  Streaming streaming = Streaming::automatic;
  /// Software prefetch: each work-item of 4 or more rays asks for the lines of I and N this many
  /// rays ahead of its own (0 = none, at most 4096). -1 = the library's choice: on CPUs 64 for 16
  /// rays per work-item and for the double tier at 8 (the hardware prefetchers alone left 12-23 %
  /// of the time on the table at 2^24 rays there), else 0 (it measured slower for float at 8;
  /// docs/benchmark.md, "Software prefetch"); on other devices 0 (not measured).
  int prefetch_rays = -1;
  /// How a launch's rays are shared among the work-items (the launch's "work split").
  enum class WorkSplit {
    automatic,    ///< On PoCL's CPU device contiguous for the float tiers (float-fast, float,
                  ///< float-correct), interleaved for mixed and double; interleaved on other
                  ///< devices (measured on PoCL only: docs/benchmark.md, "Work split").
    interleaved,  ///< One lane set (rays_per_item rays) per work-item, work-groups of 256 taken
                  ///< by the device's threads in turn: each thread streams interleaved pieces.
    contiguous,   ///< As an OpenMP static loop: 256 work-items per compute unit, each walking a
                  ///< contiguous share of the rays in lane-set steps, so that each work-group
                  ///< (one thread's) streams one contiguous range.
  };
  WorkSplit work_split = WorkSplit::automatic;
  /// The automatic choices above (rays_per_item 0, prefetch_rays -1, work_split automatic)
  /// follow the device's tuning (Engine::tuning) where it has a choice for the configuration's
  /// family; false: the generic defaults, as on an untuned device. The tuned prefetch distance
  /// and work split apply where the rays per work-item are the tuned ones. No choice changes a
  /// result.
  bool tuned = true;
};

/// Where streaming stores start to pay on a device, from a measurement: the batch kernel (Heckbert,
/// stable, float, planar; T, R and status) traced and its outputs then read back on the host, with
/// ordinary and with streaming stores, alternately, at working sets from 1.6 MB to 103 MB
/// (docs/benchmark.md, "Streaming stores"). Reading the outputs is part of it because that is
/// what streaming costs: they are not in the cache for whoever reads them next.
struct StreamingCalibration {
  struct Point {
    std::uint64_t bytes = 0;       ///< Bytes one launch moves: inputs read + outputs written.
    double ordinary_seconds = 0;   ///< Median of trace + read with ordinary stores.
    double streaming_seconds = 0;  ///< The same with streaming stores.
  };
  /// Launches that move at least this many bytes stream under Streaming::automatic (where
  /// streaming is allowed at all); never (UINT64_MAX): they never do.
  std::uint64_t threshold_bytes = never;
  static constexpr std::uint64_t never = ~std::uint64_t{0};
  /// Where it came from: "measured", "cache FILE", "REFRACT_STREAMING_THRESHOLD", or why there is
  /// none ("not a CPU device: never streams").
  std::string source;
  std::vector<Point> points;  ///< The measurement, smallest first (empty where none was made).
};

/// One build of the batch kernel: everything that changes the generated code.
struct REFRACT_ENGINE_API KernelConfig {
  Method method = Method::heckbert;
  Form form = Form::stable;
  Precision precision = Precision::float32;
  Layout layout = Layout::packed;
  int rays_per_item = 4;
  /// Rays ahead of its own whose I and N a work-item of 4 or more rays prefetches: 0 (none) to
  /// 4096 (TraceOptions::prefetch_rays).
  int prefetch_rays = 0;
  /// Each work-item walks a contiguous share of the rays in lane-set steps (the kernel takes the
  /// share as its walk argument) instead of one lane set (TraceOptions::WorkSplit::contiguous).
  bool contiguous_walk = false;
  Outputs outputs;
  bool tir_handling = true;  ///< false: no TIR test (the scene cannot totally reflect any ray).
  TirPolicy tir_policy = TirPolicy::zero;
  FresnelModel fresnel = FresnelModel::none;
  IndexSource indices = IndexSource::arguments;
  bool per_ray_interface = false;  ///< Rays carry an index into the interface table.
  /// The effects of the table in <refract/effects.h>, one bool each named as its row (conductor,
  /// absorption, effect_wavelength, film, film_absorbing, polarisation), in table order.
  REFRACT_EFFECT_MEMBERS
  bool operator==(const KernelConfig&) const = default;
  /// The OpenCL build options that select this configuration.
  std::string build_options() const;
  /// Throws ArgumentError naming the field if a value is outside its enumeration, rays_per_item
  /// is not 1, 4, 8 or 16, prefetch_rays is outside [0, 4096], no output is selected, a compact
  /// layout is asked to store double, or per-ray interfaces are asked for without an interface or
  /// dispersion table.
  void check() const;
  /// A number that identifies the configuration (equal configurations, equal keys), valid for
  /// configurations that pass check(). The engine's program cache hashes with it and compares
  /// whole configurations (==), so a key shared by two configurations could not mix them up.
  std::uint64_t key() const;
};

/// Output spans for a packed host-array trace (Engine::trace's short form); an empty span means
/// "not wanted" (not computed, not written). Non-empty spans must hold exactly 3n values
/// (transmitted, reflected) or n (status).
template <class Real>
struct HostResults {
  std::span<Real> transmitted;
  std::span<Real> reflected;
  std::span<std::uint8_t> status;
};

/// Rays in a device buffer, `offset` rays from its start.
struct BufferView {
  cl::Buffer buffer;  ///< Null (default) for an input or output that is not given.
  std::size_t offset = 0;
};

/// A batch held in device buffers, all in one layout and the precision's storage type: one
/// BufferView per input and per output of the table in <refract/outputs.h> (batch.incident,
/// batch.transmitted, ..., or batch[Output::eta]). Directions are in `layout`; per-ray scalars
/// in the layout's scalar type (float for half and oct32); status one uchar, interface_index one
/// int32 per ray. Outputs left null are not computed; wavelength and interface_index are given
/// where the effects read them.
struct DeviceBatch : PerInput<BufferView>, PerOutput<BufferView> {
  using PerInput<BufferView>::operator[];
  using PerOutput<BufferView>::operator[];
  Layout layout = Layout::packed;
  std::size_t count = 0;  ///< Rays.
  /// Planar layout: values between the x, y and z planes (0 = count).
  std::size_t plane_stride = 0;
};

/// A host array: where it is, how many elements it holds and of which type. Made from a span or
/// a vector of uint8_t, uint16_t (binary16 bits), int32_t, uint32_t, float or double.
template <bool Writable>
struct BasicHostArray {
  using Pointer = std::conditional_t<Writable, void*, const void*>;
  Pointer data = nullptr;
  std::size_t size = 0;  ///< Elements.
  ElementType type = ElementType::f32;

  BasicHostArray() = default;
  template <class T>
  requires(!Writable || !std::is_const_v<T>) BasicHostArray(std::span<T> s)
      : data(s.data()), size(s.size()), type(element_type_of<T>()) {}
  template <class T>
  BasicHostArray(std::vector<T>& v) : BasicHostArray(std::span<T>(v)) {}
  template <class T>
  requires(!Writable) BasicHostArray(const std::vector<T>& v)
      : BasicHostArray(std::span<const T>(v)) {}
  bool empty() const { return size == 0; }
  std::size_t bytes() const { return size * size_of(type); }

  template <class T>
  static constexpr ElementType element_type_of() {
    using U = std::remove_const_t<T>;
    if constexpr (std::is_same_v<U, std::uint8_t>)
      return ElementType::u8;
    else if constexpr (std::is_same_v<U, std::uint16_t>)
      return ElementType::u16;
    else if constexpr (std::is_same_v<U, std::int32_t>)
      return ElementType::i32;
    else if constexpr (std::is_same_v<U, std::uint32_t>)
      return ElementType::u32;
    else if constexpr (std::is_same_v<U, float>)
      return ElementType::f32;
    else {
      static_assert(std::is_same_v<U, double>, "host arrays hold u8, u16, i32, u32, f32 or f64");
      return ElementType::f64;
    }
  }
};
using HostArray = BasicHostArray<true>;
using ConstHostArray = BasicHostArray<false>;

/// A batch in host memory, in any layout: the host-side twin of DeviceBatch. Arrays hold the
/// layout's elements for the precision (float or double for packed, xyzw and planar; uint16
/// binary16 bits for half; uint32 codes for oct32; per-ray scalars float or double, float for
/// the compact layouts; status uint8; interface_index int32). Vectors hold count rays (planar:
/// three planes plane_stride apart, plane_stride >= count; 0 = count). Empty outputs are not
/// wanted.
struct HostBatch : PerInput<ConstHostArray>, PerOutput<HostArray> {
  using PerInput<ConstHostArray>::operator[];
  using PerOutput<HostArray>::operator[];
  Layout layout = Layout::packed;
  std::size_t count = 0;
  std::size_t plane_stride = 0;
};

/// The effects a kernel simulates beyond T, R and the status (see <refract/scene_tracer.hpp>,
/// which derives them from a scene). Per-ray wavelengths and interface indices are inputs of
/// the batch (DeviceBatch::wavelength, ::interface_index).
struct EffectInputs {
  TirPolicy tir_policy = TirPolicy::zero;
  bool tir_handling = true;  ///< false only where no ray can be totally reflected.
  FresnelModel fresnel = FresnelModel::none;
  IndexSource indices = IndexSource::arguments;
  cl::Buffer interfaces;  ///< The interface table, in the tier's arithmetic type.
  std::uint32_t interface_count = 0;
  /// The effects of the table in <refract/effects.h>, one bool each named as its row (conductor,
  /// absorption, effect_wavelength, film, film_absorbing, polarisation), in table order. The
  /// per-ray inputs they read (path_length, wavelength, stokes_s0..s3) are inputs of the batch.
  REFRACT_EFFECT_MEMBERS
  /// The effect table (kernels/effect_tables.cl), in the tier's arithmetic type, with one
  /// entry per interface (interface_count, or 1): needed where an effect reads it
  /// (reads_effect_table: conductor, absorption, film).
  cl::Buffer effect_table;
};

/// The per-ray inputs a trace reads, and that its batch gives exactly: I and N; the wavelength
/// where the indices are dispersive (IndexSource formula or table); the interface index where
/// the rays carry one; the inputs of the effects on (effect_mask; the table in
/// <refract/effects.h>).
inline PerInput<bool> inputs_read(IndexSource indices, bool per_ray_interface,
                                  std::uint32_t effects) {
  PerInput<bool> read;
  const std::uint32_t by_effects = effect_inputs(effects);
  for (const auto& row : input_table) read[row.id] = row.default_on || (by_effects & bit(row.id));
  read.wavelength =
      read.wavelength || indices == IndexSource::formula || indices == IndexSource::table;
  read.interface_index = per_ray_interface;
  return read;
}

/// Time spent building programs, for reports (cold: first build in this process).
struct BuildStats {
  std::size_t programs_built = 0;
  std::size_t cache_hits = 0;
  double build_seconds = 0;  ///< Sum over clBuildProgram calls.
};

/// What host-array traces (Engine::trace) moved between host memory and the device since the
/// Engine was made: bytes copied each way, and buffers that used the caller's memory in place
/// (CL_MEM_USE_HOST_PTR, zero-copy). How a caller proves that its arrays were not copied.
struct TransferStats {
  std::uint64_t bytes_uploaded = 0;
  std::uint64_t bytes_read_back = 0;
  std::uint64_t buffers_in_place = 0;
};

/// The check every trace with indices as arguments makes, for callers that want it before any
/// device is opened: throws ArgumentError, naming eta1 or eta2, unless both are finite and
/// positive, representable in float for the float tiers (Precision::mixed and float64 take
/// doubles), normal floats for float_fast, with eta1/eta2 in [2^-20, 2^20] for float_fast.
/// eta1 is the index of the medium N points into (the incident side), eta2 the other's.
REFRACT_ENGINE_API void check_indices(double eta1, double eta2, Precision precision);

/// Owns (or shares) an OpenCL context and an in-order queue on one device, and the programs built
/// for it (built once per configuration and reused). Thread-safe: any number of host threads may
/// trace through one Engine at once; the program cache is safe under concurrent first use.
class REFRACT_ENGINE_API Engine {
 public:
  /// Opens the device the selector names (default: REFRACT_DEVICE_TYPE / REFRACT_PLATFORM /
  /// REFRACT_DEVICE, else the first CPU device, i.e. PoCL).
  explicit Engine(const DeviceSelector& selector = DeviceSelector::from_environment());
  /// Uses the caller's context and queue. Both are retained for the Engine's lifetime and released
  /// when it is destroyed; the caller keeps its own references. The device is the queue's.
  Engine(cl_context context, cl_command_queue queue);
  ~Engine();
  Engine(Engine&&) noexcept;
  Engine& operator=(Engine&&) noexcept;

  const DeviceInfo& device() const;
  const cl::Context& context() const;
  const cl::CommandQueue& queue() const;

  /// Traces n = incident.size()/3 rays held in host memory as packed xyz (an (n,3) array) through
  /// one interface: eta1 on the side N points into, eta2 on the other. Blocks until the results
  /// are in `out`. On devices that share host memory the spans are used in place (zero-copy).
  /// Float tiers (float-fast, float, float-correct, mixed) take float arrays, the double tier
  /// double arrays. Throws ArgumentError before anything runs for sizes that do not match, eta1 or
  /// eta2 not finite or not positive, or a precision the arrays' type does not store. On any
  /// failure the outputs hold NaN (status 255): never a result.
  void trace(std::span<const float> incident, std::span<const float> normal, double eta1,
             double eta2, HostResults<float> out, const TraceOptions& options = {});
  void trace(std::span<const double> incident, std::span<const double> normal, double eta1,
             double eta2, HostResults<double> out, const TraceOptions& options = {});
  /// The same for a host batch in any layout, with effects (Fresnel, TIR policy, per-ray
  /// indices; eta1/eta2 are used only with IndexSource::arguments). Large batches go through in
  /// chunks of at most max_rays_per_launch rays. Every array is checked (type, size, overlap)
  /// against the batch's description before anything runs.
  void trace(const HostBatch& batch, double eta1, double eta2, const EffectInputs& effects = {},
             const TraceOptions& options = {});

  /// Enqueues a trace of device-resident rays after `wait_for`; returns the kernel's event without
  /// blocking. Buffers must be of this engine's context, in the precision's storage type.
  cl::Event enqueue_trace(const DeviceBatch& batch, double eta1, double eta2,
                          const TraceOptions& options = {},
                          const std::vector<cl::Event>& wait_for = {});
  /// The same with effects: Fresnel, TIR policy, per-ray indices (dispersion, several
  /// interfaces). eta1/eta2 are used only with IndexSource::arguments.
  cl::Event enqueue_trace(const DeviceBatch& batch, const EffectInputs& effects, double eta1,
                          double eta2, const TraceOptions& options = {},
                          const std::vector<cl::Event>& wait_for = {});

  /// The same on another queue of this engine's context (e.g. a user's queue for interop).
  cl::Event enqueue_trace_on(const cl::CommandQueue& queue, const DeviceBatch& batch,
                             const EffectInputs& effects, double eta1, double eta2,
                             const TraceOptions& options = {},
                             const std::vector<cl::Event>& wait_for = {});

  /// The kernel configuration a trace with these options, layout and outputs uses; with effects,
  /// `present` says which per-ray inputs the batch holds (wavelength, interface_index). Throws
  /// ArgumentError where the combination cannot be traced (a reflectance without a Fresnel
  /// model, dispersion without wavelengths, ...), naming the API argument.
  KernelConfig config_for(const TraceOptions& options, Layout layout, Outputs outputs) const;
  KernelConfig config_for(const TraceOptions& options, Layout layout, Outputs outputs,
                          const EffectInputs& effects, const PerInput<bool>& present) const;
  /// The program for a configuration: built on first use, then taken from the cache.
  cl::Program program(const KernelConfig& config);
  BuildStats build_stats() const;
  TransferStats transfer_stats() const;

  /// The calibration Streaming::automatic follows, found once per Engine: from the environment
  /// (REFRACT_STREAMING_THRESHOLD: a byte count, or "never"), else this device's cache file
  /// (REFRACT_CACHE_DIR, else $XDG_CACHE_HOME/refract or ~/.cache/refract), else measured now
  /// (about a second, on a queue of its own) and written to that file. Launches that move less
  /// than 1 MiB never stream and do not ask for it; devices other than CPUs never stream
  /// automatically and are not measured.
  const StreamingCalibration& streaming_calibration();
  /// Measures again (whatever the environment or the cache say) and rewrites the cache file.
  const StreamingCalibration& calibrate_streaming();
  /// The tuning the automatic choices follow (find_tuning's, found on first use), or the one the
  /// last tune() measured.
  const Tuning& tuning();
  /// Measures the automatic choices for each family of `options` on this device (interleaved
  /// rounds, medians; a choice is kept only where it beats the generic defaults by the margin),
  /// writes them to this device's cache file (keeping other families' choices of a cache file
  /// of the same kernel source) and uses them from then on. Run the streaming calibration
  /// (calibrate_streaming) too where the stores' threshold is to be measured again.
  const Tuning& tune(const TuneOptions& options = {});

  /// Whether a launch of `count` rays of this configuration writes with streaming stores under
  /// `mode` (the kernel also needs every output 64-byte aligned and 8 or 16 rays per work-item).
  bool streams(const KernelConfig& config, std::size_t count, TraceOptions::Streaming mode);

  /// Host-array traces use the caller's memory in place (CL_MEM_USE_HOST_PTR) on devices that
  /// share host memory, and copy to device buffers otherwise. false forces the copy path (with
  /// uploads of the next chunk overlapping the current chunk's kernel) on any device.
  void set_zero_copy(bool enabled);
  bool zero_copy() const;

  /// Largest batch one kernel launch takes (rays); larger host batches are split into chunks.
  /// Default: what the device's CL_DEVICE_MAX_MEM_ALLOC_SIZE allows. Lowering it is for tests.
  void set_max_rays_per_launch(std::size_t rays);
  std::size_t max_rays_per_launch(Layout layout, Precision precision) const;

  struct Impl;  // src/engine/engine_impl.hpp

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace refract
