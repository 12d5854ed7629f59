/* The session writer: manifest first, then frames (file complete before its index line, the
 * line flushed at once), events, side files, and the CLOSED mark last. */
#include "recording_internal.h"

#include <cJSON.h>
#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

typedef struct stream_out {
  ar_stream_info info;
  FILE *index;    /* frames.csv, line-flushed by hand */
  uint64_t count; /* frames written */
} stream_out;

struct ar_session_writer {
  char dir[AR_PATH_MAX];
  int n_streams;
  stream_out streams[AR_SESSION_MAX_STREAMS];
  FILE *events;
  int first_error; /* sticky: after a full disk nothing more is written */
};

bool ar_stream_name_ok(const char *name) {
  size_t n = strlen(name);
  if (n == 0 || n >= AR_STREAM_NAME_MAX) return false;
  for (size_t i = 0; i < n; i++) {
    char c = name[i];
    if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
          c == '-'))
      return false;
  }
  return true;
}

int ar_path_join(char *out, size_t size, const char *dir, const char *rel) {
  int n = snprintf(out, size, "%s/%s", dir, rel);
  return (n < 0 || (size_t)n >= size) ? AR_ERANGE : AR_OK;
}

static cJSON *manifest_json(const ar_session_desc *desc, const stream_out *streams) {
  cJSON *root = cJSON_CreateObject();
  cJSON_AddStringToObject(root, "format", AR_SESSION_FORMAT);
  char version[16];
  snprintf(version, sizeof version, "%d.%d", AR_SESSION_VERSION_MAJOR, AR_SESSION_VERSION_MINOR);
  cJSON_AddStringToObject(root, "version", version);
  if (desc->producer) cJSON_AddStringToObject(root, "producer", desc->producer);
  cJSON_AddNumberToObject(root, "created_t_ns",
                          (double)(desc->created_t_ns ? desc->created_t_ns : ar_now_ns()));
  if (desc->board) cJSON_AddStringToObject(root, "board", desc->board);
  if (desc->notes) cJSON_AddStringToObject(root, "notes", desc->notes);
  cJSON *arr = cJSON_AddArrayToObject(root, "streams");
  for (int i = 0; i < desc->n_streams; i++) {
    const ar_stream_info *s = &streams[i].info;
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "name", s->name);
    cJSON_AddStringToObject(o, "device", s->device);
    cJSON_AddNumberToObject(o, "width", s->width);
    cJSON_AddNumberToObject(o, "height", s->height);
    cJSON_AddStringToObject(o, "pixel_format", s->pixel_format);
    cJSON_AddNumberToObject(o, "fps", s->fps);
    if (s->calibration[0]) cJSON_AddStringToObject(o, "calibration", s->calibration);
    cJSON_AddStringToObject(o, "index", s->index);
    cJSON_AddItemToArray(arr, o);
  }
  return root;
}

static int write_manifest(ar_session_writer *w, const ar_session_desc *desc) {
  cJSON *root = manifest_json(desc, w->streams);
  char *text = cJSON_Print(root);
  cJSON_Delete(root);
  if (!text) return AR_ENOMEM;
  char path[AR_PATH_MAX];
  int rc = ar_path_join(path, sizeof path, w->dir, "session.json");
  if (!rc) rc = ar_file_write_atomic(path, text, strlen(text));
  free(text);
  return rc;
}

/* Opens "<dir>/<rel>" for appending and writes its header line. */
static int open_csv(FILE **out, const char *dir, const char *rel, const char *header) {
  char path[AR_PATH_MAX];
  int rc = ar_path_join(path, sizeof path, dir, rel);
  if (rc) return rc;
  *out = fopen(path, "w");
  if (!*out) return ar_error_from_errno(errno);
  if (fprintf(*out, "%s\n", header) < 0 || fflush(*out) != 0) return ar_error_from_errno(errno);
  return AR_OK;
}

static bool dir_is_empty_or_absent(const char *dir) {
  struct stat st;
  if (stat(dir, &st) != 0) return errno == ENOENT;
  if (!S_ISDIR(st.st_mode)) return false;
  char probe[AR_PATH_MAX];
  if (ar_path_join(probe, sizeof probe, dir, "session.json")) return false;
  return access(probe, F_OK) != 0;
}

static int open_streams(ar_session_writer *w, const ar_session_desc *desc) {
  for (int i = 0; i < desc->n_streams; i++) {
    stream_out *s = &w->streams[i];
    s->info = desc->streams[i];
    if (!ar_stream_name_ok(s->info.name)) {
      ar_log(AR_LOG_ERROR, "%s: stream name '%s' is not [A-Za-z0-9_-]{1,31}", w->dir, s->info.name);
      return AR_EINVAL;
    }
    for (int j = 0; j < i; j++)
      if (strcmp(w->streams[j].info.name, s->info.name) == 0) {
        ar_log(AR_LOG_ERROR, "%s: stream '%s' named twice", w->dir, s->info.name);
        return AR_EINVAL;
      }
    snprintf(s->info.index, sizeof s->info.index, "%s/frames.csv", s->info.name);
    char folder[AR_PATH_MAX];
    int rc = ar_path_join(folder, sizeof folder, w->dir, s->info.name);
    if (!rc) rc = ar_mkdirs(folder);
    if (!rc) rc = open_csv(&s->index, w->dir, s->info.index, AR_INDEX_HEADER);
    if (rc) return rc;
    w->n_streams = i + 1;
  }
  return AR_OK;
}

static void free_writer(ar_session_writer *w) {
  for (int i = 0; i < w->n_streams; i++)
    if (w->streams[i].index) fclose(w->streams[i].index);
  if (w->events) fclose(w->events);
  free(w);
}

int ar_session_writer_create(ar_session_writer **out, const ar_session_desc *desc) {
  *out = NULL;
  if (!desc || !desc->dir || desc->n_streams < 1 || desc->n_streams > AR_SESSION_MAX_STREAMS)
    return AR_EINVAL;
  if (!dir_is_empty_or_absent(desc->dir)) {
    ar_log(AR_LOG_ERROR, "%s: already holds a session (or is not a directory)", desc->dir);
    return AR_EEXIST;
  }
  ar_session_writer *w = calloc(1, sizeof *w);
  if (!w) return AR_ENOMEM;
  snprintf(w->dir, sizeof w->dir, "%s", desc->dir);
  int rc = ar_mkdirs(w->dir);
  if (!rc) rc = open_streams(w, desc);
  if (!rc) rc = open_csv(&w->events, w->dir, "events.csv", AR_EVENTS_HEADER);
  if (!rc) rc = write_manifest(w, desc);
  if (rc) {
    ar_log(AR_LOG_ERROR, "%s: cannot create the session: %s", desc->dir, ar_strerror(rc));
    free_writer(w);
    return rc;
  }
  *out = w;
  return AR_OK;
}

const char *ar_session_writer_dir(const ar_session_writer *w) { return w->dir; }

/* Writes the frame file completely; a partial file is removed. */
static int write_frame_file(const char *path, const void *bytes, size_t size) {
  int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return ar_error_from_errno(errno);
  const uint8_t *p = bytes;
  size_t left = size;
  int rc = AR_OK;
  while (left > 0 && !rc) {
    ssize_t n = write(fd, p, left);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) rc = ar_error_from_errno(errno);
    else p += n, left -= (size_t)n;
  }
  if (close(fd) != 0 && !rc) rc = ar_error_from_errno(errno);
  if (rc) unlink(path);
  return rc;
}

static int index_line(char *line, size_t size, const ar_frame_meta *m, const char *filename,
                      size_t bytes, uint32_t crc) {
  char flags[64];
  int rc = ar_frame_flags_format(m->flags, flags, sizeof flags);
  if (rc) return rc;
  int n = snprintf(line, size, "%lld,%s,%llu,%lld,%lld,%lld,%.9g,%lld,%d,%s,%zu,%08x\n",
                   (long long)m->t_ns, filename, (unsigned long long)m->sequence,
                   (long long)m->driver_t_ns, (long long)m->exposure_req_us,
                   (long long)m->exposure_us, m->gain, (long long)m->bracket_id, m->bracket_index,
                   flags, bytes, crc);
  return (n < 0 || (size_t)n >= size) ? AR_ERANGE : AR_OK;
}

/* Remembers the first failure; a full disk is logged once, naming the session. */
static int fail(ar_session_writer *w, int rc, const char *what) {
  if (!w->first_error) {
    w->first_error = rc;
    ar_log(AR_LOG_ERROR, "%s: %s: %s; recording stops here with what it has", w->dir, what,
           ar_strerror(rc));
  }
  return rc;
}

int ar_session_writer_frame(ar_session_writer *w, int stream, const ar_frame_meta *meta,
                            const void *bytes, size_t size, const char *ext) {
  if (!w || stream < 0 || stream >= w->n_streams || !meta || (!bytes && size) || !ext)
    return AR_EINVAL;
  if (w->first_error) return AR_ESTATE;
  stream_out *s = &w->streams[stream];
  char filename[64], rel[128], path[AR_PATH_MAX], line[512];
  snprintf(filename, sizeof filename, "%06llu.%s", (unsigned long long)s->count, ext);
  snprintf(rel, sizeof rel, "%s/%s", s->info.name, filename);
  int rc = ar_path_join(path, sizeof path, w->dir, rel);
  if (!rc) rc = index_line(line, sizeof line, meta, filename, size, ar_crc32(bytes, size));
  if (rc) return rc;
  rc = write_frame_file(path, bytes, size);
  if (rc) return fail(w, rc, rel);
  size_t len = strlen(line);
  if (fwrite(line, 1, len, s->index) != len || fflush(s->index) != 0) {
    rc = fail(w, ar_error_from_errno(errno), s->info.index);
    unlink(path);
    return rc;
  }
  s->count++;
  return AR_OK;
}

int ar_session_writer_event(ar_session_writer *w, int64_t t_ns, const char *stream,
                            const char *event, const char *detail) {
  if (!w || !event) return AR_EINVAL;
  if (w->first_error) return AR_ESTATE;
  char clean[512];
  snprintf(clean, sizeof clean, "%s", detail ? detail : "");
  for (char *p = clean; *p; p++)
    if (*p == '\n' || *p == '\r') *p = ' ';
  if (fprintf(w->events, "%lld,%s,%s,%s\n", (long long)t_ns, stream ? stream : "", event, clean) < 0 ||
      fflush(w->events) != 0)
    return fail(w, ar_error_from_errno(errno), "events.csv");
  return AR_OK;
}

int ar_session_writer_file(ar_session_writer *w, const char *relpath, const void *bytes,
                           size_t size) {
  if (!w || !relpath || strstr(relpath, "..")) return AR_EINVAL;
  if (w->first_error) return AR_ESTATE;
  char path[AR_PATH_MAX];
  int rc = ar_path_join(path, sizeof path, w->dir, relpath);
  if (rc) return rc;
  char *slash = strrchr(path, '/');
  *slash = 0;
  rc = ar_mkdirs(path);
  *slash = '/';
  if (!rc) rc = ar_file_write_atomic(path, bytes, size);
  return rc ? fail(w, rc, relpath) : AR_OK;
}

int ar_session_writer_copy(ar_session_writer *w, const char *from, const char *relpath) {
  if (!from || !from[0]) return AR_OK;
  uint8_t *bytes = NULL;
  size_t size = 0;
  int rc = ar_input_read(from, 0, &bytes, &size);
  if (!rc) rc = ar_session_writer_file(w, relpath, bytes, size);
  if (rc) ar_log(AR_LOG_ERROR, "%s: cannot be copied into the session (%s)", from, ar_strerror(rc));
  free(bytes);
  return rc;
}

static int write_closed_mark(ar_session_writer *w, int64_t t_ns, const char *reason) {
  cJSON *root = cJSON_CreateObject();
  cJSON_AddStringToObject(root, "reason", reason);
  cJSON_AddNumberToObject(root, "t_ns", (double)t_ns);
  cJSON *frames = cJSON_AddObjectToObject(root, "frames");
  for (int i = 0; i < w->n_streams; i++)
    cJSON_AddNumberToObject(frames, w->streams[i].info.name, (double)w->streams[i].count);
  char *text = cJSON_PrintUnformatted(root);
  cJSON_Delete(root);
  if (!text) return AR_ENOMEM;
  char path[AR_PATH_MAX];
  int rc = ar_path_join(path, sizeof path, w->dir, "CLOSED");
  if (!rc) rc = ar_file_write_atomic(path, text, strlen(text));
  free(text);
  return rc;
}

int ar_session_writer_close(ar_session_writer *w, int64_t t_ns, const char *reason) {
  if (!w) return AR_OK;
  int first = w->first_error;
  char why[256];
  snprintf(why, sizeof why, "%s%s%s", reason ? reason : "end", first ? ": " : "",
           first ? ar_strerror(first) : "");
  /* After a full disk these may still fit (a few bytes); failing here is reported, not fatal. */
  w->first_error = 0;
  int rc = ar_session_writer_event(w, t_ns, NULL, "stop", why);
  if (!rc) rc = write_closed_mark(w, t_ns, why);
  free_writer(w);
  return first ? first : rc;
}
