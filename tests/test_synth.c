/* Synthetic sessions: the same seed gives the same bytes, and the truth agrees with the pixels
 * (tag corners within 0.1 px, a white patch at response(exposure x radiance), the probe's
 * exposure changes landing late as the truth says). */
#include "test_util.h"

#include "arcapture.h"
#include "arlighting.h"
#include "arsynth.h"
#include "artracking.h"

#include <cJSON.h>
#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char *const root = tu_scratch; /* this file's scratch directory */

static void synth(const char *name, const char *preset, int frames, bool lossless, bool noiseless,
                  uint64_t seed, char *dir, size_t size) {
  snprintf(dir, size, "%s/%s", root, name);
  ar_synth_options opt = {.out_dir = dir, .preset = preset, .frames = frames, .lossless = lossless,
                          .noiseless = noiseless, .seed = seed, .probe_latency = -1,
                          .command_line = "test_synth"};
  assert_int_equal(ar_synth_run(&opt, NULL, NULL), AR_OK);
}

/* Compares every file under a with its twin under b; returns the number compared. */
static int compare_trees(const char *a, const char *b) {
  DIR *d = opendir(a);
  assert_non_null(d);
  struct dirent *e;
  int n = 0;
  while ((e = readdir(d))) {
    if (e->d_name[0] == '.') continue;
    char pa[1024], pb[1024];
    snprintf(pa, sizeof pa, "%s/%s", a, e->d_name);
    snprintf(pb, sizeof pb, "%s/%s", b, e->d_name);
    DIR *sub = opendir(pa);
    if (sub) {
      closedir(sub);
      n += compare_trees(pa, pb);
      continue;
    }
    size_t na, nb;
    uint8_t *x = tu_read_file(pa, &na), *y = tu_read_file(pb, &nb);
    assert_non_null(y);
    if (na != nb || memcmp(x, y, na) != 0) fail_msg("%s differs between two runs with one seed", pa);
    free(x);
    free(y);
    n++;
  }
  closedir(d);
  return n;
}

static void same_seed_same_bytes(void **state) {
  (void)state;
  char a[600], b[600], c[600];
  synth("seed-a", "room", 3, false, false, 5, a, sizeof a);
  synth("seed-b", "room", 3, false, false, 5, b, sizeof b);
  int files = compare_trees(a, b);
  print_message("%d files identical\n", files);
  assert_true(files >= 20);
  synth("seed-c", "room", 3, false, false, 6, c, sizeof c);
  char pa[700], pc[700];
  snprintf(pa, sizeof pa, "%s/scene/000001.jpg", a);
  snprintf(pc, sizeof pc, "%s/scene/000001.jpg", c);
  size_t na, nc;
  uint8_t *x = tu_read_file(pa, &na), *y = tu_read_file(pc, &nc);
  assert_true(na != nc || memcmp(x, y, na) != 0); /* another seed, other noise */
  free(x);
  free(y);
}

/* >>truth readers ---------------------------------------------------------------------------- */

static cJSON *read_world(const char *dir) {
  char path[700];
  snprintf(path, sizeof path, "%s/truth/world.json", dir);
  size_t n;
  char *text = (char *)tu_read_file(path, &n);
  assert_non_null(text);
  cJSON *w = cJSON_Parse(text);
  free(text);
  assert_non_null(w);
  return w;
}

static double json_number(const cJSON *root, const char *path) {
  char buf[256];
  snprintf(buf, sizeof buf, "%s", path);
  const cJSON *node = root;
  for (char *key = strtok(buf, "."); key; key = strtok(NULL, ".")) {
    char *end;
    long index = strtol(key, &end, 10);
    node = *end == 0 ? cJSON_GetArrayItem(node, (int)index) : cJSON_GetObjectItem(node, key);
    assert_non_null(node);
  }
  assert_true(cJSON_IsNumber(node));
  return node->valuedouble;
}

/* Row `row` (0-based after the header) of truth/scene_poses.csv as T_cam_board. */
static void read_pose(const char *dir, int row, ar_pose *T) {
  char path[700];
  snprintf(path, sizeof path, "%s/truth/scene_poses.csv", dir);
  size_t n;
  char *text = (char *)tu_read_file(path, &n), *p = text;
  for (int i = 0; i <= row; i++) p = strchr(p, '\n') + 1;
  double v[14];
  for (int i = 0; i < 14; i++) {
    v[i] = strtod(p, &p);
    p++;
  }
  memcpy(T->R, v + 2, sizeof T->R);
  memcpy(T->t, v + 11, sizeof T->t);
  free(text);
}

static int yaml_int(const char *text, const char *key) {
  const char *p = strstr(text, key);
  assert_non_null(p);
  return atoi(p + strlen(key) + 1);
}

static double yaml_double(const char *text, const char *key) {
  const char *p = strstr(text, key);
  assert_non_null(p);
  return atof(p + strlen(key) + 1);
}

/* The board from the session's board.yaml (an AprilGrid). */
static void read_board(const char *dir, ar_board *b) {
  char path[700];
  snprintf(path, sizeof path, "%s/board.yaml", dir);
  size_t n;
  char *text = (char *)tu_read_file(path, &n);
  assert_non_null(strstr(text, "target_type: aprilgrid"));
  assert_int_equal(ar_board_make_grid(b, "tag36h11", yaml_int(text, "borderBits:"),
                                      yaml_int(text, "tagCols:"), yaml_int(text, "tagRows:"),
                                      yaml_double(text, "tagSize:"), yaml_double(text, "tagSpacing:"),
                                      yaml_int(text, "firstId:")),
                   AR_OK);
  free(text);
}

static void decode_frame(const char *dir, const char *stream, int k, ar_image *img) {
  char path[700];
  snprintf(path, sizeof path, "%s/%s/%06d.png", dir, stream, k);
  size_t n;
  uint8_t *bytes = tu_read_file(path, &n);
  assert_non_null(bytes);
  memset(img, 0, sizeof *img);
  assert_int_equal(ar_png_decode(bytes, n, AR_PIX_RGB8, img), AR_OK);
  free(bytes);
}

typedef struct scene_view {
  ar_camera cam;
  ar_pose T;
  ar_image img;
  cJSON *world;
  double t; /* exposure, seconds */
} scene_view;

static void open_view(const char *dir, scene_view *v) {
  char path[700];
  snprintf(path, sizeof path, "%s/truth/scene_camera.yaml", dir);
  assert_int_equal(ar_cv_read_camera(path, &v->cam), AR_OK);
  read_pose(dir, 0, &v->T);
  decode_frame(dir, "scene", 0, &v->img);
  v->world = read_world(dir);
  v->t = json_number(v->world, "scene.exposure_us") * 1e-6;
}

static void close_view(scene_view *v) {
  ar_image_free(&v->img);
  cJSON_Delete(v->world);
}

/* >>corners --------------------------------------------------------------------------------- */

typedef struct edge_ctx {
  const ar_image *img;
  const ar_camera *cam;
  const ar_pose *T;
  double linear[256]; /* green value -> X, from the truth's inverse response */
  double level;        /* X halfway between ink and paper */
  double ink_fraction; /* ink albedo / (ink + paper albedo) */
} edge_ctx;

static void project(const edge_ctx *c, const double board[3], double px[2]) {
  double p[3];
  ar_pose_apply(c->T, board, p);
  assert_int_equal(ar_camera_project(c->cam, p, px), AR_OK);
}

/* The fraction of a unit pixel on the far side of a straight edge whose signed distance from the
 * pixel centre is -s, for an edge normal (nx, ny): the CDF of the sum of two uniform variables of
 * widths |nx| and |ny| (the pixel's extent along the normal). */
static double coverage(double s, double nx, double ny) {
  double a = fmax(fabs(nx), fabs(ny)), b = fmin(fabs(nx), fabs(ny)), h = (a + b) / 2;
  if (s <= -h) return 0;
  if (s >= h) return 1;
  if (b < 1e-9) return 0.5 + s / a;
  if (s < -(a - b) / 2) return (s + h) * (s + h) / (2 * a * b);
  if (s > (a - b) / 2) return 1 - (h - s) * (h - s) / (2 * a * b);
  return 0.5 + s / a;
}

typedef struct edge_fit {
  double p0[2], n[2]; /* a point of the projected truth edge, its outward unit normal */
  double xs[400][2];  /* pixel centres near the edge segment */
  double vs[400];     /* their linear values */
  int count;
} edge_fit;

static double fit_cost(const edge_ctx *c, const edge_fit *f, double d) {
  double cost = 0, black = c->level * 2 * c->ink_fraction, white = c->level * 2 - black;
  for (int i = 0; i < f->count; i++) {
    double s = (f->xs[i][0] - f->p0[0]) * f->n[0] + (f->xs[i][1] - f->p0[1]) * f->n[1] - d;
    double model = black + (white - black) * coverage(s, f->n[0], f->n[1]);
    cost += (f->vs[i] - model) * (f->vs[i] - model);
  }
  return cost;
}

/* The offset of the rendered edge from the projected truth line p0 + t * dir, t in [t0, t1]
 * (pixels along dir), fitted over pixels within 2 px of it by golden-section search. */
static bool edge_offset(const edge_ctx *c, const double p0[2], const double dir[2],
                        const double out[2], double t0, double t1, double *offset) {
  edge_fit *f = calloc(1, sizeof *f);
  f->p0[0] = p0[0], f->p0[1] = p0[1];
  f->n[0] = -dir[1], f->n[1] = dir[0];
  if (f->n[0] * out[0] + f->n[1] * out[1] < 0) f->n[0] = -f->n[0], f->n[1] = -f->n[1];
  double lo[2] = {fmin(p0[0] + t0 * dir[0], p0[0] + t1 * dir[0]) - 3, fmin(p0[1] + t0 * dir[1], p0[1] + t1 * dir[1]) - 3};
  double hi[2] = {fmax(p0[0] + t0 * dir[0], p0[0] + t1 * dir[0]) + 3, fmax(p0[1] + t0 * dir[1], p0[1] + t1 * dir[1]) + 3};
  for (int y = (int)ceil(lo[1]); y <= (int)floor(hi[1]); y++)
    for (int x = (int)ceil(lo[0]); x <= (int)floor(hi[0]); x++) {
      double rx = x - p0[0], ry = y - p0[1], t = rx * dir[0] + ry * dir[1];
      double s = rx * f->n[0] + ry * f->n[1];
      if (t < t0 || t > t1 || fabs(s) > 2 || f->count == 400) continue;
      f->xs[f->count][0] = x, f->xs[f->count][1] = y;
      f->vs[f->count++] = c->linear[((const uint8_t *)ar_image_at(c->img, x, y))[1]];
    }
  bool ok = f->count >= 12;
  double a = -1, b = 1, g = (sqrt(5) - 1) / 2;
  for (int it = 0; ok && it < 60; it++) {
    double x1 = b - g * (b - a), x2 = a + g * (b - a);
    if (fit_cost(c, f, x1) < fit_cost(c, f, x2)) b = x2;
    else a = x1;
  }
  *offset = (a + b) / 2;
  free(f);
  return ok;
}

/* The corner k of a tag measured in the image: the two edges through it, each shifted by its
 * fitted offset over the stretch 2.5 to 9 px from the corner, intersected. */
static bool measured_corner(const edge_ctx *c, double corners[4][3], const double centre[3], int k,
                            const double truth[2], double out[2]) {
  double dirs[2][2], normals[2][2], offsets[2], pc[2];
  project(c, centre, pc);
  for (int e = 0; e < 2; e++) {
    const double *to = corners[(k + (e ? 3 : 1)) % 4];
    double q[3], pq[2];
    for (int i = 0; i < 3; i++) q[i] = corners[k][i] + 0.3 * (to[i] - corners[k][i]);
    project(c, q, pq);
    double len = hypot(pq[0] - truth[0], pq[1] - truth[1]);
    dirs[e][0] = (pq[0] - truth[0]) / len, dirs[e][1] = (pq[1] - truth[1]) / len;
    double mid[2] = {truth[0] + dirs[e][0] * len / 2 - pc[0], truth[1] + dirs[e][1] * len / 2 - pc[1]};
    if (!edge_offset(c, truth, dirs[e], mid, 2.5, fmin(9, len), &offsets[e])) return false;
    normals[e][0] = -dirs[e][1], normals[e][1] = dirs[e][0];
    if (normals[e][0] * mid[0] + normals[e][1] * mid[1] < 0) normals[e][0] = -normals[e][0], normals[e][1] = -normals[e][1];
  }
  /* n_e . (x - truth) = offset_e for both edges: a 2 x 2 system. */
  double det = normals[0][0] * normals[1][1] - normals[0][1] * normals[1][0];
  if (fabs(det) < 0.2) return false; /* nearly parallel edges in this view */
  double dx = (offsets[0] * normals[1][1] - offsets[1] * normals[0][1]) / det;
  double dy = (normals[0][0] * offsets[1] - normals[1][0] * offsets[0]) / det;
  out[0] = truth[0] + dx, out[1] = truth[1] + dy;
  return true;
}

static void check_corners(const char *dir, int frame, int *measured, double *worst) {
  assert_int_equal(frame, 0);
  ar_board board;
  read_board(dir, &board);
  scene_view v;
  open_view(dir, &v);
  ar_camera cam = v.cam;
  cJSON *w = v.world;
  edge_ctx c = {.img = &v.img, .cam = &v.cam, .T = &v.T};
  double x_sat = json_number(w, "scene.sensor.x_sat.1"), gamma = json_number(w, "scene.sensor.gamma.1");
  for (int k = 0; k < 256; k++) c.linear[k] = x_sat * pow(k / 255.0, gamma);
  double E = json_number(w, "environment.table_irradiance.0.1"), t = v.t;
  double ink = json_number(w, "print.ink_albedo"), paper = json_number(w, "print.paper_albedo");
  c.level = (ink + paper) / 2 / M_PI * E * t;
  c.ink_fraction = ink / (ink + paper);
  *measured = 0;
  *worst = 0;
  for (int i = 0; i < board.n_tags; i++) {
    double corners[4][3], centre[3] = {board.tags[i].center[0], board.tags[i].center[1], 0};
    ar_board_tag_corners(&board, i, corners);
    for (int k = 0; k < 4; k++) {
      double truth[2], got[2];
      project(&c, corners[k], truth);
      if (truth[0] < 8 || truth[1] < 8 || truth[0] > cam.width - 8 || truth[1] > cam.height - 8) continue;
      if (!measured_corner(&c, corners, centre, k, truth, got)) continue;
      double err = hypot(got[0] - truth[0], got[1] - truth[1]);
      if (getenv("ARLUX_DEBUG_CORNERS")) print_message("tag %d corner %d: %+.3f %+.3f\n", i, k, got[0] - truth[0], got[1] - truth[1]);
      *worst = fmax(*worst, err);
      (*measured)++;
    }
  }
  close_view(&v);
}

static void projected_corners_land_on_rendered_corners(void **state) {
  (void)state;
  const char *presets[] = {"static", "orbit"};
  for (int p = 0; p < 2; p++) {
    char dir[600];
    synth(presets[p], presets[p], 1, true, true, 3, dir, sizeof dir);
    int n;
    double worst;
    check_corners(dir, 0, &n, &worst);
    print_message("%s: %d corners measured, worst %.3f px from the projected truth\n", presets[p], n, worst);
    assert_true(n >= 100); /* 30 tags, 120 corners, most measurable */
    assert_true(worst < 0.1);
  }
}

/* >>radiometry ------------------------------------------------------------------------------ */

typedef struct noise_model {
  double x_sat, gamma, full_well, read_noise;
} noise_model;

static noise_model sensor_model(const cJSON *w, const char *camera, int channel) {
  char key[64];
  noise_model m;
  snprintf(key, sizeof key, "%s.sensor.x_sat.%d", camera, channel);
  m.x_sat = json_number(w, key);
  snprintf(key, sizeof key, "%s.sensor.gamma.%d", camera, channel);
  m.gamma = json_number(w, key);
  snprintf(key, sizeof key, "%s.sensor.full_well_electrons", camera);
  m.full_well = json_number(w, key);
  snprintf(key, sizeof key, "%s.sensor.read_noise_electrons", camera);
  m.read_noise = json_number(w, key);
  return m;
}

/* Noiseless output and its noise (standard deviation, DN) at exposure X. */
static double response(const noise_model *m, double X, double *sigma) {
  double x = X / m->x_sat;
  double value = 255 * pow(x, 1 / m->gamma);
  double sigma_x = sqrt(x * m->full_well + m->read_noise * m->read_noise) / m->full_well;
  if (sigma) *sigma = 255 / m->gamma * pow(x, 1 / m->gamma - 1) * sigma_x;
  return value;
}

/* Under a uniform environment of radiance 1, white paper has radiance rho_paper (E = pi). */
static void white_patch_matches_response(void **state) {
  (void)state;
  char dir[600];
  synth("uniform", "uniform", 1, true, false, 9, dir, sizeof dir);
  ar_board board;
  read_board(dir, &board);
  scene_view view;
  open_view(dir, &view);
  const ar_camera cam = view.cam;
  const ar_pose T = view.T;
  const ar_image img = view.img;
  const cJSON *w = view.world;
  double rho = json_number(w, "print.paper_albedo"), t = view.t;
  /* Points midway between horizontally adjacent tags: 4.5 mm of white paper either side. */
  double pitch = board.grid_tag_size * (1 + board.grid_spacing);
  for (int c = 0; c < 3; c++) {
    noise_model m = sensor_model(w, "scene", c);
    double sigma, expected = response(&m, rho * 1.0 * t, &sigma);
    double sum = 0, sum2 = 0;
    int n = 0;
    for (int r = 0; r < board.grid_rows; r++)
      for (int k = 1; k < board.grid_cols; k++) {
        double q[3] = {k * pitch - board.grid_spacing * board.grid_tag_size / 2, r * pitch + board.grid_tag_size / 2, 0}, p[3], px[2];
        ar_pose_apply(&T, q, p);
        assert_int_equal(ar_camera_project(&cam, p, px), AR_OK);
        for (int dy = -1; dy <= 1; dy++)
          for (int dx = -1; dx <= 1; dx++) {
            const uint8_t *v = ar_image_at(&img, (int)lrint(px[0]) + dx, (int)lrint(px[1]) + dy);
            sum += v[c], sum2 += (double)v[c] * v[c], n++;
          }
      }
    double mean = sum / n, sd = sqrt(sum2 / n - mean * mean);
    double tolerance = 4 * sigma / sqrt(n) + 0.1;
    print_message("channel %d: %d pixels, mean %.3f (response %.3f, tolerance %.3f), sd %.3f (noise model %.3f)\n",
                  c, n, mean, expected, tolerance, sd, sigma);
    assert_true(fabs(mean - expected) < tolerance);
    assert_true(sd > 0.75 * sigma && sd < 1.25 * sigma + 0.3); /* noise as modelled, plus rounding */
  }
  close_view(&view);
}

/* The exposure each probe frame asked for (the index's exposure_requested column), frames 0..n-1. */
static void requested_exposures(const char *dir, int n, double *us) {
  char path[700];
  snprintf(path, sizeof path, "%s/probe/frames.csv", dir);
  size_t size;
  char *text = (char *)tu_read_file(path, &size), *line = strchr(text, '\n') + 1;
  for (int k = 0; k < n; k++) {
    char *f = line;
    for (int c = 0; c < 4; c++) f = strchr(f, ',') + 1; /* timestamp, filename, sequence, driver time */
    us[k] = strtod(f, NULL);
    line = strchr(line, '\n') + 1;
  }
  free(text);
}

/* The probe asks for what the recorder's bracketer asks for (500, 2000, 8000 us, each held while it
 * settles); each request lands 2 frames late: frame k is exposed as frame k - 2 asked. */
static void probe_exposure_lands_late(void **state) {
  (void)state;
  char dir[600];
  enum { N = 24 };
  synth("latency", "uniform", N, true, true, 1, dir, sizeof dir);
  cJSON *w = read_world(dir);
  noise_model m = sensor_model(w, "probe", 1);
  cJSON_Delete(w);
  double requested_us[N];
  requested_exposures(dir, N, requested_us);
  int changes = 0, late_checked = 0;
  for (int k = 0; k < N; k++) {
    double actual_us = requested_us[k < 2 ? 0 : k - 2];
    changes += k > 0 && requested_us[k] != requested_us[k - 1];
    ar_image img;
    decode_frame(dir, "probe", k, &img);
    double sum = 0;
    int n = 0;
    for (int y = 236; y < 276; y++)
      for (int x = 236; x < 276; x++) sum += ((const uint8_t *)ar_image_at(&img, x, y))[1], n++;
    double mean = sum / n, expected = response(&m, actual_us * 1e-6, NULL);
    assert_true(fabs(mean - expected) < 0.6);
    if (actual_us != requested_us[k]) { /* the frame is not what it asked for */
      assert_true(fabs(mean - response(&m, requested_us[k] * 1e-6, NULL)) > 5);
      late_checked++;
    }
    ar_image_free(&img);
  }
  assert_true(changes >= 3);      /* the bracketer went through its schedule */
  assert_true(late_checked >= 4); /* and the latency showed on every change */
  char path[700];
  snprintf(path, sizeof path, "%s/events.csv", dir);
  size_t n;
  char *text = (char *)tu_read_file(path, &n);
  assert_non_null(strstr(text, ",probe,bracket,id 0: ")); /* a bracket recorded as the recorder records it */
  free(text);
}

/* >>the box ---------------------------------------------------------------------------------- */

/* Mean of channel c over the 3 x 3 pixels around the projection of board point q. */
static double pixel_at(const scene_view *v, const double q[3], int c) {
  double p[3], px[2], sum = 0;
  ar_pose_apply(&v->T, q, p);
  assert_int_equal(ar_camera_project(&v->cam, p, px), AR_OK);
  for (int dy = -1; dy <= 1; dy++)
    for (int dx = -1; dx <= 1; dx++) sum += ((const uint8_t *)ar_image_at(&v->img, (int)lrint(px[0]) + dx, (int)lrint(px[1]) + dy))[c];
  return sum / 9;
}

/* This test's own ray-box test (slab method), to integrate independently of the synthesiser. */
static int ray_box(const double lo[3], const double hi[3], const double o[3], const double d[3]) {
  double tn = -INFINITY, tf = INFINITY;
  int face = -1;
  for (int a = 0; a < 3; a++) {
    double t1 = (lo[a] - o[a]) / d[a], t2 = (hi[a] - o[a]) / d[a];
    int f = 2 * a + 1; /* entering through the min side */
    if (t1 > t2) {
      double s = t1;
      t1 = t2, t2 = s;
      f = 2 * a;
    }
    if (t1 > tn) tn = t1, face = f;
    tf = fmin(tf, t2);
  }
  return tn <= tf && tf > 0 && tn >= 0 ? face : -1;
}

/* Under a uniform environment L = 1 with a table of albedo rho_t: the box's top face has E = pi,
 * its sides E = pi / 2 (1 + rho_t); a table point near the box loses the sky the box hides and gets
 * the box's light instead (brute-force cosine integration here). */
static void box_radiometry_under_uniform_light(void **state) {
  (void)state;
  char dir[600];
  snprintf(dir, sizeof dir, "%s/box-uniform", root);
  ar_synth_options opt = {.out_dir = dir, .preset = "uniform", .frames = 1, .lossless = true,
                          .noiseless = true, .box = true, .probe_latency = -1};
  assert_int_equal(ar_synth_run(&opt, NULL, NULL), AR_OK);
  scene_view v;
  open_view(dir, &v);
  double lo[3], hi[3], albedo[3], rho_t[3];
  for (int i = 0; i < 3; i++) {
    char key[64];
    snprintf(key, sizeof key, "box.min.%d", i);
    lo[i] = json_number(v.world, key);
    snprintf(key, sizeof key, "box.max.%d", i);
    hi[i] = json_number(v.world, key);
    snprintf(key, sizeof key, "box.albedo.%d", i);
    albedo[i] = json_number(v.world, key);
    snprintf(key, sizeof key, "tabletop.rho_d.%d", i);
    rho_t[i] = json_number(v.world, key);
  }
  double top[3] = {(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2]};
  double side[3] = {(lo[0] + hi[0]) / 2, lo[1], hi[2] / 2}; /* the -y face, toward the camera */
  double near[3] = {(lo[0] + hi[0]) / 2, lo[1] - 0.012, 0};  /* table 12 mm in front of it */
  double rho_s = json_number(v.world, "tabletop.rho_s"), nexp = json_number(v.world, "tabletop.n");
  /* The mirror direction of the view at `near`, for the specular lobe. */
  double eye[3], view[3];
  for (int i = 0; i < 3; i++) eye[i] = -(v.T.R[i] * v.T.t[0] + v.T.R[3 + i] * v.T.t[1] + v.T.R[6 + i] * v.T.t[2]);
  for (int i = 0; i < 3; i++) view[i] = near[i] - eye[i];
  double vn = sqrt(view[0] * view[0] + view[1] * view[1] + view[2] * view[2]);
  double r[3] = {view[0] / vn, view[1] / vn, -view[2] / vn};
  for (int c = 0; c < 3; c++) {
    noise_model m = sensor_model(v.world, "scene", c);
    double face_side = albedo[c] / M_PI * M_PI / 2 * (1 + rho_t[c]);
    /* Brute force over the upper hemisphere at `near`: 800 x 200 directions. */
    double E = 0, spec = 0, spec_open = 0;
    for (int j = 0; j < 200; j++) {
      double th = (j + 0.5) / 200 * M_PI / 2, dth = M_PI / 2 / 200;
      for (int i = 0; i < 800; i++) {
        double ph = (i + 0.5) / 800 * 2 * M_PI, d[3] = {sin(th) * cos(ph), sin(th) * sin(ph), cos(th)};
        int f = ray_box(lo, hi, near, d);
        double L = f < 0 ? 1 : (f == 4 ? albedo[c] : face_side);
        double dw = sin(th) * dth * (2 * M_PI / 800), cg = d[0] * r[0] + d[1] * r[1] + d[2] * r[2];
        double fs = cg > 0 ? rho_s * (nexp + 2) / (2 * M_PI) * pow(cg, nexp) : 0;
        E += L * cos(th) * dw;
        spec += L * fs * cos(th) * dw;
        spec_open += fs * cos(th) * dw;
      }
    }
    double got_top = pixel_at(&v, top, c), want_top = response(&m, albedo[c] * v.t, NULL);
    double got_side = pixel_at(&v, side, c), want_side = response(&m, face_side * v.t, NULL);
    double got_near = pixel_at(&v, near, c), want_near = response(&m, (rho_t[c] / M_PI * E + spec) * v.t, NULL);
    double open = response(&m, (rho_t[c] + spec_open) * v.t, NULL);
    print_message("channel %d: top %.2f (%.2f), side %.2f (%.2f), table near the box %.2f (%.2f; %.2f in the open)\n",
                  c, got_top, want_top, got_side, want_side, got_near, want_near, open);
    assert_true(fabs(got_top - want_top) < 0.6);
    assert_true(fabs(got_side - want_side) < 0.6);
    assert_true(fabs(got_near - want_near) < 0.8);
    assert_true(open - got_near > 2); /* the occlusion is visible */
  }
  close_view(&v);
}

/* Under the sky, a table point in the box's sun shadow loses the sun's share of the irradiance. */
static void box_casts_the_sun_shadow(void **state) {
  (void)state;
  char dir[600];
  snprintf(dir, sizeof dir, "%s/box-sky", root);
  ar_synth_options opt = {.out_dir = dir, .preset = "static", .frames = 1, .lossless = true,
                          .noiseless = true, .box = true, .matte = true, .probe_latency = -1};
  assert_int_equal(ar_synth_run(&opt, NULL, NULL), AR_OK);
  scene_view v;
  open_view(dir, &v);
  char path[700];
  snprintf(path, sizeof path, "%s/truth/probe_lights.csv", dir);
  size_t n;
  char *text = (char *)tu_read_file(path, &n), *q = strchr(text, '\n') + 1;
  double f[10];
  for (int i = 0; i < 10; i++) f[i] = strtod(q, &q), q++;
  free(text);
  const double *sun = &f[3];
  double sun_E = f[8] * f[6] * sun[2]; /* green radiance x solid angle x cos */
  double E = json_number(v.world, "environment.table_irradiance.0.1");
  double lo[2] = {json_number(v.world, "box.min.0"), json_number(v.world, "box.min.1")};
  double hi[2] = {json_number(v.world, "box.max.0"), json_number(v.world, "box.max.1")};
  double h = json_number(v.world, "box.max.2"), az = atan2(sun[1], sun[0]);
  /* Behind the box, away from the sun, a third of the shadow's length beyond the box's centre. */
  double len = h * hypot(sun[0], sun[1]) / sun[2];
  double umbra[3] = {(lo[0] + hi[0]) / 2 - cos(az) * len / 3 - cos(az) * 0.02,
                     (lo[1] + hi[1]) / 2 - sin(az) * len / 3 - sin(az) * 0.02, 0};
  double open[3] = {(lo[0] + hi[0]) / 2 - 0.12, lo[1] - 0.02, 0};
  noise_model m = sensor_model(v.world, "scene", 1);
  double lin_shadow = m.x_sat * pow(pixel_at(&v, umbra, 1) / 255, m.gamma);
  double lin_open = m.x_sat * pow(pixel_at(&v, open, 1) / 255, m.gamma);
  double ratio = lin_shadow / lin_open, sky_only = (E - sun_E) / E;
  print_message("shadow / open = %.3f; without the sun %.3f\n", ratio, sky_only);
  assert_true(ratio < sky_only + 0.01);          /* the whole sun is gone */
  assert_true(ratio > sky_only * 0.75);          /* and at most a quarter of the sky with it */
  close_view(&v);
}

/* The map's SH to order 2, integrated here from DESIGN.md's lat-long convention (top row the zenith, +z;
 * azimuth 0 along +x, growing toward +y; pixel centres at (u + 0.5) / W) and the real SH polynomials
 * written out: independent of the lighting module's projection that made the truth. */
static void project_order2(const ar_image *map, double c[9][3]) {
  memset(c, 0, sizeof(double) * 27);
  int w = map->width, h = map->height;
  for (int v = 0; v < h; v++) {
    double theta = M_PI * (v + 0.5) / h, d_omega = (2 * M_PI / w) * (M_PI / h) * sin(theta);
    for (int u = 0; u < w; u++) {
      double phi = 2 * M_PI * (u + 0.5) / w, x = sin(theta) * cos(phi), y = sin(theta) * sin(phi), z = cos(theta);
      double Y[9] = {0.282095, 0.488603 * y, 0.488603 * z, 0.488603 * x, 1.092548 * x * y, 1.092548 * y * z,
                     0.315392 * (3 * z * z - 1), 1.092548 * x * z, 0.546274 * (x * x - y * y)};
      const float *L = ar_image_at(map, u, v);
      for (int i = 0; i < 9; i++)
        for (int k = 0; k < 3; k++) c[i][k] += L[k] * Y[i] * d_omega;
    }
  }
}

/* An environment from a real HDR file: the truth's SH are those of the file's map (integrated here, not by
 * the function that wrote the truth). */
static void environment_from_a_real_map(void **state) {
  (void)state;
  const char *data = tu_shared_data();
  if (!data) tu_skip("../shared/data is absent");
  char env[700], dir[600];
  snprintf(env, sizeof env, "%s/hdr_envmaps_probulator/uffizi.hdr", data);
  snprintf(dir, sizeof dir, "%s/file-env", root);
  ar_synth_options opt = {.out_dir = dir, .preset = "static", .frames = 2, .lossless = true,
                          .env_file = env, .probe_latency = -1};
  assert_int_equal(ar_synth_run(&opt, NULL, NULL), AR_OK);
  ar_problem_list p = {0};
  assert_int_equal(ar_session_check(dir, &p), AR_OK);
  assert_int_equal(p.count, 0);
  ar_problem_list_free(&p);
  cJSON *w = read_world(dir);
  assert_string_equal(cJSON_GetObjectItem(cJSON_GetObjectItem(w, "environment"), "kind")->valuestring, "file");
  cJSON_Delete(w);
  ar_image map;
  assert_int_equal(ar_hdr_read(env, &map), AR_OK);
  double direct[9][3];
  project_order2(&map, direct);
  ar_image_free(&map);
  char path[700];
  snprintf(path, sizeof path, "%s/truth/probe_sh.csv", dir);
  size_t n;
  char *text = (char *)tu_read_file(path, &n), *q = strchr(text, '\n') + 1;
  strtod(q, &q), q++, strtod(q, &q), q++; /* timestamp, sequence */
  for (int i = 0; i < 9; i++)
    for (int c = 0; c < 3; c++) {
      double v = strtod(q, &q);
      q++;
      /* resampled from 256 x 128 to 512 x 256: 1% of L00 */
      assert_true(fabs(v - direct[i][c]) < 0.01 * direct[0][c]);
    }
  free(text);
}

static void bad_options_are_refused(void **state) {
  (void)state;
  ar_log_set_level(AR_LOG_SILENT);
  char dir[600];
  snprintf(dir, sizeof dir, "%s/bad", root);
  ar_synth_options opt = {.out_dir = dir, .preset = "nonsense", .probe_latency = -1};
  assert_int_equal(ar_synth_run(&opt, NULL, NULL), AR_EINVAL);
  ar_log_set_level(AR_LOG_WARN);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(same_seed_same_bytes),
      cmocka_unit_test(projected_corners_land_on_rendered_corners),
      cmocka_unit_test(white_patch_matches_response),
      cmocka_unit_test(probe_exposure_lands_late),
      cmocka_unit_test(box_radiometry_under_uniform_light),
      cmocka_unit_test(box_casts_the_sun_shadow),
      cmocka_unit_test(environment_from_a_real_map),
      cmocka_unit_test(bad_options_are_refused),
  };
  return tu_exit_code(cmocka_run_group_tests(tests, tu_scratch_setup, tu_scratch_teardown));
}
