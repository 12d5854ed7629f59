/* Exposure bracketing against a simulated camera that applies each exposure request 0 to 6 frames
 * late: no bracket ever mixes exposures; gaps and damaged frames discard the bracket; adaptive
 * bracketing uses one exposure while it holds the scene and widens for a lamp as far as it needs. */
#include "test_util.h"

#include "arcapture.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define W 64
#define H 48

typedef struct camera_sim {
  int latency;
  int64_t pending[16]; /* requests by the frame they were made in */
  int64_t applied_us;
  double lo, hi;       /* the scene's radiance range */
  double lamp;         /* a 2 x 2 lamp's radiance (0: none) */
  int lamp_off_at;     /* the frame it switches off */
} camera_sim;

/* Renders frame k: the exposure in effect is the one asked for `latency` frames ago. */
static int64_t shoot(camera_sim *c, int k, int64_t request_us, const ar_response *r, ar_image *img) {
  c->pending[k % 16] = request_us;
  if (k >= c->latency) c->applied_us = c->pending[(k - c->latency) % 16];
  for (int y = 0; y < H; y++)
    for (int x = 0; x < W; x++) {
      double L = c->lo * pow(c->hi / c->lo, (x + W * (double)y) / (W * H));
      if (c->lamp > 0 && k < c->lamp_off_at && x >= 30 && x < 32 && y >= 20 && y < 22) L = c->lamp;
      double X = L * c->applied_us * 1e-6;
      int z = 0;
      while (z < 255 && r->exposure[1][z + 1] <= X) z++;
      memset(ar_image_at(img, x, y), z, 3);
    }
  return c->applied_us;
}

static void response(ar_response *r) {
  for (int c = 0; c < 3; c++)
    for (int z = 0; z < 256; z++) r->exposure[c][z] = pow(z / 255.0, 2.2);
}

typedef struct outcome {
  int brackets, mixed, singles;
} outcome;

static outcome run(int latency, double lo, double hi, bool adaptive, int frames, int gap_at, int degraded_at) {
  ar_response r;
  response(&r);
  ar_bracketer *b;
  ar_bracket_desc d = {.width = W, .height = H, .response = &r, .adaptive = adaptive};
  assert_int_equal(ar_bracketer_create(&b, &d), AR_OK);
  camera_sim cam = {.latency = latency, .applied_us = 777, .lo = lo, .hi = hi};
  ar_image img;
  assert_int_equal(ar_image_alloc(&img, AR_PIX_RGB8, W, H), AR_OK);
  int64_t actual[1024];
  outcome o = {0};
  uint64_t seq = 0;
  for (int k = 0; k < frames; k++) {
    actual[k] = shoot(&cam, k, ar_bracketer_request(b), &r, &img);
    ar_frame_meta m;
    ar_frame_meta_init(&m);
    if (k == gap_at) seq += 3; /* three frames dropped before this one */
    m.sequence = seq++;
    if (k == degraded_at) m.flags |= AR_FRAME_DEGRADED;
    ar_bracket out;
    int done = ar_bracketer_feed(b, &m, &img, &out);
    assert_true(done >= 0);
    if (!done) continue;
    o.brackets++;
    o.singles += out.count == 1;
    for (int i = 0; i < out.count; i++) {
      /* map the sequence back to the frame (the gap shifts sequences by 3) */
      int frame = (int)out.sequences[i] - (gap_at >= 0 && (int)out.sequences[i] >= gap_at + 3 ? 3 : 0);
      if (fabs(actual[frame] * 1e-6 - out.seconds[i]) > 1e-9) {
        o.mixed++;
        if (getenv("ARLUX_DEBUG")) print_message("k %d bracket slot %d seq %llu frame %d actual %lld want %g\n", k, i,
                                                 (unsigned long long)out.sequences[i], frame, (long long)actual[frame], out.seconds[i]);
      }
      if (gap_at >= 0 && frame >= gap_at) assert_true(out.sequences[0] >= (uint64_t)gap_at + 3);
      if (degraded_at >= 0) assert_true(frame != degraded_at);
    }
  }
  ar_image_free(&img);
  ar_bracketer_destroy(b);
  return o;
}

static void no_bracket_mixes_exposures_for_any_latency(void **state) {
  (void)state;
  for (int latency = 0; latency <= 6; latency++) {
    outcome o = run(latency, 30, 3000, false, 400, -1, -1);
    print_message("latency %d frames: %d brackets, %d with a frame of another exposure\n", latency, o.brackets, o.mixed);
    assert_int_equal(o.mixed, 0);
    assert_true(o.brackets >= 12);
  }
}

static void gaps_and_damage_discard_the_bracket(void **state) {
  (void)state;
  outcome o = run(2, 30, 3000, false, 200, 57, 130);
  assert_int_equal(o.mixed, 0);
  assert_true(o.brackets >= 6);
}

static void adaptive_bracketing_follows_the_scene(void **state) {
  (void)state;
  outcome flat = run(2, 150, 300, true, 200, -1, -1);  /* one exposure holds it */
  outcome wide = run(2, 30, 3000, true, 200, -1, -1);  /* it does not */
  print_message("adaptive: flat scene %d of %d brackets single; wide scene %d of %d\n", flat.singles, flat.brackets,
                wide.singles, wide.brackets);
  assert_true(flat.singles >= flat.brackets - 1); /* all but the first */
  assert_int_equal(wide.singles, 0);
  assert_int_equal(flat.mixed + wide.mixed, 0);
}

/* A lamp 7 stops above the scene's brightest part: the schedule widens a step at a time, one shorter
 * exposure per bracket, down to the camera's shortest; when the lamp goes off it narrows back to
 * what the scene needs; no bracket mixes exposures meanwhile. */
static void adaptive_bracketing_widens_for_a_lamp(void **state) {
  (void)state;
  ar_response r;
  response(&r);
  ar_bracketer *b;
  ar_bracket_desc d = {.width = W, .height = H, .response = &r, .adaptive = true, .min_us = 20};
  assert_int_equal(ar_bracketer_create(&b, &d), AR_OK);
  camera_sim cam = {.latency = 2, .applied_us = 2000, .lo = 30, .hi = 1500, .lamp = 2e5, .lamp_off_at = 300};
  ar_image img;
  assert_int_equal(ar_image_alloc(&img, AR_PIX_RGB8, W, H), AR_OK);
  int64_t actual[600], shortest_on = 0, shortest_off = 0;
  int most = 0, last_count = 0, mixed = 0, widened = 0;
  for (int k = 0; k < 600; k++) {
    actual[k] = shoot(&cam, k, ar_bracketer_request(b), &r, &img);
    ar_frame_meta m;
    ar_frame_meta_init(&m);
    m.sequence = (uint64_t)k;
    ar_bracket out;
    if (ar_bracketer_feed(b, &m, &img, &out) != 1) continue;
    for (int i = 0; i < out.count; i++) mixed += fabs(actual[out.sequences[i]] * 1e-6 - out.seconds[i]) > 1e-9;
    widened += strstr(out.decision, "one exposure shorter") != NULL;
    int64_t shortest = llround(out.seconds[0] * 1e6);
    if (k < 300) shortest_on = shortest, most = out.count > most ? out.count : most;
    else shortest_off = shortest, last_count = out.count;
  }
  print_message("lamp on: up to %d exposures, shortest %lld us (%d widenings); off: %d exposures, shortest %lld us\n",
                most, (long long)shortest_on, widened, last_count, (long long)shortest_off);
  assert_int_equal(mixed, 0);
  /* 500 us clips the lamp; 125 and 31 us too; 7.8 us is below the camera's 20 */
  assert_int_equal(shortest_on, 31), assert_int_equal(most, 5), assert_int_equal(widened, 2);
  /* the scene alone (1500 at most) does not clip at 500 us: back to the 3 of 500..8000 */
  assert_int_equal(shortest_off, 500), assert_int_equal(last_count, 3);
  ar_image_free(&img);
  ar_bracketer_destroy(b);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(no_bracket_mixes_exposures_for_any_latency),
      cmocka_unit_test(gaps_and_damage_discard_the_bracket),
      cmocka_unit_test(adaptive_bracketing_follows_the_scene),
      cmocka_unit_test(adaptive_bracketing_widens_for_a_lamp),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
