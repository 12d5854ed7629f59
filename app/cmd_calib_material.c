/* arlux calib material: the real table's Phong material from a session. The replay's pipeline decodes,
 * poses and lights every scene frame (nothing is drawn); the table's pixels become observations
 * (calib's ar_table_observe), which the GA fits (ar_material_fit); the estimate is written as YAML. */
#include "cli.h"

#include "arcalib.h"
#include "arpipeline.h"

#include <cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define MAX_EXCLUDED (1 + AR_SCENE_MAX_OBJECTS)
/* A frame whose table is on the whole this much brighter or darker than its lighting predicts is
 * lit by a bracket that no longer holds (a lamp switched since) */
#define MATERIAL_FRAME_TOLERANCE 0.15

typedef struct material_args {
  const char *session, *scene_file, *out, *preview, *env;
  ar_cli_env env_opt;
  double paper_albedo;
  int first, last, stride, max_samples;
  ar_material_fit_options fit;
  bool json;
} material_args;

/* What the frames give while the replay runs. */
typedef struct gathering {
  const ar_scene_desc *scene;
  const ar_pipeline_desc *desc;
  double excluded[MAX_EXCLUDED][4];
  int n_excluded, stride;
  ar_material_sample *samples;
  int n, cap;
  ar_render_lighting *lightings;
  int n_lightings, cap_lightings;
  int frames_used, frames_skipped, frames_unlit, frames_inconsistent;
  ar_table_counts counts;
  int rc;
} gathering;

static int parse(int argc, char **argv, material_args *a) {
  *a = (material_args){.last = -1, .stride = 8, .max_samples = 4000};
  for (int i = 2; i < argc; i++) {
    int c = ar_cli_common_flag(&ar_cmd_calib, argv[i]);
    if (c > 0) return EXIT_OK;
    if (c == 0) continue;
    long v;
    const char *o = argv[i];
    bool has = i + 1 < argc;
    int env_option = ar_cli_env_option("calib", argc, argv, &i, &a->env_opt);
    if (env_option > 1) return env_option;
    if (env_option == 1) continue;
    if (strcmp(o, "--json") == 0) a->json = true;
    else if (strcmp(o, "--scene") == 0 && has) a->scene_file = argv[++i];
    else if (strcmp(o, "--env") == 0 && has) a->env = argv[++i];
    else if (strcmp(o, "--paper-albedo") == 0 && has) {
      int rc = ar_cli_paper_albedo("calib", argv[++i], &a->paper_albedo);
      if (rc >= 0) return rc;
    }
    else if (strcmp(o, "--out") == 0 && has) a->out = argv[++i];
    else if (strcmp(o, "--preview") == 0 && has) {
      a->preview = argv[++i];
      int rc = ar_preview_check_name("calib", a->preview);
      if (rc >= 0) return rc;
    }
    else if (strcmp(o, "--frames") == 0 && has) {
      if (ar_cli_parse_frames(argv[++i], &a->first, &a->last)) return ar_cli_usage_error("calib", "--frames takes A:B with 0 <= A <= B");
    } else if (strcmp(o, "--stride") == 0 && has) {
      if (!ar_cli_parse_int(argv[++i], 1, 256, &v)) return ar_cli_usage_error("calib", "--stride must be 1..256 pixels");
      a->stride = (int)v;
    } else if (strcmp(o, "--max-samples") == 0 && has) {
      if (!ar_cli_parse_int(argv[++i], 10, 1000000, &v)) return ar_cli_usage_error("calib", "--max-samples must be 10..1000000");
      a->max_samples = (int)v;
    } else if (strcmp(o, "--seed") == 0 && has) {
      if (!ar_cli_parse_int(argv[++i], 0, 1L << 40, &v)) return ar_cli_usage_error("calib", "--seed must be 0..2^40");
      a->fit.seed = (uint64_t)v;
    } else if (strcmp(o, "--population") == 0 && has) {
      if (!ar_cli_parse_int(argv[++i], 4, 100000, &v)) return ar_cli_usage_error("calib", "--population must be 4..100000");
      a->fit.population = (int)v;
    } else if (strcmp(o, "--evaluations") == 0 && has) {
      if (!ar_cli_parse_int(argv[++i], 100, 100000000, &v)) return ar_cli_usage_error("calib", "--evaluations must be 100..1e8");
      a->fit.max_evaluations = (int)v;
    } else if (o[0] == '-') return ar_cli_usage_error("calib", "unknown option '%s'", o);
    else if (a->session) return ar_cli_usage_error("calib", "one session at a time ('%s' is extra)", o);
    else a->session = o;
  }
  if (!a->session) return ar_cli_usage_error("calib", "material needs a SESSION");
  if (!a->out) return ar_cli_usage_error("calib", "material needs --out FILE.yaml");
  return -1;
}

/* The scene file (the given one, or SESSION/scene.yaml when there is one); else the bare table of the
 * scene file's defaults. */
static int load_scene(const material_args *a, ar_scene_desc *d) {
  char path[1200];
  const char *file = a->scene_file;
  if (!file) {
    snprintf(path, sizeof path, "%s/scene.yaml", a->session);
    if (access(path, F_OK) == 0) file = path;
  }
  if (file) return ar_scene_load(file, d) ? ar_cli_fail("calib", "%s: not a usable scene file", file) : -1;
  memset(d, 0, sizeof *d);
  d->has_table = true;
  d->table_extent[0] = -0.25, d->table_extent[1] = -0.25, d->table_extent[2] = 0.5, d->table_extent[3] = 0.5;
  return -1;
}

/* The printed board with a 2 cm margin and the virtual objects' footprints with 1 cm: not the table. */
static int exclusions(gathering *g, const ar_board *board) {
  double b[4];
  ar_board_bounds(board, b);
  double *e = g->excluded[g->n_excluded++];
  e[0] = b[0] - 0.02, e[1] = b[1] - 0.02, e[2] = b[2] + 0.02, e[3] = b[3] + 0.02;
  for (int i = 0; i < g->scene->n_objects; i++) {
    ar_mesh mesh;
    if (ar_mesh_load(g->scene->objects[i].mesh_path, &mesh)) return AR_EINVAL;
    double m[6], lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
    ar_mesh_bounds(&mesh, m);
    ar_mesh_free(&mesh);
    const double *T = g->scene->objects[i].mesh_to_board;
    for (int k = 0; k < 8; k++) {
      double p[3] = {m[k & 1 ? 3 : 0], m[k & 2 ? 4 : 1], m[k & 4 ? 5 : 2]};
      for (int r = 0; r < 2; r++) {
        double q = T[4 * r] * p[0] + T[4 * r + 1] * p[1] + T[4 * r + 2] * p[2] + T[4 * r + 3];
        lo[r] = fmin(lo[r], q), hi[r] = fmax(hi[r], q);
      }
    }
    e = g->excluded[g->n_excluded++];
    e[0] = lo[0] - 0.01, e[1] = lo[1] - 0.01, e[2] = hi[0] + 0.01, e[3] = hi[1] + 0.01;
  }
  return AR_OK;
}

static void on_frame(const ar_pipeline_frame *f, void *user) {
  gathering *g = user;
  if (g->rc) return;
  if (!f->pose_valid || f->pose_reused || !f->has_lighting || f->lighting_reused || f->degraded) {
    g->frames_skipped++;
    g->frames_unlit += !f->has_lighting;
    return;
  }
  if (g->n_lightings == g->cap_lightings) {
    int cap = g->cap_lightings ? 2 * g->cap_lightings : 64;
    ar_render_lighting *l = realloc(g->lightings, sizeof *l * (size_t)cap);
    if (!l) {
      g->rc = AR_ENOMEM;
      return;
    }
    g->lightings = l, g->cap_lightings = cap;
  }
  g->lightings[g->n_lightings] = f->lighting;
  ar_table_view v = {.camera = &g->desc->scene_camera, .T_cam_board = &f->T_cam_board, .frame = f->original,
                     .response = &g->desc->scene_response, .seconds = {f->exposure_rgb_s[0], f->exposure_rgb_s[1], f->exposure_rgb_s[2]}, .lighting = &f->lighting,
                     .scene = g->scene, .excluded = (const double(*)[4])g->excluded, .n_excluded = g->n_excluded,
                     .stride = g->stride};
  g->rc = ar_table_observe(&v, g->n_lightings++, &g->samples, &g->n, &g->cap, &g->counts);
  g->frames_used++;
}

/* --preview: each sample's fitted luminance against its measured one (the diagonal: a perfect fit). */
static int draw_fit(const char *path, const ar_material_problem *p, const ar_material_estimate *e) {
  int n = ar_material_problem_samples(p);
  double *observed = malloc(sizeof(double) * (size_t)n), *fitted = malloc(sizeof(double) * (size_t)n);
  ar_image picture = {0};
  int rc = observed && fitted ? AR_OK : AR_ENOMEM;
  for (int i = 0; !rc && i < n; i++) {
    const ar_material_sample *s = ar_material_problem_sample(p, i);
    double v[3];
    ar_material_predict(p, i, &e->fit, v);
    observed[i] = 0.2126 * s->radiance[0] + 0.7152 * s->radiance[1] + 0.0722 * s->radiance[2];
    fitted[i] = 0.2126 * v[0] + 0.7152 * v[1] + 0.0722 * v[2];
  }
  char title[160];
  snprintf(title, sizeof title, "rho_d %.3f %.3f %.3f, rho_s %.3f, n %.3g", e->fit.diffuse[0],
           e->fit.diffuse[1], e->fit.diffuse[2], e->fit.specular, e->fit.exponent);
  if (!rc) rc = ar_preview_scatter(observed, fitted, n, title, &picture);
  if (!rc) rc = ar_preview_write(path, &picture);
  ar_image_free(&picture);
  free(observed), free(fitted);
  return rc;
}

/* At most max samples, spread evenly over the order they were seen in (frames, then rows). */
static int thin_out(ar_material_sample *s, int n, int max) {
  if (n <= max) return n;
  for (int i = 0; i < max; i++) s[i] = s[(int)((double)i * n / max)];
  return max;
}

static void report(const material_args *a, const gathering *g, const ar_material_estimate *e, int used) {
  const ar_material *m = &e->material;
  if (a->json) {
    cJSON *o = cJSON_CreateObject();
    cJSON *mat = cJSON_AddObjectToObject(o, "material");
    cJSON_AddItemToObject(mat, "diffuse", cJSON_CreateDoubleArray(m->diffuse, 3));
    cJSON_AddNumberToObject(mat, "specular", m->specular);
    cJSON_AddNumberToObject(mat, "exponent", m->exponent);
    cJSON *fit = cJSON_AddObjectToObject(o, "full_fit");
    cJSON_AddItemToObject(fit, "diffuse", cJSON_CreateDoubleArray(e->fit.diffuse, 3));
    cJSON_AddNumberToObject(fit, "specular", e->fit.specular);
    cJSON_AddNumberToObject(fit, "exponent", e->fit.exponent);
    cJSON_AddBoolToObject(o, "specular_identifiable", e->specular_identifiable);
    cJSON_AddStringToObject(o, "reason", e->reason);
    cJSON_AddItemToObject(o, "ci_specular", cJSON_CreateDoubleArray(e->ci_specular, 2));
    cJSON_AddItemToObject(o, "ci_exponent", cJSON_CreateDoubleArray(e->ci_exponent, 2));
    cJSON_AddNumberToObject(o, "rms_relative", e->rms_relative);
    cJSON_AddNumberToObject(o, "frames", g->frames_used);
    cJSON_AddNumberToObject(o, "frames_skipped", g->frames_skipped);
    cJSON_AddNumberToObject(o, "frames_inconsistent", g->frames_inconsistent);
    cJSON_AddNumberToObject(o, "samples", used);
    cJSON_AddNumberToObject(o, "seen", (double)g->counts.seen);
    cJSON_AddNumberToObject(o, "excluded", (double)g->counts.excluded);
    cJSON_AddNumberToObject(o, "shadowed", (double)g->counts.shadowed);
    cJSON_AddNumberToObject(o, "clipped", (double)g->counts.clipped);
    cJSON_AddNumberToObject(o, "evaluations", (double)e->evaluations);
    cJSON_AddNumberToObject(o, "fit_ms", e->ms);
    ar_cli_print_json(o); /* and frees it */
  }
  if (ar_cli_quiet) return;
  if (g->frames_inconsistent)
    fprintf(stderr, "calib: %s: %d frames left out: their table is more than %.0f %% off what their lighting predicts "
            "(a light switched after the probe's bracket)\n", a->session, g->frames_inconsistent, 100 * MATERIAL_FRAME_TOLERANCE);
  fprintf(stderr, "calib: %s: %d frames (%d skipped: no pose, no lighting or damaged); table pixels: %ld seen, %ld kept, "
          "%ld on the board or by an object or box, %ld in a box's shadow, %ld clipped; %d fitted\n",
          a->session, g->frames_used, g->frames_skipped, g->counts.seen, g->counts.kept, g->counts.excluded,
          g->counts.shadowed, g->counts.clipped, used);
  fprintf(stderr, "calib: rho_d %.4f %.4f %.4f, rho_s %.4f, n %.4g (RMS residual %.2f %% of the radiance; %ld evaluations, %.0f ms)\n",
          m->diffuse[0], m->diffuse[1], m->diffuse[2], m->specular, m->exponent, 100 * e->rms_relative, e->evaluations, e->ms);
  fprintf(stderr, "calib: %s%s\n", e->reason, e->specular_identifiable ? "" : "; the file holds the diffuse-only fit");
  fprintf(stderr, "calib: -> %s\n", a->out);
}

static int fit_and_write(const material_args *a, gathering *g) {
  if (g->rc) return ar_cli_fail("calib", "%s: reading the frames failed (%s)", a->session, ar_strerror(g->rc));
  int used = thin_out(g->samples, g->n, a->max_samples);
  ar_material_problem *p = NULL;
  if (g->frames_used == 0 && g->frames_unlit > 0 && g->frames_unlit == g->frames_skipped)
    return ar_cli_fail("calib", "%s: no frame was lit (the session has no probe bracket): give --env MAP, an HDR map of the "
                       "room taken where the table stands", a->session);
  if (used == 0)
    return ar_cli_fail("calib", "%s: no usable table pixel in %d frames (%ld seen: %ld excluded, %ld shadowed, %ld clipped)",
                       a->session, g->frames_used, g->counts.seen, g->counts.excluded, g->counts.shadowed, g->counts.clipped);
  if (ar_material_problem_create(&p, g->samples, used, g->lightings, g->n_lightings))
    return ar_cli_fail("calib", "%s: the observations are not usable (see above)", a->session);
  ar_material_estimate e;
  int rc = ar_material_fit(p, &a->fit, &e);
  /* frames whose lighting does not describe them (the light switched after the probe's bracket):
   * out, and the fit made again without them */
  bool *keep = rc ? NULL : malloc(sizeof(bool) * (size_t)(g->n_lightings + 1));
  int dropped = keep ? ar_material_check_lightings(p, &e.fit, g->n_lightings, MATERIAL_FRAME_TOLERANCE, keep) : 0;
  if (dropped > 0) {
    int kept = 0;
    for (int i = 0; i < used; i++)
      if (keep[g->samples[i].lighting]) g->samples[kept++] = g->samples[i];
    ar_material_problem_destroy(p);
    p = NULL;
    g->frames_inconsistent = dropped;
    if (kept == 0 || ar_material_problem_create(&p, g->samples, kept, g->lightings, g->n_lightings)) rc = AR_EINVAL;
    else rc = ar_material_fit(p, &a->fit, &e), used = kept;
  }
  free(keep);
  if (!rc && a->preview && draw_fit(a->preview, p, &e)) rc = AR_EIO;
  ar_material_problem_destroy(p);
  if (rc == AR_EIO) return ar_cli_fail("calib", "%s: the picture was not made", a->preview);
  if (rc) return ar_cli_fail("calib", "%s: the fit failed (%s)", a->session, ar_strerror(rc));
  if (ar_material_write(a->out, &e, &g->counts, g->frames_used)) return ar_cli_fail("calib", "%s: not written", a->out);
  report(a, g, &e, used);
  return EXIT_OK;
}

/* The pipeline's inputs for the session, with a scene of nothing to draw (no object, no table
 * mesh, no boxes: no AO is baked), and the replay that feeds on_frame. */
static int gather(const material_args *a, const ar_scene_desc *scene, gathering *g) {
  int missing = ar_cli_require_session("calib", a->session);
  if (missing >= 0) return missing;
  ar_scene_desc *bare = calloc(1, sizeof *bare);
  if (!bare) return ar_cli_fail("calib", "out of memory");
  *bare = *scene;
  bare->n_objects = 0, bare->n_phantoms = 0, bare->has_table = false;
  ar_image env = {0};
  int rc = a->env ? ar_cli_read_env("calib", a->env, &a->env_opt, &env) : -1;
  ar_pipeline_desc d = {.planner = false, .static_env = env.data ? &env : NULL, .paper_albedo = a->paper_albedo};
  ar_board *board = NULL;
  if (rc >= 0) { /* the map could not be read: said */
  } else if (ar_replay_inputs(a->session, bare, &d, &board)) {
    rc = ar_cli_fail("calib", "%s: the session's calibrations are not usable (see above)", a->session);
  } else if (exclusions(g, board)) {
    rc = ar_cli_fail("calib", "a mesh of the scene file cannot be read (see above)");
  } else {
    g->desc = &d;
    ar_replay_options o;
    ar_replay_defaults(&o);
    o.session = a->session, o.first = a->first, o.last = a->last, o.on_frame = on_frame, o.user = g;
    ar_gl_headless *gl = NULL;
    ar_replay_result r = {0};
    if (ar_gl_headless_create(&gl)) rc = ar_cli_fail("calib", "no headless OpenGL 4.3 context");
    else if (ar_replay_run(&o, &d, &r)) rc = ar_cli_fail("calib", "%s: reading the session stopped (see above)", a->session);
    else rc = fit_and_write(a, g);
    ar_problem_list_free(&r.problems);
    ar_gl_headless_destroy(gl);
  }
  free(board);
  free(bare);
  ar_image_free(&env);
  return rc;
}

int calib_material(int argc, char **argv) {
  material_args a;
  int rc = parse(argc, argv, &a);
  if (rc >= 0) return rc;
  ar_scene_desc *scene = calloc(1, sizeof *scene);
  if (!scene) return ar_cli_fail("calib", "out of memory");
  rc = load_scene(&a, scene);
  gathering g = {.scene = scene, .stride = a.stride};
  if (rc < 0) rc = gather(&a, scene, &g);
  free(g.samples);
  free(g.lightings);
  free(scene);
  return rc;
}
