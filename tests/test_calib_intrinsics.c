/* Intrinsics calibration: OpenCV's fisheye reference data set reproduced (K, D, RMS), a synthetic
 * pinhole camera recovered from noisy corners within 0.3 %, a bad view dropped and named, and inputs
 * it cannot use refused. */
#include "test_util.h"

#include "arcalib.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

/* ../shared/data/fisheye_calib_opencv_JY: 34 views of an 8x6 chessboard through a 1280x800 fisheye. */
static void reproduces_opencv_fisheye_reference(void **state) {
  (void)state;
  const char *data = tu_shared_data();
  if (!data) {
    printf("shared data not found: skipped\n");
    skip();
  }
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
  ar_calib_views two = v;
  two.views = 2;
  assert_int_equal(ar_intrinsics_calibrate(&two, 1280, 720, &pinhole, &r), AR_EINVAL); /* too few views */
  assert_int_equal(ar_intrinsics_calibrate(&v, 0, 720, &pinhole, &r), AR_EINVAL);      /* no image size */
  v.image[7] = NAN;
  assert_int_equal(ar_intrinsics_calibrate(&v, 1280, 720, &pinhole, &r), AR_EINVAL); /* a point not finite */
  ar_calib_views_free(&v);
  int *counts, views;
  double *values;
  assert_int_not_equal(ar_cv_read_point_views("/nonexistent/left.xml", 2, &values, &counts, &views), AR_OK);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(reproduces_opencv_fisheye_reference),
      cmocka_unit_test(recovers_synthetic_pinhole),
      cmocka_unit_test(refuses_unusable_views),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
