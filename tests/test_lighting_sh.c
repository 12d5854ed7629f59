/* Spherical harmonics, hard cases first: a constant environment (the pi error), a single texel,
 * rotations, bad texels, the published irradiance formula, deringing under a sun, fisheye solid
 * angles, and the fill of what an upward probe does not see. */
#include "test_util.h"

#include "arlighting.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void (*env_fn)(const double d[3], double rgb[3]);

static void latlong(ar_image *img, int w, int h, env_fn f) {
  assert_int_equal(ar_image_alloc(img, AR_PIX_RGBF, w, h), AR_OK);
  for (int v = 0; v < h; v++)
    for (int u = 0; u < w; u++) {
      double d[3], rgb[3];
      ar_latlong_direction(w, h, u, v, d);
      f(d, rgb);
      float *px = ar_image_at(img, u, v);
      for (int c = 0; c < 3; c++) px[c] = (float)rgb[c];
    }
}

static void constant(const double d[3], double rgb[3]) {
  (void)d;
  rgb[0] = 2.5, rgb[1] = 1.0, rgb[2] = 0.25;
}

static void smooth(const double d[3], double rgb[3]) {
  rgb[0] = 1 + 0.5 * d[0] + 0.3 * d[2] * d[2] - 0.2 * d[0] * d[1];
  rgb[1] = 0.7 + 0.2 * d[1] + 0.1 * d[2];
  rgb[2] = 0.4 + 0.3 * d[0] * d[2];
}

/* The midpoint rule on the lat-long grid integrates band l to about l^2 (pi / H)^2 / 24. */
static void constant_gives_only_L00(void **state) {
  (void)state;
  for (int order = 2; order <= 8; order += 6) {
    ar_image env;
    int h = order == 2 ? 128 : 512;
    latlong(&env, 2 * h, h, constant);
    double tolerance = order == 2 ? 1e-4 : 5e-4;
    ar_sh sh;
    assert_int_equal(ar_sh_project_latlong(&env, order, &sh, NULL), AR_OK);
    double want[3] = {2.5, 1.0, 0.25};
    for (int c = 0; c < 3; c++) {
      assert_true(fabs(sh.c[0][c] - want[c] * sqrt(4 * M_PI)) < 1e-6 * want[c]);
      for (int i = 1; i < ar_sh_count(order); i++) assert_true(fabs(sh.c[i][c]) < tolerance * sh.c[0][c]);
    }
    double E[3], up[3] = {0, 0, 1};
    ar_sh_irradiance_any(&sh, up, E);
    assert_true(fabs(E[0] - M_PI * 2.5) < 1e-3); /* E = pi L: the pi is not lost */
    ar_image_free(&env);
  }
}

static void single_texel_gives_the_basis(void **state) {
  (void)state;
  ar_image env;
  assert_int_equal(ar_image_alloc(&env, AR_PIX_RGBF, 64, 32), AR_OK);
  int u = 13, v = 9;
  float *px = ar_image_at(&env, u, v);
  px[0] = 100, px[1] = 50, px[2] = 1;
  ar_sh sh;
  assert_int_equal(ar_sh_project_latlong(&env, 4, &sh, NULL), AR_OK);
  double d[3], basis[AR_SH_MAX_COEFFS], omega = ar_latlong_texel_solid_angle(64, 32, v);
  ar_latlong_direction(64, 32, u, v, d);
  ar_sh_eval(4, d, basis);
  for (int i = 0; i < 25; i++) assert_true(fabs(sh.c[i][0] - basis[i] * 100 * omega) < 1e-12);
  /* R&H's order-2 constants */
  assert_true(fabs(basis[0] - 0.282095) < 1e-6 && fabs(basis[3] - 0.488603 * d[0]) < 1e-6);
  assert_true(fabs(basis[4] - 1.092548 * d[0] * d[1]) < 1e-6 && fabs(basis[6] - 0.315392 * (3 * d[2] * d[2] - 1)) < 1e-6);
  assert_true(fabs(basis[8] - 0.546274 * (d[0] * d[0] - d[1] * d[1])) < 1e-6);
  ar_image_free(&env);
}

static void basis_is_orthonormal(void **state) {
  (void)state;
  enum { W = 512, H = 256 };
  int n = ar_sh_count(8);
  double gram[81][81] = {{0}}, basis[AR_SH_MAX_COEFFS];
  for (int v = 0; v < H; v++)
    for (int u = 0; u < W; u++) {
      double d[3], w = ar_latlong_texel_solid_angle(W, H, v);
      ar_latlong_direction(W, H, u, v, d);
      ar_sh_eval(8, d, basis);
      for (int i = 0; i < n; i++)
        for (int j = 0; j <= i; j++) gram[i][j] += basis[i] * basis[j] * w;
    }
  for (int i = 0; i < n; i++)
    for (int j = 0; j <= i; j++) assert_true(fabs(gram[i][j] - (i == j)) < 2e-3);
}

static double rotation_test(const double R[9], int order) {
  /* f'(d) = f(R^T d), projected directly, against the rotated coefficients of f. */
  ar_image env, rotated;
  latlong(&env, 512, 256, smooth);
  assert_int_equal(ar_image_alloc(&rotated, AR_PIX_RGBF, 512, 256), AR_OK);
  for (int v = 0; v < 256; v++)
    for (int u = 0; u < 512; u++) {
      double d[3], back[3], rgb[3];
      ar_latlong_direction(512, 256, u, v, d);
      for (int i = 0; i < 3; i++) back[i] = R[i] * d[0] + R[3 + i] * d[1] + R[6 + i] * d[2];
      smooth(back, rgb);
      float *px = ar_image_at(&rotated, u, v);
      for (int c = 0; c < 3; c++) px[c] = (float)rgb[c];
    }
  ar_sh a, b, r;
  ar_sh_project_latlong(&env, order, &a, NULL);
  ar_sh_project_latlong(&rotated, order, &b, NULL);
  assert_int_equal(ar_sh_rotate(&a, R, &r), AR_OK);
  double worst = 0;
  for (int i = 0; i < ar_sh_count(order); i++)
    for (int c = 0; c < 3; c++) worst = fmax(worst, fabs(r.c[i][c] - b.c[i][c]));
  ar_image_free(&env);
  ar_image_free(&rotated);
  return worst / a.c[0][0];
}

static void rotating_the_environment_rotates_the_coefficients(void **state) {
  (void)state;
  double rv[3] = {0.4, -0.9, 1.3};
  ar_pose T;
  ar_pose_from_rvec(&T, rv, NULL);
  for (int order = 2; order <= 4; order += 2) {
    double err = rotation_test(T.R, order);
    print_message("order %d: worst coefficient difference %.2g of L00\n", order, err);
    assert_true(err < 1e-4);
  }
  ar_sh a = {.order = 2}, b, c;
  for (int i = 0; i < 9; i++) a.c[i][0] = i + 1;
  ar_sh_rotate(&a, T.R, &b);
  ar_pose Ti;
  ar_pose_inverse(&Ti, &T);
  ar_sh_rotate(&b, Ti.R, &c);
  for (int i = 0; i < 9; i++) assert_true(fabs(c.c[i][0] - a.c[i][0]) < 1e-10);
  double band1_before = a.c[1][0] * a.c[1][0] + a.c[2][0] * a.c[2][0] + a.c[3][0] * a.c[3][0];
  double band1_after = b.c[1][0] * b.c[1][0] + b.c[2][0] * b.c[2][0] + b.c[3][0] * b.c[3][0];
  assert_true(fabs(band1_before - band1_after) < 1e-10); /* energy per band is invariant */
}

static void bad_texels_are_skipped_and_counted(void **state) {
  (void)state;
  ar_image env;
  latlong(&env, 64, 32, constant);
  ((float *)ar_image_at(&env, 3, 4))[0] = NAN;
  ((float *)ar_image_at(&env, 5, 6))[1] = INFINITY;
  ((float *)ar_image_at(&env, 7, 8))[2] = -1;
  ar_sh sh;
  long skipped;
  assert_int_equal(ar_sh_project_latlong(&env, 2, &sh, &skipped), AR_OK);
  assert_int_equal(skipped, 3);
  for (int i = 0; i < 9; i++)
    for (int c = 0; c < 3; c++) assert_true(isfinite(sh.c[i][c]));
  ar_image_free(&env);
}

static void cosine_band_factors(void **state) {
  (void)state;
  assert_true(fabs(ar_sh_cosine_band(0) - M_PI) < 1e-15);
  assert_true(fabs(ar_sh_cosine_band(1) - 2 * M_PI / 3) < 1e-15);
  assert_true(fabs(ar_sh_cosine_band(2) - M_PI / 4) < 1e-15);
  assert_true(ar_sh_cosine_band(3) == 0);
  assert_true(fabs(ar_sh_cosine_band(4) + M_PI / 24) < 1e-15);
}

/* R&H's Eq. 13 with the published c1..c5 equals sum A_l L_lm Y_lm for every published probe. */
static void published_irradiance_formula(void **state) {
  (void)state;
  const char *data = tu_shared_data();
  if (!data) tu_skip("../shared/data is absent");
  char path[700];
  snprintf(path, sizeof path, "%s/sh_irradiance_ramamoorthi2001/sh9_coefficients_RH2001.csv", data);
  FILE *f = fopen(path, "r");
  assert_non_null(f);
  char line[256], probe[64], coef[16], last[64] = "";
  ar_sh sh = {.order = 2};
  int row = 0, probes = 0;
  ar_rng rng;
  ar_rng_seed(&rng, 3);
  double worst = 0;
  while (fgets(line, sizeof line, f)) {
    double r, g, b;
    if (line[0] == '#' || sscanf(line, "%63[^,],%15[^,],%lf,%lf,%lf", probe, coef, &r, &g, &b) != 5) continue;
    if (strcmp(probe, last) != 0) row = 0, snprintf(last, sizeof last, "%s", probe);
    sh.c[row][0] = r, sh.c[row][1] = g, sh.c[row][2] = b;
    if (++row < 9) continue;
    probes++;
    for (int k = 0; k < 1000; k++) {
      double n[3] = {ar_rng_normal(&rng), ar_rng_normal(&rng), ar_rng_normal(&rng)};
      double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]), e13[3], bands[3];
      for (int i = 0; i < 3; i++) n[i] /= len;
      ar_sh_irradiance(&sh, n, e13);
      ar_sh_irradiance_any(&sh, n, bands);
      for (int c = 0; c < 3; c++) worst = fmax(worst, fabs(e13[c] - bands[c]));
    }
  }
  fclose(f);
  print_message("%d probes, worst difference %.2g\n", probes, worst);
  assert_int_equal(probes, 10);
  assert_true(worst < 2e-6); /* c1..c5 are published to 6 digits */
}

/* A sun 1e5 times the mean: without deringing order-2 irradiance goes negative; with the window
 * it never does. */
static void deringing_keeps_irradiance_non_negative(void **state) {
  (void)state;
  ar_image env;
  latlong(&env, 256, 128, constant);
  float *sun = ar_image_at(&env, 40, 30);
  for (int c = 0; c < 3; c++) sun[c] = 1e5f * 2.5f * 256 * 128 / 400;
  for (int order = 2; order <= 6; order++) {
    ar_sh sh;
    ar_sh_project_latlong(&env, order, &sh, NULL);
    double w[AR_SH_MAX_ORDER + 1];
    assert_int_equal(ar_sh_dering_window(order, w), AR_OK);
    ar_sh windowed = sh;
    ar_sh_apply_window(&windowed, w);
    double raw_min = INFINITY, min = INFINITY, max = 0;
    ar_rng rng;
    ar_rng_seed(&rng, 5);
    for (int k = 0; k < 4000; k++) {
      double n[3] = {ar_rng_normal(&rng), ar_rng_normal(&rng), ar_rng_normal(&rng)}, E[3], Er[3];
      double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
      for (int i = 0; i < 3; i++) n[i] /= len;
      ar_sh_irradiance_any(&windowed, n, E);
      ar_sh_irradiance_any(&sh, n, Er);
      min = fmin(min, E[0]), max = fmax(max, E[0]), raw_min = fmin(raw_min, Er[0]);
    }
    print_message("order %d: window w1 %.3f, min E / max E %.2g (raw %.2g)\n", order, w[1], min / max, raw_min / max);
    assert_true(min >= -1e-9 * max);
    if (order == 2) assert_true(raw_min < 0); /* the ringing the window removes */
  }
  ar_image_free(&env);
}

static const ar_camera probe_cam = {.model = AR_CAMERA_FISHEYE, .width = 512, .height = 512,
                                    .fx = 150.0, .fy = 150.4, .cx = 255.6, .cy = 256.2,
                                    .dist = {0.015, -0.004, 0.0008, -0.0001}, .max_theta = 0.55 * M_PI};

static void fisheye_solid_angles_sum_to_the_covered_cap(void **state) {
  (void)state;
  double caps[] = {M_PI / 2, 95 * M_PI / 180, M_PI / 3};
  for (int i = 0; i < 3; i++) {
    ar_probe_map *m;
    ar_probe_map_desc d = {.camera = &probe_cam, .max_theta = caps[i]};
    assert_int_equal(ar_probe_map_create(&m, &d), AR_OK);
    double want = 2 * M_PI * (1 - cos(caps[i])), got = ar_probe_map_coverage(m);
    print_message("cap %.1f deg: %.8f sr, want %.8f (relative %.2g)\n", caps[i] * 180 / M_PI, got, want, got / want - 1);
    assert_true(fabs(got / want - 1) < 1e-4);
    ar_probe_map_destroy(m);
  }
}

/* A probe image of an environment, through the map's own directions. */
static void probe_image(ar_probe_map *m, env_fn f, ar_image *img) {
  assert_int_equal(ar_image_alloc(img, AR_PIX_RGBF, 512, 512), AR_OK);
  for (int y = 0; y < 512; y++)
    for (int x = 0; x < 512; x++) {
      float dir[3];
      double d[3], rgb[3] = {0};
      if (ar_probe_map_pixel(m, x, y, dir) > 0) {
        for (int i = 0; i < 3; i++) d[i] = dir[i];
        f(d, rgb);
      }
      float *px = ar_image_at(img, x, y);
      for (int c = 0; c < 3; c++) px[c] = (float)rgb[c];
    }
}

static void sky_over_ground(const double d[3], double rgb[3]) {
  for (int c = 0; c < 3; c++) rgb[c] = d[2] >= 0 ? 1.0 : 0.4 * 1.0; /* ground = albedo 0.4 x E / pi, E = pi */
}

/* An upward probe sees the sky; the fill puts the ground back: side-facing normals then get the
 * ground's light, as from the whole environment. */
static void fill_restores_side_facing_irradiance(void **state) {
  (void)state;
  ar_probe_map *m;
  ar_probe_map_desc d = {.camera = &probe_cam, .max_theta = M_PI / 2, .cell = 4};
  assert_int_equal(ar_probe_map_create(&m, &d), AR_OK);
  ar_image img, env;
  probe_image(m, sky_over_ground, &img);
  latlong(&env, 512, 256, sky_over_ground);
  ar_sh truth, none, ground, constant_fill;
  ar_sh_project_latlong(&env, 2, &truth, NULL);
  assert_int_equal(ar_probe_project(m, &img, 2, NULL, &none, NULL), AR_OK);
  ar_sh_fill g = {.kind = AR_FILL_GROUND, .albedo = {0.4, 0.4, 0.4}};
  assert_int_equal(ar_probe_project(m, &img, 2, &g, &ground, NULL), AR_OK);
  ar_sh_fill k = {.kind = AR_FILL_CONSTANT, .radiance = {0.4, 0.4, 0.4}};
  assert_int_equal(ar_probe_project(m, &img, 2, &k, &constant_fill, NULL), AR_OK);
  double side[3] = {1, 0, 0}, Et[3], En[3], Eg[3], Ec[3];
  ar_sh_irradiance_any(&truth, side, Et);
  ar_sh_irradiance_any(&none, side, En);
  ar_sh_irradiance_any(&ground, side, Eg);
  ar_sh_irradiance_any(&constant_fill, side, Ec);
  print_message("side normal: whole environment %.4f, no fill %.4f, ground fill %.4f, constant %.4f (exact %.4f)\n",
                Et[0], En[0], Eg[0], Ec[0], M_PI / 2 * 1.4);
  assert_true(fabs(Ec[0] / Et[0] - 1) < 2e-3);
  assert_true(fabs(Eg[0] / Et[0] - 1) < 0.02);
  assert_true(fabs(En[0] / Et[0] - 1) > 0.15);
  ar_image_free(&img);
  ar_image_free(&env);
  ar_probe_map_destroy(m);
}

/* The probe's projection of a smooth environment equals the lat-long projection of the same
 * environment where the probe sees it. */
static void probe_projection_matches_latlong(void **state) {
  (void)state;
  double rv[3] = {0.05, -0.03, 0.35}, t[3] = {0.3, 0.1, 0.03};
  ar_pose T;
  ar_pose_from_rvec(&T, rv, t);
  ar_probe_map *m;
  ar_probe_map_desc d = {.camera = &probe_cam, .T_board_probe = &T, .cell = getenv("CELL") ? atoi(getenv("CELL")) : 8};
  assert_int_equal(ar_probe_map_create(&m, &d), AR_OK);
  ar_image img;
  probe_image(m, smooth, &img);
  ar_sh sh;
  long skipped;
  assert_int_equal(ar_probe_project(m, &img, 2, NULL, &sh, &skipped), AR_OK);
  assert_int_equal(skipped, 0);
  /* the same, masked to the probe's cap, on a fine lat-long grid */
  enum { W = 2048, H = 1024 };
  ar_sh want = {.order = 2};
  double basis[9], cap = cos(0.55 * M_PI);
  for (int v = 0; v < H; v++)
    for (int u = 0; u < W; u++) {
      double dir[3], local[3], rgb[3], omega = ar_latlong_texel_solid_angle(W, H, v);
      ar_latlong_direction(W, H, u, v, dir);
      for (int i = 0; i < 3; i++) local[i] = T.R[i] * dir[0] + T.R[3 + i] * dir[1] + T.R[6 + i] * dir[2];
      if (local[2] < cap) continue;
      double px[2];
      if (ar_camera_project(&probe_cam, local, px) || px[0] < -0.5 || px[1] < -0.5 || px[0] > 511.5 || px[1] > 511.5) continue;
      smooth(dir, rgb);
      ar_sh_eval(2, dir, basis);
      for (int i = 0; i < 9; i++)
        for (int c = 0; c < 3; c++) want.c[i][c] += basis[i] * rgb[c] * omega;
    }
  double worst = 0;
  for (int i = 0; i < 9; i++)
    for (int c = 0; c < 3; c++) worst = fmax(worst, fabs(sh.c[i][c] - want.c[i][c]) / want.c[0][0]);
  print_message("probe against lat-long: worst %.2g of L00\n", worst);
  assert_true(worst < 3e-3);
  ar_image_free(&img);
  ar_probe_map_destroy(m);
}

/* >>environment maps as users have them -------------------------------------------------------- */

/* A sky brighter up, a warm ground, and a sun 40 degrees up at azimuth 30 degrees: every direction
 * tells its own colour, so a map turned the wrong way shows in the SH. */
static void sun_sky(const double d[3], double rgb[3]) {
  const double sun[3] = {cos(40 * M_PI / 180) * cos(30 * M_PI / 180), cos(40 * M_PI / 180) * sin(30 * M_PI / 180), sin(40 * M_PI / 180)};
  double c = d[0] * sun[0] + d[1] * sun[1] + d[2] * sun[2], glow = 20 * exp(-(1 - c) * 60);
  rgb[0] = (d[2] > 0 ? 0.4 + 0.3 * d[2] : 0.3) + glow;
  rgb[1] = (d[2] > 0 ? 0.6 + 0.3 * d[2] : 0.2) + glow;
  rgb[2] = (d[2] > 0 ? 1.0 + 0.4 * d[2] : 0.1) + 0.9 * glow;
}

/* A square probe image of f straight from the published formulas (Debevec's angular map: the angle
 * from the view direction pi r; a mirror ball: the view ray reflected by the normal (s, t, sqrt(1 -
 * r^2))), the photo's right, up, back (-view) being the board frame's -y, +z, -x. */
static void square_probe(ar_image *img, int size, bool mirror, env_fn f) {
  assert_int_equal(ar_image_alloc(img, AR_PIX_RGBF, size, size), AR_OK);
  for (int y = 0; y < size; y++)
    for (int x = 0; x < size; x++) {
      double s = (x + 0.5) / size * 2 - 1, t = 1 - (y + 0.5) / size * 2, r = sqrt(s * s + t * t), p[3], rgb[3] = {0, 0, 0};
      float *px = ar_image_at(img, x, y);
      if (r < 1) {
        if (mirror) {
          double nz = sqrt(1 - r * r);
          p[0] = 2 * nz * s, p[1] = 2 * nz * t, p[2] = 2 * nz * nz - 1;
        } else {
          double phi = M_PI * r, theta = atan2(t, s);
          p[0] = sin(phi) * cos(theta), p[1] = sin(phi) * sin(theta), p[2] = -cos(phi);
        }
        double board[3] = {-p[2], -p[0], p[1]};
        f(board, rgb);
      }
      for (int c = 0; c < 3; c++) px[c] = (float)rgb[c];
    }
}

static double sh_distance(const ar_sh *a, const ar_sh *b) {
  double d = 0, n = 0;
  for (int i = 0; i < 9; i++)
    for (int c = 0; c < 3; c++) d += (a->c[i][c] - b->c[i][c]) * (a->c[i][c] - b->c[i][c]), n += b->c[i][c] * b->c[i][c];
  return sqrt(d / n);
}

static void square_probes_become_latlong_maps(void **state) {
  (void)state;
  ar_image truth, square, converted;
  ar_sh want, got;
  latlong(&truth, 512, 256, sun_sky);
  assert_int_equal(ar_sh_project_latlong(&truth, 2, &want, NULL), AR_OK);
  for (int mirror = 0; mirror < 2; mirror++) {
    enum ar_env_format f = mirror ? AR_ENV_MIRROR_BALL : AR_ENV_ANGULAR;
    square_probe(&square, 512, mirror, sun_sky);
    assert_int_equal(ar_env_to_latlong(&square, f, 0, 1, &converted), AR_OK);
    assert_int_equal(converted.width, 1024);
    assert_int_equal(ar_sh_project_latlong(&converted, 2, &got, NULL), AR_OK);
    double err = sh_distance(&got, &want);
    print_message("%s 512x512 to lat-long: SH order 2 within %.2f %% of the map's\n", ar_env_format_name(f), 100 * err);
    assert_true(err < (mirror ? 0.05 : 0.02)); /* a mirror ball squeezes the back into its rim */
    ar_image_free(&converted);
    /* turned by 90 degrees: the sun's azimuth moves from 30 to 120 degrees */
    assert_int_equal(ar_env_to_latlong(&square, f, 90, 2, &converted), AR_OK);
    int bu = 0, bv = 0;
    float best = 0;
    for (int v = 0; v < converted.height; v++)
      for (int u = 0; u < converted.width; u++) {
        const float *px = ar_image_at(&converted, u, v);
        if (px[1] > best) best = px[1], bu = u, bv = v;
      }
    double d[3];
    ar_latlong_direction(converted.width, converted.height, bu, bv, d);
    double azimuth = atan2(d[1], d[0]) * 180 / M_PI, elevation = asin(d[2]) * 180 / M_PI;
    print_message("  turned 90 degrees: the sun at azimuth %.1f, elevation %.1f (want 120, 40); peak %.1f (scale 2: ~42)\n",
                  azimuth, elevation, best);
    assert_true(fabs(azimuth - 120) < 2 && fabs(elevation - 40) < 2 && best > 30);
    ar_image_free(&converted), ar_image_free(&square);
  }
  ar_image_free(&truth);
  enum ar_env_format f;
  ar_log_set_level(AR_LOG_SILENT);
  assert_int_equal(ar_env_format_check(512, 256, AR_ENV_GUESS, &f), AR_OK);
  assert_int_equal(f, AR_ENV_LATLONG);
  assert_int_not_equal(ar_env_format_check(512, 512, AR_ENV_GUESS, &f), AR_OK); /* which square? */
  assert_int_equal(ar_env_format_check(512, 512, AR_ENV_MIRROR_BALL, &f), AR_OK);
  assert_int_not_equal(ar_env_format_check(512, 768, AR_ENV_GUESS, &f), AR_OK); /* a photo */
  assert_int_not_equal(ar_env_format_check(512, 256, AR_ENV_ANGULAR, &f), AR_OK);
  assert_int_not_equal(ar_env_format_check(512, 512, AR_ENV_LATLONG, &f), AR_OK);
  ar_log_set_level(AR_LOG_WARN);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(constant_gives_only_L00),
      cmocka_unit_test(single_texel_gives_the_basis),
      cmocka_unit_test(basis_is_orthonormal),
      cmocka_unit_test(rotating_the_environment_rotates_the_coefficients),
      cmocka_unit_test(bad_texels_are_skipped_and_counted),
      cmocka_unit_test(cosine_band_factors),
      cmocka_unit_test(published_irradiance_formula),
      cmocka_unit_test(deringing_keeps_irradiance_non_negative),
      cmocka_unit_test(fisheye_solid_angles_sum_to_the_covered_cap),
      cmocka_unit_test(fill_restores_side_facing_irradiance),
      cmocka_unit_test(probe_projection_matches_latlong),
      cmocka_unit_test(square_probes_become_latlong_maps),
  };
  return tu_exit_code(cmocka_run_group_tests(tests, NULL, NULL));
}
