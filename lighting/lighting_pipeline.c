/* The per-frame lighting pipeline: SH of what the probe sees, lights out and tracked, the residual's
 * SH by subtraction, the ground fill lit by both, deringing, the temporal filter. */
#include "arlighting.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

struct ar_lighting {
  ar_lighting_desc desc;
  ar_probe_map *map;
  ar_light_extractor *extractor;
  ar_light_tracker tracker;
  ar_sh_filter filter;
  double window[AR_SH_MAX_ORDER + 1];
};

/* True when the SH's irradiance (luma) is negative at some normal of a 32 x 16 grid: ringing that
 * would light a surface negatively. Light that does not ring keeps its bands: the window costs
 * irradiance (3.5 % at order 4 under a room's light), so it is applied only where it is needed. */
static bool rings_negative(const ar_sh *sh) {
  for (int v = 0; v < 16; v++)
    for (int u = 0; u < 32; u++) {
      double d[3], E[3];
      ar_latlong_direction(32, 16, u, v, d);
      ar_sh_irradiance_any(sh, d, E);
      if (0.2126 * E[0] + 0.7152 * E[1] + 0.0722 * E[2] < 0) return true;
    }
  return false;
}

int ar_lighting_create(ar_lighting **out, const ar_lighting_desc *desc) {
  *out = NULL;
  if (!desc || !desc->probe.camera) return AR_EINVAL;
  ar_lighting *l = calloc(1, sizeof *l);
  if (!l) return AR_ENOMEM;
  l->desc = *desc;
  if (l->desc.order <= 0) l->desc.order = 2;
  l->desc.probe.max_order = l->desc.order < 2 ? 2 : l->desc.order;
  l->filter = desc->filter;
  int rc = l->desc.order > AR_SH_MAX_ORDER ? AR_EINVAL : ar_probe_map_create(&l->map, &l->desc.probe);
  if (!rc) rc = ar_light_extractor_create(&l->extractor, desc->probe.camera->width, desc->probe.camera->height);
  if (!rc) rc = ar_sh_dering_window(l->desc.order, l->window);
  if (rc) {
    ar_lighting_destroy(l);
    return rc;
  }
  *out = l;
  return AR_OK;
}

void ar_lighting_destroy(ar_lighting *l) {
  if (!l) return;
  ar_probe_map_destroy(l->map);
  ar_light_extractor_destroy(l->extractor);
  free(l);
}

/* The ground's radiance: the table's albedo / pi x the irradiance from the ambient and the lights. */
static void ground_radiance(const ar_lighting *l, const ar_sh *ambient, const ar_lighting_frame *f,
                            double L[3]) {
  static const double up[3] = {0, 0, 1};
  double E[3];
  ar_sh_irradiance_any(ambient, up, E);
  for (int i = 0; i < f->n_lights; i++)
    for (int k = 0; k < 3; k++) E[k] += f->lights[i].power[k] * fmax(0, f->lights[i].dir[2]);
  for (int k = 0; k < 3; k++) L[k] = l->desc.ground_albedo[k] / M_PI * fmax(0, E[k]);
}

int ar_lighting_update(ar_lighting *l, const ar_image *radiance, int64_t t_ns, ar_lighting_frame *f) {
  memset(f, 0, sizeof *f);
  f->t_ns = t_ns;
  int64_t t0 = ar_now_ns();
  ar_sh seen, removed;
  int rc = ar_probe_project(l->map, radiance, l->desc.order < 2 ? 2 : l->desc.order, NULL, &seen, &f->skipped);
  if (rc) return rc;
  int64_t t1 = ar_now_ns();
  ar_env_view view = {.radiance = radiance, .probe = l->map};
  ar_light_options opt = l->desc.lights;
  opt.environment_sh = &seen;
  opt.coverage = ar_probe_map_coverage(l->map);
  rc = ar_lights_extract(l->extractor, &view, &opt, f->lights, &f->n_lights, NULL);
  if (!rc) rc = ar_lights_removed_sh(l->extractor, &view, seen.order, &removed);
  if (rc) return rc;
  ar_light_track(&l->tracker, f->lights, f->n_lights, &f->events);
  int64_t t2 = ar_now_ns();
  ar_sh ambient = seen;
  for (int i = 0; i < ar_sh_count(seen.order); i++)
    for (int k = 0; k < 3; k++) ambient.c[i][k] -= removed.c[i][k];
  double ground[3];
  ground_radiance(l, &ambient, f, ground);
  ar_probe_map_add_fill(l->map, ground, &ambient);
  ambient.order = l->desc.order; /* drop the bands above the order asked for */
  if (l->desc.dering && rings_negative(&ambient)) ar_sh_apply_window(&ambient, l->window);
  f->filter_reset = ar_sh_filter_update(&l->filter, &ambient, f->events.appeared || f->events.vanished, &f->sh);
  int64_t t3 = ar_now_ns();
  f->ms_sh = (double)(t1 - t0) * 1e-6;
  f->ms_lights = (double)(t2 - t1) * 1e-6;
  f->ms_total = (double)(t3 - t0) * 1e-6;
  return AR_OK;
}
