// Tests of the effect analysis on the sample scenes (tests/data/scenes) and on scenes built in
// code: when TIR can and cannot happen, when dispersion matters, one against several interfaces,
// and how outputs, Fresnel and the TIR policy interact. Expected decisions follow from published
// indices (air 1.000277, water 1.3334, N-BK7 1.5168 at the d line) and the rules in
// include/refract/effects.hpp, never from the code under test.
#include "refract/effects.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <string>

namespace {

namespace fs = std::filesystem;
namespace mat = refract::materials;
using refract::effects::analyse;
using refract::effects::Effects;
using refract::effects::Explained;
using refract::scene::Builder;
using refract::scene::Scene;
using refract::scene::TirPolicy;
using testing::HasSubstr;

Scene load(const std::string& name) {
  const char* data = std::getenv("REFRACT_TEST_DATA");
  const fs::path dir =
      data ? fs::path(data) : fs::path(__FILE__).parent_path().parent_path() / "data";
  return refract::scene::parse_file(dir / "scenes" / name);
}

Explained analyse_file(const std::string& name) {
  return analyse(load(name));
}

// ---- TIR ----

TEST(EffectsTir, GlassSphereSeenFromBothSidesCanTotallyReflect) {
  const Explained x = analyse_file("glass_sphere.json");
  EXPECT_TRUE(x.effects.tir_handling);
  const std::string& why = x.reason("tir_handling");
  EXPECT_THAT(why, HasSubstr("leaving N-BK7 -> air"));
  // Critical angle from the published d-line indices: asin(1.000277 / 1.51680) = 41.26 deg.
  const double critical = std::asin(1.000277 / 1.51680) * 180 / std::numbers::pi;
  char text[16];
  std::snprintf(text, sizeof text, "%.4g", critical);
  EXPECT_THAT(why, HasSubstr(std::string("critical angle ") + text));
  EXPECT_THAT(why, HasSubstr("entering air -> N-BK7: never into a rarer medium"));
  EXPECT_EQ(x.effects.tir_policy, TirPolicy::zero);
}

TEST(EffectsTir, AirIntoWaterEnteringOnlyCannot) {
  const Explained x = analyse_file("air_water_entering.json");
  EXPECT_FALSE(x.effects.tir_handling);
  EXPECT_THAT(x.reason("tir_handling"), HasSubstr("entering only"));
  EXPECT_THAT(x.reason("tir_handling"), HasSubstr("at 587.56 nm"));
  EXPECT_THAT(x.reason("tir_policy"), HasSubstr("never applies"));
}

TEST(EffectsTir, WaterIntoAirLeavingOnlyCan) {
  const Scene s = Builder("pond from below")
                      .interface("surface", "air", "water")
                      .sides(Scene::Sides::leaving)
                      .output("transmitted")
                      .build();
  EXPECT_TRUE(analyse(s).effects.tir_handling);
}

TEST(EffectsTir, AirIntoGlassInsideOutCan) {
  // The same pair with outside and inside swapped: entering now goes glass -> air.
  const Scene s = Builder()
                      .interface("bubble", "N-BK7", "air")
                      .sides(Scene::Sides::entering)
                      .output("transmitted")
                      .build();
  EXPECT_TRUE(analyse(s).effects.tir_handling);
}

TEST(EffectsTir, DispersivePairWhoseOrderFlipsInTheRangeCan) {
  // oil n = 1.49 + 0.01/l^2: 1.5525 at 400 nm, above N-BK7 (1.5308 there); 1.5104 at 700 nm,
  // below N-BK7 (1.5131). Entering goes oil -> glass: from the denser side in the blue.
  const Explained x = analyse_file("dispersive_flip.json");
  EXPECT_TRUE(x.effects.tir_handling);
  EXPECT_THAT(x.reason("tir_handling"), HasSubstr("over 400-700 nm"));
  EXPECT_THAT(x.reason("tir_handling"), HasSubstr("2049 grid points"));
  // Between 660 and 700 nm the glass is denser everywhere (oil 1.5130 at 660 nm, N-BK7 1.5142):
  // no TIR. At 600 nm alone the oil is denser (1.5178 against 1.5163).
  Scene red = load("dispersive_flip.json");
  red.wavelength_nm = std::pair{660.0, 700.0};
  EXPECT_FALSE(analyse(red).effects.tir_handling);
  Scene orange = red;
  orange.wavelength_nm = std::pair{600.0, 600.0};
  EXPECT_TRUE(analyse(orange).effects.tir_handling);
  EXPECT_EQ(analyse(orange).effects.dispersion, refract::Dispersion::none);
}

TEST(EffectsTir, EqualIndicesOnBothSidesCannot) {
  const Scene s = Builder()
                      .material("a", 1.5)
                      .material("b", 1.5)
                      .interface("seam", "a", "b")
                      .output("transmitted")
                      .build();
  const Explained x = analyse(s);
  EXPECT_FALSE(x.effects.tir_handling);
  EXPECT_THAT(x.reason("tir_handling"), HasSubstr("eta = 1 exactly"));
}

TEST(EffectsTir, NearlyEqualIndicesKeepTheTirTest) {
  // 1.5 -> 1.5000001 never totally reflects in exact arithmetic, but float indices on a device
  // could give eta > 1 (the margin): the kernel must still test for TIR.
  const Scene s = Builder()
                      .material("a", 1.5)
                      .material("b", 1.5000001)
                      .interface("seam", "a", "b")
                      .sides(Scene::Sides::entering)
                      .output("transmitted")
                      .build();
  const Explained x = analyse(s);
  EXPECT_TRUE(x.effects.tir_handling);
  EXPECT_THAT(x.reason("tir_handling"), HasSubstr("rounding margin"));
  // A clear step up is safe.
  const Scene up = Builder()
                       .material("a", 1.5)
                       .material("b", 1.51)
                       .interface("seam", "a", "b")
                       .sides(Scene::Sides::entering)
                       .output("transmitted")
                       .build();
  EXPECT_FALSE(analyse(up).effects.tir_handling);
}

TEST(EffectsTir, OneInterfaceThatCanMakesTheSceneNeedIt) {
  // aquarium.json: air -> N-BK7 cannot, N-BK7 -> water can (1.5168 > 1.3334).
  const Explained x = analyse_file("aquarium.json");
  EXPECT_TRUE(x.effects.tir_handling);
  EXPECT_THAT(x.reason("tir_handling"), HasSubstr("interface 'back' entering N-BK7 -> water"));
  EXPECT_THAT(x.reason("tir_handling"),
              HasSubstr("interface 'front' entering air -> N-BK7: never"));
}

// ---- Dispersion ----

TEST(EffectsDispersion, OffWithoutWavelengthsEvenForDispersiveMaterials) {
  const Scene s = load("glass_sphere.json");
  const Explained x = analyse(s);
  EXPECT_EQ(x.effects.dispersion, refract::Dispersion::none);
  EXPECT_THAT(x.reason("dispersion"), HasSubstr("no wavelength"));
  EXPECT_THAT(x.reason("dispersion"), HasSubstr("587.56 nm"));
  EXPECT_EQ(refract::effects::fixed_wavelength_nm(s), 587.56);
}

TEST(EffectsDispersion, OffWhenEveryMaterialIsConstant) {
  const Explained x = analyse_file("constant_glass_visible.json");
  EXPECT_EQ(x.effects.dispersion, refract::Dispersion::none);
  EXPECT_THAT(x.reason("dispersion"), HasSubstr("constant index"));
  EXPECT_THAT(x.reason("dispersion"), HasSubstr("dispersion: table is not needed"));
  EXPECT_FALSE(x.effects.tir_handling);  // vacuum -> 1.5, entering only
}

TEST(EffectsDispersion, OnForADispersiveMaterialOverARange) {
  const Explained table = analyse_file("prism_table.json");
  EXPECT_EQ(table.effects.dispersion, refract::Dispersion::table);
  EXPECT_THAT(table.reason("dispersion"), HasSubstr("N-BK7"));
  const Explained formula = analyse_file("aquarium.json");
  EXPECT_EQ(formula.effects.dispersion, refract::Dispersion::formula);
  EXPECT_THAT(formula.reason("dispersion"), HasSubstr("the default"));
}

TEST(EffectsDispersion, AirAloneIsDispersive) {
  // Vacuum against air: the index of air varies (n - 1 from 2.83e-4 at 400 nm to 2.76e-4 at
  // 700 nm), so the rays' wavelengths matter even there.
  const Scene s = Builder()
                      .interface("edge", "vacuum", "air")
                      .sides(Scene::Sides::entering)
                      .wavelength_nm(400, 700)
                      .output("eta")
                      .build();
  const Explained x = analyse(s);
  EXPECT_EQ(x.effects.dispersion, refract::Dispersion::formula);
  EXPECT_FALSE(x.effects.tir_handling);  // 1 -> 1.00028 is a step up of 2.8e-4 > margin
}

// ---- Interfaces ----

TEST(EffectsInterfaces, PerRayIndicesOnlyWithSeveralInterfaces) {
  EXPECT_FALSE(analyse_file("glass_sphere.json").effects.per_ray_interfaces);
  const Explained x = analyse_file("aquarium.json");
  EXPECT_TRUE(x.effects.per_ray_interfaces);
  EXPECT_THAT(x.reason("per_ray_interfaces"), HasSubstr("2 interfaces"));
}

// ---- Outputs, Fresnel and the TIR policy ----

TEST(EffectsOutputs, OnlyTheListedOutputs) {
  const Effects e = analyse_file("air_water_entering.json").effects;
  EXPECT_TRUE(e.outputs.transmitted);
  EXPECT_TRUE(e.outputs.cos_theta_t);
  EXPECT_FALSE(e.outputs.reflected || e.outputs.status || e.outputs.reflectance ||
               e.outputs.reflectance_s || e.outputs.reflectance_p || e.outputs.eta);
  EXPECT_EQ(e.fresnel, refract::FresnelModel::none);
  EXPECT_FALSE(e.needs_reflected_direction());
}

TEST(EffectsOutputs, ReflectPolicyNeedsTheReflectedDirectionButNoFresnel) {
  const Explained x = analyse_file("sphere_tir_reflect.json");
  EXPECT_TRUE(x.effects.tir_handling);
  EXPECT_EQ(x.effects.tir_policy, TirPolicy::reflect);
  EXPECT_FALSE(x.effects.outputs.reflected);           // not an output ...
  EXPECT_TRUE(x.effects.needs_reflected_direction());  // ... but computed for TIR rays
  EXPECT_EQ(x.effects.fresnel, refract::FresnelModel::none);
  EXPECT_THAT(x.reason("reflected"), HasSubstr("tir: reflect"));
  EXPECT_THAT(x.reason("fresnel"), HasSubstr("R = 1 under TIR"));
}

TEST(EffectsOutputs, ReflectPolicyWithoutTirNeedsNothing) {
  const Scene s = Builder()
                      .interface("surface", "air", "water")
                      .sides(Scene::Sides::entering)
                      .output("transmitted")
                      .tir(TirPolicy::reflect)
                      .build();
  const Explained x = analyse(s);
  EXPECT_FALSE(x.effects.tir_handling);
  EXPECT_FALSE(x.effects.needs_reflected_direction());
  EXPECT_THAT(x.reason("reflected"), HasSubstr("never applies"));
}

TEST(EffectsOutputs, FlagPolicyTurnsOnTheStatusOnlyWhereTirCanHappen) {
  const Explained x = analyse_file("pond_schlick.json");  // air/water, both sides, tir: flag
  EXPECT_TRUE(x.effects.tir_handling);
  EXPECT_TRUE(x.effects.outputs.status);
  EXPECT_THAT(x.reason("status"), HasSubstr("tir: flag"));
  const Scene entering = Builder()
                             .interface("surface", "air", "water")
                             .sides(Scene::Sides::entering)
                             .output("transmitted")
                             .tir(TirPolicy::flag)
                             .build();
  EXPECT_FALSE(analyse(entering).effects.outputs.status);
}

TEST(EffectsFresnel, NoneSchlickOrExactAsAsked) {
  EXPECT_EQ(analyse_file("pond_schlick.json").effects.fresnel, refract::FresnelModel::schlick);
  const Explained exact = analyse_file("aquarium.json");  // reflectance, fresnel not given
  EXPECT_EQ(exact.effects.fresnel, refract::FresnelModel::exact);
  EXPECT_THAT(exact.reason("fresnel"), HasSubstr("default"));
  EXPECT_THAT(exact.reason("fresnel"), HasSubstr("reflectance 1"));  // TIR possible there

  Builder polarised;
  polarised.interface("w", "air", "N-BK7").output("reflectance_p");
  EXPECT_EQ(analyse(polarised.build()).effects.fresnel, refract::FresnelModel::exact);

  Builder unused;
  unused.interface("w", "air", "N-BK7")
      .output("transmitted")
      .fresnel(refract::scene::FresnelModel::schlick);
  const Explained none = analyse(unused.build());
  EXPECT_EQ(none.effects.fresnel, refract::FresnelModel::none);
  EXPECT_THAT(none.reason("fresnel"), HasSubstr("schlick is unused"));
}

TEST(EffectsReasons, OneReasonPerEffectInMemberOrder) {
  const Explained x = analyse_file("all_material_forms.json");
  std::vector<std::string> names;
  for (const auto& [name, why] : x.reasons) {
    names.push_back(name);
    EXPECT_FALSE(why.empty()) << name;
  }
  EXPECT_THAT(names, testing::ElementsAre("transmitted", "reflected", "status", "reflectance",
                                          "reflectance_s", "reflectance_p", "eta", "cos_theta_t",
                                          "transmittance", "transmittance_s", "transmittance_p",
                                          "stokes_reflected_s0", "stokes_reflected_s1",
                                          "stokes_reflected_s2", "stokes_reflected_s3",
                                          "stokes_transmitted_s0", "stokes_transmitted_s1",
                                          "stokes_transmitted_s2", "stokes_transmitted_s3",
                                          "tir_handling", "tir_policy", "fresnel", "dispersion",
                                          "per_ray_interfaces", "conductor", "absorption", "film",
                                          "effect_wavelength", "polarisation"));
  EXPECT_THROW((void)x.reason("colour"), refract::Error);
  // Every output is on; exact Fresnel for the s/p split; several interfaces; dispersive.
  const Effects& e = x.effects;
  EXPECT_TRUE(e.outputs.transmitted && e.outputs.reflected && e.outputs.status &&
              e.outputs.reflectance && e.outputs.reflectance_s && e.outputs.reflectance_p &&
              e.outputs.eta && e.outputs.cos_theta_t);
  EXPECT_EQ(e.fresnel, refract::FresnelModel::exact);
  EXPECT_TRUE(e.per_ray_interfaces);
  EXPECT_EQ(e.dispersion, refract::Dispersion::formula);
}

}  // namespace
