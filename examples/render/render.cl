// refract examples: the render pipeline's own kernels. The refraction itself is not here: between
// intersect() and spawn() the host enqueues refract's scene kernel (SceneTracer::enqueue), which
// reads the I and N this file writes and writes T, R, status and the Fresnel reflectance.
//
// Conventions (include/refract/conventions.hpp): I points towards the surface; N is the unit
// outward normal of the glass object, i.e. it points into the interface's `outside` material
// (medium 1, vacuum here). A ray inside the glass meets the surface with I·N > 0 and the library
// flips N and the index ratio itself, so intersect() never orients N by the ray.
//
// Rays live in these buffers across kernels (one element per ray):
//   origin, direction  float4 (w unused)       throughput  float4 (rgb weight; x for scalars)
//   alive              uchar (1: traced on)     hit         float4 (the surface point)
//   incident, normal   packed float3, the library's inputs (Layout::packed, float storage)
//   interface_index    int, the library's per-ray interface (used where the scene has several)

// ---- Objects ----
#define OBJ_SPHERE 0  // a.xyz centre, a.w radius
#define OBJ_PLANE 1   // a.xyz unit normal, a.w = d (points p with dot(n, p) = d); infinite
#define OBJ_CONVEX 2  // intersection of half-spaces dot(n, p) <= d, planes[first .. first+count)
#define OBJ_RECT 3    // a.xyz centre, b.xyz unit normal, c.xyz unit u axis; a.w, b.w half sizes

// info.y (what the surface does): >= 0 glass with that interface index; these otherwise:
#define SURF_DIFFUSE -1   // albedo
#define SURF_CHECKER -2   // checkerboard of albedo and c.xyz, squares c.w wide, offset by b.xyz
#define SURF_LIGHTMAP -3  // diffuse (albedo) rect lit by its light map: info.z first texel,
                          // info.w texels across (u), c.w texels up (v)
#define SURF_EMITTER -4   // emits albedo.xyz as radiance (the prism's slit); dark to light rays

typedef struct {
  float4 a, b, c, albedo;
  int4 info;  // type, surface, first plane, plane count
} object_t;

typedef struct {
  float4 sun_dir;      // towards the sun (unit); w: cos of the sun disc's angular radius
  float4 sun_colour;   // radiance of direct sunlight on a surface facing it; w: disc radiance
  float4 sky_zenith;   // w: fraction of sunlight a glass object lets through to its shadow
  float4 sky_horizon;  // w: light map exposure (light-map irradiance to radiance, albedo 1)
  float4 ambient;      // w: the sky's gradient, horizon to zenith, goes as up^w (0: sqrt(up))
  int lightmap_texels; // texels of all light maps together (the host's bookkeeping)
  int object_count;
  float haze;  // per unit distance: diffuse surfaces fade into the horizon colour (hides aliasing)
  int pad1;
} environment_t;

#define EPS 1e-4f
#define FAR 1e30f

// ---- Per-ray hash RNG: a counter-based generator, so rays need no stored state ----
inline uint pcg_hash(uint v) {
  uint state = v * 747796405u + 2891336453u;
  uint word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
  return (word >> 22u) ^ word;
}
inline float random01(uint ray, uint stream, uint seed) {
  uint h = pcg_hash(ray ^ pcg_hash(stream ^ pcg_hash(seed)));
  return (float)(h >> 8) * (1.0f / 16777216.0f);
}

// ---- Intersections: the nearest t > EPS along o + t d, with the outward normal there ----
inline bool hit_sphere(float3 o, float3 d, float4 s, float* t, float3* n) {
  float3 oc = o - s.xyz;
  float b = dot(oc, d), c = dot(oc, oc) - s.w * s.w;
  float disc = b * b - c;
  if (disc < 0.0f) return false;
  float q = sqrt(disc);
  float t0 = -b - q, t1 = -b + q;
  float th = t0 > EPS ? t0 : t1;
  if (th <= EPS || th >= *t) return false;
  *t = th;
  *n = (o + th * d - s.xyz) / s.w;
  return true;
}

inline bool hit_plane(float3 o, float3 d, float4 p, float* t, float3* n) {
  float denom = dot(p.xyz, d);
  if (fabs(denom) < 1e-8f) return false;
  float th = (p.w - dot(p.xyz, o)) / denom;
  if (th <= EPS || th >= *t) return false;
  *t = th;
  *n = p.xyz;
  return true;
}

// Slab clipping against every face: the ray is inside all half-spaces for t in [t_near, t_far].
// A ray starting inside (t_near <= EPS) leaves at t_far through that face, normal still outward.
inline bool hit_convex(float3 o, float3 d, __global const float4* planes, int first, int count,
                       float* t, float3* n) {
  float t_near = -FAR, t_far = FAR;
  float3 n_near = (float3)(0.0f), n_far = (float3)(0.0f);
  for (int i = 0; i < count; ++i) {
    float4 p = planes[first + i];
    float denom = dot(p.xyz, d), dist = p.w - dot(p.xyz, o);
    if (fabs(denom) < 1e-8f) {
      if (dist < 0.0f) return false;
      continue;
    }
    float th = dist / denom;
    if (denom < 0.0f) {
      if (th > t_near) t_near = th, n_near = p.xyz;
    } else {
      if (th < t_far) t_far = th, n_far = p.xyz;
    }
  }
  if (t_near > t_far) return false;
  float th = t_near > EPS ? t_near : t_far;
  if (th <= EPS || th >= *t) return false;
  *t = th;
  *n = t_near > EPS ? n_near : n_far;
  return true;
}

inline bool rect_uv(__global const object_t* r, float3 p, float2* uv) {
  float3 u_axis = r->c.xyz, v_axis = cross(r->b.xyz, r->c.xyz);
  float3 q = p - r->a.xyz;
  *uv = (float2)(dot(q, u_axis) / r->a.w, dot(q, v_axis) / r->b.w);  // [-1, 1] on the rect
  return fabs(uv->x) <= 1.0f && fabs(uv->y) <= 1.0f;
}

inline bool hit_rect(__global const object_t* r, float3 o, float3 d, float* t, float3* n) {
  float tt = *t;
  float3 nn;
  if (!hit_plane(o, d, (float4)(r->b.xyz, dot(r->b.xyz, r->a.xyz)), &tt, &nn)) return false;
  float2 uv;
  if (!rect_uv(r, o + tt * d, &uv)) return false;
  *t = tt;
  *n = nn;
  return true;
}

inline int nearest_hit(__global const object_t* objects, int count, __global const float4* planes,
                       float3 o, float3 d, float* t, float3* n) {
  int hit = -1;
  *t = FAR;
  for (int i = 0; i < count; ++i) {
    __global const object_t* ob = objects + i;
    bool h = false;
    switch (ob->info.x) {
      case OBJ_SPHERE:
        h = hit_sphere(o, d, ob->a, t, n);
        break;
      case OBJ_PLANE:
        h = hit_plane(o, d, ob->a, t, n);
        break;
      case OBJ_CONVEX:
        h = hit_convex(o, d, planes, ob->info.z, ob->info.w, t, n);
        break;
      case OBJ_RECT:
        h = hit_rect(ob, o, d, t, n);
        break;
    }
    if (h) hit = i;
  }
  return hit;
}

inline float3 sky(__constant environment_t* env, float3 d) {
  float up = clamp(d.y, 0.0f, 1.0f);
  float3 c = mix(env->sky_horizon.xyz, env->sky_zenith.xyz,
                 env->ambient.w > 0.0f ? pow(up, env->ambient.w) : sqrt(up));
  if (dot(d, env->sun_dir.xyz) > env->sun_dir.w) c += env->sun_colour.w;
  return c;
}

// CIE 1931 2-degree colour matching functions, the multi-lobe Gaussian fit of Wyman, Sloan and
// Shirley (JCGT 2(2), 2013): within a few percent of the tables, no table to upload.
inline float3 cie_xyz(float nm) {
  float t1 = (nm - 442.0f) * (nm < 442.0f ? 0.0624f : 0.0374f);
  float t2 = (nm - 599.8f) * (nm < 599.8f ? 0.0264f : 0.0323f);
  float t3 = (nm - 501.1f) * (nm < 501.1f ? 0.0490f : 0.0382f);
  float x = 0.362f * exp(-0.5f * t1 * t1) + 1.056f * exp(-0.5f * t2 * t2) -
            0.065f * exp(-0.5f * t3 * t3);
  float t4 = (nm - 568.8f) * (nm < 568.8f ? 0.0213f : 0.0247f);
  float t5 = (nm - 530.9f) * (nm < 530.9f ? 0.0613f : 0.0322f);
  float y = 0.821f * exp(-0.5f * t4 * t4) + 0.286f * exp(-0.5f * t5 * t5);
  float t6 = (nm - 437.0f) * (nm < 437.0f ? 0.0845f : 0.0278f);
  float t7 = (nm - 459.0f) * (nm < 459.0f ? 0.0385f : 0.0725f);
  float z = 1.217f * exp(-0.5f * t6 * t6) + 0.681f * exp(-0.5f * t7 * t7);
  return (float3)(x, y, z);
}

// ---- Ray generation ----
// Pinhole camera: cam_pos, then the image plane's centre direction and half-extent axes.
// count = width * height * 2^split rays: ray k is a twin of pixel k % (width * height); the
// twins of a pixel share its jittered ray and start with throughput 1 / 2^split (spawn() splits
// them at the first `split` glass hits).
__kernel void camera_rays(__global float4* origin, __global float4* direction,
                          __global float4* throughput, __global uchar* alive, int width,
                          int height, float4 cam_pos, float4 cam_forward, float4 cam_right,
                          float4 cam_up, uint seed, int count, float twin_weight) {
  int k = get_global_id(0);
  if (k >= count) return;
  int pixel = k % (width * height);
  int px = pixel % width, py = pixel / width;
  // Jitter inside the pixel: the samples of several passes antialias the edges.
  float sx = (px + random01(pixel, 0, seed)) / width * 2.0f - 1.0f;
  float sy = 1.0f - (py + random01(pixel, 1, seed)) / height * 2.0f;
  float3 d = normalize(cam_forward.xyz + sx * cam_right.xyz + sy * cam_up.xyz);
  origin[k] = cam_pos;
  direction[k] = (float4)(d, 0.0f);
  throughput[k] = (float4)(twin_weight, twin_weight, twin_weight, 0.0f);
  alive[k] = 1;
}

// A beam of white light through a slit: origins uniform on a rectangle around beam.xyz, beam.w
// wide (half-width) horizontally and slit_half_height tall; directions along beam_dir
// (horizontal) in plan view, tilted up or down by an angle whose tangent is uniform in
// [-tan_spread, tan_spread] (the lamp's filament seen through the slit); vacuum wavelengths
// uniform in [lo_nm, hi_nm].
__kernel void beam_rays(__global float4* origin, __global float4* direction,
                        __global float4* throughput, __global uchar* alive,
                        __global float* wavelength, int count, float4 beam, float4 beam_dir,
                        float slit_half_height, float tan_spread, float lo_nm, float hi_nm,
                        uint seed) {
  int k = get_global_id(0);
  if (k >= count) return;
  float3 up = (float3)(0, 1, 0);
  float3 across = normalize(cross(beam_dir.xyz, up));
  float u = 2.0f * random01(k, 0, seed) - 1.0f, v = 2.0f * random01(k, 1, seed) - 1.0f;
  float tilt = tan_spread * (2.0f * random01(k, 3, seed) - 1.0f);
  float3 d = normalize(beam_dir.xyz + tilt * up);
  origin[k] = (float4)(beam.xyz + u * beam.w * across + v * slit_half_height * up, 0.0f);
  direction[k] = (float4)(d, 0.0f);
  throughput[k] = (float4)(1.0f, 1.0f, 1.0f, 0.0f);
  alive[k] = 1;
  wavelength[k] = lo_nm + (hi_nm - lo_nm) * random01(k, 2, seed);
}

// Parallel rays along -z onto the unit sphere at the origin, area-uniform over its disc: each ray
// stands for the same power, so the histogram needs no weighting by impact parameter.
__kernel void droplet_rays(__global float4* origin, __global float4* direction,
                           __global float4* throughput, __global uchar* alive, int count,
                           uint seed) {
  int k = get_global_id(0);
  if (k >= count) return;
  float r = sqrt(random01(k, 0, seed)), phi = 6.2831853f * random01(k, 1, seed);
  origin[k] = (float4)(r * cos(phi), r * sin(phi), 3.0f, 0.0f);
  direction[k] = (float4)(0.0f, 0.0f, -1.0f, 0.0f);
  throughput[k] = (float4)(1.0f, 1.0f, 1.0f, 0.0f);
  alive[k] = 1;
}

inline int lightmap_texel(__global const object_t* ob, float2 uv) {
  int w = ob->info.w, h = (int)ob->c.w;
  int tx = clamp((int)((uv.x * 0.5f + 0.5f) * w), 0, w - 1);
  int ty = clamp((int)((uv.y * 0.5f + 0.5f) * h), 0, h - 1);
  return ob->info.z + ty * w + tx;
}

// ---- Intersection and shading ----
// mode 0 (camera): a ray ending on a diffuse surface or the sky adds throughput x radiance to its
//   pixel's accumulator (ray k is pixel k) and dies.
// mode 1 (light): a ray ending on a light-map surface (the prism's paper and screen) adds its
//   wavelength's CIE XYZ to the texel it hits (fixed point, atomics: many rays share a texel) and
//   dies; elsewhere it just dies.
// mode 2 (plain): rays not on glass die without a trace (the droplet's histogram is spawn's job).
// Rays on glass get I, N, the hit point and the interface index for the library's trace. Dead rays
// get I = N = 0, which the library reports as invalid (status 2) and which spawn() ignores.
__kernel void intersect(__global const float4* origin, __global const float4* direction,
                        __global const float4* throughput, __global uchar* alive,
                        __global float* incident, __global float* normal, __global float4* hit,
                        __global int* interface_index, __global const object_t* objects,
                        __global const float4* planes, __constant environment_t* env,
                        __global float4* radiance, __global const float* wavelength,
                        __global uint* lightmap_xyz, __global const float4* lightmap_rgb,
                        int count, int mode) {
  int k = get_global_id(0);
  if (k >= count) return;
  float3 zero = (float3)(0.0f);
  if (!alive[k]) {
    vstore3(zero, k, incident);
    vstore3(zero, k, normal);
    return;
  }
  float3 o = origin[k].xyz, d = direction[k].xyz;
  float t;
  float3 n;
  int obj = nearest_hit(objects, env->object_count, planes, o, d, &t, &n);
  int surface = obj >= 0 ? objects[obj].info.y : SURF_DIFFUSE;
  if (obj >= 0 && surface >= 0) {
    vstore3(d, k, incident);
    vstore3(n, k, normal);
    hit[k] = (float4)(o + t * d, 0.0f);
    interface_index[k] = surface;
    return;
  }
  alive[k] = 0;
  vstore3(zero, k, incident);
  vstore3(zero, k, normal);
  if (mode == 2) return;
  float3 p = o + t * d;
  __global const object_t* ob = objects + obj;
  if (mode == 1) {
    float2 uv;
    if (obj < 0 || surface != SURF_LIGHTMAP || !rect_uv(ob, p, &uv)) return;
    float3 xyz = cie_xyz(wavelength[k]) * throughput[k].x;
    __global uint* texel = lightmap_xyz + 3 * lightmap_texel(ob, uv);
    atomic_add(texel + 0, (uint)(xyz.x * 1024.0f + 0.5f));
    atomic_add(texel + 1, (uint)(xyz.y * 1024.0f + 0.5f));
    atomic_add(texel + 2, (uint)(xyz.z * 1024.0f + 0.5f));
    return;
  }
  float3 colour;
  if (obj < 0) {
    colour = sky(env, d);
  } else if (surface == SURF_EMITTER) {
    colour = mix(env->sky_horizon.xyz, ob->albedo.xyz, exp(-env->haze * t));
  } else {
    float3 albedo = ob->albedo.xyz;
    if (surface == SURF_CHECKER) {
      float s = ob->c.w;
      float3 q = p - ob->b.xyz;
      int cx = (int)floor(q.x / s), cz = (int)floor(q.z / s);
      if ((cx + cz) & 1) albedo = ob->c.xyz;
    }
    if (dot(n, d) > 0.0f) n = -n;
    float3 l = env->sun_dir.xyz;
    float lambert = max(dot(n, l), 0.0f);
    if (lambert > 0.0f) {
      float ts;
      float3 ns;
      int blocker = nearest_hit(objects, env->object_count, planes, p + 1e-3f * n, l, &ts, &ns);
      // A glass object's shadow would hold its caustic; tracing that needs light paths, so the
      // shadow is only dimmed (sky_zenith.w of the light gets through).
      if (blocker >= 0) lambert *= objects[blocker].info.y >= 0 ? env->sky_zenith.w : 0.0f;
    }
    colour = albedo * (env->ambient.xyz + lambert * env->sun_colour.xyz);
    if (surface == SURF_LIGHTMAP) {
      float2 uv;
      rect_uv(ob, p, &uv);
      colour += albedo * lightmap_rgb[lightmap_texel(ob, uv)].xyz * env->sky_horizon.w;
    }
    colour = mix(env->sky_horizon.xyz, colour, exp(-env->haze * t));
  }
  radiance[k] += (float4)(throughput[k].xyz * colour, 0.0f);
}

// ---- The next ray from the library's outputs ----
// status 0: reflect with probability F (the Fresnel reflectance), else transmit; the estimator's
// weight F / F = 1 leaves the throughput unchanged. status 1 (no T: TIR, or a conductor): R,
// weighted by the reflectance (1 under TIR; a metal's own at the ray's wavelength). status 2:
// the ray had no glass hit (dead) or invalid input: it dies.
// Splitting (camera rays, bounce < split): the 2^split twins of a pixel (ray k is twin
// k / pixels) take both branches instead of choosing one: bit `bounce` of the twin number says
// which, and the weight is 2F (reflected) or 2(1 - F) (transmitted), so the twins together carry
// F and 1 - F exactly; under TIR the reflecting twin carries 2 and the other dies.
__kernel void spawn(__global float4* origin, __global float4* direction,
                    __global float4* throughput, __global uchar* alive,
                    __global const float4* hit, __global const float* normal,
                    __global const float* transmitted, __global const float* reflected,
                    __global const uchar* status, __global const float* reflectance, int count,
                    uint seed, uint bounce, uint split, int pixels) {
  int k = get_global_id(0);
  if (k >= count || !alive[k]) return;
  uchar s = status[k];
  if (s > 1) {
    alive[k] = 0;
    return;
  }
  bool reflect;
  if (bounce < split) {
    reflect = (((uint)(k / pixels) >> bounce) & 1u) == 0u;
    float f = reflectance[k];
    float w = 2.0f * (reflect ? f : (s == 1 ? 0.0f : 1.0f - f));
    if (!(w > 0.0f)) {
      alive[k] = 0;
      return;
    }
    throughput[k] *= w;
  } else {
    reflect = s == 1 || random01(k, 16 + bounce, seed) < reflectance[k];
    if (s == 1) throughput[k] *= reflectance[k];
  }
  float3 d = reflect ? vload3(k, reflected) : vload3(k, transmitted);
  float3 n = vload3(k, normal);
  // Leave the surface on the side the new ray travels into, so it does not hit it again at t ~ 0.
  float side = dot(d, n) >= 0.0f ? 1.0f : -1.0f;
  origin[k] = (float4)(hit[k].xyz + side * 2.0f * EPS * n, 0.0f);
  direction[k] = (float4)(d, 0.0f);
}

// The droplet follows both rays with weights. At the entry (bounce 0) the external reflection is
// recorded (slot 0) and the ray goes on refracted with 1 - F; at every later hit the refracted,
// outgoing part is recorded (slot bounce: 1 = no internal reflection, 2 = one, 3 = two) and the
// ray goes on internally reflected with F. Records: deviation (degrees, between the incoming
// direction (0,0,-1) and the outgoing one) and power.
__kernel void droplet_spawn(__global float4* origin, __global float4* direction,
                            __global float4* throughput, __global uchar* alive,
                            __global const float4* hit, __global const float* normal,
                            __global const float* transmitted, __global const float* reflected,
                            __global const uchar* status, __global const float* reflectance,
                            __global float* deviation, __global float* power, int count,
                            uint bounce, uint slots) {
  int k = get_global_id(0);
  if (k >= count || !alive[k]) return;
  uchar s = status[k];
  if (s > 1) {
    alive[k] = 0;
    return;
  }
  float f = reflectance[k], w = throughput[k].x;
  float3 r = vload3(k, reflected), t = vload3(k, transmitted);
  float3 out = bounce == 0 ? r : t;
  float out_power = bounce == 0 ? w * f : (s == 1 ? 0.0f : w * (1.0f - f));
  if (bounce < slots) {
    deviation[slots * k + bounce] = degrees(acos(clamp(-out.z, -1.0f, 1.0f)));
    power[slots * k + bounce] = out_power;
  }
  float3 d = bounce == 0 ? t : r;
  float carry = bounce == 0 ? w * (1.0f - f) : w * f;
  if (bounce == 0 && s == 1) alive[k] = 0;  // cannot happen entering water from vacuum
  float3 n = vload3(k, normal);
  float side = dot(d, n) >= 0.0f ? 1.0f : -1.0f;
  origin[k] = (float4)(hit[k].xyz + side * 2.0f * EPS * n, 0.0f);
  direction[k] = (float4)(d, 0.0f);
  throughput[k] = (float4)(carry, carry, carry, 0.0f);
}
