/* The probe's pose and radiometric scale (arlux calib probe) on a synthetic session whose probe
 * stands beside the board and sees it near its horizon: the pose within 0.5 degrees of the truth,
 * the scale within 3 % (both cameras' true responses share units, so the truth is 1; a probe
 * response 4x too large gives 1/4). The probe file round-trips and bad ones are refused by key;
 * a probe that never sees the board is an error, not a pose; a level probe on a tagged base is
 * placed from the scene camera's view of that tag. */
#include "test_util.h"

#include "arcalib.h"
#include "arsynth.h"

#include <cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char probe_session[600], orbit_session[600], level_session[600];

static void synthesise(const char *preset, int frames, char *dir, size_t size) {
  snprintf(dir, size, "%s/%s", tu_scratch, preset);
  ar_synth_options o = {.out_dir = dir, .preset = preset, .seed = 3, .frames = frames, .probe_latency = -1};
  assert_int_equal(ar_synth_run(&o, NULL, NULL), AR_OK);
}

static int setup(void **state) {
  int rc = tu_scratch_setup(state);
  if (rc) return rc;
  synthesise("probe", 24, probe_session, sizeof probe_session);
  synthesise("orbit", 4, orbit_session, sizeof orbit_session);
  synthesise("probe-level", 12, level_session, sizeof level_session);
  return 0;
}

static void true_probe_pose_of(const char *session, ar_pose *T) {
  char path[700];
  snprintf(path, sizeof path, "%s/truth/world.json", session);
  size_t size;
  char *text = (char *)tu_read_file(path, &size);
  assert_non_null(text);
  cJSON *root = cJSON_Parse(text), *probe = cJSON_GetObjectItem(root, "probe");
  cJSON *R = cJSON_GetObjectItem(probe, "R_board_probe"), *t = cJSON_GetObjectItem(probe, "t_board_probe");
  for (int i = 0; i < 9; i++) T->R[i] = cJSON_GetArrayItem(R, i)->valuedouble;
  for (int i = 0; i < 3; i++) T->t[i] = cJSON_GetArrayItem(t, i)->valuedouble;
  cJSON_Delete(root);
  free(text);
}

static void true_probe_pose(ar_pose *T) { true_probe_pose_of(probe_session, T); }

typedef struct inputs {
  ar_board board;
  ar_camera probe, scene;
  ar_response probe_response, scene_response;
} inputs;

static inputs *load(const char *dir) {
  inputs *in = calloc(1, sizeof *in);
  char path[700];
  snprintf(path, sizeof path, "%s/board.yaml", dir);
  assert_int_equal(ar_board_load(path, &in->board), AR_OK);
  snprintf(path, sizeof path, "%s/calib/probe.yaml", dir);
  assert_int_equal(ar_cv_read_camera(path, &in->probe), AR_OK);
  snprintf(path, sizeof path, "%s/calib/scene.yaml", dir);
  assert_int_equal(ar_cv_read_camera(path, &in->scene), AR_OK);
  snprintf(path, sizeof path, "%s/truth/response_probe.csv", dir);
  assert_int_equal(ar_response_load(path, &in->probe_response), AR_OK);
  snprintf(path, sizeof path, "%s/truth/response_scene.csv", dir);
  assert_int_equal(ar_response_load(path, &in->scene_response), AR_OK);
  return in;
}

static int calibrate(const char *dir, const inputs *in, bool scale, ar_probe_calib *out) {
  ar_probe_calib_desc d = {.session = dir, .board = &in->board, .probe_camera = &in->probe,
                           .scene_camera = &in->scene, .probe_response = scale ? &in->probe_response : NULL,
                           .scene_response = scale ? &in->scene_response : NULL};
  return ar_probe_calibrate_session(&d, out);
}

static void pose_and_scale_match_the_truth(void **state) {
  (void)state;
  inputs *in = load(probe_session);
  ar_probe_calib c;
  assert_int_equal(calibrate(probe_session, in, true, &c), AR_OK);
  ar_pose truth;
  true_probe_pose(&truth);
  double angle = ar_pose_rotation_angle(&truth, &c.T_board_probe) * 180 / M_PI;
  double dist = ar_pose_translation_distance(&truth, &c.T_board_probe);
  print_message("probe pose from %d frames: %.4f deg, %.2f mm off the truth (rms %.3f px, spread %.4f deg)\n",
                c.frames, angle, dist * 1e3, c.rms_px, c.spread_deg);
  assert_true(c.frames >= 20);
  assert_true(angle < 0.5);
  assert_true(dist < 0.005);
  assert_true(c.has_scale);
  print_message("radiometric scale %.4f %.4f %.4f from %d samples (truth 1)\n", c.scale[0], c.scale[1], c.scale[2],
                c.scale_samples);
  assert_true(c.scale_samples >= 50);
  for (int k = 0; k < 3; k++) assert_true(fabs(c.scale[k] - 1) < 0.03);

  /* A probe response 4x too large: the probe's radiance is 4x, the scale 1/4. */
  for (int k = 0; k < 3; k++)
    for (int z = 0; z < 256; z++) in->probe_response.exposure[k][z] *= 4;
  ar_probe_calib c4;
  assert_int_equal(calibrate(probe_session, in, true, &c4), AR_OK);
  for (int k = 0; k < 3; k++) assert_true(fabs(c4.scale[k] / c.scale[k] - 0.25) < 0.25 * 1e-3);
  free(in);
}

static void probe_file_round_trips(void **state) {
  (void)state;
  ar_probe_calib c = {.frames = 17, .rms_px = 0.21, .spread_deg = 0.03, .spread_m = 1e-4, .has_scale = true,
                      .scale = {0.9, 1.0, 1.1}, .scale_spread = {0.01, 0.02, 0.03}, .scale_samples = 355};
  double rv[3] = {0.1, -0.7, 0.8}, t[3] = {0.35, 0.09, 0.12};
  ar_pose_from_rvec(&c.T_board_probe, rv, t);
  char path[600];
  snprintf(path, sizeof path, "%s/probe.yaml", tu_scratch);
  assert_int_equal(ar_probe_calib_write(path, &c), AR_OK);
  ar_probe_calib r;
  assert_int_equal(ar_probe_calib_read(path, &r), AR_OK);
  for (int i = 0; i < 9; i++) assert_true(fabs(r.T_board_probe.R[i] - c.T_board_probe.R[i]) < 1e-12);
  for (int i = 0; i < 3; i++) {
    assert_true(fabs(r.T_board_probe.t[i] - c.T_board_probe.t[i]) < 1e-12);
    assert_true(fabs(r.scale[i] - c.scale[i]) < 1e-12);
  }
  assert_int_equal(r.frames, 17);
  assert_int_equal(r.scale_samples, 355);
  assert_true(r.has_scale);
  c.has_scale = false; /* no scale measured: none read back */
  assert_int_equal(ar_probe_calib_write(path, &c), AR_OK);
  assert_int_equal(ar_probe_calib_read(path, &r), AR_OK);
  assert_false(r.has_scale);
}

static void bad_probe_files_are_refused(void **state) {
  (void)state;
  static const char *const bad[] = {
      "%YAML:1.0\n---\nt_board_probe: !!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n   data: [0, 0, 0]\n",
      "%YAML:1.0\n---\nR_board_probe: !!opencv-matrix\n   rows: 2\n   cols: 3\n   dt: d\n   data: [1, 0, 0, 0, 1, 0]\n"
      "t_board_probe: !!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n   data: [0, 0, 0]\n",
      "%YAML:1.0\n---\nR_board_probe: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [1, 0, 0, 0, 1, 0, 0, 0, .nan]\n"
      "t_board_probe: !!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n   data: [0, 0, 0]\n",
      "%YAML:1.0\n---\nR_board_probe: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [1, 0, 0, 0, 1, 0, 0, 0, -1]\n"
      "t_board_probe: !!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n   data: [0, 0, 0]\n",
      "%YAML:1.0\n---\nR_board_probe: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n"
      "t_board_probe: !!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n   data: [0, 0, 0]\n"
      "radiometric_scale: !!opencv-matrix\n   rows: 1\n   cols: 3\n   dt: d\n   data: [1, 0, 1]\n",
      "",
  };
  char path[600];
  snprintf(path, sizeof path, "%s/bad.yaml", tu_scratch);
  for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
    assert_true(tu_write_file(path, bad[i], strlen(bad[i])));
    ar_probe_calib r;
    assert_int_not_equal(ar_probe_calib_read(path, &r), AR_OK);
  }
}

/* The orbit preset's probe lies flat beside the board and never reads a tag. */
static void a_probe_that_never_sees_the_board_has_no_pose(void **state) {
  (void)state;
  inputs *in = load(orbit_session);
  ar_probe_calib c;
  assert_int_equal(calibrate(orbit_session, in, false, &c), AR_ENOTFOUND);
  assert_int_equal(c.frames, 0);
  free(in);
}

/* The fallback: a level probe on a base printed with tag 100 (4 cm), seen by the scene camera beside
 * the board: yaw within 0.5 degrees, position within 5 mm; without the tag in view, an error. */
static void level_probe_from_its_base_tag(void **state) {
  (void)state;
  inputs *in = load(level_session);
  ar_probe_calib_desc d = {.session = level_session, .board = &in->board, .probe_camera = &in->probe,
                           .scene_camera = &in->scene, .level = true, .tag_id = 100, .tag_size = 0.04, .lens_height = 0.03};
  ar_probe_calib c;
  assert_int_equal(ar_probe_calibrate_session(&d, &c), AR_OK);
  ar_pose truth;
  true_probe_pose_of(level_session, &truth);
  double angle = ar_pose_rotation_angle(&truth, &c.T_board_probe) * 180 / M_PI;
  double dist = ar_pose_translation_distance(&truth, &c.T_board_probe);
  print_message("level probe from %d scene frames: %.3f deg, %.2f mm off the truth\n", c.frames, angle, dist * 1e3);
  assert_int_equal(c.frames, 12);
  assert_true(angle < 0.5 && dist < 0.005);
  d.tag_id = 101; /* not in view */
  assert_int_equal(ar_probe_calibrate_session(&d, &c), AR_ENOTFOUND);
  free(in);
}

/* Points between tags are white paper: off every black square; a 4 x 3 grid has 17 neighbours'
 * midpoints and 6 crossings. */
static void white_points_lie_between_tags(void **state) {
  (void)state;
  ar_board b;
  assert_int_equal(ar_board_make_grid(&b, "tag36h11", 1, 4, 3, 0.05, 0.3, 0), AR_OK);
  double p[64][3];
  int n = ar_board_white_points(&b, p, 64);
  assert_int_equal(n, 17 + 6);
  for (int i = 0; i < n; i++)
    for (int t = 0; t < b.n_tags; t++) {
      double dx = fabs(p[i][0] - b.tags[t].center[0]), dy = fabs(p[i][1] - b.tags[t].center[1]);
      assert_true(dx > 0.025 || dy > 0.025);
    }
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(pose_and_scale_match_the_truth),
      cmocka_unit_test(probe_file_round_trips),
      cmocka_unit_test(bad_probe_files_are_refused),
      cmocka_unit_test(a_probe_that_never_sees_the_board_has_no_pose),
      cmocka_unit_test(white_points_lie_between_tags),
      cmocka_unit_test(level_probe_from_its_base_tag),
  };
  return cmocka_run_group_tests(tests, setup, tu_scratch_teardown);
}
