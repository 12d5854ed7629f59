/* The gap to a path tracer: the same scene (a Stanford mesh on a table under a real lat-long map)
 * rendered by our GL renderer and by Blender's Cycles (bench/cycles_reference.py); the object's
 * relative error and the table's shadow ratio against Cycles'. References are committed in
 * bench/cycles/ so that the test suite compares without Blender. */
#include "arbench.h"
#include "bench_common.h"

#include "arcapture.h"
#include "arcore.h"
#include "arrender.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* The bounds test_render_cycles holds each case to: the gap measured at the commit that made the
 * references (docs/benchmarks.md) plus 2 % (mean), 4 % (p90) and 0.02 (shadow ratio); the issue's
 * targets (5 %, 12 %, 0.03) are not met yet, and the test keeps the gap from growing. */
const ar_cycles_case ar_cycles_cases[] = {
    {"city", "bun_zipper_res3.ply", 0.07, 0.147, 0.05},      {"courtyard", "bun_zipper_res3.ply", 0.111, 0.206, 0.081},
    {"interior", "bun_zipper_res3.ply", 0.073, 0.159, 0.054}, {"city", "dragon_vrip_res4.ply", 0.092, 0.187, 0.052},
    {"courtyard", "dragon_vrip_res4.ply", 0.146, 0.254, 0.062}, {"interior", "dragon_vrip_res4.ply", 0.148, 0.342, 0.06},
};
const int ar_cycles_n_cases = sizeof ar_cycles_cases / sizeof ar_cycles_cases[0];

const ar_cycles_variant ar_cycles_default = {"default", 5, 4, 2, true, true, AR_SHADOW_PCSS, AR_DIFFUSE_TRANSFER, false};

static const ar_cycles_variant variants[] = {
    {"default (as arlux render)", 5, 4, 2, true, true, AR_SHADOW_PCSS, AR_DIFFUSE_TRANSFER, false},
    {"transfer without the bounce", 5, 4, 2, true, true, AR_SHADOW_PCSS, AR_DIFFUSE_TRANSFER_NO_BOUNCE, false},
    {"transfer, the table's fill unshadowed", 5, 4, 2, true, true, AR_SHADOW_PCSS, AR_DIFFUSE_TRANSFER, true},
    {"SH x AO (the paper), multi-bounce AO", 5, 4, 2, true, true, AR_SHADOW_PCSS, AR_DIFFUSE_AO, false},
    {"SH x AO, single-bounce AO", 5, 4, 2, false, true, AR_SHADOW_PCSS, AR_DIFFUSE_AO, false},
    {"no AO", 5, 4, 2, false, false, AR_SHADOW_PCSS, AR_DIFFUSE_AO, false},
    {"suns only (threshold 20)", 20, 4, 2, true, true, AR_SHADOW_PCSS, AR_DIFFUSE_TRANSFER, false},
    {"SH order 4", 5, 4, 4, true, true, AR_SHADOW_PCSS, AR_DIFFUSE_TRANSFER, false},
    {"hard shadows", 5, 4, 2, true, true, AR_SHADOW_HARD, AR_DIFFUSE_TRANSFER, false},
    {"PCF 5x5", 5, 4, 2, true, true, AR_SHADOW_PCF, AR_DIFFUSE_TRANSFER, false},
};

#define CYCLES_W 160
#define CYCLES_H 120
static const double object_albedo[3] = {0.7, 0.7, 0.7}, table_albedo[3] = {0.5, 0.5, 0.5};

static ar_camera cycles_camera(void) {
  return (ar_camera){.model = AR_CAMERA_PINHOLE, .width = CYCLES_W, .height = CYCLES_H, .fx = 170, .fy = 170,
                     .cx = CYCLES_W / 2.0 - 0.5, .cy = CYCLES_H / 2.0 - 0.5};
}

static ar_pose cycles_pose(void) {
  ar_pose T;
  double eye[3] = {0.32, -0.38, 0.26}, target[3] = {0, 0, 0.05}, up[3] = {0, 0, 1};
  ar_pose_look_at(&T, eye, target, up);
  return T;
}

/* The mesh 15 cm tall, standing at the board's origin, z up (the scans are y up). */
static int board_mesh(const char *data, const char *file, ar_mesh *m) {
  char path[4200];
  snprintf(path, sizeof path, "%s/meshes_stanford/%s", data, file);
  if (ar_mesh_load(path, m)) return AR_ENOENT;
  double b[6];
  ar_mesh_bounds(m, b);
  double s = 0.15 / (b[4] - b[1]);
  double T[16] = {s, 0, 0, -s * 0.5 * (b[0] + b[3]), 0, 0, -s, s * 0.5 * (b[2] + b[5]), 0, s, 0, -s * b[1], 0, 0, 0, 1};
  return ar_mesh_transform(m, T);
}

static int write_obj(const ar_mesh *m, const char *path) {
  FILE *f = fopen(path, "w");
  if (!f) return AR_EIO;
  for (int v = 0; v < m->n_vertices; v++)
    fprintf(f, "v %.9g %.9g %.9g\n", m->positions[3 * v], m->positions[3 * v + 1], m->positions[3 * v + 2]);
  for (int t = 0; t < m->n_triangles; t++)
    fprintf(f, "f %u %u %u\n", m->indices[3 * t] + 1, m->indices[3 * t + 1] + 1, m->indices[3 * t + 2] + 1);
  return fclose(f) == 0 ? AR_OK : AR_EIO;
}

void ar_cycles_reference_paths(const char *source_dir, const ar_cycles_case *c, char with[1200], char without[1200]) {
  char stem[64];
  snprintf(stem, sizeof stem, "%s-%.*s", c->map, (int)strcspn(c->mesh, "."), c->mesh);
  snprintf(with, 1200, "%s/bench/cycles/%s-with.exr", source_dir, stem);
  snprintf(without, 1200, "%s/bench/cycles/%s-without.exr", source_dir, stem);
}

/* Runs Blender on the case: the board-frame mesh as OBJ and the case as JSON in a scratch folder. */
static int run_cycles(const char *source_dir, const char *env, const ar_mesh *m, const char *with, const char *without,
                      int samples, double *ms) {
  char dir[] = "/tmp/arlux-cycles-XXXXXX", obj[128], cfg[128], cmd[4096];
  if (!mkdtemp(dir)) return AR_EIO;
  snprintf(obj, sizeof obj, "%s/mesh.obj", dir);
  snprintf(cfg, sizeof cfg, "%s/case.json", dir);
  int rc = write_obj(m, obj);
  FILE *f = rc ? NULL : fopen(cfg, "w");
  if (!f) return AR_EIO;
  ar_camera c = cycles_camera();
  ar_pose T = cycles_pose();
  fprintf(f, "{\"mesh_obj\": \"%s\", \"env\": \"%s\", \"samples\": %d, \"out_with\": \"%s\", \"out_without\": \"%s\",\n"
             " \"object_albedo\": [%g, %g, %g], \"table_albedo\": [%g, %g, %g],\n"
             " \"camera\": {\"width\": %d, \"height\": %d, \"fx\": %.17g, \"fy\": %.17g, \"cx\": %.17g, \"cy\": %.17g},\n"
             " \"T_cam_board\": [",
          obj, env, samples, with, without, object_albedo[0], object_albedo[1], object_albedo[2], table_albedo[0],
          table_albedo[1], table_albedo[2], c.width, c.height, c.fx, c.fy, c.cx, c.cy);
  for (int i = 0; i < 3; i++) fprintf(f, "%.17g, %.17g, %.17g, %.17g, ", T.R[3 * i], T.R[3 * i + 1], T.R[3 * i + 2], T.t[i]);
  fprintf(f, "0, 0, 0, 1]}\n");
  fclose(f);
  snprintf(cmd, sizeof cmd, "blender -b --factory-startup -P '%s/bench/cycles_reference.py' -- '%s' > '%s/blender.log' 2>&1",
           source_dir, cfg, dir);
  int64_t t0 = ar_now_ns();
  int status = system(cmd);
  *ms = (double)(ar_now_ns() - t0) * 1e-6;
  if (status != 0) fprintf(stderr, "bench cycles: blender failed (see %s/blender.log)\n", dir);
  else {
    unlink(obj), unlink(cfg);
    snprintf(cmd, sizeof cmd, "%s/blender.log", dir);
    unlink(cmd), rmdir(dir);
  }
  return status == 0 ? AR_OK : AR_EIO;
}

static int compare_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

static double luminance(const float *p) { return 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]; }

/* The object's pixels (wholly covered in ours): relative luminance error; the
 * table's pixels within 0.12 m of the object's foot: |ratio - Cycles' ratio| of with / without. */
static void compare(const ar_render_output *o, const ar_image *with, const ar_image *without, ar_cycles_gap *g) {
  ar_camera cam = cycles_camera();
  ar_pose T = cycles_pose(), inv;
  ar_pose_inverse(&inv, &T);
  double *rel = malloc(sizeof *rel * CYCLES_W * CYCLES_H), sum = 0, shadow = 0, shadow_signed = 0, signed_sum = 0;
  int n = 0, ns = 0;
  for (int y = 0; y < CYCLES_H; y++)
    for (int x = 0; x < CYCLES_W; x++) {
      const float *m = ar_image_at(&o->mask, x, y), *w = ar_image_at(&o->with, x, y), *wo = ar_image_at(&o->without, x, y);
      const float *cw = ar_image_at(with, x, y), *cwo = ar_image_at(without, x, y);
      if (m[0] == 1 && luminance(cw) > 0) {
        rel[n] = fabs(luminance(w) - luminance(cw)) / luminance(cw);
        sum += rel[n], signed_sum += (luminance(w) - luminance(cw)) / luminance(cw), n++;
        continue;
      }
      if (m[1] != 1 || m[0] != 0 || !(luminance(wo) > 0) || !(luminance(cwo) > 0)) continue;
      double d_cam[3] = {(x - cam.cx) / cam.fx, (y - cam.cy) / cam.fy, 1}, d[3];
      ar_pose_rotate(&inv, d_cam, d);
      double t = -inv.t[2] / d[2], px = inv.t[0] + t * d[0], py = inv.t[1] + t * d[1];
      if (px * px + py * py > 0.12 * 0.12) continue;
      double gap = luminance(w) / luminance(wo) - luminance(cw) / luminance(cwo);
      shadow += fabs(gap), shadow_signed += gap, ns++;
    }
  /* the reference's own noise: the table without the object, each pixel against its 4 neighbours' mean
   * (whose noise adds a quarter of the variance: x sqrt(4/5)) */
  double dev = 0, level = 0;
  for (int y = 1; y < CYCLES_H - 1; y++)
    for (int x = 1; x < CYCLES_W - 1; x++) {
      if (((float *)ar_image_at(&o->mask, x, y))[1] != 1) continue;
      double c = luminance(ar_image_at(without, x, y)), nb = 0;
      for (int k = 0; k < 4; k++) nb += luminance(ar_image_at(without, x + (k == 0) - (k == 1), y + (k == 2) - (k == 3))) / 4;
      dev += fabs(c - nb), level += c;
    }
  g->reference_noise = level > 0 ? dev / level * sqrt(0.8) * sqrt(M_PI / 2) : NAN; /* mean |.| to a std */
  qsort(rel, (size_t)n, sizeof *rel, compare_double);
  g->object_pixels = n, g->table_pixels = ns;
  g->object_mean = n ? sum / n : NAN;
  g->object_bias = n ? signed_sum / n : NAN;
  g->object_p90 = n ? rel[(int)(0.9 * (n - 1))] : NAN;
  g->shadow_mae = ns ? shadow / ns : NAN;
  g->shadow_bias = ns ? shadow_signed / ns : NAN;
  free(rel);
}

int ar_cycles_measure(const char *source_dir, const char *data, const ar_cycles_case *c, int make_samples,
                      const ar_cycles_variant *v, ar_cycles_gap *g) {
  if (!v) v = &ar_cycles_default;
  memset(g, 0, sizeof *g);
  char env[4200], with[1200], without[1200];
  snprintf(env, sizeof env, "%s/hdr_envmaps_blender_cc0/%s.exr", data, c->map);
  ar_cycles_reference_paths(source_dir, c, with, without);
  ar_mesh mesh;
  ar_image map = {0}, cw = {0}, cwo = {0};
  ar_mesh table = {0};
  int rc = board_mesh(data, c->mesh, &mesh);
  if (rc) return rc;
  if (make_samples > 0) rc = run_cycles(source_dir, env, &mesh, with, without, make_samples, &g->cycles_ms);
  if (!rc) rc = ar_exr_read(with, &cw) || ar_exr_read(without, &cwo) ? AR_ENOENT : AR_OK;
  if (!rc && (cw.width != CYCLES_W || cw.height != CYCLES_H || cw.format != AR_PIX_RGBF)) rc = AR_EFORMAT;
  if (!rc) rc = ar_hdr_image_read(env, &map);
  ar_render_lighting lighting;
  if (!rc) rc = ar_render_lighting_from_latlong(&map, v->sh_order > 2 ? v->sh_order : 2, v->max_lights, v->light_threshold,
                                                table_albedo, NULL, &lighting);
  const ar_mesh *occ[1] = {&mesh};
  if (!rc) rc = ar_mesh_plane(-0.3, -0.3, 0.3, 0.3, 0, 240, 240, &table);
  if (!rc) rc = ar_ao_bake(&table, occ, 1, &(ar_ao_options){.samples = 128, .transfer = true}, NULL);
  const ar_mesh *seen_table = v->fill_unshadowed ? NULL : &table;
  if (!rc) rc = ar_ao_bake(&mesh, occ, 1, &(ar_ao_options){.samples = 128, .transfer = true, .table = seen_table}, NULL);
  ar_renderer *r = NULL;
  ar_render_output out = {0};
  if (!rc) rc = ar_renderer_create(&r, &(ar_renderer_desc){.width = CYCLES_W, .height = CYCLES_H, .msaa = 4});
  if (!rc) {
    ar_render_object objects[1] = {{.mesh = &mesh, .material = {.diffuse = {object_albedo[0], object_albedo[1], object_albedo[2]}}}};
    ar_render_object proxies[1] = {{.mesh = &table, .material = {.diffuse = {table_albedo[0], table_albedo[1], table_albedo[2]}}}};
    ar_render_scene s = {.objects = objects, .n_objects = 1, .proxies = proxies, .n_proxies = 1};
    ar_camera cam = cycles_camera();
    ar_pose T = cycles_pose();
    ar_render_options o = {.sh_order = v->sh_order, .shadows = (ar_shadow_filter)v->shadows,
                           .ambient_occlusion = v->ambient_occlusion, .ao_multibounce = v->multibounce,
                           .diffuse = (ar_diffuse_model)v->diffuse};
    rc = ar_renderer_draw(r, &s, &lighting, &cam, &T, &o, &out, &g->ours_ms);
    if (!rc) compare(&out, &cw, &cwo, g);
    const char *dump = getenv("ARLUX_CYCLES_DUMP"); /* a folder: ours beside the references, to look at */
    if (!rc && dump) {
      char p1[1400], p2[1400];
      snprintf(p1, sizeof p1, "%s/%s-%.*s-ours-with.exr", dump, c->map, (int)strcspn(c->mesh, "."), c->mesh);
      snprintf(p2, sizeof p2, "%s/%s-%.*s-ours-without.exr", dump, c->map, (int)strcspn(c->mesh, "."), c->mesh);
      ar_exr_write(p1, &out.with, false), ar_exr_write(p2, &out.without, false);
    }
  }
  ar_render_output_free(&out);
  ar_renderer_destroy(r);
  ar_mesh_free(&mesh), ar_mesh_free(&table);
  ar_image_free(&map), ar_image_free(&cw), ar_image_free(&cwo);
  return rc;
}

int ar_bench_cycles(const char *source_dir, const char *data, int make_samples, bool quick, bool json) {
  bench_out b;
  bench_begin(&b, "cycles", json);
  ar_gl_headless *gl;
  if (ar_gl_headless_create(&gl)) return bench_end(&b), 1;
  int rc = 0, cases = quick ? 1 : ar_cycles_n_cases; /* quick: the first case */
  for (int i = 0; i < cases && !rc; i++) {
    ar_cycles_gap g;
    rc = ar_cycles_measure(source_dir, data, &ar_cycles_cases[i], make_samples, NULL, &g);
    if (rc) {
      fprintf(stderr, "bench cycles: %s / %s: %s (references in %s/bench/cycles; --make-references needs blender)\n",
              ar_cycles_cases[i].map, ar_cycles_cases[i].mesh, ar_strerror(rc), source_dir);
      break;
    }
    cJSON *row = cJSON_CreateObject();
    cJSON_AddStringToObject(row, "map", ar_cycles_cases[i].map);
    cJSON_AddStringToObject(row, "mesh", ar_cycles_cases[i].mesh);
    cJSON_AddNumberToObject(row, "error", g.object_mean);
    cJSON_AddNumberToObject(row, "object_p90", g.object_p90);
    cJSON_AddNumberToObject(row, "object_bias", g.object_bias);
    cJSON_AddNumberToObject(row, "shadow_ratio_mae", g.shadow_mae);
    cJSON_AddNumberToObject(row, "shadow_ratio_bias", g.shadow_bias);
    cJSON_AddNumberToObject(row, "ms", g.ours_ms);
    cJSON_AddStringToObject(row, "peer", "blender-cycles");
    if (g.cycles_ms > 0) cJSON_AddNumberToObject(row, "peer_ms", g.cycles_ms);
    char text[300];
    snprintf(text, sizeof text, "%-10s %-22s object mean %5.1f %% (bias %+5.1f %%), p90 %5.1f %%; shadow ratio MAE %.3f (bias %+.3f); "
             "reference noise %.1f %%; ours %.0f ms", ar_cycles_cases[i].map, ar_cycles_cases[i].mesh, 100 * g.object_mean,
             100 * g.object_bias, 100 * g.object_p90, g.shadow_mae, g.shadow_bias, 100 * g.reference_noise, g.ours_ms);
    cJSON_AddNumberToObject(row, "reference_noise", g.reference_noise);
    if (g.cycles_ms > 0) snprintf(text + strlen(text), sizeof text - strlen(text), ", Cycles %.0f ms (both images)", g.cycles_ms);
    bench_row(&b, row, text);
  }
  /* what each approximation costs: the mean over the cases of each variant */
  for (size_t k = 0; k < sizeof variants / sizeof variants[0] && !rc; k++) {
    double mean = 0, p90 = 0, shadow = 0;
    for (int i = 0; i < cases && !rc; i++) {
      ar_cycles_gap g;
      rc = ar_cycles_measure(source_dir, data, &ar_cycles_cases[i], 0, &variants[k], &g);
      mean += g.object_mean / cases, p90 += g.object_p90 / cases, shadow += g.shadow_mae / cases;
    }
    cJSON *row = cJSON_CreateObject();
    cJSON_AddStringToObject(row, "variant", variants[k].name);
    cJSON_AddNumberToObject(row, "error", mean);
    cJSON_AddNumberToObject(row, "object_p90", p90);
    cJSON_AddNumberToObject(row, "shadow_ratio_mae", shadow);
    char text[200];
    snprintf(text, sizeof text, "variant %-26s mean over the cases: object %5.1f %%, p90 %5.1f %%, shadow ratio MAE %.3f",
             variants[k].name, 100 * mean, 100 * p90, shadow);
    bench_row(&b, row, text);
  }
  ar_gl_headless_destroy(gl);
  bench_end(&b);
  return rc;
}
