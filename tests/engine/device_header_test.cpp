// The device-function text (refract_device.h, device_functions_source()) as users include it: it
// compiles after user code that uses the short names a kernel file typically has (real, R, mask4,
// bits1, vec3_x1, a real_v macro), every name it defines at file scope carries the refract_ /
// REFRACT_ prefix, and the formulas define T under total internal reflection (the zero vector).

// g++ 12 at -O1 with the sanitizers (scripts/robustness.sh) reports -Wmaybe-uninitialized inside
// libstdc++'s own std::regex automaton (std::function moved in _State's move constructor), a
// known false positive of that compiler in system code this file instantiates.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <gtest/gtest.h>

#include <cmath>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include "support.hpp"

namespace refract::test {
namespace {

// ---- A user's program that defines the short names first ----

// User code before the header: each of these failed with the unprefixed header (typedef
// redefinitions, a function-like macro R swallowing the user's two-argument R, a real_v macro
// #undef'd and redefined under the user's feet). int, not double, for `real`: no cl_khr_fp64.
constexpr const char* kUserPrelude = R"(
typedef int real;
typedef int4 mask4;
typedef uint bits1;
typedef struct { float x, y, z; } vec3_x1;
typedef float4 real4;
float3 R(float3 a, float3 b) { return a - b; }
inline float dot3_x1(vec3_x1 a, vec3_x1 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline vec3_x1 make_vec3_x1(float x, float y, float z) { vec3_x1 v = {x, y, z}; return v; }
#define real_v float3
)";

// After the header: the user's names still mean what the user defined, next to the library's.
// Ray 0 enters glass from air at 30 degrees (refracts), ray 1 leaves glass for air at 60 degrees
// (sin theta_t = 1.3: totally reflected); `method` picks one of the six formulas. T starts as NaN
// so that a function leaving it unwritten is seen.
constexpr const char* kUserKernel = R"(
__kernel void user(__global float* t, __global int* tir, int method) {
  int k = get_global_id(0);
  real mine = (real)k;  // the user's int
  float s = k == 0 ? 0.5f : 0.8660254f;
  refract_vec3_x1 i = refract_make_vec3_x1(s, 0.0f, -sqrt(1.0f - s * s));
  refract_vec3_x1 n = refract_make_vec3_x1(0.0f, 0.0f, 1.0f);
  refract_vec3_x1 out = refract_make_vec3_x1(NAN, NAN, NAN);
  refract_real eta_i = k == 0 ? 1.0f : 1.5f, eta_t = k == 0 ? 1.5f : 1.0f;
  int m = method == 0 ? refract_heckbert_stable_x1(i, n, eta_i, eta_t, &out)
        : method == 1 ? refract_heckbert_textbook_x1(i, n, eta_i, eta_t, &out)
        : method == 2 ? refract_whitted_stable_x1(i, n, eta_i, eta_t, &out)
        : method == 3 ? refract_whitted_textbook_x1(i, n, eta_i, eta_t, &out)
        : method == 4 ? refract_other_stable_x1(i, n, eta_i, eta_t, &out)
                      : refract_other_textbook_x1(i, n, eta_i, eta_t, &out);
  vec3_x1 u = make_vec3_x1(out.x, out.y, out.z);
  real_v d = R((float3)(u.x, u.y, u.z), (float3)(0.0f));  // the user's R and real_v (float3)
  mask4 lanes = (mask4)(mine);
  bits1 b = (bits1)lanes.x;
  t[3 * k] = d.x;
  t[3 * k + 1] = d.y;
  t[3 * k + 2] = d.z;
  tir[k] = (m != 0 ? 1 : 0) + 0 * (int)b + (dot3_x1(u, u) > 2.0f ? 100 : 0);
}

// The same two rays in the lanes of one 4-lane call (refracted, TIR, refracted, TIR).
__kernel void user4(__global float* t, __global int* tir) {
  float4 s = (float4)(0.5f, 0.8660254f, 0.5f, 0.8660254f);
  refract_vec3_x4 i = refract_make_vec3_x4(s, (float4)(0.0f), -sqrt(1.0f - s * s));
  refract_vec3_x4 n = refract_make_vec3_x4((float4)(0.0f), (float4)(0.0f), (float4)(1.0f));
  refract_vec3_x4 out = refract_make_vec3_x4((float4)(NAN), (float4)(NAN), (float4)(NAN));
  real4 eta_i = (float4)(1.0f, 1.5f, 1.0f, 1.5f);  // the user's real4 (float4)
  refract_mask4 m = refract_heckbert_stable_x4(i, n, eta_i, 2.5f - eta_i, &out);
  vstore4(out.x, 0, t);
  vstore4(out.y, 0, t + 4);
  vstore4(out.z, 0, t + 8);
  vstore4(m, 0, tir);
}
)";

std::string build_log(const cl::Program& program, const cl::Context& ctx) {
  try {
    return program.getBuildInfo<CL_PROGRAM_BUILD_LOG>(ctx.getInfo<CL_CONTEXT_DEVICES>().at(0));
  } catch (const cl::Error&) {
    return "(no build log)";
  }
}

const char* kMethods[] = {"heckbert_stable",  "heckbert_textbook", "whitted_stable",
                          "whitted_textbook", "other_stable",      "other_textbook"};

TEST(DeviceHeader, CompilesBesideClashingUserNamesAndZeroesTUnderTir) {
  Engine engine;
  const cl::Context& ctx = engine.context();
  cl::Program program(ctx, std::string(kUserPrelude) + device_functions_source() + kUserKernel);
  try {
    program.build("-cl-std=CL1.2");
  } catch (const cl::Error& e) {
    FAIL() << "the device functions do not compile beside the user's names (" << e.what() << "):\n"
           << build_log(program, ctx);
  }
  cl::Buffer bt(ctx, CL_MEM_WRITE_ONLY, 12 * sizeof(float));
  cl::Buffer btir(ctx, CL_MEM_WRITE_ONLY, 4 * sizeof(int));
  // Snell: sin theta_t = sin(30 degrees)/1.5 = 1/3, in the plane of I and N.
  const double tx = 1.0 / 3.0, tz = -std::sqrt(1.0 - tx * tx);
  for (int method = 0; method < 6; ++method) {
    cl::Kernel k(program, "user");
    k.setArg(0, bt);
    k.setArg(1, btir);
    k.setArg(2, method);
    engine.queue().enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(2));
    std::vector<float> t(6);
    std::vector<int> tir(2);
    engine.queue().enqueueReadBuffer(bt, CL_TRUE, 0, t.size() * sizeof(float), t.data());
    engine.queue().enqueueReadBuffer(btir, CL_TRUE, 0, tir.size() * sizeof(int), tir.data());
    const char* name = kMethods[method];
    EXPECT_EQ(tir[0], 0) << name << ": air -> glass at 30 degrees refracts";
    EXPECT_NEAR(t[0], tx, 1e-5) << name;
    EXPECT_EQ(t[1], 0.0f) << name;
    EXPECT_NEAR(t[2], tz, 1e-5) << name;
    EXPECT_EQ(tir[1], 1) << name << ": glass -> air at 60 degrees is totally reflected";
    for (int c = 0; c < 3; ++c) {
      // +0 exactly (the user's R(t, 0) = t - 0 keeps the sign of a zero: +0 - +0 = +0).
      EXPECT_EQ(t[3 + c], 0.0f) << name << ": T under TIR, component " << c;
      EXPECT_FALSE(std::signbit(t[3 + c])) << name << ": T under TIR is +0, component " << c;
    }
  }
  cl::Kernel k4(program, "user4");
  k4.setArg(0, bt);
  k4.setArg(1, btir);
  engine.queue().enqueueNDRangeKernel(k4, cl::NullRange, cl::NDRange(1));
  std::vector<float> t(12);
  std::vector<int> tir(4);
  engine.queue().enqueueReadBuffer(bt, CL_TRUE, 0, t.size() * sizeof(float), t.data());
  engine.queue().enqueueReadBuffer(btir, CL_TRUE, 0, tir.size() * sizeof(int), tir.data());
  for (int lane = 0; lane < 4; ++lane) {
    const bool total = lane % 2 == 1;
    EXPECT_EQ(tir[lane], total ? -1 : 0) << "lane " << lane;  // vector masks: -1 for true
    EXPECT_NEAR(t[lane], total ? 0.0 : tx, 1e-6) << "lane " << lane;
    EXPECT_NEAR(t[8 + lane], total ? 0.0 : tz, 1e-6) << "lane " << lane;
    if (total)
      for (int c = 0; c < 3; ++c) {
        EXPECT_EQ(t[4 * c + lane], 0.0f) << "lane " << lane << " component " << c;
        EXPECT_FALSE(std::signbit(t[4 * c + lane])) << "lane " << lane << " component " << c;
      }
  }
}

// ---- Every name the text defines is prefixed ----

// The names a C text defines at file scope, by a scan of the text (no preprocessor): comments and
// the bodies of braces are removed, then
//   #define NAME ...                      NAME
//   typedef ... NAME;  typedef struct {} NAME;   NAME
//   struct NAME / enum NAME / union NAME  NAME (tags)
//   RET NAME(params) {...} or ;           NAME; RET MACRO(arg)(params): arg (REFRACT_FN(x) pastes a
//                                         lane suffix onto x, keeping its prefix)
//   TYPE NAME [= ...];                    NAME (file-scope variables)
// Limits: both branches of every #if are read (so the float and the double types are both
// checked); names made by token pasting are seen only through the macro argument above (a macro
// that pasted a prefix-less name out of prefixed parts would not be caught); names declared
// inside a function or struct (parameters, locals, members) are not file-scope names and are not
// listed (a user's *macro* named like one of them can still break the text, as it can any
// header's); a declaration split by #if branches would be read as one.
std::vector<std::string> file_scope_names(const std::string& text) {
  // Comments out (the kernel text has no string literals outside #line directives).
  std::string code;
  for (std::size_t p = 0; p < text.size();) {
    if (text.compare(p, 2, "//") == 0) {
      p = text.find('\n', p);
      if (p == std::string::npos) break;
    } else if (text.compare(p, 2, "/*") == 0) {
      const std::size_t end = text.find("*/", p + 2);
      if (end == std::string::npos) break;
      code += ' ';
      p = end + 2;
    } else {
      code += text[p++];
    }
  }
  // Backslash-continued lines joined; preprocessor lines apart from the code.
  std::vector<std::string> names;
  std::string body;
  std::string line;
  const std::regex define(R"(^\s*#\s*define\s+(\w+))");
  for (std::size_t p = 0; p <= code.size();) {
    std::size_t end = code.find('\n', p);
    if (end == std::string::npos) end = code.size();
    line += code.substr(p, end - p);
    p = end + 1;
    if (!line.empty() && line.back() == '\\') {
      line.pop_back();
      continue;
    }
    std::smatch m;
    if (std::regex_search(line, m, define))
      names.push_back(m[1]);
    else if (line.find_first_not_of(" \t") != std::string::npos &&
             line[line.find_first_not_of(" \t")] != '#')
      body += line + '\n';
    line.clear();
    if (end == code.size()) break;
  }
  // Brace bodies dropped: what is left is a sequence of file-scope declarations.
  std::string flat;
  int depth = 0;
  for (char c : body) {
    if (c == '{') {
      if (depth++ == 0) flat += "{}";
    } else if (c == '}') {
      --depth;
    } else if (depth == 0) {
      flat += c;
    }
  }
  const std::regex tag(R"(\b(?:struct|enum|union)\s+(\w+))");
  const std::regex macro_named(R"((\w+)\s*\(\s*(\w+)\s*\)\s*$)");
  const std::regex plain_named(R"((\w+)\s*$)");
  // Declarations end at ';' or at a function body ("{}"); a typedef'd struct's body does not end
  // its typedef (the name follows).
  std::vector<std::string> decls;
  std::string cur;
  for (std::size_t p = 0; p < flat.size(); ++p) {
    if (flat[p] == ';') {
      decls.push_back(cur);
      cur.clear();
    } else if (flat.compare(p, 2, "{}") == 0) {
      ++p;
      const std::size_t first = cur.find_first_not_of(" \t\n");
      if (first != std::string::npos && cur.compare(first, 7, "typedef") == 0) {
        cur += "{}";
      } else {
        decls.push_back(cur);
        cur.clear();
      }
    } else {
      cur += flat[p];
    }
  }
  decls.push_back(cur);
  for (const std::string& decl : decls) {
    const std::size_t first = decl.find_first_not_of(" \t\n");
    if (first == std::string::npos) continue;
    for (std::sregex_iterator it(decl.begin(), decl.end(), tag), e; it != e; ++it)
      names.push_back((*it)[1]);
    std::smatch m;
    if (decl.compare(first, 7, "typedef") == 0) {
      if (std::regex_search(decl, m, plain_named)) names.push_back(m[1]);
      continue;
    }
    const std::string head = decl.substr(0, decl.find('='));
    const std::size_t last = head.find_last_not_of(" \t\n");
    if (last != std::string::npos && head[last] == ')') {
      // A function: the last top-level parenthesis group is its parameter list.
      int level = 0;
      std::size_t open = 0;
      for (std::size_t q = last + 1; q-- > 0;) {
        if (head[q] == ')') ++level;
        if (head[q] == '(' && --level == 0) {
          open = q;
          break;
        }
      }
      const std::string before = head.substr(0, open);
      if (std::regex_search(before, m, macro_named))
        names.push_back(m[2]);
      else if (std::regex_search(before, m, plain_named))
        names.push_back(m[1]);
    } else if (std::regex_search(head, m, plain_named)) {
      names.push_back(m[1]);
    }
  }
  return names;
}

bool prefixed(const std::string& name) {
  return name.rfind("refract_", 0) == 0 || name.rfind("REFRACT_", 0) == 0;
}

// The first build of a kernel prints nothing on the user's stderr: PoCL passes the compiler's
// warnings there ("242 warnings generated."), and clang warns at every 16-lane call on a CPU
// without AVX-512 (-Wpsabi) and on the least parenthesised of masks. The batch programs of the
// widest configurations (every effect and output, 16 rays per item, float and double) and the
// device functions after a user's kernel build with no warning in their logs.
TEST(DeviceHeader, BuildsWithoutWarnings) {
  Engine engine;
  const cl::Context& ctx = engine.context();
  auto no_warnings = [&](const std::string& source, const std::string& options,
                         const std::string& what) {
    cl::Program program(ctx, source);
    try {
      program.build(options.c_str());
    } catch (const cl::Error& e) {
      FAIL() << what << " does not compile (" << e.what() << "):\n" << build_log(program, ctx);
    }
    const std::string log = build_log(program, ctx);
    EXPECT_EQ(log.find("warning"), std::string::npos) << what << ":\n" << log.substr(0, 2000);
  };
  no_warnings(std::string(kUserPrelude) + device_functions_source() + kUserKernel, "-cl-std=CL1.2",
              "the device functions with a user's kernel");
  for (Precision p : {Precision::float32, Precision::float_fast, Precision::float64}) {
    if (needs_fp64(p) && !engine.device().fp64) continue;
    for (Method m : {Method::heckbert, Method::whitted, Method::other}) {
      KernelConfig c;
      c.method = m;
      c.precision = p;
      c.rays_per_item = 16;
      c.fresnel = FresnelModel::exact;
      c.conductor = c.absorption = c.film = c.film_absorbing = c.polarisation = true;
      c.outputs = Outputs::all();
      no_warnings(batch_program_source(c), c.build_options(),
                  std::string(to_string(m)) + " " + std::string(to_string(p)) + ", 16 rays");
    }
  }
}

TEST(DeviceHeader, TheScanFindsUnprefixedNames) {
  // The scan itself, on text in the style of the old header: it must list each kind of name.
  const std::string old_style = R"(
// typedef float commented_out;
#define R(x) ((real)(x))
#define FN(name) \
  REFRACT_PASTE(name, _x1)
typedef float real;
typedef struct {
  real x, y, z;
} vec3_x1;
inline vec3_x1 FN(make_vec3)(real x, real y, real z) {
  vec3_x1 v;
  return v;
}
inline real dot3_x1(vec3_x1 a, vec3_x1 b) { return a.x * b.x; }
inline void declared_only(int a);
struct tagged { int a; };
__constant float table_value = 1.0f;
)";
  const std::vector<std::string> found = file_scope_names(old_style);
  const std::set<std::string> got(found.begin(), found.end());
  const std::set<std::string> want = {"R",          "FN",      "real",          "vec3_x1",
                                      "make_vec3",  "dot3_x1", "declared_only", "tagged",
                                      "table_value"};
  EXPECT_EQ(got, want);
}

TEST(DeviceHeader, EveryNameItDefinesIsPrefixed) {
  const std::string text = device_functions_source();
  const std::vector<std::string> names = file_scope_names(text);
  const std::set<std::string> all(names.begin(), names.end());
  // The scan sees the text's main kinds of names (a broken scan would vacuously pass).
  for (const char* expected :
       {"refract_real", "refract_mask4", "refract_bits1", "refract_store_t", "REFRACT_R",
        "REFRACT_DIV", "REFRACT_SQRT", "REFRACT_FN", "refract_real_v", "refract_vec3_v",
        "refract_make_vec3", "refract_dot3", "refract_zero_where3", "refract_heckbert_stable",
        "refract_reflect", "refract_fresnel_schlick", "refract_oct32_decode"})
    EXPECT_TRUE(all.count(expected)) << "the scan did not find " << expected;
  EXPECT_GT(names.size(), 200u) << "four lane sets of functions and macros";
  for (const std::string& name : all) EXPECT_TRUE(prefixed(name)) << name;
}

}  // namespace
}  // namespace refract::test
