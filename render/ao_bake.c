/* Ambient occlusion baked per vertex with Embree 3: cosine-weighted rays over each vertex's
 * hemisphere (low-discrepancy, stratified or random), both cores through OpenMP. */
#include "arrender.h"
#include "embree_mesh.h"

#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static void embree_error(void *user, enum RTCError code, const char *text) {
  (void)user;
  ar_log(AR_LOG_ERROR, "Embree: error %d: %s", (int)code, text ? text : "");
}

void ar_embree_attach_mesh(RTCDevice dev, RTCScene scene, const ar_mesh *m) {
  RTCGeometry g = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_TRIANGLE);
  float *v = rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                     (size_t)m->n_vertices);
  unsigned *idx = rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned),
                                          (size_t)m->n_triangles);
  if (v && idx) {
    memcpy(v, m->positions, sizeof(float) * 3 * (size_t)m->n_vertices);
    memcpy(idx, m->indices, sizeof(unsigned) * 3 * (size_t)m->n_triangles);
  }
  rtcCommitGeometry(g);
  rtcAttachGeometry(scene, g);
  rtcReleaseGeometry(g);
}

/* A committed scene of the given meshes. */
static RTCScene build_scene(RTCDevice dev, const ar_mesh *const *meshes, int n) {
  RTCScene scene = rtcNewScene(dev);
  for (int i = 0; i < n; i++) ar_embree_attach_mesh(dev, scene, meshes[i]);
  rtcCommitScene(scene);
  return scene;
}

/* The radical inverse in base 2 (Hammersley's second coordinate). */
static double radical_inverse(uint32_t i) {
  i = (i << 16) | (i >> 16);
  i = ((i & 0x55555555u) << 1) | ((i & 0xAAAAAAAAu) >> 1);
  i = ((i & 0x33333333u) << 2) | ((i & 0xCCCCCCCCu) >> 2);
  i = ((i & 0x0F0F0F0Fu) << 4) | ((i & 0xF0F0F0F0u) >> 4);
  i = ((i & 0x00FF00FFu) << 8) | ((i & 0xFF00FF00u) >> 8);
  return i * 2.3283064365386963e-10;
}

/* A uniform double in [0, 1) from a 64-bit state (splitmix64: cheap, seeded per vertex). */
static double next_uniform(uint64_t *s) {
  uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return (double)((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
}

/* Sample k of n in the unit square for one vertex. */
static void sample_2d(const ar_ao_options *o, int k, int n, const double shift[2], uint64_t *state, double uv[2]) {
  if (o->sampling == AR_AO_RANDOM) {
    uv[0] = next_uniform(state), uv[1] = next_uniform(state);
  } else if (o->sampling == AR_AO_STRATIFIED) { /* a jittered side x side grid, the rest at random */
    int side = (int)floor(sqrt((double)n));
    bool gridded = k < side * side;
    uv[0] = gridded ? ((k % side) + next_uniform(state)) / side : next_uniform(state);
    uv[1] = gridded ? ((k / side) + next_uniform(state)) / side : next_uniform(state);
  } else {
    uv[0] = fmod((k + 0.5) / n + shift[0], 1.0);
    uv[1] = fmod(radical_inverse((uint32_t)k) + shift[1], 1.0);
  }
}

/* An orthonormal basis around unit n (Duff et al. 2017, branchless). */
static void basis(const double n[3], double t[3], double b[3]) {
  double s = copysign(1.0, n[2]), a = -1.0 / (s + n[2]), c = n[0] * n[1] * a;
  t[0] = 1 + s * n[0] * n[0] * a, t[1] = s * c, t[2] = -s * n[0];
  b[0] = c, b[1] = s + n[1] * n[1] * a, b[2] = -n[1];
}

/* Per vertex, 1e-3 of the way to the mean centroid of its triangles: a ray origin moved there (and
 * off the surface along the normal) lies inside its faces, not on the edge a corner vertex shares
 * with the next face, where rays leak out of a closed corner. */
static float *inward_nudges(const ar_mesh *m) {
  float *d = calloc((size_t)m->n_vertices * 3 + 3, sizeof *d);
  int *count = calloc((size_t)m->n_vertices + 1, sizeof *count);
  if (!d || !count) {
    free(d), free(count);
    return NULL;
  }
  for (int t = 0; t < m->n_triangles; t++) {
    const uint32_t *i = &m->indices[3 * t];
    for (int k = 0; k < 3; k++) {
      float c = (m->positions[3 * i[0] + k] + m->positions[3 * i[1] + k] + m->positions[3 * i[2] + k]) / 3;
      for (int j = 0; j < 3; j++) d[3 * i[j] + k] += c - m->positions[3 * i[j] + k];
    }
    for (int j = 0; j < 3; j++) count[i[j]]++;
  }
  for (int v = 0; v < m->n_vertices; v++)
    for (int k = 0; k < 3; k++) d[3 * v + k] *= count[v] ? 1e-3f / (float)count[v] : 0;
  free(count);
  return d;
}

/* The cosine-weighted rays of one vertex: its frame, and its seeded sample pattern. */
typedef struct vertex_rays {
  const ar_mesh *m;
  const float *nudge;
  const ar_ao_options *o;
  int v, n;
  float eps;
  double nrm[3], t[3], b[3], shift[2];
  uint64_t state;
} vertex_rays;

static vertex_rays vertex_rays_of(const ar_mesh *m, const float *nudge, int v, const ar_ao_options *o, int n, float eps) {
  vertex_rays r = {.m = m, .nudge = nudge, .o = o, .v = v, .n = n, .eps = eps,
                   .nrm = {m->normals[3 * v], m->normals[3 * v + 1], m->normals[3 * v + 2]}};
  basis(r.nrm, r.t, r.b);
  r.state = o->seed ^ (0xD1B54A32D192ED03ull * (uint64_t)(v + 1));
  r.shift[0] = next_uniform(&r.state), r.shift[1] = next_uniform(&r.state);
  return r;
}

/* Ray k (of n, in order): from the vertex moved off the surface, along dir (its direction, returned in
 * double too), out to max_distance. */
static struct RTCRay vertex_ray(vertex_rays *r, int k, double dir[3]) {
  double uv[2];
  sample_2d(r->o, k, r->n, r->shift, &r->state, uv);
  double rad = sqrt(uv[0]), phi = 2 * M_PI * uv[1], x = rad * cos(phi), y = rad * sin(phi), z = sqrt(fmax(0, 1 - uv[0]));
  for (int i = 0; i < 3; i++) dir[i] = x * r->t[i] + y * r->b[i] + z * r->nrm[i];
  const float *p = &r->m->positions[3 * r->v], *d = &r->nudge[3 * r->v];
  return (struct RTCRay){
      .org_x = p[0] + d[0] + r->eps * (float)r->nrm[0],
      .org_y = p[1] + d[1] + r->eps * (float)r->nrm[1],
      .org_z = p[2] + d[2] + r->eps * (float)r->nrm[2],
      .dir_x = (float)dir[0], .dir_y = (float)dir[1], .dir_z = (float)dir[2],
      .tnear = 0,
      .tfar = r->o->max_distance > 0 ? (float)r->o->max_distance : INFINITY,
      .mask = 0xFFFFFFFFu, /* Debian's Embree has ray masks on: mask 0 hits nothing */
      .flags = 0,
  };
}

/* The unoccluded cosine-weighted fraction at one vertex. */
static float vertex_ao(RTCScene scene, const ar_mesh *m, const float *nudge, int v, const ar_ao_options *o, int n,
                       float eps) {
  vertex_rays rays = vertex_rays_of(m, nudge, v, o, n, eps);
  struct RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  int open = 0;
  for (int k = 0; k < n; k++) {
    double dir[3];
    struct RTCRay ray = vertex_ray(&rays, k, dir);
    rtcOccluded1(scene, &ctx, &ray);
    open += ray.tfar >= 0; /* Embree sets tfar to -inf on a hit */
  }
  return (float)open / (float)n;
}

/* The occluder's interpolated normal at a hit, turned to face the ray's origin. */
static void hit_normal(const ar_mesh *m, const struct RTCHit *h, const double dir[3], double n[3]) {
  const uint32_t *t = &m->indices[3 * h->primID];
  double w[3] = {1 - h->u - h->v, h->u, h->v}, len = 0, facing = 0;
  for (int k = 0; k < 3; k++) {
    n[k] = w[0] * m->normals[3 * t[0] + k] + w[1] * m->normals[3 * t[1] + k] + w[2] * m->normals[3 * t[2] + k];
    len += n[k] * n[k], facing += n[k] * dir[k];
  }
  double s = (facing > 0 ? -1 : 1) / (len > 0 ? sqrt(len) : 1);
  for (int k = 0; k < 3; k++) n[k] *= s;
}

/* What an open ray from vertex position p sees of the table's fill: the table's AO where the ray meets
 * the table plane going down (a vertex on the plane, or in it, meets it where it is); 1 when it does
 * not meet the table grid, or there is no table. */
static double table_seen(const ar_mesh *table, const float *p, const double dir[3]) {
  if (!table || table->grid_nx < 1 || !(dir[2] < 0)) return 1;
  double t = fmax(0, (table->grid_z - p[2]) / dir[2]);
  double x = p[0] + t * dir[0], y = p[1] + t * dir[1];
  const double *e = table->grid_extent;
  if (x < e[0] || x > e[2] || y < e[1] || y > e[3]) return 1; /* beyond the table grid: open table */
  return ar_mesh_grid_ao(table, x, y);
}

/* The AO and the diffuse transfer at one vertex (AR_TRANSFER_FLOATS into tr): the rays of vertex_ao,
 * traced to the hit, each adding pi / n Y_i(w) to open_i when it leaves, pi / n A_l Y_i(n_hit) to
 * bounce_i when it hits (the cosine is in the sampling). */
static float vertex_transfer(RTCScene scene, const ar_mesh *const *occluders, const ar_mesh *m, const float *nudge, int v,
                             const ar_ao_options *o, int n, float eps, float *tr) {
  vertex_rays rays = vertex_rays_of(m, nudge, v, o, n, eps);
  double sum[AR_TRANSFER_FLOATS] = {0}, cosine[AR_TRANSFER_COEFFS]; /* A_l of each coefficient l (l + 1) + m */
  for (int l = 0; l <= 2; l++)
    for (int m = -l; m <= l; m++) cosine[l * (l + 1) + m] = ar_sh_cosine_band(l);
  struct RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  int open = 0;
  for (int k = 0; k < n; k++) {
    double dir[3];
    struct RTCRayHit rh = {.ray = vertex_ray(&rays, k, dir), .hit = {.geomID = RTC_INVALID_GEOMETRY_ID}};
    rtcIntersect1(scene, &ctx, &rh);
    double y_sh[AR_TRANSFER_COEFFS];
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) {
      open++;
      ar_sh_eval(2, dir, y_sh);
      double seen = table_seen(o->table, &m->positions[3 * v], dir);
      for (int i = 0; i < AR_TRANSFER_COEFFS; i++) sum[i] += seen * y_sh[i];
    } else {
      double nh[3];
      hit_normal(occluders[rh.hit.geomID], &rh.hit, dir, nh);
      ar_sh_eval(2, nh, y_sh);
      for (int i = 0; i < AR_TRANSFER_COEFFS; i++) sum[AR_TRANSFER_COEFFS + i] += cosine[i] * y_sh[i];
    }
  }
  for (int i = 0; i < AR_TRANSFER_FLOATS; i++) tr[i] = (float)(M_PI * sum[i] / n);
  return (float)open / (float)n;
}

/* The ray offset: 1e-5 of the scene's size (float precision at its scale, 5 orders above). */
static float ray_epsilon(const ar_mesh *const *meshes, int n) {
  double extent = 0;
  for (int i = 0; i < n; i++) {
    double b[6];
    ar_mesh_bounds(meshes[i], b);
    for (int k = 0; k < 3; k++) extent = fmax(extent, fmax(fabs(b[k]), fabs(b[3 + k])));
  }
  return (float)fmax(1e-6, 1e-5 * extent);
}

int ar_ao_bake(ar_mesh *receiver, const ar_mesh *const *occluders, int n_occluders, const ar_ao_options *opt,
               double *ms) {
  ar_ao_options o = opt ? *opt : (ar_ao_options){0};
  if (o.samples == 0) o.samples = 64;
  if (!receiver || o.samples < 1 || o.samples > 1 << 20 || n_occluders < 0 || !(o.max_distance >= 0)) return AR_EINVAL;
  for (int i = 0; i < n_occluders; i++)
    if (!occluders[i] || occluders[i]->n_triangles < 1) return AR_EINVAL;
  float *ao = malloc(sizeof *ao * (size_t)(receiver->n_vertices + 1)), *nudge = inward_nudges(receiver), *tr = NULL;
  if (o.transfer) tr = malloc(sizeof *tr * AR_TRANSFER_FLOATS * (size_t)(receiver->n_vertices + 1));
  if (!ao || !nudge || (o.transfer && !tr)) {
    free(ao), free(nudge), free(tr);
    return AR_ENOMEM;
  }
  int64_t t0 = ar_now_ns();
  RTCDevice dev = rtcNewDevice(NULL);
  if (!dev) {
    free(ao), free(nudge), free(tr);
    ar_log(AR_LOG_ERROR, "Embree: no device (error %d)", (int)rtcGetDeviceError(NULL));
    return AR_ENOMEM;
  }
  rtcSetDeviceErrorFunction(dev, embree_error, NULL);
  RTCScene scene = build_scene(dev, occluders, n_occluders);
  float eps = ray_epsilon(occluders, n_occluders);
  int threads = o.threads > 0 ? o.threads : omp_get_max_threads();
  if (tr) {
#pragma omp parallel for schedule(dynamic, 256) num_threads(threads)
    for (int v = 0; v < receiver->n_vertices; v++)
      ao[v] = vertex_transfer(scene, occluders, receiver, nudge, v, &o, o.samples, eps, &tr[AR_TRANSFER_FLOATS * (size_t)v]);
  } else if (n_occluders == 0) {
    for (int v = 0; v < receiver->n_vertices; v++) ao[v] = 1;
  } else {
#pragma omp parallel for schedule(dynamic, 256) num_threads(threads)
    for (int v = 0; v < receiver->n_vertices; v++) ao[v] = vertex_ao(scene, receiver, nudge, v, &o, o.samples, eps);
  }
  rtcReleaseScene(scene);
  rtcReleaseDevice(dev);
  free(nudge);
  free(receiver->ao), free(receiver->transfer);
  receiver->ao = ao, receiver->transfer = tr;
  if (ms) *ms = (double)(ar_now_ns() - t0) * 1e-6;
  return AR_OK;
}

/* >>cache ------------------------------------------------------------------------------------- */

#define AO_CACHE_MAGIC 0x41524C55414F3033ull /* "ARLUAO03": the AO, then the transfer when baked */

typedef struct ao_cache_header {
  uint64_t magic, mesh_hash;
  int32_t n_vertices, samples, sampling, transfer;
  uint64_t seed;
  double max_distance;
  uint64_t table_hash; /* the transfer's table: its grid and its AO (0: none) */
} ao_cache_header;

/* FNV-1a over a table's grid and AO: what the transfer read of it. */
static uint64_t table_hash(const ar_mesh *t) {
  if (!t || !t->ao) return 0;
  uint64_t h = ar_mesh_hash(t);
  h = ar_fnv1a(h, t->ao, sizeof(float) * (size_t)t->n_vertices);
  return h ? h : 1;
}

static ao_cache_header cache_header(const ar_mesh *m, const ar_ao_options *o) {
  return (ao_cache_header){.magic = AO_CACHE_MAGIC, .mesh_hash = ar_mesh_hash(m), .n_vertices = m->n_vertices,
                           .samples = o->samples ? o->samples : 64, .sampling = (int32_t)o->sampling, .transfer = o->transfer,
                           .seed = o->seed, .max_distance = o->max_distance,
                           .table_hash = o->transfer ? table_hash(o->table) : 0};
}

int ar_ao_cache_load(const char *path, ar_mesh *m, const ar_ao_options *o) {
  FILE *f;
  if (ar_input_open(path, (size_t)1 << 30, &f)) return AR_ENOENT;
  ao_cache_header want = cache_header(m, o), got;
  int rc = AR_ENOENT;
  if (fread(&got, sizeof got, 1, f) == 1 && memcmp(&got, &want, sizeof got) == 0) {
    size_t nv = (size_t)m->n_vertices, nt = o->transfer ? AR_TRANSFER_FLOATS * nv : 0;
    float *ao = malloc(sizeof *ao * (nv + 1)), *tr = malloc(sizeof *tr * (nt + 1));
    if (ao && tr && fread(ao, sizeof *ao, nv, f) == nv && fread(tr, sizeof *tr, nt, f) == nt) {
      bool ok = true;
      for (size_t v = 0; v < nv && ok; v++) ok = ao[v] >= 0 && ao[v] <= 1;
      for (size_t i = 0; i < nt && ok; i++) ok = isfinite(tr[i]) && fabsf(tr[i]) <= 4; /* |open_i|, |bounce_i| <= pi Y_max */
      if (ok) {
        free(m->ao), free(m->transfer);
        m->ao = ao, ao = NULL, rc = AR_OK;
        m->transfer = o->transfer ? tr : NULL;
        if (o->transfer) tr = NULL;
      }
    }
    free(ao), free(tr);
  }
  fclose(f);
  return rc;
}

int ar_ao_cache_save(const char *path, const ar_mesh *m, const ar_ao_options *o) {
  if (!m->ao || (o->transfer && !m->transfer)) return AR_EINVAL;
  char tmp[4096];
  /* a name of its own: two processes saving the same cache must not write one file */
  if (snprintf(tmp, sizeof tmp, "%s.%ld.tmp", path, (long)getpid()) >= (int)sizeof tmp) return AR_ERANGE;
  FILE *f = fopen(tmp, "wb");
  if (!f) return AR_EIO;
  ao_cache_header h = cache_header(m, o);
  size_t nv = (size_t)m->n_vertices, nt = o->transfer ? AR_TRANSFER_FLOATS * nv : 0;
  bool ok = fwrite(&h, sizeof h, 1, f) == 1 && fwrite(m->ao, sizeof *m->ao, nv, f) == nv &&
            (nt == 0 || fwrite(m->transfer, sizeof *m->transfer, nt, f) == nt);
  ok &= fclose(f) == 0;
  if (!ok || rename(tmp, path) != 0) {
    remove(tmp);
    return AR_EIO;
  }
  return AR_OK;
}
