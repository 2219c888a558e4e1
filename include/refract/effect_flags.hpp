// refract: the effects table of <refract/effects.h> as C++: one row per effect, the members it
// gives effects::Effects, EffectInputs and KernelConfig, and the functions over it that replace
// copies and checks written per effect (which effects read the effect table, which need which,
// the per-ray inputs the effects read and the outputs only they compute).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "refract/effects.h"
#include "refract/outputs.hpp"

namespace refract {

/// One per effect of the table, in table order.
#define REFRACT_ENUMERATOR(name, NAME, TABLE, NEEDS, INPUTS, OUTPUTS, WHY) name,
enum class Effect { REFRACT_EFFECTS(REFRACT_ENUMERATOR) };
#undef REFRACT_ENUMERATOR
inline constexpr std::size_t effect_count = REFRACT_EFFECT_COUNT;

/// A row of the effects table.
struct EffectInfo {
  Effect id;
  std::string_view name;        ///< The structs' member, and the name `scene explain` prints.
  std::string_view macro_name;  ///< The build macro without its REFRACT_ prefix.
  bool reads_effect_table;      ///< Reads its interface's record of the effect table.
  std::uint32_t needs;          ///< Effects (bits) of which one must be on with it; 0: none.
  std::uint32_t inputs;         ///< Per-ray inputs (bits of Input) it reads.
  std::uint32_t outputs;        ///< Outputs (bits of Output) only it computes.
  std::string_view why;         ///< What a scene that has it asks for (messages).
};

/// The effects that read the effect table (kernels/effect_tables.cl), as a mask.
inline constexpr std::uint32_t effects_reading_table = REFRACT_EFFECTS_READING_TABLE;

namespace detail {
constexpr std::uint32_t needs_mask(std::uint32_t needs) {
  return needs == REFRACT_NEEDS_TABLE_READER ? effects_reading_table : needs;
}
}  // namespace detail

#define REFRACT_ROW(name, NAME, TABLE, NEEDS, INPUTS, OUTPUTS, WHY)                 \
  EffectInfo{Effect::name, #name,   #NAME, (TABLE) != 0, detail::needs_mask(NEEDS), \
             INPUTS,       OUTPUTS, WHY},
inline constexpr std::array<EffectInfo, effect_count> effect_table_rows = {
    REFRACT_EFFECTS(REFRACT_ROW)};
#undef REFRACT_ROW

constexpr std::uint32_t bit(Effect e) {
  return std::uint32_t{1} << static_cast<unsigned>(e);
}
constexpr std::uint32_t bit(Input i) {
  return std::uint32_t{1} << static_cast<unsigned>(i);
}
constexpr const EffectInfo& info(Effect e) {
  return effect_table_rows[static_cast<std::size_t>(e)];
}

/// The members of a struct that carries the effects (effects::Effects, EffectInputs,
/// KernelConfig): one bool per row, named as the row, in table order (include/refract/effects.h
/// says what each one does).
#define REFRACT_EFFECT_MEMBER(name, NAME, TABLE, NEEDS, INPUTS, OUTPUTS, WHY) bool name = false;
#define REFRACT_EFFECT_MEMBERS REFRACT_EFFECTS(REFRACT_EFFECT_MEMBER)

/// The effects `s` has on, as a mask (bit(Effect)).
template <class S>
constexpr std::uint32_t effect_mask(const S& s) {
  std::uint32_t m = 0;
#define REFRACT_BIT(name, NAME, TABLE, NEEDS, INPUTS, OUTPUTS, WHY) \
  if (s.name) m |= bit(Effect::name);
  REFRACT_EFFECTS(REFRACT_BIT)
#undef REFRACT_BIT
  return m;
}

/// Sets the effects of `to` from a mask (bit(Effect)).
template <class S>
constexpr void set_effects(S& to, std::uint32_t mask) {
#define REFRACT_SET(name, NAME, TABLE, NEEDS, INPUTS, OUTPUTS, WHY) \
  to.name = (mask & bit(Effect::name)) != 0;
  REFRACT_EFFECTS(REFRACT_SET)
#undef REFRACT_SET
}

/// Copies every effect of the table from one struct to another.
template <class To, class From>
constexpr void copy_effects(To& to, const From& from) {
  set_effects(to, effect_mask(from));
}

/// Whether a trace with these effects reads the effect table: the build then has effect_tables.cl
/// and effects.cl, and the trace needs EffectInputs::effect_table.
constexpr bool reads_effect_table(std::uint32_t effects) {
  return (effects & effects_reading_table) != 0;
}
template <class S>
constexpr bool reads_effect_table(const S& s) {
  return reads_effect_table(effect_mask(s));
}

/// The per-ray inputs the effects on read (the table's inputs column), as a mask (bit(Input)).
constexpr std::uint32_t effect_inputs(std::uint32_t effects) {
  std::uint32_t m = 0;
  for (const EffectInfo& row : effect_table_rows)
    if (effects & bit(row.id)) m |= row.inputs;
  return m;
}

/// The first effect on that reads `input`; nullptr if none does.
constexpr const EffectInfo* effect_reading(std::uint32_t effects, Input input) {
  for (const EffectInfo& row : effect_table_rows)
    if ((effects & bit(row.id)) && (row.inputs & bit(input))) return &row;
  return nullptr;
}

/// The effect without which `output` is not computed; nullptr where no effect of the table
/// computes it alone.
constexpr const EffectInfo* effect_computing(Output output) {
  for (const EffectInfo& row : effect_table_rows)
    if (row.outputs >> static_cast<unsigned>(output) & 1u) return &row;
  return nullptr;
}

/// "conductor, absorption or film": the names of the effects in a mask, for messages.
inline std::string effect_names(std::uint32_t effects) {
  std::string s;
  std::size_t left = 0;
  for (const EffectInfo& row : effect_table_rows) left += (effects & bit(row.id)) != 0;
  for (const EffectInfo& row : effect_table_rows)
    if (effects & bit(row.id)) {
      --left;
      s += std::string(row.name) + (left > 1 ? ", " : left == 1 ? " or " : "");
    }
  return s;
}

}  // namespace refract
