#include "refract/conventions.hpp"

#include <cmath>

namespace refract {

int dot_sign(const double (&a)[3], const double (&b)[3]) {
  for (int c = 0; c < 3; ++c)
    if (!std::isfinite(a[c]) || !std::isfinite(b[c])) return 0;
#if defined(__SIZEOF_FLOAT128__)
  using Wide = __float128;  // 113 bits: a product of two doubles (106 bits) is exact
#else
  using Wide = long double;  // exact for float values (48-bit products) only
#endif
  const Wide p1 = Wide(a[0]) * b[0], p2 = Wide(a[1]) * b[1], p3 = Wide(a[2]) * b[2];
  // s + e = p1 + p2 exactly (TwoSum); the sign of fl(fl(s + p3) + e) is that of the exact sum:
  // either s + p3 is exact (Sterbenz) or |s + p3| >= |s|/2 outweighs |e| <= u |s| and its own
  // rounding (the argument of vec3.cl, refract_dot3_positive).
  const Wide s = p1 + p2, z = s - p1, e = (p1 - (s - z)) + (p2 - z);
  const Wide t = (s + p3) + e;
  return t > 0 ? 1 : t < 0 ? -1 : 0;
}

}  // namespace refract
