/* Cube maps and glossy maps: exact texel solid angles, SH from cube maps, normalised Phong lobes,
 * prefiltered levels against brute-force convolution, and probe-to-lat-long resampling. */
#include "test_util.h"

#include "arlighting.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void smooth(const double d[3], double rgb[3]) {
  rgb[0] = 1 + 0.5 * d[0] + 0.3 * d[2] * d[2] - 0.2 * d[0] * d[1] + 0.4 * exp(8 * (d[2] - 1));
  rgb[1] = 0.7 + 0.2 * d[1] + 0.1 * d[2];
  rgb[2] = 0.4 + 0.3 * d[0] * d[2];
}

static void latlong(ar_image *img, int w, int h) {
  assert_int_equal(ar_image_alloc(img, AR_PIX_RGBF, w, h), AR_OK);
  for (int v = 0; v < h; v++)
    for (int u = 0; u < w; u++) {
      double d[3], rgb[3];
      ar_latlong_direction(w, h, u, v, d);
      smooth(d, rgb);
      float *px = ar_image_at(img, u, v);
      for (int c = 0; c < 3; c++) px[c] = (float)rgb[c];
    }
}

static void cube_texels_tile_the_sphere(void **state) {
  (void)state;
  for (int size = 1; size <= 64; size *= 4) {
    double sum = 0;
    for (int f = 0; f < 6; f++)
      for (int v = 0; v < size; v++)
        for (int u = 0; u < size; u++) sum += ar_cubemap_texel_solid_angle(size, u, v);
    assert_true(fabs(sum - 4 * M_PI) < 1e-9);
  }
  double d[3];
  ar_cubemap_direction(8, 4, 3.5, 3.5, d); /* the centre of the +z face */
  assert_true(fabs(d[2] - 1) < 1e-12);
  ar_cubemap_direction(8, 0, 3.5, 3.5, d);
  assert_true(fabs(d[0] - 1) < 1e-12);
}

/* Sampling inverts the texel directions: a map holding each texel's own direction gives back any
 * direction within the bilinear interpolation's error (a texel across, 2 / size). */
static void sampling_finds_the_texel_of_a_direction(void **state) {
  (void)state;
  ar_cubemap c;
  int size = 32;
  assert_int_equal(ar_cubemap_alloc(&c, size), AR_OK);
  for (int f = 0; f < 6; f++)
    for (int v = 0; v < size; v++)
      for (int u = 0; u < size; u++) {
        double d[3];
        ar_cubemap_direction(size, f, u, v, d);
        float *p = ar_image_at(&c.faces[f], u, v);
        for (int k = 0; k < 3; k++) p[k] = (float)d[k];
      }
  double worst = 0;
  ar_rng rng;
  ar_rng_seed(&rng, 4);
  for (int i = 0; i < 20000; i++) {
    double d[3] = {ar_rng_normal(&rng), ar_rng_normal(&rng), ar_rng_normal(&rng)}, s[3];
    double n = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    for (int k = 0; k < 3; k++) d[k] /= n;
    ar_cubemap_sample(&c, d, s);
    for (int k = 0; k < 3; k++) worst = fmax(worst, fabs(s[k] - d[k]));
  }
  print_message("cube map sampling: worst component error %.4f (2 / size = %.4f)\n", worst, 2.0 / size);
  assert_true(worst < 2.0 / size);
  ar_cubemap_free(&c);
}

static void sh_from_a_cube_map_equals_lat_long(void **state) {
  (void)state;
  ar_cubemap c;
  assert_int_equal(ar_cubemap_alloc(&c, 128), AR_OK);
  for (int f = 0; f < 6; f++)
    for (int v = 0; v < 128; v++)
      for (int u = 0; u < 128; u++) {
        double d[3], rgb[3];
        ar_cubemap_direction(128, f, u, v, d);
        smooth(d, rgb);
        float *px = ar_image_at(&c.faces[f], u, v);
        for (int k = 0; k < 3; k++) px[k] = (float)rgb[k];
      }
  ar_image ll;
  latlong(&ll, 1024, 512);
  ar_sh a, b;
  assert_int_equal(ar_sh_project_cubemap(&c, 4, &a, NULL), AR_OK);
  assert_int_equal(ar_sh_project_latlong(&ll, 4, &b, NULL), AR_OK);
  for (int i = 0; i < 25; i++)
    for (int k = 0; k < 3; k++) assert_true(fabs(a.c[i][k] - b.c[i][k]) < 2e-4 * b.c[0][0]);
  ar_cubemap_free(&c);
  ar_image_free(&ll);
}

static void phong_lobes_are_normalised(void **state) {
  (void)state;
  double ns[] = {1, 4, 16, 64, 256};
  for (int i = 0; i < 5; i++) {
    assert_true(fabs(ar_phong_band(ns[i], 0) - 1) < 1e-6);
    assert_true(fabs(ar_phong_band(ns[i], 1) - (ns[i] + 1) / (ns[i] + 2)) < 1e-6); /* (n+1) int t^(n+1) */
  }
}

/* Brute-force Phong convolution of smooth() at direction r. */
static double brute(double n, const double r[3]) {
  enum { W = 1024, H = 512 };
  double sum = 0;
  for (int v = 0; v < H; v++)
    for (int u = 0; u < W; u++) {
      double d[3], rgb[3];
      ar_latlong_direction(W, H, u, v, d);
      double c = d[0] * r[0] + d[1] * r[1] + d[2] * r[2];
      if (c <= 0) continue;
      smooth(d, rgb);
      sum += rgb[0] * (n + 1) / (2 * M_PI) * pow(c, n) * ar_latlong_texel_solid_angle(W, H, v);
    }
  return sum;
}

static void levels_match_brute_force(void **state) {
  (void)state;
  ar_image src;
  latlong(&src, 512, 256);
  ar_sh sh8;
  ar_sh_project_latlong(&src, 8, &sh8, NULL);
  ar_glossy *g;
  assert_int_equal(ar_glossy_create(&g, NULL), AR_OK);
  double ms[AR_GLOSSY_MAX_LEVELS];
  assert_int_equal(ar_glossy_update(g, &src, &sh8, ms), AR_OK);
  for (int k = 0; k < ar_glossy_levels(g); k++) {
    double n;
    const ar_cubemap *c = ar_glossy_level(g, k, &n);
    double worst = 0;
    int faces[3] = {0, 2, 4};
    for (int f = 0; f < 3; f++) {
      double r[3];
      int u = c->size / 3, v = c->size / 2;
      ar_cubemap_direction(c->size, faces[f], u, v, r);
      double want = brute(n, r), got = ((const float *)ar_image_at(&c->faces[faces[f]], u, v))[0];
      worst = fmax(worst, fabs(got / want - 1));
    }
    print_message("level %d (n = %g, %dx%d): worst %.2f %% from brute force, %.3f ms\n", k, n, c->size, c->size,
                  100 * worst, ms[k]);
    assert_true(worst < (n <= 8 ? 0.005 : 0.02));
  }
  ar_glossy_destroy(g);
  ar_image_free(&src);
}

static void constant_environment_stays_constant(void **state) {
  (void)state;
  ar_image src;
  assert_int_equal(ar_image_alloc(&src, AR_PIX_RGBF, 512, 256), AR_OK);
  for (int v = 0; v < 256; v++)
    for (int u = 0; u < 512; u++) ((float *)ar_image_at(&src, u, v))[1] = 3.0f;
  ar_sh sh8;
  ar_sh_project_latlong(&src, 8, &sh8, NULL);
  ar_glossy *g;
  assert_int_equal(ar_glossy_create(&g, NULL), AR_OK);
  assert_int_equal(ar_glossy_update(g, &src, &sh8, NULL), AR_OK);
  for (int k = 0; k < ar_glossy_levels(g); k++) {
    const ar_cubemap *c = ar_glossy_level(g, k, NULL);
    for (int f = 0; f < 6; f++)
      for (int v = 0; v < c->size; v++)
        for (int u = 0; u < c->size; u++) assert_true(fabs(((const float *)ar_image_at(&c->faces[f], u, v))[1] - 3.0) < 3e-3);
  }
  ar_glossy_destroy(g);
  ar_image_free(&src);
}

static void probe_resampled_to_lat_long(void **state) {
  (void)state;
  ar_camera cam = {.model = AR_CAMERA_FISHEYE, .width = 512, .height = 512, .fx = 150, .fy = 150.4,
                   .cx = 255.6, .cy = 256.2, .dist = {0.015, -0.004, 0.0008, -0.0001}, .max_theta = 0.55 * M_PI};
  ar_image probe, ll;
  assert_int_equal(ar_image_alloc(&probe, AR_PIX_RGBF, 512, 512), AR_OK);
  for (int y = 0; y < 512; y++)
    for (int x = 0; x < 512; x++) {
      double px[2] = {x, y}, d[3], rgb[3] = {0};
      if (ar_camera_unproject(&cam, px, d) == AR_OK) smooth(d, rgb);
      float *p = ar_image_at(&probe, x, y);
      for (int c = 0; c < 3; c++) p[c] = (float)rgb[c];
    }
  assert_int_equal(ar_image_alloc(&ll, AR_PIX_RGBF, 256, 128), AR_OK);
  double fill[3] = {-1, -1, -1};
  assert_int_equal(ar_probe_to_latlong(&cam, NULL, &probe, fill, &ll), AR_OK);
  double worst = 0;
  int seen = 0;
  for (int v = 0; v < 128; v++)
    for (int u = 0; u < 256; u++) {
      const float *p = ar_image_at(&ll, u, v);
      double d[3], rgb[3];
      ar_latlong_direction(256, 128, u, v, d);
      if (d[2] < cos(0.55 * M_PI) - 0.02) assert_true(p[0] == -1); /* beyond the probe's 198 degrees: the fill */
      if (d[2] < 0.05 || p[0] < 0) continue;
      smooth(d, rgb);
      worst = fmax(worst, fabs(p[0] / rgb[0] - 1));
      seen++;
    }
  print_message("%d lat-long texels seen, worst %.3f %%\n", seen, 100 * worst);
  assert_true(seen > 256 * 64 * 0.9);
  assert_true(worst < 0.01);
  ar_image_free(&probe);
  ar_image_free(&ll);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(cube_texels_tile_the_sphere),
      cmocka_unit_test(sampling_finds_the_texel_of_a_direction),
      cmocka_unit_test(sh_from_a_cube_map_equals_lat_long),
      cmocka_unit_test(phong_lobes_are_normalised),
      cmocka_unit_test(levels_match_brute_force),
      cmocka_unit_test(constant_environment_stays_constant),
      cmocka_unit_test(probe_resampled_to_lat_long),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
