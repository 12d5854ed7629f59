/* A scene ready to draw: meshes into the board frame, their AO (cached), the table grid and its AO. */
#include "arrender.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

ar_render_options ar_scene_options(const ar_scene_desc *d, ar_render_options o) {
  if (d->set.shadows) o.shadows = d->effects.shadows;
  if (d->set.pcf_kernel) o.pcf_kernel = d->effects.pcf_kernel;
  if (d->set.ambient_occlusion) o.ambient_occlusion = d->effects.ambient_occlusion;
  if (d->set.specular) o.specular = d->effects.specular;
  if (d->set.sh_order) o.sh_order = d->effects.sh_order;
  return o;
}

/* The cache files of a mesh: beside it, then in the user's cache folder. */
static int cache_paths(const char *mesh_path, char paths[2][1200]) {
  snprintf(paths[0], sizeof paths[0], "%s.ao", mesh_path);
  const char *base = strrchr(mesh_path, '/');
  base = base ? base + 1 : mesh_path;
  const char *xdg = getenv("XDG_CACHE_HOME"), *home = getenv("HOME");
  if (xdg && *xdg) snprintf(paths[1], sizeof paths[1], "%s/arlux", xdg);
  else if (home && *home) snprintf(paths[1], sizeof paths[1], "%s/.cache/arlux", home);
  else return 1;
  mkdir(paths[1], 0755);
  size_t n = strlen(paths[1]);
  snprintf(paths[1] + n, sizeof paths[1] - n, "/%s.ao", base);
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
  for (int k = 0; k < n_paths; k++)
    if (ar_ao_cache_save(paths[k], &s->meshes[i], ao) == AR_OK) break;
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

int ar_scene_build(const ar_scene_desc *d, const ar_ao_options *ao, int cells_per_m, ar_scene *s) {
  memset(s, 0, sizeof *s);
  int rc = AR_OK;
  for (int i = 0; i < d->n_objects && !rc; i++) {
    rc = ar_mesh_load(d->objects[i].mesh_path, &s->meshes[i]);
    if (!rc) rc = ar_mesh_transform(&s->meshes[i], d->objects[i].mesh_to_board);
    s->objects[i] = (ar_render_object){.mesh = &s->meshes[i], .material = d->objects[i].material};
  }
  if (rc) {
    ar_scene_free(s);
    return rc;
  }
  const ar_mesh *occ[AR_SCENE_MAX_OBJECTS];
  for (int i = 0; i < d->n_objects; i++) occ[i] = &s->meshes[i];
  for (int i = 0; i < d->n_objects && !rc; i++) rc = object_ao(s, i, d->objects[i].mesh_path, occ, d->n_objects, ao);
  s->view = (ar_render_scene){.objects = s->objects, .n_objects = d->n_objects, .proxies = s->proxies};
  if (!rc && d->has_table) {
    const double *e = d->table_extent;
    double per_m = cells_per_m > 0 ? cells_per_m : 400;
    int nx = (int)fmin(1024, fmax(1, ceil((e[2] - e[0]) * per_m))), ny = (int)fmin(1024, fmax(1, ceil((e[3] - e[1]) * per_m)));
    rc = ar_mesh_plane(e[0], e[1], e[2], e[3], 0, nx, ny, &s->table);
    double ms = 0;
    ar_ao_options table_ao = table_ao_options(s, d->n_objects, ao);
    if (!rc) rc = ar_ao_bake(&s->table, occ, d->n_objects, &table_ao, &ms);
    s->ao_ms += ms;
    s->proxies[0] = (ar_render_object){.mesh = &s->table, .material = d->table_material};
    s->view.n_proxies = 1;
  }
  for (int i = 0; i < d->n_phantoms && !rc; i++) {
    rc = ar_mesh_box(d->phantoms[i].min, d->phantoms[i].max, false, &s->phantoms[i]);
    s->proxies[s->view.n_proxies++] =
        (ar_render_object){.mesh = &s->phantoms[i], .material = d->phantoms[i].material, .casts_shadow = true};
  }
  if (rc) ar_scene_free(s);
  return rc;
}

void ar_scene_free(ar_scene *s) {
  if (!s) return;
  for (int i = 0; i < AR_SCENE_MAX_OBJECTS; i++) ar_mesh_free(&s->meshes[i]);
  ar_mesh_free(&s->table);
  for (int i = 0; i < AR_SCENE_MAX_PHANTOMS; i++) ar_mesh_free(&s->phantoms[i]);
  memset(s, 0, sizeof *s);
}
