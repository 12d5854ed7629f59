/* arlux render: one still of a scene file's virtual objects on the table, lit by an HDR map, from a
 * camera at a pose; the linear passes as EXR and a picture to look at. */
#include "cli.h"

#include "arcalib.h"
#include "arcapture.h"
#include "arrender.h"
#include "artracking.h"

#include <cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const ar_command ar_cmd_render = {
    "render", "a still of the scene's virtual objects lit by an HDR map (GL, headless)",
    "usage: arlux render --scene SCENE.yaml --calib CAM.yaml --pose POSE --env ENV.exr|.hdr --out DIR\n"
    "                    [--background IMG] [--msaa N] [--ao-samples N] [--sh-order L] [--lights N]\n"
    "                    [--light-threshold K] [--env-format latlong|angular|mirror-ball] [--env-rotate DEG]\n"
    "                    [--env-scale K]\n"
    "                    [--shadows none|hard|pcf|pcss] [--pcf K] [--no-ao] [--diffuse transfer|ao]\n"
    "                    [--no-specular] [--no-glossy] [--json]\n\n"
    "Draws the scene file's virtual objects and the table (board frame, docs/scene-file.md) from the\n"
    "camera of CAM.yaml (OpenCV, ROS or Kalibr; drawn undistorted) at POSE, lit by the lat-long map\n"
    "ENV: its SH (ambient) and dominant lights (shadow casters), the table below the horizon. Writes\n"
    "into DIR the linear EXRs with.exr (table + objects), without.exr (table only) and mask.exr\n"
    "(r: the objects' coverage, g: the table's), and preview.png: with --background, the image with\n"
    "the objects merged by differential rendering (L_bg L_with / L_without on the table: the paper's\n"
    "L_bg + L_with - L_without with each pixel's own albedo; L_with on the objects; the background's\n"
    "sRGB taken as linear); else the objects over grey.\n"
    "  POSE         T_cam_board: a file or one argument of 16 (or 12) numbers, row-major; or\n"
    "               look-at:EX,EY,EZ:TX,TY,TZ (camera at E looking at T, board z up); or\n"
    "               board:BOARD.yaml (the board's pose tracked in the --background image)\n"
    "  --msaa N     samples (default 4; 1 none)\n"
    "  --ao-samples rays per vertex for the ambient occlusion (default 64)\n"
    "  --sh-order L SH order in shading, 1..8 (default 4, as replay and run)\n"
    "  --lights N   dominant lights taken out of the map as shadow casters, 0..4 (default 4)\n"
    "  --light-threshold K  a light is luminance above K x the map's mean (default 5: suns and bright\n"
    "               patches of sky; 20: suns only)\n"
    "  --shadows    filter (default pcss); --pcf K: its kernel, odd (default 5)\n"
    "  --diffuse    the ambient on diffuse surfaces: transfer (default: the sky each point sees and one\n"
    "               bounce off what hides the rest) or ao (the paper's SH irradiance x AO)\n"
    "  --no-glossy  the ambient specular from the SH alone (default: from glossy maps of the ambient\n"
    "               where the SH order cannot resolve a material's Phong lobe)\n"
    "  --json       {\"ms_draw\", \"ms_ao\", \"lights\", \"gl\", \"files\"}\n",
    cmd_render};

typedef struct render_args {
  const char *scene, *calib, *pose, *env, *out, *background;
  int msaa, ao_samples, sh_order, lights, pcf;
  double light_threshold;
  ar_shadow_filter shadows;
  bool shadows_set, no_ao, no_specular, no_glossy, json, diffuse_ao;
  ar_cli_env env_opt;
} render_args;

static int parse_shadows(const char *s, ar_shadow_filter *f) {
  static const char *names[] = {"none", "hard", "pcf", "pcss"};
  for (int i = 0; i < 4; i++)
    if (strcmp(s, names[i]) == 0) return *f = (ar_shadow_filter)i, 0;
  return -1;
}

static int parse(const ar_command *cmd, int argc, char **argv, render_args *a) {
  *a = (render_args){.msaa = 4, .ao_samples = 64, .sh_order = 0, .lights = 4, .shadows = AR_SHADOW_PCSS,
                     .light_threshold = AR_LIGHT_THRESHOLD_DEFAULT};
  const char **strings[] = {&a->scene, &a->calib, &a->pose, &a->env, &a->out, &a->background};
  static const char *string_flags[] = {"--scene", "--calib", "--pose", "--env", "--out", "--background"};
  struct { const char *flag; int *value; long min, max; } ints[] = {
      {"--msaa", &a->msaa, 1, 16}, {"--ao-samples", &a->ao_samples, 1, 65536}, {"--sh-order", &a->sh_order, 1, 8},
      {"--lights", &a->lights, 0, AR_RENDER_MAX_LIGHTS}, {"--pcf", &a->pcf, 1, 15}};
  for (int i = 1; i < argc; i++) {
    const char *s = argv[i];
    int c = ar_cli_common_flag(cmd, s);
    if (c > 0) return EXIT_OK;
    if (c == 0) continue;
    bool value = i + 1 < argc, done = false;
    for (size_t k = 0; k < 6 && !done; k++)
      if (strcmp(s, string_flags[k]) == 0) {
        if (!value) return ar_cli_usage_error(cmd->name, "%s needs a value", s);
        *strings[k] = argv[++i], done = true;
      }
    for (size_t k = 0; k < sizeof ints / sizeof ints[0] && !done; k++)
      if (strcmp(s, ints[k].flag) == 0) {
        long v;
        if (!value || !ar_cli_parse_int(argv[i + 1], ints[k].min, ints[k].max, &v))
          return ar_cli_usage_error(cmd->name, "%s takes a whole number in %ld..%ld", s, ints[k].min, ints[k].max);
        *ints[k].value = (int)v, i++, done = true;
      }
    if (done) continue;
    if ((c = ar_cli_env_option(cmd->name, argc, argv, &i, &a->env_opt)) != 0) {
      if (c > 1) return c;
    } else if (strcmp(s, "--shadows") == 0) {
      if (!value || parse_shadows(argv[++i], &a->shadows)) return ar_cli_usage_error(cmd->name, "--shadows is none, hard, pcf or pcss");
      a->shadows_set = true;
    } else if (strcmp(s, "--light-threshold") == 0) {
      char *end;
      a->light_threshold = value ? strtod(argv[++i], &end) : 0;
      if (!value || *end || !(a->light_threshold >= 1 && a->light_threshold <= 1000))
        return ar_cli_usage_error(cmd->name, "--light-threshold takes a number in 1..1000");
    } else if (strcmp(s, "--diffuse") == 0) {
      const char *m = value ? argv[++i] : "";
      if (strcmp(m, "transfer") && strcmp(m, "ao")) return ar_cli_usage_error(cmd->name, "--diffuse is transfer or ao");
      a->diffuse_ao = strcmp(m, "ao") == 0;
    } else if (strcmp(s, "--no-ao") == 0) a->no_ao = true;
    else if (strcmp(s, "--no-specular") == 0) a->no_specular = true;
    else if (strcmp(s, "--no-glossy") == 0) a->no_glossy = true;
    else if (strcmp(s, "--json") == 0) a->json = true;
    else return ar_cli_usage_error(cmd->name, "unknown option '%s'", s);
  }
  if (a->pcf && a->pcf % 2 == 0) return ar_cli_usage_error(cmd->name, "--pcf takes an odd kernel (1, 3, 5, ...)");
  if (!a->scene || !a->calib || !a->pose || !a->env || !a->out)
    return ar_cli_usage_error(cmd->name, "--scene, --calib, --pose, --env and --out are needed");
  return -1;
}

/* Up to 16 numbers from text (separated by spaces, commas, newlines, brackets). */
static int read_numbers(const char *text, double *v, int max) {
  int n = 0;
  const char *p = text;
  while (*p && n <= max) {
    while (*p && strchr(" \t\r\n,[];", *p)) p++;
    if (!*p) break;
    char *end;
    double x = strtod(p, &end);
    if (end == p || !isfinite(x)) return -1;
    if (n < max) v[n] = x;
    n++, p = end;
  }
  return n;
}

static int look_at(const char *spec, ar_pose *T) {
  double eye[3], target[3], up[3] = {0, 0, 1};
  if (sscanf(spec, "look-at:%lf,%lf,%lf:%lf,%lf,%lf", &eye[0], &eye[1], &eye[2], &target[0], &target[1], &target[2]) != 6)
    return AR_EFORMAT;
  return ar_pose_look_at(T, eye, target, up);
}

/* The board's pose in the background image: its tags at full resolution, one PnP over their corners. */
static int track_pose(const char *board_file, const char *image, const ar_camera *cam, ar_pose *T) {
  ar_board *board = calloc(1, sizeof *board);
  ar_detection *det = calloc(AR_BOARD_MAX_TAGS, sizeof *det);
  ar_detector *d = NULL;
  ar_image gray = {0};
  uint8_t *bytes = NULL;
  size_t size;
  int n = 0, rc = !board || !det ? AR_ENOMEM : ar_board_load(board_file, board);
  if (!rc && !image) {
    ar_log(AR_LOG_ERROR, "--pose board:FILE needs --background IMAGE to track the board in");
    rc = AR_EINVAL;
  }
  if (!rc) rc = ar_input_read(image, 0, &bytes, &size);
  if (!rc) rc = ar_cli_decode_image(bytes, size, AR_PIX_GRAY8, &gray);
  if (!rc) rc = ar_detector_create(&d, &(ar_detector_desc){.family = board->family, .border_bits = board->border_bits, .decimate = 1});
  if (!rc) rc = ar_detect(d, &gray, det, AR_BOARD_MAX_TAGS, &n);
  ar_board_pose bp = {0};
  if (!rc) rc = ar_board_estimate_pose(board, cam, det, n, 2.0, &bp);
  if (!rc && !bp.valid) rc = AR_ENOTFOUND;
  if (!rc) {
    *T = bp.T_cam_board;
    if (!ar_cli_quiet) fprintf(stderr, "render: the board in %s: %d tag%s, RMS %.2f px\n", image, bp.tags, bp.tags == 1 ? "" : "s", bp.rms_px);
  } else if (image) {
    ar_log(AR_LOG_ERROR, "%s: no pose of the board %s (%d tags found)", image, board_file, n);
  }
  ar_detector_destroy(d);
  ar_image_free(&gray);
  free(bytes), free(board), free(det);
  return rc;
}

/* POSE: look-at:..., a file, or the numbers themselves; T_cam_board, a rigid transform. */
static int read_pose(const char *spec, ar_pose *T) {
  if (strncmp(spec, "look-at:", 8) == 0) return look_at(spec, T);
  double v[16];
  uint8_t *text = NULL;
  size_t size;
  int read = ar_input_read(spec, 4096, &text, &size);
  int n = read == AR_OK ? read_numbers((const char *)text, v, 16) : read_numbers(spec, v, 16);
  free(text);
  bool numbers_given = strchr(spec, ' ') || strchr(spec, ','); /* no file: then it had to be the numbers */
  if (read != AR_OK && n != 16 && n != 12 && !numbers_given) return AR_ENOENT;
  if (n != 16 && n != 12) return AR_EFORMAT;
  for (int i = 0; i < 3; i++) {
    for (int j = 0; j < 3; j++) T->R[3 * i + j] = v[4 * i + j];
    T->t[i] = v[4 * i + 3];
  }
  if (n == 16 && (v[12] != 0 || v[13] != 0 || v[14] != 0 || v[15] != 1)) return AR_EFORMAT;
  return ar_pose_is_valid(T, 1e-6) ? AR_OK : AR_EDOMAIN;
}

/* An sRGB byte of a linear value in 0..1. */
static uint8_t srgb(double x) {
  x = fmin(fmax(x, 0), 1);
  double s = x <= 0.0031308 ? 12.92 * x : 1.055 * pow(x, 1 / 2.4) - 0.055;
  return (uint8_t)lrint(s * 255);
}

static double srgb_to_linear(uint8_t b) {
  double s = b / 255.0;
  return s <= 0.04045 ? s / 12.92 : pow((s + 0.055) / 1.055, 2.4);
}

/* The preview: the differential merge into the background (or grey) at an exposure that puts the
 * mean of the table's "without" radiance at the background's mean (or at 0.18). */
static int write_preview(const render_args *a, const ar_render_output *o, const char *path) {
  int w = o->with.width, h = o->with.height;
  ar_image bg = {0}, png;
  if (a->background) {
    uint8_t *bytes;
    size_t size;
    if (ar_input_read(a->background, 0, &bytes, &size)) return ar_cli_fail("render", "%s: cannot be read", a->background);
    int rc = ar_cli_decode_image(bytes, size, AR_PIX_RGB8, &bg);
    free(bytes);
    if (rc) return ar_cli_fail("render", "%s: %s", a->background, ar_cli_decode_reason);
    if (bg.width != w || bg.height != h) {
      ar_image_free(&bg);
      return ar_cli_fail("render", "%s is %dx%d, the camera %dx%d", a->background, bg.width, bg.height, w, h);
    }
  }
  double sum = 0, sum_bg = 0;
  long n = 0;
  for (int y = 0; y < h; y++)
    for (int x = 0; x < w; x++) {
      const float *wo = ar_image_at(&o->without, x, y), *m = ar_image_at(&o->mask, x, y);
      if (m[1] < 0.99f) continue;
      sum += (wo[0] + wo[1] + wo[2]) / 3;
      if (bg.data) {
        const uint8_t *b = ar_image_at(&bg, x, y);
        sum_bg += (srgb_to_linear(b[0]) + srgb_to_linear(b[1]) + srgb_to_linear(b[2])) / 3;
      }
      n++;
    }
  double scale = n && sum > 0 ? (bg.data ? sum_bg : 0.18 * n) / sum : 1;
  if (ar_image_alloc(&png, AR_PIX_RGB8, w, h)) return ar_cli_fail("render", "out of memory");
  for (int y = 0; y < h; y++)
    for (int x = 0; x < w; x++) {
      const float *wi = ar_image_at(&o->with, x, y), *wo = ar_image_at(&o->without, x, y), *m = ar_image_at(&o->mask, x, y);
      uint8_t *p = ar_image_at(&png, x, y);
      for (int c = 0; c < 3; c++) {
        double back = bg.data ? srgb_to_linear(((uint8_t *)ar_image_at(&bg, x, y))[c]) : 0.5 * 0.18 * (1 - m[0] - m[1]) + 0.18 * m[1];
        /* as the compositor: the table's change as a ratio (each pixel keeps its own albedo), the
         * paper's difference where the table is not drawn */
        double real = wo[c] > 0 ? back * wi[c] / wo[c] : back + scale * (wi[c] - wo[c]);
        double obj = scale * wi[c];
        p[c] = srgb(m[0] * obj + (1 - m[0]) * real);
      }
    }
  uint8_t *bytes;
  size_t size;
  int rc = ar_png_encode(&png, &bytes, &size);
  if (!rc) rc = ar_file_write_atomic(path, bytes, size), free(bytes);
  ar_image_free(&png);
  ar_image_free(&bg);
  return rc ? ar_cli_fail("render", "%s: cannot be written", path) : -1;
}

static int write_outputs(const render_args *a, const ar_render_output *o, char files[4][1200]) {
  const ar_image *imgs[3] = {&o->with, &o->without, &o->mask};
  static const char *names[4] = {"with.exr", "without.exr", "mask.exr", "preview.png"};
  if (ar_mkdirs(a->out)) return ar_cli_fail("render", "%s: the folder cannot be made", a->out);
  for (int i = 0; i < 4; i++) snprintf(files[i], 1200, "%s/%s", a->out, names[i]);
  for (int i = 0; i < 3; i++)
    if (ar_exr_write(files[i], imgs[i], false)) return ar_cli_fail("render", "%s: cannot be written", files[i]);
  return write_preview(a, o, files[3]);
}

typedef struct render_job {
  ar_scene_desc desc;
  ar_scene scene;
  ar_camera cam;
  ar_pose pose;
  ar_image env;
  ar_glossy *glossy;         /* the ambient prefiltered for Phong lobes (NULL: --no-glossy) */
  ar_render_lighting lighting;
  ar_render_options opt;
} render_job;

static int prepare(const render_args *a, render_job *j) {
  if (ar_scene_load(a->scene, &j->desc)) return ar_cli_fail("render", "%s: not a usable scene file", a->scene);
  if (ar_calib_read(a->calib, &j->cam, NULL)) return ar_cli_fail("render", "%s: not a usable camera file", a->calib);
  int rc = strncmp(a->pose, "board:", 6) == 0 ? track_pose(a->pose + 6, a->background, &j->cam, &j->pose) : read_pose(a->pose, &j->pose);
  if (rc && strncmp(a->pose, "board:", 6) == 0) return ar_cli_fail("render", "--pose %s: the board's pose cannot be found", a->pose);
  if (rc && rc == AR_ENOENT) return ar_cli_fail("render", "--pose '%s': no such file (a pose is a file, 16 numbers or look-at:E:T)", a->pose);
  if (rc) return ar_cli_fail("render", "--pose '%s': not a rigid T_cam_board (a file or 16 numbers, row-major; or look-at:E:T)%s",
                             a->pose, rc == AR_EDOMAIN ? ": its rotation is not orthonormal with det +1" : "");
  int env_status = ar_cli_read_env("render", a->env, &a->env_opt, &j->env);
  if (env_status >= 0) return env_status;
  j->opt = ar_scene_options(&j->desc, ar_render_options_default());
  if (a->sh_order) j->opt.sh_order = a->sh_order;
  if (a->shadows_set) j->opt.shadows = a->shadows;
  if (a->pcf) j->opt.pcf_kernel = a->pcf;
  if (a->no_ao) j->opt.ambient_occlusion = false;
  if (a->diffuse_ao) j->opt.diffuse = AR_DIFFUSE_AO;
  if (a->no_specular) j->opt.specular = false;
  int order = j->opt.sh_order > 2 ? j->opt.sh_order : 2;
  if (!a->no_glossy && j->opt.specular && j->env.width != 2 * j->env.height)
    ar_log(AR_LOG_WARN, "%s: %dx%d is not a 2:1 lat-long map: no glossy maps, the specular from the SH alone", a->env,
           j->env.width, j->env.height);
  else if (!a->no_glossy && j->opt.specular && ar_glossy_create(&j->glossy, &(ar_glossy_desc){.source_width = j->env.width}))
    return ar_cli_fail("render", "%s: no glossy maps can be made for a %dx%d map", a->env, j->env.width, j->env.height);
  if (ar_render_lighting_from_latlong(&j->env, order, a->lights, a->light_threshold, j->desc.table_material.diffuse,
                                      j->glossy, &j->lighting))
    return ar_cli_fail("render", "%s: no usable lighting from this map", a->env);
  ar_ao_options ao = {.samples = j->desc.ao_samples ? j->desc.ao_samples : a->ao_samples, .seed = 1};
  if (ar_scene_build(&j->desc, &ao, 0, &j->scene)) return ar_cli_fail("render", "%s: its meshes cannot be prepared", a->scene);
  return -1;
}

static void print_json(const render_job *j, double ms_draw, char files[4][1200]) {
  cJSON *root = cJSON_CreateObject();
  cJSON_AddNumberToObject(root, "ms_draw", ms_draw);
  cJSON_AddNumberToObject(root, "ms_ao", j->scene.ao_ms);
  cJSON_AddNumberToObject(root, "ao_cache_hits", j->scene.ao_cache_hits);
  cJSON_AddStringToObject(root, "gl", ar_gl_describe());
  cJSON *lights = cJSON_AddArrayToObject(root, "lights");
  for (int i = 0; i < j->lighting.n_lights; i++) {
    cJSON *l = cJSON_CreateObject();
    cJSON_AddItemToObject(l, "direction", cJSON_CreateDoubleArray(j->lighting.lights[i].dir, 3));
    cJSON_AddItemToObject(l, "irradiance", cJSON_CreateDoubleArray(j->lighting.lights[i].irradiance, 3));
    cJSON_AddNumberToObject(l, "solid_angle_sr", j->lighting.lights[i].solid_angle);
    cJSON_AddItemToArray(lights, l);
  }
  cJSON *f = cJSON_AddArrayToObject(root, "files");
  for (int i = 0; i < 4; i++) cJSON_AddItemToArray(f, cJSON_CreateString(files[i]));
  ar_cli_print_json(root);
}

int cmd_render(int argc, char **argv) {
  render_args a;
  int rc = parse(&ar_cmd_render, argc, argv, &a);
  if (rc >= 0) return rc;
  render_job *j = calloc(1, sizeof *j);
  if (!j) return ar_cli_fail("render", "out of memory");
  ar_gl_headless *gl = NULL;
  ar_renderer *r = NULL;
  ar_render_output out = {0};
  double ms = 0;
  char files[4][1200];
  rc = prepare(&a, j);
  if (rc < 0 && ar_gl_headless_create(&gl)) rc = ar_cli_fail("render", "no headless OpenGL 4.3 context");
  if (rc < 0 && ar_renderer_create(&r, &(ar_renderer_desc){.width = j->cam.width, .height = j->cam.height, .msaa = a.msaa}))
    rc = ar_cli_fail("render", "the renderer cannot be made on %s", ar_gl_describe());
  if (rc < 0 && ar_renderer_draw(r, &j->scene.view, &j->lighting, &j->cam, &j->pose, &j->opt, &out, &ms))
    rc = ar_cli_fail("render", "the draw failed");
  if (rc < 0) rc = write_outputs(&a, &out, files);
  if (rc < 0) {
    if (a.json) print_json(j, ms, files);
    else if (!ar_cli_quiet)
      fprintf(stderr, "render: %s, %s, %s, %s (draw %.1f ms, AO %.0f ms)\n", files[0], files[1], files[2], files[3], ms,
              j->scene.ao_ms);
    rc = EXIT_OK;
  }
  ar_render_output_free(&out);
  ar_renderer_destroy(r);
  ar_gl_headless_destroy(gl);
  ar_scene_free(&j->scene);
  ar_image_free(&j->env);
  ar_glossy_destroy(j->glossy);
  free(j);
  return rc;
}
