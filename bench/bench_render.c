/* Rendering benchmarks: AO samples against error and bake time (the paper's Table 1), shadow filters
 * against the physical soft shadow, and the frame time by resolution, MSAA and triangle count. */
#include "arbench.h"
#include "bench_common.h"

#include "arcore.h"
#include "arrender.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* >>AO: Table 1 ----------------------------------------------------------------------------- */

/* sum |ao - ref| / sum ref over the vertices: the relative deviation from the converged AO. */
static double ao_error(const float *ao, const float *ref, int n) {
  double num = 0, den = 0;
  for (int v = 0; v < n; v++) num += fabs((double)ao[v] - ref[v]), den += ref[v];
  return den > 0 ? num / den : 0;
}

/* Dynamic AO on the GPU (Sattler et al. 2004) against the same converged bake: depth-map directions
 * against error and time, at 512 texels a side. */
static void dynamic_rows(bench_out *b, ar_ao_gpu *gpu, ar_mesh *m, const char *file, const float *ref, bool quick) {
  static const int full[] = {32, 64, 128, 256, 512}, small[] = {64, 256};
  const int *dirs = quick ? small : full, n = quick ? 2 : 5;
  const ar_mesh *occ[1] = {m};
  for (int i = 0; i < n; i++) {
    double ms;
    if (ar_ao_gpu_compute(gpu, m, occ, 1, &(ar_ao_gpu_options){.directions = dirs[i], .map_size = 512}, &ms)) return;
    double err = ao_error(m->ao, ref, m->n_vertices);
    cJSON *row = cJSON_CreateObject();
    cJSON_AddStringToObject(row, "table", "dynamic");
    cJSON_AddStringToObject(row, "mesh", file);
    cJSON_AddNumberToObject(row, "triangles", m->n_triangles);
    cJSON_AddNumberToObject(row, "directions", dirs[i]);
    cJSON_AddNumberToObject(row, "map_px", 512);
    cJSON_AddNumberToObject(row, "error", err);
    cJSON_AddNumberToObject(row, "ms", ms);
    char text[256];
    snprintf(text, sizeof text, "%-28s %6d triangles  dynamic (GPU) %4d directions  error %6.2f %%  %8.1f ms", file,
             m->n_triangles, dirs[i], 100 * err, ms);
    bench_row(b, row, text);
  }
}

static int ao_rows(bench_out *b, ar_ao_gpu *gpu, const char *data, const char *file, bool quick) {
  char path[4200];
  snprintf(path, sizeof path, "%s/meshes_stanford/%s", data, file);
  ar_mesh m;
  if (ar_mesh_load(path, &m)) return 1;
  const ar_mesh *occ[1] = {&m};
  int ref_samples = quick ? 1024 : 4096;
  double ref_ms;
  if (ar_ao_bake(&m, occ, 1, &(ar_ao_options){.samples = ref_samples, .seed = 99}, &ref_ms)) return 1;
  float *ref = m.ao;
  m.ao = NULL;
  static const int samples[] = {5, 25, 50, 100, 150};
  static const ar_ao_sampling kinds[] = {AR_AO_RANDOM, AR_AO_STRATIFIED, AR_AO_HAMMERSLEY};
  static const char *names[] = {"random", "stratified", "hammersley"};
  for (int k = 0; k < 3; k++)
    for (size_t i = 0; i < sizeof samples / sizeof samples[0]; i++) {
      double ms;
      if (ar_ao_bake(&m, occ, 1, &(ar_ao_options){.samples = samples[i], .sampling = kinds[k], .seed = 5}, &ms)) return 1;
      double err = ao_error(m.ao, ref, m.n_vertices);
      cJSON *row = cJSON_CreateObject();
      cJSON_AddStringToObject(row, "mesh", file);
      cJSON_AddNumberToObject(row, "vertices", m.n_vertices);
      cJSON_AddStringToObject(row, "sampling", names[k]);
      cJSON_AddNumberToObject(row, "samples", samples[i]);
      cJSON_AddNumberToObject(row, "error", err);
      cJSON_AddNumberToObject(row, "ms", ms);
      cJSON_AddNumberToObject(row, "reference_samples", ref_samples);
      cJSON_AddNumberToObject(row, "reference_ms", ref_ms);
      char text[256];
      snprintf(text, sizeof text, "%-28s %6d vertices  %-10s %4d samples  error %6.2f %%  %8.1f ms", file, m.n_vertices,
               names[k], samples[i], 100 * err, ms);
      bench_row(b, row, text);
    }
  if (gpu) dynamic_rows(b, gpu, &m, file, ref, quick);
  free(ref);
  ar_mesh_free(&m);
  return 0;
}

int ar_bench_ao(const char *data, bool quick, bool json) {
  bench_out b;
  bench_begin(&b, "ao", json);
  static const char *full[] = {"stanford-bunny.obj", "dragon_vrip_res3.ply", "happy_buddha_100k_photon.obj"};
  static const char *small[] = {"bun_zipper_res3.ply"};
  const char *const *meshes = quick ? small : full;
  int n = quick ? 1 : 3, rc = 0;
  ar_gl_headless *gl = NULL;
  ar_ao_gpu *gpu = NULL;
  if (ar_gl_headless_create(&gl) || ar_ao_gpu_create(&gpu))
    fprintf(stderr, "bench ao: no GL 4.3 context: the dynamic (GPU) rows are left out\n");
  else cJSON_AddStringToObject(b.root, "gl", ar_gl_describe());
  for (int i = 0; i < n && !rc; i++) rc = ao_rows(&b, gpu, data, meshes[i], quick);
  ar_ao_gpu_destroy(gpu);
  ar_gl_headless_destroy(gl);
  bench_end(&b);
  if (rc) fprintf(stderr, "bench ao: the meshes of %s/meshes_stanford cannot be read\n", data);
  return rc;
}

/* >>scenes for the GL benches ------------------------------------------------------------------- */

typedef struct bench_scene {
  ar_mesh object, table;
  ar_render_object objects[1], proxies[1];
  ar_render_scene view;
  ar_render_lighting lighting;
} bench_scene;

/* A mesh of the Stanford set standing on a 0.6 m table (y up in the file, z up on the table),
 * lit by sky 0.3 and a sun 45 degrees up carrying 70 % of the irradiance, 0.5 degrees across. */
static int bench_scene_make(const char *data, const char *file, int ao_samples, double sun_alpha_deg, bench_scene *s) {
  memset(s, 0, sizeof *s);
  char path[4200];
  snprintf(path, sizeof path, "%s/meshes_stanford/%s", data, file);
  if (ar_mesh_load(path, &s->object)) return 1;
  double b[6];
  ar_mesh_bounds(&s->object, b);
  double scale = 0.15 / (b[4] - b[1]); /* 15 cm tall */
  double T[16] = {scale, 0, 0, -scale * 0.5 * (b[0] + b[3]), 0, 0, -scale, scale * 0.5 * (b[2] + b[5]),
                  0, scale, 0, -scale * b[1], 0, 0, 0, 1};
  if (ar_mesh_transform(&s->object, T) || ar_mesh_plane(-0.3, -0.3, 0.3, 0.3, 0, 240, 240, &s->table)) return 1;
  const ar_mesh *occ[1] = {&s->object};
  ar_ao_options ao = {.samples = ao_samples};
  if (ar_ao_bake(&s->object, occ, 1, &ao, NULL) || ar_ao_bake(&s->table, occ, 1, &ao, NULL)) return 1;
  s->objects[0] = (ar_render_object){.mesh = &s->object, .material = {.diffuse = {0.7, 0.7, 0.7}, .specular = 0.1, .exponent = 40}};
  s->proxies[0] = (ar_render_object){.mesh = &s->table, .material = {.diffuse = {0.5, 0.5, 0.5}}};
  s->view = (ar_render_scene){.objects = s->objects, .n_objects = 1, .proxies = s->proxies, .n_proxies = 1};
  ar_render_lighting *l = &s->lighting;
  *l = (ar_render_lighting){.sh.order = 2, .n_lights = 1};
  double sky = 0.3, e_sky = sky * M_PI, alpha = sun_alpha_deg * M_PI / 180;
  for (int c = 0; c < 3; c++) l->sh.c[0][c] = sky * sqrt(4 * M_PI), l->lights[0].irradiance[c] = e_sky * 0.7 / 0.3 / sin(M_PI / 4);
  double dir[3] = {-0.5, -0.5, sqrt(0.5)};
  memcpy(l->lights[0].dir, dir, sizeof dir);
  l->lights[0].solid_angle = M_PI * alpha * alpha;
  l->lights[0].casts_shadow = true;
  return 0;
}

static void bench_scene_free(bench_scene *s) {
  ar_mesh_free(&s->object);
  ar_mesh_free(&s->table);
}

static ar_camera bench_camera(int w, int h) {
  double f = 0.9 * w;
  return (ar_camera){.model = AR_CAMERA_PINHOLE, .width = w, .height = h, .fx = f, .fy = f, .cx = w / 2.0 - 0.5, .cy = h / 2.0 - 0.5};
}

static ar_pose bench_pose(void) {
  ar_pose T;
  double eye[3] = {0.35, -0.35, 0.3}, target[3] = {0, 0, 0.06}, up[3] = {0, 0, 1};
  ar_pose_look_at(&T, eye, target, up);
  return T;
}

/* Median draw time (ms) of reps draws after one warm-up, each as the first of new lights: the light's
 * size moved by a part in 1e12 per draw, so the shadow maps are drawn and filtered per pixel every time
 * (the renderer keeps them, and bakes the table's, while the lights hold: the replay's figures). */
static double draw_ms(ar_renderer *r, const bench_scene *s, const ar_camera *cam, const ar_pose *T,
                      const ar_render_options *o, int reps, ar_render_output *out) {
  double times[32], ms;
  ar_render_lighting l = s->lighting;
  ar_renderer_draw(r, &s->view, &l, cam, T, o, out, &ms);
  for (int i = 0; i < reps; i++) {
    if (l.n_lights > 0) l.lights[0].solid_angle = s->lighting.lights[0].solid_angle * (1 + 1e-12 * (i % 2 ? 1 : -1));
    ar_renderer_draw(r, &s->view, &l, cam, T, o, out, &times[i]);
  }
  for (int i = 0; i < reps; i++) /* insertion sort: reps is small */
    for (int j = i; j > 0 && times[j] < times[j - 1]; j--) ms = times[j], times[j] = times[j - 1], times[j - 1] = ms;
  return times[reps / 2];
}

/* >>shadows ----------------------------------------------------------------------------------- */

/* Mean |ratio - reference ratio| of with / without over the table pixels within 0.15 m of the object. */
static double shadow_error(const ar_render_output *a, const ar_render_output *ref, double *mean_darkening) {
  double err = 0, dark = 0;
  long n = 0;
  for (int y = 0; y < a->with.height; y++)
    for (int x = 0; x < a->with.width; x++) {
      const float *ma = ar_image_at(&a->mask, x, y), *mr = ar_image_at(&ref->mask, x, y);
      if (ma[1] < 1 || mr[1] < 1) continue; /* the table, wholly */
      const float *w = ar_image_at(&a->with, x, y), *wo = ar_image_at(&a->without, x, y);
      const float *rw = ar_image_at(&ref->with, x, y), *rwo = ar_image_at(&ref->without, x, y);
      double ra = w[1] / wo[1], rr = rw[1] / rwo[1];
      if (rr > 0.999 && ra > 0.999) continue; /* far from every shadow */
      err += fabs(ra - rr), dark += 1 - rr, n++;
    }
  if (mean_darkening) *mean_darkening = n ? dark / n : 0;
  return n ? err / n : 0;
}

int ar_bench_shadows(const char *data, bool quick, bool json) {
  bench_out b;
  bench_begin(&b, "shadows", json);
  ar_gl_headless *gl;
  bench_scene s;
  if (ar_gl_headless_create(&gl)) return bench_end(&b), 1;
  if (bench_scene_make(data, quick ? "bun_zipper_res3.ply" : "stanford-bunny.obj", 32, 2.0, &s)) {
    ar_gl_headless_destroy(gl);
    fprintf(stderr, "bench shadows: the meshes of %s/meshes_stanford cannot be read\n", data);
    return bench_end(&b), 1;
  }
  int w = quick ? 160 : 320, h = quick ? 120 : 240;
  ar_camera cam = bench_camera(w, h);
  ar_pose T = bench_pose();
  ar_render_output ref = {0}, out = {0};
  ar_render_options ref_opt = {.shadows = AR_SHADOW_HARD, .reference_light_rays = quick ? 64 : 256};
  int64_t t0 = ar_now_ns();
  ar_render_reference(&s.view, &s.lighting, &cam, &T, &ref_opt, 2, &ref);
  double ref_ms = (double)(ar_now_ns() - t0) * 1e-6;
  ar_renderer *r;
  if (ar_renderer_create(&r, &(ar_renderer_desc){.width = w, .height = h})) return bench_end(&b), 1;
  struct { const char *name; ar_shadow_filter f; int k; } rows[] = {
      {"hard", AR_SHADOW_HARD, 1}, {"pcf3", AR_SHADOW_PCF, 3}, {"pcf5", AR_SHADOW_PCF, 5},
      {"pcf7", AR_SHADOW_PCF, 7}, {"pcss", AR_SHADOW_PCSS, 0}};
  for (size_t i = 0; i < sizeof rows / sizeof rows[0]; i++) {
    ar_render_options o = {.shadows = rows[i].f, .pcf_kernel = rows[i].k};
    double ms = draw_ms(r, &s, &cam, &T, &o, quick ? 3 : 7, &out), dark;
    double err = shadow_error(&out, &ref, &dark);
    cJSON *row = cJSON_CreateObject();
    cJSON_AddStringToObject(row, "filter", rows[i].name);
    cJSON_AddNumberToObject(row, "error", err);
    cJSON_AddNumberToObject(row, "ms", ms);
    cJSON_AddStringToObject(row, "peer", "cpu-reference-soft-shadow");
    cJSON_AddNumberToObject(row, "peer_ms", ref_ms);
    cJSON_AddNumberToObject(row, "reference_darkening", dark);
    char text[200];
    snprintf(text, sizeof text, "%-5s shadow-ratio error %.4f (reference darkening %.3f)  %7.1f ms  (reference %.0f ms)",
             rows[i].name, err, dark, ms, ref_ms);
    bench_row(&b, row, text);
  }
  ar_render_output_free(&out);
  ar_render_output_free(&ref);
  ar_renderer_destroy(r);
  bench_scene_free(&s);
  ar_gl_headless_destroy(gl);
  return bench_end(&b);
}

/* >>frame time -------------------------------------------------------------------------------- */

int ar_bench_render(const char *data, bool quick, bool json) {
  bench_out b;
  bench_begin(&b, "render", json);
  ar_gl_headless *gl;
  if (ar_gl_headless_create(&gl)) return bench_end(&b), 1;
  cJSON_AddStringToObject(b.root, "gl", ar_gl_describe());
  if (!json) printf("GL: %s\n", ar_gl_describe());
  static const char *full[] = {"bun_zipper_res3.ply", "dragon_vrip_res3.ply", "stanford-bunny.obj"};
  static const int sizes[][2] = {{320, 240}, {640, 480}, {1280, 720}};
  static const int msaa[] = {1, 4};
  int n_meshes = quick ? 1 : 3, n_sizes = quick ? 1 : 3, rc = 0;
  for (int m = 0; m < n_meshes && !rc; m++) {
    bench_scene s;
    if (bench_scene_make(data, full[m], 16, 0.5, &s)) {
      rc = 1;
      break;
    }
    for (int i = 0; i < n_sizes; i++)
      for (int k = 0; k < 2; k++) {
        ar_renderer *r;
        if (ar_renderer_create(&r, &(ar_renderer_desc){.width = sizes[i][0], .height = sizes[i][1], .msaa = msaa[k]})) continue;
        ar_camera cam = bench_camera(sizes[i][0], sizes[i][1]);
        ar_pose T = bench_pose();
        ar_render_output out = {0};
        ar_render_options o = {.shadows = AR_SHADOW_PCF, .ambient_occlusion = true, .specular = true};
        double ms = draw_ms(r, &s, &cam, &T, &o, quick ? 3 : 7, &out);
        cJSON *row = cJSON_CreateObject();
        cJSON_AddStringToObject(row, "mesh", full[m]);
        cJSON_AddNumberToObject(row, "triangles", s.object.n_triangles);
        cJSON_AddNumberToObject(row, "width_px", sizes[i][0]);
        cJSON_AddNumberToObject(row, "height_px", sizes[i][1]);
        cJSON_AddNumberToObject(row, "msaa", msaa[k]);
        cJSON_AddNumberToObject(row, "ms", ms);
        char text[200];
        snprintf(text, sizeof text, "%-22s %6d triangles  %4dx%-4d  MSAA %d  %7.1f ms (both passes, PCF, AO, specular, readback)",
                 full[m], s.object.n_triangles, sizes[i][0], sizes[i][1], msaa[k], ms);
        bench_row(&b, row, text);
        ar_render_output_free(&out);
        ar_renderer_destroy(r);
      }
    bench_scene_free(&s);
  }
  ar_gl_headless_destroy(gl);
  bench_end(&b);
  return rc;
}
