/* arlux bench sh and arlux bench lights: what SH order, resolution and light extraction cost in
 * time and accuracy. The reference irradiance is brute-force cosine integration of the full map. */
#include "arbench.h"
#include "bench_common.h"

#include "arcapture.h"
#include "arlighting.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define NORMALS 100

static double luma3(const double *c) { return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]; }

static void fibonacci(int n, int k, double d[3]) {
  double z = 1 - (2.0 * k + 1) / n, r = sqrt(fmax(0, 1 - z * z)), phi = k * M_PI * (3 - sqrt(5));
  d[0] = r * cos(phi), d[1] = r * sin(phi), d[2] = z;
}

typedef struct ref_map {
  char name[64];
  ar_image full;
  double E[NORMALS], mean_E; /* brute-force irradiance (luminance) at the normals */
} ref_map;

static void reference(ref_map *m) {
  const ar_image *img = &m->full;
  double *dirs = malloc(sizeof(double) * 4 * (size_t)img->width * img->height);
  for (int v = 0, i = 0; v < img->height; v++)
    for (int u = 0; u < img->width; u++, i++) {
      ar_latlong_direction(img->width, img->height, u, v, &dirs[4 * i]);
      const float *px = ar_image_at(img, u, v);
      double rgb[3] = {px[0], px[1], px[2]}, y = luma3(rgb);
      dirs[4 * i + 3] = isfinite(y) && y > 0 ? y * ar_latlong_texel_solid_angle(img->width, img->height, v) : 0;
    }
  m->mean_E = 0;
  for (int k = 0; k < NORMALS; k++) {
    double n[3], e = 0;
    fibonacci(NORMALS, k, n);
    for (int i = 0; i < img->width * img->height; i++) {
      const double *d = &dirs[4 * i];
      double c = n[0] * d[0] + n[1] * d[1] + n[2] * d[2];
      if (c > 0) e += c * d[3];
    }
    m->E[k] = e;
    m->mean_E += e / NORMALS;
  }
  free(dirs);
}

/* Area average to width n (height n / 2), weighting rows by solid angle. */
static int downsample(const ar_image *src, int n, ar_image *dst) {
  if (n > src->width || src->width % n) return AR_EINVAL;
  int f = src->width / n, h = n / 2;
  int rc = ar_image_alloc(dst, AR_PIX_RGBF, n, h);
  for (int v = 0; !rc && v < h; v++)
    for (int u = 0; u < n; u++) {
      double sum[3] = {0}, wsum = 0;
      for (int b = 0; b < f; b++) {
        double w = ar_latlong_texel_solid_angle(src->width, src->height, v * f + b);
        for (int a = 0; a < f; a++) {
          const float *px = ar_image_at(src, u * f + a, v * f + b);
          for (int c = 0; c < 3; c++) sum[c] += (isfinite(px[c]) && px[c] > 0 ? px[c] : 0) * w;
          wsum += w;
        }
      }
      float *out = ar_image_at(dst, u, v);
      for (int c = 0; c < 3; c++) out[c] = (float)(sum[c] / wsum);
    }
  return rc;
}

/* Mean and max irradiance error of sh, relative to the map's mean irradiance. */
static void irradiance_error(const ref_map *m, const ar_sh *sh, double *mean, double *max) {
  *mean = *max = 0;
  for (int k = 0; k < NORMALS; k++) {
    double n[3], E[3];
    fibonacci(NORMALS, k, n);
    ar_sh_irradiance_any(sh, n, E);
    double e = fabs(luma3(E) - m->E[k]) / m->mean_E;
    *mean += e / NORMALS;
    *max = fmax(*max, e);
  }
}

typedef struct project_job {
  const ar_image *img;
  int order;
  ar_sh sh;
} project_job;

static void run_project(void *arg) {
  project_job *j = arg;
  ar_sh_project_latlong(j->img, j->order, &j->sh, NULL);
}

static int load_maps(const char *data, ref_map *maps, int max) {
  static const char *const files[] = {
      "hdr_envmaps_blender_cc0/city.exr", "hdr_envmaps_blender_cc0/courtyard.exr",
      "hdr_envmaps_blender_cc0/forest.exr", "hdr_envmaps_blender_cc0/interior.exr",
      "hdr_envmaps_blender_cc0/night.exr", "hdr_envmaps_blender_cc0/studio.exr",
      "hdr_envmaps_blender_cc0/sunrise.exr", "hdr_envmaps_blender_cc0/sunset.exr",
      "hdr_envmaps_probulator/ennis.hdr", "hdr_envmaps_probulator/grace.hdr",
      "hdr_envmaps_probulator/pisa.hdr", "hdr_envmaps_probulator/uffizi.hdr",
      "hdr_envmaps_probulator/wells.hdr"};
  int n = 0;
  for (size_t i = 0; i < sizeof files / sizeof files[0] && n < max; i++) {
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", data, files[i]);
    if (ar_hdr_image_read(path, &maps[n].full)) continue;
    snprintf(maps[n].name, sizeof maps[n].name, "%s", strrchr(files[i], '/') + 1);
    reference(&maps[n]);
    n++;
  }
  return n;
}

/* Order x resolution: error averaged over the maps that have that resolution, time median. */
static void order_resolution_table(bench_out *b, ref_map *maps, int n) {
  static const int sizes[] = {16, 32, 64, 128, 256, 512, 1024};
  for (int order = 1; order <= 6; order++)
    for (size_t s = 0; s < sizeof sizes / sizeof sizes[0]; s++) {
      double err = 0, worst = 0, ms[16];
      int used = 0;
      for (int m = 0; m < n; m++) {
        ar_image small;
        if (downsample(&maps[m].full, sizes[s], &small)) continue;
        project_job j = {.img = &small, .order = order};
        ms[used] = bench_median_ms(run_project, &j, 3);
        double mean, max;
        irradiance_error(&maps[m], &j.sh, &mean, &max);
        err += mean, worst = fmax(worst, max), used++;
        ar_image_free(&small);
      }
      if (!used) continue;
      for (int i = 1; i < used; i++) /* insertion sort for the median */
        for (int k = i; k > 0 && ms[k] < ms[k - 1]; k--) {
          double t = ms[k];
          ms[k] = ms[k - 1], ms[k - 1] = t;
        }
      cJSON *row = cJSON_CreateObject();
      cJSON_AddStringToObject(row, "table", "order-resolution");
      cJSON_AddNumberToObject(row, "order", order);
      cJSON_AddNumberToObject(row, "resolution_px", sizes[s]);
      cJSON_AddNumberToObject(row, "maps", used);
      cJSON_AddNumberToObject(row, "error", err / used);
      cJSON_AddNumberToObject(row, "max_error", worst);
      cJSON_AddNumberToObject(row, "ms", ms[used / 2]);
      char text[160];
      snprintf(text, sizeof text, "order %d  %4dx%-4d  %2d maps  mean error %6.2f %%  max %6.2f %%  %8.3f ms",
               order, sizes[s], sizes[s] / 2, used, 100 * err / used, 100 * worst, ms[used / 2]);
      bench_row(b, row, text);
    }
}

/* As irradiance_error, for order-2 SH of the residual plus the lights as distant sources. */
static void lights_plus_sh_error(const ref_map *m, const ar_sh *sh, const ar_light *l, int nl,
                                 double *mean, double *max) {
  *mean = *max = 0;
  for (int k = 0; k < NORMALS; k++) {
    double n[3], E[3];
    fibonacci(NORMALS, k, n);
    ar_sh_irradiance_any(sh, n, E);
    for (int i = 0; i < nl; i++) {
      double c = fmax(0, n[0] * l[i].dir[0] + n[1] * l[i].dir[1] + n[2] * l[i].dir[2]);
      for (int q = 0; q < 3; q++) E[q] += l[i].power[q] * c;
    }
    double e = fabs(luma3(E) - m->E[k]) / m->mean_E;
    *mean += e / NORMALS;
    *max = fmax(*max, e);
  }
}

/* Per map at order 2, full resolution: SH alone, deringed, and lights taken out first. */
static void per_map_table(bench_out *b, ref_map *maps, int n) {
  double w[3];
  ar_sh_dering_window(2, w);
  for (int m = 0; m < n; m++) {
    ar_sh sh;
    ar_sh_project_latlong(&maps[m].full, 2, &sh, NULL);
    double mean, max, dmean, dmax, lmean = 0, lmax = 0;
    irradiance_error(&maps[m], &sh, &mean, &max);
    ar_sh_apply_window(&sh, w);
    irradiance_error(&maps[m], &sh, &dmean, &dmax);
    ar_light_extractor *x;
    ar_image residual;
    ar_light lights[AR_MAX_LIGHTS];
    int nl = 0;
    if (!ar_light_extractor_create(&x, maps[m].full.width, maps[m].full.height) &&
        !ar_image_alloc(&residual, AR_PIX_RGBF, maps[m].full.width, maps[m].full.height)) {
      ar_env_view view = {.radiance = &maps[m].full};
      ar_light_options opt = {.threshold = 10, .min_share = 0.02};
      ar_lights_extract(x, &view, &opt, lights, &nl, &residual);
      ar_sh_project_latlong(&residual, 2, &sh, NULL);
      lights_plus_sh_error(&maps[m], &sh, lights, nl, &lmean, &lmax);
      ar_image_free(&residual);
    }
    ar_light_extractor_destroy(x);
    cJSON *row = cJSON_CreateObject();
    cJSON_AddStringToObject(row, "table", "per-map-order-2");
    cJSON_AddStringToObject(row, "map", maps[m].name);
    cJSON_AddNumberToObject(row, "resolution_px", maps[m].full.width);
    cJSON_AddNumberToObject(row, "error", mean);
    cJSON_AddNumberToObject(row, "max_error", max);
    cJSON_AddNumberToObject(row, "error_deringed", dmean);
    cJSON_AddNumberToObject(row, "max_error_deringed", dmax);
    cJSON_AddNumberToObject(row, "lights", nl);
    cJSON_AddNumberToObject(row, "error_lights_sh", lmean);
    cJSON_AddNumberToObject(row, "max_error_lights_sh", lmax);
    char text[260];
    snprintf(text, sizeof text, "%-14s order 2: mean error %5.2f %%, max %5.2f %%; deringed %5.2f %%, max %5.2f %%; "
             "%d lights + SH %5.2f %%, max %5.2f %%",
             maps[m].name, 100 * mean, 100 * max, 100 * dmean, 100 * dmax, nl, 100 * lmean, 100 * lmax);
    bench_row(b, row, text);
  }
}

static const ar_camera probe_cam = {.model = AR_CAMERA_FISHEYE, .width = 512, .height = 512,
                                    .fx = 150.0, .fy = 150.4, .cx = 255.6, .cy = 256.2,
                                    .dist = {0.015, -0.004, 0.0008, -0.0001}, .max_theta = 0.55 * M_PI};

/* The probe's view of a lat-long map: nearest texel at each pixel's direction. */
static void probe_view(const ar_probe_map *pm, const ar_image *map, ar_image *img) {
  ar_image_alloc(img, AR_PIX_RGBF, 512, 512);
  for (int y = 0; y < 512; y++)
    for (int x = 0; x < 512; x++) {
      float dir[3];
      if (ar_probe_map_pixel(pm, x, y, dir) <= 0) continue;
      double d[3] = {dir[0], dir[1], dir[2]}, u, v;
      ar_latlong_coords(map->width, map->height, d, &u, &v);
      int iu = ((int)lrint(u) % map->width + map->width) % map->width;
      int iv = (int)lrint(v) < 0 ? 0 : ((int)lrint(v) >= map->height ? map->height - 1 : (int)lrint(v));
      memcpy(ar_image_at(img, x, y), ar_image_at(map, iu, iv), 3 * sizeof(float));
    }
}

typedef struct probe_job {
  ar_probe_map *map;
  const ar_image *img;
  ar_sh sh;
} probe_job;

static void run_probe(void *arg) {
  probe_job *j = arg;
  ar_probe_project(j->map, j->img, 2, NULL, &j->sh, NULL);
}

/* Order 2 from a 512^2 fisheye: cell size against coefficient error (vs 1-pixel cells) and ms. */
static void probe_cost_table(bench_out *b, const ref_map *city) {
  static const int cells[] = {1, 2, 4, 8, 16, 32, 64};
  ar_sh reference_sh = {0};
  for (size_t c = 0; c < sizeof cells / sizeof cells[0]; c++) {
    ar_probe_map *pm;
    ar_probe_map_desc d = {.camera = &probe_cam, .cell = cells[c]};
    if (ar_probe_map_create(&pm, &d)) continue;
    ar_image img;
    probe_view(pm, &city->full, &img);
    probe_job j = {.map = pm, .img = &img};
    double ms = bench_median_ms(run_probe, &j, 51);
    if (c == 0) reference_sh = j.sh;
    double err = 0;
    for (int i = 0; i < 9; i++)
      for (int k = 0; k < 3; k++) err = fmax(err, fabs(j.sh.c[i][k] - reference_sh.c[i][k]) / reference_sh.c[0][k]);
    cJSON *row = cJSON_CreateObject();
    cJSON_AddStringToObject(row, "table", "probe-512-order-2");
    cJSON_AddNumberToObject(row, "cell_px", cells[c]);
    cJSON_AddNumberToObject(row, "error", err);
    cJSON_AddNumberToObject(row, "ms", ms);
    char text[160];
    snprintf(text, sizeof text, "probe 512x512, cells of %2dx%-2d: coefficient error %.2g of L00 (vs 1x1), %.3f ms",
             cells[c], cells[c], err, ms);
    bench_row(b, row, text);
    ar_image_free(&img);
    ar_probe_map_destroy(pm);
  }
}

/* The glossy prefilter's cost per level (median of 5 updates) on a map at 512 x 256. */
static void glossy_table(bench_out *b, const ref_map *m) {
  ar_image src;
  if (downsample(&m->full, 512, &src)) return;
  ar_sh sh8;
  ar_sh_project_latlong(&src, 8, &sh8, NULL);
  ar_glossy *g;
  if (ar_glossy_create(&g, NULL)) return;
  double runs[5][AR_GLOSSY_MAX_LEVELS];
  for (int r = 0; r < 5; r++) ar_glossy_update(g, &src, &sh8, runs[r]);
  for (int k = 0; k < ar_glossy_levels(g); k++) {
    double t[5], n;
    for (int r = 0; r < 5; r++) t[r] = runs[r][k];
    for (int i = 1; i < 5; i++)
      for (int j = i; j > 0 && t[j] < t[j - 1]; j--) {
        double x = t[j];
        t[j] = t[j - 1], t[j - 1] = x;
      }
    const ar_cubemap *c = ar_glossy_level(g, k, &n);
    cJSON *row = cJSON_CreateObject();
    cJSON_AddStringToObject(row, "table", "glossy");
    cJSON_AddNumberToObject(row, "exponent", n);
    cJSON_AddNumberToObject(row, "face", c->size);
    cJSON_AddStringToObject(row, "method", n <= 8 ? "sh-order-8" : "lobe-samples-36");
    cJSON_AddNumberToObject(row, "ms", t[2]);
    char text[160];
    snprintf(text, sizeof text, "glossy level %d: Phong n = %3g, 6 x %dx%d, %s, %.3f ms", k, n, c->size, c->size,
             n <= 8 ? "SH order 8" : "36 lobe samples", t[2]);
    bench_row(b, row, text);
  }
  ar_glossy_destroy(g);
  ar_image_free(&src);
}

int ar_bench_sh(const char *data, bool quick, bool json) {
  ref_map *maps = calloc(16, sizeof *maps);
  int n = maps ? load_maps(data, maps, quick ? 1 : 16) : 0; /* quick: city.exr alone */
  if (n == 0) {
    fprintf(stderr, "arlux bench sh: no HDR maps found under %s\n", data);
    free(maps);
    return 1;
  }
  bench_out b;
  bench_begin(&b, "sh", json);
  order_resolution_table(&b, maps, n);
  per_map_table(&b, maps, n);
  probe_cost_table(&b, &maps[0]);
  glossy_table(&b, &maps[0]);
  for (int m = 0; m < n; m++) ar_image_free(&maps[m].full);
  free(maps);
  return bench_end(&b);
}

/* >>lights ---------------------------------------------------------------------------------- */

typedef struct lights_job {
  ar_light_extractor *x;
  ar_env_view view;
  ar_light_options opt;
  ar_light lights[AR_MAX_LIGHTS];
  int n;
} lights_job;

static void run_lights(void *arg) {
  lights_job *j = arg;
  ar_lights_extract(j->x, &j->view, &j->opt, j->lights, &j->n, NULL);
}

/* A sky with a sun disc (radius 2.5 deg, 1e4 x the sky) at a direction; its excess energy. */
static double sky_with_sun(ar_image *img, const double sun[3], const ar_probe_map *pm) {
  double cos_r = cos(2.5 * M_PI / 180), L_sun = 1e4;
  for (int y = 0; y < img->height; y++)
    for (int x = 0; x < img->width; x++) {
      double d[3];
      if (pm) {
        float f[3];
        if (ar_probe_map_pixel(pm, x, y, f) <= 0) continue;
        d[0] = f[0], d[1] = f[1], d[2] = f[2];
      } else {
        ar_latlong_direction(img->width, img->height, x, y, d);
      }
      double L = d[2] >= 0 ? 0.5 + 0.5 * d[2] : 0.2;
      if (d[0] * sun[0] + d[1] * sun[1] + d[2] * sun[2] >= cos_r) L = L_sun;
      float *px = ar_image_at(img, x, y);
      px[0] = px[1] = px[2] = (float)L;
    }
  return (L_sun - (0.5 + 0.5 * sun[2])) * 2 * M_PI * (1 - cos_r);
}

typedef struct pipeline_job {
  ar_lighting *l;
  const ar_image *img;
  ar_lighting_frame f;
} pipeline_job;

static void run_pipeline(void *arg) {
  pipeline_job *j = arg;
  ar_lighting_update(j->l, j->img, 0, &j->f);
}

/* The whole per-frame pipeline (SH, lights in one pass, tracking, fill, filter) on a 512^2 probe. */
static void pipeline_rows(bench_out *b, const ar_probe_map *pm) {
  ar_image img;
  ar_image_alloc(&img, AR_PIX_RGBF, 512, 512);
  double sun[3] = {cos(0.7) * cos(2.0), cos(0.7) * sin(2.0), sin(0.7)};
  sky_with_sun(&img, sun, pm);
  static const int cells[] = {4, 8, 16};
  for (size_t c = 0; c < sizeof cells / sizeof cells[0]; c++) {
    pipeline_job j = {.img = &img};
    ar_lighting_desc d = {.probe = {.camera = &probe_cam, .cell = cells[c]}, .ground_albedo = {0.3, 0.3, 0.3}};
    if (ar_lighting_create(&j.l, &d)) continue;
    double ms = bench_median_ms(run_pipeline, &j, 21);
    cJSON *row = cJSON_CreateObject();
    cJSON_AddStringToObject(row, "source", "pipeline-probe-512x512");
    cJSON_AddNumberToObject(row, "cell_px", cells[c]);
    cJSON_AddNumberToObject(row, "lights", j.f.n_lights);
    cJSON_AddNumberToObject(row, "sh_ms", j.f.ms_sh);
    cJSON_AddNumberToObject(row, "lights_ms", j.f.ms_lights);
    cJSON_AddNumberToObject(row, "ms", ms);
    char text[200];
    snprintf(text, sizeof text, "pipeline, probe 512x512, cells %2d: %d light, SH %.3f ms + lights %.3f ms, %.3f ms a frame",
             cells[c], j.f.n_lights, j.f.ms_sh, j.f.ms_lights, ms);
    bench_row(b, row, text);
    ar_lighting_destroy(j.l);
  }
  ar_image_free(&img);
}

int ar_bench_lights(bool json) {
  bench_out b;
  bench_begin(&b, "lights", json);
  ar_probe_map *pm;
  ar_probe_map_desc d = {.camera = &probe_cam};
  if (ar_probe_map_create(&pm, &d)) return 1;
  static const double thresholds[] = {5, 10, 20, 50};
  for (int kind = 0; kind < 2; kind++)
    for (size_t t = 0; t < sizeof thresholds / sizeof thresholds[0]; t++) {
      ar_image img;
      int w = 512, h = kind == 0 ? 256 : 512;
      ar_image_alloc(&img, AR_PIX_RGBF, w, h);
      lights_job j = {.view = {.radiance = &img, .probe = kind ? pm : NULL}, .opt = {.threshold = thresholds[t]}};
      ar_light_extractor_create(&j.x, w, h);
      double dir_err = 0, energy_err = 0, ms = 0;
      int trials = 8, found = 0;
      for (int k = 0; k < trials; k++) {
        double el = (15 + 60.0 * k / trials) * M_PI / 180, az = 2 * M_PI * k / trials + 0.3;
        double sun[3] = {cos(el) * cos(az), cos(el) * sin(az), sin(el)};
        double energy = sky_with_sun(&img, sun, kind ? pm : NULL);
        ms += bench_median_ms(run_lights, &j, 5) / trials;
        if (j.n < 1) continue;
        found++;
        double c = j.lights[0].dir[0] * sun[0] + j.lights[0].dir[1] * sun[1] + j.lights[0].dir[2] * sun[2];
        dir_err += acos(fmin(1, c)) * 180 / M_PI;
        energy_err += fabs(j.lights[0].power[1] / energy - 1);
      }
      cJSON *row = cJSON_CreateObject();
      cJSON_AddStringToObject(row, "source", kind ? "probe-512x512" : "latlong-512x256");
      cJSON_AddNumberToObject(row, "threshold", thresholds[t]);
      cJSON_AddNumberToObject(row, "found", found);
      cJSON_AddNumberToObject(row, "trials", trials);
      cJSON_AddNumberToObject(row, "error_deg", found ? dir_err / found : -1);
      cJSON_AddNumberToObject(row, "energy_error", found ? energy_err / found : -1);
      cJSON_AddNumberToObject(row, "ms", ms);
      char text[200];
      snprintf(text, sizeof text, "%-15s threshold %2.0f x mean: %d/%d suns, direction error %.3f deg, energy error %.2f %%, %.3f ms",
               kind ? "probe 512x512" : "lat-long 512x256", thresholds[t], found, trials,
               found ? dir_err / found : -1, found ? 100 * energy_err / found : -1, ms);
      bench_row(&b, row, text);
      ar_light_extractor_destroy(j.x);
      ar_image_free(&img);
    }
  pipeline_rows(&b, pm);
  ar_probe_map_destroy(pm);
  return bench_end(&b);
}
