/* arlux sh and arlux lights: the spherical harmonics and the dominant lights of an environment
 * (a lat-long HDR map, or a fisheye probe's radiance image with its calibration). */
#include "cli.h"

#include "arcalib.h"
#include "arcapture.h"
#include "arlighting.h"

#include <cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const ar_command ar_cmd_sh = {
    "sh", "spherical-harmonic coefficients of an environment map or probe image",
    "usage: arlux sh [--order L] [--dering] [--lights [--threshold K] [--min-share S] [--ceiling Z]]\n"
    "                [--preview FILE.png] [--json] [--calib PROBE.yaml] ENV\n\n"
    "Projects the radiance of ENV onto real spherical harmonics (Ramamoorthi & Hanrahan's order and\n"
    "normalisation; coefficients of radiance, board frame). ENV is a lat-long .exr or .hdr map, or\n"
    "with --calib a fisheye probe's radiance image (.exr) and its camera file (probe frame = board\n"
    "frame). Non-finite and negative texels are skipped and counted.\n"
    "  --order L   0..8 (default 2)\n"
    "  --dering    apply the window that keeps irradiance non-negative\n"
    "  --lights    take the dominant lights out first (see 'arlux lights', whose --threshold,\n"
    "              --min-share and --ceiling apply)\n"
    "  --preview F a picture: the map (a probe image resampled to lat-long) with the lights circled,\n"
    "              and the SH's reconstruction beside it, one tonemap for both\n"
    "  --json      {\"order\", \"coefficients\": [[r, g, b], ...], \"coefficient_names\", \"skipped\",\n"
    "              \"lights\"}\n",
    cmd_sh};

const ar_command ar_cmd_lights = {
    "lights", "dominant lights of an environment map or probe image",
    "usage: arlux lights [--threshold K] [--min-share S] [--ceiling Z] [--preview FILE.png] [--json]\n"
    "                    [--calib PROBE.yaml] ENV\n\n"
    "Finds bright regions (luminance above K times the mean, connected on the sphere), and prints\n"
    "each light's direction, solid angle, power above its background, share of the irradiance at\n"
    "an upward normal, the two shadow intensities (physical share; the paper's 1 - normalised L00)\n"
    "and, with --ceiling, its position on the plane z = Z (metres above the probe).\n"
    "  --threshold K  a light is luminance above K x the map's mean (default 5, as render, replay and\n"
    "                 run take them: suns and bright patches of sky; 20: suns only)\n"
    "  --min-share S  lights with a smaller share stay in the SH (default 0.05)\n"
    "  --preview F    the map with the lights circled beside the order-2 SH of what is left\n",
    cmd_lights};

typedef struct env_input {
  ar_image radiance;
  ar_camera camera;
  ar_probe_map *probe;
} env_input;

static int load_env(const char *cmd, const char *path, const char *calib, int max_order, env_input *in) {
  memset(in, 0, sizeof *in);
  if (ar_hdr_image_read(path, &in->radiance)) return ar_cli_fail(cmd, "%s: cannot be read as an HDR image", path);
  int texels = ar_cli_check_texels(cmd, path, &in->radiance);
  if (texels >= 0) return texels;
  if (!calib) return -1;
  if (ar_calib_read(calib, &in->camera, NULL)) return ar_cli_fail(cmd, "%s: not a usable camera file", calib);
  if (in->camera.width != in->radiance.width || in->camera.height != in->radiance.height)
    return ar_cli_fail(cmd, "%s is %dx%d but %s describes %dx%d", path, in->radiance.width, in->radiance.height,
                       calib, in->camera.width, in->camera.height);
  ar_probe_map_desc d = {.camera = &in->camera, .max_order = max_order};
  if (ar_probe_map_create(&in->probe, &d)) return ar_cli_fail(cmd, "%s: the probe map cannot be built", calib);
  return -1;
}

static void free_env(env_input *in) {
  ar_image_free(&in->radiance);
  ar_probe_map_destroy(in->probe);
}

typedef struct sh_args {
  const char *env, *calib, *preview;
  int order;
  bool json, dering, lights;
  ar_light_options light_opt;
  bool ceiling;
} sh_args;

static int parse(const ar_command *cmd, int argc, char **argv, sh_args *a) {
  *a = (sh_args){.order = 2};
  for (int i = 1; i < argc; i++) {
    const char *s = argv[i];
    int c = ar_cli_common_flag(cmd, s);
    if (c > 0) return EXIT_OK;
    if (c == 0) continue;
    long v;
    bool value = i + 1 < argc;
    if (strcmp(s, "--json") == 0) a->json = true;
    else if (strcmp(s, "--dering") == 0) a->dering = true;
    else if (strcmp(s, "--lights") == 0) a->lights = true;
    else if (s[0] == '-' && !value) return ar_cli_usage_error(cmd->name, "option '%s' needs a value", s);
    else if (strcmp(s, "--order") == 0) {
      if (!ar_cli_parse_int(argv[++i], 0, AR_SH_MAX_ORDER, &v)) return ar_cli_usage_error(cmd->name, "--order '%s' is not in 0..8", argv[i]);
      a->order = (int)v;
    } else if (strcmp(s, "--calib") == 0) a->calib = argv[++i];
    else if (strcmp(s, "--preview") == 0) {
      a->preview = argv[++i];
      int rc = ar_preview_check_name(cmd->name, a->preview);
      if (rc >= 0) return rc;
    }
    else if (strcmp(s, "--threshold") == 0 || strcmp(s, "--min-share") == 0 || strcmp(s, "--ceiling") == 0) {
      char *end;
      double x = strtod(argv[++i], &end);
      if (*end || !isfinite(x) || x <= 0) return ar_cli_usage_error(cmd->name, "%s '%s' is not a positive number", s, argv[i]);
      if (s[2] == 't') a->light_opt.threshold = x;
      else if (s[2] == 'm') a->light_opt.min_share = x;
      else a->light_opt.scene = (ar_scene_model){.kind = AR_SCENE_CEILING, .ceiling_z = x}, a->ceiling = true;
    } else if (s[0] == '-') return ar_cli_usage_error(cmd->name, "unknown option '%s'", s);
    else if (a->env) return ar_cli_usage_error(cmd->name, "one environment at a time ('%s' is extra)", s);
    else a->env = s;
  }
  if (!a->env) return ar_cli_usage_error(cmd->name, "no environment file given");
  return -1;
}

/* --preview: the map (a probe's image resampled to 512 x 256 lat-long) beside the SH, lights circled. */
static int write_preview(const char *cmd, const sh_args *a, const env_input *in, const ar_sh *sh, const ar_light *lights,
                         int n) {
  ar_image map = {0}, picture = {0};
  static const double unseen[3] = {0, 0, 0};
  const ar_image *m = &in->radiance;
  int rc = AR_OK;
  if (in->probe) {
    ar_pose identity;
    ar_pose_identity(&identity);
    rc = ar_image_alloc(&map, AR_PIX_RGBF, 512, 256);
    if (!rc) rc = ar_probe_to_latlong(&in->camera, &identity, &in->radiance, unseen, &map);
    m = &map;
  }
  if (!rc) rc = ar_preview_environment(m, sh, lights, n, &picture);
  if (!rc) rc = ar_preview_write(a->preview, &picture);
  ar_image_free(&map);
  ar_image_free(&picture);
  return rc ? ar_cli_fail(cmd, "%s: the picture was not made (%s)", a->preview, ar_strerror(rc)) : -1;
}

/* A light placed on the ceiling further than 4 ceiling heights from above the probe is within 14
 * degrees of the horizon: the plane meets its ray far out, and one degree of error in its elevation
 * moves it by h / sin^2(elevation), over a metre for a 2.5 m ceiling. */
static bool placed_unreliably(const ar_light *l) {
  return l->placed && hypot(l->position[0], l->position[1]) > 4 * fabs(l->position[2]);
}

static cJSON *light_json(const ar_light *l) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddItemToObject(o, "direction", cJSON_CreateDoubleArray(l->dir, 3));
  cJSON_AddNumberToObject(o, "elevation_deg", asin(l->dir[2]) * 180 / M_PI);
  cJSON_AddNumberToObject(o, "azimuth_deg", atan2(l->dir[1], l->dir[0]) * 180 / M_PI);
  cJSON_AddNumberToObject(o, "solid_angle_sr", l->solid_angle);
  cJSON_AddItemToObject(o, "radiance", cJSON_CreateDoubleArray(l->radiance, 3));
  cJSON_AddItemToObject(o, "power", cJSON_CreateDoubleArray(l->power, 3));
  cJSON_AddNumberToObject(o, "share", l->share);
  cJSON_AddNumberToObject(o, "shadow_physical", l->shadow_physical);
  cJSON_AddNumberToObject(o, "shadow_paper", l->shadow_paper);
  if (l->placed) {
    cJSON_AddItemToObject(o, "position_m", cJSON_CreateDoubleArray(l->position, 3));
    cJSON_AddNumberToObject(o, "area_m2", l->area);
    cJSON_AddBoolToObject(o, "position_unreliable", placed_unreliably(l));
  }
  return o;
}

static void print_light(int i, const ar_light *l) {
  printf("light %d: elevation %.2f deg, azimuth %.2f deg, solid angle %.3g sr, power %.4g %.4g %.4g,\n"
         "         share %.3f, shadow physical %.3f, paper %.3f", i, asin(l->dir[2]) * 180 / M_PI,
         atan2(l->dir[1], l->dir[0]) * 180 / M_PI, l->solid_angle, l->power[0], l->power[1], l->power[2],
         l->share, l->shadow_physical, l->shadow_paper);
  if (l->placed) printf(", at (%.3f, %.3f, %.3f) m, %.3g m^2", l->position[0], l->position[1], l->position[2], l->area);
  printf("\n");
  if (placed_unreliably(l))
    printf("         warning: %.1f deg above the horizon, the ceiling meets its ray %.1f m away: the position is unreliable\n",
           asin(l->dir[2]) * 180 / M_PI, hypot(l->position[0], l->position[1]));
}

/* Lights out of the environment (into residual) when asked; returns their count or < 0. */
static int extract(const sh_args *a, const env_input *in, ar_light *lights, ar_image *residual) {
  ar_light_extractor *x;
  if (ar_light_extractor_create(&x, in->radiance.width, in->radiance.height)) return -1;
  ar_env_view view = {.radiance = &in->radiance, .probe = in->probe};
  int n = 0, rc = ar_lights_extract(x, &view, &a->light_opt, lights, &n, residual);
  ar_light_extractor_destroy(x);
  return rc ? -1 : n;
}

static const char *const coefficient_names[9] = {"L00", "L1m1", "L10", "L11", "L2m2", "L2m1", "L20", "L21", "L22"};

static void print_sh(const sh_args *a, const ar_sh *sh, long skipped, const ar_light *lights, int n) {
  if (a->json) {
    cJSON *root = cJSON_CreateObject();
    cJSON_AddStringToObject(root, "environment", a->env);
    cJSON_AddNumberToObject(root, "order", sh->order);
    cJSON *arr = cJSON_AddArrayToObject(root, "coefficients");
    cJSON *names = cJSON_AddArrayToObject(root, "coefficient_names"); /* L_lm at index l(l+1)+m, "m" for minus */
    for (int i = 0; i < ar_sh_count(sh->order); i++) {
      cJSON_AddItemToArray(arr, cJSON_CreateDoubleArray(sh->c[i], 3));
      int l = (int)floor(sqrt((double)i)), m = i - l * (l + 1);
      char name[16];
      snprintf(name, sizeof name, "L%d%s%d", l, m < 0 ? "m" : "", abs(m));
      cJSON_AddItemToArray(names, cJSON_CreateString(name));
    }
    cJSON_AddNumberToObject(root, "skipped", (double)skipped);
    cJSON *ls = cJSON_AddArrayToObject(root, "lights");
    for (int i = 0; i < n; i++) cJSON_AddItemToArray(ls, light_json(&lights[i]));
    ar_cli_print_json(root);
    return;
  }
  printf("%s: order %d%s%s, %ld texels skipped\n", a->env, sh->order, a->dering ? ", deringed" : "",
         a->lights ? ", lights taken out" : "", skipped);
  for (int l = 0; l <= sh->order; l++)
    for (int m = -l; m <= l; m++) {
      int i = l * (l + 1) + m;
      char name[32];
      if (i < 9) snprintf(name, sizeof name, "%s", coefficient_names[i]);
      else snprintf(name, sizeof name, "L%d,%d", l, m);
      printf("%-6s %12.6g %12.6g %12.6g\n", name, sh->c[i][0], sh->c[i][1], sh->c[i][2]);
    }
  for (int i = 0; i < n; i++) print_light(i, &lights[i]);
}

int cmd_sh(int argc, char **argv) {
  sh_args a;
  int status = parse(&ar_cmd_sh, argc, argv, &a);
  if (status >= 0) return status;
  env_input in;
  status = load_env("sh", a.env, a.calib, a.order, &in);
  if (status >= 0) {
    free_env(&in);
    return status;
  }
  ar_image residual = {0};
  ar_light lights[AR_MAX_LIGHTS];
  int n = 0;
  if (a.lights) {
    ar_image_alloc(&residual, AR_PIX_RGBF, in.radiance.width, in.radiance.height);
    n = extract(&a, &in, lights, &residual);
  }
  const ar_image *source = a.lights ? &residual : &in.radiance;
  ar_sh sh;
  long skipped = 0;
  int rc = in.probe ? ar_probe_project(in.probe, source, a.order, NULL, &sh, &skipped)
                    : ar_sh_project_latlong(source, a.order, &sh, &skipped);
  if (!rc && a.dering) {
    double w[AR_SH_MAX_ORDER + 1];
    ar_sh_dering_window(a.order, w);
    ar_sh_apply_window(&sh, w);
  }
  if (!rc && n >= 0) print_sh(&a, &sh, skipped, lights, n);
  int pictured = !rc && n >= 0 && a.preview ? write_preview("sh", &a, &in, &sh, lights, n) : -1;
  ar_image_free(&residual);
  free_env(&in);
  if (rc || n < 0) return ar_cli_fail("sh", "%s: projection failed", a.env);
  return pictured >= 0 ? pictured : EXIT_OK;
}

int cmd_lights(int argc, char **argv) {
  sh_args a;
  int status = parse(&ar_cmd_lights, argc, argv, &a);
  if (status >= 0) return status;
  env_input in;
  status = load_env("lights", a.env, a.calib, 2, &in);
  if (status >= 0) {
    free_env(&in);
    return status;
  }
  ar_light lights[AR_MAX_LIGHTS];
  ar_image residual = {0};
  if (a.preview && ar_image_alloc(&residual, AR_PIX_RGBF, in.radiance.width, in.radiance.height)) residual.data = NULL;
  int n = extract(&a, &in, lights, residual.data ? &residual : NULL);
  int pictured = -1;
  if (n >= 0 && a.preview) { /* the lights on the map, the SH of what is left beside it */
    ar_sh sh;
    if (!residual.data || (in.probe ? ar_probe_project(in.probe, &residual, 2, NULL, &sh, NULL)
                                    : ar_sh_project_latlong(&residual, 2, &sh, NULL)))
      pictured = ar_cli_fail("lights", "%s: the picture was not made", a.preview);
    else pictured = write_preview("lights", &a, &in, &sh, lights, n);
  }
  ar_image_free(&residual);
  free_env(&in);
  if (n < 0) return ar_cli_fail("lights", "%s: light extraction failed", a.env);
  if (pictured >= 0) return pictured;
  if (a.json) {
    cJSON *root = cJSON_CreateObject();
    cJSON_AddStringToObject(root, "environment", a.env);
    cJSON_AddStringToObject(root, "frame", "board: directions from the probe, z up, azimuth from +x toward +y; positions in m");
    cJSON *ls = cJSON_AddArrayToObject(root, "lights");
    for (int i = 0; i < n; i++) cJSON_AddItemToArray(ls, light_json(&lights[i]));
    ar_cli_print_json(root);
  } else {
    printf("%s: %d light%s (board frame: z up, azimuth from +x toward +y%s)\n", a.env, n, n == 1 ? "" : "s",
           a.ceiling ? "; positions in metres from the probe" : "");
    for (int i = 0; i < n; i++) print_light(i, &lights[i]);
  }
  return EXIT_OK;
}
