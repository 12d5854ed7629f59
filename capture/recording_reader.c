/* The streaming frame reader: one index line at a time, every line validated, damaged lines
 * skipped and reported with their line number. */
#include "recording_internal.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

/* The columns a reader needs, by header name (others are ignored). */
enum column {
  COL_T, COL_FILE, COL_SEQ, COL_DRIVER_T, COL_EXP_REQ, COL_EXP, COL_GAIN, COL_BRACKET_ID,
  COL_BRACKET_INDEX, COL_FLAGS, COL_BYTES, COL_CRC, N_COLUMNS
};
static const char *const column_names[N_COLUMNS] = {
    "#timestamp [ns]", "filename", "sequence", "driver_timestamp [ns]", "exposure_requested [us]",
    "exposure [us]", "gain", "bracket_id", "bracket_index", "flags", "bytes", "crc32"};

#define MAX_FIELDS 64

struct ar_frame_reader {
  char index_path[AR_PATH_MAX]; /* for messages: "scene/frames.csv" relative, see where() */
  char index_rel[300];
  char stream_dir[AR_PATH_MAX];
  char stream[AR_STREAM_NAME_MAX];
  FILE *index;
  int column_of[N_COLUMNS]; /* field number of each needed column */
  int line;                 /* lines read, header included */
  int64_t last_t_ns;
  bool have_last;
  char *text;
  size_t text_cap;
  uint8_t *bytes;
  size_t bytes_cap;
  ar_problem_list problems;
};

/* Splits a line in place at commas; returns the field count. */
static int split_fields(char *line, char *fields[MAX_FIELDS]) {
  int n = 0;
  char *p = line;
  while (n < MAX_FIELDS) {
    fields[n++] = p;
    char *comma = strchr(p, ',');
    if (!comma) break;
    *comma = 0;
    p = comma + 1;
  }
  return n;
}

static void where(const ar_frame_reader *r, char *buf, size_t size) {
  snprintf(buf, size, "%s:%d", r->index_rel, r->line);
}

static void problem(ar_frame_reader *r, const char *fmt, const char *arg)
    __attribute__((format(printf, 2, 0)));
static void problem(ar_frame_reader *r, const char *fmt, const char *arg) {
  char at[sizeof r->index_rel + 16];
  where(r, at, sizeof at);
  ar_problem_add(&r->problems, at, fmt, arg);
}

static int read_header(ar_frame_reader *r) {
  ssize_t n = getline(&r->text, &r->text_cap, r->index);
  if (n <= 0 || r->text[n - 1] != '\n') {
    r->line = 1;
    problem(r, "%s", "the header line is missing or cut");
    return AR_EFORMAT;
  }
  r->line = 1;
  r->text[n - 1] = 0;
  char *fields[MAX_FIELDS];
  int nf = split_fields(r->text, fields);
  for (int c = 0; c < N_COLUMNS; c++) {
    r->column_of[c] = -1;
    for (int f = 0; f < nf; f++)
      if (strcmp(fields[f], column_names[c]) == 0) r->column_of[c] = f;
    if (r->column_of[c] < 0) {
      problem(r, "the header has no column '%s'", column_names[c]);
      return AR_EFORMAT;
    }
  }
  return AR_OK;
}

int ar_frame_reader_open(ar_frame_reader **out, const ar_session *s, int stream) {
  *out = NULL;
  if (!s || stream < 0 || stream >= s->n_streams) return AR_EINVAL;
  ar_frame_reader *r = calloc(1, sizeof *r);
  if (!r) return AR_ENOMEM;
  const ar_stream_info *info = &s->streams[stream];
  snprintf(r->index_rel, sizeof r->index_rel, "%s", info->index);
  snprintf(r->stream, sizeof r->stream, "%s", info->name);
  int rc = ar_path_join(r->index_path, sizeof r->index_path, s->dir, info->index);
  if (!rc) rc = ar_path_join(r->stream_dir, sizeof r->stream_dir, s->dir, info->index);
  if (rc) {
    free(r);
    return rc;
  }
  char *slash = strrchr(r->stream_dir, '/');
  *slash = 0; /* frame files are beside the index */
  rc = ar_input_open(r->index_path, AR_INPUT_TABLE_MAX_BYTES, &r->index);
  if (rc) {
    if (rc != AR_EFORMAT && rc != AR_ERANGE) ar_log(AR_LOG_ERROR, "%s: cannot open the index: %s", r->index_path, ar_strerror(rc));
    free(r);
    return rc;
  }
  rc = read_header(r);
  if (rc) {
    ar_log(AR_LOG_ERROR, "%s: %s", r->index_path, r->problems.items[0].what);
    ar_frame_reader_close(r);
    return rc;
  }
  *out = r;
  return AR_OK;
}

static bool parse_i64(const char *text, int64_t *out) {
  if (!*text) return false;
  char *end;
  errno = 0;
  long long v = strtoll(text, &end, 10);
  if (errno || *end) return false;
  *out = v;
  return true;
}

static bool filename_ok(const char *name) {
  return *name && !strchr(name, '/') && strcmp(name, ".") != 0 && strcmp(name, "..") != 0 &&
         strlen(name) < 128;
}

/* Fills meta and the expected size and CRC from the fields; reports the first bad field. */
static bool parse_fields(ar_frame_reader *r, char **f, ar_recorded_frame *fr, int64_t *size,
                         uint32_t *crc) {
  static const int ints[] = {COL_T, COL_SEQ, COL_DRIVER_T, COL_EXP_REQ, COL_EXP, COL_BRACKET_ID,
                             COL_BRACKET_INDEX, COL_BYTES};
  int64_t v[N_COLUMNS] = {0};
  for (size_t i = 0; i < sizeof ints / sizeof ints[0]; i++)
    if (!parse_i64(f[r->column_of[ints[i]]], &v[ints[i]])) {
      problem(r, "column '%s' is not an integer", column_names[ints[i]]);
      return false;
    }
  char *end;
  double gain = strtod(f[r->column_of[COL_GAIN]], &end);
  if (*end || end == f[r->column_of[COL_GAIN]]) {
    problem(r, "column '%s' is not a number", "gain");
    return false;
  }
  const char *crc_text = f[r->column_of[COL_CRC]];
  unsigned long c = strtoul(crc_text, &end, 16);
  if (strlen(crc_text) != 8 || *end) {
    problem(r, "column '%s' is not 8 hex digits", "crc32");
    return false;
  }
  ar_frame_meta *m = &fr->meta;
  if (ar_frame_flags_parse(f[r->column_of[COL_FLAGS]], &m->flags)) {
    problem(r, "column 'flags' has an unknown flag in '%s'", f[r->column_of[COL_FLAGS]]);
    return false;
  }
  const char *name = f[r->column_of[COL_FILE]];
  if (!filename_ok(name)) {
    problem(r, "column 'filename' '%s' is not a plain file name", name);
    return false;
  }
  if (v[COL_SEQ] < 0 || v[COL_BYTES] < 0 || v[COL_BRACKET_INDEX] < -1 || v[COL_BRACKET_INDEX] > 1000) {
    problem(r, "%s", "a count (sequence, bytes or bracket_index) is out of range");
    return false;
  }
  if (!isfinite(gain) || gain < 0) {
    problem(r, "%s", "column 'gain' is not a finite number >= 0");
    return false;
  }
  /* exposure 0 reads "unknown" (automatic); a negative one, or 0 where one was set or bracketed, is wrong */
  if (v[COL_EXP] < 0 || v[COL_EXP_REQ] < 0 || (v[COL_EXP] == 0 && (v[COL_EXP_REQ] > 0 || v[COL_BRACKET_ID] >= 0))) {
    problem(r, "%s", "column 'exposure [us]' is negative, or 0 where an exposure was requested or bracketed");
    return false;
  }
  if (v[COL_BRACKET_ID] < -1 || (v[COL_BRACKET_ID] >= 0) != (v[COL_BRACKET_INDEX] >= 0)) {
    problem(r, "%s", "columns 'bracket_id'/'bracket_index' are not both -1 or both >= 0");
    return false;
  }
  snprintf(fr->filename, sizeof fr->filename, "%s", name);
  m->t_ns = v[COL_T];
  m->sequence = (uint64_t)v[COL_SEQ];
  m->driver_t_ns = v[COL_DRIVER_T];
  m->exposure_req_us = v[COL_EXP_REQ];
  m->exposure_us = v[COL_EXP];
  m->gain = gain;
  m->bracket_id = v[COL_BRACKET_ID];
  m->bracket_index = (int)v[COL_BRACKET_INDEX];
  *size = v[COL_BYTES];
  *crc = (uint32_t)c;
  return true;
}

/* Reads the frame file into the reader's buffer and checks its size and CRC. */
static bool load_frame(ar_frame_reader *r, ar_recorded_frame *fr, int64_t size, uint32_t crc) {
  char path[AR_PATH_MAX];
  if (ar_path_join(path, sizeof path, r->stream_dir, fr->filename)) {
    problem(r, "%s", "frame path too long");
    return false;
  }
  FILE *f;
  int open_rc = ar_input_open(path, 0, &f);
  if (open_rc) {
    char msg[320];
    snprintf(msg, sizeof msg, "frame file '%s' is %s", fr->filename, open_rc == AR_ENOENT ? "missing" : "not a regular file");
    problem(r, "%s", msg);
    return false;
  }
  struct stat st;
  if (fstat(fileno(f), &st) != 0 || st.st_size != size) {
    fclose(f);
    char msg[320];
    snprintf(msg, sizeof msg, "frame file '%s' has %s bytes than the index's %lld", fr->filename,
             st.st_size < size ? "fewer" : "more", (long long)size);
    problem(r, "%s", msg);
    return false;
  }
  if ((size_t)size + 1 > r->bytes_cap) {
    uint8_t *b = realloc(r->bytes, (size_t)size + 1);
    if (!b) {
      fclose(f);
      problem(r, "%s", "out of memory for the frame");
      return false;
    }
    r->bytes = b;
    r->bytes_cap = (size_t)size + 1;
  }
  /* One byte more than expected tells a longer file from an exact one. */
  size_t got = fread(r->bytes, 1, (size_t)size + 1, f);
  fclose(f);
  if (got != (size_t)size) {
    char msg[320];
    snprintf(msg, sizeof msg, "frame file '%s' has %s bytes than the index's %lld", fr->filename,
             got < (size_t)size ? "fewer" : "more", (long long)size);
    problem(r, "%s", msg);
    return false;
  }
  uint32_t actual = ar_crc32(r->bytes, (size_t)size);
  if (actual != crc) {
    char msg[320];
    snprintf(msg, sizeof msg, "frame file '%s': CRC-32 %08x differs from the index's %08x",
             fr->filename, actual, crc);
    problem(r, "%s", msg);
    return false;
  }
  fr->bytes = r->bytes;
  fr->size = (size_t)size;
  return true;
}

/* Parses and checks one index line (without its newline); true when the frame is intact. */
static bool accept_line(ar_frame_reader *r, char *line, ar_recorded_frame *fr) {
  char *fields[MAX_FIELDS];
  int nf = split_fields(line, fields);
  for (int c = 0; c < N_COLUMNS; c++)
    if (r->column_of[c] >= nf) {
      problem(r, "the line has too few fields (no '%s')", column_names[c]);
      return false;
    }
  int64_t size;
  uint32_t crc;
  ar_frame_meta_init(&fr->meta);
  if (!parse_fields(r, fields, fr, &size, &crc)) return false;
  if (r->have_last && fr->meta.t_ns <= r->last_t_ns) {
    char msg[96];
    snprintf(msg, sizeof msg, "%s", fr->meta.t_ns == r->last_t_ns ? "duplicated" : "going backwards");
    problem(r, "timestamp %s: not after the previous frame's", msg);
    return false;
  }
  if (!load_frame(r, fr, size, crc)) return false;
  r->last_t_ns = fr->meta.t_ns;
  r->have_last = true;
  fr->index_line = r->line;
  return true;
}

int ar_frame_reader_next(ar_frame_reader *r, ar_recorded_frame *fr) {
  memset(fr, 0, sizeof *fr);
  for (;;) {
    ssize_t n = getline(&r->text, &r->text_cap, r->index);
    if (n < 0) return AR_EOF;
    r->line++;
    if (r->text[n - 1] != '\n') {
      problem(r, "%s", "the line is cut (no newline at the end of the index)");
      continue;
    }
    r->text[n - 1] = 0;
    if (n == 1) {
      problem(r, "%s", "empty line");
      continue;
    }
    if ((size_t)n != strlen(r->text) + 1) {
      problem(r, "%s", "the line holds a NUL byte");
      continue;
    }
    if (accept_line(r, r->text, fr)) {
      snprintf(fr->meta.stream, sizeof fr->meta.stream, "%s", r->stream);
      return AR_OK;
    }
  }
}

const ar_problem_list *ar_frame_reader_problems(const ar_frame_reader *r) { return &r->problems; }

int ar_frame_reader_lines(const ar_frame_reader *r) { return r->line > 0 ? r->line - 1 : 0; }

void ar_frame_reader_close(ar_frame_reader *r) {
  if (!r) return;
  if (r->index) fclose(r->index);
  free(r->text);
  free(r->bytes);
  ar_problem_list_free(&r->problems);
  free(r);
}
