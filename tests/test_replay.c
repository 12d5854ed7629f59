/* The replay end to end, against the synthesiser's truth: a session rendered without its box and
 * composited with a virtual box of the same size, material and place matches the session rendered
 * with the real box (30 dB inside the influence region, its shadow included); a phantom box hides
 * the virtual object behind it; the poses match the truth; a lamp switched on reaches the render
 * with the next fused bracket; the same replay twice gives the same bytes; the video decodes; a
 * damaged session replays its intact frames and names the rest. */
#include "arpipeline.h"
#include "arsynth.h"
#include "test_util.h"

#include <cJSON.h>

#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define FRAMES 30
static const double box_min[3] = {0.27, -0.075, 0}, box_max[3] = {0.33, -0.025, 0.08}; /* synth's box */

static ar_gl_headless *gl;
static char with_box[600], without_box[600], room[600];

static void need_gl(void) {
  if (!gl && ar_gl_headless_create(&gl)) tu_skip("no headless OpenGL 4.3 context on this machine");
}

static void synth(const char *dir, const char *preset, bool box, int frames) {
  ar_synth_options o = {.out_dir = dir, .preset = preset, .seed = 3, .frames = frames, .box = box, .noiseless = true,
                        .lossless = true, .scene_width = 320};
  if (strstr(dir, "on_board")) o.box = false, o.box_on_board = true;
  assert_int_equal(ar_synth_run(&o, NULL, NULL), AR_OK);
}

static int setup(void **state) {
  (void)state;
  tu_scratch_setup(state);
  snprintf(with_box, sizeof with_box, "%s/with_box", tu_scratch);
  snprintf(without_box, sizeof without_box, "%s/without_box", tu_scratch);
  snprintf(room, sizeof room, "%s/room", tu_scratch);
  /* the room: its light (a window, the walls) is all within the probe's brackets; the lamp goes on at
   * 2 s, after these 30 frames */
  synth(with_box, "room", true, FRAMES);
  synth(without_box, "room", false, FRAMES);
  return 0;
}

/* A scene file: the given objects (box OBJs) with the synth box's material, the synth's tabletop,
 * optionally the real box as a phantom. */
static void write_scene(const char *path, const char *objects, bool phantom) {
  FILE *f = fopen(path, "w");
  assert_non_null(f);
  fprintf(f, "objects:\n%s"
             "table:\n  extent: [-0.3, -0.3, 0.7, 0.6]\n  material: {diffuse: [0.42, 0.3, 0.2], specular: 0.06, exponent: 30}\n",
          objects);
  if (phantom)
    fprintf(f, "phantoms:\n  - {min: [%g, %g, %g], max: [%g, %g, %g], material: {diffuse: [0.62, 0.55, 0.45]}}\n", box_min[0],
            box_min[1], box_min[2], box_max[0], box_max[1], box_max[2]);
  fclose(f);
}

/* >>a replay with a per-frame check ----------------------------------------------------------- */

typedef struct frame_check {
  const char *truth_session;   /* compare each composite with this session's frame */
  int drawn, compared;
  double worst_psnr, worst_baseline, sum_psnr;
  double worst_changed_psnr;   /* over the pixels the real box changes (itself, its shadow, its contact) */
  double shadow_truth, shadow_ours; /* summed darkening of the table where the real box shadows it */
  int64_t first_drawn_t_ns;
  double max_rot_deg, max_trans_m;
  int exposure_from_paper;     /* frames whose exposure the paper gave */
  double paper_seconds_green;  /* the last of them, green */
  ar_image kept[FRAMES];       /* composites, for comparisons after the replay */
  bool have[FRAMES];
  bool reused[FRAMES];         /* the last good pose stood in */
  ar_pose pose[FRAMES];
} frame_check;

static void read_frame(const char *session, int index, ar_image *rgb) {
  char path[700];
  snprintf(path, sizeof path, "%s/scene/%06d.png", session, index);
  size_t size;
  uint8_t *bytes = tu_read_file(path, &size);
  assert_non_null(bytes);
  memset(rgb, 0, sizeof *rgb);
  assert_int_equal(ar_png_decode(bytes, size, AR_PIX_RGB8, rgb), AR_OK);
  free(bytes);
}

/* PSNR (peak 255) of a against b inside region; with only_changed, over the pixels where b differs
 * from it by more than 2 codes. */
static double psnr(const ar_image *a, const ar_image *b, const int *r, const ar_image *only_changed) {
  double se = 0;
  long n = 0;
  for (int y = r[1]; y < r[1] + r[3]; y++)
    for (int x = r[0]; x < r[0] + r[2]; x++)
      for (int c = 0; c < 3; c++) {
        if (only_changed) {
          const uint8_t *p = ar_image_at(only_changed, x, y), *q = ar_image_at(b, x, y);
          if (abs(p[0] - q[0]) <= 2 && abs(p[1] - q[1]) <= 2 && abs(p[2] - q[2]) <= 2) continue;
        }
        double d = ((const uint8_t *)ar_image_at(a, x, y))[c] - ((const uint8_t *)ar_image_at(b, x, y))[c];
        se += d * d, n++;
      }
  return n ? 10 * log10(255.0 * 255.0 / fmax(se / n, 1e-12)) : INFINITY;
}

/* The table's darkening by the box: pixels the real box makes darker by more than 3 codes (its shadow
 * and contact; the box's faces are brighter than the table here), truth against ours. */
static void add_shadow(frame_check *k, const ar_image *empty, const ar_image *truth, const ar_image *ours) {
  for (int y = 0; y < empty->height; y++)
    for (int x = 0; x < empty->width; x++) {
      const uint8_t *e = ar_image_at(empty, x, y), *t = ar_image_at(truth, x, y), *o = ar_image_at(ours, x, y);
      int dark = e[0] + e[1] + e[2] - t[0] - t[1] - t[2];
      if (dark <= 9) continue;
      k->shadow_truth += dark;
      k->shadow_ours += e[0] + e[1] + e[2] - o[0] - o[1] - o[2];
    }
}

static void on_frame(const ar_pipeline_frame *f, void *user) {
  frame_check *k = user;
  if (f->index < FRAMES && ar_image_alloc(&k->kept[f->index], AR_PIX_RGB8, f->composite->width, f->composite->height) == AR_OK) {
    memcpy(k->kept[f->index].data, f->composite->data, f->composite->stride * (size_t)f->composite->height);
    k->have[f->index] = true;
    k->reused[f->index] = f->pose_reused, k->pose[f->index] = f->T_cam_board;
  }
  if (f->exposure_source && strcmp(f->exposure_source, "paper") == 0)
    k->exposure_from_paper++, k->paper_seconds_green = f->exposure_rgb_s[1];
  if (!f->plan.draw) return;
  if (!k->drawn++) k->first_drawn_t_ns = f->t_ns;
  if (!k->truth_session) return;
  ar_image truth;
  read_frame(k->truth_session, f->index, &truth);
  double p = psnr(f->composite, &truth, f->plan.region, NULL), base = psnr(f->original, &truth, f->plan.region, NULL);
  double changed = psnr(f->composite, &truth, f->plan.region, f->original);
  k->worst_changed_psnr = k->compared ? fmin(k->worst_changed_psnr, changed) : changed;
  k->worst_psnr = k->compared ? fmin(k->worst_psnr, p) : p;
  add_shadow(k, f->original, &truth, f->composite);
  k->worst_baseline = k->compared ? fmax(k->worst_baseline, base) : base;
  k->sum_psnr += p, k->compared++;
  ar_image_free(&truth);
}

static void free_check(frame_check *k) {
  for (int i = 0; i < FRAMES; i++) ar_image_free(&k->kept[i]);
}

static ar_differential differential = AR_DIFFERENTIAL_RATIO; /* the compositor's form for replay() */

static ar_replay_result replay(const char *session, const char *scene_path, frame_check *k, ar_replay_options *extra) {
  ar_scene_desc *scene = calloc(1, sizeof *scene);
  assert_int_equal(ar_scene_load(scene_path, scene), AR_OK);
  ar_replay_options o;
  ar_replay_defaults(&o);
  if (extra) o = *extra;
  o.session = session, o.scene_file = scene_path, o.on_frame = on_frame, o.user = k;
  ar_pipeline_desc d = {.effects = ar_scene_options(scene, o.effects), .planner = o.planner, .ao_samples = 64,
                        .differential = differential};
  ar_board *board;
  assert_int_equal(ar_replay_inputs(session, scene, &d, &board), AR_OK);
  ar_replay_result r;
  assert_int_equal(ar_replay_run(&o, &d, &r), AR_OK);
  free(board), free(scene);
  return r;
}

/* >>the physically inserted box is the truth --------------------------------------------------- */

static void virtual_box_matches_the_real_one(void **state) {
  (void)state;
  need_gl();
  char obj[700], scene[700], objects[900];
  snprintf(obj, sizeof obj, "%s/box.obj", tu_scratch);
  snprintf(scene, sizeof scene, "%s/box_scene.yaml", tu_scratch);
  tu_write_box_obj(obj, box_min, box_max);
  snprintf(objects, sizeof objects, "  - {mesh: box.obj, material: {diffuse: [0.62, 0.55, 0.45]}}\n");
  write_scene(scene, objects, false);
  frame_check k = {.truth_session = with_box};
  ar_replay_result r = replay(without_box, scene, &k, NULL);
  print_message("%d frames, %d drawn and compared: PSNR against the real box inside the influence region worst %.1f dB, "
                "mean %.1f dB (the frame without any box: at best %.1f dB); over the pixels the real box changes, "
                "worst %.1f dB\n",
                r.frames, k.drawn, k.worst_psnr, k.compared ? k.sum_psnr / k.compared : 0, k.worst_baseline,
                k.worst_changed_psnr);
  assert_int_equal(r.frames, FRAMES);
  assert_true(k.compared >= 5);
  assert_true(k.worst_psnr >= 30);
  assert_true(k.worst_changed_psnr >= 25);            /* the box, its shadow and contact themselves */
  assert_true(k.worst_baseline < k.worst_psnr - 1); /* the box made a difference the composite reproduced */
  print_message("the table's shadow and contact darkening: %.0f codes summed in the truth, %.0f in the composite (%.0f %%)\n",
                k.shadow_truth, k.shadow_ours, 100 * k.shadow_ours / k.shadow_truth);
  assert_true(k.shadow_truth > 1000);
  assert_true(k.shadow_ours > 0.7 * k.shadow_truth && k.shadow_ours < 1.3 * k.shadow_truth);
  ar_problem_list_free(&r.problems);
  free_check(&k);
}

/* A copy of a session whose scene index says nothing of the exposure (columns 5 and 6 set to 0, as
 * imported footage has them). */
static void erase_exposures(const char *from, const char *to) {
  char cmd[2400], path[800];
  snprintf(cmd, sizeof cmd, "rm -rf '%s' && cp -r '%s' '%s'", to, from, to);
  assert_int_equal(system(cmd), 0);
  snprintf(path, sizeof path, "%s/scene/frames.csv", to);
  size_t size;
  char *text = (char *)tu_read_file(path, &size), *out = calloc(1, 2 * size + 1), *o = out;
  assert_non_null(text);
  for (char *line = strtok(text, "\n"); line; line = strtok(NULL, "\n")) {
    int field = 0;
    for (char *c = line; *c; c++) {
      if (line[0] != '#' && (field == 4 || field == 5) && *c != ',') continue; /* exposure_requested, exposure */
      if (*c == ',') {
        if (line[0] != '#' && (field == 4 || field == 5)) *o++ = '0';
        field++;
      }
      *o++ = *c;
    }
    *o++ = '\n';
  }
  assert_true(tu_write_file(path, out, (size_t)(o - out)));
  free(text), free(out);
}

/* Footage without exposures (an imported video): the scene camera's exposure and white balance are
 * taken from the board's paper under the estimated light, and the virtual box matches the real one
 * within 2 dB of what it does with the exposures known (with the old 1 s for an unknown exposure it
 * came out black or white). */
static void exposure_from_the_paper_when_the_index_has_none(void **state) {
  (void)state;
  need_gl();
  char obj[700], scene[700], objects[900], erased[700];
  snprintf(obj, sizeof obj, "%s/box.obj", tu_scratch);
  snprintf(scene, sizeof scene, "%s/box_scene.yaml", tu_scratch);
  snprintf(erased, sizeof erased, "%s/without_box_no_exposure", tu_scratch);
  tu_write_box_obj(obj, box_min, box_max);
  snprintf(objects, sizeof objects, "  - {mesh: box.obj, material: {diffuse: [0.62, 0.55, 0.45]}}\n");
  write_scene(scene, objects, false);
  erase_exposures(without_box, erased);
  frame_check known = {.truth_session = with_box}, unknown = {.truth_session = with_box};
  replay(without_box, scene, &known, NULL);
  ar_replay_result r = replay(erased, scene, &unknown, NULL);
  double mean_known = known.sum_psnr / known.compared, mean_unknown = unknown.sum_psnr / unknown.compared;
  print_message("the virtual box against the real one: exposures known %.1f dB mean, %.1f worst; erased (from the "
                "paper, %d frames, green %.4f s) %.1f dB mean, %.1f worst\n",
                mean_known, known.worst_psnr, unknown.exposure_from_paper, unknown.paper_seconds_green, mean_unknown,
                unknown.worst_psnr);
  assert_true(unknown.compared >= 5 && unknown.compared == known.compared);
  assert_true(unknown.exposure_from_paper >= unknown.compared);
  assert_true(mean_unknown >= mean_known - 2 && unknown.worst_psnr >= known.worst_psnr - 2);
  ar_problem_list_free(&r.problems);
  free_check(&known), free_check(&unknown);
}

/* A virtual block behind the real box (seen from frame 25's pose, once the lighting is there), taller
 * than it: with the box as a phantom, the box's faces show where it stands in front of the block;
 * without it, the block is drawn over them. */
/* The same box standing on the printed board: its shadow falls on white paper and black ink, whose
 * albedos are not the table's. */
static void box_on_the_board_shadows_paper_and_ink(void **state) {
  (void)state;
  need_gl();
  char truth[600], obj[700], scene[700], objects[900];
  snprintf(truth, sizeof truth, "%s/box_on_board", tu_scratch);
  synth(truth, "room", true, FRAMES);
  snprintf(obj, sizeof obj, "%s/board_box.obj", tu_scratch);
  snprintf(scene, sizeof scene, "%s/board_box_scene.yaml", tu_scratch);
  tu_write_box_obj(obj, (double[3]){0.09, 0.07, 0}, (double[3]){0.15, 0.12, 0.08});
  snprintf(objects, sizeof objects, "  - {mesh: board_box.obj, material: {diffuse: [0.62, 0.55, 0.45]}}\n");
  write_scene(scene, objects, false);
  frame_check k[2] = {{.truth_session = truth}, {.truth_session = truth}};
  ar_replay_result r[2];
  static const char *names[2] = {"per-pixel albedo (ratio)", "one albedo (the paper's additive)"};
  for (int i = 0; i < 2; i++) {
    differential = i ? AR_DIFFERENTIAL_ADDITIVE : AR_DIFFERENTIAL_RATIO;
    ar_replay_options o;
    ar_replay_defaults(&o);
    o.first = FRAMES - 10;
    r[i] = replay(without_box, scene, &k[i], &o);
    print_message("box on the board, %s: %d frames compared, PSNR worst %.1f dB, over the changed pixels worst %.1f dB; "
                  "shadow %.0f codes in the truth, %.0f in the composite (%.0f %%); %ld values clamped\n",
                  names[i], k[i].compared, k[i].worst_psnr, k[i].worst_changed_psnr, k[i].shadow_truth, k[i].shadow_ours,
                  100 * k[i].shadow_ours / k[i].shadow_truth, r[i].clamped);
    ar_problem_list_free(&r[i].problems);
    free_check(&k[i]);
  }
  differential = AR_DIFFERENTIAL_RATIO;
  assert_true(k[0].compared >= 5);
  assert_true(k[0].worst_psnr >= 44 && k[0].worst_changed_psnr >= 33);
  assert_true(fabs(k[0].shadow_ours / k[0].shadow_truth - 1) < 0.1);
  /* the paper's form, on paper and ink, is visibly further from the truth */
  assert_true(k[0].worst_changed_psnr > k[1].worst_changed_psnr + 3);
  assert_true(r[0].clamped * 10 < r[1].clamped);
}

static void phantom_box_hides_what_is_behind_it(void **state) {
  (void)state;
  need_gl();
  char obj[700], scene_ph[700], scene_no[700], objects[900];
  /* the cube 10 cm beyond the box along the first camera's view */
  double c[3] = {0.5 * (box_min[0] + box_max[0]), 0.5 * (box_min[1] + box_max[1]), 0}, cam[3];
  char poses[700];
  snprintf(poses, sizeof poses, "%s/truth/scene_poses.csv", with_box);
  FILE *f = fopen(poses, "r");
  assert_non_null(f);
  char line[1024];
  double v[14];
  for (int row = 0; row <= 25 && fgets(line, sizeof line, f);) row += line[0] != '#';
  fclose(f);
  sscanf(line, "%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf", &v[0], &v[1], &v[2], &v[3], &v[4], &v[5], &v[6],
         &v[7], &v[8], &v[9], &v[10], &v[11], &v[12], &v[13]);
  for (int i = 0; i < 3; i++) cam[i] = -(v[2 + i] * v[11] + v[5 + i] * v[12] + v[8 + i] * v[13]); /* -R^T t */
  double dx = c[0] - cam[0], dy = c[1] - cam[1], len = hypot(dx, dy);
  double lo[3] = {c[0] + 0.08 * dx / len - 0.04, c[1] + 0.08 * dy / len - 0.04, 0}, hi[3] = {lo[0] + 0.08, lo[1] + 0.08, 0.12};
  snprintf(obj, sizeof obj, "%s/behind.obj", tu_scratch);
  tu_write_box_obj(obj, lo, hi);
  snprintf(objects, sizeof objects, "  - {mesh: behind.obj, material: {diffuse: [0.1, 0.6, 0.9]}}\n");
  snprintf(scene_ph, sizeof scene_ph, "%s/phantom.yaml", tu_scratch);
  snprintf(scene_no, sizeof scene_no, "%s/no_phantom.yaml", tu_scratch);
  write_scene(scene_ph, objects, true);
  write_scene(scene_no, objects, false);
  frame_check ph = {0}, no = {0};
  ar_replay_result r1 = replay(with_box, scene_ph, &ph, NULL), r2 = replay(with_box, scene_no, &no, NULL);
  long hidden = 0, kept = 0;
  for (int i = 0; i < FRAMES; i++) {
    if (!ph.have[i] || !no.have[i]) continue;
    ar_image real, empty;
    read_frame(with_box, i, &real);
    read_frame(without_box, i, &empty);
    for (int y = 0; y < real.height; y++)
      for (int x = 0; x < real.width; x++) {
        const uint8_t *a = ar_image_at(&real, x, y), *b = ar_image_at(&empty, x, y);
        const uint8_t *p = ar_image_at(&ph.kept[i], x, y), *q = ar_image_at(&no.kept[i], x, y);
        /* the real box's own faces: brighter than the table there (its shadow is not counted: the block's
         * shadow may darken it, which is right); the block drawn over them: bluer than the box */
        bool box_face = a[0] + a[1] + a[2] - b[0] - b[1] - b[2] > 30;
        bool block_over = (q[2] - q[0]) - (a[2] - a[0]) > 20;
        if (!box_face || !block_over) continue;
        hidden++;
        kept += (p[2] - p[0]) - (a[2] - a[0]) <= 10; /* with the phantom: no blue of the block shows */
      }
    ar_image_free(&real), ar_image_free(&empty);
  }
  print_message("%ld pixels of the box's faces that the block covers without the phantom; with it, %ld (%.1f %%) show the "
                "box, not the block\n",
                hidden, kept, hidden ? 100.0 * kept / hidden : 0);
  assert_true(hidden > 200);
  assert_true(kept >= 0.9 * hidden); /* the rest: the anti-aliased edge of the box */
  ar_problem_list_free(&r1.problems), ar_problem_list_free(&r2.problems);
  free_check(&ph), free_check(&no);
}

/* >>poses, the lamp, determinism, the video, damage -------------------------------------------- */

static void poses_match_the_truth(void **state) {
  (void)state;
  need_gl();
  char scene[700], trace[700], poses[700];
  snprintf(scene, sizeof scene, "%s/box_scene.yaml", tu_scratch);
  snprintf(trace, sizeof trace, "%s/poses.jsonl", tu_scratch);
  snprintf(poses, sizeof poses, "%s/truth/scene_poses.csv", without_box);
  ar_replay_options o;
  ar_replay_defaults(&o);
  o.trace = trace;
  frame_check k = {0};
  ar_replay_result r = replay(without_box, scene, &k, &o);
  FILE *t = fopen(trace, "r"), *p = fopen(poses, "r");
  assert_non_null(t), assert_non_null(p);
  static char line[1 << 16];
  char row[1024];
  double worst_deg = 0, worst_m = 0;
  int n = 0;
  while (fgets(line, sizeof line, t)) {
    while (fgets(row, sizeof row, p) && row[0] == '#') {}
    const char *m = strstr(line, "\"T_cam_board\":[");
    if (!m) continue;
    double T[16], v[14];
    m += strlen("\"T_cam_board\":[");
    for (int i = 0; i < 16; i++) T[i] = strtod(m, (char **)&m), m++;
    sscanf(row, "%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf", &v[0], &v[1], &v[2], &v[3], &v[4], &v[5], &v[6],
           &v[7], &v[8], &v[9], &v[10], &v[11], &v[12], &v[13]);
    ar_pose a = {.R = {T[0], T[1], T[2], T[4], T[5], T[6], T[8], T[9], T[10]}, .t = {T[3], T[7], T[11]}}, b;
    memcpy(b.R, v + 2, sizeof b.R), memcpy(b.t, v + 11, sizeof b.t);
    worst_deg = fmax(worst_deg, ar_pose_rotation_angle(&a, &b) * 180 / M_PI);
    worst_m = fmax(worst_m, ar_pose_translation_distance(&a, &b));
    n++;
  }
  fclose(t), fclose(p);
  print_message("%d poses in the trace: worst %.3f deg, %.2f mm from the truth\n", n, worst_deg, 1000 * worst_m);
  assert_int_equal(n, FRAMES);
  /* the One-Euro filter's lag on a hand-held orbit at 320 x 240 (1 px is 2 mm on the board here) */
  assert_true(worst_deg < 2.5 && worst_m < 0.01);
  ar_problem_list_free(&r.problems);
  free_check(&k);
}

static bool lamp_light(const ar_pipeline_frame *f) {
  static const double lamp[3] = {-0.352, -0.128, 0.927}; /* the room preset's lamp (truth/probe_lights.csv) */
  for (int i = 0; i < f->lighting.n_lights; i++) {
    const double *d = f->lighting.lights[i].dir;
    if (d[0] * lamp[0] + d[1] * lamp[1] + d[2] * lamp[2] > cos(5 * M_PI / 180) && f->plan.light_shadow[i]) return true;
  }
  return false;
}

typedef struct lamp_check {
  int64_t switch_ns, first_bracket_after_ns, second_bracket_after_ns, lamp_seen_ns;
  int frames_lit_before;
  double truth_e[2][3];     /* the table's irradiance before and after the switch (truth/world.json) */
  double worst_e[2];        /* the lighting's irradiance at an upward normal against it, relative */
  int n_e[2];
} lamp_check;

/* The irradiance at an upward normal: the ambient SH and each light by its cosine. */
static void upward_irradiance(const ar_render_lighting *l, double e[3]) {
  static const double up[3] = {0, 0, 1};
  ar_sh_irradiance_any(&l->sh, up, e);
  for (int i = 0; i < l->n_lights; i++)
    for (int c = 0; c < 3; c++) e[c] += l->lights[i].irradiance[c] * fmax(0, l->lights[i].dir[2]);
}

static void on_lamp_frame(const ar_pipeline_frame *f, void *user) {
  lamp_check *k = user;
  if (!f->has_lighting) return;
  if (f->bracket_t_ns >= k->switch_ns && !k->first_bracket_after_ns) k->first_bracket_after_ns = f->bracket_t_ns;
  if (f->bracket_t_ns > k->first_bracket_after_ns && k->first_bracket_after_ns && !k->second_bracket_after_ns)
    k->second_bracket_after_ns = f->bracket_t_ns;
  if (lamp_light(f) && !k->lamp_seen_ns) k->lamp_seen_ns = f->bracket_t_ns;
  k->frames_lit_before += f->bracket_t_ns < k->switch_ns && lamp_light(f);
  /* a bracket wholly before the switch sees state 0; one from the lamp's on, state 1 */
  int state = f->bracket_t_ns < k->switch_ns ? 0 : lamp_light(f) ? 1 : -1;
  if (state < 0) return;
  double e[3];
  upward_irradiance(&f->lighting, e);
  for (int c = 0; c < 3; c++) k->worst_e[state] = fmax(k->worst_e[state], fabs(e[c] / k->truth_e[state][c] - 1));
  k->n_e[state]++;
}

/* The room's lamp goes on 1 s in: the first bracket taken wholly after the switch lights the object
 * with the lamp (a shadow-casting light within 5 degrees of it); none before. A bracket that
 * completes after the switch but began before it (its 500 us exposure, the one that holds the lamp,
 * taken with the lamp still off) cannot see it. */
static void lamp_reaches_the_render_within_one_bracket(void **state) {
  (void)state;
  need_gl();
  synth(room, "room", false, 60);
  char scene[700];
  snprintf(scene, sizeof scene, "%s/box_scene.yaml", tu_scratch);
  ar_scene_desc *sd = calloc(1, sizeof *sd);
  assert_int_equal(ar_scene_load(scene, sd), AR_OK);
  ar_replay_options o;
  ar_replay_defaults(&o);
  o.session = room, o.scene_file = scene, o.on_frame = on_lamp_frame;
  lamp_check k = {.switch_ns = 1000000000 + 1000000000}; /* the session starts at 1 s; the switch 1 s later */
  o.user = &k;
  char world[700];
  snprintf(world, sizeof world, "%s/truth/world.json", room);
  size_t text_size;
  char *text = (char *)tu_read_file(world, &text_size);
  assert_non_null(text);
  cJSON *w = cJSON_Parse(text), *e = cJSON_GetObjectItem(cJSON_GetObjectItem(w, "environment"), "table_irradiance");
  for (int st = 0; st < 2; st++)
    for (int c = 0; c < 3; c++) k.truth_e[st][c] = cJSON_GetArrayItem(cJSON_GetArrayItem(e, st), c)->valuedouble;
  cJSON_Delete(w);
  free(text);
  ar_pipeline_desc d = {.effects = o.effects, .planner = true, .ao_samples = 64};
  ar_board *board;
  assert_int_equal(ar_replay_inputs(room, sd, &d, &board), AR_OK);
  ar_replay_result r;
  assert_int_equal(ar_replay_run(&o, &d, &r), AR_OK);
  print_message("lamp on at %.3f s; the first bracket after it at %.3f s; the lamp in the render from the bracket at %.3f s\n",
                k.switch_ns * 1e-9, k.first_bracket_after_ns * 1e-9, k.lamp_seen_ns * 1e-9);
  assert_true(k.first_bracket_after_ns > 0);
  if (k.lamp_seen_ns != k.first_bracket_after_ns) {
    assert_true(k.first_bracket_after_ns - 300000000 < k.switch_ns); /* it began before: 3 exposures 4 frames apart */
    assert_int_equal(k.lamp_seen_ns, k.second_bracket_after_ns);
  }
  assert_int_equal(k.frames_lit_before, 0);
  /* the whole chain from the probe's bytes (fusion, the probe's pose, SH, lights, the table's fill left
   * out: it lies below the horizon) against the synthesiser's table irradiance */
  print_message("the lighting's irradiance at an upward normal against the truth's table irradiance: lamp off worst "
                "%.1f %% (%d frames), on worst %.1f %% (%d frames)\n", 100 * k.worst_e[0], k.n_e[0], 100 * k.worst_e[1], k.n_e[1]);
  assert_true(k.n_e[0] > 0 && k.n_e[1] > 0);
  assert_true(k.worst_e[0] < 0.05 && k.worst_e[1] < 0.05);
  ar_problem_list_free(&r.problems);
  free(board), free(sd);
}

static bool same_file(const char *a, const char *b) {
  size_t na, nb;
  uint8_t *x = tu_read_file(a, &na), *y = tu_read_file(b, &nb);
  bool same = x && y && na == nb && memcmp(x, y, na) == 0;
  free(x), free(y);
  return same;
}

/* The trace with its "ms" objects taken out (times differ from run to run; nothing else may). */
static char *trace_without_times(const char *path) {
  size_t n;
  char *s = (char *)tu_read_file(path, &n);
  assert_non_null(s);
  char *out = malloc(n + 1), *o = out;
  for (const char *p = s; *p;) {
    if (strncmp(p, "\"ms\":{", 6) == 0) {
      p = strchr(p, '}') + 1;
      continue;
    }
    *o++ = *p++;
  }
  *o = 0;
  free(s);
  return out;
}

/* FNV-1a over a decoded picture's visible pixels. */
static uint64_t picture_hash(uint64_t h, const AVFrame *f) {
  for (int p = 0; p < 3; p++)
    for (int y = 0; y < (p ? (f->height + 1) / 2 : f->height); y++)
      for (int x = 0; x < (p ? (f->width + 1) / 2 : f->width); x++) h = (h ^ f->data[p][y * f->linesize[p] + x]) * 1099511628211u;
  return h;
}

/* Frames in an MP4: its first video stream's codec, size, decoded frames and a hash of their pixels. */
static int video_frames(const char *path, int *width, int *height, enum AVCodecID *codec, uint64_t *hash) {
  *hash = 14695981039346656037u;
  AVFormatContext *fmt = NULL;
  if (avformat_open_input(&fmt, path, NULL, NULL) < 0) return -1;
  avformat_find_stream_info(fmt, NULL);
  int s = av_find_best_stream(fmt, AVMEDIA_TYPE_VIDEO, -1, -1, NULL, 0), frames = 0;
  const AVCodec *dec = s >= 0 ? avcodec_find_decoder(fmt->streams[s]->codecpar->codec_id) : NULL;
  AVCodecContext *c = dec ? avcodec_alloc_context3(dec) : NULL;
  if (c && avcodec_parameters_to_context(c, fmt->streams[s]->codecpar) >= 0 && avcodec_open2(c, dec, NULL) >= 0) {
    *width = c->width, *height = c->height, *codec = c->codec_id;
    AVPacket *pkt = av_packet_alloc();
    AVFrame *frame = av_frame_alloc();
    while (av_read_frame(fmt, pkt) >= 0) {
      if (pkt->stream_index == s && avcodec_send_packet(c, pkt) >= 0)
        while (avcodec_receive_frame(c, frame) >= 0) frames++, *hash = picture_hash(*hash, frame);
      av_packet_unref(pkt);
    }
    avcodec_send_packet(c, NULL);
    while (avcodec_receive_frame(c, frame) >= 0) frames++, *hash = picture_hash(*hash, frame);
    av_packet_free(&pkt), av_frame_free(&frame);
  }
  avcodec_free_context(&c);
  avformat_close_input(&fmt);
  return frames;
}

/* The box on a turntable (scene file `spin`, 120 degrees a second about its own centre): the first
 * frame drawn stands as the still box does (angle 0; the table's AO redone on the GPU instead of
 * baked), the last, 5 frames (20 degrees) later, has visibly turned; the trace says why AO runs. */
static void spinning_box_turns_in_the_video(void **state) {
  (void)state;
  need_gl();
  double c[3] = {0.5 * (box_min[0] + box_max[0]), 0.5 * (box_min[1] + box_max[1]), 0};
  double lo[3] = {box_min[0] - c[0], box_min[1] - c[1], box_min[2]}, hi[3] = {box_max[0] - c[0], box_max[1] - c[1], box_max[2]};
  char obj[700], scene[2][700], objects[400], trace[700];
  snprintf(obj, sizeof obj, "%s/centred_box.obj", tu_scratch);
  tu_write_box_obj(obj, lo, hi);
  snprintf(trace, sizeof trace, "%s/spin_trace.jsonl", tu_scratch);
  frame_check k[2] = {{0}, {0}};
  for (int i = 0; i < 2; i++) {
    snprintf(scene[i], sizeof scene[i], "%s/spin_scene%d.yaml", tu_scratch, i);
    snprintf(objects, sizeof objects, "  - {mesh: centred_box.obj, transform: {translate: [%g, %g, 0]}, "
             "material: {diffuse: [0.62, 0.55, 0.45]}%s}\n", c[0], c[1], i ? ", spin: {deg_per_s: 120}" : "");
    write_scene(scene[i], objects, false);
    ar_replay_options o;
    ar_replay_defaults(&o);
    o.first = FRAMES - 6, o.trace = i ? trace : NULL;
    ar_replay_result r = replay(without_box, scene[i], &k[i], &o);
    ar_problem_list_free(&r.problems);
  }
  const int first = FRAMES - 6, last = FRAMES - 1, all[4] = {0, 0, 320, 240};
  assert_true(k[0].have[first] && k[1].have[first] && k[0].have[last] && k[1].have[last]);
  double at_first = psnr(&k[1].kept[first], &k[0].kept[first], all, NULL), at_last = psnr(&k[1].kept[last], &k[0].kept[last], all, NULL);
  long moved = 0;
  for (int y = 0; y < 240; y++)
    for (int x = 0; x < 320; x++) {
      const uint8_t *a = ar_image_at(&k[1].kept[last], x, y), *b = ar_image_at(&k[0].kept[last], x, y);
      moved += abs(a[0] - b[0]) + abs(a[1] - b[1]) + abs(a[2] - b[2]) > 30;
    }
  size_t n;
  char *t = (char *)tu_read_file(trace, &n);
  assert_non_null(t);
  print_message("spinning against still: frame %d %.1f dB, frame %d %.1f dB (%ld pixels differ by more than 30 codes summed over the channels)\n",
                first, at_first, last, at_last, moved);
  assert_true(at_first > 40);  /* the same box at angle 0 */
  assert_true(moved > 100);    /* 20 degrees later its edges have moved */
  assert_non_null(strstr(t, "AO: dynamic"));
  assert_non_null(strstr(t, "\"ao\":"));
  free(t);
  free_check(&k[0]), free_check(&k[1]);
}

/* Where two files that should be equal part: their sizes, the first differing byte, the pictures. */
static void explain_difference(const char *a, const char *b, bool same_pictures) {
  size_t na = 0, nb = 0, at = 0;
  uint8_t *x = tu_read_file(a, &na), *y = tu_read_file(b, &nb);
  while (x && y && at < na && at < nb && x[at] == y[at]) at++;
  print_message("%s: %zu bytes, %s: %zu bytes, first difference at byte %zu; decoded pictures %s\n", a, na, b, nb, at,
                same_pictures ? "equal" : "differ");
  free(x), free(y);
}

static void replay_is_deterministic_and_the_video_decodes(void **state) {
  (void)state;
  need_gl();
  char scene[700], dir[2][560], video[2][1200], trace[2][1200];
  snprintf(scene, sizeof scene, "%s/box_scene.yaml", tu_scratch);
  for (int i = 0; i < 2; i++) {
    snprintf(dir[i], sizeof dir[i], "%s/run%d", tu_scratch, i);
    snprintf(video[i], sizeof video[i], "%s/ar.mp4", dir[i]);
    snprintf(trace[i], sizeof trace[i], "%s/trace.jsonl", dir[i]);
    ar_replay_options o;
    ar_replay_defaults(&o);
    o.out_dir = dir[i], o.video = video[i], o.trace = trace[i], o.first = 20;
    frame_check k = {0};
    ar_replay_result r = replay(without_box, scene, &k, &o);
    assert_int_equal(r.frames, FRAMES - 20);
    ar_problem_list_free(&r.problems);
    free_check(&k);
  }
  for (int f = 20; f < FRAMES; f++) {
    char a[800], b[800];
    snprintf(a, sizeof a, "%s/frame_%06d.png", dir[0], f);
    snprintf(b, sizeof b, "%s/frame_%06d.png", dir[1], f);
    assert_true(same_file(a, b));
  }
  int w = 0, h = 0;
  enum AVCodecID codec = AV_CODEC_ID_NONE;
  uint64_t pixels[2];
  int n = video_frames(video[0], &w, &h, &codec, &pixels[0]);
  video_frames(video[1], &w, &h, &codec, &pixels[1]);
  if (!same_file(video[0], video[1])) explain_difference(video[0], video[1], pixels[0] == pixels[1]);
  assert_true(same_file(video[0], video[1]));
  char *t0 = trace_without_times(trace[0]), *t1 = trace_without_times(trace[1]);
  assert_string_equal(t0, t1);
  assert_non_null(strstr(t0, "\"reasons\":[")), assert_non_null(strstr(t0, "\"sh\":[["));
  free(t0), free(t1);
  print_message("the video: %d frames of %dx%d, %s\n", n, w, h, avcodec_get_name(codec));
  assert_int_equal(n, FRAMES - 20);
  assert_int_equal(w, 320), assert_int_equal(h, 240);
  assert_int_equal(codec, AV_CODEC_ID_H264);
}

/* A frame file cut short and another removed: the others replay, the two are named. */
static void damaged_session_replays_its_intact_frames(void **state) {
  (void)state;
  need_gl();
  char copy[700], path[800], scene[700];
  snprintf(copy, sizeof copy, "%s/damaged", tu_scratch);
  snprintf(scene, sizeof scene, "%s/box_scene.yaml", tu_scratch);
  tu_copy_tree(without_box, copy);
  snprintf(path, sizeof path, "%s/scene/%06d.png", copy, 24);
  assert_int_equal(truncate(path, 100), 0);
  snprintf(path, sizeof path, "%s/scene/%06d.png", copy, 26);
  assert_int_equal(unlink(path), 0);
  frame_check k = {0};
  ar_replay_result r = replay(copy, scene, &k, NULL);
  for (int i = 0; i < r.problems.count; i++) print_message("named: %s: %s\n", r.problems.items[i].where, r.problems.items[i].what);
  assert_int_equal(r.frames, FRAMES - 2);
  assert_true(r.problems.count >= 2);
  assert_false(k.have[24] || k.have[26]); /* the two damaged frames keep their places, empty */
  assert_true(k.have[25] && k.have[FRAMES - 1]);
  ar_problem_list_free(&r.problems);
  free_check(&k);
}

/* >>lighting that cannot be used ---------------------------------------------------------------- */

static int warnings_not_finite;
static void count_warnings(enum ar_log_level level, const char *message, void *user) {
  (void)user;
  if (level == AR_LOG_WARN && strstr(message, "not finite")) warnings_not_finite++;
}

typedef struct pipeline_rig {
  ar_scene_desc scene;
  ar_pipeline_desc desc;
  ar_board *board;
  ar_pipeline *p;
  ar_bracket_replay *brackets;
  ar_session session;
  ar_frame_reader *frames;
} pipeline_rig;

static void rig_open(pipeline_rig *r, const double *scale) {
  char scene[700];
  snprintf(scene, sizeof scene, "%s/box_scene.yaml", tu_scratch);
  assert_int_equal(ar_scene_load(scene, &r->scene), AR_OK);
  ar_replay_options o;
  ar_replay_defaults(&o);
  r->desc = (ar_pipeline_desc){.effects = o.effects, .planner = true, .ao_samples = 64};
  assert_int_equal(ar_replay_inputs(without_box, &r->scene, &r->desc, &r->board), AR_OK);
  if (scale) memcpy(r->desc.probe_scale, scale, sizeof r->desc.probe_scale);
  assert_int_equal(ar_pipeline_create(&r->p, &r->desc), AR_OK);
  assert_int_equal(ar_bracket_replay_open(&r->brackets, without_box, "probe"), AR_OK);
  assert_int_equal(ar_session_open(without_box, &r->session), AR_OK);
  assert_int_equal(ar_frame_reader_open(&r->frames, &r->session, ar_session_find_stream(&r->session, "scene")), AR_OK);
}

static void rig_close(pipeline_rig *r) {
  ar_frame_reader_close(r->frames);
  ar_bracket_replay_close(r->brackets);
  ar_pipeline_destroy(r->p);
  free(r->board);
}

/* The scene frame after t_ns through the pipeline. */
static void rig_frame_after(pipeline_rig *r, int64_t t_ns, ar_pipeline_frame *f) {
  ar_recorded_frame rf;
  do assert_int_equal(ar_frame_reader_next(r->frames, &rf), AR_OK);
  while (rf.meta.t_ns <= t_ns);
  assert_int_equal(ar_pipeline_scene(r->p, ar_frame_reader_lines(r->frames) - 1, "PNG", &rf.meta, rf.bytes, rf.size, f), AR_OK);
}

/* A bracket that cannot be fused (an exposure time that is not a number) leaves the last good
 * lighting in place: the next frame is drawn, lit by the bracket before. */
static void unusable_bracket_keeps_the_last_good_lighting(void **state) {
  (void)state;
  need_gl();
  pipeline_rig r = {0};
  rig_open(&r, NULL);
  ar_bracket b;
  int64_t t;
  assert_int_equal(ar_bracket_replay_next(r.brackets, &b, &t), 1);
  assert_int_equal(ar_pipeline_probe(r.p, &b, t), AR_OK);
  ar_pipeline_frame f;
  rig_frame_after(&r, t, &f);
  assert_true(f.has_lighting && f.plan.draw);
  int64_t good = f.bracket_id;
  ar_bracket bad = b;
  bad.id = 99, bad.seconds[0] = NAN;
  assert_int_not_equal(ar_pipeline_probe(r.p, &bad, t + 1), AR_OK);
  rig_frame_after(&r, f.t_ns, &f);
  assert_true(f.has_lighting && f.plan.draw);
  assert_int_equal(f.bracket_id, good);
  rig_close(&r);
}

/* Lighting that comes out non-finite (here: a radiometric scale that is not a number) is never drawn
 * with: the frames pass through, and it is said once, not per bracket. */
static void non_finite_lighting_is_said_once_and_not_drawn(void **state) {
  (void)state;
  need_gl();
  pipeline_rig r = {0};
  const double scale[3] = {NAN, 1, 1};
  rig_open(&r, scale);
  warnings_not_finite = 0;
  ar_log_set_hook(count_warnings, NULL);
  ar_bracket b;
  int64_t t = 0;
  assert_int_equal(ar_bracket_replay_next(r.brackets, &b, &t), 1);
  for (int i = 0; i < 2; i++) { /* the session's one bracket, twice */
    b.id = i;
    assert_int_equal(ar_pipeline_probe(r.p, &b, t + i), AR_OK);
  }
  t++;
  ar_log_set_hook(NULL, NULL);
  ar_pipeline_frame f;
  rig_frame_after(&r, t, &f);
  assert_false(f.has_lighting);
  assert_false(f.plan.draw);
  assert_memory_equal(f.composite->data, f.original->data, f.original->stride * (size_t)f.original->height);
  assert_int_equal(warnings_not_finite, 1);
  rig_close(&r);
}

/* Poses from a file (--poses): the synthetic truth's, one row made NaN. The NaN frame is drawn with
 * the last good pose (a frame's motion behind: the worst frame), and that is said once; the others
 * match the real box as the tracked poses do. */
static void given_poses_are_checked_like_tracked_ones(void **state) {
  (void)state;
  need_gl();
  char truth[700], poses[700], scene[700], line[1024];
  snprintf(truth, sizeof truth, "%s/truth/scene_poses.csv", without_box);
  snprintf(poses, sizeof poses, "%s/poses_one_nan.csv", tu_scratch);
  snprintf(scene, sizeof scene, "%s/box_scene.yaml", tu_scratch); /* virtual_box_matches_the_real_one's */
  FILE *in = fopen(truth, "r"), *out = fopen(poses, "w");
  assert_non_null(in), assert_non_null(out);
  for (int row = 0; fgets(line, sizeof line, in);) {
    if (line[0] != '#' && row++ == 25) { /* frame 25: every number after the sequence NaN */
      char *c = strchr(strchr(line, ',') + 1, ',');
      snprintf(c, sizeof line - (size_t)(c - line), ",nan,nan,nan,nan,nan,nan,nan,nan,nan,nan,nan,nan\n");
    }
    fputs(line, out);
  }
  fclose(in), fclose(out);
  warnings_not_finite = 0;
  ar_log_set_hook(count_warnings, NULL);
  ar_replay_options o;
  ar_replay_defaults(&o);
  o.first = FRAMES - 8, o.poses = poses;
  frame_check k = {.truth_session = with_box};
  ar_replay_result r = replay(without_box, scene, &k, &o);
  ar_log_set_hook(NULL, NULL);
  print_message("the true poses, frame 25's NaN: %d frames compared, PSNR against the real box worst %.1f dB, mean "
                "%.1f dB; frame 25 %s; %d warning(s)\n", k.compared, k.worst_psnr, k.sum_psnr / k.compared,
                k.reused[25] ? "drawn with frame 24's pose" : "NOT held", warnings_not_finite);
  assert_true(k.compared >= 5 && k.worst_psnr >= 36 && k.sum_psnr / k.compared >= 42);
  assert_true(k.reused[25] && !k.reused[24] && !k.reused[26]);
  assert_memory_equal(&k.pose[25], &k.pose[24], sizeof k.pose[24]);
  assert_int_equal(warnings_not_finite, 1);
  ar_problem_list_free(&r.problems);
  free_check(&k);
}

static int teardown(void **state) {
  ar_gl_headless_destroy(gl);
  return tu_scratch_teardown(state);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(virtual_box_matches_the_real_one),
      cmocka_unit_test(exposure_from_the_paper_when_the_index_has_none),
      cmocka_unit_test(box_on_the_board_shadows_paper_and_ink),
      cmocka_unit_test(phantom_box_hides_what_is_behind_it),
      cmocka_unit_test(poses_match_the_truth),
      cmocka_unit_test(lamp_reaches_the_render_within_one_bracket),
      cmocka_unit_test(replay_is_deterministic_and_the_video_decodes),
      cmocka_unit_test(spinning_box_turns_in_the_video),
      cmocka_unit_test(damaged_session_replays_its_intact_frames),
      cmocka_unit_test(unusable_bracket_keeps_the_last_good_lighting),
      cmocka_unit_test(non_finite_lighting_is_said_once_and_not_drawn),
      cmocka_unit_test(given_poses_are_checked_like_tracked_ones),
  };
  return tu_exit_code(cmocka_run_group_tests(tests, setup, teardown));
}
