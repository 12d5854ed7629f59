/* The recording format: write/read round trip, and every kind of damage a crash, a full disk or a
 * careless user leaves: every intact frame is recovered and every problem reported. */
#include "test_util.h"

#include "arcapture.h"

#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#define FRAMES 12

/* Frame k of stream s: a PNG's signature and header for the stream's 640x480 (what `check` reads of
 * a frame), then deterministic bytes of a size that varies with k. */
static size_t frame_bytes(int s, int k, uint8_t *buf) {
  static const uint8_t png_head[24] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n', 0, 0, 0, 13, 'I', 'H', 'D', 'R',
                                       0, 0, 640 >> 8, 640 & 0xff, 0, 0, 480 >> 8, 480 & 0xff};
  size_t n = 200 + (size_t)k * 37 + (size_t)s * 11;
  ar_rng rng;
  ar_rng_seed(&rng, (uint64_t)(s * 1000 + k));
  for (size_t i = 0; i < n; i++) buf[i] = (uint8_t)ar_rng_next(&rng);
  memcpy(buf, png_head, sizeof png_head);
  return n;
}

static ar_frame_meta frame_meta(int s, int k) {
  ar_frame_meta m;
  ar_frame_meta_init(&m);
  m.t_ns = 1000000000LL + k * 33333333LL + s * 1000;
  m.driver_t_ns = m.t_ns - 7000000;
  m.sequence = (uint64_t)k + (k >= 6 ? 2 : 0); /* a gap of 2 dropped frames before frame 6 */
  m.exposure_req_us = 1000 << (k % 3);
  m.exposure_us = m.exposure_req_us - 3;
  m.gain = 1.5;
  m.bracket_id = s == 1 ? k / 3 : -1;
  m.bracket_index = s == 1 ? k % 3 : -1;
  m.flags = k == 6 ? AR_FRAME_DROPPED_BEFORE : (k == 2 ? AR_FRAME_DEGRADED | AR_FRAME_SETTLING : 0);
  return m;
}

static ar_session_desc two_streams(const char *dir) {
  ar_session_desc d = {.dir = dir, .producer = "test_recording", .notes = "a note, with a comma",
                       .n_streams = 2};
  const char *names[2] = {"scene", "probe"};
  for (int s = 0; s < 2; s++) {
    snprintf(d.streams[s].name, sizeof d.streams[s].name, "%s", names[s]);
    snprintf(d.streams[s].device, sizeof d.streams[s].device, "/dev/v4l/by-id/test-%d", s);
    snprintf(d.streams[s].pixel_format, sizeof d.streams[s].pixel_format, "PNG");
    d.streams[s].width = 640, d.streams[s].height = 480, d.streams[s].fps = 30;
  }
  return d;
}

static void write_session(const char *dir) {
  ar_session_desc d = two_streams(dir);
  ar_session_writer *w;
  assert_int_equal(ar_session_writer_create(&w, &d), AR_OK);
  uint8_t buf[2048];
  for (int k = 0; k < FRAMES; k++)
    for (int s = 0; s < 2; s++) {
      ar_frame_meta m = frame_meta(s, k);
      size_t n = frame_bytes(s, k, buf);
      assert_int_equal(ar_session_writer_frame(w, s, &m, buf, n, "png"), AR_OK);
    }
  assert_int_equal(ar_session_writer_event(w, 1200000000LL, "probe", "drop", "2 frames, before seq 8"), AR_OK);
  assert_int_equal(ar_session_writer_close(w, 2000000000LL, "end"), AR_OK);
}

/* Reads one stream; returns the frame count and checks each frame's bytes and metadata. */
static int read_stream(const char *dir, const char *stream, int *problems) {
  ar_session s;
  assert_int_equal(ar_session_open(dir, &s), AR_OK);
  int i = ar_session_find_stream(&s, stream);
  assert_true(i >= 0);
  ar_frame_reader *r;
  assert_int_equal(ar_frame_reader_open(&r, &s, i), AR_OK);
  ar_recorded_frame f;
  int n = 0;
  uint8_t buf[2048];
  while (ar_frame_reader_next(r, &f) == AR_OK) {
    int k = atoi(f.filename); /* frame files are numbered in writing order */
    ar_frame_meta m = frame_meta(i, k);
    size_t size = frame_bytes(i, k, buf);
    assert_int_equal(f.size, size);
    assert_memory_equal(f.bytes, buf, size);
    assert_true(f.meta.t_ns == m.t_ns && f.meta.driver_t_ns == m.driver_t_ns);
    assert_true(f.meta.sequence == m.sequence && f.meta.exposure_us == m.exposure_us);
    assert_true(f.meta.exposure_req_us == m.exposure_req_us && f.meta.gain == m.gain);
    assert_true(f.meta.bracket_id == m.bracket_id && f.meta.bracket_index == m.bracket_index);
    assert_int_equal(f.meta.flags, m.flags);
    assert_string_equal(f.meta.stream, stream);
    n++;
  }
  *problems = ar_frame_reader_problems(r)->count;
  ar_frame_reader_close(r);
  return n;
}

/* Problems `check` reports, and whether one of them contains the text. */
static int check_problems(const char *dir, const char *expect) {
  ar_problem_list p = {0};
  assert_int_equal(ar_session_check(dir, &p), AR_OK);
  bool found = expect == NULL;
  for (int i = 0; i < p.count; i++)
    if (expect && (strstr(p.items[i].what, expect) || strstr(p.items[i].where, expect))) found = true;
  if (!found) {
    for (int i = 0; i < p.count; i++) print_message("  %s: %s\n", p.items[i].where, p.items[i].what);
    fail_msg("no problem mentions '%s'", expect);
  }
  int n = p.count;
  ar_problem_list_free(&p);
  return n;
}

static char pristine[512];

static int setup(void **state) {
  (void)state;
  ar_log_set_level(AR_LOG_SILENT);
  tu_make_temp_dir(pristine, sizeof pristine, "rec");
  strcat(pristine, "/session");
  write_session(pristine);
  return 0;
}

static int teardown(void **state) {
  (void)state;
  *strrchr(pristine, '/') = 0;
  tu_remove_tree(pristine);
  strcat(pristine, "/session");
  return 0;
}

/* A fresh copy of the pristine session to damage. */
static void damaged_copy(char *out, size_t size, const char *name) {
  snprintf(out, size, "%.400s/../%s", pristine, name);
  tu_remove_tree(out);
  tu_copy_tree(pristine, out);
}

static void path_in(char *out, size_t size, const char *dir, const char *rel) {
  snprintf(out, size, "%s/%s", dir, rel);
}

static void round_trip(void **state) {
  (void)state;
  int problems;
  assert_int_equal(read_stream(pristine, "scene", &problems), FRAMES);
  assert_int_equal(problems, 0);
  assert_int_equal(read_stream(pristine, "probe", &problems), FRAMES);
  assert_int_equal(check_problems(pristine, NULL), 0);
  ar_session_summary sum;
  assert_int_equal(ar_session_summarize(pristine, &sum), AR_OK);
  assert_true(sum.session.closed);
  assert_string_equal(sum.session.notes, "a note, with a comma");
  assert_int_equal(sum.streams[1].frames, FRAMES);
  assert_int_equal(sum.streams[1].sequence_gaps, 1);
  assert_int_equal(sum.streams[1].frames_missing, 2);
  assert_int_equal(sum.streams[1].distinct_exposures, 3);
  assert_int_equal(sum.streams[1].brackets, FRAMES / 3);
  assert_true(fabs(sum.streams[0].rate_hz - 30.0) < 0.01);
  assert_int_equal(sum.events, 2); /* the drop and the stop, and nothing else */
}

/* The index cut at every 5th byte: exactly the frames of complete lines survive. */
static void truncated_index_at_many_offsets(void **state) {
  (void)state;
  char dir[600], index[700];
  damaged_copy(dir, sizeof dir, "truncated");
  path_in(index, sizeof index, dir, "scene/frames.csv");
  size_t size;
  uint8_t *text = tu_read_file(index, &size);
  size_t header = (size_t)(strchr((char *)text, '\n') - (char *)text) + 1;
  for (size_t cut = header; cut < size; cut += 5) {
    tu_write_file(index, text, cut);
    int complete = 0;
    for (size_t i = header; i < cut; i++) complete += text[i] == '\n';
    int problems;
    assert_int_equal(read_stream(dir, "scene", &problems), complete);
    bool mid_line = text[cut - 1] != '\n';
    assert_int_equal(problems, mid_line ? 1 : 0);
    /* check always notices: the cut line, or frame files no line names. */
    assert_true(check_problems(dir, mid_line ? "cut" : "no index line names") >= 1);
  }
  free(text);
}

/* Replaces the first occurrence of `from` after line `line` of a file with `to`. */
static void edit_line(const char *path, int line, const char *from, const char *to) {
  size_t size;
  char *text = (char *)tu_read_file(path, &size);
  char *p = text;
  for (int i = 0; i < line && p; i++) p = strchr(p, '\n') ? strchr(p, '\n') + 1 : NULL;
  assert_non_null(p);
  char *hit = strstr(p, from);
  assert_non_null(hit);
  FILE *f = fopen(path, "wb");
  fwrite(text, 1, (size_t)(hit - text), f);
  fputs(to, f);
  fputs(hit + strlen(from), f);
  fclose(f);
  free(text);
}

/* The text of field `field` (0-based) of line `line` (0 = header) of a CSV file. */
static void csv_field(const char *path, int line, int field, char *out, size_t size) {
  size_t n;
  char *text = (char *)tu_read_file(path, &n), *p = text;
  for (int i = 0; i < line; i++) p = strchr(p, '\n') + 1;
  for (int i = 0; i < field; i++) p = strchr(p, ',') + 1;
  size_t len = strcspn(p, ",\n");
  snprintf(out, size, "%.*s", (int)len, p);
  free(text);
}

static void flipped_crc(void **state) {
  (void)state;
  char dir[600], index[700], crc[32], bad[32];
  damaged_copy(dir, sizeof dir, "crc");
  path_in(index, sizeof index, dir, "probe/frames.csv");
  csv_field(index, 5, 11, crc, sizeof crc);
  snprintf(bad, sizeof bad, "%08x", (unsigned)strtoul(crc, NULL, 16) ^ 0x10u);
  edit_line(index, 5, crc, bad);
  int problems;
  assert_int_equal(read_stream(dir, "probe", &problems), FRAMES - 1);
  assert_int_equal(problems, 1);
  check_problems(dir, "CRC-32");
}

static void frame_file_missing_or_short(void **state) {
  (void)state;
  char dir[600], path[700];
  damaged_copy(dir, sizeof dir, "missing");
  path_in(path, sizeof path, dir, "scene/000003.png");
  unlink(path);
  path_in(path, sizeof path, dir, "scene/000007.png");
  truncate(path, 50);
  path_in(path, sizeof path, dir, "scene/000009.png");
  FILE *f = fopen(path, "ab");
  fputs("trailing bytes", f);
  fclose(f);
  int problems;
  assert_int_equal(read_stream(dir, "scene", &problems), FRAMES - 3);
  assert_int_equal(problems, 3);
  check_problems(dir, "missing");
  check_problems(dir, "fewer bytes");
  check_problems(dir, "more bytes");
}

static void not_closed_cleanly(void **state) {
  (void)state;
  char dir[600], path[700];
  damaged_copy(dir, sizeof dir, "notclosed");
  path_in(path, sizeof path, dir, "CLOSED");
  unlink(path);
  int problems;
  assert_int_equal(read_stream(dir, "scene", &problems), FRAMES);
  assert_int_equal(check_problems(dir, "CLOSED"), 1);
}

static void duplicate_and_backward_timestamps(void **state) {
  (void)state;
  char dir[600], index[700], t3[32], t4[32], t8[32];
  damaged_copy(dir, sizeof dir, "dupts");
  path_in(index, sizeof index, dir, "scene/frames.csv");
  csv_field(index, 3, 0, t3, sizeof t3);
  csv_field(index, 4, 0, t4, sizeof t4);
  csv_field(index, 8, 0, t8, sizeof t8);
  edit_line(index, 3, t4, t3); /* line 4 (frame 3) repeats frame 2's time */
  edit_line(index, 7, t8, "5"); /* line 8 goes back to the start */
  int problems;
  assert_int_equal(read_stream(dir, "scene", &problems), FRAMES - 2);
  assert_int_equal(problems, 2);
  check_problems(dir, "duplicated");
  check_problems(dir, "backwards");
}

static void newer_major_version_is_refused(void **state) {
  (void)state;
  char dir[600], path[700];
  damaged_copy(dir, sizeof dir, "v2");
  path_in(path, sizeof path, dir, "session.json");
  edit_line(path, 0, "\"1.0\"", "\"2.0\"");
  ar_session s;
  assert_int_equal(ar_session_open(dir, &s), AR_EVERSION);
  check_problems(dir, "session.json");
  edit_line(path, 0, "\"2.0\"", "\"1.7\""); /* a newer minor version is read */
  assert_int_equal(ar_session_open(dir, &s), AR_OK);
}

/* A column added after 'gain' (as a newer minor version may) is ignored. */
static void unknown_columns_are_ignored(void **state) {
  (void)state;
  char dir[600], index[700];
  damaged_copy(dir, sizeof dir, "extracol");
  path_in(index, sizeof index, dir, "scene/frames.csv");
  size_t n;
  char *text = (char *)tu_read_file(index, &n);
  FILE *f = fopen(index, "wb");
  for (char *line = strtok(text, "\n"); line; line = strtok(NULL, "\n")) {
    char *p = line;
    for (int i = 0; i < 7; i++) p = strchr(p, ',') + 1; /* after the 7th field: gain */
    fprintf(f, "%.*s%s,%s\n", (int)(p - line), line, line[0] == '#' ? "temperature [C]" : "41.5", p);
  }
  fclose(f);
  free(text);
  int problems;
  assert_int_equal(read_stream(dir, "scene", &problems), FRAMES);
  assert_int_equal(problems, 0);
}

/* kill -9 while writing: every indexed frame is intact; at most one frame file is unindexed. */
static void killed_mid_write(void **state) {
  (void)state;
  char dir[600];
  snprintf(dir, sizeof dir, "%.400s/../killed", pristine);
  tu_remove_tree(dir);
  pid_t pid = fork();
  if (pid == 0) {
    ar_session_desc d = two_streams(dir);
    ar_session_writer *w;
    if (ar_session_writer_create(&w, &d)) _exit(3);
    uint8_t buf[2048];
    for (int k = 0;; k = (k + 1) % FRAMES) {
      ar_frame_meta m = frame_meta(0, k);
      static int64_t t = 1000000000LL;
      m.t_ns = t += 1000;
      size_t n = frame_bytes(0, k, buf);
      if (ar_session_writer_frame(w, 0, &m, buf, n, "png")) _exit(4);
    }
  }
  /* killed once it has written a few hundred frames (waited for, not timed: a loaded machine is slow) */
  char index[700];
  snprintf(index, sizeof index, "%s/scene/frames.csv", dir);
  struct stat st;
  for (int waited = 0; waited < 2000 && (stat(index, &st) != 0 || st.st_size < 20000); waited++) usleep(5000);
  kill(pid, SIGKILL);
  int status;
  waitpid(pid, &status, 0);
  assert_true(WIFSIGNALED(status));
  ar_session s;
  assert_int_equal(ar_session_open(dir, &s), AR_OK);
  assert_false(s.closed);
  ar_frame_reader *r;
  assert_int_equal(ar_frame_reader_open(&r, &s, 0), AR_OK);
  ar_recorded_frame f;
  int frames = 0;
  while (ar_frame_reader_next(r, &f) == AR_OK) frames++;
  int damaged = ar_frame_reader_problems(r)->count;
  ar_frame_reader_close(r);
  print_message("killed writer: %d frames recovered, %d damaged lines\n", frames, damaged);
  assert_true(frames > 10);
  assert_true(damaged <= 1); /* at most the line being written, cut */
}

/* A full disk (here: the file size limit, EFBIG, which the writer treats as ENOSPC). */
static void full_disk_stops_cleanly(void **state) {
  (void)state;
  char dir[600], path[700];
  snprintf(dir, sizeof dir, "%.400s/../full", pristine);
  tu_remove_tree(dir);
  pid_t pid = fork();
  if (pid == 0) {
    signal(SIGXFSZ, SIG_IGN);
    ar_log_set_level(AR_LOG_SILENT);
    ar_session_desc d = two_streams(dir);
    ar_session_writer *w;
    if (ar_session_writer_create(&w, &d)) _exit(3);
    struct rlimit lim = {.rlim_cur = 64 * 1024, .rlim_max = 64 * 1024};
    setrlimit(RLIMIT_FSIZE, &lim);
    uint8_t buf[2048], *big = calloc(1, 100 * 1024);
    for (int k = 0; k < 5; k++) {
      ar_frame_meta m = frame_meta(0, k);
      size_t n = frame_bytes(0, k, buf);
      if (ar_session_writer_frame(w, 0, &m, buf, n, "png")) _exit(4);
    }
    ar_frame_meta m = frame_meta(0, 5);
    if (ar_session_writer_frame(w, 0, &m, big, 100 * 1024, "png") != AR_ENOSPC) _exit(5);
    m = frame_meta(0, 6);
    if (ar_session_writer_frame(w, 0, &m, buf, 10, "png") != AR_ESTATE) _exit(6);
    free(big);
    _exit(ar_session_writer_close(w, 3000000000LL, "end") == AR_ENOSPC ? 0 : 7);
  }
  int status;
  waitpid(pid, &status, 0);
  assert_true(WIFEXITED(status));
  assert_int_equal(WEXITSTATUS(status), 0);
  int problems;
  assert_int_equal(read_stream(dir, "scene", &problems), 5);
  assert_int_equal(problems, 0);
  path_in(path, sizeof path, dir, "CLOSED");
  size_t n;
  char *closed = (char *)tu_read_file(path, &n);
  assert_non_null(closed);
  assert_non_null(strstr(closed, "storage full"));
  free(closed);
  path_in(path, sizeof path, dir, "scene/000005.png");
  assert_int_not_equal(access(path, F_OK), 0); /* the partial frame file was removed */
  assert_int_equal(check_problems(dir, "no readable frame"), 1); /* the probe got none */
}

static void writer_refuses_bad_input(void **state) {
  (void)state;
  ar_session_desc d = two_streams(pristine);
  ar_session_writer *w;
  assert_int_equal(ar_session_writer_create(&w, &d), AR_EEXIST); /* a session is already there */
  char dir[600];
  snprintf(dir, sizeof dir, "%.400s/../badname", pristine);
  d = two_streams(dir);
  snprintf(d.streams[1].name, sizeof d.streams[1].name, "../x");
  assert_int_equal(ar_session_writer_create(&w, &d), AR_EINVAL);
  d = two_streams(dir);
  snprintf(d.streams[1].name, sizeof d.streams[1].name, "scene");
  assert_int_equal(ar_session_writer_create(&w, &d), AR_EINVAL);
  assert_int_equal(ar_session_writer_close(NULL, 0, NULL), AR_OK);
}

static void garbage_manifest_and_index(void **state) {
  (void)state;
  char dir[600], path[700];
  damaged_copy(dir, sizeof dir, "garbage");
  path_in(path, sizeof path, dir, "scene/frames.csv");
  edit_line(path, 2, ",", ",not-a-number,");
  int problems;
  assert_int_equal(read_stream(dir, "scene", &problems), FRAMES - 1);
  check_problems(dir, "not an integer");
  path_in(path, sizeof path, dir, "session.json");
  tu_write_file(path, "{\"format\": \"arlux-session\"", 26);
  ar_session s;
  assert_int_equal(ar_session_open(dir, &s), AR_EFORMAT);
  tu_write_file(path, "{\"format\": \"arlux-session\", \"version\": \"1.0\", \"streams\": []}", 59);
  assert_int_equal(ar_session_open(dir, &s), AR_EFORMAT);
  check_problems(dir, "manifest");
}

/* Frame k of the scene stream replaced by bytes, its index line's size and CRC-32 made to match (so
 * that only the content can tell). */
static void replace_frame(const char *dir, int k, const void *bytes, size_t size) {
  char path[700], index[700], field[32], now[32];
  snprintf(path, sizeof path, "%s/scene/%06d.png", dir, k);
  tu_write_file(path, bytes, size);
  path_in(index, sizeof index, dir, "scene/frames.csv");
  csv_field(index, k + 1, 10, field, sizeof field);
  snprintf(now, sizeof now, ",%zu,", size);
  char was[40];
  snprintf(was, sizeof was, ",%s,", field);
  edit_line(index, k + 1, was, now);
  csv_field(index, k + 1, 11, field, sizeof field);
  snprintf(now, sizeof now, "%08x", ar_crc32(bytes, size));
  edit_line(index, k + 1, field, now);
}

/* What size and CRC cannot catch: an empty file, a text file, a frame of another size; an index line
 * naming a file another names; a damaged bracket event. Each said by check, by its file. */
static void frame_contents_names_and_events(void **state) {
  (void)state;
  char dir[600], path[700];
  damaged_copy(dir, sizeof dir, "contents");
  uint8_t small[300];
  frame_bytes(0, 0, small);
  small[18] = 512 >> 8, small[19] = 512 & 0xff, small[22] = 512 >> 8, small[23] = 512 & 0xff;
  replace_frame(dir, 2, "", 0);
  replace_frame(dir, 3, "hello, not a frame\n", 19);
  replace_frame(dir, 4, small, sizeof small);
  assert_true(check_problems(dir, "empty frame file") >= 3);
  check_problems(dir, "not a PNG frame");
  check_problems(dir, "a 512x512 frame in a 640x480 stream");
  path_in(path, sizeof path, dir, "scene/frames.csv");
  edit_line(path, 9, "000008.png", "000007.png");
  check_problems(dir, "named by 2 index lines");
  path_in(path, sizeof path, dir, "events.csv");
  FILE *f = fopen(path, "a");
  fputs("1300000000,probe,bracket,id 4: 12@1000 13@x\n", f);
  fclose(f);
  check_problems(dir, "a bracket event");
}

/* The index's columns in another order: read by their names (check finds no orphans). */
static void reordered_columns(void **state) {
  (void)state;
  char dir[600], index[700];
  damaged_copy(dir, sizeof dir, "reordered");
  path_in(index, sizeof index, dir, "scene/frames.csv");
  size_t n;
  char *text = (char *)tu_read_file(index, &n);
  FILE *f = fopen(index, "wb");
  for (char *line = strtok(text, "\n"); line; line = strtok(NULL, "\n")) { /* sequence first, then the rest */
    char *c1 = strchr(line, ','), *c2 = strchr(c1 + 1, ','), *c3 = strchr(c2 + 1, ',');
    fprintf(f, "%.*s,%.*s%s\n", (int)(c3 - c2 - 1), c2 + 1, (int)(c2 - line), line, c3);
  }
  fclose(f);
  free(text);
  int problems;
  assert_int_equal(read_stream(dir, "scene", &problems), FRAMES);
  assert_int_equal(check_problems(dir, NULL), 0);
}

/* A manifest that names an unknown pixel format or a fractional size is refused by name. */
static void manifest_formats_and_sizes(void **state) {
  (void)state;
  char dir[600], path[700];
  damaged_copy(dir, sizeof dir, "manifest");
  path_in(path, sizeof path, dir, "session.json");
  edit_line(path, 0, "\"PNG\"", "\"H264\"");
  ar_session s;
  assert_int_equal(ar_session_open(dir, &s), AR_EFORMAT);
  damaged_copy(dir, sizeof dir, "manifest");
  edit_line(path, 0, "640", "640.7");
  assert_int_equal(ar_session_open(dir, &s), AR_EFORMAT);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(round_trip),
      cmocka_unit_test(truncated_index_at_many_offsets),
      cmocka_unit_test(flipped_crc),
      cmocka_unit_test(frame_file_missing_or_short),
      cmocka_unit_test(not_closed_cleanly),
      cmocka_unit_test(duplicate_and_backward_timestamps),
      cmocka_unit_test(newer_major_version_is_refused),
      cmocka_unit_test(unknown_columns_are_ignored),
      cmocka_unit_test(killed_mid_write),
      cmocka_unit_test(full_disk_stops_cleanly),
      cmocka_unit_test(writer_refuses_bad_input),
      cmocka_unit_test(garbage_manifest_and_index),
      cmocka_unit_test(frame_contents_names_and_events),
      cmocka_unit_test(reordered_columns),
      cmocka_unit_test(manifest_formats_and_sizes),
  };
  return cmocka_run_group_tests(tests, setup, teardown);
}
