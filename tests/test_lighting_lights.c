/* Dominant lights: a sun 1e5 times the mean is found, placed and taken out with its energy
 * conserved; regions across the azimuth seam and the pole stay one light; identities hold over time;
 * the temporal filter smooths noise and resets on a light switch. */
#include "test_util.h"

#include "arlighting.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define W 512
#define H 256

typedef struct disc_light {
  double dir[3], cos_radius, radiance;
} disc_light;

static void direction(double el_deg, double az_deg, double d[3]) {
  double el = el_deg * M_PI / 180, az = az_deg * M_PI / 180;
  d[0] = cos(el) * cos(az), d[1] = cos(el) * sin(az), d[2] = sin(el);
}

/* A sky (0.5 + 0.5 z above, 0.2 below) with disc lights, 4 x 4 samples a texel. */
static void make_env(ar_image *img, const disc_light *discs, int n) {
  assert_int_equal(ar_image_alloc(img, AR_PIX_RGBF, W, H), AR_OK);
  for (int v = 0; v < H; v++)
    for (int u = 0; u < W; u++) {
      double sum = 0;
      for (int b = 0; b < 4; b++)
        for (int a = 0; a < 4; a++) {
          double d[3];
          ar_latlong_direction(W, H, u - 0.5 + (a + 0.5) / 4, v - 0.5 + (b + 0.5) / 4, d);
          double L = d[2] >= 0 ? 0.5 + 0.5 * d[2] : 0.2;
          for (int k = 0; k < n; k++)
            if (d[0] * discs[k].dir[0] + d[1] * discs[k].dir[1] + d[2] * discs[k].dir[2] >= discs[k].cos_radius)
              L = discs[k].radiance;
          sum += L;
        }
      float *px = ar_image_at(img, u, v);
      px[0] = px[1] = px[2] = (float)(sum / 16);
    }
}

static double integral(const ar_image *img) {
  double s = 0;
  for (int v = 0; v < H; v++)
    for (int u = 0; u < W; u++) s += ((const float *)ar_image_at(img, u, v))[1] * ar_latlong_texel_solid_angle(W, H, v);
  return s;
}

static double angle_deg(const double a[3], const double b[3]) {
  double c = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  return acos(fmin(1, fmax(-1, c))) * 180 / M_PI;
}

static void sun_is_extracted_with_its_energy(void **state) {
  (void)state;
  disc_light sun = {.cos_radius = cos(2.5 * M_PI / 180)};
  direction(40, 120, sun.dir);
  double mean = 0.5; /* about the sky's mean */
  sun.radiance = 1e5 * mean;
  ar_image env, residual;
  make_env(&env, &sun, 1);
  assert_int_equal(ar_image_alloc(&residual, AR_PIX_RGBF, W, H), AR_OK);
  ar_light_extractor *x;
  assert_int_equal(ar_light_extractor_create(&x, W, H), AR_OK);
  ar_env_view view = {.radiance = &env};
  ar_light lights[AR_MAX_LIGHTS];
  int n;
  ar_light_options opt = {.scene = {.kind = AR_SCENE_CEILING, .ceiling_z = 3.0}};
  assert_int_equal(ar_lights_extract(x, &view, &opt, lights, &n, &residual), AR_OK);
  assert_int_equal(n, 1);
  double want_omega = 2 * M_PI * (1 - sun.cos_radius);
  print_message("sun: %.3f deg off, solid angle %.5f (disc %.5f), share %.3f, paper shadow %.3f\n",
                angle_deg(lights[0].dir, sun.dir), lights[0].solid_angle, want_omega, lights[0].share,
                lights[0].shadow_paper);
  assert_true(angle_deg(lights[0].dir, sun.dir) < 0.2);
  /* the texels it touches: the disc and at most its rim of partly covered texels (0.7 deg wide) */
  assert_true(lights[0].solid_angle >= want_omega && lights[0].solid_angle < want_omega * (1 + 2 * 0.7 / 2.5));
  /* energy: environment = residual + light, to float rounding */
  double total = integral(&env), rest = integral(&residual);
  assert_true(fabs(total - rest - lights[0].power[1]) < 1e-6 * total);
  /* the light's radiance x solid angle is the sun's above the sky */
  assert_true(fabs(lights[0].power[1] / ((sun.radiance - (0.5 + 0.5 * sun.dir[2])) * want_omega) - 1) < 0.01);
  /* placed on the ceiling: 3 m up along its direction, covering omega r^2 / cos */
  assert_true(lights[0].placed && fabs(lights[0].position[2] - 3.0) < 1e-9);
  double r = 3.0 / sun.dir[2];
  assert_true(fabs(lights[0].area / (lights[0].solid_angle * r * r / sun.dir[2]) - 1) < 0.02);
  /* what stays in the SH, deringed, lights every normal non-negatively */
  ar_sh sh;
  ar_sh_project_latlong(&residual, 2, &sh, NULL);
  double w[3];
  ar_sh_dering_window(2, w);
  ar_sh_apply_window(&sh, w);
  ar_rng rng;
  ar_rng_seed(&rng, 1);
  for (int k = 0; k < 2000; k++) {
    double nrm[3] = {ar_rng_normal(&rng), ar_rng_normal(&rng), ar_rng_normal(&rng)}, E[3];
    double len = sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
    for (int i = 0; i < 3; i++) nrm[i] /= len;
    ar_sh_irradiance_any(&sh, nrm, E);
    assert_true(E[1] >= -1e-9);
  }
  ar_light_extractor_destroy(x);
  ar_image_free(&env);
  ar_image_free(&residual);
}

static void lights_across_the_seam_and_the_pole_stay_whole(void **state) {
  (void)state;
  disc_light d[2] = {{.cos_radius = cos(6 * M_PI / 180), .radiance = 5000},
                     {.cos_radius = cos(5 * M_PI / 180), .radiance = 3000}};
  direction(20, 0, d[0].dir);  /* on the u = 0 / u = W - 1 seam */
  direction(89, 45, d[1].dir); /* over the zenith */
  ar_image env;
  make_env(&env, d, 2);
  ar_light_extractor *x;
  assert_int_equal(ar_light_extractor_create(&x, W, H), AR_OK);
  ar_env_view view = {.radiance = &env};
  ar_light lights[AR_MAX_LIGHTS];
  int n;
  assert_int_equal(ar_lights_extract(x, &view, NULL, lights, &n, NULL), AR_OK);
  assert_int_equal(n, 2);
  assert_true(angle_deg(lights[0].dir, d[0].dir) < 0.3);
  assert_true(angle_deg(lights[1].dir, d[1].dir) < 0.3);
  ar_light_extractor_destroy(x);
  ar_image_free(&env);
}

static void faint_lights_stay_in_the_sh(void **state) {
  (void)state;
  disc_light d = {.cos_radius = cos(3 * M_PI / 180), .radiance = 30};
  direction(50, 200, d.dir);
  ar_image env, residual;
  make_env(&env, &d, 1);
  assert_int_equal(ar_image_alloc(&residual, AR_PIX_RGBF, W, H), AR_OK);
  ar_light_extractor *x;
  ar_light_extractor_create(&x, W, H);
  ar_env_view view = {.radiance = &env};
  ar_light lights[AR_MAX_LIGHTS];
  int n;
  ar_light_options opt = {.min_share = 0.2};
  assert_int_equal(ar_lights_extract(x, &view, &opt, lights, &n, &residual), AR_OK);
  assert_int_equal(n, 0); /* its share is about 0.12: below 0.2 */
  assert_true(integral(&residual) == integral(&env));
  ar_light_extractor_destroy(x);
  ar_image_free(&env);
  ar_image_free(&residual);
}

static void bad_texels_do_not_break_extraction(void **state) {
  (void)state;
  disc_light sun = {.cos_radius = cos(2.5 * M_PI / 180), .radiance = 5e4};
  direction(40, 120, sun.dir);
  ar_image env;
  make_env(&env, &sun, 1);
  ((float *)ar_image_at(&env, 10, 10))[0] = NAN;
  ((float *)ar_image_at(&env, 11, 10))[1] = INFINITY;
  ((float *)ar_image_at(&env, 12, 10))[2] = -5;
  ar_light_extractor *x;
  ar_light_extractor_create(&x, W, H);
  ar_env_view view = {.radiance = &env};
  ar_light lights[AR_MAX_LIGHTS];
  int n;
  assert_int_equal(ar_lights_extract(x, &view, NULL, lights, &n, NULL), AR_OK);
  assert_int_equal(n, 1);
  for (int k = 0; k < 3; k++) assert_true(isfinite(lights[0].power[k]) && isfinite(lights[0].dir[k]));
  ar_light_extractor_destroy(x);
  ar_image_free(&env);
}

static void identities_hold_and_switches_are_events(void **state) {
  (void)state;
  ar_light_tracker t = {0};
  ar_light l[2] = {{.id = -1}, {.id = -1}};
  ar_light_events ev;
  direction(40, 120, l[0].dir);
  ar_light_track(&t, l, 1, &ev);
  assert_int_equal(ev.appeared, 1);
  int sun_id = l[0].id;
  for (int f = 1; f < 10; f++) { /* the sun drifts by 1 degree a frame */
    direction(40, 120 + f, l[0].dir);
    ar_light_track(&t, l, 1, &ev);
    assert_int_equal(l[0].id, sun_id);
    assert_int_equal(ev.appeared + ev.vanished, 0);
  }
  direction(40, 129, l[0].dir);
  direction(70, 300, l[1].dir); /* a lamp is switched on */
  ar_light_track(&t, l, 2, &ev);
  assert_int_equal(l[0].id, sun_id);
  assert_int_equal(ev.appeared, 1);
  assert_int_equal(ev.appeared_ids[0], l[1].id);
  ar_light_track(&t, l, 1, &ev); /* and off */
  assert_int_equal(ev.vanished, 1);
}

static void filter_smooths_noise_and_resets_on_a_jump(void **state) {
  (void)state;
  ar_sh_filter f = {0};
  ar_sh m = {.order = 2}, out;
  ar_rng rng;
  ar_rng_seed(&rng, 2);
  double raw_var = 0, filtered_var = 0;
  for (int k = 0; k < 400; k++) {
    double noise = 0.02 * ar_rng_normal(&rng);
    for (int c = 0; c < 3; c++) m.c[0][c] = 1 + noise;
    bool reset = ar_sh_filter_update(&f, &m, false, &out);
    if (k == 0) assert_true(reset);
    else assert_false(reset);
    if (k >= 50) raw_var += noise * noise, filtered_var += (out.c[0][0] - 1) * (out.c[0][0] - 1);
  }
  print_message("noise variance: raw %.3g, filtered %.3g\n", raw_var / 350, filtered_var / 350);
  assert_true(filtered_var < 0.3 * raw_var); /* alpha 0.3: variance x alpha / (2 - alpha) = 0.18 */
  for (int c = 0; c < 3; c++) m.c[0][c] = 1.6; /* the lamp: +60 % */
  assert_true(ar_sh_filter_update(&f, &m, false, &out));
  assert_true(out.c[0][0] == 1.6); /* no lag after a real change */
}

/* A probe image: the sun found through the fisheye map, in the board frame. */
static void sun_in_a_fisheye_probe(void **state) {
  (void)state;
  ar_camera cam = {.model = AR_CAMERA_FISHEYE, .width = 512, .height = 512, .fx = 150, .fy = 150,
                   .cx = 255.5, .cy = 255.5, .dist = {0.01, 0, 0, 0}, .max_theta = 0.55 * M_PI};
  double rv[3] = {0.04, 0.02, 0.5}, t[3] = {0.3, 0.1, 0.03};
  ar_pose T;
  ar_pose_from_rvec(&T, rv, t);
  ar_probe_map *m;
  ar_probe_map_desc d = {.camera = &cam, .T_board_probe = &T};
  assert_int_equal(ar_probe_map_create(&m, &d), AR_OK);
  disc_light sun = {.cos_radius = cos(2.5 * M_PI / 180), .radiance = 5e4};
  direction(35, 250, sun.dir);
  ar_image img;
  assert_int_equal(ar_image_alloc(&img, AR_PIX_RGBF, 512, 512), AR_OK);
  for (int y = 0; y < 512; y++)
    for (int x = 0; x < 512; x++) {
      float dir[3];
      if (ar_probe_map_pixel(m, x, y, dir) <= 0) continue;
      double dd = dir[0] * sun.dir[0] + dir[1] * sun.dir[1] + dir[2] * sun.dir[2];
      float *px = ar_image_at(&img, x, y);
      px[0] = px[1] = px[2] = (float)(dd >= sun.cos_radius ? sun.radiance : 0.5 + 0.5 * fmax(0, dir[2]));
    }
  ar_light_extractor *x;
  ar_light_extractor_create(&x, 512, 512);
  ar_env_view view = {.radiance = &img, .probe = m};
  ar_light lights[AR_MAX_LIGHTS];
  int n;
  ar_light_options opt = {.scene = {.kind = AR_SCENE_ROOM, .room_min = {-2, -2, 0}, .room_max = {3, 3, 2.6},
                                    .origin = {0.3, 0.1, 0.03}}};
  assert_int_equal(ar_lights_extract(x, &view, &opt, lights, &n, NULL), AR_OK);
  assert_int_equal(n, 1);
  print_message("probe sun: %.3f deg off\n", angle_deg(lights[0].dir, sun.dir));
  assert_true(angle_deg(lights[0].dir, sun.dir) < 0.3);
  assert_true(lights[0].placed); /* on a wall or the ceiling of the room */
  bool on_surface = fabs(lights[0].position[2] - 2.6) < 1e-9 || fabs(lights[0].position[0] + 2) < 1e-9 ||
                    fabs(lights[0].position[1] + 2) < 1e-9 || fabs(lights[0].position[0] - 3) < 1e-9 ||
                    fabs(lights[0].position[1] - 3) < 1e-9;
  assert_true(on_surface);
  ar_light_extractor_destroy(x);
  ar_image_free(&img);
  ar_probe_map_destroy(m);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(sun_is_extracted_with_its_energy),
      cmocka_unit_test(lights_across_the_seam_and_the_pole_stay_whole),
      cmocka_unit_test(faint_lights_stay_in_the_sh),
      cmocka_unit_test(bad_texels_do_not_break_extraction),
      cmocka_unit_test(identities_hold_and_switches_are_events),
      cmocka_unit_test(filter_smooths_noise_and_resets_on_a_jump),
      cmocka_unit_test(sun_in_a_fisheye_probe),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
