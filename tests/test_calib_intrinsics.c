/* Intrinsics calibration: OpenCV's fisheye reference data set reproduced (K, D, RMS), a synthetic
 * pinhole camera recovered from noisy corners within 0.3 %, a bad view dropped and named, and inputs
 * it cannot use refused; a chessboard found in rendered photographs (OpenCV's corner finder) gives
 * the camera back within 0.3 %, and a repeated view is refused. */
#include "test_util.h"

#include "arcalib.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ../shared/data/fisheye_calib_opencv_JY: 34 views of an 8x6 chessboard through a 1280x800 fisheye. */
static void reproduces_opencv_fisheye_reference(void **state) {
  (void)state;
  const char *data = tu_shared_data();
  if (!data) tu_skip("../shared/data is absent");
  char left[1024], object[1024];
  snprintf(left, sizeof left, "%s/fisheye_calib_opencv_JY/left.xml", data);
  snprintf(object, sizeof object, "%s/fisheye_calib_opencv_JY/object.xml", data);
  ar_calib_views v = {0};
  int *object_counts, object_views;
  assert_int_equal(ar_cv_read_point_views(left, 2, &v.image, &v.counts, &v.views), AR_OK);
  assert_int_equal(ar_cv_read_point_views(object, 3, &v.object, &object_counts, &object_views), AR_OK);
  assert_int_equal(v.views, 34);
  assert_int_equal(object_views, 34);
  for (int i = 0; i < 34; i++) assert_int_equal(v.counts[i], object_counts[i]);
  free(object_counts);
  ar_intrinsics_result r;
  assert_int_equal(ar_intrinsics_calibrate(&v, 1280, 800, &(ar_intrinsics_desc){.model = AR_CAMERA_FISHEYE}, &r), AR_OK);
  printf("fx %.10f fy %.10f cx %.10f cy %.10f k %.3e %.3e %.3e %.3e rms %.10f views %d coverage %.2f tilt %.1f\n",
         r.camera.fx, r.camera.fy, r.camera.cx, r.camera.cy, r.camera.dist[0], r.camera.dist[1], r.camera.dist[2],
         r.camera.dist[3], r.rms, r.views_used, r.coverage, r.max_tilt_deg);
  /* the same solver with the same flags: OpenCV's own figures to 1e-8 */
  assert_int_equal(r.views_used, 34);
  assert_true(fabs(r.camera.fx - 558.478087865323) < 1e-6 && fabs(r.camera.fy - 560.506767351568) < 1e-6);
  assert_true(fabs(r.camera.cx - 620.458515360843) < 1e-6 && fabs(r.camera.cy - 381.939424848348) < 1e-6);
  const double D[4] = {-0.0014613319981768, -0.00329861110580401, 0.00605760088590183, -0.00374209380722371};
  for (int i = 0; i < 4; i++) assert_true(fabs(r.camera.dist[i] - D[i]) < 1e-8);
  assert_true(fabs(r.rms - 0.263782587133546) < 1e-8);
  /* our own projection with those intrinsics and the solver's poses gives the same error: the
   * per-view RMS values combine to the overall RMS (48 points each) */
  double sum = 0;
  for (int i = 0; i < 34; i++) sum += r.view_rms[i] * r.view_rms[i];
  assert_true(fabs(sqrt(sum / 34) - 0.263782587133546) < 1e-3);

  /* A 35th view whose target points lie almost on a line (view 0's board squashed to 1/2000 of its
   * height: not collinear by our check, but its extrinsics are ill-conditioned): OpenCV's
   * CHECK_COND names it, it is dropped and the solve repeated, which gives the reference again. */
  ar_calib_views w = {.views = 35, .counts = malloc(sizeof(int) * 35), .object = malloc(sizeof(double) * 3 * 35 * 48),
                      .image = malloc(sizeof(double) * 2 * 35 * 48)};
  memcpy(w.counts, v.counts, sizeof(int) * 34), w.counts[34] = 48;
  memcpy(w.object, v.object, sizeof(double) * 3 * 34 * 48), memcpy(w.object + 3 * 34 * 48, v.object, sizeof(double) * 3 * 48);
  memcpy(w.image, v.image, sizeof(double) * 2 * 34 * 48), memcpy(w.image + 2 * 34 * 48, v.image, sizeof(double) * 2 * 48);
  for (int i = 0; i < 48; i++) w.object[3 * (34 * 48 + i) + 1] /= 2000;
  ar_intrinsics_result r2;
  assert_int_equal(ar_intrinsics_calibrate(&w, 1280, 800, &(ar_intrinsics_desc){.model = AR_CAMERA_FISHEYE}, &r2), AR_OK);
  print_message("with a nearly collinear view added: %d views used, view 34 %s, rms %.10f\n", r2.views_used,
                r2.view_rms[34] < 0 ? "dropped" : "kept", r2.rms);
  assert_true(r2.view_rms[34] < 0);
  assert_int_equal(r2.views_used, 34);
  assert_true(fabs(r2.rms - 0.263782587133546) < 1e-8);
  ar_calib_views_free(&w);
  ar_calib_views_free(&v);
}

/* A pinhole camera with known intrinsics photographs a 9x6 planar target from 12 poses; corners get
 * 0.2 px of noise. */
static const ar_camera truth = {.model = AR_CAMERA_PINHOLE, .width = 1280, .height = 720, .fx = 910, .fy = 905,
                                .cx = 641.5, .cy = 358.2, .dist = {-0.12, 0.08, 0.0005, -0.0003, -0.02}};

static void synthetic_views(ar_calib_views *v, int views, double noise_px, ar_rng *rng) {
  enum { COLS = 9, ROWS = 6 };
  v->views = views;
  v->counts = malloc(sizeof(int) * views);
  v->object = malloc(sizeof(double) * 3 * COLS * ROWS * views);
  v->image = malloc(sizeof(double) * 2 * COLS * ROWS * views);
  for (int k = 0, p = 0; k < views; k++) {
    double a = 2 * M_PI * k / views, tilt = 0.35 + 0.25 * (k % 3);
    double eye[3] = {0.1 + 0.45 * sin(tilt) * cos(a), 0.075 + 0.45 * sin(tilt) * sin(a), 0.45 * cos(tilt)};
    double target[3] = {0.1 + 0.03 * cos(3 * a), 0.075 + 0.03 * sin(2 * a), 0}, up[3] = {0, 1, 0};
    ar_pose T;
    assert_int_equal(ar_pose_look_at(&T, eye, target, up), AR_OK);
    v->counts[k] = 0;
    for (int r = 0; r < ROWS; r++)
      for (int c = 0; c < COLS; c++) {
        double o[3] = {0.025 * c, 0.03 * r, 0}, pc[3], px[2];
        ar_pose_apply(&T, o, pc);
        if (ar_camera_project(&truth, pc, px) || px[0] < 0 || px[1] < 0 || px[0] >= 1280 || px[1] >= 720) continue;
        v->object[3 * p] = o[0], v->object[3 * p + 1] = o[1], v->object[3 * p + 2] = 0;
        v->image[2 * p] = px[0] + noise_px * ar_rng_normal(rng);
        v->image[2 * p + 1] = px[1] + noise_px * ar_rng_normal(rng);
        p++, v->counts[k]++;
      }
  }
}

static void recovers_synthetic_pinhole(void **state) {
  (void)state;
  ar_rng rng;
  ar_rng_seed(&rng, 11);
  ar_calib_views v;
  synthetic_views(&v, 12, 0.2, &rng);
  for (int k = 0; k < 12; k++) assert_true(v.counts[k] >= 40); /* the target stays mostly in view */
  ar_intrinsics_result r;
  assert_int_equal(ar_intrinsics_calibrate(&v, 1280, 720, &(ar_intrinsics_desc){.model = AR_CAMERA_PINHOLE}, &r), AR_OK);
  printf("fx %.3f fy %.3f cx %.3f cy %.3f rms %.4f coverage %.2f tilt %.1f\n", r.camera.fx, r.camera.fy, r.camera.cx,
         r.camera.cy, r.rms, r.coverage, r.max_tilt_deg);
  assert_true(fabs(r.camera.fx / truth.fx - 1) < 0.003 && fabs(r.camera.fy / truth.fy - 1) < 0.003);
  assert_true(fabs(r.camera.cx / truth.cx - 1) < 0.003 && fabs(r.camera.cy / truth.cy - 1) < 0.003);
  /* the residual of a correct fit is the noise: 0.2 px per axis is 0.28 px per point, a little less
   * after the fit absorbs some of it */
  assert_true(r.rms > 0.1 && r.rms < 0.3);
  assert_int_equal(r.views_used, 12);

  /* one view's corners shifted by 6 px (a mislabelled detection): named, dropped, solved again */
  int from = 0;
  for (int k = 0; k < 5; k++) from += v.counts[k];
  for (int i = 0; i < v.counts[5]; i++) v.image[2 * (from + i)] += 6 * (i % 2 ? 1 : -1);
  assert_int_equal(ar_intrinsics_calibrate(&v, 1280, 720, &(ar_intrinsics_desc){.model = AR_CAMERA_PINHOLE}, &r), AR_OK);
  assert_int_equal(r.views_used, 11);
  assert_true(r.view_rms[5] < 0);
  assert_true(fabs(r.camera.fx / truth.fx - 1) < 0.003 && r.rms < 0.3);

  /* view 2 reduced to one row of the target (collinear points): named and left out before the solve */
  int start2 = v.counts[0] + v.counts[1], row = 0;
  for (int i = 0; i < v.counts[2]; i++)
    if (fabs(v.object[3 * (start2 + i) + 1] - v.object[3 * start2 + 1]) < 1e-12) {
      memcpy(v.object + 3 * (start2 + row), v.object + 3 * (start2 + i), 3 * sizeof(double));
      memcpy(v.image + 2 * (start2 + row), v.image + 2 * (start2 + i), 2 * sizeof(double));
      row++;
    }
  assert_true(row >= 4);
  int rest = 0;
  for (int k = 3; k < 12; k++) rest += v.counts[k];
  memmove(v.object + 3 * (start2 + row), v.object + 3 * (start2 + v.counts[2]), sizeof(double) * 3 * rest);
  memmove(v.image + 2 * (start2 + row), v.image + 2 * (start2 + v.counts[2]), sizeof(double) * 2 * rest);
  v.counts[2] = row;
  assert_int_equal(ar_intrinsics_calibrate(&v, 1280, 720, &(ar_intrinsics_desc){.model = AR_CAMERA_PINHOLE}, &r), AR_OK);
  assert_true(r.view_rms[2] < 0 && r.view_rms[5] < 0);
  assert_int_equal(r.views_used, 10);
  assert_true(fabs(r.camera.fx / truth.fx - 1) < 0.003 && r.rms < 0.3);
  ar_calib_views_free(&v);
}

static void refuses_unusable_views(void **state) {
  (void)state;
  ar_rng rng;
  ar_rng_seed(&rng, 3);
  ar_calib_views v;
  synthetic_views(&v, 12, 0.2, &rng);
  ar_intrinsics_result r;
  ar_intrinsics_desc pinhole = {.model = AR_CAMERA_PINHOLE};
  ar_calib_views three = v;
  three.views = 3;
  assert_int_equal(ar_intrinsics_calibrate(&three, 1280, 720, &pinhole, &r), AR_EINVAL); /* fewer than 4 views */
  assert_int_equal(ar_intrinsics_calibrate(&v, 0, 720, &pinhole, &r), AR_EINVAL);      /* no image size */
  v.image[7] = NAN;
  assert_int_equal(ar_intrinsics_calibrate(&v, 1280, 720, &pinhole, &r), AR_EINVAL); /* a point not finite */
  ar_calib_views_free(&v);
  int *counts, views;
  double *values;
  assert_int_not_equal(ar_cv_read_point_views("/nonexistent/left.xml", 2, &values, &counts, &views), AR_OK);
}

/* >>chessboard photographs --------------------------------------------------------------------- */

enum { CB_W = 640, CB_H = 480, CB_COLS = 9, CB_ROWS = 6, CB_SS = 2 };
static const double cb_square = 0.025;
static const ar_camera cb_truth = {.model = AR_CAMERA_PINHOLE, .width = CB_W, .height = CB_H, .fx = 560, .fy = 562,
                                   .cx = 321.5, .cy = 238.2, .dist = {-0.10, 0.05, 0.0004, -0.0002, -0.01}};

/* Printed board reflectance at a board point: squares alternate over (cols + 1) x (rows + 1) cells
 * round the inner corners (corner (i, j) at (i, j) x square), a white margin of one square, table. */
static double chess_albedo(double x, double y) {
  double u = x / cb_square, v = y / cb_square;
  if (u < -2 || v < -2 || u > CB_COLS + 1 || v > CB_ROWS + 1) return 0.35;
  if (u < -1 || v < -1 || u > CB_COLS || v > CB_ROWS) return 0.85;
  return ((int)floor(u) + (int)floor(v)) % 2 ? 0.85 : 0.05;
}

/* A photograph of the board from T_cam_board: 2 x 2 samples a pixel through the camera's rays
 * (rays: CB_W CB_H CB_SS^2 unit vectors), 0.8 DN of noise. */
static void photograph_chessboard(const ar_pose *T_cam_board, double (*rays)[3], ar_rng *rng, ar_image *out) {
  ar_pose T;
  ar_pose_inverse(&T, T_cam_board);
  for (int y = 0, k = 0; y < CB_H; y++)
    for (int x = 0; x < CB_W; x++) {
      double sum = 0;
      for (int s = 0; s < CB_SS * CB_SS; s++, k++) {
        double d[3];
        ar_pose_rotate(&T, rays[k], d);
        double t = d[2] < 0 ? -T.t[2] / d[2] : -1;
        sum += t > 0 ? chess_albedo(T.t[0] + t * d[0], T.t[1] + t * d[1]) : 0.35;
      }
      double v = 250 * sum / (CB_SS * CB_SS) + 0.8 * ar_rng_normal(rng);
      ((uint8_t *)ar_image_at(out, x, y))[0] = (uint8_t)fmax(0, fmin(255, lround(v)));
    }
}

static double (*camera_rays(void))[3] {
  double (*rays)[3] = malloc(sizeof(double[3]) * CB_W * CB_H * CB_SS * CB_SS);
  for (int y = 0, k = 0; y < CB_H; y++)
    for (int x = 0; x < CB_W; x++)
      for (int j = 0; j < CB_SS; j++)
        for (int i = 0; i < CB_SS; i++, k++) {
          double px[2] = {x - 0.5 + (i + 0.5) / CB_SS, y - 0.5 + (j + 0.5) / CB_SS};
          assert_int_equal(ar_camera_unproject(&cb_truth, px, rays[k]), AR_OK);
        }
  return rays;
}

static void calibrates_from_chessboard_photographs(void **state) {
  (void)state;
  double (*rays)[3] = camera_rays();
  ar_image img;
  assert_int_equal(ar_image_alloc(&img, AR_PIX_GRAY8, CB_W, CB_H), AR_OK);
  ar_rng rng;
  ar_rng_seed(&rng, 5);
  ar_calib_views v = {0};
  double corners[2 * CB_COLS * CB_ROWS], centre[3] = {4 * cb_square, 2.5 * cb_square, 0}, up[3] = {0, 1, 0};
  enum { VIEWS = 12 };
  for (int k = 0; k < VIEWS; k++) {
    double a = 2 * M_PI * k / VIEWS, tilt = 0.3 + 0.2 * (k % 3), d = 0.42 + 0.05 * (k % 2);
    double eye[3] = {centre[0] + d * sin(tilt) * cos(a), centre[1] + d * sin(tilt) * sin(a), d * cos(tilt)};
    double aim[3] = {centre[0] + 0.04 * cos(3 * a), centre[1] + 0.03 * sin(2 * a), 0};
    ar_pose T;
    assert_int_equal(ar_pose_look_at(&T, eye, aim, up), AR_OK);
    photograph_chessboard(&T, rays, &rng, &img);
    bool found;
    assert_int_equal(ar_cv_find_chessboard(&img, CB_COLS, CB_ROWS, corners, &found), AR_OK);
    assert_true(found);
    int earlier;
    assert_int_equal(ar_intrinsics_add_chessboard(&v, CB_COLS, CB_ROWS, cb_square, corners, &earlier), AR_OK);
    if (k == 0) { /* the same photograph again adds nothing: refused, naming the view it repeats */
      assert_int_equal(ar_intrinsics_add_chessboard(&v, CB_COLS, CB_ROWS, cb_square, corners, &earlier), AR_EEXIST);
      assert_int_equal(earlier, 0);
    }
  }
  assert_int_equal(v.views, VIEWS);
  ar_intrinsics_result r;
  assert_int_equal(ar_intrinsics_calibrate(&v, CB_W, CB_H, &(ar_intrinsics_desc){.model = AR_CAMERA_PINHOLE}, &r), AR_OK);
  print_message("chessboard: fx %.3f fy %.3f cx %.3f cy %.3f rms %.4f px, %d views, coverage %.2f\n", r.camera.fx,
                r.camera.fy, r.camera.cx, r.camera.cy, r.rms, r.views_used, r.coverage);
  assert_true(fabs(r.camera.fx / cb_truth.fx - 1) < 0.003 && fabs(r.camera.fy / cb_truth.fy - 1) < 0.003);
  assert_true(fabs(r.camera.cx / cb_truth.cx - 1) < 0.003 && fabs(r.camera.cy / cb_truth.cy - 1) < 0.003);
  assert_true(r.rms < 0.2); /* sub-pixel corners of a sharp, lightly noisy print */

  memset(img.data, 128, (size_t)img.stride * img.height); /* no board: not found, not an error */
  bool found = true;
  assert_int_equal(ar_cv_find_chessboard(&img, CB_COLS, CB_ROWS, corners, &found), AR_OK);
  assert_false(found);
  ar_image_free(&img);
  ar_calib_views_free(&v);
  free(rays);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(reproduces_opencv_fisheye_reference),
      cmocka_unit_test(recovers_synthetic_pinhole),
      cmocka_unit_test(refuses_unusable_views),
      cmocka_unit_test(calibrates_from_chessboard_photographs),
  };
  return tu_exit_code(cmocka_run_group_tests(tests, NULL, NULL));
}
