/* The V4L2 source, unmodified, against the fake camera preloaded into this process
 * (fake_v4l2.c): negotiation, streaming the recorded bytes, and the capture faults of FAULTS.md. */
#include "test_util.h"

#include "arcapture.h"
#include "arsynth.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char root[512], session[600];

static int setup(void **state) {
  (void)state;
  tu_make_temp_dir(root, sizeof root, "v4l2");
  snprintf(session, sizeof session, "%s/s", root);
  ar_synth_options opt = {.out_dir = session, .preset = "static", .frames = 6, .seed = 1, .probe_latency = -1};
  assert_int_equal(ar_synth_run(&opt, NULL, NULL), AR_OK);
  setenv("ARLUX_FAKE_V4L2_DIR", session, 1);
  return 0;
}

static int teardown(void **state) {
  (void)state;
  tu_remove_tree(root);
  return 0;
}

static void clear_faults(void) {
  const char *names[] = {"ARLUX_FAKE_V4L2_SIZE", "ARLUX_FAKE_V4L2_EIO_EVERY", "ARLUX_FAKE_V4L2_BADBUF_EVERY",
                         "ARLUX_FAKE_V4L2_EMPTY_EVERY", "ARLUX_FAKE_V4L2_UNPLUG_AFTER", "ARLUX_FAKE_V4L2_ENOSPC",
                         "ARLUX_FAKE_V4L2_META", "ARLUX_FAKE_V4L2_EIO_STUCK_AT", "ARLUX_FAKE_V4L2_NO_EXT_CTRLS",
                         "ARLUX_FAKE_V4L2_TIME_BACK_AT", "ARLUX_FAKE_V4L2_TIME_JUMP_AT"};
  for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) unsetenv(names[i]);
}

typedef struct captured {
  char last[512];
} captured;

static void capture_log(enum ar_log_level level, const char *msg, void *user) {
  (void)level;
  snprintf(((captured *)user)->last, sizeof ((captured *)user)->last, "%s", msg);
}

static ar_v4l2 *open_fake(int expect) {
  ar_v4l2 *v = NULL;
  ar_v4l2_desc d = {.device = "0", .width = 640, .height = 480, .timeout_ms = 100};
  assert_int_equal(ar_v4l2_open(&v, &d), expect);
  return v;
}

static void streams_the_recorded_bytes(void **state) {
  (void)state;
  clear_faults();
  ar_v4l2 *v = open_fake(AR_OK);
  ar_v4l2_format f;
  ar_v4l2_format_of(v, &f);
  assert_int_equal(f.width, 640);
  assert_true(f.fps == 30);
  for (int k = 0; k < 6; k++) {
    ar_frame_meta m;
    const uint8_t *bytes;
    size_t size;
    assert_int_equal(ar_v4l2_next(v, &m, &bytes, &size), AR_OK);
    char path[700];
    snprintf(path, sizeof path, "%s/scene/%06d.jpg", session, k);
    size_t n;
    uint8_t *want = tu_read_file(path, &n);
    assert_int_equal(size, n);
    assert_memory_equal(bytes, want, n);
    assert_int_equal(m.sequence, (uint64_t)k);
    assert_true(m.t_ns > 0 && m.driver_t_ns > 0);
    free(want);
  }
  int64_t t0 = ar_now_ns();
  ar_frame_meta m;
  const uint8_t *bytes;
  size_t size;
  assert_int_equal(ar_v4l2_next(v, &m, &bytes, &size), AR_ETIMEDOUT); /* a stall: never blocks forever */
  assert_true(ar_now_ns() - t0 >= 90000000LL);
  int64_t readback;
  assert_int_equal(ar_v4l2_set_exposure(v, 2049, &readback), AR_OK);
  assert_int_equal(readback, 2000); /* 100 us units, read back */
  ar_v4l2_close(v);
  ar_v4l2_close(NULL);
}

/* The driver's timestamps going backwards (frame 2) and jumping 2 s (frame 4): those frames flagged,
 * said once, delivered with our own monotonic time (which goes on increasing). */
static void odd_driver_timestamps_are_flagged(void **state) {
  (void)state;
  clear_faults();
  setenv("ARLUX_FAKE_V4L2_TIME_BACK_AT", "2", 1);
  setenv("ARLUX_FAKE_V4L2_TIME_JUMP_AT", "4", 1);
  captured log = {""};
  ar_log_set_hook(capture_log, &log);
  ar_v4l2 *v = open_fake(AR_OK);
  int64_t last_t = 0;
  for (int k = 0; k < 6; k++) {
    ar_frame_meta m;
    const uint8_t *bytes;
    size_t size;
    assert_int_equal(ar_v4l2_next(v, &m, &bytes, &size), AR_OK);
    bool suspect = (m.flags & AR_FRAME_TIME_SUSPECT) != 0;
    assert_true(suspect == (k == 2 || k == 4));
    assert_true(m.t_ns > last_t);
    last_t = m.t_ns;
  }
  ar_log_set_hook(NULL, NULL);
  assert_non_null(strstr(log.last, "the driver's timestamp went from"));
  ar_v4l2_close(v);
  clear_faults();
}

static void eio_and_bad_buffers_are_dropped(void **state) {
  (void)state;
  clear_faults();
  setenv("ARLUX_FAKE_V4L2_EIO_EVERY", "3", 1);
  setenv("ARLUX_FAKE_V4L2_BADBUF_EVERY", "4", 1);
  setenv("ARLUX_FAKE_V4L2_EMPTY_EVERY", "5", 1);
  ar_log_set_level(AR_LOG_SILENT);
  ar_v4l2 *v = open_fake(AR_OK);
  int ok = 0, bad = 0;
  for (int k = 0; k < 10; k++) {
    ar_frame_meta m;
    const uint8_t *bytes;
    size_t size;
    int rc = ar_v4l2_next(v, &m, &bytes, &size);
    if (rc == AR_ETIMEDOUT) break;
    if (rc == AR_OK) ok++, assert_true(size > 0);
    else assert_int_equal(rc, AR_EIO), bad++, assert_null(bytes);
  }
  ar_log_set_level(AR_LOG_WARN);
  print_message("%d frames delivered, %d dropped as bad\n", ok, bad);
  assert_true(ok >= 2 && bad >= 3);
  ar_v4l2_close(v);
}

/* A stream stuck in EIO from its 3rd frame (a UVC transfer error storm): after 5 in a row it is
 * restarted (STREAMOFF, buffers queued again, STREAMON), and the rest of the frames come. */
static void eio_run_restarts_the_stream(void **state) {
  (void)state;
  clear_faults();
  setenv("ARLUX_FAKE_V4L2_EIO_STUCK_AT", "3", 1);
  captured log = {{0}};
  ar_log_set_hook(capture_log, &log);
  ar_v4l2 *v = open_fake(AR_OK);
  int ok = 0, eio = 0;
  for (int k = 0; k < 20; k++) {
    ar_frame_meta m;
    const uint8_t *bytes;
    size_t size;
    int rc = ar_v4l2_next(v, &m, &bytes, &size);
    if (rc == AR_ETIMEDOUT) break;
    if (rc == AR_OK) ok++;
    else assert_int_equal(rc, AR_EIO), eio++;
  }
  ar_log_set_hook(NULL, NULL);
  print_message("%d frames, %d EIO; last message: %s\n", ok, eio, log.last);
  assert_int_equal(eio, 5);
  assert_int_equal(ok, 6); /* every recorded frame, the stuck one included once the stream restarted */
  ar_v4l2_close(v);
}

/* Manual exposure through S_EXT_CTRLS (one call for the mode and the value) and read back; a
 * driver without extended controls gets the old S_CTRL. */
static void exposure_through_extended_controls(void **state) {
  (void)state;
  clear_faults();
  for (int old = 0; old < 2; old++) {
    if (old) setenv("ARLUX_FAKE_V4L2_NO_EXT_CTRLS", "1", 1);
    ar_v4l2 *v = open_fake(AR_OK);
    int64_t readback = 0;
    assert_int_equal(ar_v4l2_set_exposure(v, 2040, &readback), AR_OK);
    assert_int_equal(readback, 2000); /* 100 us units */
    captured log = {""};
    ar_log_set_hook(capture_log, &log);
    assert_int_equal(ar_v4l2_set_exposure(v, 50, &readback), AR_OK); /* below the camera's 3 units */
    assert_int_equal(readback, 300);
    assert_non_null(strstr(log.last, "outside the camera's 300..204700 us"));
    assert_int_equal(ar_v4l2_set_exposure(v, 1000000, &readback), AR_OK);
    assert_int_equal(readback, 204700);
    ar_log_set_hook(NULL, NULL);
    ar_v4l2_close(v);
  }
}

static void unplug_is_reported_at_once(void **state) {
  (void)state;
  clear_faults();
  setenv("ARLUX_FAKE_V4L2_UNPLUG_AFTER", "2", 1);
  ar_log_set_level(AR_LOG_SILENT);
  ar_v4l2 *v = open_fake(AR_OK);
  ar_frame_meta m;
  const uint8_t *bytes;
  size_t size;
  assert_int_equal(ar_v4l2_next(v, &m, &bytes, &size), AR_OK);
  assert_int_equal(ar_v4l2_next(v, &m, &bytes, &size), AR_OK);
  int64_t t0 = ar_now_ns();
  assert_int_equal(ar_v4l2_next(v, &m, &bytes, &size), AR_ENODEV);
  assert_int_equal(ar_v4l2_next(v, &m, &bytes, &size), AR_ENODEV);
  /* no waiting on a dead device: well under the read's 1 s timeout (a bound loose enough for a loaded
   * sanitizer build) */
  assert_true(ar_now_ns() - t0 < 500000000LL);
  ar_log_set_level(AR_LOG_WARN);
  ar_v4l2_close(v);
}

static void enospc_names_usb_bandwidth(void **state) {
  (void)state;
  clear_faults();
  setenv("ARLUX_FAKE_V4L2_ENOSPC", "1", 1);
  captured c = {0};
  ar_log_set_hook(capture_log, &c);
  open_fake(AR_EBUSY);
  ar_log_set_hook(NULL, NULL);
  assert_non_null(strstr(c.last, "USB bandwidth"));
  assert_non_null(strstr(c.last, "MJPEG"));
}

static void metadata_node_is_refused(void **state) {
  (void)state;
  clear_faults();
  setenv("ARLUX_FAKE_V4L2_META", "1", 1);
  captured c = {0};
  ar_log_set_hook(capture_log, &c);
  open_fake(AR_EINVAL);
  ar_log_set_hook(NULL, NULL);
  assert_non_null(strstr(c.last, "not a video capture node"));
}

static void the_drivers_format_is_used(void **state) {
  (void)state;
  clear_faults();
  setenv("ARLUX_FAKE_V4L2_SIZE", "320x240", 1);
  ar_log_set_level(AR_LOG_SILENT);
  ar_v4l2 *v = open_fake(AR_OK);
  ar_log_set_level(AR_LOG_WARN);
  ar_v4l2_format f;
  ar_v4l2_format_of(v, &f);
  assert_int_equal(f.width, 320);
  assert_int_equal(f.height, 240);
  ar_v4l2_close(v);
  clear_faults();
}

/* Record through the fake cameras, then read the session back: the same bytes, frame for frame. */
static void record_then_replay_gives_the_same_bytes(void **state) {
  (void)state;
  clear_faults();
  char out[700];
  snprintf(out, sizeof out, "%s/recorded", root);
  ar_record_desc d = {.out_dir = out, .scene_device = "0", .probe_device = "1", .probe_width = 512,
                      .probe_height = 512, .max_frames = 6, .command_line = "test_v4l2"};
  ar_record_result r;
  assert_int_equal(ar_record(&d, &r), AR_OK);
  print_message("recorded %d scene and %d probe frames: %s\n", r.frames[0], r.frames[1], r.reason);
  assert_int_equal(r.frames[0], 6);
  assert_string_equal(r.reason, "end");
  ar_problem_list p = {0};
  assert_int_equal(ar_session_check(out, &p), AR_OK);
  for (int i = 0; i < p.count; i++) print_message("  %s: %s\n", p.items[i].where, p.items[i].what);
  assert_int_equal(p.count, 0);
  ar_problem_list_free(&p);
  ar_session s;
  assert_int_equal(ar_session_open(out, &s), AR_OK);
  for (int k = 0; k < s.n_streams; k++) {
    ar_frame_reader *rd;
    assert_int_equal(ar_frame_reader_open(&rd, &s, k), AR_OK);
    ar_recorded_frame f;
    int n = 0;
    while (ar_frame_reader_next(rd, &f) == AR_OK) {
      char path[800];
      snprintf(path, sizeof path, "%s/%s/%06d.jpg", session, s.streams[k].name, n);
      size_t size;
      uint8_t *want = tu_read_file(path, &size);
      assert_int_equal(f.size, size);
      assert_memory_equal(f.bytes, want, size);
      assert_int_equal(f.meta.sequence, (uint64_t)n);
      free(want);
      n++;
    }
    assert_int_equal(n, r.frames[k]);
    ar_frame_reader_close(rd);
  }
}

/* An unplug mid-recording: the session is closed cleanly with the reason, every frame kept. */
static void unplug_closes_the_recording_cleanly(void **state) {
  (void)state;
  clear_faults();
  setenv("ARLUX_FAKE_V4L2_UNPLUG_AFTER", "3", 1);
  char out[700];
  snprintf(out, sizeof out, "%s/unplugged", root);
  ar_record_desc d = {.out_dir = out, .scene_device = "0", .max_frames = 100};
  ar_record_result r;
  ar_log_set_level(AR_LOG_SILENT);
  assert_int_equal(ar_record(&d, &r), AR_OK);
  ar_log_set_level(AR_LOG_WARN);
  assert_int_equal(r.frames[0], 3);
  assert_non_null(strstr(r.reason, "device lost"));
  ar_session s;
  assert_int_equal(ar_session_open(out, &s), AR_OK);
  assert_true(s.closed);
  char path[800];
  snprintf(path, sizeof path, "%s/events.csv", out);
  size_t n;
  char *events = (char *)tu_read_file(path, &n);
  assert_non_null(strstr(events, "device_lost"));
  free(events);
  clear_faults();
}

/* The replay backend and the device backend hand the same frames through one interface; a replay
 * paced in real time takes the recorded time. */
static void replay_and_device_are_one_source(void **state) {
  (void)state;
  clear_faults();
  ar_frame_source *live, *replay;
  ar_v4l2_desc d = {.device = "0", .timeout_ms = 100};
  assert_int_equal(ar_source_open_device(&live, &d), AR_OK);
  assert_int_equal(ar_source_open_replay(&replay, session, "scene", 0, true), AR_OK);
  int64_t t0 = ar_now_ns(), first = 0, last = 0;
  for (int k = 0; k < 6; k++) {
    ar_frame_meta a, b;
    const uint8_t *x, *y;
    size_t nx, ny;
    assert_int_equal(ar_source_next(live, &a, &x, &nx), AR_OK);
    assert_int_equal(ar_source_next(replay, &b, &y, &ny), AR_OK);
    assert_int_equal(nx, ny);
    assert_memory_equal(x, y, nx);
    if (k == 0) first = b.t_ns;
    last = b.t_ns;
  }
  ar_frame_meta m;
  const uint8_t *x;
  size_t n;
  assert_int_equal(ar_source_next(replay, &m, &x, &n), AR_EOF);
  int64_t took = ar_now_ns() - t0, recorded = last - first;
  print_message("replay of %.0f ms took %.0f ms\n", recorded / 1e6, took / 1e6);
  assert_true(took >= recorded - 5000000 && took < recorded + 200000000);
  ar_source_close(live);
  ar_source_close(replay);
  /* from any frame */
  assert_int_equal(ar_source_open_replay(&replay, session, "probe", 4, false), AR_OK);
  assert_int_equal(ar_source_next(replay, &m, &x, &n), AR_OK);
  assert_int_equal(m.sequence, 4);
  ar_source_close(replay);
  ar_log_set_level(AR_LOG_SILENT);
  assert_int_equal(ar_source_open_replay(&replay, session, "probe", 99, false), AR_ERANGE);
  assert_int_equal(ar_source_open_replay(&replay, session, "nope", 0, false), AR_EINVAL);
  ar_log_set_level(AR_LOG_WARN);
  /* pairing by time */
  int64_t times[5] = {100, 200, 300, 400, 500};
  assert_int_equal(ar_nearest_in_time(times, 5, 240), 1);
  assert_int_equal(ar_nearest_in_time(times, 5, 260), 2);
  assert_int_equal(ar_nearest_in_time(times, 5, 10), 0);
  assert_int_equal(ar_nearest_in_time(times, 5, 900), 4);
  assert_int_equal(ar_nearest_in_time(times, 0, 900), -1);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(streams_the_recorded_bytes),
      cmocka_unit_test(odd_driver_timestamps_are_flagged),
      cmocka_unit_test(eio_and_bad_buffers_are_dropped),
      cmocka_unit_test(eio_run_restarts_the_stream),
      cmocka_unit_test(exposure_through_extended_controls),
      cmocka_unit_test(unplug_is_reported_at_once),
      cmocka_unit_test(enospc_names_usb_bandwidth),
      cmocka_unit_test(metadata_node_is_refused),
      cmocka_unit_test(the_drivers_format_is_used),
      cmocka_unit_test(record_then_replay_gives_the_same_bytes),
      cmocka_unit_test(unplug_closes_the_recording_cleanly),
      cmocka_unit_test(replay_and_device_are_one_source),
  };
  return cmocka_run_group_tests(tests, setup, teardown);
}
