/* Calibration files: OpenCV, ROS camera_info and Kalibr camchain, round trips that keep every value
 * exactly, what Kalibr cannot hold refused, and bad files rejected with the key's name. */
#include "test_util.h"

#include "arcalib.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static char *const dir = tu_scratch; /* this file's scratch directory */

static const ar_camera radtan4 = {.model = AR_CAMERA_PINHOLE, .width = 752, .height = 480, .fx = 458.654, .fy = 457.296,
                                  .cx = 367.215, .cy = 248.375, .dist = {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05}};
static const ar_camera plumb5 = {.model = AR_CAMERA_PINHOLE, .width = 640, .height = 480, .fx = 610.0 / 3, .fy = 612.5,
                                 .cx = 321.3, .cy = 238.7, .dist = {-0.11, 0.06, 0.0006, -0.0004, -0.01 / 7}};
static const ar_camera rational8 = {.model = AR_CAMERA_PINHOLE, .width = 1280, .height = 720, .fx = 900, .fy = 905,
                                    .cx = 640.5, .cy = 361.2, .dist = {0.2, -0.05, 0.0008, 0.0003, 0.01, 0.3, -0.02, 0.02}};
static const ar_camera fisheye = {.model = AR_CAMERA_FISHEYE, .width = 1024, .height = 1024, .fx = 381.956, .fy = 381.946,
                                  .cx = 509.864, .cy = 513.794, .dist = {0.0034824, 0.00071503, -0.0020532, 0.00020294}};

static void same(const ar_camera *a, const ar_camera *b) {
  assert_int_equal(a->model, b->model);
  assert_int_equal(a->width, b->width);
  assert_int_equal(a->height, b->height);
  assert_true(fabs(a->fx - b->fx) <= 1e-12 * fabs(a->fx) && fabs(a->fy - b->fy) <= 1e-12 * fabs(a->fy));
  assert_true(fabs(a->cx - b->cx) <= 1e-12 * fabs(a->cx) && fabs(a->cy - b->cy) <= 1e-12 * fabs(a->cy));
  for (int i = 0; i < 8; i++) assert_true(fabs(a->dist[i] - b->dist[i]) <= 1e-12 * fabs(a->dist[i]));
}

/* Through every format the camera can be written in, and back: exactly the same values. */
static void round_trips_keep_every_value(void **state) {
  (void)state;
  const ar_camera *cams[] = {&radtan4, &plumb5, &rational8, &fisheye};
  const ar_calib_format formats[] = {AR_CALIB_OPENCV, AR_CALIB_ROS, AR_CALIB_KALIBR};
  for (int c = 0; c < 4; c++) {
    ar_camera cur = *cams[c];
    for (int round = 0; round < 2; round++)
      for (int f = 0; f < 3; f++) {
        bool kalibr_cannot = formats[f] == AR_CALIB_KALIBR && (c == 1 || c == 2);
        char path[700];
        snprintf(path, sizeof path, "%s/cam%d_%d.yaml", dir, c, f);
        ar_log_set_level(AR_LOG_SILENT);
        int rc = ar_calib_write(path, formats[f], &cur);
        ar_log_set_level(AR_LOG_WARN);
        if (kalibr_cannot) {
          assert_int_equal(rc, AR_EDOMAIN); /* refused, not truncated */
          continue;
        }
        assert_int_equal(rc, AR_OK);
        ar_camera back;
        ar_calib_format seen;
        assert_int_equal(ar_calib_read(path, &back, &seen), AR_OK);
        assert_int_equal(seen, formats[f]);
        same(cams[c], &back);
        cur = back;
      }
  }
}

static void opencv_reads_our_files(void **state) {
  (void)state;
  char path[700];
  snprintf(path, sizeof path, "%s/cv.yaml", dir);
  assert_int_equal(ar_calib_write(path, AR_CALIB_OPENCV, &plumb5), AR_OK);
  ar_camera back;
  assert_int_equal(ar_cv_read_camera(path, &back), AR_OK); /* cv::FileStorage itself */
  same(&plumb5, &back);
}

typedef struct captured {
  char last[512];
} captured;

static void capture(enum ar_log_level level, const char *msg, void *user) {
  (void)level;
  snprintf(((captured *)user)->last, sizeof ((captured *)user)->last, "%s", msg);
}

static int read_text(const char *text, captured *c) {
  char path[700];
  snprintf(path, sizeof path, "%s/bad.yaml", dir);
  tu_write_file(path, text, strlen(text));
  ar_camera cam;
  ar_log_set_hook(capture, c);
  int rc = ar_calib_read(path, &cam, NULL);
  ar_log_set_hook(NULL, NULL);
  return rc;
}

static void bad_files_name_the_key(void **state) {
  (void)state;
  captured c = {0};
  assert_int_equal(read_text("image_width: 640\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 2, 0, 1, 2, 0, 0, 1]\n"
                             "distortion_coefficients:\n  data: [0, 0, 0, 0, 0]\n", &c), AR_EFORMAT);
  assert_non_null(strstr(c.last, "image_height"));
  assert_int_equal(read_text("image_width: 640\nimage_height: 480\ncamera_matrix:\n  data: [1, 0, 2, 0, 1, 2]\n"
                             "distortion_coefficients:\n  data: [0, 0, 0, 0, 0]\n", &c), AR_EFORMAT);
  assert_non_null(strstr(c.last, "9 values"));
  assert_int_equal(read_text("image_width: 640\nimage_height: 480\ncamera_matrix:\n  data: [.nan, 0, 2, 0, 1, 2, 0, 0, 1]\n"
                             "distortion_coefficients:\n  data: [0, 0, 0, 0, 0]\n", &c), AR_EFORMAT);
  assert_non_null(strstr(c.last, "camera_matrix"));
  assert_int_equal(read_text("image_width: 640\nimage_height: 480\ncamera_matrix:\n  data: [0, 0, 2, 0, 1, 2, 0, 0, 1]\n"
                             "distortion_coefficients:\n  data: [0, 0, 0, 0, 0]\n", &c), AR_EFORMAT); /* fx = 0 */
  assert_int_equal(read_text("cam0:\n  camera_model: pinhole\n  intrinsics: [1, 2, 3]\n  distortion_model: radtan\n"
                             "  distortion_coeffs: [0, 0, 0, 0]\n  resolution: [640, 480]\n", &c), AR_EFORMAT);
  assert_non_null(strstr(c.last, "intrinsics"));
  assert_int_equal(read_text("", &c), AR_EFORMAT);
  assert_int_equal(read_text("just: text\n", &c), AR_EFORMAT);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(round_trips_keep_every_value),
      cmocka_unit_test(opencv_reads_our_files),
      cmocka_unit_test(bad_files_name_the_key),
  };
  return cmocka_run_group_tests(tests, tu_scratch_setup, tu_scratch_teardown);
}
