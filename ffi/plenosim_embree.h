/*
 * plenosim_embree.h: the narrow C API plenosim uses to reach Embree.
 *
 * This header does not include Embree's headers, so the Rust bindings generated from it (bindgen,
 * allowlisted to `pse_*` / `PSE_*`) are identical for Embree 3 and Embree 4. The implementation
 * (plenosim_embree.c) compiles against <embree4/rtcore.h> when PLENOSIM_EMBREE4 is defined and
 * against <embree3/rtcore.h> otherwise.
 *
 * Conventions: all floats are f32 (Embree's precision). A triangle is (v0, v1, v2); a hit's
 * barycentric (u, v) weights v1 and v2: p = (1 - u - v) v0 + u v1 + v v2. The geometric normal ng is
 * Embree's unnormalised Ng = (v1 - v0) x (v2 - v0).
 *
 * Threading: a committed scene may be queried from any number of threads at once (Embree's rule);
 * building (add mesh, commit) must happen on one thread.
 */
#ifndef PLENOSIM_EMBREE_H
#define PLENOSIM_EMBREE_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** Geometry / primitive id of "no hit" (Embree's RTC_INVALID_GEOMETRY_ID). */
#define PSE_INVALID_ID 0xFFFFFFFFu

/** Maximum length (including NUL) of an error message kept by the shim. */
#define PSE_ERROR_MESSAGE_LEN 256

/** Error codes: the values of Embree's RTCError, plus PSE_ERROR_SHIM for errors of the shim itself. */
typedef enum pse_error_code {
  PSE_ERROR_NONE = 0,
  PSE_ERROR_UNKNOWN = 1,
  PSE_ERROR_INVALID_ARGUMENT = 2,
  PSE_ERROR_INVALID_OPERATION = 3,
  PSE_ERROR_OUT_OF_MEMORY = 4,
  PSE_ERROR_UNSUPPORTED_CPU = 5,
  PSE_ERROR_CANCELLED = 6,
  PSE_ERROR_SHIM = 100
} pse_error_code;

/** An error code with its message (copied from Embree's error callback). */
typedef struct pse_error {
  int32_t code;
  char message[PSE_ERROR_MESSAGE_LEN];
} pse_error;

/** One ray: origin, direction (need not be unit), and the parametric range [tnear, tfar]. */
typedef struct pse_ray {
  float org[3];
  float tnear;
  float dir[3];
  float tfar;
} pse_ray;

/** Closest hit. geom_id == PSE_INVALID_ID means no hit (then the other fields are unspecified). */
typedef struct pse_hit {
  float t;
  float u;
  float v;
  float ng[3];
  uint32_t geom_id;
  uint32_t prim_id;
} pse_hit;

/** Opaque device: owns the RTCDevice and the error state its error callback writes. */
typedef struct pse_device pse_device;
/** Opaque scene: owns an RTCScene (holds a reference on its device). */
typedef struct pse_scene pse_scene;

/** The Embree major version the shim was compiled against (3 or 4). */
int32_t pse_embree_major_version(void);

/**
 * Creates a device with Embree's config string (may be NULL). On failure returns NULL and, when
 * err_out is not NULL, fills it.
 */
pse_device *pse_device_new(const char *config, pse_error *err_out);

/** Releases a device (NULL is allowed). Scenes hold their own reference, so order does not matter. */
void pse_device_release(pse_device *device);

/**
 * Copies the first error recorded since the last call into err_out and clears it. Returns its code
 * (PSE_ERROR_NONE when there was none). Also consults rtcGetDeviceError.
 */
int32_t pse_device_take_error(pse_device *device, pse_error *err_out);

/** Creates an empty scene on the device; NULL on failure (error recorded on the device). */
pse_scene *pse_scene_new(pse_device *device);

/** Releases a scene (NULL is allowed). */
void pse_scene_release(pse_scene *scene);

/**
 * Adds a triangle mesh: `vertices` holds n_vertices * 3 floats (x y z), `indices` holds
 * n_triangles * 3 vertex indices. The data are copied. On success writes the geometry id and
 * returns PSE_ERROR_NONE; otherwise returns an error code (details via pse_device_take_error).
 */
int32_t pse_scene_add_triangle_mesh(pse_scene *scene, const float *vertices, size_t n_vertices,
                                    const uint32_t *indices, size_t n_triangles,
                                    uint32_t *geom_id_out);

/** Builds the acceleration structure. Returns PSE_ERROR_NONE or an error code. */
int32_t pse_scene_commit(pse_scene *scene);

/** Closest hit of one ray (committed scene; thread-safe). */
void pse_intersect1(const pse_scene *scene, const pse_ray *ray, pse_hit *hit_out);

/** Closest hits of n rays (committed scene; thread-safe), one query per ray. */
void pse_intersect_batch(const pse_scene *scene, const pse_ray *rays, pse_hit *hits_out, size_t n);

/** Closest hits of n coherent rays (committed scene; thread-safe), as packets flagged coherent of
 * pse_scene_packet_width consecutive rays; the same hits as pse_intersect_batch. */
void pse_intersect_packets(const pse_scene *scene, const pse_ray *rays, pse_hit *hits_out,
                           size_t n);

/** Rays over [0, inf) as structure of arrays: ray i starts at (org_x[i], org_y[i], org_z[i]) and
 * runs along (dir_x[i], dir_y[i], dir_z[i]). */
typedef struct pse_rays_soa {
  const float *org_x;
  const float *org_y;
  const float *org_z;
  const float *dir_x;
  const float *dir_y;
  const float *dir_z;
} pse_rays_soa;

/** What shading needs of closest hits, as structure of arrays: geom_id[i] == PSE_INVALID_ID means
 * ray i hit nothing (then its other entries are unspecified). */
typedef struct pse_points_soa {
  uint32_t *geom_id;
  uint32_t *prim_id;
  float *u;
  float *v;
} pse_points_soa;

/** Closest hits of n coherent rays given and answered as structure of arrays (committed scene;
 * thread-safe): the packets of pse_intersect_packets, the same hits. */
void pse_surface_points_packets(const pse_scene *scene, const pse_rays_soa *rays, size_t n,
                                const pse_points_soa *out);

/** Occlusion of n coherent rays over [0, inf) given as structure of arrays, in the packets of
 * pse_intersect_packets: occluded_out[i] = 1 when anything blocks ray i, else 0 (committed scene;
 * thread-safe). */
void pse_occluded_packets(const pse_scene *scene, const pse_rays_soa *rays, size_t n,
                          uint8_t *occluded_out);

/** Rays per coherent packet: 16 where the device traces 16-ray packets natively (AVX-512), else 8. */
int32_t pse_scene_packet_width(const pse_scene *scene);

/** 1 when anything blocks the ray within [tnear, tfar], else 0 (committed scene; thread-safe). */
int32_t pse_occluded1(const pse_scene *scene, const pse_ray *ray);

/** Occlusion of n rays: occluded_out[i] = 1 or 0 (committed scene; thread-safe). */
void pse_occluded_batch(const pse_scene *scene, const pse_ray *rays, uint8_t *occluded_out,
                        size_t n);

#ifdef __cplusplus
}
#endif

#endif /* PLENOSIM_EMBREE_H */
