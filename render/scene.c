/* A scene ready to draw: meshes into the board frame, their AO (cached), the table grid and its AO. */
#include "arrender.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

ar_render_options ar_render_options_default(void) {
  return (ar_render_options){.sh_order = AR_SH_ORDER_DEFAULT, .shadows = AR_SHADOW_PCSS, .pcf_kernel = 5,
                             .ambient_occlusion = true, .ao_multibounce = true, .specular = true};
}

ar_render_options ar_scene_options(const ar_scene_desc *d, ar_render_options o) {
  if (d->set.shadows) o.shadows = d->effects.shadows;
  if (d->set.pcf_kernel) o.pcf_kernel = d->effects.pcf_kernel;
  if (d->set.ambient_occlusion) o.ambient_occlusion = d->effects.ambient_occlusion;
  if (d->set.specular) o.specular = d->effects.specular;
  if (d->set.sh_order) o.sh_order = d->effects.sh_order;
  return o;
}

/* The cache files of a mesh: paths[0] beside it (read only: a cache shipped with the mesh, as the
 * bundled vase's), paths[1] in the user's cache folder ($XDG_CACHE_HOME/arlux, else ~/.cache/arlux),
 * named by the mesh file's name and a hash of its whole path (two vase.obj in two folders are two
 * caches). Written only there: never into an input's folder (a dataset, a checkout). Returns how many
 * paths there are (1 without a cache folder: nothing is written). */
static int cache_paths(const char *mesh_path, char paths[2][1200]) {
  snprintf(paths[0], sizeof paths[0], "%s.ao", mesh_path);
  const char *base = strrchr(mesh_path, '/');
  base = base ? base + 1 : mesh_path;
  const char *xdg = getenv("XDG_CACHE_HOME"), *home = getenv("HOME");
  if (xdg && *xdg) snprintf(paths[1], sizeof paths[1], "%s", xdg);
  else if (home && *home) snprintf(paths[1], sizeof paths[1], "%s/.cache", home);
  else return 1;
  mkdir(paths[1], 0755); /* ~/.cache itself may not be there yet */
  strncat(paths[1], "/arlux", sizeof paths[1] - strlen(paths[1]) - 1);
  mkdir(paths[1], 0755);
  size_t n = strlen(paths[1]);
  snprintf(paths[1] + n, sizeof paths[1] - n, "/%.200s-%016llx.ao", base,
           (unsigned long long)ar_fnv1a(AR_FNV1A_BASIS, mesh_path, strlen(mesh_path)));
  return 2;
}

static int object_ao(ar_scene *s, int i, const char *mesh_path, const ar_mesh *const *occ, int n, const ar_ao_options *ao) {
  char paths[2][1200];
  int n_paths = cache_paths(mesh_path, paths);
  for (int k = 0; k < n_paths; k++)
    if (ar_ao_cache_load(paths[k], &s->meshes[i], ao) == AR_OK) {
      s->ao_cache_hits++;
      return AR_OK;
    }
  double ms = 0;
  int rc = ar_ao_bake(&s->meshes[i], occ, n, ao, &ms);
  if (rc) return rc;
  s->ao_ms += ms;
  if (n_paths == 2) ar_ao_cache_save(paths[1], &s->meshes[i], ao); /* a cache that cannot be written: baked again next time */
  return AR_OK;
}

/* The table's AO: rays out to 8 times the objects' radius (an object of radius R occludes under
 * (R / d)^3 < 0.2 % of the sky beyond d = 8 R: invisible, and the table beyond is left exactly open),
 * and twice the samples (at least 128: a single hit in 64 would darken a far vertex by 1.6 %). */
static ar_ao_options table_ao_options(const ar_scene *s, int n, const ar_ao_options *ao) {
  ar_ao_options o = *ao;
  double radius = 0;
  for (int i = 0; i < n; i++) {
    double b[6];
    ar_mesh_bounds(&s->meshes[i], b);
    radius = fmax(radius, 0.5 * sqrt((b[3] - b[0]) * (b[3] - b[0]) + (b[4] - b[1]) * (b[4] - b[1]) + (b[5] - b[2]) * (b[5] - b[2])));
  }
  if (o.max_distance <= 0 || o.max_distance > 8 * radius) o.max_distance = 8 * radius;
  int samples = o.samples > 0 ? o.samples : 64;
  o.samples = samples < 64 ? 128 : 2 * samples;
  return o;
}

static int copy_mesh(const ar_mesh *m, ar_mesh *out) {
  int rc = ar_mesh_from_arrays(m->positions, m->n_vertices, m->indices, m->n_triangles, m->normals, out);
  if (!rc && out->n_vertices != m->n_vertices) rc = AR_EINVAL; /* it was clean: nothing may change */
  if (!rc && m->ao && !(out->ao = malloc(sizeof(float) * (size_t)m->n_vertices))) rc = AR_ENOMEM;
  if (!rc && m->ao) memcpy(out->ao, m->ao, sizeof(float) * (size_t)m->n_vertices);
  if (rc) ar_mesh_free(out);
  return rc;
}

int ar_scene_build(const ar_scene_desc *d, const ar_ao_options *ao_in, int cells_per_m, ar_scene *s) {
  memset(s, 0, sizeof *s);
  ar_ao_options with_transfer = *ao_in, *ao = &with_transfer;
  with_transfer.transfer = true;
  int rc = AR_OK;
  for (int i = 0; i < d->n_objects && !rc; i++) {
    double crease = d->objects[i].crease_deg > 0 ? d->objects[i].crease_deg : AR_MESH_CREASE_DEG;
    rc = ar_mesh_load_creased(d->objects[i].mesh_path, crease, &s->meshes[i]);
    if (!rc) rc = ar_mesh_transform(&s->meshes[i], d->objects[i].mesh_to_board);
    s->objects[i] = (ar_render_object){.mesh = &s->meshes[i], .material = d->objects[i].material};
  }
  if (rc) {
    ar_scene_free(s);
    return rc;
  }
  const ar_mesh *occ[AR_SCENE_MAX_OBJECTS];
  for (int i = 0; i < d->n_objects; i++) occ[i] = &s->meshes[i];
  s->view = (ar_render_scene){.objects = s->objects, .n_objects = d->n_objects, .proxies = s->proxies};
  if (!rc && d->has_table) { /* first: the objects' transfer reads its AO */
    const double *e = d->table_extent;
    double per_m = cells_per_m > 0 ? cells_per_m : 400;
    int nx = (int)fmin(1024, fmax(1, ceil((e[2] - e[0]) * per_m))), ny = (int)fmin(1024, fmax(1, ceil((e[3] - e[1]) * per_m)));
    rc = ar_mesh_plane(e[0], e[1], e[2], e[3], 0, nx, ny, &s->table);
    double ms = 0;
    s->table_ao = table_ao_options(s, d->n_objects, ao);
    if (!rc) rc = ar_ao_bake(&s->table, occ, d->n_objects, &s->table_ao, &ms);
    s->ao_ms += ms;
    s->proxies[0] = (ar_render_object){.mesh = &s->table, .material = d->table_material};
    s->view.n_proxies = 1;
  }
  with_transfer.table = d->has_table ? &s->table : NULL;
  for (int i = 0; i < d->n_objects && !rc; i++) rc = object_ao(s, i, d->objects[i].mesh_path, occ, d->n_objects, ao);
  for (int i = 0; i < d->n_phantoms && !rc; i++) {
    rc = ar_mesh_box(d->phantoms[i].min, d->phantoms[i].max, false, &s->phantoms[i]);
    s->proxies[s->view.n_proxies++] =
        (ar_render_object){.mesh = &s->phantoms[i], .material = d->phantoms[i].material, .casts_shadow = true};
  }
  for (int i = 0; i < d->n_objects && !rc; i++)
    if (d->objects[i].spin_deg_per_s != 0) rc = copy_mesh(&s->meshes[i], &s->rest[i]);
  if (rc) ar_scene_free(s);
  return rc;
}

void ar_scene_free(ar_scene *s) {
  if (!s) return;
  for (int i = 0; i < AR_SCENE_MAX_OBJECTS; i++) ar_mesh_free(&s->meshes[i]), ar_mesh_free(&s->rest[i]);
  ar_mesh_free(&s->table);
  for (int i = 0; i < AR_SCENE_MAX_PHANTOMS; i++) ar_mesh_free(&s->phantoms[i]);
  memset(s, 0, sizeof *s);
}

/* >>spinning objects ----------------------------------------------------------------------------- */

bool ar_scene_moves(const ar_scene *s) {
  for (int i = 0; i < AR_SCENE_MAX_OBJECTS; i++)
    if (s->rest[i].n_vertices > 0) return true;
  return false;
}

/* Rodrigues: the rotation by angle (rad) about unit axis a, row-major. */
static void axis_rotation(const double a[3], double angle, double R[9]) {
  double c = cos(angle), sn = sin(angle), t = 1 - c;
  double m[9] = {t * a[0] * a[0] + c,        t * a[0] * a[1] - sn * a[2], t * a[0] * a[2] + sn * a[1],
                 t * a[0] * a[1] + sn * a[2], t * a[1] * a[1] + c,        t * a[1] * a[2] - sn * a[0],
                 t * a[0] * a[2] - sn * a[1], t * a[1] * a[2] + sn * a[0], t * a[2] * a[2] + c};
  memcpy(R, m, sizeof m);
}

/* The object at rest, turned by R about the pivot, into m (same counts; AO carried along). */
static void turn(const ar_mesh *rest, const double R[9], const double pivot[3], ar_mesh *m) {
  for (int v = 0; v < rest->n_vertices; v++) {
    const float *p = &rest->positions[3 * v], *n = &rest->normals[3 * v];
    for (int k = 0; k < 3; k++) {
      double q = 0, r = 0;
      for (int j = 0; j < 3; j++) q += R[3 * k + j] * (p[j] - pivot[j]), r += R[3 * k + j] * n[j];
      m->positions[3 * v + k] = (float)(pivot[k] + q), m->normals[3 * v + k] = (float)r;
    }
  }
  m->revision++;
}

/* The table grid's AO near the objects (within the bake's reach of their bounds) by dynamic AO on a
 * patch of the same grid; the rest of the table is open (1), as the bake leaves it. */
static int table_patch_ao(ar_scene *s, const ar_mesh *const *occ, int n, ar_ao_gpu *gpu, const ar_ao_gpu_options *o, double *ms) {
  ar_mesh *t = &s->table;
  double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY}, reach = s->table_ao.max_distance;
  for (int i = 0; i < n; i++) {
    double b[6];
    ar_mesh_bounds(occ[i], b);
    for (int k = 0; k < 2; k++) lo[k] = fmin(lo[k], b[k] - reach), hi[k] = fmax(hi[k], b[3 + k] + reach);
  }
  const double *e = t->grid_extent;
  double dx = (e[2] - e[0]) / t->grid_nx, dy = (e[3] - e[1]) / t->grid_ny;
  int i0 = (int)fmax(0, floor((lo[0] - e[0]) / dx)), i1 = (int)fmin(t->grid_nx, ceil((hi[0] - e[0]) / dx));
  int j0 = (int)fmax(0, floor((lo[1] - e[1]) / dy)), j1 = (int)fmin(t->grid_ny, ceil((hi[1] - e[1]) / dy));
  if (!t->ao && !(t->ao = malloc(sizeof(float) * (size_t)t->n_vertices))) return AR_ENOMEM;
  for (int v = 0; v < t->n_vertices; v++) t->ao[v] = 1;
  free(t->transfer); /* the dynamic AO has no transfer: the table's diffuse is its SH irradiance x AO */
  t->transfer = NULL;
  t->revision++;
  if (i1 <= i0 || j1 <= j0) return AR_OK; /* the objects are off the table */
  ar_mesh patch;
  int rc = ar_mesh_plane(e[0] + i0 * dx, e[1] + j0 * dy, e[0] + i1 * dx, e[1] + j1 * dy, t->grid_z, i1 - i0, j1 - j0, &patch);
  ar_ao_gpu_options po = o ? *o : (ar_ao_gpu_options){0};
  po.max_distance = reach;
  if (!rc) rc = ar_ao_gpu_compute(gpu, &patch, occ, n, &po, ms);
  for (int j = j0; !rc && j <= j1; j++)
    for (int i = i0; i <= i1; i++) t->ao[j * (t->grid_nx + 1) + i] = patch.ao[(j - j0) * (i1 - i0 + 1) + (i - i0)];
  ar_mesh_free(&patch);
  return rc;
}

int ar_scene_turn(ar_scene *s, const ar_scene_desc *d, double t_s) {
  if (!isfinite(t_s)) return AR_EINVAL;
  for (int i = 0; i < d->n_objects; i++) {
    if (s->rest[i].n_vertices == 0) continue;
    double R[9], pivot[3] = {d->objects[i].mesh_to_board[3], d->objects[i].mesh_to_board[7], d->objects[i].mesh_to_board[11]};
    axis_rotation(d->objects[i].spin_axis, fmod(d->objects[i].spin_deg_per_s * t_s, 360.0) * M_PI / 180, R);
    turn(&s->rest[i], R, pivot, &s->meshes[i]);
    free(s->meshes[i].transfer); /* baked at rest: a turned object is shaded by SH x AO */
    s->meshes[i].transfer = NULL;
  }
  return AR_OK;
}

int ar_scene_dynamic_ao(ar_scene *s, const ar_scene_desc *d, ar_ao_gpu *gpu, const ar_ao_gpu_options *o, double *ao_ms) {
  if (ao_ms) *ao_ms = 0;
  if (!gpu) return AR_EINVAL;
  const ar_mesh *occ[AR_SCENE_MAX_OBJECTS];
  for (int i = 0; i < d->n_objects; i++) occ[i] = &s->meshes[i];
  int rc = AR_OK;
  double ms = 0, total = 0;
  for (int i = 0; d->n_objects > 1 && i < d->n_objects && !rc; i++) {
    rc = ar_ao_gpu_compute(gpu, &s->meshes[i], occ, d->n_objects, o, &ms);
    total += ms;
  }
  if (!rc && s->table.n_vertices > 0 && d->n_objects > 0) {
    ms = 0;
    rc = table_patch_ao(s, occ, d->n_objects, gpu, o, &ms);
    total += ms;
  }
  if (ao_ms) *ao_ms = total;
  return rc;
}
