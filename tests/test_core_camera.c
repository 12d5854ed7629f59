/* Camera models against OpenCV's projectPoints and fisheye::projectPoints, round trips over the
 * whole image, Jacobians, and the bad cases. */
#include "test_util.h"

#include "arcore.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const ar_camera pinhole5 = {.model = AR_CAMERA_PINHOLE, .width = 640, .height = 480,
                                   .fx = 610, .fy = 612.5, .cx = 321.3, .cy = 238.7,
                                   .dist = {-0.11, 0.06, 0.0006, -0.0004, -0.01}};
static const ar_camera rational8 = {.model = AR_CAMERA_PINHOLE, .width = 1280, .height = 720,
                                    .fx = 900, .fy = 905, .cx = 640.5, .cy = 361.2,
                                    .dist = {0.2, -0.05, 0.0008, 0.0003, 0.01, 0.3, -0.02, 0.02}};
static const ar_camera fisheye = {.model = AR_CAMERA_FISHEYE, .width = 512, .height = 512,
                                  .fx = 150.0, .fy = 150.4, .cx = 255.6, .cy = 256.2,
                                  .dist = {0.015, -0.004, 0.0008, -0.0001}, .max_theta = 0.55 * M_PI};

/* Random points in front of the camera within a cone of the given half angle. */
static void random_points(ar_rng *rng, int n, double max_angle, double *pts) {
  for (int i = 0; i < n; i++) {
    double th = max_angle * sqrt(ar_rng_uniform(rng)), ph = 2 * M_PI * ar_rng_uniform(rng);
    double r = 0.2 + 5 * ar_rng_uniform(rng);
    pts[3 * i] = r * sin(th) * cos(ph), pts[3 * i + 1] = r * sin(th) * sin(ph), pts[3 * i + 2] = r * cos(th);
  }
}

static void compare_with_opencv(const ar_camera *cam, double max_angle) {
  enum { N = 2000 };
  double *pts = malloc(sizeof(double) * 3 * N), *cv = malloc(sizeof(double) * 2 * N);
  ar_rng rng;
  ar_rng_seed(&rng, 42);
  random_points(&rng, N, max_angle, pts);
  assert_int_equal(ar_cv_project_points(cam, pts, N, cv), AR_OK);
  double worst = 0;
  for (int i = 0; i < N; i++) {
    double px[2];
    assert_int_equal(ar_camera_project(cam, &pts[3 * i], px), AR_OK);
    for (int k = 0; k < 2; k++) {
      double rel = fabs(px[k] - cv[2 * i + k]) / fmax(1.0, fabs(cv[2 * i + k]));
      worst = fmax(worst, rel);
    }
  }
  print_message("worst relative difference from OpenCV: %.3g\n", worst);
  assert_true(worst <= 1e-12); /* docs/benchmarks.md: 1.5e-14 to 5.7e-14 measured; 1e-12 leaves libm room */
  free(pts);
  free(cv);
}

static void pinhole_matches_opencv(void **state) {
  (void)state;
  compare_with_opencv(&pinhole5, 30 * M_PI / 180);
}

static void rational_matches_opencv(void **state) {
  (void)state;
  compare_with_opencv(&rational8, 35 * M_PI / 180);
}

static void fisheye_matches_opencv(void **state) {
  (void)state;
  compare_with_opencv(&fisheye, 89 * M_PI / 180); /* OpenCV's atan(r) form holds for z > 0 */
}

/* project(unproject(p)) = p for every pixel where unproject succeeds; returns the count. */
static long round_trip_all_pixels(const ar_camera *cam, double *worst) {
  long ok = 0;
  *worst = 0;
  for (int y = 0; y < cam->height; y++)
    for (int x = 0; x < cam->width; x++) {
      double px[2] = {x, y}, ray[3], back[2];
      if (ar_camera_unproject(cam, px, ray) != AR_OK) continue;
      assert_in_range(fabs(sqrt(ray[0] * ray[0] + ray[1] * ray[1] + ray[2] * ray[2]) - 1) < 1e-12, 1, 1);
      assert_int_equal(ar_camera_project(cam, ray, back), AR_OK);
      *worst = fmax(*worst, hypot(back[0] - px[0], back[1] - px[1]));
      ok++;
    }
  return ok;
}

static void pinhole_round_trip_whole_image(void **state) {
  (void)state;
  const ar_camera *cams[] = {&pinhole5, &rational8};
  for (int c = 0; c < 2; c++) {
    double worst;
    long ok = round_trip_all_pixels(cams[c], &worst);
    print_message("pinhole %d: %ld of %d pixels, worst round trip %.3g px\n", c, ok,
                  cams[c]->width * cams[c]->height, worst);
    assert_int_equal(ok, (long)cams[c]->width * cams[c]->height);
    assert_true(worst <= 1e-6);
  }
}

static void fisheye_round_trip_whole_image(void **state) {
  (void)state;
  double worst;
  long ok = round_trip_all_pixels(&fisheye, &worst);
  /* Every pixel inside the circle of max_theta must unproject. */
  long inside = 0;
  for (int y = 0; y < fisheye.height; y++)
    for (int x = 0; x < fisheye.width; x++) {
      double dx = (x - fisheye.cx) / fisheye.fx, dy = (y - fisheye.cy) / fisheye.fy, t = fisheye.max_theta;
      double td = t * (1 + t * t * (0.015 + t * t * (-0.004 + t * t * (0.0008 - 0.0001 * t * t))));
      inside += hypot(dx, dy) < td * (1 - 1e-9);
    }
  print_message("fisheye: %ld pixels unproject (%ld inside max_theta), worst %.3g px\n", ok, inside, worst);
  assert_true(ok >= inside);
  assert_true(worst <= 1e-6);
}

static void fisheye_beyond_180_degrees(void **state) {
  (void)state;
  /* 95 degrees from the axis: behind the image plane, still in a 190 degree field of view. */
  double th = 95 * M_PI / 180, p[3] = {sin(th) * cos(0.7), sin(th) * sin(0.7), cos(th)}, px[2], ray[3];
  assert_int_equal(ar_camera_project(&fisheye, p, px), AR_OK);
  assert_int_equal(ar_camera_unproject(&fisheye, px, ray), AR_OK);
  for (int i = 0; i < 3; i++) assert_true(fabs(ray[i] - p[i]) < 1e-9);
  double behind[3] = {0.1, 0, -1}; /* 174 degrees: beyond max_theta */
  assert_int_equal(ar_camera_project(&fisheye, behind, px), AR_EDOMAIN);
}

static void jacobian_matches_finite_differences(void **state) {
  (void)state;
  const ar_camera *cams[] = {&pinhole5, &rational8, &fisheye};
  double pts[3][3] = {{0.3, -0.2, 1.5}, {-0.5, 0.25, 1.2}, {0.9, 0.4, 0.3}};
  for (int c = 0; c < 3; c++) {
    double px[2], J[6];
    assert_int_equal(ar_camera_project_jacobian(cams[c], pts[c], px, J), AR_OK);
    for (int k = 0; k < 3; k++) {
      double h = 1e-6, p1[3], p2[3], a[2], b[2];
      for (int i = 0; i < 3; i++) p1[i] = p2[i] = pts[c][i];
      p1[k] += h, p2[k] -= h;
      ar_camera_project(cams[c], p1, a);
      ar_camera_project(cams[c], p2, b);
      for (int r = 0; r < 2; r++) {
        double fd = (a[r] - b[r]) / (2 * h);
        assert_true(fabs(fd - J[3 * r + k]) <= 1e-5 * fmax(1, fabs(fd)));
      }
    }
  }
}

static void invalid_cameras_are_rejected(void **state) {
  (void)state;
  ar_log_set_level(AR_LOG_SILENT);
  ar_camera c = pinhole5;
  c.fx = 0;
  assert_int_equal(ar_camera_validate(&c), AR_EINVAL);
  c = pinhole5;
  c.fy = NAN;
  assert_int_equal(ar_camera_validate(&c), AR_EINVAL);
  c = pinhole5;
  c.dist[1] = INFINITY;
  assert_int_equal(ar_camera_validate(&c), AR_EINVAL);
  c = pinhole5;
  c.width = 0;
  assert_int_equal(ar_camera_validate(&c), AR_EINVAL);
  c = fisheye;
  c.dist[0] = -0.5; /* theta_d folds back before max_theta */
  assert_int_equal(ar_camera_validate(&c), AR_EDOMAIN);
  assert_int_equal(ar_camera_validate(&pinhole5), AR_OK);
  assert_int_equal(ar_camera_validate(&fisheye), AR_OK);
  ar_log_set_level(AR_LOG_WARN);
}

static void unproject_says_when_it_cannot(void **state) {
  (void)state;
  ar_camera c = pinhole5;
  c.dist[0] = -0.6, c.dist[1] = 0, c.dist[4] = 0; /* radial distortion folds at r^2 = 0.56 */
  double far[2] = {c.cx + 2.0 * c.fx, c.cy + 2.0 * c.fy}, ray[3] = {1, 1, 1};
  int rc = ar_camera_unproject(&c, far, ray);
  assert_true(rc == AR_ENOCONVERGE || rc == AR_EDOMAIN);
  assert_true(ray[0] == 0 && ray[1] == 0 && ray[2] == 0);
  double nan_px[2] = {NAN, 3};
  assert_int_equal(ar_camera_unproject(&pinhole5, nan_px, ray), AR_EDOMAIN);
  double behind[3] = {0, 0, -1}, px[2];
  assert_int_equal(ar_camera_project(&pinhole5, behind, px), AR_EDOMAIN);
}

static void camera_file_round_trip(void **state) {
  (void)state;
  char dir[256], path[300];
  tu_make_temp_dir(dir, sizeof dir, "camfile");
  const ar_camera *cams[] = {&pinhole5, &rational8, &fisheye};
  for (int c = 0; c < 3; c++) {
    snprintf(path, sizeof path, "%s/cam%d.yaml", dir, c);
    assert_int_equal(ar_cv_write_camera(path, cams[c], 0.25), AR_OK);
    ar_camera back;
    assert_int_equal(ar_cv_read_camera(path, &back), AR_OK);
    assert_int_equal(back.model, cams[c]->model);
    assert_int_equal(back.width, cams[c]->width);
    assert_true(back.fx == cams[c]->fx && back.cy == cams[c]->cy);
    for (int k = 0; k < 8; k++) assert_true(back.dist[k] == cams[c]->dist[k]);
  }
  ar_log_set_level(AR_LOG_SILENT);
  snprintf(path, sizeof path, "%s/empty.yaml", dir);
  tu_write_file(path, "", 0);
  ar_camera back;
  assert_int_not_equal(ar_cv_read_camera(path, &back), AR_OK);
  snprintf(path, sizeof path, "%s/nofx.yaml", dir);
  const char *bad = "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n"
                    "   rows: 3\n   cols: 3\n   dt: d\n   data: [ 0., 0., 320., 0., 600., 240., 0., 0., 1. ]\n"
                    "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n"
                    "   data: [ 0., 0., 0., 0., 0. ]\n";
  tu_write_file(path, bad, strlen(bad));
  assert_int_equal(ar_cv_read_camera(path, &back), AR_EFORMAT); /* fx = 0 */
  ar_log_set_level(AR_LOG_WARN);
  tu_remove_tree(dir);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(pinhole_matches_opencv),
      cmocka_unit_test(rational_matches_opencv),
      cmocka_unit_test(fisheye_matches_opencv),
      cmocka_unit_test(pinhole_round_trip_whole_image),
      cmocka_unit_test(fisheye_round_trip_whole_image),
      cmocka_unit_test(fisheye_beyond_180_degrees),
      cmocka_unit_test(jacobian_matches_finite_differences),
      cmocka_unit_test(invalid_cameras_are_rejected),
      cmocka_unit_test(unproject_says_when_it_cannot),
      cmocka_unit_test(camera_file_round_trip),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
