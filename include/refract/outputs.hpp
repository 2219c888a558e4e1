// refract: the per-ray outputs and inputs as C++ types, all derived from the one table in
// <refract/outputs.h> (which the kernels read too). Adding an output there adds it to every
// type here, to DeviceBatch and HostBatch, to the scene's output names and the CLI's files.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>
#include <type_traits>

#include "refract/export.hpp"
#include "refract/outputs.h"

namespace refract {

/// How a per-ray value is stored: a direction in the batch's layout, one value in the layout's
/// scalar type, one byte, or one int32 index.
enum class ElementKind { vector, scalar, byte, index };

#define REFRACT_ENUMERATOR(name, NAME, KIND, DEFAULT) name,
/// One per output of the table, in table order.
enum class Output { REFRACT_OUTPUTS(REFRACT_ENUMERATOR) };
/// One per per-ray input of the table, in table order.
enum class Input { REFRACT_INPUTS(REFRACT_ENUMERATOR) };
#undef REFRACT_ENUMERATOR

inline constexpr std::size_t output_count = REFRACT_OUTPUT_COUNT;
#define REFRACT_ONE(name, NAME, KIND, DEFAULT) +1
inline constexpr std::size_t input_count = 0 REFRACT_INPUTS(REFRACT_ONE);
#undef REFRACT_ONE

namespace detail {
inline constexpr ElementKind VECTOR = ElementKind::vector, SCALAR = ElementKind::scalar,
                             BYTE = ElementKind::byte, INDEX = ElementKind::index;
}  // namespace detail

/// A row of the table.
template <class Id>
struct ElementInfo {
  Id id;
  std::string_view name;  ///< As the API, scenes, the CLI (DIR/<name>.npy) and kernels spell it.
  std::string_view macro_name;  ///< The same in capitals, as build macros spell it.
  ElementKind kind;
  bool default_on;  ///< Written by a plain trace (T, R and the status).
};

#define REFRACT_ROW(name, NAME, KIND, DEFAULT) \
  ElementInfo<Output>{Output::name, #name, #NAME, detail::KIND, DEFAULT != 0},
inline constexpr std::array<ElementInfo<Output>, output_count> output_table = {
    REFRACT_OUTPUTS(REFRACT_ROW)};
#undef REFRACT_ROW
#define REFRACT_ROW(name, NAME, KIND, DEFAULT) \
  ElementInfo<Input>{Input::name, #name, #NAME, detail::KIND, DEFAULT != 0},
inline constexpr std::array<ElementInfo<Input>, input_count> input_table = {
    REFRACT_INPUTS(REFRACT_ROW)};
#undef REFRACT_ROW

constexpr const ElementInfo<Output>& info(Output o) {
  return output_table[static_cast<std::size_t>(o)];
}
constexpr const ElementInfo<Input>& info(Input i) {
  return input_table[static_cast<std::size_t>(i)];
}
constexpr std::string_view to_string(Output o) {
  return info(o).name;
}
constexpr std::string_view to_string(Input i) {
  return info(i).name;
}
REFRACT_ENGINE_API std::optional<Output> parse_output(std::string_view name);
/// "transmitted, reflected, ...": every output name, for messages.
REFRACT_ENGINE_API std::string_view output_names_list();

/// Calls f(Output) for every output, in table order.
template <class F>
constexpr void for_each_output(F&& f) {
  for (const auto& row : output_table) f(row.id);
}

// The body of PerOutput and PerInput: one member of type T per row of TABLE (named as the row),
// and access by the row's enumerator ID.
#define REFRACT_PER_ROW_MEMBER(name, NAME, KIND, DEFAULT) T name{};
#define REFRACT_PER_ROW_CASE(name, NAME, KIND, DEFAULT) \
  case Id::name:                                        \
    return &self->name;
#define REFRACT_PER_ROW_BODY(TABLE, ID)                                                  \
  TABLE(REFRACT_PER_ROW_MEMBER)                                                          \
  constexpr T& operator[](ID id) { return *member(this, id); }                           \
  constexpr const T& operator[](ID id) const { return *member(this, id); }               \
                                                                                         \
 private:                                                                                \
  using Id = ID;                                                                         \
  template <class Self>                                                                  \
  static constexpr std::conditional_t<std::is_const_v<Self>, const T*, T*> member(Self* self, \
                                                                                 Id id) { \
    switch (id) { TABLE(REFRACT_PER_ROW_CASE) }                                          \
    return nullptr; /* unreachable for valid enumerators */                              \
  }

/// A value per output, as named members (batch.transmitted, ...) and by Output.
template <class T>
struct PerOutput {
  REFRACT_PER_ROW_BODY(REFRACT_OUTPUTS, Output)
};

/// A value per per-ray input (incident, normal, wavelength, interface_index), likewise.
template <class T>
struct PerInput {
  REFRACT_PER_ROW_BODY(REFRACT_INPUTS, Input)
};

#undef REFRACT_PER_ROW_BODY
#undef REFRACT_PER_ROW_CASE
#undef REFRACT_PER_ROW_MEMBER

/// Which outputs a kernel computes and writes; outputs not asked for cost neither code nor bytes.
/// Members in table order, so Outputs{true, false, true} is T and the status; the default is a
/// plain trace's T, R and status.
struct REFRACT_ENGINE_API Outputs {
#define REFRACT_MEMBER(name, NAME, KIND, DEFAULT) bool name = DEFAULT != 0;
  REFRACT_OUTPUTS(REFRACT_MEMBER)
#undef REFRACT_MEMBER

  bool operator==(const Outputs&) const = default;
  bool has(Output o) const { return mask() >> static_cast<unsigned>(o) & 1u; }
  Outputs& set(Output o, bool on = true);
  bool any() const { return mask() != 0; }
  /// Some Stokes vector (stokes_reflected_* or stokes_transmitted_*): polarisation computes them.
  bool any_stokes() const {
    return stokes_reflected_s0 || stokes_reflected_s1 || stokes_reflected_s2 ||
           stokes_reflected_s3 || stokes_transmitted_s0 || stokes_transmitted_s1 ||
           stokes_transmitted_s2 || stokes_transmitted_s3;
  }
  std::size_t count() const;
  /// Bit o set for each output o written (REFRACT_OUTPUT_MASK of the kernels).
  std::uint32_t mask() const;
  static Outputs none();
  static Outputs all();
};

}  // namespace refract
