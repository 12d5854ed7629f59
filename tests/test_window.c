/* The window and its drawings: the coverage grid and the corners laid over a frame as meant, and the
 * window shows exactly the frame it is given (read back from its framebuffer, under xvfb-run). */
#include "test_util.h"

#include "window.h"

#include <stdlib.h>
#include <string.h>

enum { W = 320, H = 240 };

static void grey_ramp(ar_image *g) {
  assert_int_equal(ar_image_alloc(g, AR_PIX_GRAY8, W, H), AR_OK);
  for (int y = 0; y < H; y++)
    for (int x = 0; x < W; x++) ((uint8_t *)ar_image_at(g, x, y))[0] = (uint8_t)(40 + (x + y) % 160);
}

static void drawings_land_where_meant(void **state) {
  (void)state;
  ar_image g, rgb = {0};
  grey_ramp(&g);
  assert_int_equal(ar_overlay_from_gray(&g, &rgb), AR_OK);
  bool covered[100] = {false};
  covered[0] = covered[55] = true; /* the top-left cell, and row 5 column 5 */
  ar_overlay_coverage(&rgb, covered, 10, 10);
  double points[4] = {100.2, 50.7, 319.4, 239.4}; /* one inside, one on the corner pixel */
  ar_overlay_points(&rgb, points, 2);
  const uint8_t *in_covered = ar_image_at(&rgb, 10, 10), *grey_covered = ar_image_at(&g, 10, 10);
  assert_true(in_covered[1] > in_covered[0] + 50 && in_covered[0] == grey_covered[0] * 3 / 4); /* tinted green */
  const uint8_t *c55 = ar_image_at(&rgb, 5 * W / 10 + 10, 5 * H / 10 + 10);
  assert_true(c55[1] > c55[0] + 50);
  const uint8_t *open_cell = ar_image_at(&rgb, 3 * W / 10 + 10, 7 * H / 10 + 10), *grey_open = ar_image_at(&g, 3 * W / 10 + 10, 7 * H / 10 + 10);
  assert_true(open_cell[0] == grey_open[0] && open_cell[1] == grey_open[0]); /* untouched */
  const uint8_t *line = ar_image_at(&rgb, W / 10 - 1, 100), *grey_line = ar_image_at(&g, W / 10 - 1, 100);
  assert_int_equal(line[0], grey_line[0] / 3); /* a cell's last column: the grid line */
  for (int d = -3; d <= 3; d++) { /* the cross, centred on the rounded point */
    const uint8_t *h = ar_image_at(&rgb, 100 + d, 51), *v = ar_image_at(&rgb, 100, 51 + d);
    assert_true(h[0] == 255 && h[1] == 0 && v[0] == 255 && v[2] == 0);
  }
  const uint8_t *edge = ar_image_at(&rgb, 319, 239);
  assert_true(edge[0] == 255 && edge[1] == 0); /* clipped at the image's edge, not beyond */
  ar_image_free(&g), ar_image_free(&rgb);
}

static void window_shows_the_frame(void **state) {
  (void)state;
  if (!getenv("DISPLAY")) tu_skip("no display (run under xvfb-run)");
  ar_window *w;
  assert_int_equal(ar_window_open(&w, "test_window", W, H), AR_OK);
  ar_image g, rgb = {0}, back = {0};
  grey_ramp(&g);
  assert_int_equal(ar_overlay_from_gray(&g, &rgb), AR_OK);
  bool covered[100] = {false};
  for (int i = 0; i < 100; i += 7) covered[i] = true;
  ar_overlay_coverage(&rgb, covered, 10, 10);
  double points[2] = {160, 120};
  ar_overlay_points(&rgb, points, 1);
  for (int k = 0; k < 3; k++) assert_true(ar_window_show(w, &rgb, "frame"));
  assert_int_equal(ar_window_read(w, &back), AR_OK);
  long differ = 0;
  for (int y = 0; y < H; y++) differ += memcmp(ar_image_at(&rgb, 0, y), ar_image_at(&back, 0, y), 3 * W) != 0;
  print_message("window %dx%d: %ld of %d rows differ from the frame given\n", W, H, differ, H);
  assert_int_equal(differ, 0);
  ar_image wrong;
  assert_int_equal(ar_image_alloc(&wrong, AR_PIX_RGB8, W / 2, H), AR_OK);
  assert_false(ar_window_show(w, &wrong, NULL)); /* another size is refused */
  ar_image_free(&wrong);
  ar_window_close(w);
  ar_image_free(&g), ar_image_free(&rgb), ar_image_free(&back);
}

static void no_display_is_said(void **state) {
  (void)state;
  const char *display = getenv("DISPLAY");
  char *saved = display ? strdup(display) : NULL;
  unsetenv("DISPLAY");
  ar_log_set_level(AR_LOG_SILENT);
  ar_window *w = NULL;
  assert_int_equal(ar_window_open(&w, "none", W, H), AR_ENODEV);
  assert_null(w);
  ar_log_set_level(AR_LOG_WARN);
  if (saved) setenv("DISPLAY", saved, 1);
  free(saved);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(drawings_land_where_meant),
      cmocka_unit_test(window_shows_the_frame),
      cmocka_unit_test(no_display_is_said),
  };
  return tu_exit_code(cmocka_run_group_tests(tests, NULL, NULL));
}
