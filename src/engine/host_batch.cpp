// refract: host batches in any layout. Every array is checked against the batch's description
// (its type, its size, overlaps) before anything runs; then the batch goes through in chunks of
// at most max_rays_per_launch rays, in place on devices that share host memory (zero-copy) and
// through device buffers with overlapped uploads elsewhere. On failure every output is poisoned.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "engine_impl.hpp"
#include "refract/host_memory.hpp"

namespace refract {

namespace {

/// The element type an array of this kind must hold in this layout and precision.
ElementType expected_type(ElementKind kind, Layout layout, Precision precision) {
  switch (kind) {
    case ElementKind::vector:
      return vector_element(layout, precision);
    case ElementKind::scalar:
      return scalar_element(layout, precision);
    case ElementKind::byte:
      return ElementType::u8;
    case ElementKind::index:
      return ElementType::i32;
  }
  return ElementType::u8;
}

template <class Array>
bool overlaps(const Array& a, const ConstHostArray& b) {
  if (a.empty() || b.empty()) return false;
  auto a0 = reinterpret_cast<std::uintptr_t>(a.data), a1 = a0 + a.bytes();
  auto b0 = reinterpret_cast<std::uintptr_t>(b.data), b1 = b0 + b.bytes();
  return a0 < b1 && b0 < a1;
}

ConstHostArray as_const(const HostArray& a) {
  ConstHostArray c;
  c.data = a.data;
  c.size = a.size;
  c.type = a.type;
  return c;
}

// Fills outputs with values no successful trace produces, so a failed call cannot pass for a
// result: NaN (in the element type: binary16 NaN for half, all ones for oct32) and status 255.
void poison(const HostBatch& h) {
  for (const auto& row : output_table) {
    const HostArray& o = h[row.id];
    if (o.empty()) continue;
    switch (o.type) {
      case ElementType::f32:
        std::fill_n(static_cast<float*>(o.data), o.size, std::numeric_limits<float>::quiet_NaN());
        break;
      case ElementType::f64:
        std::fill_n(static_cast<double*>(o.data), o.size, std::numeric_limits<double>::quiet_NaN());
        break;
      case ElementType::u16:
        std::fill_n(static_cast<std::uint16_t*>(o.data), o.size, std::uint16_t{0x7e00});
        break;
      default:
        std::memset(o.data, 0xff, o.bytes());
        break;
    }
  }
}

}  // namespace

namespace {
/// Element k of a per-ray scalar array (f32 or f64, as check_array has already required).
double scalar_at(const ConstHostArray& a, std::size_t k) {
  return a.type == ElementType::f64 ? static_cast<const double*>(a.data)[k]
                                    : static_cast<double>(static_cast<const float*>(a.data)[k]);
}

/// The values of the per-ray effect inputs, before anything runs, so that every entry point that
/// traces host arrays (C++, SceneTracer, Python, the CLI) refuses the same inputs, naming the
/// element: a path length is a distance in the medium (finite, >= 0 mm: exp(-alpha d) of a
/// negative or infinite d is no transmittance), and an incident Stokes vector is a physical one
/// (finite, S0 >= sqrt(S1^2 + S2^2 + S3^2), with a relative margin of 2^-20 for rounding).
/// Device batches are the caller's: the engine does not read their buffers back.
void check_per_ray_values(const HostBatch& h, const PerInput<bool>& present) {
  if (present.path_length)
    for (std::size_t k = 0; k < h.count; ++k) {
      const double d = scalar_at(h.path_length, k);
      if (!std::isfinite(d) || d < 0)
        throw ArgumentError("path_length: element " + std::to_string(k) + " is " + number(d) +
                            ": path lengths are finite and >= 0 (mm)");
    }
  if (present.stokes_s0 && present.stokes_s1 && present.stokes_s2 && present.stokes_s3)
    for (std::size_t k = 0; k < h.count; ++k) {
      const double s0 = scalar_at(h.stokes_s0, k), s1 = scalar_at(h.stokes_s1, k),
                   s2 = scalar_at(h.stokes_s2, k), s3 = scalar_at(h.stokes_s3, k);
      const bool finite =
          std::isfinite(s0) && std::isfinite(s1) && std::isfinite(s2) && std::isfinite(s3);
      if (!finite || !(s0 * (1 + 0x1p-20) >= std::sqrt(s1 * s1 + s2 * s2 + s3 * s3)))
        throw ArgumentError("stokes: ray " + std::to_string(k) + " has S = (" + number(s0) + ", " +
                            number(s1) + ", " + number(s2) + ", " + number(s3) +
                            "): a Stokes vector is finite with S0 >= |S1, S2, S3|");
    }
}
}  // namespace

void Engine::trace(const HostBatch& h, double eta1, double eta2, const EffectInputs& fx,
                   const TraceOptions& options) {
  Impl& impl = *impl_;
  const Precision p = options.precision;
  const Layout layout = h.layout;
  if (static_cast<int>(layout) < 0 || static_cast<std::size_t>(layout) >= layout_table.size())
    throw ArgumentError("HostBatch::layout is " + std::to_string(static_cast<int>(layout)) +
                        ", not one of the layouts");
  if (info(layout).compact && stores_double(p))
    throw ArgumentError("layout '" + std::string(to_string(layout)) +
                        "' stores compact vectors; precision 'double' stores doubles: use float, "
                        "float-correct or mixed");
  if (fx.indices == IndexSource::arguments) check_indices(eta1, eta2, p);
  const std::size_t n = h.count;
  const std::size_t stride = h.plane_stride != 0 ? h.plane_stride : n;
  if (info(layout).planar && stride < n)
    throw ArgumentError("HostBatch::plane_stride " + std::to_string(stride) +
                        " is smaller than count " + std::to_string(n));
  if (std::max(n, stride) > (std::size_t{1} << 56))
    throw ArgumentError("HostBatch: count " + std::to_string(n) + " or plane_stride " +
                        std::to_string(stride) + " exceeds 2^56 rays");

  // The batch's description: what is present decides the configuration; every present array
  // must hold exactly the elements its kind needs.
  auto check_array = [&](const auto& a, std::string_view name, ElementKind kind) {
    if (a.empty()) return;
    const ElementType want = expected_type(kind, layout, p);
    if (a.type != want)
      throw ArgumentError("HostBatch::" + std::string(name) + " holds " +
                          std::string(to_string(a.type)) + " but layout '" +
                          std::string(to_string(layout)) + "' with precision '" +
                          std::string(to_string(p)) + "' stores " + std::string(to_string(want)));
    const bool planes = kind == ElementKind::vector && info(layout).planar;
    const std::size_t need = planes
                                 ? (n == 0 ? 0 : 2 * stride + n)
                                 : (kind == ElementKind::vector ? values_per_ray(layout) : 1) * n;
    if (planes ? a.size < need : a.size != need)
      throw ArgumentError("HostBatch::" + std::string(name) + " holds " + std::to_string(a.size) +
                          " values; " + std::to_string(n) + " rays in layout '" +
                          std::string(to_string(layout)) + "' need " + (planes ? "at least " : "") +
                          std::to_string(need) + " (or none, for an output not wanted)");
  };
  PerInput<bool> present;
  for (const auto& row : input_table) {
    check_array(h[row.id], row.name, row.kind);
    present[row.id] = !h[row.id].empty();
    if (row.default_on && n > 0 && !present[row.id])
      throw ArgumentError("HostBatch::" + std::string(row.name) + " is empty but count is " +
                          std::to_string(n));
  }
  Outputs outs = Outputs::none();
  for (const auto& row : output_table) {
    check_array(h[row.id], row.name, row.kind);
    outs.set(row.id, !h[row.id].empty());
  }
  if (n > 0 && !outs.any()) throw ArgumentError("trace: no output wanted (every output is empty)");
  for (const auto& a : output_table) {
    const HostArray& o = h[a.id];
    for (const auto& in : input_table)
      if (overlaps(o, h[in.id]))
        throw ArgumentError(std::string(a.name) + " overlaps the input " + std::string(in.name) +
                            "; use separate memory");
    for (const auto& b : output_table)
      if (b.id > a.id && overlaps(o, as_const(h[b.id])))
        throw ArgumentError(std::string(a.name) + " and " + std::string(b.name) +
                            " overlap; use separate memory");
  }
  check_per_ray_values(h, present);
  // Rejects inconsistent effects and bad options before anything runs. An empty batch has no
  // per-ray arrays to give: it is checked as if it held those the effects read.
  if (n == 0) present = inputs_read(fx.indices, present.interface_index, effect_mask(fx));
  (void)config_for(options, layout, n > 0 ? outs : Outputs{}, fx, present);
  if (n == 0) return;

  const bool in_place = zero_copy();
  std::size_t chunk = max_rays_per_launch(layout, p);
  const std::size_t bytes_per_ray = refract::bytes_per_ray(layout, p, present, outs);
  if (!in_place) {
    // Device memory of its own: every buffer of the two chunks in flight must fit in it at once,
    // with a quarter left for everything else (the per-buffer allocation limit alone can be a
    // quarter of the memory on GPUs).
    const std::uint64_t budget = impl.info.global_memory_bytes / 4 * 3 / 2;  // per slot
    chunk = std::max<std::size_t>(1, std::min<std::size_t>(chunk, budget / bytes_per_ray));
    // A device that shares the host's memory but does not work in place (zero copy turned
    // off) makes its buffers there: checked against the process's memory limits first, since
    // under a cgroup limit running out is the kernel's OOM kill, not an error.
    if (impl.info.host_unified_memory)
      require_host_memory(std::uint64_t(std::min(n, chunk)) * bytes_per_ray * (n > chunk ? 2 : 1),
                          "trace: the driver's copies of " + std::to_string(std::min(n, chunk)) +
                              " rays (" + std::to_string(bytes_per_ray) + " bytes per ray" +
                              (n > chunk ? ", two chunks in flight)" : ")"));
  }
  const bool planar = info(layout).planar;
  try {
    // Two slots of device buffers: on devices with memory of their own, chunk k+1 is uploaded on
    // the second queue while chunk k computes on the first; zero-copy devices need no transfers.
    struct Slot {
      cl::CommandQueue queue;
      cl::Event done;
    };
    Slot slots[2] = {{impl.queue, {}}, {in_place ? impl.queue : impl.transfer_queue(), {}}};
    std::size_t index = 0;
    for (std::size_t first = 0; first < n; first += chunk, ++index) {
      Slot& slot = slots[index % 2];
      if (slot.done() != nullptr) slot.done.wait();  // at most two chunks in flight
      cl::CommandQueue& q = slot.queue;
      const std::size_t count = std::min(chunk, n - first);
      DeviceBatch b;
      b.layout = layout;
      b.count = count;
      // Zero-copy planar chunks use the caller's planes in place; copied ones get planes of
      // their own, count values apart.
      b.plane_stride = planar ? (in_place ? stride : count) : 0;
      struct Transfer {
        cl::Buffer buffer;
        std::size_t host_offset, device_offset, bytes;  // one contiguous piece
      };
      std::vector<std::pair<const HostArray*, std::vector<Transfer>>> readbacks;
      std::vector<cl::Event> uploads;
      cl_checked("preparing buffers for " + std::to_string(count) + " rays", [&] {
        // The pieces of one array that this chunk reads or writes: one range, or for planar
        // vectors one range in each plane.
        auto pieces = [&](ElementKind kind, std::size_t element) {
          std::vector<Transfer> t;
          if (kind == ElementKind::vector && planar) {
            for (std::size_t c = 0; c < 3; ++c)
              t.push_back(
                  {{}, (c * stride + first) * element, c * count * element, count * element});
          } else {
            const std::size_t per_ray = element_bytes(kind, layout, p);
            t.push_back({{}, first * per_ray, 0, count * per_ray});
          }
          return t;
        };
        auto buffer_for = [&](const auto& a, ElementKind kind, cl_mem_flags flags,
                              std::vector<Transfer>& t, BufferView& view) {
          const std::size_t element = size_of(a.type);
          t = pieces(kind, element);
          auto* base = static_cast<std::byte*>(const_cast<void*>(static_cast<const void*>(a.data)));
          if (in_place) {
            // The kernel works on the caller's memory: one buffer from the chunk's first element
            // to its last (for planar vectors across the planes, the kernel skips between them).
            const std::size_t bytes = t.back().host_offset + t.back().bytes - t.front().host_offset;
            view.buffer = cl::Buffer(impl.context, flags | CL_MEM_USE_HOST_PTR, bytes,
                                     base + t.front().host_offset);
            ++impl.buffers_in_place;
            for (Transfer& x : t) {
              x.buffer = view.buffer;
              x.device_offset = x.host_offset - t.front().host_offset;
            }
            return;
          }
          std::size_t bytes = 0;
          for (const Transfer& x : t) bytes += x.bytes;
          view.buffer = cl::Buffer(impl.context, flags, bytes);
          for (Transfer& x : t) x.buffer = view.buffer;
        };
        for (const auto& row : input_table) {
          const ConstHostArray& a = h[row.id];
          if (a.empty()) continue;
          std::vector<Transfer> t;
          buffer_for(a, row.kind, CL_MEM_READ_ONLY, t, b[row.id]);
          if (!in_place)
            for (const Transfer& x : t) {
              cl::Event e;
              q.enqueueWriteBuffer(x.buffer, CL_FALSE, x.device_offset, x.bytes,
                                   static_cast<const std::byte*>(a.data) + x.host_offset, nullptr,
                                   &e);
              uploads.push_back(e);
              impl.bytes_uploaded += x.bytes;
            }
        }
        for (const auto& row : output_table) {
          const HostArray& a = h[row.id];
          if (a.empty()) continue;
          std::vector<Transfer> t;
          buffer_for(a, row.kind, CL_MEM_WRITE_ONLY, t, b[row.id]);
          readbacks.emplace_back(&a, std::move(t));
        }
        return 0;
      });
      cl::Event kernel = enqueue_trace_on(q, b, fx, eta1, eta2, options, uploads);
      cl_checked("reading back the results", [&] {
        std::vector<cl::Event> after{kernel};
        cl::Event last = kernel;
        for (auto& [array, transfers] : readbacks) {
          if (in_place) {
            // Mapping is what makes the host pointer's contents defined after the kernel.
            const Transfer& t0 = transfers.front();
            const std::size_t bytes = transfers.back().device_offset + transfers.back().bytes;
            void* mapped = q.enqueueMapBuffer(t0.buffer, CL_FALSE, CL_MAP_READ, 0, bytes, &after);
            q.enqueueUnmapMemObject(t0.buffer, mapped, nullptr, &last);
          } else {
            for (const Transfer& x : transfers)
              q.enqueueReadBuffer(x.buffer, CL_FALSE, x.device_offset, x.bytes,
                                  static_cast<std::byte*>(array->data) + x.host_offset, &after,
                                  &last);
            for (const Transfer& x : transfers) impl.bytes_read_back += x.bytes;
          }
        }
        slot.done = last;
        return 0;
      });
    }
    cl_checked("clFinish", [&] {
      for (Slot& slot : slots) slot.queue.finish();
      return 0;
    });
  } catch (...) {
    // Wait for whatever was enqueued before touching the outputs, then make them unmistakably
    // invalid.
    try {
      impl.queue.finish();
      if (!in_place) impl.transfer_queue().finish();
    } catch (...) {
    }
    poison(h);
    throw;
  }
}

namespace {
template <class Real>
HostBatch packed_batch(std::span<const Real> incident, std::span<const Real> normal,
                       HostResults<Real> out) {
  if (incident.size() % 3 != 0)
    throw ArgumentError("incident holds " + std::to_string(incident.size()) +
                        " values; packed xyz rays need a multiple of 3");
  if (normal.size() != incident.size())
    throw ArgumentError("normal holds " + std::to_string(normal.size()) + " values but incident " +
                        std::to_string(incident.size()) + "; they must describe the same rays");
  HostBatch h;
  h.count = incident.size() / 3;
  h.incident = incident;
  h.normal = normal;
  h.transmitted = out.transmitted;
  h.reflected = out.reflected;
  h.status = out.status;
  return h;
}

}  // namespace

void Engine::trace(std::span<const float> incident, std::span<const float> normal, double eta1,
                   double eta2, HostResults<float> out, const TraceOptions& options) {
  check_storage(options.precision, false);
  trace(packed_batch(incident, normal, out), eta1, eta2, EffectInputs{}, options);
}

void Engine::trace(std::span<const double> incident, std::span<const double> normal, double eta1,
                   double eta2, HostResults<double> out, const TraceOptions& options) {
  check_storage(options.precision, true);
  trace(packed_batch(incident, normal, out), eta1, eta2, EffectInputs{}, options);
}

}  // namespace refract
