// Tests of the hard-case generators: every family exists, is deterministic, stores only values
// representable in its storage type, and has the properties it claims, checked with the exact
// reference (exact signs, exact cos^2 theta2) and with storage-type arithmetic.
#include "refract/hard_cases.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include "refract/exact.hpp"

namespace {

using refract::Status;
using refract::Vec3;
namespace hc = refract::hard_cases;
namespace exact = refract::exact;
using hc::Storage;

constexpr std::size_t kRays = 48;
constexpr std::uint64_t kSeed = 20240611;
constexpr Storage kStorages[] = {Storage::float32, Storage::float64};

const char* name(Storage s) {
  return s == Storage::float32 ? "float32" : "float64";
}

// Out of line: g++ 12.2 -O2 folds adjacent double -> float -> double round trips away (see
// src/core/hard_cases.cpp), which would make this check vacuous.
[[gnu::noinline]] bool representable(double x, Storage s) {
  if (s == Storage::float64 || std::isnan(x)) return true;
  return static_cast<double>(static_cast<float>(x)) == x;
}

bool same_bits(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}
bool same_bits(const Vec3<double>& a, const Vec3<double>& b) {
  return same_bits(a.x, b.x) && same_bits(a.y, b.y) && same_bits(a.z, b.z);
}

bool finite(const Vec3<double>& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

double len(const Vec3<double>& v) {
  const long double x = v.x, y = v.y, z = v.z;
  return static_cast<double>(std::sqrt(x * x + y * y + z * z));
}

const hc::Family& family(const std::vector<hc::Family>& all, const std::string& n) {
  for (const auto& f : all)
    if (f.name == n) return f;
  throw std::logic_error("no family " + n);
}

/// All families of one storage, built once per test binary run.
const std::vector<hc::Family>& families(Storage s) {
  static const std::vector<hc::Family> f32 = hc::all_families(kRays, kSeed, Storage::float32);
  static const std::vector<hc::Family> f64 = hc::all_families(kRays, kSeed, Storage::float64);
  return s == Storage::float32 ? f32 : f64;
}

/// Dot product in the storage type, every summation order, with and without fma.
template <class S>
bool dot_exact_in_storage(const Vec3<double>& i, const Vec3<double>& n, long double truth) {
  const std::array<S, 3> a{S(i.x), S(i.y), S(i.z)}, b{S(n.x), S(n.y), S(n.z)};
  const int orders[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (const auto& o : orders) {
    const S p0 = a[o[0]] * b[o[0]], p1 = a[o[1]] * b[o[1]], p2 = a[o[2]] * b[o[2]];
    const S results[] = {(p0 + p1) + p2, p0 + (p1 + p2),
                         std::fma(a[o[2]], b[o[2]], std::fma(a[o[1]], b[o[1]], p0)),
                         std::fma(a[o[2]], b[o[2]], p0 + p1)};
    for (const S r : results)
      if (static_cast<long double>(r) != truth) return false;
  }
  return true;
}

TEST(HardCases, NamesAndOrder) {
  const std::vector<std::string> expected = {
      "normal",        "grazing",         "critical",    "eta-near-1",      "thin-air",
      "extreme-ratio", "absurd-ratio",    "non-unit",    "leaving",         "subnormal",
      "invalid",       "grazing-rotated", "large-ratio", "subnormal-index", "scaled-incident",
      "non-unit-both", "huge-index"};
  EXPECT_EQ(hc::family_names(), expected);
  for (const Storage s : kStorages) {
    const auto& all = families(s);
    ASSERT_EQ(all.size(), expected.size());
    for (std::size_t k = 0; k < all.size(); ++k) EXPECT_EQ(all[k].name, expected[k]);
  }
  try {
    hc::make_family("no-such-family", 4, 1, Storage::float32);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("no-such-family"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("grazing"), std::string::npos);
  }
  EXPECT_THROW(hc::make_family("grazing", 0, 1, Storage::float32), std::invalid_argument);
}

TEST(HardCases, EveryFamilyNonEmptyWithUniqueLabels) {
  for (const Storage s : kStorages) {
    std::set<std::string> labels;
    for (const hc::Family& f : families(s)) {
      EXPECT_FALSE(f.description.empty()) << f.name;
      ASSERT_FALSE(f.batches.empty()) << f.name;
      EXPECT_EQ(f.ray_count(), f.batches.size() * kRays) << f.name;
      for (const hc::Batch& b : f.batches) {
        EXPECT_EQ(b.incident.size(), kRays) << b.label;
        EXPECT_EQ(b.normal.size(), kRays) << b.label;
        EXPECT_EQ(b.label.rfind(f.name + ": ", 0), 0u) << b.label;
        EXPECT_TRUE(labels.insert(b.label).second) << "duplicate label " << b.label;
        EXPECT_GT(b.eta1, 0);
        EXPECT_GT(b.eta2, 0);
      }
    }
  }
}

TEST(HardCases, DeterministicForASeed) {
  for (const Storage s : kStorages) {
    for (const std::string& n : hc::family_names()) {
      const hc::Family a = hc::make_family(n, 16, 99, s), b = hc::make_family(n, 16, 99, s);
      const hc::Family c = hc::make_family(n, 16, 100, s);
      ASSERT_EQ(a.batches.size(), b.batches.size());
      bool any_difference = false;
      for (std::size_t k = 0; k < a.batches.size(); ++k) {
        EXPECT_EQ(a.batches[k].label, b.batches[k].label);
        EXPECT_TRUE(same_bits(a.batches[k].eta1, b.batches[k].eta1));
        for (std::size_t r = 0; r < 16; ++r) {
          EXPECT_TRUE(same_bits(a.batches[k].incident[r], b.batches[k].incident[r])) << n;
          EXPECT_TRUE(same_bits(a.batches[k].normal[r], b.batches[k].normal[r])) << n;
          any_difference |= !same_bits(a.batches[k].incident[r], c.batches[k].incident[r]) ||
                            !same_bits(a.batches[k].normal[r], c.batches[k].normal[r]);
        }
      }
      EXPECT_TRUE(any_difference) << n << " ignores its seed";
      // Each family is the same whether made alone or with all the others.
      const hc::Family& in_all = family(families(s), n);
      const hc::Family alone = hc::make_family(n, kRays, kSeed, s);
      for (std::size_t k = 0; k < alone.batches.size(); ++k)
        for (std::size_t r = 0; r < kRays; ++r)
          EXPECT_TRUE(same_bits(alone.batches[k].incident[r], in_all.batches[k].incident[r])) << n;
    }
  }
}

TEST(HardCases, ValuesRepresentableInStorage) {
  int rejected_by_float = 0;
  for (const Storage s : kStorages) {
    for (const hc::Family& f : families(s)) {
      for (const hc::Batch& b : f.batches) {
        EXPECT_TRUE(representable(b.eta1, s) && representable(b.eta2, s)) << b.label;
        for (std::size_t r = 0; r < b.incident.size(); ++r) {
          for (const double x : {b.incident[r].x, b.incident[r].y, b.incident[r].z, b.normal[r].x,
                                 b.normal[r].y, b.normal[r].z}) {
            EXPECT_TRUE(representable(x, s)) << b.label << " ray " << r << " value " << x;
            if (s == Storage::float64 && !representable(x, Storage::float32)) ++rejected_by_float;
          }
        }
      }
    }
  }
  // The double families really use double precision (not float values widened).
  EXPECT_GT(rejected_by_float, 1000);
}

TEST(HardCases, UnitVectorsWhereClaimed) {
  for (const Storage s : kStorages) {
    const double u = hc::unit_roundoff(s);
    for (const hc::Family& f : families(s)) {
      for (const hc::Batch& b : f.batches) {
        for (std::size_t r = 0; r < b.incident.size(); ++r) {
          const Vec3<double>&i = b.incident[r], &n = b.normal[r];
          if (!finite(i) || !finite(n) || len(i) == 0 || len(n) == 0) continue;  // "invalid"
          if (f.unit_normal) {
            EXPECT_LE(std::fabs(len(n) - 1), 4 * u) << b.label << " ray " << r;
          }
          if (f.unit_incident) {
            EXPECT_LE(std::fabs(len(i) - 1), 4 * u) << b.label << " ray " << r;
          }
        }
      }
    }
  }
}

TEST(HardCases, NormalIncidence) {
  for (const Storage s : kStorages) {
    const hc::Family& f = family(families(s), "normal");
    int exact_minus = 0, exact_plus = 0, near = 0, axis = 0;
    for (const hc::Batch& b : f.batches) {
      for (std::size_t r = 0; r < b.incident.size(); ++r) {
        const Vec3<double>&i = b.incident[r], &n = b.normal[r];
        if (i == -n) ++exact_minus;
        if (i == n) ++exact_plus;
        if (std::fabs(n.x) == 1 || std::fabs(n.y) == 1 || std::fabs(n.z) == 1) ++axis;
        const exact::Refraction ex = exact::refract(i, n, b.eta1, b.eta2);
        const double sin_theta1 = std::sqrt(1 - double(ex.cos_theta_i * ex.cos_theta_i));
        EXPECT_LE(sin_theta1, 1.001e-3) << b.label;
        if (i != -n && i != n) ++near;
        EXPECT_EQ(ex.status, Status::refracted) << b.label;
      }
    }
    EXPECT_GT(exact_minus, 50) << name(s);
    EXPECT_GT(exact_plus, 10) << name(s);
    EXPECT_GT(near, 50) << name(s);
    EXPECT_GE(axis, 6 * 4) << name(s);
  }
}

TEST(HardCases, GrazingReachesZeroAndSubnormalWithExactDotProducts) {
  for (const Storage s : kStorages) {
    const hc::Family& f = family(families(s), "grazing");
    const double min_normal = s == Storage::float32 ? double(std::numeric_limits<float>::min())
                                                    : std::numeric_limits<double>::min();
    int zero = 0, subnormal = 0, leaving = 0, both_status = 0;
    double largest = 0;
    for (const hc::Batch& b : f.batches) {
      const bool exact_dot = b.label.find("exact dot") != std::string::npos;
      const auto ex = exact::refract_all(b.incident, b.normal, b.eta1, b.eta2);
      std::set<Status> statuses;
      for (std::size_t r = 0; r < b.incident.size(); ++r) {
        const Vec3<double>&i = b.incident[r], &n = b.normal[r];
        const long double c1 = static_cast<long double>(ex[r].cos_theta_i);
        largest = std::max<double>(largest, double(c1));
        EXPECT_LE(c1, 0.1001L) << b.label;
        if (exact::dot_sign(i, n) == 0) ++zero;
        if (exact::dot_sign(i, n) > 0) ++leaving;
        statuses.insert(ex[r].status);
        if (!exact_dot) continue;
        const long double d = static_cast<long double>(dot(i.as<__float128>(), n.as<__float128>()));
        if (d != 0 && std::fabs(d) < min_normal) ++subnormal;
        // The claim that lets kernels see the intended c1: I·N is exact in the storage type.
        const bool ok = s == Storage::float32 ? dot_exact_in_storage<float>(i, n, d)
                                              : dot_exact_in_storage<double>(i, n, d);
        EXPECT_TRUE(ok) << b.label << " ray " << r;
      }
      if (b.label.find("c1 = 0") != std::string::npos) {
        for (std::size_t r = 0; r < b.incident.size(); ++r)
          EXPECT_EQ(exact::dot_sign(b.incident[r], b.normal[r]), 0) << b.label;
      }
      if (statuses.size() > 1) ++both_status;
    }
    EXPECT_GE(zero, 4 * int(kRays)) << name(s);
    EXPECT_GT(subnormal, 4) << name(s);
    EXPECT_GT(leaving, 50) << name(s);
    EXPECT_GT(largest, 0.09) << name(s);
    EXPECT_GT(both_status, 0) << name(s);
  }
}

TEST(HardCases, CriticalHasBothSignsOfCos2UpToAFewUlp) {
  for (const Storage s : kStorages) {
    const double u = hc::unit_roundoff(s);
    const hc::Family& f = family(families(s), "critical");
    for (const hc::Batch& b : f.batches) {
      EXPECT_EQ(std::min(b.eta1, b.eta2), 1.0) << b.label;
      EXPECT_GE(std::max(b.eta1, b.eta2), hc::round_to(s, 1.333)) << b.label;
      int positive = 0, negative = 0, tiny_positive = 0, tiny_negative = 0, leaving = 0;
      for (const auto& ex : exact::refract_all(b.incident, b.normal, b.eta1, b.eta2)) {
        EXPECT_LE(std::fabs(ex.cos2_theta_t), 1.1e-2) << b.label;
        positive += ex.cos2_theta_t > 0;
        negative += ex.cos2_theta_t < 0;
        tiny_positive += ex.cos2_theta_t > 0 && ex.cos2_theta_t <= 64 * u;
        tiny_negative += ex.cos2_theta_t < 0 && ex.cos2_theta_t >= -64 * u;
        leaving += ex.leaving;
        // Exact sign and exact status agree.
        EXPECT_EQ(ex.status == Status::total_internal_reflection, ex.cos2_theta_t < 0);
        // Rays go from the dense side.
        EXPECT_GT(ex.eta, 1.3);
      }
      EXPECT_GT(positive, 10) << b.label;
      EXPECT_GT(negative, 10) << b.label;
      EXPECT_GT(tiny_positive, 0) << b.label;
      EXPECT_GT(tiny_negative, 0) << b.label;
      EXPECT_TRUE(leaving == 0 || leaving == int(kRays)) << b.label;
    }
  }
}

TEST(HardCases, EtaNearOneAndThinAir) {
  for (const Storage s : kStorages) {
    bool equal = false, step4_up = false, step4_down = false, step7_up = false, step7_down = false;
    for (const hc::Batch& b : family(families(s), "eta-near-1").batches) {
      const double rel = b.eta2 / b.eta1 - 1;
      equal |= b.eta1 == b.eta2;
      step4_up |= rel > 0.5e-4 && rel < 2e-4;
      step4_down |= -rel > 0.5e-4 && -rel < 2e-4;
      step7_up |= rel > 0.5e-7 && rel < 2e-7;
      step7_down |= -rel > 0.5e-7 && -rel < 2e-7;
      EXPECT_LT(std::fabs(rel), 2e-4) << b.label;
    }
    EXPECT_TRUE(equal && step4_up && step4_down && step7_up && step7_down) << name(s);

    bool small_step_both_ways[2] = {false, false};
    for (const hc::Batch& b : family(families(s), "thin-air").batches) {
      EXPECT_GE(std::min(b.eta1, b.eta2), 1.0) << b.label;
      EXPECT_LT(std::max(b.eta1, b.eta2), 1.0004) << b.label;
      const double step = b.eta1 - b.eta2;
      if (std::fabs(step) > 1e-5 && std::fabs(step) < 3e-5 && b.eta1 > 1.0002)
        small_step_both_ways[step > 0] = true;
      // Both TIR and refraction occur (rare -> dense never reflects totally).
      int tir = 0;
      for (const auto& ex : exact::refract_all(b.incident, b.normal, b.eta1, b.eta2))
        tir += ex.status == Status::total_internal_reflection;
      EXPECT_GT(tir, 0) << b.label;
    }
    EXPECT_TRUE(small_step_both_ways[0] && small_step_both_ways[1]) << name(s);
  }
}

TEST(HardCases, ExtremeAndAbsurdRatios) {
  for (const Storage s : kStorages) {
    double lo = 1, hi = 1;
    for (const hc::Batch& b : family(families(s), "extreme-ratio").batches) {
      const double ratio = b.eta1 / b.eta2;
      lo = std::min(lo, ratio);
      hi = std::max(hi, ratio);
      EXPECT_GE(ratio, 0.2499) << b.label;
      EXPECT_LE(ratio, 4.0001) << b.label;
    }
    EXPECT_LE(lo, 0.2501) << name(s);
    EXPECT_GE(hi, 3.999) << name(s);

    bool tiny = false, huge = false;
    int refracted_at_huge_eta = 0;
    for (const hc::Batch& b : family(families(s), "absurd-ratio").batches) {
      const double ratio = b.eta1 / b.eta2;
      tiny |= std::fabs(ratio / 1e-20 - 1) < 1e-6;
      huge |= std::fabs(ratio / 1e20 - 1) < 1e-6;
      for (const auto& ex : exact::refract_all(b.incident, b.normal, b.eta1, b.eta2))
        refracted_at_huge_eta += ex.status == Status::refracted && ex.eta > 1e19;
    }
    EXPECT_TRUE(tiny && huge) << name(s);
    EXPECT_GT(refracted_at_huge_eta, 10) << name(s);
    // The largest finite value against 1, both ways (1/ratio subnormal).
    const double max = s == Storage::float32 ? double(std::numeric_limits<float>::max())
                                             : std::numeric_limits<double>::max();
    int against_one = 0;
    for (const hc::Batch& b : family(families(s), "absurd-ratio").batches)
      against_one += (b.eta1 == max && b.eta2 == 1) + (b.eta1 == 1 && b.eta2 == max);
    EXPECT_EQ(against_one, 2) << name(s);
  }
}

TEST(HardCases, NonUnitIncidentVectors) {
  for (const Storage s : kStorages) {
    const hc::Family& f = family(families(s), "non-unit");
    EXPECT_FALSE(f.unit_incident);
    double shortest = 1, longest = 1;
    int not_power_of_two = 0;
    for (const hc::Batch& b : f.batches) {
      for (const Vec3<double>& i : b.incident) {
        const double l = len(i);
        shortest = std::min(shortest, l);
        longest = std::max(longest, l);
        int e = 0;
        const double m = std::frexp(l, &e);  // l = m 2^e, m in [0.5, 1)
        if (std::fabs(m - 0.5) > 1e-3 && std::fabs(m - 1) > 1e-3) ++not_power_of_two;
      }
    }
    EXPECT_LE(shortest, 0x1p-59) << name(s);
    EXPECT_GE(longest, 0x1p59) << name(s);
    EXPECT_GT(not_power_of_two, 30) << name(s);
  }
}

TEST(HardCases, LeavingRaysComeFromMediumTwo) {
  for (const Storage s : kStorages) {
    int tir = 0, refracted = 0;
    for (const hc::Batch& b : family(families(s), "leaving").batches) {
      for (std::size_t r = 0; r < b.incident.size(); ++r) {
        EXPECT_GT(exact::dot_sign(b.incident[r], b.normal[r]), 0) << b.label << " ray " << r;
        const auto ex = exact::refract(b.incident[r], b.normal[r], b.eta1, b.eta2);
        tir += ex.status == Status::total_internal_reflection;
        refracted += ex.status == Status::refracted;
      }
    }
    EXPECT_GT(tir, 20) << name(s);
    EXPECT_GT(refracted, 20) << name(s);
  }
}

TEST(HardCases, SubnormalComponents) {
  for (const Storage s : kStorages) {
    const double min_normal = s == Storage::float32 ? double(std::numeric_limits<float>::min())
                                                    : std::numeric_limits<double>::min();
    auto subnormals = [&](const Vec3<double>& v) {
      int n = 0;
      for (const double x : {v.x, v.y, v.z}) n += x != 0 && std::fabs(x) < min_normal;
      return n;
    };
    const hc::Family& f = family(families(s), "subnormal");
    ASSERT_EQ(f.batches.size(), 4u);
    int in_n = 0, in_i = 0, two_in_one = 0, dot_subnormal = 0;
    for (std::size_t k = 0; k < f.batches.size(); ++k) {
      const hc::Batch& b = f.batches[k];
      for (std::size_t r = 0; r < b.incident.size(); ++r) {
        const int sn = subnormals(b.normal[r]), si = subnormals(b.incident[r]);
        in_n += sn > 0;
        in_i += si > 0;
        two_in_one += sn == 2 || si == 2;
        if (k == 0) {
          EXPECT_GT(sn, 0) << b.label;
        } else if (k == 1) {
          EXPECT_GT(si, 0) << b.label;
        } else if (k == 2) {
          EXPECT_TRUE(sn > 0 && si > 0) << b.label;
        }
        if (k == 3) {
          const long double d = static_cast<long double>(
              dot(b.incident[r].as<__float128>(), b.normal[r].as<__float128>()));
          EXPECT_TRUE(d != 0 && std::fabs(d) < min_normal) << b.label;
          dot_subnormal += 1;
        }
        EXPECT_NE(exact::refract(b.incident[r], b.normal[r], b.eta1, b.eta2).status,
                  Status::invalid_input);
      }
    }
    EXPECT_GT(in_n, 0);
    EXPECT_GT(in_i, 0);
    EXPECT_GT(two_in_one, 0);
    EXPECT_EQ(dot_subnormal, int(kRays));
  }
}

TEST(HardCases, InvalidInputsCoverEveryKind) {
  for (const Storage s : kStorages) {
    const hc::Family& f = family(families(s), "invalid");
    struct Seen {
      bool nan = false, pos_inf = false, neg_inf = false, zero = false, negative_zero = false;
      void add(const Vec3<double>& v) {
        for (const double x : {v.x, v.y, v.z}) {
          nan |= std::isnan(x);
          pos_inf |= x == std::numeric_limits<double>::infinity();
          neg_inf |= x == -std::numeric_limits<double>::infinity();
        }
        zero |= v.x == 0 && v.y == 0 && v.z == 0;
        negative_zero |= v.x == 0 && v.y == 0 && v.z == 0 && std::signbit(v.x);
      }
      bool all() const { return nan && pos_inf && neg_inf && zero && negative_zero; }
    } in_i, in_n;
    for (const hc::Batch& b : f.batches) {
      for (std::size_t r = 0; r < b.incident.size(); ++r) {
        EXPECT_EQ(exact::refract(b.incident[r], b.normal[r], b.eta1, b.eta2).status,
                  Status::invalid_input)
            << b.label << " ray " << r;
        in_i.add(b.incident[r]);
        in_n.add(b.normal[r]);
      }
    }
    EXPECT_TRUE(in_i.all()) << name(s);
    EXPECT_TRUE(in_n.all()) << name(s);
  }
  // Small batches still get every kind of defect.
  const hc::Family small = hc::make_family("invalid", 5, 1, Storage::float32);
  bool nan_in_n = false;
  for (const hc::Batch& b : small.batches)
    for (const Vec3<double>& n : b.normal)
      nan_in_n |= std::isnan(n.x) || std::isnan(n.y) || std::isnan(n.z);
  EXPECT_TRUE(nan_in_n);
}

TEST(HardCases, StandardWorkload) {
  for (const Storage s : kStorages) {
    const hc::Family f = hc::standard_workload(1000, 5, s);
    ASSERT_EQ(f.batches.size(), 1u);
    const hc::Batch& b = f.batches[0];
    EXPECT_EQ(b.eta1, 1.0);
    EXPECT_EQ(b.eta2, 1.5);
    ASSERT_EQ(b.incident.size(), 1000u);
    const double u = hc::unit_roundoff(s);
    Vec3<double> mean_n{};
    for (std::size_t r = 0; r < 1000; ++r) {
      EXPECT_LT(exact::dot_sign(b.incident[r], b.normal[r]), 0);
      EXPECT_LE(std::fabs(len(b.incident[r]) - 1), 4 * u);
      EXPECT_LE(std::fabs(len(b.normal[r]) - 1), 4 * u);
      mean_n = mean_n + b.normal[r] / 1000.0;
    }
    EXPECT_LT(len(mean_n), 0.1) << "normals should be spread over the sphere";
    const hc::Family again = hc::standard_workload(1000, 5, s);
    EXPECT_TRUE(same_bits(again.batches[0].incident[999], b.incident[999]));
  }
}

// ---- The families at the edges (grazing-rotated, large-ratio, subnormal-index, ...) ----

double min_normal(Storage s) {
  return s == Storage::float32 ? double(std::numeric_limits<float>::min())
                               : std::numeric_limits<double>::min();
}

bool contains(const std::string& label, const char* what) {
  return label.find(what) != std::string::npos;
}

/// Whether the storage type's I·N, in the written order (x, y, z) without or with fma, has a
/// sign other than the exact one (0 counts as a sign).
template <class S>
bool storage_sign_wrong(const Vec3<double>& i, const Vec3<double>& n, int exact_sign) {
  const S plain = (S(i.x) * S(n.x) + S(i.y) * S(n.y)) + S(i.z) * S(n.z);
  const S fused = std::fma(S(i.z), S(n.z), std::fma(S(i.y), S(n.y), S(i.x) * S(n.x)));
  const auto sign = [](S v) { return (v > 0) - (v < 0); };
  return sign(plain) != exact_sign || sign(fused) != exact_sign;
}

bool storage_sign_wrong(Storage s, const Vec3<double>& i, const Vec3<double>& n, int exact_sign) {
  return s == Storage::float32 ? storage_sign_wrong<float>(i, n, exact_sign)
                               : storage_sign_wrong<double>(i, n, exact_sign);
}

double min_component(const Vec3<double>& v) {
  return std::min({std::fabs(v.x), std::fabs(v.y), std::fabs(v.z)});
}

TEST(HardCases, GrazingRotatedReachesEveryLevelOnBothSides) {
  for (const Storage s : kStorages) {
    const double u = hc::unit_roundoff(s);
    const int deepest = s == Storage::float32 ? 50 : 110;
    const hc::Family& f = family(families(s), "grazing-rotated");
    EXPECT_TRUE(f.unit_incident && f.unit_normal);
    ASSERT_EQ(f.batches.size(), 10u);
    std::set<int> cone_binades;
    double cone_min = 1, cone_max = 0, rounded_min = 1;
    int cone_sides[2] = {0, 0}, rounded_sides_below_u[2] = {0, 0}, zero_rays = 0;
    int storage_wrong = 0, zero_seen_nonzero = 0, equal_batches = 0;
    for (const hc::Batch& b : f.batches) {
      const bool cone = contains(b.label, "exactly, normals on cones");
      const bool zero = contains(b.label, "c1 = 0 exactly");
      const bool rounded = contains(b.label, "intended");
      const bool equal = contains(b.label, "equal indices");
      equal_batches += equal;
      EXPECT_TRUE(cone || zero || rounded || equal) << b.label;
      const auto ex = exact::refract_all(b.incident, b.normal, b.eta1, b.eta2);
      for (std::size_t r = 0; r < b.incident.size(); ++r) {
        const Vec3<double>&i = b.incident[r], &n = b.normal[r];
        if (equal && r == 0) continue;  // the axis-aligned literal, checked below
        EXPECT_GE(min_component(n), 0.124) << b.label << " ray " << r << ": N near an axis";
        EXPECT_LE(double(ex[r].cos_theta_i), 0.126) << b.label << " ray " << r;
        const int sign = exact::dot_sign(i, n);
        const double c1 = double(ex[r].cos_theta_i);
        storage_wrong += storage_sign_wrong(s, i, n, sign);
        if (cone) {
          ASSERT_NE(sign, 0) << b.label;
          ++cone_sides[sign > 0];
          cone_min = std::min(cone_min, c1);
          cone_max = std::max(cone_max, c1);
          int e = 0;
          std::frexp(c1, &e);
          cone_binades.insert(e);
        }
        if (zero) {
          EXPECT_EQ(sign, 0) << b.label << " ray " << r;
          EXPECT_GT(min_component(i), 0) << b.label << " ray " << r << ": a zero component in I";
          ++zero_rays;
          zero_seen_nonzero += storage_sign_wrong(s, i, n, 0);
        }
        if (rounded) {
          rounded_min = std::min(rounded_min, c1);
          if (c1 < u && sign != 0) ++rounded_sides_below_u[sign > 0];
        }
      }
    }
    std::printf(
        "[          ] grazing-rotated %s: cone c1 %.3g .. %.3g in %zu binades, sides %d/%d; "
        "rounded c1 min %.3g, below u %d/%d; zero rays %d (storage dot != 0 in %d); storage "
        "sign wrong %d\n",
        name(s), cone_min, cone_max, cone_binades.size(), cone_sides[0], cone_sides[1], rounded_min,
        rounded_sides_below_u[0], rounded_sides_below_u[1], zero_rays, zero_seen_nonzero,
        storage_wrong);
    EXPECT_EQ(equal_batches, 1) << name(s);
    // Exact levels 2^-k on the cones: k = 4 .. deepest, a binade (almost) each, both sides.
    EXPECT_LE(cone_min, std::ldexp(1.0, 1 - deepest)) << name(s);
    EXPECT_GE(cone_max, 0x1p-5) << name(s);
    EXPECT_GE(cone_binades.size(), 40u) << name(s);
    EXPECT_GE(cone_sides[0], 50) << name(s);
    EXPECT_GE(cone_sides[1], 50) << name(s);
    // Rounded rays: below u the exact side of the stored pair falls either way.
    EXPECT_LT(rounded_min, u / 8) << name(s);
    EXPECT_GE(rounded_sides_below_u[0], 10) << name(s);
    EXPECT_GE(rounded_sides_below_u[1], 10) << name(s);
    // The point of the family: storage-type dot products get the side wrong, zero included.
    EXPECT_GE(zero_rays, 3 * int(kRays)) << name(s);
    EXPECT_GE(zero_seen_nonzero, zero_rays / 2) << name(s);
    EXPECT_GE(storage_wrong, 150) << name(s);
  }
}

TEST(HardCases, GrazingRotatedHoldsTheReportedRays) {
  for (const Storage s : kStorages) {
    const hc::Family& f = family(families(s), "grazing-rotated");
    bool whitted = false, float_ray = false;
    for (const hc::Batch& b : f.batches) {
      const Vec3<double>&i = b.incident[0], &n = b.normal[0];
      if (contains(b.label, "equal indices")) {
        EXPECT_EQ(b.eta1, 1.5);
        EXPECT_EQ(b.eta2, 1.5);
        whitted = i == Vec3<double>{1, 0, 0} && std::signbit(i.y) && n == Vec3<double>{0, 0, 1};
        EXPECT_EQ(exact::refract(i, n, b.eta1, b.eta2).status, Status::refracted);
      }
      if (i == Vec3<double>{-0x1.ee5e82p-2, 0x1.b210bap-2, 0x1.885a48p-1} &&
          n == Vec3<double>{0x1.c04954p-1, 0x1.01751ep-2, 0x1.a66e96p-2}) {
        float_ray = true;
        EXPECT_EQ(b.eta1, 1.0);
        EXPECT_EQ(b.eta2, 1.5);
        const exact::Refraction ex = exact::refract(i, n, b.eta1, b.eta2);
        EXPECT_TRUE(ex.leaving);
        EXPECT_EQ(ex.status, Status::total_internal_reflection);
        EXPECT_NEAR(double(ex.cos_theta_i), 2.45e-9, 0.01e-9);
        EXPECT_TRUE(storage_sign_wrong<float>(i, n, 1));  // float's dot gives 0
      }
    }
    EXPECT_TRUE(whitted) << name(s);
    EXPECT_EQ(float_ray, s == Storage::float32) << name(s);
  }
}

TEST(HardCases, LargeRatioCoversEveryRatioBothSidesAndTheCriticalAngle) {
  const std::set<double> ratios = {4, 10, 16, 256, 1000, 1e4, 0x1p16, 0x1p20};
  for (const Storage s : kStorages) {
    const double u = hc::unit_roundoff(s), band = 64 * u;
    const hc::Family& f = family(families(s), "large-ratio");
    std::set<std::pair<double, bool>> seen;  // (ratio, dense medium is medium 1)
    bool literal = false;
    int cos2_few_hundred_u = 0, cos2_batches = 0;
    for (const hc::Batch& b : f.batches) {
      const double ratio = std::max(b.eta1, b.eta2) / std::min(b.eta1, b.eta2);
      EXPECT_EQ(std::min(b.eta1, b.eta2), 1.0) << b.label;
      EXPECT_EQ(ratios.count(ratio), 1u) << b.label;
      seen.insert({ratio, b.eta1 > b.eta2});
      const bool dense = contains(b.label, "dense side");
      const auto ex = exact::refract_all(b.incident, b.normal, b.eta1, b.eta2);
      int positive = 0, negative = 0, in_band = 0, theta_small = 0, theta_large = 0;
      for (std::size_t r = 0; r < ex.size(); ++r) {
        // The dense side is medium 1 when eta1 > eta2 (rays entering, I·N < 0).
        const bool from_medium_1 = !ex[r].leaving;
        EXPECT_EQ(from_medium_1 == (b.eta1 > b.eta2), dense) << b.label << " ray " << r;
        EXPECT_NEAR(ex[r].eta, dense ? ratio : 1 / ratio, 1e-12 * ratio) << b.label;
        const double cos2 = ex[r].cos2_theta_t;
        positive += cos2 > band && cos2 <= 1.1e-2;
        negative += cos2 < -band && cos2 >= -1.1e-2;
        in_band += std::fabs(cos2) <= band;
        theta_small += cos2 > 0.75;              // theta2 < 30 deg
        theta_large += cos2 > 0 && cos2 < 0.25;  // theta2 > 60 deg
        if (!dense) {
          EXPECT_EQ(ex[r].status, Status::refracted) << b.label;
        }
      }
      if (contains(b.label, "theta2 over")) {
        EXPECT_GE(theta_small, int(kRays) / 8) << b.label;
        EXPECT_GE(theta_large, int(kRays) / 8) << b.label;
      }
      if (contains(b.label, "critical")) {
        EXPECT_GE(positive, int(kRays) / 8) << b.label;
        EXPECT_GE(negative, int(kRays) / 8) << b.label;
        EXPECT_GE(in_band, int(kRays) / 4) << b.label;
      }
      if (contains(b.label, "150 .. 600 u")) {
        EXPECT_EQ(ratio, 10) << b.label;
        ++cos2_batches;
        for (const auto& e : ex)
          cos2_few_hundred_u += e.cos2_theta_t >= 100 * u && e.cos2_theta_t <= 800 * u;
      }
      if (b.incident[0] == Vec3<double>{0x1.ea898ep-1, -0x1.24133cp-2, -0x1.b943d8p-6} &&
          b.normal[0] == Vec3<double>{0x1.ea8906p-1, -0x1.2427f6p-2, -0x1.adc0acp-6}) {
        literal = true;
        EXPECT_EQ(b.eta1, 1.0);
        EXPECT_EQ(b.eta2, 1000.0);
        EXPECT_TRUE(ex[0].leaving);
        EXPECT_EQ(ex[0].status, Status::refracted);
        EXPECT_NEAR(double(ex[0].cos_theta_t), std::sqrt(0.5), 1e-3);  // theta2 = 45 deg
      }
    }
    EXPECT_EQ(seen.size(), 2 * ratios.size()) << name(s);
    EXPECT_EQ(literal, s == Storage::float32) << name(s);
    EXPECT_EQ(cos2_batches, 2) << name(s);
    EXPECT_GE(cos2_few_hundred_u, 2 * int(kRays) * 9 / 10) << name(s);
  }
}

// "huge-index": both indices at the top of the exponent range (a reciprocal below the smallest
// normal value), ratios up to 2^20 there.
TEST(HardCases, HugeIndicesAreHuge) {
  for (const Storage s : kStorages) {
    const double bottom = s == Storage::float32 ? 0x1p126 : 0x1p1022;
    const double max = s == Storage::float32 ? double(std::numeric_limits<float>::max())
                                             : std::numeric_limits<double>::max();
    const hc::Family& f = family(families(s), "huge-index");
    int both_huge = 0, at_max = 0, ratio_2e20 = 0, normal_incidence = 0;
    int sides[2] = {0, 0};
    for (const hc::Batch& b : f.batches) {
      const double hi = std::max(b.eta1, b.eta2), lo = std::min(b.eta1, b.eta2);
      EXPECT_GE(hi, bottom) << b.label;
      EXPECT_LE(hi, max) << b.label;
      EXPECT_GE(lo, bottom * 0x1p-20) << b.label;
      both_huge += lo >= bottom;
      ratio_2e20 += hi / lo == 0x1p20;
      at_max += hi == max;
      for (std::size_t r = 0; r < b.incident.size(); ++r) {
        const exact::Refraction ex = exact::refract(b.incident[r], b.normal[r], b.eta1, b.eta2);
        EXPECT_NE(ex.status, Status::invalid_input) << b.label;
        ++sides[ex.leaving];
        normal_incidence += b.incident[r] == b.normal[r] || b.incident[r] == -b.normal[r];
      }
    }
    EXPECT_GE(both_huge, 5) << name(s);
    EXPECT_EQ(at_max, 4) << name(s);
    EXPECT_EQ(ratio_2e20, 3) << name(s);
    EXPECT_GE(normal_incidence, int(f.batches.size() * kRays / 4)) << name(s);
    EXPECT_GT(sides[0], 100) << name(s);
    EXPECT_GT(sides[1], 100) << name(s);
  }
}

TEST(HardCases, SubnormalIndicesAreSubnormal) {
  for (const Storage s : kStorages) {
    const double tiny = min_normal(s);
    const double max = s == Storage::float32 ? double(std::numeric_limits<float>::max())
                                             : std::numeric_limits<double>::max();
    const hc::Family& f = family(families(s), "subnormal-index");
    int both_subnormal = 0, one_subnormal = 0, near_max = 0, at_max = 0, sides[2] = {0, 0};
    bool issue_pair = false;
    for (const hc::Batch& b : f.batches) {
      const double ratio = b.eta1 / b.eta2;
      EXPECT_GE(ratio, 0x1p-20) << b.label;
      EXPECT_LE(ratio, 0x1p20) << b.label;
      const bool sub1 = b.eta1 < tiny, sub2 = b.eta2 < tiny;
      both_subnormal += sub1 && sub2;
      one_subnormal += sub1 != sub2;
      if (b.eta1 >= max / 2 && b.eta2 >= max / 2) {
        ++near_max;
        at_max += b.eta1 == max || b.eta2 == max;
        EXPECT_TRUE(ratio >= 0.74 && ratio <= 1.34) << b.label;
      } else {
        EXPECT_TRUE(sub1 || sub2) << b.label;
      }
      issue_pair |= s == Storage::float32 ? b.eta1 == 0x1p-149 && b.eta2 == 0x1.8p-148
                                          : b.eta1 == 0x1p-1074 && b.eta2 == 0x1.8p-1073;
      for (std::size_t r = 0; r < b.incident.size(); ++r) {
        const exact::Refraction ex = exact::refract(b.incident[r], b.normal[r], b.eta1, b.eta2);
        EXPECT_NE(ex.status, Status::invalid_input) << b.label;
        ++sides[ex.leaving];
      }
    }
    EXPECT_GE(both_subnormal, 4) << name(s);
    EXPECT_GE(one_subnormal, 2) << name(s);
    EXPECT_GE(near_max, 4) << name(s);
    EXPECT_GE(at_max, 4) << name(s);
    EXPECT_TRUE(issue_pair) << name(s);
    EXPECT_GT(sides[0], 100) << name(s);
    EXPECT_GT(sides[1], 100) << name(s);
  }
}

TEST(HardCases, ScaledIncidentLengths) {
  for (const Storage s : kStorages) {
    const double u = hc::unit_roundoff(s), tiny = min_normal(s);
    const bool f32 = s == Storage::float32;
    const hc::Family& f = family(families(s), "scaled-incident");
    EXPECT_FALSE(f.unit_incident);
    EXPECT_TRUE(f.unit_normal);
    double shortest = 1, longest = 1;
    bool literal = false;
    for (const hc::Batch& b : f.batches) {
      const bool sub = contains(b.label, "subnormal");
      EXPECT_TRUE(sub || contains(b.label, "huge")) << b.label;
      int sides[2] = {0, 0};
      for (std::size_t r = 0; r < b.incident.size(); ++r) {
        const Vec3<double>& i = b.incident[r];
        const double l = len(i);
        shortest = std::min(shortest, l);
        longest = std::max(longest, l);
        if (sub) {
          EXPECT_LT(l, tiny) << b.label << " ray " << r;
        } else {
          EXPECT_GE(l, f32 ? 0x1p99 : 0x1p989) << b.label;
          // |I|^2 is beyond the storage type's range.
          EXPECT_GT(static_cast<long double>(l) * l,
                    f32 ? static_cast<long double>(std::numeric_limits<float>::max())
                        : static_cast<long double>(std::numeric_limits<double>::max()))
              << b.label;
        }
        const exact::Refraction ex = exact::refract(i, b.normal[r], b.eta1, b.eta2);
        EXPECT_GE(double(ex.cos_theta_i), 0x1p12 * u) << b.label << " ray " << r;
        ++sides[ex.leaving];
        literal |= i == Vec3<double>{-0x1p-147, -0x1.8p-148, 0x1.ep-146};
      }
      EXPECT_GE(sides[0], int(kRays) / 3) << b.label;
      EXPECT_GE(sides[1], int(kRays) / 3) << b.label;
    }
    EXPECT_LE(shortest, f32 ? 0x1p-145 : 0x1p-1070) << name(s);
    EXPECT_GE(longest, f32 ? 0x1p125 : 0x1p1021) << name(s);
    EXPECT_EQ(literal, f32) << name(s);
  }
}

TEST(HardCases, NonUnitBothLengths) {
  for (const Storage s : kStorages) {
    const double u = hc::unit_roundoff(s);
    const hc::Family& f = family(families(s), "non-unit-both");
    EXPECT_FALSE(f.unit_incident);
    EXPECT_FALSE(f.unit_normal);
    int near_sides[2] = {0, 0}, far_small = 0, far_large = 0, moderate_spread[2] = {0, 0};
    int sides[2] = {0, 0};
    for (const hc::Batch& b : f.batches) {
      const bool near = contains(b.label, "100..500 u"), moderate = contains(b.label, "0.25..4");
      const bool far = contains(b.label, "2^40");
      EXPECT_TRUE(near || moderate || far) << b.label;
      for (std::size_t r = 0; r < b.incident.size(); ++r) {
        for (const Vec3<double>& v : {b.incident[r], b.normal[r]}) {
          const double l = len(v);
          if (near) {
            EXPECT_GE(std::fabs(l - 1), 96 * u) << b.label;
            EXPECT_LE(std::fabs(l - 1), 504 * u) << b.label;
            ++near_sides[l > 1];
          } else if (moderate) {
            EXPECT_GE(l, 0.2499) << b.label;
            EXPECT_LE(l, 4.001) << b.label;
            moderate_spread[0] += l < 0.5;
            moderate_spread[1] += l > 2;
          } else {
            const bool small = l >= 0x1p-40 * (1 - 4 * u) && l <= 0x1p-39 * (1 + 4 * u);
            const bool large = l >= 0x1p40 * (1 - 4 * u) && l <= 0x1p41 * (1 + 4 * u);
            EXPECT_TRUE(small || large) << b.label << " length " << l;
            far_small += small;
            far_large += large;
          }
        }
        const exact::Refraction ex = exact::refract(b.incident[r], b.normal[r], b.eta1, b.eta2);
        EXPECT_GE(double(ex.cos_theta_i), 0x1p11 * u) << b.label << " ray " << r;
        ++sides[ex.leaving];
      }
    }
    EXPECT_GT(near_sides[0], 20) << name(s);
    EXPECT_GT(near_sides[1], 20) << name(s);
    EXPECT_GT(moderate_spread[0], 10) << name(s);
    EXPECT_GT(moderate_spread[1], 10) << name(s);
    EXPECT_GT(far_small, 50) << name(s);
    EXPECT_GT(far_large, 50) << name(s);
    EXPECT_GT(sides[0], 100) << name(s);
    EXPECT_GT(sides[1], 100) << name(s);
  }
}

}  // namespace
