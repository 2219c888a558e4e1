// refract: kernel configurations: the checks of a hand-built KernelConfig, its cache key, the
// OpenCL build options that select it (kernels/trace.cl lists them), and the automatic lane width.
#include <string>
#include <string_view>

#include "engine_impl.hpp"

namespace refract {

bool valid_rays_per_item(int n) {
  return n == 1 || n == 4 || n == 8 || n == 16;
}

void KernelConfig::check() const {
  auto in_range = [](auto value, auto last, const char* field) {
    const int v = static_cast<int>(value);
    if (v < 0 || v > static_cast<int>(last))
      throw ArgumentError(std::string("KernelConfig::") + field + " is " + std::to_string(v) +
                          ", not one of its enumerators");
  };
  in_range(method, Method::other, "method");
  in_range(form, Form::stable, "form");
  in_range(precision, Precision::float64, "precision");
  in_range(layout, Layout::oct32, "layout");
  in_range(tir_policy, TirPolicy::reflect, "tir_policy");
  if (tir_policy == TirPolicy::flag)
    throw ArgumentError(
        "KernelConfig::tir_policy is flag, a scene's policy (T zero and the status written): a "
        "kernel configuration takes zero, with status among its outputs, or reflect");
  in_range(fresnel, FresnelModel::exact, "fresnel");
  in_range(indices, IndexSource::table, "indices");
  if (!valid_rays_per_item(rays_per_item))
    throw ArgumentError("KernelConfig::rays_per_item is " + std::to_string(rays_per_item) +
                        "; it must be 1, 4, 8 or 16");
  if (prefetch_rays < 0 || prefetch_rays > max_prefetch_rays)
    throw ArgumentError("KernelConfig::prefetch_rays is " + std::to_string(prefetch_rays) +
                        "; it must be in [0, " + std::to_string(max_prefetch_rays) + "]");
  if (!outputs.any()) throw ArgumentError("KernelConfig::outputs selects no output");
  if ((layout == Layout::half || layout == Layout::oct32) && stores_double(precision))
    throw ArgumentError("KernelConfig: the " + std::string(to_string(layout)) +
                        " layout stores float; precision double stores double");
  if (per_ray_interface && indices == IndexSource::arguments)
    throw ArgumentError(
        "KernelConfig::per_ray_interface needs indices from an interface or dispersion table, "
        "not IndexSource::arguments");
  // The table's rules for every effect: the outputs only it computes are listed only with it,
  // and an effect that refines others (film_absorbing, effect_wavelength) has one of them on.
  const std::uint32_t effects = effect_mask(*this);
  for (const auto& row : output_table)
    if (const EffectInfo* e = effect_computing(row.id);
        e && outputs.has(row.id) && !(effects & bit(e->id)))
      throw ArgumentError("KernelConfig: the " + std::string(row.name) + " output needs " +
                          std::string(e->name));
  for (const EffectInfo& row : effect_table_rows)
    if ((effects & bit(row.id)) && row.needs != 0 && !(effects & row.needs))
      throw ArgumentError("KernelConfig::" + std::string(row.name) + " needs " +
                          effect_names(row.needs));
  // Polarisation computes only Stokes vectors: a build with it and none of them is refused.
  if (polarisation && !outputs.any_stokes())
    throw ArgumentError(
        "KernelConfig::polarisation computes the stokes_reflected_* and stokes_transmitted_* "
        "outputs: give at least one");
}

std::uint64_t KernelConfig::key() const {
  // Every field in a bit field wide enough for its values (check() keeps them in range), the
  // widths in one list with the fields, in the same order, and their sum checked against the
  // key's 64 bits at compile time: a field added without room fails to compile instead of
  // shifting another out of the key.
  // The effects of the table are one field, a bit each (effect_mask).
  static constexpr int widths[] = {
      2, 1, 3, 3, 5, 13, 1, int(output_count), 1, 2, 2, 2, 1, int(effect_count)};
  static_assert(
      [] {
        int total = 0;
        for (int w : widths) total += w;
        return total <= 64;
      }(),
      "KernelConfig::key: the fields need more than 64 bits");
  const std::uint64_t values[] = {static_cast<std::uint64_t>(method),
                                  static_cast<std::uint64_t>(form),
                                  static_cast<std::uint64_t>(precision),
                                  static_cast<std::uint64_t>(layout),
                                  static_cast<std::uint64_t>(rays_per_item),
                                  static_cast<std::uint64_t>(prefetch_rays),  // 0 .. 4096
                                  contiguous_walk ? 1u : 0u,
                                  outputs.mask(),
                                  tir_handling ? 1u : 0u,
                                  static_cast<std::uint64_t>(tir_policy),
                                  static_cast<std::uint64_t>(fresnel),
                                  static_cast<std::uint64_t>(indices),
                                  per_ray_interface ? 1u : 0u,
                                  effect_mask(*this)};
  static_assert(sizeof(values) / sizeof(values[0]) == sizeof(widths) / sizeof(widths[0]),
                "a width for every field of the key");
  std::uint64_t k = 0;
  for (std::size_t i = 0; i < sizeof(widths) / sizeof(widths[0]); ++i)
    k = (k << widths[i]) | values[i];
  return k;
}

std::string KernelConfig::build_options() const {
  // One macro per concept, each always given its value (the kernels' `if`s on them need one).
  // The layout is not among them: batch_program_source picks the layout's kernel file.
  auto define = [](std::string_view name, const std::string& value) {
    return " -DREFRACT_" + std::string(name) + "=" + value;
  };
  auto flag = [&](std::string_view name, bool on) { return define(name, on ? "1" : "0"); };
  auto number = [&](std::string_view name, auto value) {
    return define(name, std::to_string(static_cast<int>(value)));
  };
  std::string o = "-cl-std=CL1.2";
  o += define("METHOD_NAME",
              "refract_" + std::string(to_string(method)) + "_" + std::string(to_string(form)));
  // Whitted's method and every stable form take I and N of any non-zero length.
  o += flag("ANY_LENGTH", method == Method::whitted || form == Form::stable);
  o += number("RAYS_PER_ITEM", rays_per_item);
  o += number("PREFETCH_RAYS", prefetch_rays);
  o += flag("CONTIGUOUS_WALK", contiguous_walk);
  o += define("OUTPUT_MASK", std::to_string(outputs.mask()));
  o += flag("NO_TIR", !tir_handling);
  o += number("TIR_POLICY", tir_policy);
  o += number("FRESNEL", fresnel);
  o += number("INDICES", indices);
  o += flag("PER_RAY_INTERFACE", per_ray_interface);
  for (const EffectInfo& row : effect_table_rows)
    o += flag(row.macro_name, (effect_mask(*this) & bit(row.id)) != 0);
  switch (precision) {
    case Precision::float_fast:
      // What -cl-fast-relaxed-math means by the specification, spelled out: Intel's CPU runtime
      // treats the option itself as more (it then folded the kernels' bit-pattern test for NaN
      // and Inf to false and passed invalid rays off as traced), the two options it stands for
      // it does not.
      o += " -DREFRACT_FAST -cl-finite-math-only -cl-unsafe-math-optimizations";
      break;
    case Precision::float32:
      break;
    case Precision::float_correct:
      o += " -cl-fp32-correctly-rounded-divide-sqrt";
      break;
    case Precision::mixed:
      o += " -DREFRACT_COMPUTE_DOUBLE";
      break;
    case Precision::float64:
      o += " -DREFRACT_COMPUTE_DOUBLE -DREFRACT_STORAGE_DOUBLE";
      break;
  }
  return o;
}

/// Rays per work-item when the caller leaves it to the library. On CPUs (PoCL leaves one-ray
/// kernels scalar) the fastest lane count measured side by side at 2^20 and 2^24 rays
/// (docs/benchmark.md, "Rays per work-item"): 16 lanes (one AVX-512 register of floats), but 8
/// for xyzw (its 16-lane transpose compiled to slower code) and 8 for the double tier (16 double
/// lanes are two registers per value, and it stores doubles too: r16 0.78x r8). The mixed tier
/// (double arithmetic, float storage) measured 1.2-1.4x faster at 16. Intel's CPU runtime
/// vectorises one-ray kernels across work-items itself and compiles the lane sets that branch on
/// their masks (the stable forms, Whitted's divisions) to slow code: there one ray per work-item,
/// 16 only for Heckbert's and the third formula's textbook forms, whose lane sets do not branch
/// (measured at 2^20 and 2^24, 1/4/8/16, float and double, planar and packed: the stable forms
/// 3.6-5.4x faster in float and 2.1-2.4x in double planar at 1 than at 16;
/// docs/results/intel-rays-per-item-2026-12-25/). Other devices: 4, not measured.
int automatic_rays_per_item(const DeviceInfo& device, Layout layout, Precision precision,
                            Method method, Form form) {
  if (!device.is_cpu) return 4;
  if (device.platform_name.find("Intel") != std::string::npos)
    return form == Form::textbook && method != Method::whitted ? 16 : 1;
  return layout == Layout::xyzw || precision == Precision::float64 ? 8 : 16;
}

/// Prefetch distance when TraceOptions::prefetch_rays is -1: on CPUs 64 rays (4 work-items of 16
/// rays, one line of each plane of planar float per work-item) for 16 rays per work-item and for
/// the double tier at 8 (its automatic width), none elsewhere. Measured side by side against none
/// and 96 at 2^16, 2^20 and 2^24 rays, planar and packed, float and double, 8 and 16 rays per
/// work-item (docs/benchmark.md, "Software prefetch"): at 2^24 0.77-0.88 of the time without for
/// float r16 and double r8, neutral for double r16, but 1.05-1.2 for float planar r8. Oclgrind (a
/// CPU device to OpenCL) interprets the kernels: nothing to prefetch for. Other devices: none
/// (not measured; a GPU hides memory latency with many more work-items in flight).
int automatic_prefetch_rays(const DeviceInfo& device, int rays_per_item, Precision precision) {
  if (!device.is_cpu || device.platform_name.find("Oclgrind") != std::string::npos) return 0;
  return rays_per_item == 16 || (rays_per_item == 8 && stores_double(precision)) ? 64 : 0;
}

/// The work split when TraceOptions::work_split is automatic: on PoCL's CPU device a contiguous
/// walk per work-item for the tiers that compute and store float (float-fast, float,
/// float-correct), where it was as fast or faster at every size and layout measured, and the
/// interleaved launch for mixed and double, where it was as fast or faster (docs/benchmark.md,
/// "Work split"). Elsewhere interleaved: not measured.
bool automatic_contiguous_walk(const DeviceInfo& device, Precision precision) {
  if (!device.is_cpu ||
      device.platform_name.find("Portable Computing Language") == std::string::npos)
    return false;
  return precision == Precision::float_fast || precision == Precision::float32 ||
         precision == Precision::float_correct;
}

}  // namespace refract
