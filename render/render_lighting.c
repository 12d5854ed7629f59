/* The renderer's lighting from a lat-long map: the table below the horizon, the dominant lights
 * taken out as lights, the rest as ambient SH. */
#include "arrender.h"

#include <math.h>
#include <string.h>

/* Rows whose centre lies below the horizon get radiance fill (the table seen from above). */
static void fill_below_horizon(ar_image *env, const float fill[3]) {
  for (int y = 0; y < env->height; y++) {
    double dir[3];
    ar_latlong_direction(env->width, env->height, 0.5, y + 0.5, dir);
    if (dir[2] >= 0) continue;
    for (int x = 0; x < env->width; x++) memcpy(ar_image_at(env, x, y), fill, sizeof(float) * 3);
  }
}

/* The table's radiance: albedo x the irradiance the sky (upper hemisphere) gives it / pi. */
static int table_radiance(ar_image *env, const double albedo[3], float fill[3]) {
  const float black[3] = {0, 0, 0};
  fill_below_horizon(env, black);
  ar_sh sh;
  int rc = ar_sh_project_latlong(env, 2, &sh, NULL);
  if (rc) return rc;
  double up[3] = {0, 0, 1}, e[3];
  ar_sh_irradiance_any(&sh, up, e);
  for (int c = 0; c < 3; c++) fill[c] = (float)(albedo[c] * fmax(0, e[c]) / M_PI);
  return AR_OK;
}

static void copy_rows(const ar_image *from, ar_image *to) {
  for (int y = 0; y < to->height; y++)
    memcpy(ar_image_at(to, 0, y), ar_image_at(from, 0, y), sizeof(float) * 3 * (size_t)to->width);
}

/* A copy of the map with the table below the horizon (env allocated here, freed on failure). */
static int with_table_below(const ar_image *in, const double albedo[3], ar_image *env) {
  int rc = ar_image_alloc(env, AR_PIX_RGBF, in->width, in->height);
  if (rc) return rc;
  copy_rows(in, env);
  float fill[3];
  rc = table_radiance(env, albedo, fill); /* from the sky alone: below the horizon blackened */
  copy_rows(in, env);
  fill_below_horizon(env, fill);
  if (rc) ar_image_free(env);
  return rc;
}

/* The glossy maps of an ambient, with its own order-8 SH. */
static int update_glossy(ar_glossy *g, const ar_image *ambient) {
  ar_sh sh8;
  int rc = ar_sh_project_latlong(ambient, AR_SH_MAX_ORDER, &sh8, NULL);
  if (!rc) rc = ar_glossy_update(g, ambient, &sh8, NULL);
  return rc;
}

int ar_render_glossy_update(ar_glossy *g, const ar_image *env_in, int max_lights, double light_threshold,
                            const double table_albedo[3]) {
  if (!g || !env_in || env_in->format != AR_PIX_RGBF || max_lights < 0 || max_lights > AR_RENDER_MAX_LIGHTS) return AR_EINVAL;
  ar_image env, residual = {0};
  int rc = with_table_below(env_in, table_albedo, &env);
  if (rc) return rc;
  if (max_lights == 0) rc = update_glossy(g, &env);
  if (rc || max_lights == 0) {
    ar_image_free(&env);
    return rc;
  }
  ar_light_extractor *x = NULL;
  rc = ar_light_extractor_create(&x, env.width, env.height);
  if (!rc) rc = ar_image_alloc(&residual, AR_PIX_RGBF, env.width, env.height);
  ar_env_view view = {.radiance = &env};
  ar_light lights[AR_MAX_LIGHTS];
  int n = 0;
  ar_light_options lo = {.max_lights = max_lights, .threshold = light_threshold};
  if (!rc) rc = ar_lights_extract(x, &view, &lo, lights, &n, &residual);
  if (!rc) rc = update_glossy(g, &residual);
  ar_light_extractor_destroy(x);
  ar_image_free(&residual);
  ar_image_free(&env);
  return rc;
}

int ar_render_lighting_from_latlong(const ar_image *env_in, int order, int max_lights, double light_threshold,
                                    const double table_albedo[3], ar_glossy *glossy, ar_render_lighting *out) {
  memset(out, 0, sizeof *out);
  if (!env_in || env_in->format != AR_PIX_RGBF || order < 1 || order > AR_SH_MAX_ORDER || max_lights < 0 ||
      max_lights > AR_RENDER_MAX_LIGHTS)
    return AR_EINVAL;
  ar_image env;
  int rc = with_table_below(env_in, table_albedo, &env);
  if (rc) return rc;
  rc = ar_sh_project_latlong(&env, order, &out->sh, NULL);
  if (!rc && glossy) rc = ar_render_glossy_update(glossy, env_in, max_lights, light_threshold, table_albedo);
  out->glossy = glossy;
  if (rc || max_lights == 0) goto done;
  ar_light_extractor *x;
  rc = ar_light_extractor_create(&x, env.width, env.height);
  if (rc) goto done;
  ar_env_view view = {.radiance = &env};
  ar_light lights[AR_MAX_LIGHTS];
  int n = 0;
  ar_light_options lo = {.max_lights = max_lights, .threshold = light_threshold};
  rc = ar_lights_extract(x, &view, &lo, lights, &n, NULL);
  ar_sh removed;
  if (!rc && n > 0) rc = ar_lights_removed_sh(x, &view, order, &removed);
  ar_light_extractor_destroy(x);
  if (rc) goto done;
  if (n > 0)
    for (int i = 0; i < ar_sh_count(order); i++)
      for (int c = 0; c < 3; c++) out->sh.c[i][c] -= removed.c[i][c];
  out->n_lights = n < AR_RENDER_MAX_LIGHTS ? n : AR_RENDER_MAX_LIGHTS;
  for (int i = 0; i < out->n_lights; i++) {
    memcpy(out->lights[i].dir, lights[i].dir, sizeof lights[i].dir);
    memcpy(out->lights[i].irradiance, lights[i].power, sizeof lights[i].power);
    out->lights[i].solid_angle = lights[i].solid_angle;
    out->lights[i].casts_shadow = lights[i].dir[2] > 0; /* a light below the table is the table's fill */
  }
done:
  ar_image_free(&env);
  if (!rc) rc = ar_render_lighting_validate(out);
  return rc;
}

/* The Phong lobe's SH factors; beyond n = 200 its Gaussian limit exp(-l(l+1) / 2n) (the quadrature of
 * ar_phong_band cannot resolve lobes that narrow). */
static double specular_band(double n, int l) { return n > 200 ? exp(-l * (l + 1) / (2 * n)) : ar_phong_band(n, l); }

void ar_specular_source_for(const ar_render_lighting *l, int order, double n, ar_specular_source *out) {
  memset(out, 0, sizeof *out);
  for (int k = 0; k <= order; k++) out->band[k] = specular_band(n, k);
  int levels = ar_glossy_levels(l->glossy);
  if (levels == 0 || specular_band(n, order + 1) <= 0.05) return;
  out->glossy = true;
  double e_lo, e_hi;
  out->lo = out->hi = levels - 1;
  for (int k = 0; k < levels; k++) {
    ar_glossy_level(l->glossy, k, &e_hi);
    if (n <= e_hi) {
      out->hi = k, out->lo = k > 0 ? k - 1 : 0;
      break;
    }
  }
  ar_glossy_level(l->glossy, out->lo, &e_lo);
  ar_glossy_level(l->glossy, out->hi, &e_hi);
  out->mix = out->hi == out->lo ? 0 : fmin(fmax(log(n / e_lo) / log(e_hi / e_lo), 0), 1);
}

double ar_render_light_falloff(const ar_render_lighting *l, int i, const double p[3]) {
  if (!l->lights[i].positioned) return 1;
  double ref = 0, here = 0;
  for (int k = 0; k < 3; k++) {
    double a = l->lights[i].position[k] - l->lights[i].measured_at[k], b = l->lights[i].position[k] - p[k];
    ref += a * a, here += b * b;
  }
  return here > 1e-12 ? ref / here : 1;
}

void ar_render_light_direction(const ar_render_lighting *l, int i, const double p[3], double d[3]) {
  memcpy(d, l->lights[i].dir, sizeof(double) * 3);
  if (!l->lights[i].positioned) return;
  double v[3], len = 0;
  for (int k = 0; k < 3; k++) v[k] = l->lights[i].position[k] - p[k], len += v[k] * v[k];
  len = sqrt(len);
  for (int k = 0; len > 0 && k < 3; k++) d[k] = v[k] / len;
}

int ar_render_lighting_from_frame(const ar_lighting_frame *f, const double scale[3], const double probe_position[3],
                                  ar_render_lighting *out) {
  memset(out, 0, sizeof *out);
  static const double one[3] = {1, 1, 1};
  if (!scale) scale = one;
  out->sh.order = f->sh.order;
  for (int i = 0; i < ar_sh_count(f->sh.order); i++)
    for (int c = 0; c < 3; c++) out->sh.c[i][c] = f->sh.c[i][c] * scale[c];
  out->n_lights = f->n_lights < AR_RENDER_MAX_LIGHTS ? f->n_lights : AR_RENDER_MAX_LIGHTS;
  for (int i = 0; i < out->n_lights; i++) {
    memcpy(out->lights[i].dir, f->lights[i].dir, sizeof out->lights[i].dir);
    for (int c = 0; c < 3; c++) out->lights[i].irradiance[c] = f->lights[i].power[c] * scale[c];
    out->lights[i].solid_angle = f->lights[i].solid_angle;
    out->lights[i].casts_shadow = f->lights[i].dir[2] > 0;
    out->lights[i].positioned = probe_position && f->lights[i].placed && f->lights[i].position[2] > 0;
    memcpy(out->lights[i].position, f->lights[i].position, sizeof out->lights[i].position);
    if (probe_position) memcpy(out->lights[i].measured_at, probe_position, sizeof out->lights[i].measured_at);
  }
  return ar_render_lighting_validate(out);
}

int ar_render_lighting_validate(const ar_render_lighting *l) {
  if (l->sh.order < 1 || l->sh.order > AR_SH_MAX_ORDER || l->n_lights < 0 || l->n_lights > AR_RENDER_MAX_LIGHTS)
    return AR_EINVAL;
  for (int i = 0; i < ar_sh_count(l->sh.order); i++)
    for (int c = 0; c < 3; c++)
      if (!isfinite(l->sh.c[i][c])) return AR_EINVAL;
  for (int i = 0; i < l->n_lights; i++) {
    const double *d = l->lights[i].dir;
    if (!(fabs(d[0] * d[0] + d[1] * d[1] + d[2] * d[2] - 1) < 1e-6) || !(l->lights[i].solid_angle >= 0) ||
        !isfinite(l->lights[i].solid_angle))
      return AR_EINVAL;
    for (int k = 0; l->lights[i].positioned && k < 3; k++)
      if (!isfinite(l->lights[i].position[k]) || fabs(l->lights[i].position[k]) > 1e4 ||
          !isfinite(l->lights[i].measured_at[k]) || fabs(l->lights[i].measured_at[k]) > 1e4)
        return AR_EINVAL;
    for (int c = 0; c < 3; c++)
      if (!(l->lights[i].irradiance[c] >= 0) || !isfinite(l->lights[i].irradiance[c])) return AR_EINVAL;
  }
  return AR_OK;
}
