/*
 * plenosim_embree.c: implementation of plenosim_embree.h for Embree 3 and Embree 4.
 *
 * Define PLENOSIM_EMBREE4 to compile against <embree4/rtcore.h>; otherwise <embree3/rtcore.h> is used.
 * The differences handled here:
 *   - Embree 3 queries take an RTCIntersectContext (rtcInitIntersectContext) as second argument;
 *   - Embree 4 queries take RTCIntersectArguments / RTCOccludedArguments as last argument.
 * Everything else this shim uses (devices, error callbacks, scenes, triangle geometry, buffers)
 * has the same signatures in both versions.
 */
#ifdef PLENOSIM_EMBREE4
#include <embree4/rtcore.h>
#if !defined(RTC_VERSION_MAJOR) || RTC_VERSION_MAJOR != 4
#error "PLENOSIM_EMBREE4 is defined but <embree4/rtcore.h> is not Embree 4"
#endif
#else
#include <embree3/rtcore.h>
#if !defined(RTC_VERSION_MAJOR) || RTC_VERSION_MAJOR != 3
#error "<embree3/rtcore.h> is not Embree 3"
#endif
#endif

#include "plenosim_embree.h"

#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

struct pse_device {
  RTCDevice device;
  /* Reference count: one for the owner, one per live scene (the error state must outlive them). */
  atomic_int refs;
  /* Error state written by Embree's error callback (any thread), read by pse_device_take_error. */
  pthread_mutex_t lock;
  pse_error first_error;
};

struct pse_scene {
  RTCScene scene;
  pse_device *device;
  /* Rays per coherent packet: 16 where the device traces 16-ray packets natively (AVX-512),
   * else 8 (AVX2 emulates 16-ray packets as two halves and measured slower than 8-ray ones). */
  int32_t packet_width;
};

static void pse_copy_message(pse_error *err, int32_t code, const char *message) {
  err->code = code;
  if (message == NULL) {
    message = "";
  }
  strncpy(err->message, message, PSE_ERROR_MESSAGE_LEN - 1);
  err->message[PSE_ERROR_MESSAGE_LEN - 1] = '\0';
}

static void pse_error_callback(void *user_ptr, enum RTCError code, const char *message) {
  pse_device *dev = (pse_device *)user_ptr;
  if (dev == NULL || code == RTC_ERROR_NONE) {
    return;
  }
  pthread_mutex_lock(&dev->lock);
  /* Keep the first error: later ones are usually consequences of it. */
  if (dev->first_error.code == PSE_ERROR_NONE) {
    pse_copy_message(&dev->first_error, (int32_t)code, message);
  }
  pthread_mutex_unlock(&dev->lock);
}

static void pse_record(pse_device *dev, int32_t code, const char *message) {
  pthread_mutex_lock(&dev->lock);
  if (dev->first_error.code == PSE_ERROR_NONE) {
    pse_copy_message(&dev->first_error, code, message);
  }
  pthread_mutex_unlock(&dev->lock);
}

static void pse_device_unref(pse_device *dev) {
  if (atomic_fetch_sub(&dev->refs, 1) == 1) {
    rtcReleaseDevice(dev->device);
    pthread_mutex_destroy(&dev->lock);
    free(dev);
  }
}

int32_t pse_embree_major_version(void) { return RTC_VERSION_MAJOR; }

pse_device *pse_device_new(const char *config, pse_error *err_out) {
  pse_device *dev = (pse_device *)calloc(1, sizeof(pse_device));
  if (dev == NULL) {
    if (err_out != NULL) {
      pse_copy_message(err_out, PSE_ERROR_OUT_OF_MEMORY, "pse_device_new: out of memory");
    }
    return NULL;
  }
  dev->device = rtcNewDevice(config);
  if (dev->device == NULL) {
    if (err_out != NULL) {
      enum RTCError code = rtcGetDeviceError(NULL);
      pse_copy_message(err_out, code == RTC_ERROR_NONE ? PSE_ERROR_UNKNOWN : (int32_t)code,
                       "rtcNewDevice failed (invalid config string or unsupported CPU)");
    }
    free(dev);
    return NULL;
  }
  pthread_mutex_init(&dev->lock, NULL);
  atomic_init(&dev->refs, 1);
  dev->first_error.code = PSE_ERROR_NONE;
  dev->first_error.message[0] = '\0';
  rtcSetDeviceErrorFunction(dev->device, pse_error_callback, dev);
  return dev;
}

void pse_device_release(pse_device *device) {
  if (device != NULL) {
    pse_device_unref(device);
  }
}

int32_t pse_device_take_error(pse_device *device, pse_error *err_out) {
  if (device == NULL) {
    return PSE_ERROR_SHIM;
  }
  enum RTCError pending = rtcGetDeviceError(device->device);
  pthread_mutex_lock(&device->lock);
  if (device->first_error.code == PSE_ERROR_NONE && pending != RTC_ERROR_NONE) {
    pse_copy_message(&device->first_error, (int32_t)pending, "rtcGetDeviceError reported an error");
  }
  int32_t code = device->first_error.code;
  if (err_out != NULL) {
    *err_out = device->first_error;
  }
  device->first_error.code = PSE_ERROR_NONE;
  device->first_error.message[0] = '\0';
  pthread_mutex_unlock(&device->lock);
  return code;
}

pse_scene *pse_scene_new(pse_device *device) {
  if (device == NULL) {
    return NULL;
  }
  pse_scene *s = (pse_scene *)calloc(1, sizeof(pse_scene));
  if (s == NULL) {
    pse_record(device, PSE_ERROR_OUT_OF_MEMORY, "pse_scene_new: out of memory");
    return NULL;
  }
  s->scene = rtcNewScene(device->device);
  if (s->scene == NULL) {
    pse_record(device, PSE_ERROR_UNKNOWN, "rtcNewScene failed");
    free(s);
    return NULL;
  }
  rtcSetSceneBuildQuality(s->scene, RTC_BUILD_QUALITY_HIGH);
  /* Robust traversal: no missed hits on shared edges of watertight meshes. */
  rtcSetSceneFlags(s->scene, RTC_SCENE_FLAG_ROBUST);
  s->packet_width =
      rtcGetDeviceProperty(device->device, RTC_DEVICE_PROPERTY_NATIVE_RAY16_SUPPORTED) ? 16 : 8;
  atomic_fetch_add(&device->refs, 1);
  s->device = device;
  return s;
}

void pse_scene_release(pse_scene *scene) {
  if (scene != NULL) {
    rtcReleaseScene(scene->scene);
    pse_device_unref(scene->device);
    free(scene);
  }
}

int32_t pse_scene_add_triangle_mesh(pse_scene *scene, const float *vertices, size_t n_vertices,
                                    const uint32_t *indices, size_t n_triangles,
                                    uint32_t *geom_id_out) {
  if (scene == NULL || vertices == NULL || indices == NULL || geom_id_out == NULL) {
    return PSE_ERROR_INVALID_ARGUMENT;
  }
  for (size_t i = 0; i < 3 * n_triangles; ++i) {
    if (indices[i] >= n_vertices) {
      pse_record(scene->device, PSE_ERROR_INVALID_ARGUMENT,
                 "pse_scene_add_triangle_mesh: vertex index out of range");
      return PSE_ERROR_INVALID_ARGUMENT;
    }
  }
  RTCGeometry geom = rtcNewGeometry(scene->device->device, RTC_GEOMETRY_TYPE_TRIANGLE);
  if (geom == NULL) {
    return PSE_ERROR_UNKNOWN;
  }
  /* rtcSetNewGeometryBuffer allocates with the padding Embree needs for its vector loads. */
  float *vb = (float *)rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                               3 * sizeof(float), n_vertices);
  uint32_t *ib = (uint32_t *)rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                     3 * sizeof(uint32_t), n_triangles);
  if (vb == NULL || ib == NULL) {
    rtcReleaseGeometry(geom);
    return PSE_ERROR_OUT_OF_MEMORY;
  }
  memcpy(vb, vertices, 3 * sizeof(float) * n_vertices);
  memcpy(ib, indices, 3 * sizeof(uint32_t) * n_triangles);
  rtcCommitGeometry(geom);
  unsigned int id = rtcAttachGeometry(scene->scene, geom);
  /* The scene holds its own reference now. */
  rtcReleaseGeometry(geom);
  if (id == RTC_INVALID_GEOMETRY_ID) {
    return PSE_ERROR_UNKNOWN;
  }
  *geom_id_out = id;
  return PSE_ERROR_NONE;
}

int32_t pse_scene_commit(pse_scene *scene) {
  if (scene == NULL) {
    return PSE_ERROR_INVALID_ARGUMENT;
  }
  rtcCommitScene(scene->scene);
  enum RTCError code = rtcGetDeviceError(scene->device->device);
  if (code != RTC_ERROR_NONE) {
    pse_record(scene->device, (int32_t)code, "rtcCommitScene failed");
    return (int32_t)code;
  }
  pthread_mutex_lock(&scene->device->lock);
  int32_t recorded = scene->device->first_error.code;
  pthread_mutex_unlock(&scene->device->lock);
  return recorded;
}

static void pse_fill_ray(struct RTCRay *r, const pse_ray *in) {
  r->org_x = in->org[0];
  r->org_y = in->org[1];
  r->org_z = in->org[2];
  r->tnear = in->tnear;
  r->dir_x = in->dir[0];
  r->dir_y = in->dir[1];
  r->dir_z = in->dir[2];
  r->time = 0.0f;
  r->tfar = in->tfar;
  r->mask = 0xFFFFFFFFu;
  r->id = 0;
  r->flags = 0;
}

static void pse_intersect_one(RTCScene scene, const pse_ray *ray, pse_hit *out) {
  struct RTCRayHit rh;
  pse_fill_ray(&rh.ray, ray);
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
#ifdef PLENOSIM_EMBREE4
  struct RTCIntersectArguments args;
  rtcInitIntersectArguments(&args);
  rtcIntersect1(scene, &rh, &args);
#else
  struct RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  rtcIntersect1(scene, &ctx, &rh);
#endif
  out->geom_id = rh.hit.geomID;
  out->prim_id = rh.hit.primID;
  out->t = rh.ray.tfar;
  out->u = rh.hit.u;
  out->v = rh.hit.v;
  out->ng[0] = rh.hit.Ng_x;
  out->ng[1] = rh.hit.Ng_y;
  out->ng[2] = rh.hit.Ng_z;
}

static int32_t pse_occluded_one(RTCScene scene, const pse_ray *ray) {
  struct RTCRay r;
  pse_fill_ray(&r, ray);
#ifdef PLENOSIM_EMBREE4
  struct RTCOccludedArguments args;
  rtcInitOccludedArguments(&args);
  rtcOccluded1(scene, &r, &args);
#else
  struct RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  rtcOccluded1(scene, &ctx, &r);
#endif
  /* Embree sets tfar to -inf when the ray is occluded. */
  return (isinf(r.tfar) && r.tfar < 0.0f) ? 1 : 0;
}

void pse_intersect1(const pse_scene *scene, const pse_ray *ray, pse_hit *hit_out) {
  pse_intersect_one(scene->scene, ray, hit_out);
}

/* CALL##W (rtcIntersectW or rtcOccludedW) on packet `r` flagged coherent: Embree 4 takes its
 * query arguments (ARGS, initialised by INIT) last, Embree 3 an intersect context second. */
#ifdef PLENOSIM_EMBREE4
#define PSE_COHERENT(CALL, ARGS, INIT, W, valid, scene, r)                                      \
  do {                                                                                       \
    struct ARGS args;                                                                        \
    INIT(&args);                                                                             \
    args.flags = RTC_RAY_QUERY_FLAG_COHERENT;                                                \
    CALL##W(valid, scene, r, &args);                                                         \
  } while (0)
#else
#define PSE_COHERENT(CALL, ARGS, INIT, W, valid, scene, r)                                      \
  do {                                                                                       \
    struct RTCIntersectContext ctx;                                                          \
    rtcInitIntersectContext(&ctx);                                                           \
    ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;                                         \
    CALL##W(valid, scene, &ctx, r);                                                          \
  } while (0)
#endif
#define PSE_COHERENT_QUERY(W, valid, scene, rh)                                                 \
  PSE_COHERENT(rtcIntersect, RTCIntersectArguments, rtcInitIntersectArguments, W, valid, scene, rh)
#define PSE_COHERENT_OCCLUSION(W, valid, scene, r)                                              \
  PSE_COHERENT(rtcOccluded, RTCOccludedArguments, rtcInitOccludedArguments, W, valid, scene, r)

/* Fills lane k of ray packet `r` from ray fields. */
#define PSE_FILL_RAY_LANE(r, k, ox, oy, oz, t0, dx, dy, dz, t1)                                 \
  do {                                                                                       \
    (r).org_x[k] = (ox);                                                                     \
    (r).org_y[k] = (oy);                                                                     \
    (r).org_z[k] = (oz);                                                                     \
    (r).tnear[k] = (t0);                                                                     \
    (r).dir_x[k] = (dx);                                                                     \
    (r).dir_y[k] = (dy);                                                                     \
    (r).dir_z[k] = (dz);                                                                     \
    (r).time[k] = 0.0f;                                                                      \
    (r).tfar[k] = (t1);                                                                      \
    (r).mask[k] = 0xFFFFFFFFu;                                                               \
    (r).id[k] = 0;                                                                           \
    (r).flags[k] = 0;                                                                        \
  } while (0)

/* Fills lane k of packet `rh` from ray fields and marks its hit invalid. */
#define PSE_FILL_LANE(rh, k, ox, oy, oz, t0, dx, dy, dz, t1)                                    \
  do {                                                                                       \
    PSE_FILL_RAY_LANE((rh).ray, k, ox, oy, oz, t0, dx, dy, dz, t1);                          \
    (rh).hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;                                            \
    (rh).hit.primID[k] = RTC_INVALID_GEOMETRY_ID;                                            \
    (rh).hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;                                         \
  } while (0)

/* Fills the W lanes of packet `r` (FILL: PSE_FILL_LANE for a ray-hit packet, PSE_FILL_RAY_LANE for
 * a ray packet) from rays i0 .. i0 + n of structure of arrays `rays`, over [0, inf), and their
 * `valid` flags; lanes past n repeat ray i0 and are masked out. */
#define PSE_FILL_SOA(W, FILL, r, valid, rays, i0, n)                                            \
  do {                                                                                       \
    for (size_t k = 0; k < W; ++k) {                                                         \
      const size_t i = (i0) + (k < (n) ? k : 0);                                             \
      (valid)[k] = k < (n) ? -1 : 0;                                                         \
      FILL(r, k, (rays)->org_x[i], (rays)->org_y[i], (rays)->org_z[i], 0.0f,                 \
           (rays)->dir_x[i], (rays)->dir_y[i], (rays)->dir_z[i], INFINITY);                  \
    }                                                                                        \
  } while (0)

/* pse_intersect_packet##W: up to W rays (AoS) as one Embree packet, flagged coherent (packet
 * traversal): the same hits as single queries bit for bit in robust mode; for coherent rays faster
 * than single queries, for random rays into a large mesh several times slower (see BENCHMARKS.md).
 * Inactive lanes repeat ray 0 (finite numbers) and are masked out.
 * pse_surface_points_packet##W: the same for rays given as structure of arrays (from index i0 over
 * [0, inf)), writing only the fields shading reads. pse_occluded_packet##W: occlusion of such rays
 * (Embree sets an occluded ray's tfar to -inf). */
#define PSE_DEFINE_PACKETS(W)                                                                   \
  static void pse_intersect_packet##W(RTCScene scene, const pse_ray *rays, pse_hit *out,       \
                                      size_t n) {                                            \
    struct RTCRayHit##W rh __attribute__((aligned(64)));                                     \
    int valid[W];                                                                            \
    for (size_t k = 0; k < W; ++k) {                                                         \
      const pse_ray *in = &rays[k < n ? k : 0];                                              \
      valid[k] = k < n ? -1 : 0;                                                             \
      PSE_FILL_LANE(rh, k, in->org[0], in->org[1], in->org[2], in->tnear, in->dir[0],        \
                    in->dir[1], in->dir[2], in->tfar);                                       \
    }                                                                                        \
    PSE_COHERENT_QUERY(W, valid, scene, &rh);                                                \
    for (size_t k = 0; k < n; ++k) {                                                         \
      out[k].geom_id = rh.hit.geomID[k];                                                     \
      out[k].prim_id = rh.hit.primID[k];                                                     \
      out[k].t = rh.ray.tfar[k];                                                             \
      out[k].u = rh.hit.u[k];                                                                \
      out[k].v = rh.hit.v[k];                                                                \
      out[k].ng[0] = rh.hit.Ng_x[k];                                                         \
      out[k].ng[1] = rh.hit.Ng_y[k];                                                         \
      out[k].ng[2] = rh.hit.Ng_z[k];                                                         \
    }                                                                                        \
  }                                                                                          \
  static void pse_surface_points_packet##W(RTCScene scene, const pse_rays_soa *rays,         \
                                           size_t i0, size_t n, const pse_points_soa *out) { \
    struct RTCRayHit##W rh __attribute__((aligned(64)));                                     \
    int valid[W];                                                                            \
    PSE_FILL_SOA(W, PSE_FILL_LANE, rh, valid, rays, i0, n);                                  \
    PSE_COHERENT_QUERY(W, valid, scene, &rh);                                                \
    for (size_t k = 0; k < n; ++k) {                                                         \
      out->geom_id[i0 + k] = rh.hit.geomID[k];                                               \
      out->prim_id[i0 + k] = rh.hit.primID[k];                                               \
      out->u[i0 + k] = rh.hit.u[k];                                                          \
      out->v[i0 + k] = rh.hit.v[k];                                                          \
    }                                                                                        \
  }                                                                                          \
  static void pse_occluded_packet##W(RTCScene scene, const pse_rays_soa *rays, size_t i0,     \
                                     size_t n, uint8_t *out) {                               \
    struct RTCRay##W r __attribute__((aligned(64)));                                         \
    int valid[W];                                                                            \
    PSE_FILL_SOA(W, PSE_FILL_RAY_LANE, r, valid, rays, i0, n);                               \
    PSE_COHERENT_OCCLUSION(W, valid, scene, &r);                                             \
    for (size_t k = 0; k < n; ++k) {                                                         \
      out[i0 + k] = (isinf(r.tfar[k]) && r.tfar[k] < 0.0f) ? 1 : 0;                         \
    }                                                                                        \
  }

PSE_DEFINE_PACKETS(8)
PSE_DEFINE_PACKETS(16)

/* Calls PACKET##16 or PACKET##8 (the scene's packet width) on each packet of the n rays, with the
 * arguments after PACKET: in them `i` is the packet's first ray and `m` its ray count. */
#define PSE_EACH_PACKET(scene, n, PACKET, ...)                                                  \
  do {                                                                                       \
    const size_t w = (size_t)(scene)->packet_width;                                          \
    for (size_t i = 0; i < (n); i += w) {                                                    \
      const size_t m = (n) - i < w ? (n) - i : w;                                            \
      if (w == 16) {                                                                         \
        PACKET##16(__VA_ARGS__);                                                             \
      } else {                                                                               \
        PACKET##8(__VA_ARGS__);                                                              \
      }                                                                                      \
    }                                                                                        \
  } while (0)

void pse_intersect_batch(const pse_scene *scene, const pse_ray *rays, pse_hit *hits_out, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    pse_intersect_one(scene->scene, &rays[i], &hits_out[i]);
  }
}

void pse_intersect_packets(const pse_scene *scene, const pse_ray *rays, pse_hit *hits_out,
                           size_t n) {
  PSE_EACH_PACKET(scene, n, pse_intersect_packet, scene->scene, &rays[i], &hits_out[i], m);
}

void pse_surface_points_packets(const pse_scene *scene, const pse_rays_soa *rays, size_t n,
                                const pse_points_soa *out) {
  PSE_EACH_PACKET(scene, n, pse_surface_points_packet, scene->scene, rays, i, m, out);
}

void pse_occluded_packets(const pse_scene *scene, const pse_rays_soa *rays, size_t n,
                          uint8_t *occluded_out) {
  PSE_EACH_PACKET(scene, n, pse_occluded_packet, scene->scene, rays, i, m, occluded_out);
}

int32_t pse_scene_packet_width(const pse_scene *scene) { return scene->packet_width; }

int32_t pse_occluded1(const pse_scene *scene, const pse_ray *ray) {
  return pse_occluded_one(scene->scene, ray);
}

void pse_occluded_batch(const pse_scene *scene, const pse_ray *rays, uint8_t *occluded_out,
                        size_t n) {
  for (size_t i = 0; i < n; ++i) {
    occluded_out[i] = (uint8_t)pse_occluded_one(scene->scene, &rays[i]);
  }
}
