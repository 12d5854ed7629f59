/* Reading session.json: the streams, version check, unknown keys ignored. */
#include "recording_internal.h"

#include <cJSON.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* Copies a string member; a missing optional key leaves "" and is not an error. */
static int get_string(const cJSON *obj, const char *key, char *out, size_t size, bool required,
                      const char *path) {
  out[0] = 0;
  const cJSON *item = cJSON_GetObjectItemCaseSensitive(obj, key);
  if (!item) {
    if (required) ar_log(AR_LOG_ERROR, "%s: key '%s' is missing", path, key);
    return required ? AR_EFORMAT : AR_OK;
  }
  if (!cJSON_IsString(item) || strlen(item->valuestring) >= size) {
    ar_log(AR_LOG_ERROR, "%s: key '%s' must be a string of at most %zu bytes", path, key, size - 1);
    return AR_EFORMAT;
  }
  memcpy(out, item->valuestring, strlen(item->valuestring) + 1);
  return AR_OK;
}

static int get_number(const cJSON *obj, const char *key, double *out, const char *path) {
  const cJSON *item = cJSON_GetObjectItemCaseSensitive(obj, key);
  if (!cJSON_IsNumber(item)) {
    ar_log(AR_LOG_ERROR, "%s: key '%s' is missing or not a number", path, key);
    return AR_EFORMAT;
  }
  *out = item->valuedouble;
  return AR_OK;
}

static int parse_stream(const cJSON *o, ar_stream_info *s, const char *path) {
  double w, h, fps;
  int rc = get_string(o, "name", s->name, sizeof s->name, true, path);
  if (!rc) rc = get_string(o, "device", s->device, sizeof s->device, false, path);
  if (!rc) rc = get_string(o, "pixel_format", s->pixel_format, sizeof s->pixel_format, true, path);
  if (!rc) rc = get_string(o, "calibration", s->calibration, sizeof s->calibration, false, path);
  if (!rc) rc = get_string(o, "index", s->index, sizeof s->index, true, path);
  if (!rc) rc = get_number(o, "width", &w, path);
  if (!rc) rc = get_number(o, "height", &h, path);
  if (!rc) rc = get_number(o, "fps", &fps, path);
  if (rc) return rc;
  if (!ar_stream_name_ok(s->name)) {
    ar_log(AR_LOG_ERROR, "%s: stream name '%s' is not [A-Za-z0-9_-]{1,31}", path, s->name);
    return AR_EFORMAT;
  }
  if (!(w >= 1 && w <= 65536 && h >= 1 && h <= 65536 && fps >= 0 && fps < 1e6) || w != (int)w || h != (int)h) {
    ar_log(AR_LOG_ERROR, "%s: stream '%s' has an impossible size %gx%g (whole pixels, 1..65536) or rate %g", path,
           s->name, w, h, fps);
    return AR_EFORMAT;
  }
  static const char *const formats[] = {"MJPG", "YUYV", "GREY", "PNG"};
  bool known = false;
  for (int i = 0; i < 4; i++) known |= strcmp(s->pixel_format, formats[i]) == 0;
  if (!known) {
    ar_log(AR_LOG_ERROR, "%s: stream '%s': pixel_format '%s' is none of MJPG, YUYV, GREY, PNG (format 1.0)", path, s->name,
           s->pixel_format);
    return AR_EFORMAT;
  }
  if (strstr(s->index, "..") || s->index[0] == '/') {
    ar_log(AR_LOG_ERROR, "%s: stream '%s': key 'index' must stay inside the session", path, s->name);
    return AR_EFORMAT;
  }
  s->width = (int)w, s->height = (int)h, s->fps = fps;
  return AR_OK;
}

static int parse_version(const cJSON *root, ar_session *s, const char *path) {
  char format[64], version[32];
  int rc = get_string(root, "format", format, sizeof format, true, path);
  if (!rc) rc = get_string(root, "version", version, sizeof version, true, path);
  if (rc) return rc;
  if (strcmp(format, AR_SESSION_FORMAT) != 0) {
    ar_log(AR_LOG_ERROR, "%s: key 'format' is '%s', not '%s'", path, format, AR_SESSION_FORMAT);
    return AR_EFORMAT;
  }
  if (sscanf(version, "%d.%d", &s->version_major, &s->version_minor) != 2) {
    ar_log(AR_LOG_ERROR, "%s: key 'version' '%s' is not MAJOR.MINOR", path, version);
    return AR_EFORMAT;
  }
  if (s->version_major != AR_SESSION_VERSION_MAJOR) {
    ar_log(AR_LOG_ERROR, "%s: format version %s is not supported (this arlux reads %d.x)", path,
           version, AR_SESSION_VERSION_MAJOR);
    return AR_EVERSION;
  }
  return AR_OK;
}

static int parse_manifest(const cJSON *root, ar_session *s, const char *path) {
  int rc = parse_version(root, s, path);
  if (!rc) rc = get_string(root, "producer", s->producer, sizeof s->producer, false, path);
  if (!rc) rc = get_string(root, "board", s->board, sizeof s->board, false, path);
  if (!rc) rc = get_string(root, "notes", s->notes, sizeof s->notes, false, path);
  if (rc) return rc;
  const cJSON *streams = cJSON_GetObjectItemCaseSensitive(root, "streams");
  int n = cJSON_GetArraySize(streams);
  if (!cJSON_IsArray(streams) || n < 1 || n > AR_SESSION_MAX_STREAMS) {
    ar_log(AR_LOG_ERROR, "%s: key 'streams' must be an array of 1 to %d streams", path,
           AR_SESSION_MAX_STREAMS);
    return AR_EFORMAT;
  }
  const cJSON *o;
  cJSON_ArrayForEach(o, streams) {
    rc = parse_stream(o, &s->streams[s->n_streams], path);
    if (rc) return rc;
    for (int j = 0; j < s->n_streams; j++)
      if (strcmp(s->streams[j].name, s->streams[s->n_streams].name) == 0) {
        ar_log(AR_LOG_ERROR, "%s: stream '%s' is listed twice", path, s->streams[j].name);
        return AR_EFORMAT;
      }
    s->n_streams++;
  }
  return AR_OK;
}

int ar_session_open(const char *dir, ar_session *s) {
  memset(s, 0, sizeof *s);
  char path[AR_PATH_MAX];
  if (snprintf(s->dir, sizeof s->dir, "%s", dir) >= (int)sizeof s->dir) return AR_ERANGE;
  int rc = ar_path_join(path, sizeof path, dir, "session.json");
  if (rc) return rc;
  uint8_t *text;
  size_t size;
  rc = ar_input_read_text(path, &text, &size);
  if (rc) {
    ar_log(AR_LOG_ERROR, "%s: cannot read the manifest: %s", path, ar_strerror(rc));
    return rc;
  }
  cJSON *root = cJSON_ParseWithLength((const char *)text, size);
  free(text);
  if (!root) {
    ar_log(AR_LOG_ERROR, "%s: not valid JSON", path);
    return AR_EFORMAT;
  }
  rc = parse_manifest(root, s, path);
  cJSON_Delete(root);
  if (!rc && !ar_path_join(path, sizeof path, dir, "CLOSED")) s->closed = access(path, F_OK) == 0;
  return rc;
}

int ar_session_find_stream(const ar_session *s, const char *name) {
  for (int i = 0; i < s->n_streams; i++)
    if (strcmp(s->streams[i].name, name) == 0) return i;
  return -1;
}
