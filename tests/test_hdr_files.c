/* HDR files: EXR written and read through the OpenEXR C API (round trips, refusal of non-finite
 * data, truncation and corruption), Radiance .hdr reading, and the real maps of shared/data. */
#include "test_util.h"

#include "arcapture.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static char dir[512];

static int setup(void **state) {
  (void)state;
  tu_make_temp_dir(dir, sizeof dir, "hdr");
  ar_log_set_level(AR_LOG_SILENT);
  return 0;
}

static int teardown(void **state) {
  (void)state;
  tu_remove_tree(dir);
  return 0;
}

/* A test image spanning 12 decades, with a gradient and a few exact values. */
static void make_image(ar_image *img, enum ar_pixel_format fmt, int w, int h) {
  assert_int_equal(ar_image_alloc(img, fmt, w, h), AR_OK);
  int ch = fmt == AR_PIX_RGBF ? 3 : 4;
  ar_rng rng;
  ar_rng_seed(&rng, 11);
  for (int y = 0; y < h; y++) {
    float *row = ar_image_at(img, 0, y);
    for (int i = 0; i < w * ch; i++) row[i] = (float)pow(10, 12 * ar_rng_uniform(&rng) - 6);
  }
  ((float *)ar_image_at(img, 0, 0))[0] = 0;
  ((float *)ar_image_at(img, 1, 0))[1] = 65504;
}

static void exr_float_round_trip_is_exact(void **state) {
  (void)state;
  char path[600];
  snprintf(path, sizeof path, "%s/float.exr", dir);
  ar_image img, back;
  make_image(&img, AR_PIX_RGBF, 67, 35); /* not a multiple of the chunk height */
  assert_int_equal(ar_exr_write(path, &img, false), AR_OK);
  assert_int_equal(ar_exr_read(path, &back), AR_OK);
  assert_int_equal(back.width, 67);
  assert_int_equal(back.height, 35);
  for (int y = 0; y < 35; y++) assert_memory_equal(ar_image_at(&img, 0, y), ar_image_at(&back, 0, y), 67 * 12);
  ar_image_free(&back);
  snprintf(path, sizeof path, "%s/float.exr.tmp", dir);
  assert_int_not_equal(access(path, F_OK), 0); /* written atomically: no temporary left */
  ar_image_free(&img);
}

static void exr_half_and_rgba(void **state) {
  (void)state;
  char path[600];
  snprintf(path, sizeof path, "%s/half.exr", dir);
  ar_image img, back;
  make_image(&img, AR_PIX_RGBAF, 20, 9);
  assert_int_equal(ar_exr_write(path, &img, true), AR_OK);
  assert_int_equal(ar_exr_read(path, &back), AR_OK);
  double worst = 0;
  for (int y = 0; y < 9; y++)
    for (int x = 0; x < 20; x++)
      for (int c = 0; c < 3; c++) {
        double a = ((float *)ar_image_at(&img, x, y))[c], b = ((float *)ar_image_at(&back, x, y))[c];
        if (a >= 6.2e-5 && a <= 65504) worst = fmax(worst, fabs(a - b) / a); /* half's normal range */
      }
  assert_true(worst <= 1.0 / 2048); /* half keeps 11 significant bits */
  ar_image_free(&back);
  ar_image_free(&img);
}

static void exr_refuses_non_finite_data(void **state) {
  (void)state;
  char path[600];
  snprintf(path, sizeof path, "%s/nan.exr", dir);
  ar_image img;
  make_image(&img, AR_PIX_RGBF, 4, 4);
  ((float *)ar_image_at(&img, 2, 3))[1] = NAN;
  assert_int_equal(ar_exr_write(path, &img, false), AR_EDOMAIN);
  assert_int_not_equal(access(path, F_OK), 0);
  ((float *)ar_image_at(&img, 2, 3))[1] = INFINITY;
  assert_int_equal(ar_exr_write(path, &img, false), AR_EDOMAIN);
  ar_image_free(&img);
}

/* Cut at every 97th byte, and 16-byte windows overwritten across the file: never a crash or a
 * leak (ASan), always a clean code. */
static void exr_truncated_and_corrupted(void **state) {
  (void)state;
  char path[600], bad[600];
  snprintf(path, sizeof path, "%s/good.exr", dir);
  snprintf(bad, sizeof bad, "%s/bad.exr", dir);
  ar_image img, back;
  make_image(&img, AR_PIX_RGBF, 40, 40);
  assert_int_equal(ar_exr_write(path, &img, false), AR_OK);
  ar_image_free(&img);
  size_t size;
  uint8_t *bytes = tu_read_file(path, &size);
  int refused = 0;
  for (size_t cut = 0; cut < size; cut += 97) {
    tu_write_file(bad, bytes, cut);
    int rc = ar_exr_read(bad, &back);
    assert_true(rc == AR_EFORMAT || rc == AR_ENOENT);
    assert_null(back.data);
    refused++;
  }
  for (size_t at = 0; at + 16 < size; at += 61) {
    uint8_t *copy = malloc(size);
    memcpy(copy, bytes, size);
    memset(copy + at, 0xA5, 16);
    tu_write_file(bad, copy, size);
    int rc = ar_exr_read(bad, &back);
    assert_true(rc == AR_OK || rc == AR_EFORMAT);
    ar_image_free(&back);
    free(copy);
  }
  tu_write_file(bad, "", 0);
  assert_int_equal(ar_exr_read(bad, &back), AR_EFORMAT);
  snprintf(bad, sizeof bad, "%s/none.exr", dir);
  assert_int_equal(ar_exr_read(bad, &back), AR_ENOENT);
  print_message("%d truncations refused\n", refused);
  free(bytes);
}

/* A 2 x 2 flat RGBE file written by hand: m * 2^(e - 136). */
static void hdr_flat_file_decodes_exactly(void **state) {
  (void)state;
  char path[600];
  snprintf(path, sizeof path, "%s/tiny.hdr", dir);
  const char header[] = "# a comment before the magic line\n#?RADIANCE\nFORMAT=32-bit_rle_rgbe\nEXPOSURE=2\n\n-Y 2 +X 2\n";
  uint8_t pixels[16] = {128, 64, 32, 129, 255, 0, 1, 136, 0, 0, 0, 0, 10, 20, 30, 100};
  FILE *f = fopen(path, "wb");
  fwrite(header, 1, strlen(header), f);
  fwrite(pixels, 1, 16, f);
  fclose(f);
  ar_image img;
  assert_int_equal(ar_hdr_image_read(path, &img), AR_OK);
  float *p = ar_image_at(&img, 0, 0);
  assert_true(p[0] == (float)(128 * ldexp(1, 129 - 136) / 2) && p[2] == (float)(32 * ldexp(1, -7) / 2));
  assert_true(p[3] == 255.0f / 2 && p[4] == 0 && p[5] == 0.5f);
  p = ar_image_at(&img, 0, 1);
  assert_true(p[0] == 0 && p[1] == 0 && p[2] == 0);
  assert_true(p[3] == (float)(10 * ldexp(1, 100 - 136) / 2));
  ar_image_free(&img);
  for (size_t cut = 0; cut < strlen(header) + 15; cut += 3) { /* cut anywhere: refused */
    FILE *g = fopen(path, "wb");
    fwrite(header, 1, cut < strlen(header) ? cut : strlen(header), g);
    if (cut > strlen(header)) fwrite(pixels, 1, cut - strlen(header), g);
    fclose(g);
    assert_int_equal(ar_hdr_read(path, &img), AR_EFORMAT);
  }
}

static void real_radiance_maps_match_opencv(void **state) {
  (void)state;
  const char *data = tu_shared_data();
  if (!data) tu_skip("../shared/data is absent");
  const char *names[] = {"ennis", "grace", "pisa", "uffizi", "wells"};
  for (int i = 0; i < 5; i++) {
    char path[700];
    snprintf(path, sizeof path, "%s/hdr_envmaps_probulator/%s.hdr", data, names[i]);
    ar_image ours, cv;
    assert_int_equal(ar_hdr_read(path, &ours), AR_OK);
    assert_int_equal(ar_cv_read_float_image(path, &cv), AR_OK);
    assert_int_equal(ours.width, 256);
    assert_int_equal(ours.height, 128);
    for (int y = 0; y < 128; y++) assert_memory_equal(ar_image_at(&ours, 0, y), ar_image_at(&cv, 0, y), 256 * 12);
    ar_image_free(&ours);
    ar_image_free(&cv);
  }
}

/* The means that shared/data's SOURCES.md gives (OpenCV 4.6, B G R), for the 8 DWAB maps. */
static void real_exr_maps_load(void **state) {
  (void)state;
  const char *data = tu_shared_data();
  if (!data) tu_skip("../shared/data is absent");
  static const struct {
    const char *name;
    double bgr[3];
  } maps[] = {{"city", {1.035, 1.058, 1.050}}, {"courtyard", {0.526, 0.511, 0.637}},
              {"forest", {0.628, 0.546, 0.510}}, {"interior", {0.813, 0.956, 1.083}},
              {"night", {0.097, 0.140, 0.157}}, {"studio", {0.279, 0.260, 0.230}},
              {"sunrise", {0.437, 0.494, 0.476}}, {"sunset", {0.573, 0.416, 0.404}}};
  for (size_t i = 0; i < sizeof maps / sizeof maps[0]; i++) {
    char path[700];
    snprintf(path, sizeof path, "%s/hdr_envmaps_blender_cc0/%s.exr", data, maps[i].name);
    ar_image img;
    assert_int_equal(ar_hdr_image_read(path, &img), AR_OK);
    assert_int_equal(img.width, 1024);
    assert_int_equal(img.height, 512);
    double sum[3] = {0};
    for (int y = 0; y < 512; y++)
      for (int x = 0; x < 1024; x++)
        for (int c = 0; c < 3; c++) sum[c] += ((float *)ar_image_at(&img, x, y))[c];
    for (int c = 0; c < 3; c++) assert_true(fabs(sum[c] / (1024 * 512) - maps[i].bgr[2 - c]) < 0.0015);
    ar_image_free(&img);
  }
}

/* fuzz_exr's finding: a 2.4 KB DWA file whose header declares an attribute of 1.8 GB. OpenCV's reader
 * would allocate it before reading; ours refuses the file first. */
static void exr_attribute_larger_than_the_file_is_refused(void **state) {
  (void)state;
  ar_image img;
  assert_int_equal(ar_exr_read(ARLUX_SOURCE_DIR "/fuzz/findings/exr/oom-huge-attribute-for-opencv", &img), AR_EFORMAT);
  assert_null(img.data);
}

/* Where name's attribute starts in an EXR header (its name), or -1. */
static long attribute_at(const uint8_t *b, size_t n, const char *name) {
  size_t len = strlen(name) + 1;
  for (size_t i = 8; i + len < n; i++)
    if (memcmp(b + i, name, len) == 0) return (long)i;
  return -1;
}

/* Headers OpenEXR takes without a word: a line order outside its three, a data window given twice
 * (which one would be used?). Both refused by name. */
static void exr_unknown_line_order_and_repeated_window_are_refused(void **state) {
  (void)state;
  char path[600], bad[600];
  snprintf(path, sizeof path, "%s/header.exr", dir);
  snprintf(bad, sizeof bad, "%s/header_bad.exr", dir);
  ar_image img, back;
  make_image(&img, AR_PIX_RGBF, 16, 8);
  assert_int_equal(ar_exr_write(path, &img, false), AR_OK);
  ar_image_free(&img);
  size_t size;
  uint8_t *bytes = tu_read_file(path, &size);
  long order = attribute_at(bytes, size, "lineOrder");
  assert_true(order > 0);
  uint8_t *copy = malloc(size + 64);
  memcpy(copy, bytes, size);
  copy[order + strlen("lineOrder") + 1 + strlen("lineOrder") + 1 + 4] = 7; /* name, type, size, the value */
  tu_write_file(bad, copy, size);
  assert_int_equal(ar_exr_read(bad, &back), AR_EFORMAT);
  long window = attribute_at(bytes, size, "dataWindow");
  assert_true(window > 0);
  size_t attribute = strlen("dataWindow") + 1 + strlen("box2i") + 1 + 4 + 16;
  memcpy(copy, bytes, (size_t)window + attribute); /* the window, then the window again, then the rest */
  memcpy(copy + window + attribute, bytes + window, attribute);
  memcpy(copy + window + 2 * attribute, bytes + window + attribute, size - (size_t)window - attribute);
  tu_write_file(bad, copy, size + attribute);
  assert_int_equal(ar_exr_read(bad, &back), AR_EFORMAT);
  assert_null(back.data);
  free(copy);
  free(bytes);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(exr_float_round_trip_is_exact),
      cmocka_unit_test(exr_attribute_larger_than_the_file_is_refused),
      cmocka_unit_test(exr_unknown_line_order_and_repeated_window_are_refused),
      cmocka_unit_test(exr_half_and_rgba),
      cmocka_unit_test(exr_refuses_non_finite_data),
      cmocka_unit_test(exr_truncated_and_corrupted),
      cmocka_unit_test(hdr_flat_file_decodes_exactly),
      cmocka_unit_test(real_radiance_maps_match_opencv),
      cmocka_unit_test(real_exr_maps_load),
  };
  return tu_exit_code(cmocka_run_group_tests(tests, setup, teardown));
}
