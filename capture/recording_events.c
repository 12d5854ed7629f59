/* events.csv read back: the probe brackets the recorder completed ("bracket" events). */
#include "arcapture.h"
#include "recording_internal.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_EXPOSURE_US 10000000LL /* 10 s: no probe exposure is longer */

static int bad_event(const char *path, int line, const char *what) {
  ar_log(AR_LOG_ERROR, "%s:%d: bracket event: %s", path, line, what);
  return AR_EFORMAT;
}

/* Appends the SEQ@US pairs of one event's detail ("id N: SEQ@US SEQ@US ...", at least one), each a
 * whole sequence number and a whole exposure in 1 us..10 s; anything else is refused by its line. */
static int add_pairs(const char *path, int line, const char *detail, ar_bracket_frame **list, int *n, int *cap) {
  const char *p = strchr(detail, ':');
  char *end;
  if (strncmp(detail, "id ", 3) != 0 || !p) return bad_event(path, line, "not 'id N: SEQ@US ...'");
  long long id = strtoll(detail + 3, &end, 10);
  if (end != p || id < 0) return bad_event(path, line, "its id is not a whole number >= 0");
  int pairs = 0;
  for (p++;;) {
    while (*p == ' ') p++;
    if (!*p || *p == '\n' || *p == '\r') return pairs ? AR_OK : bad_event(path, line, "no SEQ@US pair");
    if (*p < '0' || *p > '9') return bad_event(path, line, "a pair is not SEQ@US with whole numbers");
    unsigned long long seq = strtoull(p, &end, 10);
    if (*end != '@' || end[1] < '0' || end[1] > '9') return bad_event(path, line, "a pair is not SEQ@US with whole numbers");
    long long us = strtoll(end + 1, &end, 10);
    if (*end && *end != ' ' && *end != '\n' && *end != '\r') return bad_event(path, line, "an exposure is not a whole number of microseconds");
    if (us < 1 || us > MAX_EXPOSURE_US) return bad_event(path, line, "an exposure lies outside 1 us..10 s");
    p = end, pairs++;
    if (*n == *cap) {
      int c = *cap ? 2 * *cap : 64;
      ar_bracket_frame *l = realloc(*list, sizeof *l * (size_t)c);
      if (!l) return AR_ENOMEM;
      *list = l, *cap = c;
    }
    (*list)[(*n)++] = (ar_bracket_frame){.bracket_id = id, .sequence = seq, .exposure_us = us};
  }
}

int ar_session_bracket_frames(const char *dir, const char *stream, ar_bracket_frame **out, int *count) {
  *out = NULL, *count = 0;
  char path[AR_PATH_MAX];
  if (ar_path_join(path, sizeof path, dir, "events.csv")) return AR_EINVAL;
  FILE *f;
  int open_rc = ar_input_open(path, AR_INPUT_TABLE_MAX_BYTES, &f);
  if (open_rc == AR_ENOENT) return AR_OK; /* no events: no brackets */
  if (open_rc) return open_rc;
  char line[1024];
  int cap = 0, rc = AR_OK, number = 0;
  while (!rc && fgets(line, sizeof line, f)) {
    number++;
    char *s1 = strchr(line, ','), *s2 = s1 ? strchr(s1 + 1, ',') : NULL, *s3 = s2 ? strchr(s2 + 1, ',') : NULL;
    if (line[0] == '#' || !s3) continue;
    size_t name_len = (size_t)(s2 - s1 - 1);
    bool ours = strlen(stream) == name_len && strncmp(s1 + 1, stream, name_len) == 0;
    if (ours && strncmp(s2 + 1, "bracket,", 8) == 0) rc = add_pairs(path, number, s3 + 1, out, count, &cap);
  }
  fclose(f);
  if (rc) free(*out), *out = NULL, *count = 0;
  return rc;
}
