// refract examples: a multi-bounce ray pipeline that keeps every ray on the device. Each bounce is
// three kernels on one in-order queue: intersect (render.cl: nearest analytic shape, writes I and
// the outward normal N), refract's scene kernel (SceneTracer::enqueue: T, R, status, Fresnel
// reflectance), spawn (render.cl: the next ray). Shared by refract-render and
// refract-bench-bounces.
//
// Conventions (include/refract/conventions.hpp): I points towards the surface; N is the glass
// object's outward unit normal, pointing into the interface's `outside` material (medium 1); a ray
// inside the glass arrives with I·N > 0 and the library uses -N and eta = n_inside/n_outside.
#pragma once

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "refract/engine.hpp"
#include "refract/scene_tracer.hpp"

namespace refract::render {

/// The text of render.cl (embedded at build time, render_kernels.cpp).
extern const char* const kernel_source;

struct Vec {
  float x = 0, y = 0, z = 0;
};
inline Vec operator+(Vec a, Vec b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
inline Vec operator-(Vec a, Vec b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
inline Vec operator*(float s, Vec a) {
  return {s * a.x, s * a.y, s * a.z};
}
inline float dot(Vec a, Vec b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
inline Vec cross(Vec a, Vec b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline Vec normalize(Vec a) {
  return (1.0f / std::sqrt(dot(a, a))) * a;
}
inline cl_float4 f4(Vec v, float w = 0) {
  return {{v.x, v.y, v.z, w}};
}

/// render.cl's object_t, byte for byte (OBJ_* types, SURF_* surfaces there).
struct Object {
  cl_float4 a{}, b{}, c{}, albedo{};
  cl_int4 info{};  // type, surface (>= 0: glass, the scene's interface index), first plane, count
};
static_assert(sizeof(Object) == 80);
enum ObjectType { sphere = 0, plane = 1, convex = 2, rect = 3 };
enum Surface { diffuse = -1, checker = -2, lightmap = -3, emitter = -4 };

/// render.cl's environment_t, byte for byte.
struct Environment {
  cl_float4 sun_dir{}, sun_colour{}, sky_zenith{}, sky_horizon{}, ambient{};
  cl_int lightmap_texels = 0, object_count = 0;
  cl_float haze = 0;
  cl_int pad1 = 0;
};
static_assert(sizeof(Environment) == 96);

struct Camera {
  Vec position, look_at, up{0, 1, 0};
  float vertical_fov_deg = 40;
};

/// A light-map rect's texels in the shared light map: `first` .. first + width * height, row-major
/// from the rect's (-u, -v) corner; texel_area in scene units squared.
struct LightMap {
  std::size_t object;
  int first, width, height;
  double texel_area;
};

/// The analytic shapes of a scene, its lighting and camera.
struct World {
  std::vector<Object> objects;
  std::vector<cl_float4> planes;  // faces of convex objects: outward normal, d (n·p <= d inside)
  std::vector<LightMap> lightmaps;
  Environment env;
  Camera camera;

  void add_sphere(Vec centre, float radius, int surface, Vec albedo = {1, 1, 1});
  void add_plane(Vec normal, float d, int surface, Vec albedo = {1, 1, 1});
  /// Half-spaces dot(n_i, p) <= d_i, n_i outward (normalised here).
  void add_convex(const std::vector<cl_float4>& faces, int surface, Vec albedo = {1, 1, 1});
  void add_box(Vec lo, Vec hi, int surface, Vec albedo = {1, 1, 1});
  /// A box turned about the vertical: `forward` (horizontal) and its horizontal normal span the
  /// footprint, half sizes half_forward and half_across around `centre`; y from y_lo to y_hi.
  void add_oriented_box(Vec centre, Vec forward, float half_forward, float half_across, float y_lo,
                        float y_hi, int surface, Vec albedo = {1, 1, 1});
  /// A rectangle: centre, unit normal, unit u axis (v = normal x u), half sizes along u and v.
  void add_rect(Vec centre, Vec normal, Vec u_axis, float half_u, float half_v, int surface,
                Vec albedo = {1, 1, 1});
  /// A diffuse rectangle lit by its own light map (squares `texel` wide, or nearly).
  void add_lightmap_rect(Vec centre, Vec normal, Vec u_axis, float half_u, float half_v,
                         float texel, Vec albedo = {1, 1, 1});
  Object& back() { return objects.back(); }
};

/// Device buffers for `count` rays, and the kernels that move them through bounces.
class Pipeline {
 public:
  /// The tracer's scene must have the outputs transmitted, reflected, status and reflectance;
  /// glass objects' surfaces index its interfaces.
  Pipeline(Engine& engine, SceneTracer& tracer, const World& world, std::size_t count);

  std::size_t count() const { return count_; }
  /// Camera rays for a width x height image, jittered per pass. count must be width * height *
  /// 2^s: each pixel has 2^s twin rays (the same jittered ray) that split at their first s glass
  /// hits, following both the reflected and the transmitted branch (weights F and 1 - F) instead
  /// of choosing one at random; read_radiance() sums them.
  cl::Event camera_rays(int width, int height, std::uint32_t seed,
                        const std::vector<cl::Event>& wait = {});
  /// White light through a slit (half_width across, half_height up) from `from` along
  /// `direction` (horizontal), tilted up or down by angles whose tangent is uniform in
  /// [-tan_spread, tan_spread], wavelengths uniform in [lo_nm, hi_nm].
  cl::Event beam_rays(Vec from, Vec direction, float half_width, float half_height,
                      float tan_spread, float lo_nm, float hi_nm, std::uint32_t seed,
                      const std::vector<cl::Event>& wait = {});
  /// Parallel rays along -z over the unit sphere's disc.
  cl::Event droplet_rays(std::uint32_t seed, const std::vector<cl::Event>& wait = {});
  /// Sets every ray's wavelength (dispersive scenes seen by the camera at one wavelength).
  void fill_wavelength(float nm);

  enum class Mode { camera = 0, light = 1, plain = 2 };
  /// One bounce: intersect, the library's trace, spawn (or droplet_spawn with `slots` records
  /// per ray). Returns the last kernel's event; nothing blocks.
  cl::Event bounce(Mode mode, std::uint32_t seed, std::uint32_t bounce_index,
                   const std::vector<cl::Event>& wait = {}, std::uint32_t droplet_slots = 0);

  /// The intersection alone: rays spawned by the last bounce end on a diffuse surface or the sky
  /// (shaded or deposited as `mode` says); rays that meet glass once more are dropped.
  cl::Event final_intersect(Mode mode, const std::vector<cl::Event>& wait = {});

  /// Reads every per-ray state buffer back to host memory and writes it again (the round trip
  /// the benchmark compares against); blocks.
  void round_trip_through_host();

  void zero_radiance();
  /// Per-pixel accumulated radiance (the sum over a pixel's twins), rgb + unused w; per ray when
  /// no camera rays were made.
  std::vector<cl_float4> read_radiance();
  /// The light maps (World::lightmaps, `texels` in all): CIE XYZ sums in fixed point (1024 per
  /// unit), 3 per texel.
  void allocate_lightmap(std::size_t texels);
  std::vector<std::uint32_t> read_lightmap_xyz();
  void upload_lightmap_rgb(const std::vector<cl_float4>& rgb);
  /// Droplet records: deviation (degrees) and power, `slots` per ray.
  void allocate_records(std::uint32_t slots);
  void read_records(std::vector<float>& deviation, std::vector<float>& power);

 private:
  Engine* engine_;
  SceneTracer* tracer_;
  std::size_t count_;
  bool needs_wavelength_, needs_interface_index_;
  cl::Program program_;
  cl::Kernel k_camera_, k_beam_, k_droplet_, k_intersect_, k_spawn_, k_droplet_spawn_;
  cl::Buffer objects_, planes_, env_;
  cl::Buffer origin_, direction_, throughput_, alive_, hit_, incident_, normal_, interface_index_,
      transmitted_, reflected_, status_, reflectance_, wavelength_, radiance_, lightmap_xyz_,
      lightmap_rgb_, deviation_, power_;
  std::size_t lightmap_texels_ = 1;
  std::size_t pixels_ = 0;   // camera pixels (count_ / 2^split_) once camera_rays ran
  std::uint32_t split_ = 0;  // camera rays split at the first split_ glass hits
  Camera world_camera_;
};

/// Where the scene files are (REFRACT_RENDER_SCENE_DIR from the build).
std::filesystem::path scene_directory();

/// The glass sphere over a checkerboard; glass surfaces are interface 0.
World glass_sphere_world();
/// The same world with the catalogue's gold as the sphere (interface 0) and its shadow opaque.
World gold_sphere_world();

/// The prism bench: a triangular prism (interface 0, apex angle 60 degrees) on a sheet of paper on
/// a table, a lamp whose slit sends a white beam aimed for minimum deviation at `design_index`
/// and fanned slightly up and down (the down-going rays draw its track on the paper), and a
/// screen across the middle of the spectrum, whose ends have the indices index_short and
/// index_long. The paper and the screen are light maps.
struct PrismSetup {
  World world;
  Vec beam_from, beam_direction;
  float slit_half_width = 0.02f, slit_half_height = 0.15f, tan_spread = 0.1f;
  /// Deviation in plan view at the design index and at the spectrum's ends (degrees).
  double deviation_deg = 0, deviation_short_deg = 0, deviation_long_deg = 0;
};
PrismSetup prism_world(double design_index, double index_short, double index_long);

/// A unit water sphere at the origin (interface 0).
World droplet_world();

/// Writes an 8-bit RGB PNG (libpng); rgb holds width*height*3 bytes. Throws refract::Error.
void write_png(const std::filesystem::path& path, int width, int height,
               const std::vector<std::uint8_t>& rgb);

/// A progress bar on stderr, redrawn in place (\r) when the percentage changes; drawn only when
/// stderr is a terminal (a redirected log gets none of it).
class Progress {
 public:
  Progress(std::string label, std::size_t total);
  void step(std::size_t done);
  void finish();

 private:
  std::string label_;
  std::size_t total_;
  int last_ = -1;
  bool shown_;
};

}  // namespace refract::render
