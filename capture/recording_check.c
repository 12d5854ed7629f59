/* arlux check: every problem a session has, found by reading all of it. */
#include "recording_internal.h"

#include <dirent.h>
#include <sys/stat.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* Collects the file names an index names, to find frame files no line names. */
typedef struct name_set {
  char (*names)[128];
  int count, capacity;
} name_set;

static void name_set_add(name_set *set, const char *name) {
  if (set->count == set->capacity) {
    int cap = set->capacity ? 2 * set->capacity : 256;
    char(*n)[128] = realloc(set->names, (size_t)cap * sizeof *n);
    if (!n) return;
    set->names = n;
    set->capacity = cap;
  }
  snprintf(set->names[set->count++], 128, "%s", name);
}

static int compare_names(const void *a, const void *b) { return strcmp(a, b); }

static void check_orphans(const char *stream_dir, const char *stream, name_set *named,
                          ar_problem_list *out) {
  if (named->count > 0) qsort(named->names, (size_t)named->count, sizeof *named->names, compare_names);
  DIR *d = opendir(stream_dir);
  if (!d) return;
  struct dirent *e;
  while ((e = readdir(d))) {
    if (e->d_name[0] == '.' || strcmp(e->d_name, "frames.csv") == 0) continue;
    if (named->count && bsearch(e->d_name, named->names, (size_t)named->count,
                                sizeof *named->names, compare_names))
      continue;
    char where[300];
    snprintf(where, sizeof where, "%s/%s", stream, e->d_name);
    ar_problem_add(out, where, "frame file that no index line names (written before a crash?)");
  }
  closedir(d);
}

/* Which column of the header line is named "filename" (-1: none). */
static int filename_column(const char *header) {
  int column = 0;
  for (const char *p = header; *p; column++) {
    size_t len = strcspn(p, ",\r\n");
    if (len == 8 && strncmp(p, "filename", 8) == 0) return column;
    p += len;
    if (*p != ',') break;
    p++;
  }
  return -1;
}

/* The file named on every line after the header (the column the header names "filename"). */
static void collect_named_files(const char *index_path, name_set *named) {
  FILE *f;
  if (ar_input_open(index_path, AR_INPUT_TABLE_MAX_BYTES, &f)) return;
  char *line = NULL;
  size_t cap = 0;
  int column = -1;
  for (int number = 0; getline(&line, &cap, f) > 0; number++) {
    if (number == 0) column = filename_column(line);
    if (number == 0 || column < 0) continue;
    char *field = line;
    for (int k = 0; k < column && field; k++) field = strchr(field, ','), field = field ? field + 1 : NULL;
    if (!field) continue;
    size_t len = strcspn(field, ",\r\n");
    if (len == 0 || len >= 128) continue;
    field[len] = 0;
    name_set_add(named, field);
  }
  free(line);
  fclose(f);
}

/* A file that more than one index line names: said once, with the count. */
static void check_repeated_names(const char *stream, const name_set *named, ar_problem_list *out) {
  for (int i = 0; i < named->count;) {
    int j = i + 1;
    while (j < named->count && strcmp(named->names[i], named->names[j]) == 0) j++;
    if (j - i > 1) {
      char where[300];
      snprintf(where, sizeof where, "%s/%s", stream, named->names[i]);
      ar_problem_add(out, where, "named by %d index lines (one frame file per line)", j - i);
    }
    i = j;
  }
}

/* A frame's bytes against its stream: the pixel format's header and the stream's size. At most
 * MAX_CONTENT_PROBLEMS are listed one by one, the rest counted. */
#define MAX_CONTENT_PROBLEMS 20
static void check_frame_content(const ar_stream_info *st, const ar_recorded_frame *f, int *count, ar_problem_list *out) {
  int w = st->width, h = st->height;
  char why[160] = "";
  if (f->size == 0) snprintf(why, sizeof why, "an empty frame file");
  else if (ar_frame_header(st->pixel_format, f->bytes, f->size, &w, &h))
    snprintf(why, sizeof why, "not a %s frame (%zu bytes)", st->pixel_format, f->size);
  else if (w != st->width || h != st->height)
    snprintf(why, sizeof why, "a %dx%d frame in a %dx%d stream", w, h, st->width, st->height);
  if (!why[0] || ++*count > MAX_CONTENT_PROBLEMS) return;
  char where[300];
  snprintf(where, sizeof where, "%s/%s", st->name, f->filename);
  ar_problem_add(out, where, "%s", why);
}

/* Reads every frame of one stream; the reader's problems are copied to out. */
static void check_stream(const ar_session *s, int i, ar_problem_list *out) {
  ar_frame_reader *r;
  if (ar_frame_reader_open(&r, s, i)) {
    ar_problem_add(out, s->streams[i].index, "the index cannot be opened or has no valid header");
    return;
  }
  ar_recorded_frame f;
  int frames = 0, bad_content = 0;
  while (ar_frame_reader_next(r, &f) == AR_OK) frames++, check_frame_content(&s->streams[i], &f, &bad_content, out);
  if (bad_content > MAX_CONTENT_PROBLEMS)
    ar_problem_add(out, s->streams[i].index, "%d more frames whose bytes are not the stream's (not listed)",
                   bad_content - MAX_CONTENT_PROBLEMS);
  const ar_problem_list *p = ar_frame_reader_problems(r);
  for (int k = 0; k < p->count; k++) ar_problem_add(out, p->items[k].where, "%s", p->items[k].what);
  if (frames == 0) ar_problem_add(out, s->streams[i].index, "no readable frame");
  ar_frame_reader_close(r);
  char index_path[AR_PATH_MAX];
  if (!ar_path_join(index_path, sizeof index_path, s->dir, s->streams[i].index)) {
    name_set named = {0};
    collect_named_files(index_path, &named); /* damaged lines too: their files are no orphans */
    *strrchr(index_path, '/') = 0;
    check_orphans(index_path, s->streams[i].name, &named, out); /* sorts the names */
    check_repeated_names(s->streams[i].name, &named, out);
    free(named.names);
  }
}

static void check_side_file(const ar_session *s, const char *rel, const char *key,
                            ar_problem_list *out) {
  char path[AR_PATH_MAX];
  if (!rel[0] || ar_path_join(path, sizeof path, s->dir, rel)) return;
  struct stat st;
  if (stat(path, &st) != 0 || access(path, R_OK) != 0)
    ar_problem_add(out, "session.json", "key '%s' names '%s', which is missing", key, rel);
  else if (!S_ISREG(st.st_mode))
    ar_problem_add(out, "session.json", "key '%s' names '%s', which is not a regular file", key, rel);
  else if (st.st_size == 0)
    ar_problem_add(out, "session.json", "key '%s' names '%s', which is empty", key, rel);
}

/* What the reader accepts but a recording should not have: no device, no frame rate. */
static void check_stream_keys(const ar_stream_info *st, ar_problem_list *out) {
  if (!st->device[0]) ar_problem_add(out, "session.json", "stream '%s' has no 'device'", st->name);
  if (!(st->fps > 0)) ar_problem_add(out, "session.json", "stream '%s' has no frame rate ('fps' %g)", st->name, st->fps);
}

static void check_events(const ar_session *s, ar_problem_list *out) {
  char path[AR_PATH_MAX];
  if (ar_path_join(path, sizeof path, s->dir, "events.csv")) return;
  FILE *f;
  int open_rc = ar_input_open(path, AR_INPUT_TABLE_MAX_BYTES, &f);
  if (open_rc) {
    ar_problem_add(out, "events.csv", open_rc == AR_ENOENT ? "missing" : "not a readable regular file");
    return;
  }
  char *line = NULL;
  size_t cap = 0;
  ssize_t n;
  int number = 0;
  while ((n = getline(&line, &cap, f)) > 0) {
    number++;
    char where[64];
    snprintf(where, sizeof where, "events.csv:%d", number);
    if (line[n - 1] != '\n') {
      ar_problem_add(out, where, "the line is cut (no newline at the end)");
      continue;
    }
    if (number == 1) continue;
    long long t;
    int used = 0;
    char *stream_end = NULL, *event_end = NULL;
    if (sscanf(line, "%lld,%n", &t, &used) != 1 || used == 0 || !(stream_end = strchr(line + used, ','))) {
      ar_problem_add(out, where, "not 'timestamp,stream,event,detail'");
      continue;
    }
    event_end = strchr(stream_end + 1, ',');
    const char *why = event_end && strncmp(stream_end + 1, "bracket,", 8) == 0 ? ar_bracket_event_problem(event_end + 1) : NULL;
    if (why) ar_problem_add(out, where, "a bracket event: %s (the replay passes it over)", why);
  }
  free(line);
  fclose(f);
}

int ar_session_check(const char *dir, ar_problem_list *out) {
  ar_session s;
  int rc = ar_session_open(dir, &s);
  if (rc) {
    ar_problem_add(out, "session.json", "the manifest cannot be used: %s", ar_strerror(rc));
    return rc == AR_ENOENT || rc == AR_EFORMAT || rc == AR_EVERSION ? AR_OK : rc;
  }
  if (!s.closed)
    ar_problem_add(out, "CLOSED", "the session was not closed cleanly (no CLOSED mark): the "
                                  "recorder stopped early");
  check_side_file(&s, s.board, "board", out);
  for (int i = 0; i < s.n_streams; i++) {
    check_side_file(&s, s.streams[i].calibration, "calibration", out);
    check_stream_keys(&s.streams[i], out);
    check_stream(&s, i, out);
  }
  check_events(&s, out);
  return AR_OK;
}
