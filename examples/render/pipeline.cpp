// refract examples: the device-resident bounce pipeline (see pipeline.hpp) and the scenes' shapes.
#include "pipeline.hpp"

#include <png.h>
#include <unistd.h>

#include <cstdio>
#include <memory>
#include <numbers>

#include "refract/error.hpp"

namespace refract::render {

namespace {

template <class T>
cl::Buffer device_buffer(const cl::Context& ctx, std::size_t count) {
  return cl::Buffer(ctx, CL_MEM_READ_WRITE, std::max<std::size_t>(count, 1) * sizeof(T));
}

cl::Kernel kernel(const cl::Program& p, const char* name) {
  return cl::Kernel(p, name);
}

}  // namespace

void World::add_sphere(Vec centre, float radius, int surface, Vec albedo) {
  Object o;
  o.a = f4(centre, radius);
  o.albedo = f4(albedo);
  o.info = {{sphere, surface, 0, 0}};
  objects.push_back(o);
}

void World::add_plane(Vec normal, float d, int surface, Vec albedo) {
  Object o;
  o.a = f4(normalize(normal), d);
  o.albedo = f4(albedo);
  o.info = {{plane, surface, 0, 0}};
  objects.push_back(o);
}

void World::add_convex(const std::vector<cl_float4>& faces, int surface, Vec albedo) {
  Object o;
  o.albedo = f4(albedo);
  o.info = {{convex, surface, int(planes.size()), int(faces.size())}};
  for (cl_float4 f : faces) {
    const Vec n{f.s[0], f.s[1], f.s[2]};
    const float len = std::sqrt(dot(n, n));
    planes.push_back(f4((1 / len) * n, f.s[3] / len));
  }
  objects.push_back(o);
}

void World::add_box(Vec lo, Vec hi, int surface, Vec albedo) {
  add_convex({f4({1, 0, 0}, hi.x), f4({-1, 0, 0}, -lo.x), f4({0, 1, 0}, hi.y),
              f4({0, -1, 0}, -lo.y), f4({0, 0, 1}, hi.z), f4({0, 0, -1}, -lo.z)},
             surface, albedo);
}

void World::add_oriented_box(Vec centre, Vec forward, float half_forward, float half_across,
                             float y_lo, float y_hi, int surface, Vec albedo) {
  const Vec f = normalize({forward.x, 0, forward.z});
  const Vec a{-f.z, 0, f.x};
  add_convex({f4(f, dot(f, centre) + half_forward), f4(-1.0f * f, half_forward - dot(f, centre)),
              f4(a, dot(a, centre) + half_across), f4(-1.0f * a, half_across - dot(a, centre)),
              f4({0, 1, 0}, y_hi), f4({0, -1, 0}, -y_lo)},
             surface, albedo);
}

void World::add_rect(Vec centre, Vec normal, Vec u_axis, float half_u, float half_v, int surface,
                     Vec albedo) {
  Object o;
  o.a = f4(centre, half_u);
  o.b = f4(normalize(normal), half_v);
  o.c = f4(normalize(u_axis));
  o.albedo = f4(albedo);
  o.info = {{rect, surface, 0, 0}};
  objects.push_back(o);
}

void World::add_lightmap_rect(Vec centre, Vec normal, Vec u_axis, float half_u, float half_v,
                              float texel, Vec albedo) {
  add_rect(centre, normal, u_axis, half_u, half_v, lightmap, albedo);
  const int w = std::max(1, int(std::lround(2 * half_u / texel)));
  const int h = std::max(1, int(std::lround(2 * half_v / texel)));
  Object& o = objects.back();
  o.info.s[2] = env.lightmap_texels;
  o.info.s[3] = w;
  o.c.s[3] = float(h);
  lightmaps.push_back(
      {objects.size() - 1, env.lightmap_texels, w, h, (2.0 * half_u / w) * (2.0 * half_v / h)});
  env.lightmap_texels += w * h;
}

Pipeline::Pipeline(Engine& engine, SceneTracer& tracer, const World& world, std::size_t count)
    : engine_(&engine), tracer_(&tracer), count_(count), world_camera_(world.camera) {
  needs_wavelength_ = tracer.needs_wavelength();
  needs_interface_index_ = tracer.needs_interface_index();
  const Outputs want = tracer.outputs();
  if (!want.transmitted || !want.reflected || !want.status || !want.reflectance)
    throw ArgumentError("scene '" + tracer.scene().source +
                        "': the render pipeline needs the outputs transmitted, reflected, status "
                        "and reflectance");
  for (const Object& o : world.objects)
    if (o.info.s[1] >= int(tracer.scene().interfaces.size()))
      throw ArgumentError("scene '" + tracer.scene().source + "' has " +
                          std::to_string(tracer.scene().interfaces.size()) +
                          " interface(s) but an object's glass is interface " +
                          std::to_string(o.info.s[1]));

  const cl::Context& ctx = engine.context();
  program_ = cl::Program(ctx, std::string(kernel_source));
  try {
    program_.build("-cl-std=CL1.2");
  } catch (const cl::BuildError&) {
    std::string log;
    for (const auto& [dev, text] : program_.getBuildInfo<CL_PROGRAM_BUILD_LOG>()) log += text;
    throw Error("examples/render/render.cl failed to build:\n" + log);
  }
  k_camera_ = kernel(program_, "camera_rays");
  k_beam_ = kernel(program_, "beam_rays");
  k_droplet_ = kernel(program_, "droplet_rays");
  k_intersect_ = kernel(program_, "intersect");
  k_spawn_ = kernel(program_, "spawn");
  k_droplet_spawn_ = kernel(program_, "droplet_spawn");

  Environment env = world.env;
  env.object_count = int(world.objects.size());
  objects_ =
      cl::Buffer(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR,
                 world.objects.size() * sizeof(Object), const_cast<Object*>(world.objects.data()));
  std::vector<cl_float4> planes = world.planes;
  if (planes.empty()) planes.push_back({});
  planes_ = cl::Buffer(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR,
                       planes.size() * sizeof(cl_float4), planes.data());
  env_ = cl::Buffer(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, sizeof env, &env);

  origin_ = device_buffer<cl_float4>(ctx, count);
  direction_ = device_buffer<cl_float4>(ctx, count);
  throughput_ = device_buffer<cl_float4>(ctx, count);
  alive_ = device_buffer<cl_uchar>(ctx, count);
  hit_ = device_buffer<cl_float4>(ctx, count);
  incident_ = device_buffer<float>(ctx, 3 * count);
  normal_ = device_buffer<float>(ctx, 3 * count);
  interface_index_ = device_buffer<cl_int>(ctx, count);
  transmitted_ = device_buffer<float>(ctx, 3 * count);
  reflected_ = device_buffer<float>(ctx, 3 * count);
  status_ = device_buffer<cl_uchar>(ctx, count);
  reflectance_ = device_buffer<float>(ctx, count);
  wavelength_ = device_buffer<float>(ctx, count);
  radiance_ = device_buffer<cl_float4>(ctx, count);
  allocate_lightmap(std::size_t(std::max(world.env.lightmap_texels, 1)));
  allocate_records(1);
  zero_radiance();
  fill_wavelength(float(effects::fixed_wavelength_nm(tracer.scene())));
}

cl::Event Pipeline::camera_rays(int width, int height, std::uint32_t seed,
                                const std::vector<cl::Event>& wait) {
  const std::size_t pixels = std::size_t(width) * std::size_t(height);
  const std::size_t twins = pixels ? count_ / pixels : 0;
  if (twins == 0 || twins * pixels != count_ || (twins & (twins - 1)) != 0)
    throw ArgumentError("camera_rays: " + std::to_string(width) + "x" + std::to_string(height) +
                        " pixels but the pipeline holds " + std::to_string(count_) +
                        " rays (not pixels times a power of 2)");
  pixels_ = pixels;
  split_ = 0;
  while ((std::size_t(1) << split_) < twins) ++split_;
  // We are given the vertical field of view; the image plane sits at distance 1.
  const Camera& c = world_camera_;
  const Vec forward = normalize(c.look_at - c.position);
  const Vec right = normalize(cross(forward, c.up));
  const Vec up = cross(right, forward);
  const float half_h = std::tan(c.vertical_fov_deg * float(std::numbers::pi) / 360.0f);
  const float half_w = half_h * float(width) / float(height);
  k_camera_.setArg(0, origin_);
  k_camera_.setArg(1, direction_);
  k_camera_.setArg(2, throughput_);
  k_camera_.setArg(3, alive_);
  k_camera_.setArg(4, cl_int(width));
  k_camera_.setArg(5, cl_int(height));
  k_camera_.setArg(6, f4(c.position));
  k_camera_.setArg(7, f4(forward));
  k_camera_.setArg(8, f4(half_w * right));
  k_camera_.setArg(9, f4(half_h * up));
  k_camera_.setArg(10, cl_uint(seed));
  k_camera_.setArg(11, cl_int(count_));
  k_camera_.setArg(12, cl_float(1.0f / float(twins)));
  cl::Event e;
  engine_->queue().enqueueNDRangeKernel(k_camera_, cl::NullRange, cl::NDRange(count_),
                                        cl::NullRange, &wait, &e);
  return e;
}

cl::Event Pipeline::beam_rays(Vec from, Vec direction, float half_width, float half_height,
                              float tan_spread, float lo_nm, float hi_nm, std::uint32_t seed,
                              const std::vector<cl::Event>& wait) {
  k_beam_.setArg(0, origin_);
  k_beam_.setArg(1, direction_);
  k_beam_.setArg(2, throughput_);
  k_beam_.setArg(3, alive_);
  k_beam_.setArg(4, wavelength_);
  k_beam_.setArg(5, cl_int(count_));
  k_beam_.setArg(6, f4(from, half_width));
  k_beam_.setArg(7, f4(normalize(direction)));
  k_beam_.setArg(8, half_height);
  k_beam_.setArg(9, tan_spread);
  k_beam_.setArg(10, lo_nm);
  k_beam_.setArg(11, hi_nm);
  k_beam_.setArg(12, cl_uint(seed));
  cl::Event e;
  engine_->queue().enqueueNDRangeKernel(k_beam_, cl::NullRange, cl::NDRange(count_), cl::NullRange,
                                        &wait, &e);
  return e;
}

cl::Event Pipeline::droplet_rays(std::uint32_t seed, const std::vector<cl::Event>& wait) {
  k_droplet_.setArg(0, origin_);
  k_droplet_.setArg(1, direction_);
  k_droplet_.setArg(2, throughput_);
  k_droplet_.setArg(3, alive_);
  k_droplet_.setArg(4, cl_int(count_));
  k_droplet_.setArg(5, cl_uint(seed));
  cl::Event e;
  engine_->queue().enqueueNDRangeKernel(k_droplet_, cl::NullRange, cl::NDRange(count_),
                                        cl::NullRange, &wait, &e);
  return e;
}

void Pipeline::fill_wavelength(float nm) {
  engine_->queue().enqueueFillBuffer(wavelength_, nm, 0, count_ * sizeof(float));
}

cl::Event Pipeline::final_intersect(Mode mode, const std::vector<cl::Event>& wait) {
  int a = 0;
  for (const cl::Buffer* b : {&origin_, &direction_, &throughput_, &alive_, &incident_, &normal_,
                              &hit_, &interface_index_, &objects_, &planes_, &env_, &radiance_,
                              &wavelength_, &lightmap_xyz_, &lightmap_rgb_})
    k_intersect_.setArg(a++, *b);
  k_intersect_.setArg(a++, cl_int(count_));
  k_intersect_.setArg(a++, cl_int(mode));
  cl::Event hit;
  engine_->queue().enqueueNDRangeKernel(k_intersect_, cl::NullRange, cl::NDRange(count_),
                                        cl::NullRange, &wait, &hit);
  return hit;
}

cl::Event Pipeline::bounce(Mode mode, std::uint32_t seed, std::uint32_t bounce_index,
                           const std::vector<cl::Event>& wait, std::uint32_t droplet_slots) {
  const cl::CommandQueue& q = engine_->queue();
  cl::Event hit = final_intersect(mode, wait);
  DeviceBatch batch;
  batch.layout = Layout::packed;
  batch.count = count_;
  batch.incident.buffer = incident_;
  batch.normal.buffer = normal_;
  batch.transmitted.buffer = transmitted_;
  batch.reflected.buffer = reflected_;
  batch.status.buffer = status_;
  batch.reflectance.buffer = reflectance_;
  if (needs_wavelength_) batch.wavelength.buffer = wavelength_;
  if (needs_interface_index_) batch.interface_index.buffer = interface_index_;
  cl::Event traced = tracer_->enqueue(batch, {hit});

  cl::Event spawned;
  int a = 0;
  if (droplet_slots == 0) {
    for (const cl::Buffer* b : {&origin_, &direction_, &throughput_, &alive_, &hit_, &normal_,
                                &transmitted_, &reflected_, &status_, &reflectance_})
      k_spawn_.setArg(a++, *b);
    k_spawn_.setArg(a++, cl_int(count_));
    k_spawn_.setArg(a++, cl_uint(seed));
    k_spawn_.setArg(a++, cl_uint(bounce_index));
    const bool split = mode == Mode::camera && pixels_ > 0;
    k_spawn_.setArg(a++, cl_uint(split ? split_ : 0));
    k_spawn_.setArg(a++, cl_int(split ? pixels_ : count_));
    const std::vector<cl::Event> after{traced};
    q.enqueueNDRangeKernel(k_spawn_, cl::NullRange, cl::NDRange(count_), cl::NullRange, &after,
                           &spawned);
  } else {
    a = 0;
    for (const cl::Buffer* b :
         {&origin_, &direction_, &throughput_, &alive_, &hit_, &normal_, &transmitted_, &reflected_,
          &status_, &reflectance_, &deviation_, &power_})
      k_droplet_spawn_.setArg(a++, *b);
    k_droplet_spawn_.setArg(a++, cl_int(count_));
    k_droplet_spawn_.setArg(a++, cl_uint(bounce_index));
    k_droplet_spawn_.setArg(a++, cl_uint(droplet_slots));
    const std::vector<cl::Event> after{traced};
    q.enqueueNDRangeKernel(k_droplet_spawn_, cl::NullRange, cl::NDRange(count_), cl::NullRange,
                           &after, &spawned);
  }
  return spawned;
}

void Pipeline::round_trip_through_host() {
  const cl::CommandQueue& q = engine_->queue();
  struct Part {
    cl::Buffer* buffer;
    std::size_t bytes;
  };
  // The state a bounce hands to the next: what a host-side loop would have to see.
  const Part parts[] = {{&origin_, 16}, {&direction_, 16}, {&throughput_, 16}, {&alive_, 1}};
  std::vector<unsigned char> host;
  for (const Part& p : parts) {
    host.resize(p.bytes * count_);
    q.enqueueReadBuffer(*p.buffer, CL_TRUE, 0, host.size(), host.data());
    q.enqueueWriteBuffer(*p.buffer, CL_TRUE, 0, host.size(), host.data());
  }
}

void Pipeline::zero_radiance() {
  engine_->queue().enqueueFillBuffer(radiance_, cl_float4{}, 0, count_ * sizeof(cl_float4));
}

std::vector<cl_float4> Pipeline::read_radiance() {
  std::vector<cl_float4> out(count_);
  engine_->queue().enqueueReadBuffer(radiance_, CL_TRUE, 0, out.size() * sizeof(cl_float4),
                                     out.data());
  if (pixels_ == 0 || pixels_ == count_) return out;
  for (std::size_t k = pixels_; k < count_; ++k)
    for (int c = 0; c < 3; ++c) out[k % pixels_].s[c] += out[k].s[c];
  out.resize(pixels_);
  return out;
}

void Pipeline::allocate_lightmap(std::size_t texels) {
  lightmap_texels_ = std::max<std::size_t>(texels, 1);
  const cl::Context& ctx = engine_->context();
  lightmap_xyz_ = device_buffer<cl_uint>(ctx, 3 * lightmap_texels_);
  lightmap_rgb_ = device_buffer<cl_float4>(ctx, lightmap_texels_);
  engine_->queue().enqueueFillBuffer(lightmap_xyz_, cl_uint(0), 0,
                                     3 * lightmap_texels_ * sizeof(cl_uint));
  engine_->queue().enqueueFillBuffer(lightmap_rgb_, cl_float4{}, 0,
                                     lightmap_texels_ * sizeof(cl_float4));
}

std::vector<std::uint32_t> Pipeline::read_lightmap_xyz() {
  std::vector<std::uint32_t> out(3 * lightmap_texels_);
  engine_->queue().enqueueReadBuffer(lightmap_xyz_, CL_TRUE, 0, out.size() * 4, out.data());
  return out;
}

void Pipeline::upload_lightmap_rgb(const std::vector<cl_float4>& rgb) {
  if (rgb.size() != lightmap_texels_)
    throw ArgumentError("upload_lightmap_rgb: " + std::to_string(rgb.size()) + " texels for a " +
                        std::to_string(lightmap_texels_) + "-texel light map");
  engine_->queue().enqueueWriteBuffer(lightmap_rgb_, CL_TRUE, 0, rgb.size() * sizeof(cl_float4),
                                      rgb.data());
}

void Pipeline::allocate_records(std::uint32_t slots) {
  const cl::Context& ctx = engine_->context();
  deviation_ = device_buffer<float>(ctx, slots * count_);
  power_ = device_buffer<float>(ctx, slots * count_);
  engine_->queue().enqueueFillBuffer(power_, 0.0f, 0, slots * count_ * sizeof(float));
  engine_->queue().enqueueFillBuffer(deviation_, 0.0f, 0, slots * count_ * sizeof(float));
}

void Pipeline::read_records(std::vector<float>& deviation, std::vector<float>& power) {
  const std::size_t bytes = power_.getInfo<CL_MEM_SIZE>();
  deviation.resize(bytes / sizeof(float));
  power.resize(bytes / sizeof(float));
  engine_->queue().enqueueReadBuffer(deviation_, CL_TRUE, 0, bytes, deviation.data());
  engine_->queue().enqueueReadBuffer(power_, CL_TRUE, 0, bytes, power.data());
}

std::filesystem::path scene_directory() {
  return REFRACT_RENDER_SCENE_DIR;
}

World glass_sphere_world() {
  World w;
  // Squares 0.75 wide, shifted half a square in x: the camera (x = 0) and the sphere's centre
  // look down the middle of a column of squares, so no checker edge lies on the optical axis,
  // where the sphere would draw it as a seam from top to bottom.
  w.add_plane({0, 1, 0}, 0, checker, {0.8f, 0.8f, 0.75f});
  w.back().b = f4({0.375f, 0, 0});
  w.back().c = f4({0.08f, 0.08f, 0.1f}, 0.75f);
  w.add_sphere({0, 1, 0}, 1, 0);  // the glass, interface 0
  w.add_box({1.3f, 0, -2.6f}, {2.3f, 1.2f, -1.6f}, diffuse, {0.8f, 0.15f, 0.1f});
  w.add_sphere({-1.7f, 0.6f, -2.0f}, 0.6f, diffuse, {0.15f, 0.35f, 0.8f});
  const Vec sun = normalize({0.6f, 0.9f, 0.7f});
  w.env.sun_dir = f4(sun, std::cos(1.5f * float(std::numbers::pi) / 180));
  w.env.sun_colour = f4({1.5f, 1.42f, 1.3f}, 60.0f);
  w.env.sky_zenith = f4({0.12f, 0.25f, 0.65f}, 0.55f);
  w.env.sky_horizon = f4({0.55f, 0.62f, 0.75f}, 0);
  w.env.ambient = f4({0.14f, 0.16f, 0.2f}, 0);
  w.env.haze = 0.035f;
  w.camera = {{0, 1.45f, 5.2f}, {0, 1.0f, 0}, {0, 1, 0}, 40};
  return w;
}

World gold_sphere_world() {
  World w = glass_sphere_world();
  w.env.sky_zenith.s[3] = 0;  // a metal lets no sunlight through to its shadow
  return w;
}

PrismSetup prism_world(double design_index, double index_short, double index_long) {
  PrismSetup s;
  World& w = s.world;
  const double pi = std::numbers::pi;
  // A chequered table (the prism shows it refracted); on it a sheet of white paper under the
  // whole bench (a light map, texels 0.01 wide).
  w.add_plane({0, 1, 0}, 0, checker, {0.4f, 0.34f, 0.27f});
  w.back().c = f4({0.25f, 0.21f, 0.17f}, 0.5f);
  const float paper_y = 0.0015f;
  w.add_lightmap_rect({1.3f, paper_y, -1.1f}, {0, 1, 0}, {1, 0, 0}, 3.6f, 2.2f, 0.01f,
                      {0.85f, 0.85f, 0.82f});
  // Equilateral prism, apex towards +z, faces' outward normals at 30, 150 and 270 degrees in the
  // xz plane; side 1.2, height 1, standing just above the paper.
  const float side = 1.2f, inradius = side / (2 * std::sqrt(3.0f)), base_y = 0.003f;
  auto face = [&](float deg) {
    const float a = deg * float(pi) / 180;
    return f4({std::cos(a), 0, std::sin(a)}, inradius);
  };
  w.add_convex(
      {face(30), face(150), face(270), f4({0, 1, 0}, base_y + 1.0f), f4({0, -1, 0}, -base_y)}, 0);
  // Minimum deviation: inside, the ray runs parallel to the base (along +x); outside it meets
  // each face at theta = asin(n sin(A/2)) from the normal, and is turned by D = 2 theta - A.
  const double theta = std::asin(design_index * std::sin(pi / 6));
  const double in_angle = theta - pi / 6;  // above +x towards +z (entry face's normal at -30)
  s.beam_direction = {float(std::cos(in_angle)), 0, float(std::sin(in_angle))};
  // The deviation of the beam (fixed incidence theta on the entry face) for index m, in plan view:
  // in at theta, r1 = asin(sin(theta) / m), r2 = A - r1, out at asin(m sin(r2)) on the exit face.
  auto deviation = [&](double m) {
    const double r1 = std::asin(std::sin(theta) / m);
    return theta + std::asin(m * std::sin(pi / 3 - r1)) - pi / 3;
  };
  s.deviation_deg = deviation(design_index) * 180 / pi;
  s.deviation_short_deg = deviation(index_short) * 180 / pi;
  s.deviation_long_deg = deviation(index_long) * 180 / pi;
  // Direction of the middle of the spectrum (halfway between its ends' deviations).
  const double mid = in_angle - 0.5 * (deviation(index_short) + deviation(index_long));
  const Vec out_dir{float(std::cos(mid)), 0, float(std::sin(mid))};
  // The slit stands on the paper: 0.04 wide, 0.3 tall (the prism is 1.2 wide).
  const float beam_y = paper_y + s.slit_half_height;
  const Vec entry{-inradius / std::cos(float(pi) / 6), beam_y, 0};
  const Vec exit{inradius / std::cos(float(pi) / 6), beam_y, 0};
  s.beam_from = entry - 1.4f * s.beam_direction;
  // The lamp: a dark housing behind the slit, whose opening glows (an emitter the camera sees).
  const Vec across = normalize(cross(s.beam_direction, {0, 1, 0}));
  w.add_oriented_box(s.beam_from - 0.302f * s.beam_direction, s.beam_direction, 0.3f, 0.22f, 0,
                     0.45f, diffuse, {0.1f, 0.1f, 0.11f});
  w.add_rect(s.beam_from - 0.001f * s.beam_direction, s.beam_direction, across, s.slit_half_width,
             s.slit_half_height, emitter, {12, 12, 11});
  // The camera stands in front and to the left, so that the picture reads left to right: lamp,
  // beam, prism, the fan of colours on the paper, the spectrum on the screen.
  w.camera = {{-1.8f, 2.4f, 5.0f}, {0.6f, 0.3f, -1.0f}, {0, 1, 0}, 30};
  // The screen stands 5.2 units from the prism across the middle of the spectrum, its bottom on
  // the paper, turned half way from facing the prism towards the camera (the spectrum spreads
  // wider on it, by 1/cos of the angle, and the camera sees it less obliquely): a light map of
  // texels 0.005 wide.
  const Vec screen_centre = exit + 5.2f * out_dir;
  const Vec to_camera = normalize(
      Vec{w.camera.position.x - screen_centre.x, 0, w.camera.position.z - screen_centre.z});
  const Vec screen_normal = normalize(to_camera - out_dir);
  w.add_lightmap_rect({screen_centre.x, paper_y + 0.5f, screen_centre.z}, screen_normal,
                      normalize(cross({0, 1, 0}, screen_normal)), 0.7f, 0.5f, 0.005f,
                      {0.9f, 0.9f, 0.9f});
  // A darkened room: a dim lamp overhead (the "sun", a disc the glass reflects), a bright ceiling
  // straight above and dark walls (the sky: the glass shows them; they light nothing), some
  // ambient light.
  const Vec sun = normalize({-0.4f, 1.0f, 0.8f});
  w.env.sun_dir = f4(sun, std::cos(5.0f * float(pi) / 180));
  w.env.sun_colour = f4({0.1f, 0.1f, 0.105f}, 4.0f);
  w.env.sky_zenith = f4({0.7f, 0.7f, 0.75f}, 0.6f);
  w.env.sky_horizon = f4({0.02f, 0.02f, 0.025f}, 90.0f);
  w.env.ambient = f4({0.045f, 0.045f, 0.05f}, 6.0f);
  w.env.haze = 0.02f;
  return s;
}

World droplet_world() {
  World w;
  w.add_sphere({0, 0, 0}, 1, 0);
  w.camera = {{0, 0, 3}, {0, 0, 0}, {0, 1, 0}, 40};
  return w;
}

void write_png(const std::filesystem::path& path, int width, int height,
               const std::vector<std::uint8_t>& rgb) {
  if (rgb.size() != std::size_t(width) * std::size_t(height) * 3)
    throw ArgumentError("write_png: " + std::to_string(rgb.size()) + " bytes for " +
                        std::to_string(width) + "x" + std::to_string(height) + " RGB pixels");
  std::unique_ptr<FILE, int (*)(FILE*)> file(std::fopen(path.c_str(), "wb"), &std::fclose);
  if (!file) throw Error("cannot open '" + path.string() + "' for writing");
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!info) {
    png_destroy_write_struct(&png, nullptr);
    throw Error("libpng: cannot create a write structure for '" + path.string() + "'");
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    throw Error("libpng failed writing '" + path.string() + "'");
  }
  png_init_io(png, file.get());
  png_set_IHDR(png, info, png_uint_32(width), png_uint_32(height), 8, PNG_COLOR_TYPE_RGB,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  for (int y = 0; y < height; ++y)
    png_write_row(png, rgb.data() + std::size_t(y) * std::size_t(width) * 3);
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
}

Progress::Progress(std::string label, std::size_t total)
    : label_(std::move(label)),
      total_(std::max<std::size_t>(total, 1)),
      shown_(isatty(fileno(stderr)) == 1) {}

void Progress::step(std::size_t done) {
  if (!shown_) return;
  const int percent = int(100 * std::min(done, total_) / total_);
  if (percent == last_) return;
  last_ = percent;
  const int filled = percent * 30 / 100;
  std::fprintf(stderr, "\r%-10s [%.*s%*s] %3d%%", label_.c_str(), filled,
               "##############################", 30 - filled, "", percent);
  std::fflush(stderr);
}

void Progress::finish() {
  if (!shown_) return;
  step(total_);
  std::fprintf(stderr, "\n");
}

}  // namespace refract::render
