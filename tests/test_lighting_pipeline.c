/* The per-frame lighting pipeline on a probe sequence: a lamp switched on shows in the very frame
 * (no lag), with an event and a filter reset; noise is smoothed; light + ambient keep the energy. */
#include "test_util.h"

#include "arlighting.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static const ar_camera cam = {.model = AR_CAMERA_FISHEYE, .width = 512, .height = 512, .fx = 150, .fy = 150.4,
                              .cx = 255.6, .cy = 256.2, .dist = {0.015, -0.004, 0.0008, -0.0001},
                              .max_theta = 0.55 * M_PI};

/* Sky 0.5 + 0.5 z with noise, and a lamp (radius 4 deg, 300) when on. */
static void frame(const ar_probe_map *m, bool lamp, ar_rng *rng, ar_image *img) {
  double ld[3] = {cos(1.2) * cos(3.5), cos(1.2) * sin(3.5), sin(1.2)}, cr = cos(4 * M_PI / 180);
  for (int y = 0; y < 512; y++)
    for (int x = 0; x < 512; x++) {
      float d[3];
      float *px = ar_image_at(img, x, y);
      if (ar_probe_map_pixel(m, x, y, d) <= 0) {
        px[0] = px[1] = px[2] = 0;
        continue;
      }
      double L = d[2] >= 0 ? 0.5 + 0.5 * d[2] : 0.2;
      if (lamp && d[0] * ld[0] + d[1] * ld[1] + d[2] * ld[2] >= cr) L = 300;
      L *= 1 + 0.02 * ar_rng_normal(rng);
      px[0] = px[1] = px[2] = (float)L;
    }
}

static void lamp_switch_shows_in_the_same_frame(void **state) {
  (void)state;
  ar_lighting *l;
  ar_lighting_desc d = {.probe = {.camera = &cam}, .ground_albedo = {0.3, 0.3, 0.3}};
  assert_int_equal(ar_lighting_create(&l, &d), AR_OK);
  ar_probe_map *m;
  ar_probe_map_desc md = {.camera = &cam};
  assert_int_equal(ar_probe_map_create(&m, &md), AR_OK);
  ar_image img;
  assert_int_equal(ar_image_alloc(&img, AR_PIX_RGBF, 512, 512), AR_OK);
  ar_rng rng;
  ar_rng_seed(&rng, 4);
  ar_lighting_frame f;
  double before = 0, ms = 0;
  int lamp_id = -1;
  for (int k = 0; k < 12; k++) {
    bool lamp = k >= 6;
    frame(m, lamp, &rng, &img);
    assert_int_equal(ar_lighting_update(l, &img, 1000000000LL + k * 33333333LL, &f), AR_OK);
    ms += f.ms_total / 12;
    if (k == 0) assert_true(f.filter_reset);
    if (k > 0 && k < 6) {
      assert_false(f.filter_reset);
      assert_int_equal(f.n_lights, 0);
      before = f.sh.c[0][1];
    }
    if (k == 6) { /* the switch: a new light, an event, a reset, at once */
      assert_int_equal(f.n_lights, 1);
      assert_int_equal(f.events.appeared, 1);
      assert_true(f.filter_reset);
      lamp_id = f.lights[0].id;
      /* the ground fill is lit by the lamp too: the ambient SH rises */
      assert_true(f.sh.c[0][1] > before * 1.02);
    }
    if (k > 6) {
      assert_int_equal(f.n_lights, 1);
      assert_int_equal(f.lights[0].id, lamp_id); /* the same lamp: no flicker of identity */
      assert_int_equal(f.events.appeared + f.events.vanished, 0);
    }
  }
  print_message("pipeline: %.3f ms a frame (SH %.3f, lights %.3f)\n", ms, f.ms_sh, f.ms_lights);
  ar_image_free(&img);
  ar_probe_map_destroy(m);
  ar_lighting_destroy(l);
}

/* The lights' SH plus the ambient SH (without the fill) is the SH of what the probe saw. */
static void light_and_ambient_keep_the_energy(void **state) {
  (void)state;
  ar_lighting *l;
  ar_lighting_desc d = {.probe = {.camera = &cam}};
  assert_int_equal(ar_lighting_create(&l, &d), AR_OK);
  ar_probe_map *m;
  ar_probe_map_desc md = {.camera = &cam};
  assert_int_equal(ar_probe_map_create(&m, &md), AR_OK);
  ar_image img;
  assert_int_equal(ar_image_alloc(&img, AR_PIX_RGBF, 512, 512), AR_OK);
  ar_rng rng;
  ar_rng_seed(&rng, 5);
  frame(m, true, &rng, &img);
  ar_lighting_frame f;
  assert_int_equal(ar_lighting_update(l, &img, 0, &f), AR_OK);
  ar_sh seen;
  assert_int_equal(ar_probe_project(m, &img, 2, NULL, &seen, NULL), AR_OK);
  assert_int_equal(f.n_lights, 1);
  /* L00 of a light of power P is P / sqrt(4 pi) (Y00 constant) */
  double light_L00 = f.lights[0].power[1] / sqrt(4 * M_PI);
  print_message("L00: seen %.5f = ambient %.5f + light %.5f\n", seen.c[0][1], f.sh.c[0][1], light_L00);
  assert_true(fabs(seen.c[0][1] - f.sh.c[0][1] - light_L00) < 1e-4 * seen.c[0][1]);
  ar_image_free(&img);
  ar_probe_map_destroy(m);
  ar_lighting_destroy(l);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(lamp_switch_shows_in_the_same_frame),
      cmocka_unit_test(light_and_ambient_keep_the_energy),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
