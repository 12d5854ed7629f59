/* Frames as cameras send them (FAULTS.md, decoding rows): MJPEG cut, corrupt, with bytes before a
 * marker, without SOI or EOI, empty, garbage, with thousands of scans, of another size than
 * negotiated: dropped (an error) or decoded and marked degraded, never clean and never a crash;
 * without Huffman tables (as webcams send them): decoded exactly. YUYV and GREY with padded rows. */
#include "test_util.h"

#include "arcapture.h"

#include <stdlib.h>
#include <string.h>

enum { W = 64, H = 48 };

/* A test card: gradients and edges, so that damage shows. */
static uint8_t *encode_card(size_t *size) {
  ar_image img;
  assert_int_equal(ar_image_alloc(&img, AR_PIX_RGB8, W, H), AR_OK);
  for (int y = 0; y < H; y++)
    for (int x = 0; x < W; x++) {
      uint8_t *p = ar_image_at(&img, x, y);
      p[0] = (uint8_t)(4 * x), p[1] = (uint8_t)(5 * y), p[2] = (uint8_t)((x / 8 + y / 8) % 2 ? 220 : 30);
    }
  uint8_t *jpeg;
  assert_int_equal(ar_jpeg_encode(&img, 90, &jpeg, size), AR_OK);
  ar_image_free(&img);
  return jpeg;
}

/* Decodes and says what happened: 0 clean, 1 degraded, 2 dropped. */
static int outcome(const uint8_t *bytes, size_t size) {
  ar_image img = {0};
  bool degraded;
  int rc = ar_frame_decode("MJPG", W, H, 0, bytes, size, AR_PIX_RGB8, &img, &degraded);
  ar_image_free(&img);
  return rc ? 2 : degraded ? 1 : 0;
}

static void intact_frame_decodes_clean(void **state) {
  (void)state;
  size_t n;
  uint8_t *j = encode_card(&n);
  assert_int_equal(outcome(j, n), 0);
  ar_image img = {0};
  bool degraded;
  /* another size than negotiated: dropped */
  assert_int_equal(ar_frame_decode("MJPG", 2 * W, H, 0, j, n, AR_PIX_RGB8, &img, &degraded), AR_EDECODE);
  assert_null(img.data);
  free(j);
}

static void damaged_frames_are_dropped_or_degraded(void **state) {
  (void)state;
  size_t n;
  uint8_t *j = encode_card(&n);
  uint8_t *buf = malloc(2 * n + 64);
  /* cut at several places inside the scan */
  for (size_t cut = n / 3; cut < n - 2; cut += n / 7) assert_int_not_equal(outcome(j, cut), 0);
  /* corrupt scan: a marker where entropy-coded data should be (flipped bits that still form valid
   * Huffman codes cannot be told from an image: JPEG has no checksum; stored frames have a CRC) */
  memcpy(buf, j, n);
  buf[n / 2] = 0xff, buf[n / 2 + 1] = 0xd3;
  assert_int_equal(outcome(buf, n), 1);
  /* bytes before a marker: junk between the scan and EOI */
  memcpy(buf, j, n - 2);
  memcpy(buf + n - 2, "\x11\x22\x33\x44", 4);
  memcpy(buf + n + 2, j + n - 2, 2);
  assert_int_equal(outcome(buf, n + 4), 1);
  /* no EOI: decodes what there is, degraded; no SOI: not a JPEG */
  assert_int_equal(outcome(j, n - 2), 1);
  assert_int_equal(outcome(j + 2, n - 2), 2);
  /* zero bytes, garbage */
  assert_int_equal(outcome(j, 0), 2);
  for (size_t i = 0; i < n; i++) buf[i] = (uint8_t)(i * 131 + 7);
  assert_int_equal(outcome(buf, n), 2);
  free(buf);
  free(j);
}

/* The offset of the first SOS marker's segment, and the DHT segments removed from a copy. */
static size_t strip_huffman_tables(const uint8_t *j, size_t n, uint8_t *out) {
  size_t i = 2, o = 2;
  memcpy(out, j, 2);
  while (i + 4 <= n && j[i] == 0xff && j[i + 1] != 0xda) {
    size_t len = 2 + ((size_t)j[i + 2] << 8 | j[i + 3]);
    if (j[i + 1] != 0xc4) memcpy(out + o, j + i, len), o += len;
    i += len;
  }
  memcpy(out + o, j + i, n - i);
  return o + n - i;
}

static void frames_without_huffman_tables_decode(void **state) {
  (void)state;
  size_t n;
  uint8_t *j = encode_card(&n), *bare = malloc(n);
  size_t m = strip_huffman_tables(j, n, bare);
  assert_true(m < n); /* the tables were there and are gone */
  ar_image a = {0}, b = {0};
  bool degraded;
  assert_int_equal(ar_frame_decode("MJPG", W, H, 0, j, n, AR_PIX_RGB8, &a, &degraded), AR_OK);
  assert_int_equal(ar_frame_decode("MJPG", W, H, 0, bare, m, AR_PIX_RGB8, &b, &degraded), AR_OK);
  assert_false(degraded);
  assert_memory_equal(a.data, b.data, (size_t)a.stride * H); /* the standard tables, as webcams assume */
  ar_image_free(&a), ar_image_free(&b);
  free(bare), free(j);
}

/* Thousands of scans (a decompression bomb): stopped at libjpeg-turbo's scan limit, not decoded clean. */
static void huge_scan_count_is_stopped(void **state) {
  (void)state;
  size_t n;
  uint8_t *j = encode_card(&n);
  size_t sos = 2;
  while (!(j[sos] == 0xff && j[sos + 1] == 0xda)) sos += 2 + ((size_t)j[sos + 2] << 8 | j[sos + 3]);
  size_t scan = n - 2 - sos, copies = 2000;
  uint8_t *bomb = malloc(sos + copies * scan + 2);
  memcpy(bomb, j, sos);
  for (size_t c = 0; c < copies; c++) memcpy(bomb + sos + c * scan, j + sos, scan);
  memcpy(bomb + sos + copies * scan, "\xff\xd9", 2);
  assert_int_not_equal(outcome(bomb, sos + copies * scan + 2), 0);
  free(bomb), free(j);
}

static void yuyv_and_grey_with_padded_rows(void **state) {
  (void)state;
  enum { w = 4, h = 2, stride = 12 }; /* 8 bytes of YUYV a row, 4 of padding */
  uint8_t yuyv[stride * h];
  memset(yuyv, 0xee, sizeof yuyv);
  const uint8_t row0[8] = {235, 128, 16, 128, 81, 90, 81, 240}; /* white, black, red, red */
  const uint8_t row1[8] = {126, 128, 126, 128, 145, 54, 145, 34}; /* grey, grey, green, green */
  memcpy(yuyv, row0, 8), memcpy(yuyv + stride, row1, 8);
  ar_image rgb = {0}, gray = {0};
  bool degraded;
  assert_int_equal(ar_frame_decode("YUYV", w, h, stride, yuyv, sizeof yuyv, AR_PIX_RGB8, &rgb, &degraded), AR_OK);
  const uint8_t *p = ar_image_at(&rgb, 0, 0);
  assert_true(p[0] >= 254 && p[1] >= 254 && p[2] >= 254);           /* white */
  assert_true(p[3] <= 1 && p[4] <= 1 && p[5] <= 1);                 /* black */
  assert_true(p[6] >= 250 && p[7] <= 5 && p[8] <= 5);               /* red (BT.601: Y 81, U 90, V 240) */
  const uint8_t *q = ar_image_at(&rgb, 2, 1);
  assert_true(q[1] >= 120 && q[0] <= 40 && q[2] <= 40);             /* green */
  assert_int_equal(ar_frame_decode("YUYV", w, h, stride, yuyv, sizeof yuyv, AR_PIX_GRAY8, &gray, &degraded), AR_OK);
  assert_true(((uint8_t *)ar_image_at(&gray, 0, 0))[0] >= 254 && ((uint8_t *)ar_image_at(&gray, 1, 0))[0] <= 1);
  /* short buffer, odd width, a stride shorter than a row: dropped */
  ar_image x = {0};
  assert_int_equal(ar_frame_decode("YUYV", w, h, stride, yuyv, stride + 7, AR_PIX_RGB8, &x, &degraded), AR_EDECODE);
  assert_int_equal(ar_frame_decode("YUYV", 3, h, stride, yuyv, sizeof yuyv, AR_PIX_RGB8, &x, &degraded), AR_EDECODE);
  assert_int_equal(ar_frame_decode("YUYV", w, h, 6, yuyv, sizeof yuyv, AR_PIX_RGB8, &x, &degraded), AR_EDECODE);
  /* GREY with padding, to RGB: each value three times */
  uint8_t grey[2 * 6] = {10, 20, 30, 40, 99, 99, 50, 60, 70, 80, 99, 99};
  ar_image g = {0};
  assert_int_equal(ar_frame_decode("GREY", 4, 2, 6, grey, sizeof grey, AR_PIX_RGB8, &g, &degraded), AR_OK);
  const uint8_t *r = ar_image_at(&g, 3, 1);
  assert_true(r[0] == 80 && r[1] == 80 && r[2] == 80);
  assert_int_equal(ar_frame_decode("H264", 4, 2, 6, grey, sizeof grey, AR_PIX_RGB8, &x, &degraded), AR_EFORMAT);
  ar_image_free(&rgb), ar_image_free(&gray), ar_image_free(&g);
}

/* A colour PNG asked for in grey (calibration and tracking read grey): its Rec. 601 luma. */
static void colour_png_to_grey(void **state) {
  (void)state;
  ar_image rgb, grey = {0};
  assert_int_equal(ar_image_alloc(&rgb, AR_PIX_RGB8, 3, 1), AR_OK);
  const uint8_t px[9] = {255, 0, 0, 0, 255, 0, 200, 200, 200};
  memcpy(rgb.data, px, 9);
  uint8_t *png;
  size_t n;
  assert_int_equal(ar_png_encode(&rgb, &png, &n), AR_OK);
  bool degraded;
  assert_int_equal(ar_frame_decode("PNG", 3, 1, 0, png, n, AR_PIX_GRAY8, &grey, &degraded), AR_OK);
  const uint8_t *g = grey.data;
  assert_int_equal(g[0], 76), assert_int_equal(g[1], 150), assert_int_equal(g[2], 200);
  free(png);
  ar_image_free(&rgb), ar_image_free(&grey);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(intact_frame_decodes_clean),
      cmocka_unit_test(damaged_frames_are_dropped_or_degraded),
      cmocka_unit_test(frames_without_huffman_tables_decode),
      cmocka_unit_test(huge_scan_count_is_stopped),
      cmocka_unit_test(yuyv_and_grey_with_padded_rows),
      cmocka_unit_test(colour_png_to_grey),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
