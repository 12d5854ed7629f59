/* Error codes, logging hook, timing statistics, random numbers, images, frame flags. */
#include "test_util.h"

#include "arcore.h"

#include <errno.h>
#include <stdio.h>
#include <math.h>
#include <string.h>

static void every_error_has_a_name_and_message(void **state) {
  (void)state;
  int codes[] = {
#define AR_CODE(name, value, msg) value,
      AR_ERROR_MAP(AR_CODE)
#undef AR_CODE
  };
  size_t n = sizeof codes / sizeof codes[0];
  for (size_t i = 0; i < n; i++) {
    assert_string_not_equal(ar_strerror(codes[i]), "unknown error");
    assert_string_not_equal(ar_errname(codes[i]), "AR_UNKNOWN");
    assert_true(codes[i] <= 0);
    for (size_t j = 0; j < i; j++) assert_int_not_equal(codes[i], codes[j]);
  }
  assert_string_equal(ar_strerror(-9999), "unknown error");
  assert_string_equal(ar_errname(AR_ECRC), "AR_ECRC");
  assert_int_equal(ar_error_from_errno(ENOSPC), AR_ENOSPC);
  assert_int_equal(ar_error_from_errno(EFBIG), AR_ENOSPC);
}

typedef struct captured {
  int count;
  enum ar_log_level last_level;
  char last[256];
} captured;

static void capture(enum ar_log_level level, const char *msg, void *user) {
  captured *c = user;
  c->count++;
  c->last_level = level;
  snprintf(c->last, sizeof c->last, "%s", msg);
}

static void log_levels_and_hook(void **state) {
  (void)state;
  captured c = {0};
  ar_log_set_hook(capture, &c);
  ar_log_set_level(AR_LOG_WARN);
  ar_log(AR_LOG_INFO, "hidden %d", 1);
  assert_int_equal(c.count, 0);
  ar_log(AR_LOG_ERROR, "file %s line %d", "x.csv", 3);
  assert_int_equal(c.count, 1);
  assert_int_equal(c.last_level, AR_LOG_ERROR);
  assert_string_equal(c.last, "file x.csv line 3");
  ar_log_set_level(AR_LOG_SILENT);
  ar_log(AR_LOG_ERROR, "silenced");
  assert_int_equal(c.count, 1);
  ar_log_set_level(AR_LOG_WARN);
  ar_log_set_hook(NULL, NULL);
}

static void timing_statistics(void **state) {
  (void)state;
  ar_timing *t;
  assert_int_equal(ar_timing_create(&t), AR_OK);
  for (int i = 1; i <= 100; i++) assert_int_equal(ar_timing_add(t, "fuse", i * 1000000LL), AR_OK);
  ar_timing_add(t, "sh", 500000);
  assert_int_equal(ar_timing_stage_count(t), 2);
  ar_stage_stats s;
  assert_int_equal(ar_timing_stats(t, 0, &s), AR_OK);
  assert_string_equal(s.name, "fuse");
  assert_int_equal(s.count, 100);
  assert_true(fabs(s.mean_ms - 50.5) < 1e-9);
  assert_true(fabs(s.p50_ms - 50) < 1e-6);
  assert_true(fabs(s.p95_ms - 95) < 1e-6);
  assert_true(fabs(s.max_ms - 100) < 1e-9);
  assert_int_equal(ar_timing_add(t, "fuse", -1), AR_EINVAL);
  assert_int_equal(ar_timing_stats(t, 5, &s), AR_EINVAL);
  ar_timing_destroy(t);
  ar_timing_destroy(NULL);
  int64_t a = ar_now_ns(), b = ar_now_ns();
  assert_true(b >= a && a > 0);
}

static void random_numbers_are_deterministic_and_distributed(void **state) {
  (void)state;
  ar_rng a, b;
  ar_rng_seed(&a, 123);
  ar_rng_seed(&b, 123);
  for (int i = 0; i < 1000; i++) assert_true(ar_rng_next(&a) == ar_rng_next(&b));
  enum { N = 200000 };
  double sum = 0, sum2 = 0, psum = 0;
  for (int i = 0; i < N; i++) {
    double x = ar_rng_normal(&a);
    sum += x, sum2 += x * x;
    psum += ar_rng_poisson(&a, 3.5);
  }
  /* Standard errors: mean 1/sqrt(N) = 0.0022, variance sqrt(2/N) = 0.0032. */
  assert_true(fabs(sum / N) < 0.012);
  assert_true(fabs(sum2 / N - 1) < 0.016);
  assert_true(fabs(psum / N - 3.5) < 0.03);
}

static void images_views_and_crops(void **state) {
  (void)state;
  ar_image img, view;
  assert_int_equal(ar_image_alloc(&img, AR_PIX_RGBF, 8, 4), AR_OK);
  assert_int_equal(img.stride, 8 * 12);
  float *p = ar_image_at(&img, 5, 2);
  p[1] = 7;
  assert_int_equal(ar_image_crop(&view, &img, 4, 1, 4, 3), AR_OK);
  assert_false(view.owned);
  assert_true(((float *)ar_image_at(&view, 1, 1))[1] == 7);
  assert_int_equal(ar_image_crop(&view, &img, 5, 0, 4, 1), AR_EINVAL); /* beyond the right edge */
  ar_image_free(&view);
  ar_image_free(&img);
  assert_null(img.data);
  uint8_t buf[10 * 3];
  assert_int_equal(ar_image_wrap(&view, AR_PIX_GRAY8, 4, 3, 10, buf), AR_OK);
  assert_int_equal(ar_image_wrap(&view, AR_PIX_GRAY8, 4, 3, 3, buf), AR_EINVAL); /* stride < width */
  assert_int_equal(ar_image_alloc(&img, AR_PIX_GRAY8, 0, 5), AR_EINVAL);
  assert_int_equal(ar_image_alloc(&img, AR_PIX_GRAY8, 70000, 5), AR_EINVAL);
}

static void frame_flags_round_trip(void **state) {
  (void)state;
  char buf[64];
  uint32_t flags;
  for (uint32_t f = 0; f < 8; f++) {
    assert_int_equal(ar_frame_flags_format(f, buf, sizeof buf), AR_OK);
    assert_int_equal(ar_frame_flags_parse(buf, &flags), AR_OK);
    assert_int_equal(flags, f);
  }
  ar_frame_flags_format(AR_FRAME_DEGRADED | AR_FRAME_SETTLING, buf, sizeof buf);
  assert_string_equal(buf, "degraded|settling");
  assert_int_equal(ar_frame_flags_parse("degraded|bogus", &flags), AR_EFORMAT);
  assert_int_equal(ar_frame_flags_format(7, buf, 5), AR_ERANGE);
  ar_frame_meta m;
  ar_frame_meta_init(&m);
  assert_int_equal(m.bracket_id, -1);
  assert_int_equal(m.bracket_index, -1);
}

/* A key given twice in one mapping is found with its line; the same key in sibling mappings (two
 * cameras of a Kalibr camchain) or in a sequence's items is not a repeat. */
static void repeated_yaml_keys(void **state) {
  (void)state;
  char key[64];
  const char *twice = "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\nimage_width: 1920\n";
  assert_int_equal(ar_yaml_repeated_key(twice, strlen(twice), key, sizeof key), 5);
  assert_string_equal(key, "image_width");
  const char *nested = "cam0:\n  camera_model: pinhole\n  intrinsics: [1, 2]\ncam1:\n  camera_model: pinhole\n"
                       "  intrinsics: [3, 4]\ntags:\n  - id: 1\n    size: 2\n  - id: 2\n    size: 3\n";
  assert_int_equal(ar_yaml_repeated_key(nested, strlen(nested), key, sizeof key), 0);
  const char *inner = "cam0:\n  camera_model: pinhole\n  # a comment\n\n  camera_model: omni\n";
  assert_int_equal(ar_yaml_repeated_key(inner, strlen(inner), key, sizeof key), 5);
  assert_string_equal(key, "camera_model");
  const char *item = "tags:\n  - id: 1\n    id: 2\n";
  assert_int_equal(ar_yaml_repeated_key(item, strlen(item), key, sizeof key), 3);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(every_error_has_a_name_and_message),
      cmocka_unit_test(log_levels_and_hook),
      cmocka_unit_test(timing_statistics),
      cmocka_unit_test(random_numbers_are_deterministic_and_distributed),
      cmocka_unit_test(images_views_and_crops),
      cmocka_unit_test(frame_flags_round_trip),
      cmocka_unit_test(repeated_yaml_keys),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
