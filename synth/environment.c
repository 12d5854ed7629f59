/* Distant environments as lat-long maps, their dominant lights, and the tabletop's response to
 * them (irradiance and a Phong specular table), integrated texel by texel. */
#include "synth_internal.h"

#include "arcapture.h"
#include "arlighting.h"

#include <math.h>
#include <string.h>

#define DEG (M_PI / 180)
#define SUBSAMPLES 4 /* per texel side, to draw discs with exact coverage */

static void direction_from(double elevation, double azimuth, double d[3]) {
  d[0] = cos(elevation) * cos(azimuth);
  d[1] = cos(elevation) * sin(azimuth);
  d[2] = sin(elevation);
}

static double dot3(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/* The radiance of a procedural environment in direction d, before its disc lights. */
typedef void (*background_fn)(const double d[3], double rgb[3]);

static void sky_background(const double d[3], double rgb[3]) {
  static const double zenith[3] = {0.30, 0.45, 0.85}, horizon[3] = {1.10, 1.15, 1.25},
                      ground[3] = {0.22, 0.18, 0.14};
  if (d[2] < 0) {
    memcpy(rgb, ground, sizeof ground);
    return;
  }
  double t = sqrt(d[2]);
  for (int c = 0; c < 3; c++) rgb[c] = horizon[c] + (zenith[c] - horizon[c]) * t;
}

/* A room: walls, floor, ceiling, a window on the +y wall. */
static void room_background(const double d[3], double rgb[3]) {
  static const double wall[3] = {0.32, 0.30, 0.27}, floor_[3] = {0.15, 0.13, 0.11},
                      ceiling[3] = {0.42, 0.42, 0.40}, window[3] = {6.0, 6.5, 7.5};
  double el = asin(d[2] > 1 ? 1 : (d[2] < -1 ? -1 : d[2])), az = atan2(d[1], d[0]);
  const double *c = d[2] < 0 ? floor_ : (el > 55 * DEG ? ceiling : wall);
  if (az > 75 * DEG && az < 115 * DEG && el > 8 * DEG && el < 38 * DEG) c = window;
  memcpy(rgb, c, 3 * sizeof *c);
}

static void uniform_background(const double d[3], double rgb[3]) {
  (void)d;
  rgb[0] = rgb[1] = rgb[2] = 1.0;
}

/* Fills the map: each texel the mean of SUBSAMPLES^2 directions, discs drawn with coverage. */
static void paint(ar_image *map, background_fn bg, const disc *discs, int n_discs) {
  for (int v = 0; v < map->height; v++)
    for (int u = 0; u < map->width; u++) {
      double sum[3] = {0};
      for (int a = 0; a < SUBSAMPLES; a++)
        for (int b = 0; b < SUBSAMPLES; b++) {
          double d[3], rgb[3];
          ar_latlong_direction(map->width, map->height, u - 0.5 + (a + 0.5) / SUBSAMPLES,
                               v - 0.5 + (b + 0.5) / SUBSAMPLES, d);
          bg(d, rgb);
          for (int k = 0; k < n_discs; k++)
            if (dot3(d, discs[k].dir) >= discs[k].cos_radius)
              memcpy(rgb, discs[k].radiance, sizeof rgb);
          for (int c = 0; c < 3; c++) sum[c] += rgb[c];
        }
      float *px = ar_image_at(map, u, v);
      for (int c = 0; c < 3; c++) px[c] = (float)(sum[c] / (SUBSAMPLES * SUBSAMPLES));
    }
}

/* The truth of a disc light, measured on the map as drawn: over texels within 1.5 radii, the
 * covered solid angle (coverage = excess over the background / the disc's excess) and the mean
 * radiance above the background; their product is the light's energy in the map. */
static void measure_disc(const ar_image *map, background_fn bg, const disc *k, synth_light *out) {
  double omega = 0, centroid[3] = {0}, energy[3] = {0};
  double cos_search = cos(1.5 * acos(k->cos_radius));
  for (int v = 0; v < map->height; v++) {
    double domega = ar_latlong_texel_solid_angle(map->width, map->height, v);
    for (int u = 0; u < map->width; u++) {
      double d[3], b[3];
      ar_latlong_direction(map->width, map->height, u, v, d);
      if (dot3(d, k->dir) < cos_search) continue;
      bg(d, b);
      const float *px = ar_image_at(map, u, v);
      double excess = (px[0] + px[1] + px[2]) - (b[0] + b[1] + b[2]);
      double full = (k->radiance[0] + k->radiance[1] + k->radiance[2]) - (b[0] + b[1] + b[2]);
      if (excess <= 0 || full <= 0) continue;
      omega += excess / full * domega;
      for (int c = 0; c < 3; c++) {
        centroid[c] += excess * domega * d[c];
        energy[c] += (px[c] - b[c]) * domega;
      }
    }
  }
  double n = sqrt(dot3(centroid, centroid));
  for (int c = 0; c < 3; c++) {
    out->dir[c] = n > 0 ? centroid[c] / n : k->dir[c];
    out->radiance[c] = omega > 0 ? energy[c] / omega : 0;
  }
  out->solid_angle = omega;
}

static disc make_disc(double elevation_deg, double azimuth_deg, double radius_deg,
                      const double radiance[3]) {
  disc k;
  direction_from(elevation_deg * DEG, azimuth_deg * DEG, k.dir);
  k.cos_radius = cos(radius_deg * DEG);
  memcpy(k.radiance, radiance, sizeof k.radiance);
  return k;
}

/* E on the table and the Phong specular table, from a 4x-downsampled copy for the lobe. */
static void integrate_table(env_state *st, const material *m) {
  const ar_image *map = &st->map;
  memset(st->table_irradiance, 0, sizeof st->table_irradiance);
  for (int v = 0; v < map->height / 2; v++) {
    double domega = ar_latlong_texel_solid_angle(map->width, map->height, v);
    for (int u = 0; u < map->width; u++) {
      double d[3];
      ar_latlong_direction(map->width, map->height, u, v, d);
      const float *px = ar_image_at(map, u, v);
      for (int c = 0; c < 3; c++) st->table_irradiance[c] += px[c] * d[2] * domega;
    }
  }
  enum { DS = 4, W = SYNTH_ENV_W / DS, H = SYNTH_ENV_H / DS };
  static double small[H / 2][W][3], small_dir[H / 2][W][3], small_w[H / 2];
  for (int v = 0; v < H / 2; v++) {
    small_w[v] = ar_latlong_texel_solid_angle(W, H, v);
    for (int u = 0; u < W; u++) {
      double sum[3] = {0}, wsum = 0;
      for (int b = 0; b < DS; b++) {
        double w = ar_latlong_texel_solid_angle(map->width, map->height, v * DS + b);
        for (int a = 0; a < DS; a++) {
          const float *px = ar_image_at(map, u * DS + a, v * DS + b);
          for (int c = 0; c < 3; c++) sum[c] += px[c] * w;
          wsum += w;
        }
      }
      for (int c = 0; c < 3; c++) small[v][u][c] = sum[c] / wsum;
      ar_latlong_direction(W, H, u, v, small_dir[v][u]);
    }
  }
  double norm = m->rho_s * (m->n + 2) / (2 * M_PI);
  for (int i = 0; i < SPEC_EL; i++)
    for (int j = 0; j < SPEC_AZ; j++) {
      double r[3], acc[3] = {0};
      direction_from(i * (M_PI / 2) / (SPEC_EL - 1), j * 2 * M_PI / SPEC_AZ, r);
      for (int v = 0; v < H / 2; v++)
        for (int u = 0; u < W; u++) {
          double cg = dot3(small_dir[v][u], r);
          if (cg <= 0) continue;
          double f = norm * pow(cg, m->n) * small_dir[v][u][2] * small_w[v];
          for (int c = 0; c < 3; c++) acc[c] += small[v][u][c] * f;
        }
      for (int c = 0; c < 3; c++) st->spec[i][j][c] = (float)acc[c];
    }
}

/* Directions spread evenly over a disc (a Vogel spiral), for its share of occlusion. */
static void sample_disc(const disc *k, double out[DISC_SAMPLES][3]) {
  double u[3], v[3], helper[3] = {fabs(k->dir[0]) < 0.9 ? 1 : 0, fabs(k->dir[0]) < 0.9 ? 0 : 1, 0};
  u[0] = k->dir[1] * helper[2] - k->dir[2] * helper[1];
  u[1] = k->dir[2] * helper[0] - k->dir[0] * helper[2];
  u[2] = k->dir[0] * helper[1] - k->dir[1] * helper[0];
  double n = sqrt(dot3(u, u));
  for (int i = 0; i < 3; i++) u[i] /= n;
  v[0] = k->dir[1] * u[2] - k->dir[2] * u[1];
  v[1] = k->dir[2] * u[0] - k->dir[0] * u[2];
  v[2] = k->dir[0] * u[1] - k->dir[1] * u[0];
  double radius = acos(k->cos_radius);
  for (int s = 0; s < DISC_SAMPLES; s++) {
    double r = radius * sqrt((s + 0.5) / DISC_SAMPLES), phi = s * M_PI * (3 - sqrt(5));
    for (int i = 0; i < 3; i++)
      out[s][i] = cos(r) * k->dir[i] + sin(r) * (cos(phi) * u[i] + sin(phi) * v[i]);
  }
}

static int build_state(env_state *st, background_fn bg, const disc *discs, int n_discs,
                       const material *m, const box *bx) {
  int rc = ar_image_alloc(&st->map, AR_PIX_RGBF, SYNTH_ENV_W, SYNTH_ENV_H);
  if (rc) return rc;
  paint(&st->map, bg, discs, n_discs);
  st->n_lights = st->n_discs = n_discs;
  for (int k = 0; k < n_discs; k++) {
    measure_disc(&st->map, bg, &discs[k], &st->lights[k]);
    st->discs[k] = discs[k];
    sample_disc(&discs[k], st->disc_samples[k]);
  }
  integrate_table(st, m);
  rc = ar_sh_project_latlong(&st->map, 2, &st->sh, NULL);
  if (rc || !bx->present) return rc;
  ar_image background;
  rc = ar_image_alloc(&background, AR_PIX_RGBF, SYNTH_ENV_W, SYNTH_ENV_H);
  if (!rc) {
    paint(&background, bg, NULL, 0);
    rc = box_prepare(st, bx, &background, m);
  }
  ar_image_free(&background);
  return rc;
}

/* Replaces texels that are not finite and >= 0 by 0; returns how many. */
static long sanitize(ar_image *map) {
  long bad = 0;
  for (int v = 0; v < map->height; v++) {
    float *row = ar_image_at(map, 0, v);
    for (int i = 0; i < 3 * map->width; i++)
      if (!(isfinite(row[i]) && row[i] >= 0)) row[i] = 0, bad++;
  }
  return bad;
}

/* An environment from a lat-long HDR file, resampled to the synthesis resolution (4 x 4 bilinear
 * samples a texel). Its dominant lights are not known: the truth lists none. */
static int load_file_state(env_state *st, const char *path, const material *m, const box *bx) {
  env_state src = {0};
  int rc = ar_hdr_image_read(path, &src.map);
  if (rc) return rc;
  long bad = sanitize(&src.map);
  if (bad) ar_log(AR_LOG_WARN, "%s: %ld texel values not finite or negative, used as 0", path, bad);
  rc = ar_image_alloc(&st->map, AR_PIX_RGBF, SYNTH_ENV_W, SYNTH_ENV_H);
  for (int v = 0; !rc && v < SYNTH_ENV_H; v++)
    for (int u = 0; u < SYNTH_ENV_W; u++) {
      double sum[3] = {0};
      for (int b = 0; b < SUBSAMPLES; b++)
        for (int a = 0; a < SUBSAMPLES; a++) {
          double d[3], rgb[3];
          ar_latlong_direction(SYNTH_ENV_W, SYNTH_ENV_H, u - 0.5 + (a + 0.5) / SUBSAMPLES,
                               v - 0.5 + (b + 0.5) / SUBSAMPLES, d);
          env_lookup(&src, d, rgb);
          for (int c = 0; c < 3; c++) sum[c] += rgb[c];
        }
      float *px = ar_image_at(&st->map, u, v);
      for (int c = 0; c < 3; c++) px[c] = (float)(sum[c] / (SUBSAMPLES * SUBSAMPLES));
    }
  ar_image_free(&src.map);
  if (rc) return rc;
  st->n_lights = st->n_discs = 0;
  integrate_table(st, m);
  rc = ar_sh_project_latlong(&st->map, 2, &st->sh, NULL);
  return rc || !bx->present ? rc : box_prepare(st, bx, &st->map, m);
}

int env_build(environment *env, const char *kind, const char *file, double switch_t_s,
              const material *table, const box *bx) {
  memset(env, 0, sizeof *env);
  snprintf(env->kind, sizeof env->kind, "%s", kind);
  env->switch_t_s = -1;
  env->n_states = 1;
  if (strcmp(kind, "sky") == 0) {
    static const double sun[3] = {1500, 1400, 1250};
    disc d = make_disc(48, 30, 2.5, sun);
    return build_state(&env->states[0], sky_background, &d, 1, table, bx);
  }
  if (strcmp(kind, "room") == 0) {
    /* a shaded lamp (14 degrees across its shade, as a probe sees a table lamp a metre and a half
     * up): dim enough that the probe's shortest exposure (500 us) holds it unclipped */
    static const double lamp[3] = {30, 23.5, 15};
    disc d = make_disc(68, 200, 7, lamp);
    int rc = build_state(&env->states[0], room_background, NULL, 0, table, bx);
    if (rc || switch_t_s < 0) return rc;
    env->n_states = 2;
    env->switch_t_s = switch_t_s;
    return build_state(&env->states[1], room_background, &d, 1, table, bx);
  }
  if (strcmp(kind, "uniform") == 0) return build_state(&env->states[0], uniform_background, NULL, 0, table, bx);
  if (strcmp(kind, "file") == 0 && file) {
    snprintf(env->source, sizeof env->source, "%s", file);
    return load_file_state(&env->states[0], file, table, bx);
  }
  ar_log(AR_LOG_ERROR, "environment kind '%s' is not known (sky, room, uniform, file)", kind);
  return AR_EINVAL;
}

void env_free(environment *env) {
  for (int s = 0; s < 2; s++) {
    ar_image_free(&env->states[s].map);
    box_free(&env->states[s]);
  }
}

void env_lookup(const env_state *st, const double dir[3], double rgb[3]) {
  const ar_image *m = &st->map;
  double n = sqrt(dot3(dir, dir)), d[3] = {dir[0] / n, dir[1] / n, dir[2] / n}, u, v;
  ar_latlong_coords(m->width, m->height, d, &u, &v);
  int u0 = (int)floor(u), v0 = (int)floor(v);
  double fu = u - u0, fv = v - v0;
  rgb[0] = rgb[1] = rgb[2] = 0;
  for (int b = 0; b < 2; b++)
    for (int a = 0; a < 2; a++) {
      int uu = ((u0 + a) % m->width + m->width) % m->width;
      int vv = v0 + b < 0 ? 0 : (v0 + b >= m->height ? m->height - 1 : v0 + b);
      double w = (a ? fu : 1 - fu) * (b ? fv : 1 - fv);
      const float *px = ar_image_at(m, uu, vv);
      for (int c = 0; c < 3; c++) rgb[c] += w * px[c];
    }
}

void env_table_specular(const env_state *st, const double r[3], double rgb[3]) {
  double el = asin(r[2] > 1 ? 1 : (r[2] < 0 ? 0 : r[2])), az = atan2(r[1], r[0]);
  if (az < 0) az += 2 * M_PI;
  double fi = el / (M_PI / 2) * (SPEC_EL - 1), fj = az / (2 * M_PI) * SPEC_AZ;
  int i0 = (int)fi, j0 = (int)fj;
  if (i0 >= SPEC_EL - 1) i0 = SPEC_EL - 2;
  double ti = fi - i0, tj = fj - j0;
  int j1 = (j0 + 1) % SPEC_AZ;
  j0 %= SPEC_AZ;
  for (int c = 0; c < 3; c++) {
    rgb[c] = (1 - ti) * ((1 - tj) * st->spec[i0][j0][c] + tj * st->spec[i0][j1][c]) +
             ti * ((1 - tj) * st->spec[i0 + 1][j0][c] + tj * st->spec[i0 + 1][j1][c]);
  }
}
